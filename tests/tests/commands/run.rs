//! `handopt run`: determinism across threads, interrupt and resume, script
//! errors, and the bundled scripts with small budgets.

use handopt_tests::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> String {
    repo()
        .join("tests/fixtures")
        .join(name)
        .display()
        .to_string()
}

fn script(name: &str) -> String {
    repo().join("scripts").join(name).display().to_string()
}

/// (x, values) of every trace line, as exact JSON text.
fn trace(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("trace.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            format!("{} {} {}", v["x"], v["values"], v["error"])
        })
        .collect()
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

fn run(args: &[&str]) -> (i32, String, String) {
    let mut a = vec!["run"];
    a.extend_from_slice(args);
    cli(&a)
}

fn out(tag: &str) -> PathBuf {
    temp_dir(tag).join("run")
}

#[test]
fn same_seed_gives_the_same_run_on_one_and_two_threads() {
    let (a, b) = (out("threads1"), out("threads2"));
    let s = fixture("quick_study.rhai");
    let (c1, _, e1) = run(&[
        &s,
        "--seed",
        "7",
        "--threads",
        "1",
        "--out",
        a.to_str().unwrap(),
    ]);
    let (c2, _, e2) = run(&[
        &s,
        "--seed",
        "7",
        "--threads",
        "2",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!((c1, c2), (0, 0), "{e1}\n{e2}");
    let (ta, tb) = (trace(&a), trace(&b));
    assert_eq!(ta.len(), 40);
    assert_eq!(ta, tb);
    assert_eq!(report(&a)["best"], report(&b)["best"]);
    // Another seed explores differently.
    let c = out("seed8");
    assert_eq!(run(&[&s, "--seed", "8", "--out", c.to_str().unwrap()]).0, 0);
    assert_ne!(trace(&c), ta);
    // The run directory has everything the README promises.
    for f in [
        "manifest.json",
        "trace.jsonl",
        "report.json",
        "convergence.svg",
        "best_report.svg",
    ] {
        assert!(a.join(f).exists(), "{f} missing");
    }
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["seed"], 7);
    assert_eq!(m["script_hash"].as_str().unwrap().len(), 16);
    assert!(
        m["inputs"][0]["path"]
            .as_str()
            .unwrap()
            .ends_with("anthropomorphic16.toml")
    );
    let r = report(&a);
    assert_eq!(r["termination"], "budget");
    assert_eq!(r["evaluations"], 40);
    let pcr = r["best"]["report"]["precision"].as_f64().unwrap();
    assert!((r["best"]["values"][0].as_f64().unwrap() + pcr).abs() < 1e-15);
}

#[test]
fn an_interrupted_run_resumes_bit_identically() {
    let s = fixture("quick_study.rhai");
    let whole = out("whole");
    assert_eq!(
        run(&[&s, "--seed", "3", "--out", whole.to_str().unwrap()]).0,
        0
    );
    let part = out("part");
    let (code, stdout, err) = run(&[
        &s,
        "--seed",
        "3",
        "--out",
        part.to_str().unwrap(),
        "--interrupt-after",
        "13",
    ]);
    // Interrupted and resumable: exit 130 (as run and compare both do),
    // the resume command printed and in the message.
    assert_eq!(code, 130, "{err}");
    assert!(stdout.contains("--resume"), "{stdout}");
    assert!(
        err.contains("interrupted: continue with handopt run --resume"),
        "{err}"
    );
    assert_eq!(report(&part)["termination"], "interrupted");
    let n = trace(&part).len();
    assert!((13..40).contains(&n), "{n} evaluations before the stop");
    // A second start in the same directory is refused; --resume continues.
    let (code, _, err) = run(&[&s, "--out", part.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("--resume"), "{err}");
    let (code, _, err) = run(&["--resume", part.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(trace(&part), trace(&whole));
    assert_eq!(report(&part)["best"], report(&whole)["best"]);
    assert_eq!(report(&part)["replayed"].as_u64().unwrap() as usize, n);
}

fn write_script(tag: &str, body: &str) -> String {
    let p = temp_dir(tag).join("study.rhai");
    std::fs::write(&p, body).unwrap();
    p.display().to_string()
}

const SPACE: &str = "let s = design_space();\ns.float(\"x\", 0.0, 1.0);\n";

#[test]
fn script_errors_exit_2_with_the_position() {
    let cases = [
        (
            "syntax",
            format!("{SPACE}let y = (1 + ;\n"),
            ":3:",
            "let y = (1 + ;",
        ),
        (
            "unknown_fn",
            format!(
                "{SPACE}fn objective(d, c) {{ frobnicate(d.x) }}\nstudy(#{{ space: s, objective: \"objective\", optimiser: simulated_annealing(), budget: 3 }});\n"
            ),
            ":3:",
            "frobnicate",
        ),
        (
            "wrong_type",
            format!("{SPACE}s.integer(\"n\", 1.5, 4, 1);\n"),
            ":3:",
            "integer",
        ),
        (
            "endless",
            format!(
                "{SPACE}fn objective(d, c) {{ let i = 0; loop {{ i += 1; }} }}\nstudy(#{{ space: s, objective: \"objective\", optimiser: simulated_annealing(), budget: 3 }});\n"
            ),
            ":3:",
            "operations",
        ),
    ];
    for (tag, body, at, what) in cases {
        let path = write_script(tag, &body);
        let dir = out(&format!("err-{tag}"));
        let (code, _, err) = run(&[&path, "--out", dir.to_str().unwrap()]);
        assert_eq!(code, 2, "{tag}: {err}");
        assert!(err.contains(&format!("study.rhai{at}")), "{tag}: {err}");
        assert!(
            err.to_lowercase().contains(&what.to_lowercase()),
            "{tag}: {err}"
        );
        assert!(err.contains('^'), "{tag}: no caret: {err}");
        assert!(
            !dir.join("trace.jsonl").exists(),
            "{tag}: a failed run left a trace"
        );
    }
}

#[test]
fn scripts_cannot_read_outside_their_directory_and_the_project() {
    let path = write_script("confined", "let h = load_hand(\"/etc/passwd\");\n");
    let (code, _, err) = run(&[&path]);
    assert_eq!(code, 2);
    assert!(err.contains("may only read files below"), "{err}");
    // A script at its project's root names that folder once.
    let dir = temp_dir("confined-root");
    std::fs::create_dir(dir.join(".git")).unwrap();
    std::fs::write(dir.join("s.rhai"), "let h = load_hand(\"/etc/passwd\");\n").unwrap();
    let (code, _, err) = run(&[dir.join("s.rhai").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    let below = err.split("may only read files below ").nth(1).unwrap_or("");
    assert!(!below.contains(" or "), "{err}");
}

#[test]
fn an_impossible_grid_is_refused_with_its_size() {
    let body = "let s = design_space();\nfor i in 0..15 { s.integer(\"r\" + i, 5, 9, 1); }\nfn objective(d, c) { 0.0 }\nstudy(#{ space: s, objective: \"objective\", optimiser: grid(), budget: 10 });\n";
    let path = write_script("grid", body);
    let (code, _, err) = run(&[&path, "--out", out("grid").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("3.052e10") && err.contains("max_points"),
        "{err}"
    );
}

#[test]
fn article_step1_runs_with_a_small_budget() {
    let dir = out("step1");
    let (code, stdout, err) = run(&[
        &script("article_step1.rhai"),
        "--seed",
        "1",
        "--budget",
        "6",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("best cv_pgr"), "{stdout}");
    // The trace, record by record (without the timings), equals the one the
    // tree before the study library (commit 9099195) wrote for
    // the same command: tests/fixtures/golden/. The 40-design trace was
    // compared alike when the fixture was made.
    let golden = std::fs::read_to_string(
        repo().join("tests/fixtures/golden/article_step1_seed1_budget6.jsonl"),
    )
    .unwrap();
    let trace = std::fs::read_to_string(dir.join("trace.jsonl")).unwrap();
    let records = |text: &str| -> Vec<serde_json::Value> {
        text.lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                v.as_object_mut().unwrap().remove("seconds");
                v
            })
            .collect()
    };
    assert_eq!(records(&trace), records(&golden));
    let r = report(&dir);
    assert_eq!(r["evaluations"], 6);
    let best = &r["best"];
    for g in ["power", "cylindrical", "precision", "pinch"] {
        assert!(best["report"][g].as_f64().unwrap() > 0.0, "{g}: {best}");
    }
    for (k, v) in best["design"].as_object().unwrap() {
        let v = v.as_f64().unwrap();
        if k.starts_with("r_") {
            assert!(v.fract() == 0.0 && (5.0..=9.0).contains(&v), "{k} = {v}");
        } else {
            assert!((0.05..=0.10).contains(&v), "{k} = {v}");
        }
    }
}

#[test]
fn sensitivity_sweeps_every_variable_and_shows_the_transmission_matters() {
    let dir = out("sensitivity");
    let (code, _, err) = run(&[&script("sensitivity.rhai"), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(report(&dir)["termination"], "finished");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sensitivity.json")).unwrap())
            .unwrap();
    let vars = s["variables"].as_object().unwrap();
    assert_eq!(vars.len(), 16);
    // The spring stiffness moves the power grasp's PGR by more than 10 %.
    let k = vars["k_spring_nm_per_rad"].as_array().unwrap();
    let power: Vec<f64> = k
        .iter()
        .map(|p| p["report"]["power"].as_f64().unwrap())
        .collect();
    let (lo, hi) = power
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
    assert!(hi > 1.1 * lo, "power PGR over the spring range: {power:?}");
    // So does the thumb's MCP pulley.
    let r = vars["r_tmcp_mm"].as_array().unwrap();
    assert_eq!(r.len(), 5);
    let p5 = r[0]["report"]["power"].as_f64().unwrap();
    let p9 = r[4]["report"]["power"].as_f64().unwrap();
    assert!((p9 - p5).abs() > 0.05 * p5, "{p5} vs {p9}");
    assert!(dir.join("sensitivity.svg").exists());
}

#[test]
fn weighted_and_pareto_scripts_run() {
    let dir = out("weighted");
    let (code, _, err) = run(&[
        &script("weighted.rhai"),
        "--budget",
        "12",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let r = report(&dir);
    let score = r["best"]["report"]["score"].as_f64().unwrap();
    assert!((r["best"]["values"][0].as_f64().unwrap() + score).abs() < 1e-12);
    let dir = out("pareto");
    let (code, _, err) = run(&[
        &script("pareto.rhai"),
        "--budget",
        "48",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let front = report(&dir)["pareto_front"].as_array().unwrap().clone();
    assert!(!front.is_empty());
    let vals: Vec<(f64, f64)> = front
        .iter()
        .map(|p| {
            (
                p["values"][0].as_f64().unwrap(),
                p["values"][1].as_f64().unwrap(),
            )
        })
        .collect();
    for a in &vals {
        for b in &vals {
            assert!(
                !(b.0 <= a.0 && b.1 <= a.1 && (b.0 < a.0 || b.1 < a.1)),
                "{b:?} dominates {a:?}"
            );
        }
    }
    assert!(dir.join("pareto.svg").exists());
}

#[test]
fn the_inspire_coupling_study_runs_on_the_urdf_hand() {
    let dir = out("inspire");
    let (code, _, err) = run(&[
        &script("inspire_coupling.rhai"),
        "--budget",
        "24",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let r = report(&dir);
    let best = &r["best"];
    let (p, q) = (
        best["report"]["precision"].as_f64().unwrap(),
        best["report"]["pinch"].as_f64().unwrap(),
    );
    // The objective is the smaller PGR, negated; the URDF's own ratios give
    // 0.3004 (precision) and 0.8871 (pinch), and the search starts anywhere.
    assert!((best["values"][0].as_f64().unwrap() + p.min(q)).abs() < 1e-12);
    assert!(p > 0.25 && q > 0.8, "{p} {q}");
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        md.contains("| URDF (Inspire RH56) | 1.06 | 1.06 | 1.33 | 0.67 | 0.3004 | 0.8871 |"),
        "{md}"
    );
}

#[test]
fn argmin_solvers_run_through_the_adapter_deterministically() {
    let s = fixture("quick_swarm.rhai");
    let (a, b) = (out("swarm1"), out("swarm2"));
    let (c1, _, e1) = run(&[&s, "--threads", "1", "--out", a.to_str().unwrap()]);
    let (c2, _, e2) = run(&[&s, "--threads", "2", "--out", b.to_str().unwrap()]);
    assert_eq!((c1, c2), (0, 0), "{e1}\n{e2}");
    assert_eq!(trace(&a), trace(&b));
    assert_eq!(trace(&a).len(), 40);
    let r = report(&a);
    assert!(r["best"]["report"]["precision"].as_f64().unwrap() > 0.0);
    // Every proposal is a design of the space (integers on their lattice).
    for line in std::fs::read_to_string(a.join("trace.jsonl"))
        .unwrap()
        .lines()
    {
        let v: Value = serde_json::from_str(line).unwrap();
        for (k, x) in v["design"].as_object().unwrap() {
            let x = x.as_f64().unwrap();
            if k.ends_with("_mm") {
                assert!(x.fract() == 0.0 && (5.0..=9.0).contains(&x), "{k} = {x}");
            }
        }
    }
}

#[test]
fn the_editor_definitions_declare_every_script_function() {
    let defs = std::fs::read_to_string(repo().join("scripts/handopt.d.rhai")).unwrap();
    let (code, listed, _) = cli(&["script-functions"]);
    assert_eq!(code, 0);
    let mut n = 0;
    for sig in listed.lines() {
        let name = sig.split('(').next().unwrap();
        let decl = match name.strip_prefix("get$") {
            Some(p) => format!("fn get {p}("),
            None => format!("fn {name}("),
        };
        let arity = sig.matches("_:").count();
        let params = |l: &str| {
            let inner = &l[l.find('(').unwrap() + 1..l.find(')').unwrap()];
            if inner.trim().is_empty() {
                0
            } else {
                inner.split(',').count()
            }
        };
        let declared = defs
            .lines()
            .any(|l| l.starts_with(&decl) && params(l) == arity);
        assert!(declared, "{sig} is not declared in scripts/handopt.d.rhai");
        n += 1;
    }
    assert!(n >= 30, "only {n} functions listed");
}

/// A copy of the quick study and the hand it loads, in a fresh directory the
/// test may edit.
fn editable_study(tag: &str) -> (PathBuf, PathBuf) {
    let d = temp_dir(tag);
    let hand = d.join("hand.toml");
    std::fs::copy(repo().join("hands/anthropomorphic16.toml"), &hand).unwrap();
    let s = std::fs::read_to_string(repo().join("tests/fixtures/quick_study.rhai"))
        .unwrap()
        .replace("../../hands/anthropomorphic16.toml", "hand.toml");
    let script = d.join("study.rhai");
    std::fs::write(&script, s).unwrap();
    (script, hand)
}

#[test]
fn a_resume_after_a_crash_mid_line_continues_and_changed_inputs_are_refused() {
    let (s, hand) = editable_study("crash");
    let s = s.to_str().unwrap();
    let whole = out("crash-whole");
    assert_eq!(
        run(&[s, "--seed", "4", "--out", whole.to_str().unwrap()]).0,
        0
    );
    let part = out("crash-part");
    let args = [
        s,
        "--seed",
        "4",
        "--out",
        part.to_str().unwrap(),
        "--interrupt-after",
        "9",
    ];
    assert_eq!(run(&args).0, 130);
    // SIGKILL in the middle of a write: the last line is cut.
    let t = part.join("trace.jsonl");
    let text = std::fs::read_to_string(&t).unwrap();
    let last = text.trim_end().rsplit('\n').next().unwrap().to_string();
    let cut = &text[..text.len() - last.len() / 2 - 1];
    std::fs::write(&t, cut).unwrap();
    // Resuming names no script; with one it is refused.
    let (code, _, err) = run(&[s, "--resume", part.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("either a script or --resume"), "{err}");
    // An edited hand file is refused by name.
    let original = std::fs::read_to_string(&hand).unwrap();
    std::fs::write(&hand, format!("{original}\n# edited\n")).unwrap();
    let (code, _, err) = run(&["--resume", part.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("hand.toml") && err.contains("changed since the run started"),
        "{err}"
    );
    std::fs::write(&hand, original).unwrap();
    let (code, _, err) = run(&["--resume", part.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(trace(&part), trace(&whole));
    assert_eq!(report(&part)["schema"], "handopt-run/1");
}

#[test]
fn a_script_passes_the_documented_pgr_search_grammar() {
    let s = write_script(
        "rhai-search",
        r#"let hand = load_hand("../../../hands/paradigmatic20.toml");
let s = design_space();
s.choice("k", [0.0, 0.1, 0.2]);
fn objective(d, ctx) {
    let exact = metric(ctx.hand, "tips5", "pgr", #{});
    let h1 = metric(ctx.hand, "tips5", "pgr", #{}, #{ pgr_search: "h1:" + d.k });
    let h4 = metric(ctx.hand, "tips5", "pgr", #{}, #{ pgr_search: "h3:2" });
    #{ value: exact - h1, report: #{ exact: exact, h1: h1, h4: h4 } }
}
study(#{ space: s, objective: "objective", optimiser: grid(), budget: 3, context: #{ hand: hand } });
"#,
    );
    let o = out("rhai-search");
    let (code, _, err) = run(&[&s, "--out", o.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let r = report(&o);
    assert_eq!(r["failures"], 0, "{r}");
    let rep = &r["best"]["report"];
    let (exact, h1, h4) = (
        rep["exact"].as_f64().unwrap(),
        rep["h1"].as_f64().unwrap(),
        rep["h4"].as_f64().unwrap(),
    );
    assert!(
        h1 <= exact * (1.0 + 1e-12) && h4 <= exact * (1.0 + 1e-12) && h4 > 0.0,
        "{rep}"
    );
    // A key the metric does not read is refused from a script too.
    let bad = write_script(
        "rhai-badkey",
        r#"let hand = load_hand("../../../hands/paradigmatic20.toml");
let s = design_space();
s.float("x", 0.0, 1.0);
fn objective(d, ctx) { metric(ctx.hand, "tips5", "pcr", #{}, #{ pgr_search: "h4:1" }) }
study(#{ space: s, objective: "objective", optimiser: grid(#{ points: 2 }), budget: 2, context: #{ hand: hand } });
"#,
    );
    let o = out("rhai-badkey");
    // …as a script bug (the same for every design): exit 2 with the position.
    let (code, _, err) = run(&[&bad, "--out", o.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pgr_search") && err.contains(":4:"), "{err}");
}

#[test]
fn the_article_pipeline_runs_steps_1_and_2_and_the_table_iv_design() {
    let o = out("article");
    let (code, _, err) = run(&[
        &script("article.rhai"),
        "--budget",
        "16",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let r = report(&o);
    let step2 = &r["finish"]["step2"];
    assert_eq!(step2["method"], "qp");
    let theta = step2["theta0"].as_object().unwrap();
    assert_eq!(theta.len(), 15);
    for (k, v) in theta {
        let v = v.as_f64().unwrap();
        assert!(
            (0.0..=0.8).contains(&v) && (v * 100.0 - (v * 100.0).round()).abs() < 1e-9,
            "{k} = {v}"
        );
    }
    assert!(step2["objective"].as_f64().unwrap() > 0.0);
    assert_eq!(step2["per_grasp"].as_array().unwrap().len(), 5);
    let md = std::fs::read_to_string(o.join("report.md")).unwrap();
    assert!(
        md.contains("| pulley radius (mm) |") && md.contains("| pre-load θ0 (rad) |"),
        "{md}"
    );
    // The validation step: both designs closed in the physics engine
    // (Rhai `simulate`), their mean force-weighted Q_eps in the report.
    assert!(
        md.contains("## Validation: closing simulations at 10 N per tendon"),
        "{md}"
    );
    let v = r["finish"]["validation"].as_array().unwrap();
    assert_eq!(v.len(), 2);
    assert!(
        v.iter()
            .all(|x| x.as_f64().is_some_and(|x| x.is_finite() && x >= 0.0))
    );
    // A 3-D view of each design's closings beside the report, linked
    // from it; report.json names them with their sizes (the text is beside).
    for (name, label) in [
        (
            "view_table3.html",
            "[PGR design (Table III)](view_table3.html)",
        ),
        (
            "view_table4.html",
            "[unbalanced torque (Table IV)](view_table4.html)",
        ),
    ] {
        let page = std::fs::read_to_string(o.join(name)).unwrap();
        assert!(md.contains(label), "{md}");
        assert!(page.contains(r#""schema":"handopt-view/1""#), "{name}");
        assert_eq!(
            r["finish"]["files"][name]["bytes"].as_u64(),
            Some(page.len() as u64)
        );
        let frames = page.matches(r#"{"t":"#).count();
        assert!(
            frames > 5 * 2,
            "{name}: {frames} frames: the closings play back"
        );
    }
    // The same pre-loads as `handopt preload` on the best design.
    let best = &r["best"]["design"];
    let mut design = String::new();
    for (k, v) in best.as_object().unwrap() {
        let v = v.as_f64().unwrap();
        if let Some(j) = k.strip_suffix("_mm") {
            design.push_str(&format!("{j}_m = {}\n", v / 1000.0));
        } else {
            design.push_str(&format!("{k} = {v}\n"));
        }
    }
    let d = temp_dir("article-design").join("best.toml");
    std::fs::write(&d, design).unwrap();
    let hand = repo().join("hands/anthropomorphic16.toml");
    let mut args = vec![
        "preload",
        hand.to_str().unwrap(),
        "--design",
        d.to_str().unwrap(),
        "--json",
    ];
    for g in ["power", "cylindrical", "precision", "pinch", "oblique"] {
        args.extend(["--grasp", g]);
    }
    let (code, stdout, err) = cli(&args);
    assert_eq!(code, 0, "{err}");
    let direct: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(direct["theta0"], step2["theta0"]);
    // Table IV in the same command: the stage is an ordinary run of its own,
    // whose best design the finish step tabulates.
    let st = report(&o.join("stages/table4"));
    assert_eq!(st["evaluations"], 16);
    assert_eq!(st["objectives"][0], "unbalanced_torque_nm");
    assert_eq!(r["finish"]["table4"]["design"], st["best"]["design"]);
    let q4 = r["finish"]["table4"]["preload"]["objective"]
        .as_f64()
        .unwrap();
    assert!((q4 - st["best"]["values"][0].as_f64().unwrap()).abs() < 1e-12);
    assert!(
        md.contains("## Table IV") && md.contains("## Table III"),
        "{md}"
    );
    // Resuming a finished run keeps the finished stage (its trace is not redone).
    let before = std::fs::read_to_string(o.join("stages/table4/trace.jsonl")).unwrap();
    let (code, _, err) = run(&["--resume", o.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read_to_string(o.join("stages/table4/trace.jsonl")).unwrap(),
        before
    );
    let again = report(&o);
    assert_eq!(
        again["finish"]["table4"]["design"],
        r["finish"]["table4"]["design"]
    );
    assert_eq!(
        again["finish"]["table4"]["preload"]["theta0"],
        r["finish"]["table4"]["preload"]["theta0"]
    );
    // The stage alone, as an ordinary run: the same design.
    let o1 = out("article-stage");
    let (code, _, err) = run(&[
        &script("article.rhai"),
        "--unit",
        "table4",
        "--budget",
        "16",
        "--out",
        o1.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(report(&o1)["best"], st["best"]);
    // Table IV alone: the unbalanced torque as the objective, pre-loads solved inside.
    let o4 = out("table4");
    let (code, _, err) = run(&[
        &script("article_table4.rhai"),
        "--budget",
        "24",
        "--out",
        o4.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let r4 = report(&o4);
    let q = r4["best"]["values"][0].as_f64().unwrap();
    assert!((q - r4["finish"]["preload"]["objective"].as_f64().unwrap()).abs() < 1e-12);
    assert!(
        std::fs::read_to_string(o4.join("report.md"))
            .unwrap()
            .contains("Table IV")
    );
}

#[test]
fn stages_run_after_the_study_and_not_after_an_interrupted_one() {
    let body = |stage_fn: &str| {
        format!(
            r#"let hand = load_hand("../../../hands/anthropomorphic16.toml");
let s = design_space();
s.float("k", 0.05, 0.10);
fn pcr(d, ctx) {{ metric(ctx.hand, "pinch", "pcr", #{{ k_spring_nm_per_rad: d.k }}) }}
fn torque(d, ctx) {{ metric(ctx.hand, "pinch", "unbalanced_torque", #{{ k_spring_nm_per_rad: d.k }}) }}
fn finish(best, ctx) {{ #{{ main: best.k, other: ctx.stages.other.k }} }}
study(#{{ space: s, objective: "pcr", optimiser: grid(#{{ points: 6, batch: 2 }}), budget: 6,
  context: #{{ hand: hand }}, stages: #{{ other: #{{ objective: "{stage_fn}", budget: 4 }} }}, finish: "finish" }});
"#
        )
    };
    let s = write_script("stages", &body("torque"));
    let o = out("stages");
    let (code, _, err) = run(&[&s, "--out", o.to_str().unwrap(), "--interrupt-after", "2"]);
    assert_eq!(code, 130, "{err}");
    assert!(
        !o.join("stages").exists(),
        "an interrupted study runs no stage"
    );
    assert!(report(&o)["finish"].is_null());
    let (code, _, err) = run(&["--resume", o.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let st = report(&o.join("stages/other"));
    assert_eq!(st["evaluations"], 4);
    let r = report(&o);
    assert_eq!(r["finish"]["other"], st["best"]["design"]["k"]);
    assert_eq!(r["finish"]["main"], r["best"]["design"]["k"]);
    // A stage naming a missing function is refused before anything runs.
    let bad = write_script("stages-bad", &body("nope"));
    let (code, _, err) = run(&[&bad, "--out", out("stages-bad").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("stage other") && err.contains("\"nope\""),
        "{err}"
    );
}

/// The study statistics from a script, against the numbers the core's own
/// tests check: the partial ρ given a confounder, its cluster interval,
/// its permutation p, Holm's adjustment and the constant test; bad input
/// refused by name.
#[test]
fn scripts_reach_the_partial_spearman_and_holm() {
    let body = r#"
let z = []; let x = []; let y = []; let c = [];
for k in 0..24 { let v = k.to_float(); z.push(v); x.push(v + 5.0 * sin(v * 1.3)); y.push(v + 5.0 * cos(v * 0.7)); c.push(k / 2); }
let r = partial_spearman(x, y, z);
if type_of(r) != "f64" || r.abs() > 0.6 { throw `partial ρ ${r}`; }
let ci = partial_spearman_ci(x, y, z, c, 500, 1);
if !(ci[0] < r && r < ci[1]) { throw `interval ${ci} around ${r}`; }
let p = partial_spearman_p(x, y, z, 199, 1);
if !(p > 0.0 && p <= 1.0) { throw `p ${p}`; }
let h = holm([0.01, 0.04, 0.03, 0.005]);
if (h[0] - 0.03).abs() > 1e-12 || (h[1] - 0.06).abs() > 1e-12 || (h[3] - 0.02).abs() > 1e-12 { throw `holm ${h}`; }
if !is_constant([0.7, 0.7 * (1.0 + 1e-11)]) || is_constant([0.7, 0.71]) { throw "is_constant"; }
if partial_spearman(z, z, z) != () { throw "a function of z has no partial ρ"; }
let s = design_space();
s.float("x", 0.0, 1.0);
fn o(d, ctx) { d.x }
study(#{ space: s, objective: "o", optimiser: random_sample(), budget: 2 });
"#;
    let (code, err) = run_script("partial-spearman", body);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run_script(
        "partial-spearman-bad",
        "partial_spearman([1.0, 2.0], [1.0], [1.0, 2.0]);\n",
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("partial_spearman: arrays of one length, got 2, 1 and 2"),
        "{err}"
    );
    let (code, err) = run_script("holm-bad", "holm([0.5, 1.5]);\n");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("holm: p-values from 0 to 1"), "{err}");
}

/// A Latin hypercube study: every variable's range holds one design per
/// stratum, and its shards, merged, are the unsharded run's designs, best
/// and `finish` (the plan is drawn whole from the seed); a shard runs no
/// `finish` of its own (it would see its part only).
#[test]
fn a_latin_hypercube_study_shards_and_merges_to_the_whole() {
    let dir = temp_dir("lhs-study");
    let script = dir.join("s.rhai");
    std::fs::write(
        &script,
        "let s = design_space();\ns.float(\"x\", 0.0, 1.0);\ns.float(\"y\", 0.0, 1.0);\nfn o(d, c) { (d.x - 0.3) * (d.x - 0.3) + d.y }\nfn f(b, c) { #{ markdown: \"evaluations \" + c.evaluations.len() } }\nstudy(#{ space: s, objective: \"o\", optimiser: latin_hypercube(#{ n: 7, batch: 3 }), budget: 7, finish: \"f\" });\n",
    )
    .unwrap();
    let run = |extra: &[&str], out: &str| {
        let out = dir.join(out);
        let mut args = vec!["run", script.to_str().unwrap()];
        args.extend(extra);
        args.extend(["--out", out.to_str().unwrap()]);
        let (code, _, err) = cli(&args);
        assert_eq!(code, 0, "{err}");
        out
    };
    let designs = |d: &Path| -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = std::fs::read_to_string(d.join("trace.jsonl"))
            .unwrap()
            .lines()
            .map(|l| {
                let r: Value = serde_json::from_str(l).unwrap();
                (r["x"][0].as_f64().unwrap(), r["x"][1].as_f64().unwrap())
            })
            .collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    };
    let whole = run(&[], "whole");
    let all = designs(&whole);
    assert_eq!(all.len(), 7);
    for axis in [0, 1] {
        let mut strata: Vec<usize> = all
            .iter()
            .map(|p| ((if axis == 0 { p.0 } else { p.1 }) * 7.0) as usize)
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..7).collect::<Vec<_>>(), "axis {axis}");
    }
    let (s0, s1) = (
        run(&["--shard", "0/2"], "s0"),
        run(&["--shard", "1/2"], "s1"),
    );
    let merged = dir.join("merged");
    let (code, _, err) = cli(&[
        "run",
        "--merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(designs(&merged), all);
    let best = |d: &Path| {
        let r: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
        r["best"].clone()
    };
    assert_eq!(best(&merged), best(&whole));
    let md = |d: &Path| std::fs::read_to_string(d.join("report.md")).ok();
    assert_eq!(md(&whole).as_deref(), Some("evaluations 7"));
    assert_eq!(md(&merged), md(&whole));
    assert_eq!(md(&s0), None);
    assert_eq!(md(&s1), None);
}
