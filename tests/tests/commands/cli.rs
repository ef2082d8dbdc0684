//! `handopt eval` and `handopt hand show` end to end, as a user runs them.

use handopt_tests::*;
use serde_json::Value;

fn eval_json(args: &[&str]) -> Value {
    let (code, out, err) = cli(args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).expect("one JSON object")
}

#[test]
fn eval_json_on_the_anthropomorphic_hand() {
    let hand = repo().join("hands/anthropomorphic16.toml");
    let v = eval_json(&[
        "eval",
        hand.to_str().unwrap(),
        "--grasp",
        "power",
        "--metric",
        "dim_e",
        "--json",
    ]);
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 1);
    let r = &results[0];
    assert_eq!(r["grasp"], "power");
    assert_eq!(r["metric"], "dim_e");
    let dim_e = r["value"].as_f64().unwrap();
    let dim_null_g = r["details"]["dim_null_g"].as_f64().unwrap();
    assert!(
        dim_e >= 1.0 && dim_e < dim_null_g,
        "power grasp: dim E = {dim_e}, dim N(G) = {dim_null_g}"
    );
    assert_eq!(r["details"]["status"], "ok");
    // Exactly the specified keys.
    let keys: Vec<&String> = r.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["details", "grasp", "metric", "value"]);
}

#[test]
fn eval_json_on_a_converted_reference_case() {
    let dir = temp_dir("cli-linear");
    for name in CASES {
        let case = load_case(name);
        let path = dir.join(format!("{name}.json"));
        std::fs::write(
            &path,
            serde_json::to_string_pretty(&linear_grasp_json(&case)).unwrap(),
        )
        .unwrap();
        let v = eval_json(&[
            "eval",
            path.to_str().unwrap(),
            "--metric",
            "dim_e",
            "--metric",
            "dim_null_g",
            "--json",
        ]);
        let r = v["results"].as_array().unwrap();
        assert_eq!(r[0]["grasp"], *name);
        let want = case["derived"]["checks"]["dim_E"].as_f64().unwrap();
        assert_eq!(r[0]["value"].as_f64().unwrap(), want, "{name}: dim E");
        let nc = case["contacts"]["n"].as_f64().unwrap();
        assert_eq!(
            r[1]["value"].as_f64().unwrap(),
            3.0 * nc - 6.0,
            "{name}: dim N(G)"
        );
    }
}

#[test]
fn classic_measures_do_not_depend_on_the_length_unit() {
    // The same reference grasp given in mm (as stored) and converted to m.
    let case = load_case("paradigmatic_5tips_syn3");
    let dir = temp_dir("cli-units");
    let mm = linear_grasp_json(&case);
    let mut m = mm.clone();
    let scale_rows = |v: &Value, rows: std::ops::Range<usize>, f: f64| -> Value {
        let mut a = v.clone();
        for (i, row) in a.as_array_mut().unwrap().iter_mut().enumerate() {
            if rows.contains(&i) {
                for x in row.as_array_mut().unwrap() {
                    *x = Value::from(x.as_f64().unwrap() * f);
                }
            }
        }
        a
    };
    let n = 3 * case["contacts"]["n"].as_u64().unwrap() as usize;
    let nq = case["matrices"]["Kq"].as_array().unwrap().len();
    m["G"] = scale_rows(&mm["G"], 3..6, 1e-3);
    m["J"] = scale_rows(&mm["J"], 0..n, 1e-3);
    m["Kc"] = scale_rows(&mm["Kc"], 0..n, 1e3);
    m["Kq"] = scale_rows(&mm["Kq"], 0..nq, 1e-3);
    m["Kz"] = scale_rows(&mm["Kz"], 0..3, 1e-3);
    m["contact_points"] = scale_rows(&mm["contact_points"], 0..n, 1e-3);
    m["object_center"] = Value::from(
        mm["object_center"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() * 1e-3)
            .collect::<Vec<_>>(),
    );
    m["length_unit"] = Value::from("m");
    let (pm, pmm) = (dir.join("m.json"), dir.join("mm.json"));
    std::fs::write(&pm, m.to_string()).unwrap();
    std::fs::write(&pmm, mm.to_string()).unwrap();
    for metric in [
        "min_sv_g",
        "isotropy",
        "dist_singular",
        "uniformity",
        "dim_e",
    ] {
        let a = eval_json(&["eval", pm.to_str().unwrap(), "--metric", metric, "--json"]);
        let b = eval_json(&["eval", pmm.to_str().unwrap(), "--metric", metric, "--json"]);
        let (x, y) = (
            a["results"][0]["value"].as_f64().unwrap(),
            b["results"][0]["value"].as_f64().unwrap(),
        );
        assert!(
            (x - y).abs() <= 1e-9 * y.abs().max(1e-300),
            "{metric}: {x} (m) vs {y} (mm)"
        );
    }
}

#[test]
fn hand_show_draws_every_bundled_grasp() {
    let dir = temp_dir("cli-show");
    for (hand, grasps) in [
        (
            "hands/anthropomorphic16.toml",
            &["power", "cylindrical", "precision", "pinch", "oblique"][..],
        ),
        ("hands/paradigmatic20.toml", &["tips3", "tips5"][..]),
    ] {
        for g in grasps {
            let out = dir.join(format!("{g}.svg"));
            let (code, _, err) = cli(&[
                "hand",
                "show",
                repo().join(hand).to_str().unwrap(),
                "--grasp",
                g,
                "--out",
                out.to_str().unwrap(),
            ]);
            assert_eq!(code, 0, "{hand} {g}: {err}");
            let svg = std::fs::read_to_string(&out).unwrap();
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            // Three views, one red dot per contact in each.
            assert_eq!(svg.matches("front (x right").count(), 1);
            let dots = svg.matches("fill=\"#d62728\"").count();
            assert!(
                dots >= 3 * 3 && dots.is_multiple_of(3),
                "{g}: {dots} contact dots"
            );
        }
    }
    let (code, _, err) = cli(&[
        "hand",
        "show",
        repo().join("hands/paradigmatic20.toml").to_str().unwrap(),
        "--grasp",
        "tips3",
        "--out",
        dir.join("x.bmp").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains(".svg"), "{err}");
}

/// The documented `--set pgr_search` grammar, as a user types it.
#[test]
fn eval_accepts_every_documented_pgr_search() {
    let hand = repo().join("hands/paradigmatic20.toml");
    let run = |search: &str| -> Value {
        let v = eval_json(&[
            "eval",
            hand.to_str().unwrap(),
            "--grasp",
            "tips5",
            "--metric",
            "pgr",
            "--set",
            &format!("pgr_search={search}"),
            "--json",
        ]);
        v["results"][0].clone()
    };
    let exact = run("exact")["value"].as_f64().unwrap();
    assert!(exact > 1.0, "exact PGR {exact}");
    for (search, canonical) in [
        ("h1", "h1:0"),
        ("h1:0.1", "h1:0.1"),
        ("h2:3", "h2:3"),
        ("h3:2", "h3:2"),
        ("h4", "h4:2"),
        ("h4:1", "h4:1"),
    ] {
        let r = run(search);
        assert_eq!(r["details"]["search"], canonical, "{search}");
        let tried = r["details"]["tried"].as_array().unwrap().len();
        assert!((1..243).contains(&tried), "{search}: {tried} combinations");
        let v = r["value"].as_f64().unwrap();
        assert!(v <= exact * (1.0 + 1e-12), "{search}: {v} > exact {exact}");
    }
    // h4:1 on five contacts: one in state 1, one or two in state 2, the rest detached.
    assert_eq!(
        run("h4:1")["details"]["tried"].as_array().unwrap().len(),
        5 * (4 + 6)
    );
    for bad in ["h1:-1", "h4:x", "h9", "h2"] {
        let (code, _, err) = cli(&[
            "eval",
            hand.to_str().unwrap(),
            "--metric",
            "pgr",
            "--set",
            &format!("pgr_search={bad}"),
        ]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(
            err.contains("pgr_search") && err.contains("h4:K"),
            "{bad}: {err}"
        );
    }
}

/// A Newton solve cut short is reported, not labelled `ok`.
#[test]
fn pcr_reports_a_newton_solve_stopped_at_its_limit() {
    use handopt_core::{Design, HandModel, MetricStatus, QualityMetric};
    use handopt_metrics::barrier::NewtonSettings;
    use handopt_metrics::robustness::Pcr;
    let hand = handopt_model::TomlHand::load(&repo().join("hands/paradigmatic20.toml")).unwrap();
    let g = hand.grasp_system("tips3", &Design::new()).unwrap();
    let full = Pcr::default().evaluate(&g, &g.params).unwrap();
    assert_eq!(full.status, MetricStatus::Ok);
    let cut = Pcr {
        newton: NewtonSettings {
            max_iterations: 1,
            ..NewtonSettings::default()
        },
    }
    .evaluate(&g, &g.params)
    .unwrap();
    assert_eq!(cut.status, MetricStatus::NotConverged, "{cut:?}");
    assert!(cut.details["gradient_norm"].as_f64().unwrap() > 0.0);
    assert!(
        full.details["gradient_norm"].as_f64().unwrap()
            < cut.details["gradient_norm"].as_f64().unwrap()
    );
}

/// The libraries name settings by field; the command line shows each under
/// its flag, from one table (`engine/cli/src/flags.rs`).
#[test]
fn settings_are_shown_as_flags_from_one_table() {
    use handopt_cli::flags::{flag, named};
    use handopt_core::{Error, OPTIONS};
    let e = named(Error::setting("dt_s", "a time step in s, got 0"));
    assert_eq!(e.to_string(), "--dt: a time step in s, got 0");
    let e = named(Error::input("params", "mu", "a number, got \"x\""));
    assert_eq!(e.to_string(), "--set: mu: a number, got \"x\"");
    let e = named(Error::input("hand.toml", "grasps[0]", "a table"));
    assert_eq!(e.to_string(), "hand.toml: grasps[0]: a table");
    let e = named(Error::setting("not_a_setting", "m"));
    assert_eq!(e.to_string(), "options: not_a_setting: m");
    // Every field of the simulation settings has a flag.
    let fields = serde_json::to_value(handopt_sim::SimOptions::default()).unwrap();
    for k in fields.as_object().unwrap().keys() {
        assert!(flag(OPTIONS, k).is_some(), "no flag for the setting {k}");
    }
    assert_eq!(flag(OPTIONS, "tendon_force_n"), Some("--tendon-force"));
    assert_eq!(flag("preload", "step"), Some("--step"));
}
