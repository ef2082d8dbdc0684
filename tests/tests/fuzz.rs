//! Fuzzing the inputs (proptest, on stable, inside `cargo test`): random
//! mutations and truncations of valid hand, linear-grasp, contact-set and
//! design files and random `--set` values. Every case must end with exit
//! status 0, 1 or 2 and never panic (the CLI runs in-process here, so a
//! panic fails the test).

use handopt_tests::*;
use proptest::prelude::*;
use std::path::PathBuf;

/// Values that have broken parsers and checks before.
const NASTY: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "1e-320",
    "\"x\"",
    "[]",
    "{}",
    "[1, 2]",
    "true",
    "999999999999",
    "-0.0",
    "",
];

#[derive(Clone, Debug)]
enum Mutation {
    Truncate(usize),
    Delete(usize, usize),
    /// Replace the number starting at or after the position.
    Number(usize, usize),
    Insert(usize, char),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1usize..40).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (any::<usize>(), 0..NASTY.len()).prop_map(|(a, k)| Mutation::Number(a, k)),
        (
            any::<usize>(),
            prop::sample::select(vec!['[', ']', '{', '}', '"', ',', '=', '\n', '-', '9'])
        )
            .prop_map(|(a, c)| Mutation::Insert(a, c)),
    ]
}

fn floor_char(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, m: &Mutation) -> String {
    let n = text.len().max(1);
    match *m {
        Mutation::Truncate(a) => text[..floor_char(text, a % n)].to_string(),
        Mutation::Delete(a, k) => {
            let i = floor_char(text, a % n);
            let j = floor_char(text, i + k);
            format!("{}{}", &text[..i], &text[j..])
        }
        Mutation::Number(a, k) => {
            let i = floor_char(text, a % n);
            match text[i..].find(|c: char| c.is_ascii_digit()) {
                Some(off) => {
                    let s = i + off;
                    let e = text[s..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .map_or(text.len(), |x| s + x);
                    format!("{}{}{}", &text[..s], NASTY[k], &text[e..])
                }
                None => text.to_string(),
            }
        }
        Mutation::Insert(a, c) => {
            let i = floor_char(text, a % n);
            format!("{}{c}{}", &text[..i], &text[i..])
        }
    }
}

fn write(tag: &str, name: &str, text: &str) -> PathBuf {
    let p = temp_dir(tag).join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The answer is an exit of 0, 1 or 2 (a panic fails the case by itself).
/// No wall-time bound here: on a shared machine it flakes; what was a hang
/// (unbounded inputs) is refused by the input limits and their own tests.
fn ends_well(args: &[&str]) -> Result<(), TestCaseError> {
    let (code, _, err) = cli(args);
    prop_assert!(matches!(code, 0..=2), "exit {code}: {err}");
    prop_assert!(!err.contains("panicked"), "{err}");
    Ok(())
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(repo().join(rel)).unwrap()
}

#[test]
fn the_unmutated_inputs_evaluate() {
    let h = repo().join("hands/paradigmatic20.toml");
    assert_eq!(
        cli(&[
            "eval",
            h.to_str().unwrap(),
            "--grasp",
            "tips3",
            "--metric",
            "pcr"
        ])
        .0,
        0
    );
    let lin = write(
        "fuzz-base",
        "g.json",
        &linear_grasp_json(&load_case("paradigmatic_3tips_syn3")).to_string(),
    );
    assert_eq!(
        cli(&["eval", lin.to_str().unwrap(), "--metric", "pcr"]).0,
        0
    );
    let cases: serde_json::Value =
        serde_json::from_str(&read("tests/reference/qeps/structured.json")).unwrap();
    let mut doc = cases["cases"][0]["inputs"].clone();
    doc["schema"] = "handopt-contacts/1".into();
    doc.as_object_mut().unwrap().remove("torque_scale");
    let c = write("fuzz-base", "c.json", &doc.to_string());
    let r = cli(&["eval", c.to_str().unwrap(), "--metric", "q_eps"]);
    assert_eq!(r.0, 0, "{}", r.2);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn mutated_hand_files_are_answered_not_crashed(ms in prop::collection::vec(mutation(), 1..4)) {
        let mut text = read("hands/paradigmatic20.toml");
        for m in &ms { text = apply(&text, m); }
        let p = write("fuzz-hand", "h.toml", &text);
        ends_well(&["hand", "validate", p.to_str().unwrap()])?;
        ends_well(&["eval", p.to_str().unwrap(), "--grasp", "tips3", "--metric", "pcr", "--metric", "q_eps"])?;
    }

    #[test]
    fn mutated_linear_grasps_are_answered_not_crashed(ms in prop::collection::vec(mutation(), 1..4)) {
        let mut text = serde_json::to_string_pretty(&linear_grasp_json(&load_case("paradigmatic_3tips_syn3"))).unwrap();
        for m in &ms { text = apply(&text, m); }
        let p = write("fuzz-linear", "g.json", &text);
        ends_well(&["eval", p.to_str().unwrap(), "--metric", "pcr", "--metric", "pgr_margin", "--metric", "force_closure"])?;
    }

    #[test]
    fn mutated_contact_sets_are_answered_not_crashed(ms in prop::collection::vec(mutation(), 1..4)) {
        let cases: serde_json::Value = serde_json::from_str(&read("tests/reference/qeps/structured.json")).unwrap();
        let first = cases["cases"][0]["inputs"].clone();
        let mut doc = first;
        doc["schema"] = "handopt-contacts/1".into();
        doc.as_object_mut().unwrap().remove("torque_scale");
        let mut text = serde_json::to_string_pretty(&doc).unwrap();
        for m in &ms { text = apply(&text, m); }
        let p = write("fuzz-contacts", "c.json", &text);
        ends_well(&["eval", p.to_str().unwrap(), "--metric", "q_eps", "--metric", "force_closure"])?;
    }

    #[test]
    fn random_set_values_and_designs_are_answered_not_crashed(
        key in prop::sample::select(vec!["mu", "fmin", "fmax", "epsilon", "w", "num_edges", "gws", "pgr_search", "mode", "ks", "edge_norm", "nope"]),
        k in 0..NASTY.len(),
        param in prop::sample::select(vec!["r_imcp_m", "k_spring_nm_per_rad", "theta0_imcp_rad", "unknown_m"]),
        v in 0..NASTY.len(),
    ) {
        let h = repo().join("hands/anthropomorphic16.toml");
        let set = format!("{key}={}", NASTY[k]);
        ends_well(&["eval", h.to_str().unwrap(), "--grasp", "pinch", "--metric", "pcr", "--metric", "q_eps", "--set", &set])?;
        let d = write("fuzz-design", "d.toml", &format!("{param} = {}\n", NASTY[v]));
        ends_well(&["eval", h.to_str().unwrap(), "--grasp", "pinch", "--metric", "pcr", "--design", d.to_str().unwrap()])?;
        ends_well(&["preload", h.to_str().unwrap(), "--design", d.to_str().unwrap()])?;
    }
}
