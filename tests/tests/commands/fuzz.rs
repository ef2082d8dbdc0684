//! Fuzzing the inputs (proptest, on stable, inside `cargo test`): random
//! mutations and truncations of valid hand, URDF, MJCF (main file and
//! include), linear-grasp, contact-set and design files, random `--set`
//! values, study maps and a script's `simulate` options; C plugin
//! descriptors broken every way C can break them (each in a child process). Every answer is
//! either an error that names the input (the file, the flag or the script
//! position) or a valid result: finite values, statuses consistent with
//! them (0 under a structural status such as `gkg_singular`) and across the
//! metrics of one grasp (PCR ≤ PGR where both are `ok`). The CLI runs in-process, so a panic fails the case by itself.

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

/// An answer is an error naming one of `inputs` (exit 2, or 1 naming the
/// metric and grasp that failed) or a valid result (exit 0, checked by
/// [`valid_eval`] when the output is `eval --json`); never a non-finite
/// value passed off as a failed computation.
fn answered(args: &[&str], inputs: &[&str]) -> Result<(), TestCaseError> {
    let (code, out, err) = cli(args);
    match code {
        0 => {
            if args[0] == "eval" && args.contains(&"--json") {
                valid_eval(&out)?;
            }
            if args[0] == "preload" {
                valid_preload(&out)?;
            }
        }
        2 => prop_assert!(
            inputs.iter().any(|i| err.contains(i)),
            "exit 2 naming none of {inputs:?}: {err}"
        ),
        // A computation that failed says which one, and a value that is
        // not a number is never a documented refusal.
        1 => {
            prop_assert!(
                err.contains("on grasp") || err.contains("pre-load problem"),
                "exit 1 naming no computation: {err}"
            );
            prop_assert!(
                !err.contains("non-finite") && !err.contains("NaN"),
                "exit 1 on a non-finite value: {err}"
            );
        }
        c => prop_assert!(false, "exit {c}: {err}"),
    }
    Ok(())
}

/// Every value finite; a structural status carries the value 0; PCR, PGR
/// and Q_eps are ≥ 0; PCR ≤ PGR on each grasp where both are `ok`.
fn valid_eval(out: &str) -> Result<(), TestCaseError> {
    let v: serde_json::Value =
        serde_json::from_str(out).map_err(|e| TestCaseError::fail(format!("{e}: {out}")))?;
    let rows = v["results"].as_array().cloned().unwrap_or_default();
    let mut by: std::collections::BTreeMap<(String, String), f64> = Default::default();
    for r in &rows {
        let (g, m) = (
            r["grasp"].as_str().unwrap_or(""),
            r["metric"].as_str().unwrap_or(""),
        );
        let x = r["value"].as_f64();
        prop_assert!(x.is_some_and(f64::is_finite), "{g} {m}: {r}");
        let x = x.unwrap_or(f64::NAN);
        let status = r["details"]["status"].as_str().unwrap_or("");
        // A structural status has no value; `infeasible` and
        // `not_converged` keep the barrier's 1/V (it measures the
        // violation, as SynGrasp reports it), `defective` is a note.
        if !matches!(status, "ok" | "defective" | "infeasible" | "not_converged") {
            prop_assert_eq!(x, 0.0, "{} {} {}: {}", g, m, status, r);
        }
        if ["pcr", "pgr", "q_eps"].contains(&m) {
            prop_assert!(x >= 0.0, "{g} {m}: {r}");
        }
        if status == "ok" {
            by.insert((g.to_string(), m.to_string()), x);
        }
    }
    for ((g, m), &x) in &by {
        if m == "pcr" {
            if let Some(&pgr) = by.get(&(g.clone(), "pgr".to_string())) {
                prop_assert!(x <= pgr * (1.0 + 1e-9) + 1e-12, "{g}: pcr {x} > pgr {pgr}");
            }
        }
    }
    Ok(())
}

/// `preload --json`: a finite, non-negative objective and finite pre-loads.
fn valid_preload(out: &str) -> Result<(), TestCaseError> {
    let v: serde_json::Value =
        serde_json::from_str(out).map_err(|e| TestCaseError::fail(format!("{e}: {out}")))?;
    let q = v["objective"].as_f64();
    prop_assert!(q.is_some_and(|q| q.is_finite() && q >= 0.0), "{v}");
    for (k, t) in v["theta0"].as_object().into_iter().flatten() {
        prop_assert!(t.as_f64().is_some_and(f64::is_finite), "{k}: {v}");
    }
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
        let f = p.to_str().unwrap();
        answered(&["hand", "validate", f], &[f])?;
        answered(&["eval", f, "--grasp", "tips3", "--metric", "pcr", "--metric", "pgr", "--metric", "q_eps", "--json"], &[f, "unknown grasp"])?;
    }

    #[test]
    fn mutated_linear_grasps_are_answered_not_crashed(ms in prop::collection::vec(mutation(), 1..4)) {
        let mut text = serde_json::to_string_pretty(&linear_grasp_json(&load_case("paradigmatic_3tips_syn3"))).unwrap();
        for m in &ms { text = apply(&text, m); }
        let p = write("fuzz-linear", "g.json", &text);
        let f = p.to_str().unwrap();
        answered(&["eval", f, "--metric", "pcr", "--metric", "pgr", "--metric", "pgr_margin", "--metric", "force_closure", "--json"], &[f])?;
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
        let f = p.to_str().unwrap();
        answered(&["eval", f, "--metric", "q_eps", "--metric", "force_closure", "--json"], &[f])?;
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
        let h = h.to_str().unwrap();
        answered(&["eval", h, "--grasp", "pinch", "--metric", "pcr", "--metric", "pgr", "--metric", "q_eps", "--set", &set, "--json"], &["--set", key])?;
        let d = write("fuzz-design", "d.toml", &format!("{param} = {}\n", NASTY[v]));
        let d = d.to_str().unwrap();
        answered(&["eval", h, "--grasp", "pinch", "--metric", "pcr", "--design", d, "--json"], &[d])?;
        answered(&["preload", h, "--design", d, "--json"], &[d])?;
    }

    #[test]
    fn mutated_urdf_files_are_answered_not_crashed(ms in prop::collection::vec(mutation(), 1..4)) {
        let mut text = read("hands/urdf/inspire_hand_right.urdf");
        for m in &ms { text = apply(&text, m); }
        let dir = temp_dir("fuzz-urdf");
        let u = dir.join("hand.urdf");
        std::fs::write(&u, &text).unwrap();
        let hand = read("hands/inspire_rh56.toml").replace("urdf = \"urdf/inspire_hand_right.urdf\"", "urdf = \"hand.urdf\"");
        let h = dir.join("h.toml");
        std::fs::write(&h, hand).unwrap();
        let (u, h) = (u.to_str().unwrap(), h.to_str().unwrap());
        answered(&["hand", "frames", u], &[u])?;
        answered(&["hand", "validate", h], &[u, h])?;
        answered(&["eval", h, "--metric", "pcr", "--metric", "pgr", "--metric", "q_eps", "--metric", "manip_volume", "--json"], &[u, h])?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// MJCF files and their includes, mutated: an error naming the main
    /// file or the include (or a valid answer), from `hand frames` and from
    /// a hand file built on the model.
    #[test]
    fn mutated_mjcf_files_and_includes_are_answered_not_crashed(
        ms in prop::collection::vec(mutation(), 1..4),
        into_include in any::<bool>(),
    ) {
        let dir = temp_dir("fuzz-mjcf");
        let (mut main, mut inc) = (
            read("tests/fixtures/mjcf/two_finger.xml"),
            read("tests/fixtures/mjcf/two_finger_defaults.xml"),
        );
        for m in &ms {
            if into_include { inc = apply(&inc, m) } else { main = apply(&main, m) }
        }
        let (x, d) = (dir.join("two_finger.xml"), dir.join("two_finger_defaults.xml"));
        std::fs::write(&x, &main).unwrap();
        std::fs::write(&d, &inc).unwrap();
        let h = dir.join("h.toml");
        std::fs::write(&h, "schema = \"handopt-hand/1\"\nname = \"f\"\nmjcf = \"two_finger.xml\"\ndrive_stiffness_nm_per_rad = 1.0\n").unwrap();
        let (x, d, h) = (x.to_str().unwrap(), d.to_str().unwrap(), h.to_str().unwrap());
        answered(&["hand", "frames", x], &[x, d])?;
        answered(&["hand", "validate", h], &[x, d, h])?;
    }

    /// A script's `simulate` options, each key with each nasty value: an
    /// error naming the key (or `simulate`), or a valid closing.
    #[test]
    fn random_script_simulate_options_are_answered_not_crashed(
        key in prop::sample::select(vec![
            "tendon_force_n", "stroke_m", "dt_s", "iterations", "contact_hz", "open_rad",
            "max_time_s", "protocol", "gravity", "resist", "resist_rate_n_per_s",
            "resist_cap_n", "resist_directions", "damping", "multibody", "tendon_forse_n",
        ]),
        k in 0..NASTY.len(),
    ) {
        let hand = repo().join("tests/fixtures/two_finger_box.toml");
        let value = match NASTY[k] {
            "nan" => "0.0 / 0.0".to_string(),
            "inf" => "1.0 / 0.0".to_string(),
            "" => "()".to_string(),
            "{}" => "#{}".to_string(),
            v => v.to_string(),
        };
        let body = format!(
            "let h = load_hand({:?});\nsimulate(h, \"pinch\", #{{}}, #{{ {key}: {value} }});\nlet s = design_space();\ns.float(\"x\", 0.0, 1.0);\nfn o(d, c) {{ d.x }}\nstudy(#{{ space: s, objective: \"o\", optimiser: random_sample(), budget: 1 }});\n",
            hand.display()
        );
        let dir = temp_dir("fuzz-sim-options");
        let script = dir.join("s.rhai");
        std::fs::write(&script, &body).unwrap();
        let out = dir.join("run");
        let (code, _, err) = cli(&["run", script.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        prop_assert!(code == 0 || code == 2, "{key} = {value}: exit {code}: {err}");
        if code == 2 {
            prop_assert!(
                err.contains(key) || err.contains("simulate") || err.contains("s.rhai"),
                "{key} = {value}: {err}"
            );
        }
    }
}

/// Keys a study map may hold, misspellings of them, and others.
const STUDY_MAP_KEYS: &[&str] = &[
    "budget",
    "budgte",
    "finish",
    "finsh",
    "context",
    "stages",
    "objectives",
    "seed",
    "",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// A study map with a random extra key and a random budget: refused
    /// naming the script (its position, or the study key at fault), or run.
    #[test]
    fn random_study_maps_are_answered_not_crashed(
        key in prop::sample::select(STUDY_MAP_KEYS.to_vec()),
        value in 0..NASTY.len(),
        budget in prop::sample::select(vec!["0", "-1", "1", "3", "2.5", "1e12", "1000001", "\"3\"", "()"]),
        stage in any::<bool>(),
    ) {
        let extra = if key.is_empty() { String::new() } else { format!(", {key}: {}", NASTY[value].replace("nan", "0.0").replace("inf", "1.0")) };
        let map = format!("budget: {budget}{extra}");
        let (head, tail) = if stage {
            ("budget: 2, stages: #{ again: #{ objective: \"objective\", ".to_string(), format!("{map} }} }}"))
        } else {
            (String::new(), map)
        };
        let body = format!("let s = design_space();\ns.float(\"x\", 0.0, 1.0);\nfn objective(d, c) {{ d.x }}\nstudy(#{{ space: s, objective: \"objective\", optimiser: simulated_annealing(), {head}{tail} }});\n");
        let (code, err) = run_script("fuzz-study", &body);
        match code {
            0 => {}
            2 => prop_assert!(
                err.contains("script.rhai") && (err.contains('^') || err.contains("study")),
                "names neither the script's position nor its study: {err}\n{body}"
            ),
            c => prop_assert!(false, "exit {c}: {err}\n{body}"),
        }
    }
}

/// One choice of a list, the first (a valid value) half of the time.
fn pick<'a>(rng: &mut Lcg, valid: &'a str, others: &[&'a str]) -> &'a str {
    if rng.unit() < 0.5 {
        valid
    } else {
        others[rng.below(others.len())]
    }
}

/// A random descriptor for `tests/plugin-fixtures/c/fuzz.c` (its format):
/// every field valid or broken as C code can break it, the metric count
/// within the fixture's 8 entries or past any bound.
fn descriptor(rng: &mut Lcg) -> String {
    let strings = ["NULL", "", "CTRL", "BAD"];
    let n = if rng.unit() < 0.1 {
        ["1000000", "1099511627776", "18446744073709551615"][rng.below(3)].to_string()
    } else {
        rng.below(9).to_string()
    };
    let mut s = format!(
        "abi={};size={};sdk={};name={};n={n};metrics={}",
        pick(rng, "1", &["0", "2", "4294967295"]),
        pick(rng, "48", &["0", "8", "47", "4096"]),
        pick(rng, "0.1.0", &strings),
        pick(rng, "fuzz", &strings),
        pick(rng, "1", &["0"]),
    );
    for k in 0..rng.below(9) {
        let id = format!("m{k}");
        s += &format!(
            ";id={};desc={};ts={};create={};evaluate={};destroy={}",
            pick(
                rng,
                &id,
                &["NULL", "", "CTRL", "BAD", "pgr", "m0", "with space"]
            ),
            pick(rng, "a metric", &strings),
            pick(rng, "1", &["0", "255"]),
            pick(rng, "ok", &["nullhandle", "error", "overlong", "null"]),
            pick(
                rng,
                "ok",
                &[
                    "nan", "inf", "error", "status42", "overlong", "panic", "null"
                ]
            ),
            pick(rng, "ok", &["null"]),
        );
    }
    s
}

/// C plugin descriptors broken every way the fixture can break them: the
/// host answers each `plugins check` and `eval --plugin` with an exit
/// status (0, 1 or 2) and text without raw control characters — never a
/// crash (each case runs in a child process, so a crash is seen as one).
#[test]
fn c_plugin_descriptors_never_crash_the_host() {
    let lib =
        crate::plugins::compile_c("tests/plugin-fixtures/c/fuzz.c", "libhandopt_fuzz.so", true);
    let mut rng = Lcg(36);
    for case in 0..120 {
        let spec = descriptor(&mut rng);
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "fuzz::plugin_child",
                "--ignored",
                "--nocapture",
                "--test-threads",
                "1",
            ])
            .env("HANDOPT_FUZZ", &spec)
            .env("HANDOPT_FUZZ_LIB", &lib)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "case {case} {spec}: the child ended {:?}\n{stdout}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        let line = stdout
            .lines()
            .find_map(|l| l.split_once("FUZZ-RESULT ").map(|(_, r)| r))
            .unwrap_or_else(|| panic!("case {case} {spec}: no result\n{stdout}"));
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        for (k, r) in v.as_array().unwrap().iter().enumerate() {
            let code = r[0].as_i64().unwrap();
            assert!(
                (0..=2).contains(&code),
                "case {case} {spec}: command {k} exit {code}"
            );
            let text = format!("{}{}", r[1].as_str().unwrap(), r[2].as_str().unwrap());
            assert!(
                !text.chars().any(|c| c.is_control() && c != '\n'),
                "case {case} {spec}: raw control characters: {text:?}"
            );
            // A refusal says why: `plugins check` names the library.
            if code != 0 {
                let named = text.contains("libhandopt_fuzz");
                assert!(
                    text.contains("error") && (k != 0 || named),
                    "case {case} {spec}: command {k}: {text}"
                );
            }
        }
    }
}

/// The child of [`c_plugin_descriptors_never_crash_the_host`]: the library
/// checked and its first metric evaluated, the answers printed as JSON.
#[test]
#[ignore = "a child process of c_plugin_descriptors_never_crash_the_host"]
fn plugin_child() {
    let Ok(lib) = std::env::var("HANDOPT_FUZZ_LIB") else {
        return;
    };
    let spec = std::env::var("HANDOPT_FUZZ").unwrap_or_default();
    let id = spec
        .split(';')
        .find_map(|f| f.strip_prefix("id="))
        .unwrap_or("m0")
        .to_string();
    let hand = repo()
        .join("hands/paradigmatic20.toml")
        .display()
        .to_string();
    let check = cli(&["plugins", "check", &lib]);
    let list = cli(&["plugins", "list", "--plugin", &lib]);
    let eval = cli(&[
        "eval", &hand, "--grasp", "tips3", "--plugin", &lib, "--metric", &id, "--json",
    ]);
    let r = serde_json::json!([
        [check.0, check.1, check.2],
        [list.0, list.1, list.2],
        [eval.0, eval.1, eval.2]
    ]);
    println!("FUZZ-RESULT {r}");
}
