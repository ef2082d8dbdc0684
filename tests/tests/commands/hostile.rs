//! Regression tests for defects found by a hostile-input trial:
//! each reproduces the defect and asserts the fix.

use handopt_tests::*;
use serde_json::Value;

fn hand() -> String {
    repo()
        .join("hands/anthropomorphic16.toml")
        .display()
        .to_string()
}

fn linear_with(edit: impl Fn(&mut Value), tag: &str) -> String {
    let mut v = linear_grasp_json(&load_case("paradigmatic_3tips_syn3"));
    edit(&mut v);
    let p = temp_dir(tag).join("g.json");
    std::fs::write(&p, v.to_string()).unwrap();
    p.display().to_string()
}

#[test]
fn a_linear_grasp_with_zero_torque_scale_or_negative_mu_is_refused() {
    for (key, value, words) in [
        ("torque_scale", 0.0, "a length in m, 0 < x"),
        ("torque_scale", -1.0, "a length in m, 0 < x"),
        ("mu", -0.5, "a friction coefficient, 0 ≤ x ≤ 10"),
        ("fmin", -1.0, "a force in N, 0 ≤ x"),
        ("fmin", 40.0, "fmin < fmax"),
    ] {
        let f = linear_with(|v| v[key] = value.into(), &format!("lin-{key}"));
        let (code, _, err) = cli(&["eval", &f, "--metric", "pcr"]);
        assert_eq!(code, 2, "{key} = {value}: {err}");
        assert!(
            err.contains("g.json") && err.contains(key) && err.contains(words),
            "{key}: {err}"
        );
    }
}

#[test]
fn fmin_above_fmax_and_negative_fmin_are_refused_by_validate_and_set() {
    let text = std::fs::read_to_string(hand())
        .unwrap()
        .replace("fmin_n = 1.0", "fmin_n = 35.0");
    let p = temp_dir("fmin").join("h.toml");
    std::fs::write(&p, text).unwrap();
    let (code, out, err) = cli(&["hand", "validate", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("h.toml") && err.contains("fmin_n < fmax_n"),
        "{err}"
    );
    // The defaults' conflict is named once, at [defaults] (it was repeated
    // for each of the five grasps).
    assert_eq!(err.matches("fmin_n < fmax_n").count(), 1, "{err}");
    assert!(err.contains("defaults.fmin_n"), "{err}");
    let (code, _, err) = cli(&["eval", &hand(), "--metric", "pcr", "--set", "fmin=-1"]);
    assert_eq!(code, 2);
    assert!(err.contains("fmin") && err.contains("0 ≤ x"), "{err}");
}

#[test]
fn pulley_radii_at_or_below_zero_are_refused_from_a_design_file() {
    let d = temp_dir("radius").join("d.toml");
    std::fs::write(&d, "r_imcp_m = -0.01\n").unwrap();
    let (code, _, err) = cli(&[
        "eval",
        &hand(),
        "--metric",
        "pcr",
        "--design",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("r_imcp_m") && err.contains("pulley radius in metres, > 0"),
        "{err}"
    );
    // The value is the design file's: the message names it, not the hand.
    assert!(err.contains(d.to_str().unwrap()), "{err}");
    assert!(!err.contains("anthropomorphic16.toml"), "{err}");
    // …and from a study's design map: every evaluation fails, the run says so.
    let s = temp_dir("radius-script").join("s.rhai");
    std::fs::write(
        &s,
        r#"let hand = load_hand("../../../hands/anthropomorphic16.toml");
let sp = design_space();
sp.integer("r", -9, -5, 1);
fn objective(d, ctx) { metric(ctx.hand, "pinch", "pcr", #{ r_imcp_m: d.r / 1000.0 }) }
study(#{ space: sp, objective: "objective", optimiser: grid(), budget: 5, context: #{ hand: hand } });
"#,
    )
    .unwrap();
    let o = temp_dir("radius-run").join("run");
    let (code, _, err) = cli(&["run", s.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("every evaluation failed") && err.contains("pulley radius in metres, > 0"),
        "{err}"
    );
}

#[test]
fn num_edges_is_bounded_in_files_and_set() {
    let (code, _, err) = cli(&[
        "eval",
        &hand(),
        "--grasp",
        "pinch",
        "--metric",
        "q_eps",
        "--set",
        "num_edges=1000000",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("num_edges") && err.contains("from 3 to 64"),
        "{err}"
    );
}

#[test]
fn study_script_misuse_is_refused() {
    let dir = temp_dir("misuse");
    let write = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        p.display().to_string()
    };
    let head = "let hand = load_hand(\"../../../hands/anthropomorphic16.toml\");\nlet sp = design_space();\nsp.float(\"k\", 0.05, 0.1);\n";
    let tail = "study(#{ space: sp, objective: \"objective\", optimiser: grid(#{ points: 2 }), budget: 2, context: #{ hand: hand } });\n";
    let cases = [
        (
            "twice.rhai",
            format!("{head}fn objective(d, ctx) {{ d.k }}\n{tail}{tail}"),
            "called twice",
            2,
        ),
        (
            "values.rhai",
            format!("{head}fn objective(d, ctx) {{ [d.k, d.k, d.k] }}\n{tail}"),
            "returned 3 values",
            2,
        ),
        (
            "metric.rhai",
            format!(
                "{head}fn objective(d, ctx) {{ metric(ctx.hand, \"pinch\", \"pgrr\", #{{}}) }}\n{tail}"
            ),
            "pgrr",
            2,
        ),
        (
            "grasp.rhai",
            format!(
                "{head}fn objective(d, ctx) {{ metric(ctx.hand, \"pinchh\", \"pcr\", #{{}}) }}\n{tail}"
            ),
            "unknown grasp",
            2,
        ),
    ];
    for (name, body, words, want) in cases {
        let s = write(name, &body);
        let o = dir.join(format!("{name}-run"));
        let (code, _, err) = cli(&["run", &s, "--out", o.to_str().unwrap()]);
        assert_eq!(code, want, "{name}: {err}");
        assert!(err.contains(words), "{name}: {err}");
    }
    let s = write(
        "ok.rhai",
        &format!("{head}fn objective(d, ctx) {{ d.k }}\n{tail}"),
    );
    let (code, _, err) = cli(&["run", &s, "--budget", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--budget"), "{err}");
    let (code, _, err) = cli(&["run", &s, "--budget", "1000001"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--budget") && err.contains("1 to 1000000"),
        "{err}"
    );
    // Unknown keys in the study map and in stage maps,
    // and budgets past the maximum, are errors naming the key (they were
    // ignored: a stage ran the main budget, no finish step ran).
    let stage = |st: &str| {
        format!(
            "{head}fn objective(d, ctx) {{ d.k }}\nstudy(#{{ space: sp, objective: \"objective\", optimiser: grid(#{{ points: 2 }}), budget: 2, context: #{{ hand: hand }}, stages: #{{ again: #{{ objective: \"objective\", {st} }} }} }});\n"
        )
    };
    for (name, body, words) in [
        (
            "typo_study.rhai",
            format!(
                "{head}fn objective(d, ctx) {{ d.k }}\nstudy(#{{ space: sp, objective: \"objective\", optimiser: grid(#{{ points: 2 }}), budget: 2, context: #{{ hand: hand }}, finsh: \"finish\" }});\n"
            ),
            "study: unknown key `finsh`",
        ),
        (
            "typo_stage.rhai",
            stage("budgte: 3"),
            "stages.again: unknown key `budgte`",
        ),
        (
            "huge_stage.rhai",
            stage("budget: 1000000000000"),
            "from 1 to 1000000",
        ),
        (
            "huge_study.rhai",
            format!(
                "{head}fn objective(d, ctx) {{ d.k }}\n{}",
                tail.replace("budget: 2", "budget: 2000000")
            ),
            "`budget` must be an integer from 1 to 1000000",
        ),
    ] {
        let s = write(name, &body);
        let o = dir.join(format!("{name}-run"));
        let (code, _, err) = cli(&["run", &s, "--out", o.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(words), "{name}: {err}");
    }
}

#[test]
fn bench_takes_a_mode() {
    let h = repo().join("hands/paradigmatic20.toml");
    let run = |mode: &str| -> Value {
        let (code, out, err) = cli(&[
            "bench",
            h.to_str().unwrap(),
            "--grasp",
            "tips5",
            "--metric",
            "pgr",
            "--repeat",
            "1",
            "--mode",
            mode,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    // The reference case's two definitions: 29.86 (syngrasp) and 59.75 (consistent).
    let s = run("syngrasp")["results"][0]["value"].as_f64().unwrap();
    let c = run("consistent")["results"][0]["value"].as_f64().unwrap();
    assert!(
        (s - 29.86).abs() < 0.01 && (c - 59.75).abs() < 0.01,
        "{s} {c}"
    );
    let (code, _, _) = cli(&["bench", h.to_str().unwrap(), "--mode", "other"]);
    assert_eq!(code, 2);
}

#[test]
fn a_tiny_pcr_of_an_infeasible_grasp_is_not_labelled_ok() {
    // The five-fingertip reference case: PCR ≈ 0 because no internal force
    // keeps every contact constraint (pcr_margin says infeasible too).
    let h = repo().join("hands/paradigmatic20.toml");
    let (code, out, err) = cli(&[
        "eval",
        h.to_str().unwrap(),
        "--grasp",
        "tips5",
        "--metric",
        "pcr",
        "--metric",
        "pcr_margin",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let r = v["results"].as_array().unwrap();
    assert_eq!(r[1]["details"]["status"], "infeasible");
    // Not robust at all: 0, never the 1e-12 of its violation, so that a
    // study ranks it below every feasible grasp (found by the hostile
    // round: Spearman ranked such values by their last digits); 1/V is
    // kept in the details.
    assert_eq!(r[0]["value"].as_f64(), Some(0.0), "{}", r[0]);
    assert!(r[0]["details"]["v"].as_f64().unwrap() > 1e3, "{}", r[0]);
    assert_eq!(r[0]["details"]["status"], "infeasible", "{}", r[0]);
    assert_eq!(r[0]["details"]["all_constraints_hold"], false);
}

/// Found by the fuzz tests: a contact coordinate of 1e308 made q_eps and
/// force_closure spin forever on overflowed wrenches.
#[test]
fn a_contact_at_1e308_is_refused_not_a_hang() {
    let cases: Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("tests/reference/qeps/structured.json")).unwrap(),
    )
    .unwrap();
    let mut doc = cases["cases"][0]["inputs"].clone();
    doc["schema"] = "handopt-contacts/1".into();
    doc.as_object_mut().unwrap().remove("torque_scale");
    doc["contacts"][1]["p"][1] = 1e308.into();
    let p = temp_dir("far-contact").join("c.json");
    std::fs::write(&p, doc.to_string()).unwrap();
    let (code, _, err) = cli(&["eval", p.to_str().unwrap(), "--metric", "q_eps"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("contacts[1].p") && err.contains("char_length"),
        "{err}"
    );
}

/// `loop { a.push(1) }` ran 450 s to Rhai's array limit (each push re-checks
/// the size: quadratic); the limit is now 2^16 elements, reached in ~1.5 s.
#[test]
fn an_endless_array_push_stops_at_the_array_limit() {
    for (tag, body) in [
        ("push-top", "let a = [];\nloop { a.push(1); }\n".to_string()),
        (
            "push-objective",
            "let sp = design_space();\nsp.float(\"x\", 0.0, 1.0);\nfn objective(d, ctx) { let a = []; loop { a.push(d.x); } }\nstudy(#{ space: sp, objective: \"objective\", optimiser: grid(#{ points: 2 }), budget: 2 });\n".to_string(),
        ),
    ] {
        let s = temp_dir(tag).join("s.rhai");
        std::fs::write(&s, body).unwrap();
        let o = temp_dir(tag).join("run");
        let (code, _, err) = cli(&["run", s.to_str().unwrap(), "--out", o.to_str().unwrap()]);
        assert_eq!(code, 2, "{tag}: {err}");
        assert!(err.contains("s.rhai:") && err.contains("too large"), "{tag}: {err}");
    }
}

/// The bundled hand with `extra` more contacts on the power grasp (9 + extra).
fn power_with_more_contacts(extra: usize, tag: &str) -> String {
    // Palm points along the cylinder's top line, on its surface.
    let more: String = (0..extra)
        .map(|i| {
            let x = 0.005 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 };
            format!("  {{ palm_point_m = [{x}, 0.063, -0.012] }},\n")
        })
        .collect();
    let text = std::fs::read_to_string(hand()).unwrap().replace(
        "  { link = \"thumb_dip\", at = 0.548 },\n",
        &format!("  {{ link = \"thumb_dip\", at = 0.548 }},\n{more}"),
    );
    let p = temp_dir(tag).join("h.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// Exact PGR at 16 contacts grew past 3.3 GB for ~16 min,
/// and a refusal (100 contacts) aborted the other metrics of the same eval.
#[test]
fn a_pgr_search_over_budget_is_refused_with_an_estimate_and_other_metrics_still_run() {
    for (extra, words) in [
        (4, "1594323 combinations for 13 contacts"),
        (8, "43046721 combinations for 17 contacts"),
    ] {
        let f = power_with_more_contacts(extra, &format!("pgr-big-{extra}"));
        let (code, out, err) = cli(&[
            "eval",
            &f,
            "--grasp",
            "power",
            "--metric",
            "pgr",
            "--metric",
            "pgr_margin",
            "--metric",
            "q_eps",
        ]);
        assert_eq!(code, 0, "{out}{err}");
        let refused = out.lines().filter(|l| l.ends_with("refused")).count();
        assert_eq!(refused, 2, "{out}");
        assert!(
            out.lines()
                .any(|l| l.contains("q_eps") && l.ends_with("ok")),
            "{out}"
        );
        if extra == 4 {
            assert!(
                out.contains(words) && out.contains("max_combinations = 1594323"),
                "{out}"
            );
        } else {
            assert!(out.contains("at most 16 contacts"), "{out}");
        }
    }
    // The override lets it run (here: a small budget refuses the 9-contact grasp).
    let (code, out, _) = cli(&[
        "eval",
        &hand(),
        "--grasp",
        "power",
        "--metric",
        "pgr",
        "--set",
        "max_combinations=100",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["results"][0]["details"]["status"], "refused");
    assert!(
        v["results"][0]["details"]["reason"]
            .as_str()
            .unwrap()
            .contains("19683")
    );
    let (code, _, err) = cli(&[
        "eval",
        &hand(),
        "--metric",
        "pgr",
        "--set",
        "max_combinations=0",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("max_combinations") && err.contains("≥ 1"),
        "{err}"
    );
}

/// A refused metric inside a study is not a silent 0: the study stops (exit 2).
#[test]
fn a_refused_metric_stops_a_study() {
    let dir = temp_dir("refused-study");
    let script = dir.join("s.rhai");
    std::fs::write(
        &script,
        format!(
            r#"let hand = load_hand("{}");
let sp = design_space();
sp.float("k", 0.05, 0.1);
fn objective(d, ctx) {{ metric(ctx.hand, "power", "pgr", #{{ k_spring_nm_per_rad: d.k }}, #{{ max_combinations: 10 }}) }}
study(#{{ space: sp, objective: "objective", optimiser: grid(#{{ points: 2 }}), budget: 2, context: #{{ hand: hand }} }});
"#,
            hand()
        ),
    )
    .unwrap();
    let out = dir.join("run");
    let (code, o, err) = cli(&[
        "run",
        script.to_str().unwrap(),
        "--budget",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{o}{err}");
    assert!(
        err.contains("refused") && err.contains("max_combinations"),
        "{err}"
    );
}

/// A spring of 1e-20 N·m/rad (K_hand numerically
/// singular: PGR and the manipulability volume said `ok`) and a coupling of
/// 1e308 (a volume of 3.1e306 `ok`) are refused at the input with the
/// stated bounds, from a design file and from a script's design map alike.
#[test]
fn numerically_singular_designs_are_refused_at_the_input() {
    let dir = temp_dir("singular");
    let design = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let a16 = hand();
    let inspire = repo().join("hands/inspire_rh56.toml").display().to_string();
    for (file, d, words) in [
        (
            &a16,
            design("k.toml", "k_spring_nm_per_rad = 1e-20\n"),
            "0 (none) or 1e-6 ≤ k ≤ 1e12",
        ),
        (
            &inspire,
            design("c.toml", "c_index = 1e308\n"),
            "a coupling factor within ±100",
        ),
    ] {
        for metric in ["pgr", "manip_volume"] {
            let (code, _, err) = cli(&["eval", file, "--design", &d, "--metric", metric]);
            assert_eq!(code, 2, "{metric}: {err}");
            assert!(err.contains(words), "{metric}: {err}");
            assert!(err.contains(&d), "names the design file: {err}");
        }
    }
    // preload and simulate blame the design file too.
    let k = dir.join("k.toml").display().to_string();
    for cmd in ["preload", "simulate"] {
        let (code, _, err) = cli(&[cmd, &a16, "--design", &k, "--grasp", "pinch"]);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(err.contains(&k) && err.contains("1e-6 ≤ k"), "{cmd}: {err}");
    }
    // The smallest accepted spring still evaluates.
    let ok = design("k_ok.toml", "k_spring_nm_per_rad = 1e-6\n");
    let (code, _, err) = cli(&[
        "eval", &a16, "--design", &ok, "--grasp", "pinch", "--metric", "pcr",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run_script(
        "singular-script",
        &format!(
            "let h = load_hand({a16:?});\nmetric(h, \"pinch\", \"pcr\", #{{ k_spring_nm_per_rad: 1e-20 }});\n"
        ),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("1e-6 ≤ k"), "{err}");
}

/// An --out that is a file is refused before any work,
/// by `run`, `compare` and `simulate` alike, naming the option.
#[test]
fn an_out_path_that_is_a_file_is_refused_before_work() {
    let f = temp_dir("out-file").join("taken");
    std::fs::write(&f, "x").unwrap();
    let out = f.to_str().unwrap();
    for (args, words) in [
        (
            vec!["run", "tests/fixtures/quick_study.rhai", "--out", out],
            "a directory for the run",
        ),
        (
            vec!["compare", "scripts/compare_objectives.rhai", "--out", out],
            "a directory for the comparison",
        ),
        (
            vec![
                "simulate",
                "tests/fixtures/two_finger_pinch.toml",
                "--out",
                out,
            ],
            "a directory to write into",
        ),
    ] {
        let full: Vec<String> = args
            .iter()
            .map(|a| {
                if a.ends_with(".rhai") || a.ends_with(".toml") {
                    repo().join(a).display().to_string()
                } else {
                    a.to_string()
                }
            })
            .collect();
        let refs: Vec<&str> = full.iter().map(|s| s.as_str()).collect();
        let (code, _, err) = cli(&refs);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("--out") && err.contains(words),
            "{args:?}: {err}"
        );
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "x");
    }
}

/// Found by the study-map fuzz: a `finish` naming no function of the script
/// ran the whole study first and then failed with "Function not found" and
/// no position; it is refused before the run, like a misnamed objective.
#[test]
fn a_finish_naming_no_function_is_refused_before_the_run() {
    let (code, err) = run_script(
        "finish-missing",
        "let s = design_space();\ns.float(\"x\", 0.0, 1.0);\nfn objective(d, c) { d.x }\nstudy(#{ space: s, objective: \"objective\", optimiser: simulated_annealing(), budget: 3, finish: \"x\" });\n",
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("study finish \"x\" must name a function of two parameters"),
        "{err}"
    );
    assert!(!err.contains("evaluation 1/"), "the study ran first: {err}");
}

/// A design tool's error names the tool once: "preload: step: …", never
/// "preload: preload: step: …" (found by the hostile round).
#[test]
fn a_design_tool_error_names_the_tool_once() {
    let hand = repo().join("hands/anthropomorphic16.toml");
    let (code, err) = run_script(
        "tool-prefix",
        &format!(
            "let h = load_hand({:?});\npreload(h, #{{}}, #{{ step: 0.0 }});\n",
            hand.display().to_string()
        ),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("preload: step: a step in rad"), "{err}");
    assert!(!err.contains("preload: preload:"), "{err}");
}
