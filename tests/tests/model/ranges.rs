//! Every numeric input key has a documented valid range, and it is
//! checked the same way at every entry point — a hand file, a linear-grasp
//! file, `--set`, a script's parameter map — each refusing with exit 2 and
//! the key's name.

use handopt_core::params::{PHYSICS_KEYS, ParamKey};
use handopt_tests::*;
use serde_json::Value;

/// (physics key, its name in hand files' `[defaults]`, in linear-grasp files)
const NAMES: [(&str, &str, &str); 5] = [
    ("mu", "mu", "mu"),
    ("fmin", "fmin_n", "fmin"),
    ("fmax", "fmax_n", "fmax"),
    ("epsilon", "epsilon", "epsilon"),
    ("w", "w", "w"),
];

/// A value just outside each key's range (above the top).
fn too_big(name: &str) -> f64 {
    let key = PHYSICS_KEYS.iter().find(|k| k.name() == name).unwrap();
    key.range.hi * 10.0 + 1.0
}

#[test]
fn every_physics_key_documents_its_range() {
    for key in PHYSICS_KEYS {
        let hi = handopt_core::short(key.range.hi);
        assert!(
            key.doc().contains(&hi),
            "{}: doc {:?} does not state the upper bound {hi}",
            key.name(),
            key.doc()
        );
        assert!(NAMES.iter().any(|n| n.0 == key.name()), "{}", key.name());
    }
    // And `handopt metrics` lists every key with that line.
    let (code, out, _) = cli(&["metrics"]);
    assert_eq!(code, 0);
    for key in PHYSICS_KEYS {
        assert!(out.contains(key.doc()), "{}", key.name());
    }
}

fn hand_text() -> String {
    std::fs::read_to_string(repo().join("hands/anthropomorphic16.toml")).unwrap()
}

#[test]
fn out_of_range_physics_is_refused_from_every_entry_point() {
    for (key, hand_key, linear_key) in NAMES {
        let bad = too_big(key);
        let bad_text = if key == "w" {
            format!("{bad},0,0,0,0,0")
        } else {
            bad.to_string()
        };
        // --set
        let hand = repo().join("hands/anthropomorphic16.toml");
        let (code, _, err) = cli(&[
            "eval",
            hand.to_str().unwrap(),
            "--grasp",
            "pinch",
            "--metric",
            "pcr",
            "--set",
            &format!("{key}={bad_text}"),
        ]);
        assert_eq!(code, 2, "--set {key}: {err}");
        assert!(err.contains(key), "--set {key}: {err}");
        // Hand file [defaults]
        let value = if key == "w" {
            format!("[{bad}, 0.0, 0.0, 0.0, 0.0, 0.0]")
        } else {
            format!("{bad:?}")
        };
        let text = hand_text().replace(
            "[defaults]\n",
            &format!("[defaults]\n{hand_key} = {value}\n"),
        );
        let text = if key == "mu" || key == "fmin" || key == "fmax" {
            // The file states mu, fmin_n and fmax_n already: replace them.
            let mut seen = false;
            text.lines()
                .filter(|l| {
                    let dup = l.starts_with(&format!("{hand_key} = ")) && seen;
                    if l.starts_with(&format!("{hand_key} = ")) {
                        seen = true;
                    }
                    !dup
                })
                .collect::<Vec<_>>()
                .join("\n")
        } else {
            text
        };
        let p = temp_dir(&format!("range-hand-{key}")).join("h.toml");
        std::fs::write(&p, text).unwrap();
        let (code, _, err) = cli(&["hand", "validate", p.to_str().unwrap()]);
        assert_eq!(code, 2, "hand {key}: {err}");
        assert!(
            err.contains(&format!("defaults.{hand_key}")),
            "hand {key}: {err}"
        );
        // Linear-grasp file
        let mut v = linear_grasp_json(&load_case("paradigmatic_3tips_syn3"));
        if key == "w" {
            v["w"] = serde_json::json!([bad, 0.0, 0.0, 0.0, 0.0, 0.0]);
        } else {
            v[linear_key] = bad.into();
        }
        let p = temp_dir(&format!("range-linear-{key}")).join("g.json");
        std::fs::write(&p, v.to_string()).unwrap();
        let (code, _, err) = cli(&["eval", p.to_str().unwrap(), "--metric", "pcr"]);
        assert_eq!(code, 2, "linear {key}: {err}");
        assert!(err.contains(linear_key), "linear {key}: {err}");
        // A script's parameter map
        let dir = temp_dir(&format!("range-script-{key}"));
        let script = dir.join("s.rhai");
        let param = if key == "w" {
            format!("\"{bad_text}\"")
        } else {
            format!("{bad:?}")
        };
        std::fs::write(
            &script,
            format!(
                "let hand = load_hand(\"{}\");\nlet sp = design_space();\nsp.float(\"k\", 0.05, 0.1);\nfn objective(d, ctx) {{ metric(ctx.hand, \"pinch\", \"pcr\", #{{ k_spring_nm_per_rad: d.k }}, #{{ {key}: {param} }}) }}\nstudy(#{{ space: sp, objective: \"objective\", optimiser: grid(#{{ points: 2 }}), budget: 2, context: #{{ hand: hand }} }});\n",
                hand.display()
            ),
        )
        .unwrap();
        let out = dir.join("run");
        let (code, o, err) = cli(&[
            "run",
            script.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "script {key}: {o}{err}");
        assert!(err.contains(key), "script {key}: {err}");
    }
}

/// The message defects, each with its fixed wording.
#[test]
fn messages_name_what_is_wrong_once_and_briefly() {
    let dir = temp_dir("messages");
    // A JSON file that is not an object gets a JSON message.
    for (name, text) in [("a.json", "[1,2,3]"), ("b.json", "null")] {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let (code, _, err) = cli(&["eval", p.to_str().unwrap()]);
        assert_eq!(code, 2);
        assert!(err.contains("a JSON object with a schema key"), "{err}");
        assert!(
            !err.contains("TOML") && !err.contains("expected `"),
            "{err}"
        );
    }
    // A ragged matrix row says which row.
    let mut v = linear_grasp_json(&load_case("paradigmatic_3tips_syn3"));
    v["G"][2].as_array_mut().unwrap().pop();
    let p = dir.join("ragged.json");
    std::fs::write(&p, v.to_string()).unwrap();
    let (code, _, err) = cli(&["eval", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("row 2 has 8 entries"), "{err}");
    // A 1e308 radius names its key, once the file; a 1e308 angle is short.
    let text = hand_text().replace("r_imcp_m = 0.007", "r_imcp_m = 1e308");
    assert!(text.contains("1e308"));
    let p = dir.join("r.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = cli(&[
        "eval",
        p.to_str().unwrap(),
        "--grasp",
        "pinch",
        "--metric",
        "pcr",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("tendons[1].radii_m.index_mcp") && err.contains("got 1e308"),
        "{err}"
    );
    assert_eq!(err.matches("r.toml").count(), 1, "{err}");
    let text = hand_text().replace("index_mcp = 0.368860062993", "index_mcp = 1e308");
    let p = dir.join("angle.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = cli(&["hand", "validate", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("got 1e308") && err.len() < 600, "{err}");
    // Springs of 0 with too few tendons: named at validation.
    let text = hand_text().replace("k_spring_nm_per_rad = 0.075", "k_spring_nm_per_rad = 0.0");
    let p = dir.join("k.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = cli(&["hand", "validate", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("index_pip") && err.contains("have no spring"),
        "{err}"
    );
    assert!(
        !err.contains("thumb_rot"),
        "the servo holds thumb_rot: {err}"
    );
    // A metric's solver failure names the metric and the grasp (μ is bounded
    // now, so 1e308 no longer reaches clarabel).
    let (code, _, err) = cli(&[
        "eval",
        repo()
            .join("hands/anthropomorphic16.toml")
            .to_str()
            .unwrap(),
        "--set",
        "mu=1e308",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("mu") && err.contains("≤ 10"), "{err}");
    let _: Value = Value::Null;
}

/// Design values (radii, stiffnesses, pre-loads) are checked the same way
/// from a design file and from a script's design map.
#[test]
fn design_values_out_of_range_are_refused_from_design_files_and_scripts() {
    let hand = repo().join("hands/anthropomorphic16.toml");
    for (key, value, words) in [
        (
            "r_imcp_m",
            "-0.01",
            "a pulley radius in metres, > 0 and ≤ 1",
        ),
        ("r_imcp_m", "2.0", "a pulley radius in metres, > 0 and ≤ 1"),
        (
            "k_spring_nm_per_rad",
            "-1.0",
            "a stiffness, 0 (none) or 1e-6 ≤ k ≤ 1e12",
        ),
        (
            "theta0_imcp_rad",
            "-2.0",
            "within preload_bounds_rad [0, 0.8]",
        ),
        ("theta0_imcp_rad", "1e308", "got 1e308"),
    ] {
        let dir = temp_dir(&format!("design-range-{key}"));
        let d = dir.join("d.toml");
        std::fs::write(&d, format!("{key} = {value}\n")).unwrap();
        let (code, _, err) = cli(&[
            "eval",
            hand.to_str().unwrap(),
            "--grasp",
            "pinch",
            "--metric",
            "unbalanced_torque",
            "--design",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "--design {key} = {value}: {err}");
        assert!(
            err.contains(key) && err.contains(words),
            "--design {key}: {err}"
        );
        let script = dir.join("s.rhai");
        std::fs::write(
            &script,
            format!(
                "let hand = load_hand(\"{}\");\nlet sp = design_space();\nsp.float(\"x\", 0.0, 1.0);\nfn objective(d, ctx) {{ metric(ctx.hand, \"pinch\", \"unbalanced_torque\", #{{ {key}: {value} }}) }}\nstudy(#{{ space: sp, objective: \"objective\", optimiser: grid(#{{ points: 2 }}), budget: 2, context: #{{ hand: hand }} }});\n",
                hand.display()
            ),
        )
        .unwrap();
        let out = dir.join("run");
        let (code, _, err) = cli(&[
            "run",
            script.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(
            code, 1,
            "script {key} = {value}: every evaluation fails: {err}"
        );
        assert!(
            err.contains(key) && err.contains(words),
            "script {key}: {err}"
        );
    }
}

/// A metric that answers NaN: the registry's evaluate turns it into an error
/// naming the metric, and refuses parameters out of range before calling it.
#[test]
fn the_registry_checks_parameters_and_values_around_every_metric() {
    use handopt_core::{
        Error, GraspSystem, MetricEntry, MetricParams, MetricValue, Provenance, QualityMetric,
    };
    struct Nan;
    impl QualityMetric for Nan {
        fn id(&self) -> &str {
            "nan"
        }
        fn description(&self) -> &str {
            "always NaN"
        }
        fn evaluate(&self, _: &GraspSystem, _: &MetricParams) -> Result<MetricValue, Error> {
            Ok(MetricValue::ok(f64::NAN))
        }
    }
    let dir = temp_dir("registry-evaluate");
    let path = dir.join("g.json");
    std::fs::write(
        &path,
        linear_grasp_json(&load_case("paradigmatic_4tips_syn4_load")).to_string(),
    )
    .unwrap();
    let g = handopt_model::LinearGrasp::load(&path)
        .unwrap()
        .grasp()
        .clone();
    let entry = MetricEntry {
        metric: std::sync::Arc::new(Nan),
        provenance: Provenance::BuiltIn("test"),
    };
    let e = entry.evaluate(&g, &g.params).unwrap_err().to_string();
    assert!(
        e.contains("metric nan gave a non-finite value (NaN)"),
        "{e}"
    );
    let mut p = g.params.clone();
    p.fmin = p.fmax + 1.0;
    let e = entry.evaluate(&g, &p).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("fmin < fmax"), "{e}");
}
