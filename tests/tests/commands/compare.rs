//! `handopt compare`: the table's structure, cross-scores equal to a direct
//! `handopt eval`, sharded runs merged equal to an unsharded one, and the
//! refusals of bad input.

use handopt_tests::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A small comparison on the bundled hand: two objectives, two fast grasps.
fn small_script(tag: &str, body_tail: &str) -> PathBuf {
    let dir = temp_dir(tag);
    let p = dir.join("cmp.rhai");
    let hand = repo().join("hands/anthropomorphic16.toml");
    std::fs::write(
        &p,
        format!(
            r#"fn grasps() {{ ["precision", "pinch"] }}
let hand = load_hand("{}");
let space = design_space();
space.integer("r_imcp_mm", 5, 9, 1);
space.integer("r_ipip_mm", 5, 9, 1);
space.float("k_spring_nm_per_rad", 0.05, 0.10);
fn hand_design(d) {{ #{{ r_imcp_m: d.r_imcp_mm / 1000.0, r_ipip_m: d.r_ipip_mm / 1000.0, k_spring_nm_per_rad: d.k_spring_nm_per_rad }} }}
fn to_hand(d, ctx) {{ hand_design(d) }}
fn pgrs(d, ctx) {{ let p = hand_design(d); grasps().map(|g| metric(ctx.hand, g, "pgr_margin", p)) }}
fn cv_pgr(d, ctx) {{ cv(pgrs(d, ctx)) }}
fn mean_pgr(d, ctx) {{ -mean(pgrs(d, ctx)) }}
{body_tail}"#,
            hand.display()
        ),
    )
    .unwrap();
    p
}

const COMPARE: &str = r#"compare(#{ space: space, objectives: #{ cv_pgr: "cv_pgr", mean_pgr: "mean_pgr" },
  optimiser: simulated_annealing(#{ batch: 4, init: 4 }), budget: 8, context: #{ hand: hand },
  hand: hand, grasps: grasps(), hand_design: "to_hand" });
"#;

/// A directory copied with everything below it.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// compare.json without the timings.
fn untimed(mut v: Value) -> Value {
    for o in v["objectives"].as_array_mut().unwrap() {
        o.as_object_mut().unwrap().remove("seconds");
        for u in o["units"].as_array_mut().unwrap() {
            u.as_object_mut().unwrap().remove("seconds");
        }
    }
    v
}

#[test]
fn compare_prints_the_table_and_cross_scores_equal_a_direct_eval() {
    let s = small_script("compare-main", COMPARE);
    let out = s.parent().unwrap().join("out");
    let (code, o, err) = cli(&[
        "compare",
        s.to_str().unwrap(),
        "--seeds",
        "1,2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(o.contains("| objective | cv_pgr_margin |"), "{o}");
    assert!(o.lines().any(|l| l.starts_with("| cv_pgr |")), "{o}");
    assert!(o.lines().any(|l| l.starts_with("| mean_pgr |")), "{o}");
    for f in [
        "compare.json",
        "compare.csv",
        "report.md",
        "convergence.svg",
        "panel.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4, "{csv}");
    let doc = json(&out.join("compare.json"));
    let objs = doc["objectives"].as_array().unwrap();
    assert_eq!(objs.len(), 2);
    for o in objs {
        assert_eq!(o["units"].as_array().unwrap().len(), 2);
        assert_eq!(o["evaluations"], 8.0);
    }
    // Every unit is an ordinary run directory.
    for u in [
        "cv_pgr-seed1",
        "cv_pgr-seed2",
        "mean_pgr-seed1",
        "mean_pgr-seed2",
    ] {
        let r = json(&out.join("units").join(u).join("report.json"));
        assert_eq!(r["evaluations"], 8, "{u}");
    }
    // The cross-score of a best design equals handopt eval of that design.
    let unit = &objs[0]["units"][0];
    let d = &unit["design"];
    let design = out.join("d.toml");
    std::fs::write(
        &design,
        format!(
            "r_imcp_m = {}\nr_ipip_m = {}\nk_spring_nm_per_rad = {}\n",
            d["r_imcp_mm"].as_f64().unwrap() / 1000.0,
            d["r_ipip_mm"].as_f64().unwrap() / 1000.0,
            d["k_spring_nm_per_rad"].as_f64().unwrap()
        ),
    )
    .unwrap();
    let hand = repo().join("hands/anthropomorphic16.toml");
    let (code, o, err) = cli(&[
        "eval",
        hand.to_str().unwrap(),
        "--grasp",
        "pinch",
        "--metric",
        "pgr_margin",
        "--metric",
        "q_eps",
        "--design",
        design.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let e: Value = serde_json::from_str(&o).unwrap();
    let direct = e["results"][0]["value"].as_f64().unwrap();
    let panel = unit["panel"]["pgr_margin.pinch"].as_f64().unwrap();
    assert!(
        (direct - panel).abs() <= 1e-12 * direct.abs(),
        "{direct} vs {panel}"
    );
    assert_eq!(
        e["results"][1]["value"].as_f64().unwrap(),
        unit["panel"]["q_eps.pinch"].as_f64().unwrap()
    );
    // The best value of the cv_pgr unit is the CV of its panel's PGRs.
    let (a, b) = (
        unit["panel"]["pgr_margin.precision"].as_f64().unwrap(),
        unit["panel"]["pgr_margin.pinch"].as_f64().unwrap(),
    );
    let m = 0.5 * (a + b);
    let cv = (0.5 * ((a - m).powi(2) + (b - m).powi(2))).sqrt() / m;
    assert!(
        (unit["best_value"].as_f64().unwrap() - cv).abs() < 1e-12,
        "{unit}"
    );
    // Rerunning the same command keeps the finished units and gives the same tables.
    let before = untimed(doc.clone());
    let (code, _, err) = cli(&[
        "compare",
        s.to_str().unwrap(),
        "--seeds",
        "1,2",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(untimed(json(&out.join("compare.json"))), before);
}

#[test]
fn merged_shards_equal_the_unsharded_run_and_bad_merges_are_named() {
    let s = small_script("compare-shards", COMPARE);
    let base = s.parent().unwrap().to_path_buf();
    let whole = base.join("whole");
    let (code, _, err) = cli(&[
        "compare",
        s.to_str().unwrap(),
        "--seeds",
        "1,2",
        "--out",
        whole.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let shard = |k: usize, n: usize| {
        let d = base.join(format!("shard{k}of{n}"));
        let (code, o, err) = cli(&[
            "compare",
            s.to_str().unwrap(),
            "--seeds",
            "1,2",
            "--shard",
            &format!("{k}/{n}"),
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        assert!(o.contains(&format!("shard {k}/{n}")), "{o}");
        d
    };
    let (s0, s1, s2) = (shard(0, 3), shard(1, 3), shard(2, 3));
    let merged = base.join("merged");
    let (code, _, err) = cli(&[
        "compare",
        "--merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        untimed(json(&merged.join("compare.json"))),
        untimed(json(&whole.join("compare.json")))
    );
    // A job array larger than the comparison (5 tasks, 4 units): the last
    // shard is empty, still written, and the merge takes it.
    let five: Vec<PathBuf> = (0..5).map(|k| shard(k, 5)).collect();
    let empty: Value = json(&five[4].join("shard.json"));
    assert_eq!(empty["units"].as_array().map(Vec::len), Some(0), "{empty}");
    let merged5 = base.join("merged5");
    let mut args = vec!["compare", "--merge"];
    args.extend(five.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", merged5.to_str().unwrap()]);
    let (code, _, err) = cli(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        untimed(json(&merged5.join("compare.json"))),
        untimed(json(&whole.join("compare.json")))
    );
    // A unit whose trace was emptied after it ran: the merge names the
    // trace instead of writing tables without its curve.
    let cut = base.join("shard0of5-cut");
    copy_tree(&five[0], &cut);
    let unit = std::fs::read_dir(cut.join("units"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::write(unit.join("trace.jsonl"), "").unwrap();
    let mut args = vec!["compare", "--merge", cut.to_str().unwrap()];
    args.extend(five[1..].iter().map(|d| d.to_str().unwrap()));
    let (code, _, err) = cli(&args);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("trace.jsonl") && err.contains("cut or emptied"),
        "{err}"
    );
    // A missing shard names the units it held; a duplicated one the two places.
    let (code, _, err) = cli(&[
        "compare",
        "--merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("missing units") && err.contains("mean_pgr-seed1"),
        "{err}"
    );
    let (code, _, err) = cli(&[
        "compare",
        "--merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        s0.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("in two shards"), "{err}");
    // Shards of another budget are another comparison.
    let other = base.join("other");
    let (code, _, err) = cli(&[
        "compare",
        s.to_str().unwrap(),
        "--seeds",
        "1,2",
        "--budget",
        "4",
        "--shard",
        "1/3",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = cli(&[
        "compare",
        "--merge",
        s0.to_str().unwrap(),
        other.to_str().unwrap(),
        s2.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("different comparisons"), "{err}");
    // A script edited after the shards ran is refused at merge.
    let text = std::fs::read_to_string(&s).unwrap();
    std::fs::write(&s, format!("{text}\n// edited\n")).unwrap();
    let (code, _, err) = cli(&[
        "compare",
        "--merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        "--out",
        base.join("merged2").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("changed since the shards ran"), "{err}");
}

#[test]
fn compare_refuses_bad_input_by_name() {
    let s = small_script("compare-bad", COMPARE);
    let sp = s.to_str().unwrap();
    for (args, words) in [
        (vec!["--seeds", "1,1"], "1 repeats"),
        (vec!["--seeds", "1,x"], "whole numbers"),
        (vec!["--budget", "0"], "1 to 1000000 evaluations"),
        (vec!["--shard", "3/3"], "0 ≤ K < N"),
        (vec!["--shard", "1"], "K/N"),
    ] {
        let mut a = vec!["compare", sp];
        a.extend(args.iter());
        let (code, _, err) = cli(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(words), "{args:?}: {err}");
    }
    // Another budget or another script into a directory
    // that holds a comparison's units is refused, naming what changed (the
    // old units were reported "done in 0.0 s" under the new script).
    let out = s.parent().unwrap().join("stale");
    let run = |script: &str, budget: &str| {
        cli(&[
            "compare",
            script,
            "--seeds",
            "1",
            "--budget",
            budget,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    assert_eq!(run(sp, "4").0, 0);
    let (code, _, err) = run(sp, "6");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("budget 4 then, 6 now") && err.contains("units/"),
        "{err}"
    );
    let edited = s.with_file_name("edited.rhai");
    std::fs::write(
        &edited,
        std::fs::read_to_string(&s).unwrap() + "\n// edited\n",
    )
    .unwrap();
    let (code, _, err) = run(edited.to_str().unwrap(), "4");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("script") && err.contains("then"), "{err}");
    std::fs::write(&s, std::fs::read_to_string(&s).unwrap() + "\n// edited\n").unwrap();
    let (code, _, err) = run(sp, "4");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the script's contents"), "{err}");
    // Found by the hostile round: a changed hand file left the units in
    // place (best values of the old hand beside a panel on the new one).
    // Every input a unit read is compared, as its script is.
    let hand = s.with_file_name("hand.toml");
    std::fs::copy(repo().join("hands/anthropomorphic16.toml"), &hand).unwrap();
    let own = s.with_file_name("own_hand.rhai");
    std::fs::write(
        &own,
        std::fs::read_to_string(&s).unwrap().replace(
            &repo()
                .join("hands/anthropomorphic16.toml")
                .display()
                .to_string(),
            &hand.display().to_string(),
        ),
    )
    .unwrap();
    let out = s.parent().unwrap().join("stale-hand");
    let run = || {
        cli(&[
            "compare",
            own.to_str().unwrap(),
            "--seeds",
            "1",
            "--budget",
            "4",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    assert_eq!(run().0, 0);
    std::fs::write(
        &hand,
        std::fs::read_to_string(&hand).unwrap() + "\n# edited\n",
    )
    .unwrap();
    let (code, _, err) = run();
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the input") && err.contains("hand.toml (hash"),
        "{err}"
    );
    // An objective naming a missing function.
    let s = small_script(
        "compare-missing",
        &COMPARE.replace("mean_pgr: \"mean_pgr\"", "mean_pgr: \"nope\""),
    );
    let (code, _, err) = cli(&["compare", s.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("compare objective mean_pgr") && err.contains("\"nope\""),
        "{err}"
    );
    // A plain study is not a comparison, and a comparison is not a plain run.
    let plain = repo().join("scripts/article_step1.rhai");
    let (code, _, err) = cli(&["compare", plain.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("must call compare"), "{err}");
    let s = small_script("compare-as-run", COMPARE);
    let (code, _, err) = cli(&["run", s.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--unit") && err.contains("cv_pgr, mean_pgr"),
        "{err}"
    );
}

/// `handopt run --shard K/N` splits a grid or a sweep; `--merge` gives the
/// unsharded run's trace, best design and sensitivity files.
#[test]
fn sharded_grid_and_sweep_runs_merge_into_the_unsharded_run() {
    let grid = r#"let hand = load_hand("../../../hands/anthropomorphic16.toml");
let s = design_space();
s.float("k", 0.05, 0.10);
s.integer("r", 5, 9, 1);
fn objective(d, ctx) { metric(ctx.hand, "pinch", "pgr_margin", #{ k_spring_nm_per_rad: d.k, r_imcp_m: d.r / 1000.0 }) }
study(#{ space: s, objective: "objective", optimiser: grid(#{ points: 4, batch: 3 }), budget: 100, context: #{ hand: hand } });
"#;
    let sweep = repo().join("scripts/sensitivity.rhai");
    let dir = temp_dir("run-shards");
    let g = dir.join("grid.rhai");
    std::fs::write(&g, grid).unwrap();
    for (tag, script) in [("grid", g.clone()), ("sweep", sweep)] {
        let sp = script.to_str().unwrap();
        let d = |n: &str| dir.join(format!("{tag}-{n}"));
        let whole = d("whole");
        let (code, _, err) = cli(&["run", sp, "--out", whole.to_str().unwrap()]);
        assert_eq!(code, 0, "{tag}: {err}");
        let mut shards = Vec::new();
        for k in 0..3 {
            let o = d(&format!("s{k}"));
            let (code, _, err) = cli(&[
                "run",
                sp,
                "--shard",
                &format!("{k}/3"),
                "--out",
                o.to_str().unwrap(),
            ]);
            assert_eq!(code, 0, "{tag} shard {k}: {err}");
            shards.push(o.to_str().unwrap().to_string());
        }
        let merged = d("merged");
        let mut args = vec!["run", "--merge"];
        args.extend(shards.iter().map(|s| s.as_str()));
        args.extend(["--out", merged.to_str().unwrap()]);
        let (code, _, err) = cli(&args);
        assert_eq!(code, 0, "{tag} merge: {err}");
        let (a, b) = (
            json(&whole.join("report.json")),
            json(&merged.join("report.json")),
        );
        assert_eq!(a["best"], b["best"], "{tag}");
        assert_eq!(a["evaluations"], b["evaluations"], "{tag}");
        let lines = |p: &Path| -> Vec<Value> {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .map(|l| {
                    let mut v: Value = serde_json::from_str(l).unwrap();
                    v.as_object_mut().unwrap().remove("seconds");
                    v
                })
                .collect()
        };
        assert_eq!(
            lines(&whole.join("trace.jsonl")),
            lines(&merged.join("trace.jsonl")),
            "{tag}"
        );
        if tag == "sweep" {
            assert_eq!(
                json(&whole.join("sensitivity.json")),
                json(&merged.join("sensitivity.json"))
            );
        }
        // A missing or repeated shard is named.
        let (code, _, err) = cli(&[
            "run",
            "--merge",
            &shards[0],
            &shards[2],
            "--out",
            d("bad").to_str().unwrap(),
        ]);
        assert_eq!(code, 2);
        assert!(err.contains("missing shards 1/3"), "{err}");
        let (code, _, err) = cli(&[
            "run",
            "--merge",
            &shards[0],
            &shards[1],
            &shards[0],
            "--out",
            d("bad2").to_str().unwrap(),
        ]);
        assert_eq!(code, 2);
        assert!(err.contains("shard 0/3 twice"), "{err}");
        if tag == "grid" {
            // A shard with a trace line deleted: named by file and line, and
            // the failed merge leaves nothing behind, so it can run again.
            let cut = d("s1-cut");
            copy_tree(Path::new(&shards[1]), &cut);
            let trace = cut.join("trace.jsonl");
            let text = std::fs::read_to_string(&trace).unwrap();
            let kept: Vec<&str> = text
                .lines()
                .enumerate()
                .filter(|(i, _)| *i != 3)
                .map(|(_, l)| l)
                .collect();
            std::fs::write(&trace, kept.join("\n") + "\n").unwrap();
            let target = d("bad3");
            for _ in 0..2 {
                let (code, _, err) = cli(&[
                    "run",
                    "--merge",
                    &shards[0],
                    cut.to_str().unwrap(),
                    &shards[2],
                    "--out",
                    target.to_str().unwrap(),
                ]);
                assert_eq!(code, 2, "{err}");
                assert!(
                    err.contains("s1-cut/trace.jsonl")
                        && err.contains("line 4")
                        && err.contains("got design 5"),
                    "{err}"
                );
                assert!(!target.exists(), "a failed merge leaves no directory");
            }
        }
    }
    // Only grids and sweeps split.
    let sa = repo().join("scripts/article_step1.rhai");
    let (code, _, err) = cli(&[
        "run",
        sa.to_str().unwrap(),
        "--shard",
        "0/2",
        "--out",
        dir.join("sa").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("a grid, sweep or latin_hypercube study"),
        "{err}"
    );
}

/// The README's headline comparison runs end to end at a
/// small budget — five objectives, one seed, eight designs each — and every
/// best design gets a finite panel (the five grasps' PGR margins and Q_eps,
/// the summaries, the optimised unbalanced torque), each unit's best value
/// the objective of its own panel where the panel has it.
#[test]
fn the_headline_comparison_runs_at_a_small_budget() {
    let out = temp_dir("compare-headline").join("out");
    let script = repo().join("scripts/compare_objectives.rhai");
    let (code, o, err) = cli(&[
        "compare",
        script.to_str().unwrap(),
        "--budget",
        "8",
        "--seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let names = [
        "cv_pgr",
        "mean_pgr",
        "min_pgr",
        "pgr_and_q",
        "unbalanced_torque",
    ];
    for n in names {
        assert!(
            o.lines().any(|l| l.starts_with(&format!("| {n} |"))),
            "{n}: {o}"
        );
    }
    let doc = json(&out.join("compare.json"));
    let objs = doc["objectives"].as_array().unwrap();
    assert_eq!(objs.len(), 5);
    let labels: Vec<&str> = objs.iter().filter_map(|o| o["label"].as_str()).collect();
    assert_eq!(labels, names, "{doc}");
    for obj in objs {
        let unit = &obj["units"][0];
        assert_eq!(obj["evaluations"], 8.0, "{obj}");
        let panel = unit["panel"].as_object().unwrap();
        for g in ["power", "cylindrical", "precision", "pinch", "oblique"] {
            for m in ["pgr_margin", "q_eps"] {
                let v = panel[&format!("{m}.{g}")].as_f64().unwrap();
                assert!(v.is_finite() && v >= 0.0, "{m}.{g} = {v}");
            }
        }
        for k in [
            "cv_pgr_margin",
            "mean_pgr_margin",
            "min_pgr_margin",
            "mean_q_eps",
            "unbalanced_torque",
        ] {
            assert!(panel[k].as_f64().is_some_and(f64::is_finite), "{k}: {unit}");
        }
        let best = unit["best_value"].as_f64().unwrap();
        let own = match obj["label"].as_str().unwrap_or("") {
            "cv_pgr" => Some(panel["cv_pgr_margin"].as_f64().unwrap()),
            "mean_pgr" => Some(-panel["mean_pgr_margin"].as_f64().unwrap()),
            "min_pgr" => Some(-panel["min_pgr_margin"].as_f64().unwrap()),
            "unbalanced_torque" => Some(panel["unbalanced_torque"].as_f64().unwrap()),
            _ => None,
        };
        if let Some(v) = own {
            assert!((best - v).abs() <= 1e-9 * v.abs().max(1e-12), "{obj}");
        }
    }
}

/// `--simulate` closes each best design in the physics engine: the released
/// grasp's Q_eps and the disturbance resistance join the panel, the JSON
/// and the table (the three-finger statics fixture: its weakest direction
/// resists 2.31 N whatever the spring, its tendon torque being the same).
#[test]
fn compare_simulate_adds_the_closing_and_the_resistance_to_the_panel() {
    let out = temp_dir("compare-simulate").join("out");
    let script = repo().join("tests/fixtures/physics_compare.rhai");
    let (code, text, err) = cli(&[
        "compare",
        script.to_str().unwrap(),
        "--seeds",
        "1",
        "--simulate",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("min_resistance") && text.contains("With the closing simulations"),
        "{text}"
    );
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    for o in doc["objectives"].as_array().unwrap() {
        let p = &o["units"][0]["panel"];
        let lo = p["resist_min.tripod"].as_f64().unwrap();
        assert!((lo - 2.31).abs() < 0.05, "{p}");
        assert_eq!(p["min_resistance"], p["resist_min.tripod"]);
        assert!(p["sim_q_eps.tripod"].as_f64().unwrap() > 0.5, "{p}");
        assert!(p["mean_resistance"].as_f64().unwrap() >= lo, "{p}");
        // The tripod's release rests: no failed release, and it says so.
        assert_eq!(p["failed_releases"], 0.0, "{p}");
        assert_eq!(p["sim_rested.tripod"], 1.0, "{p}");
    }
    assert!(text.contains("failed_releases"), "{text}");
    // Without it the panel has no simulated keys.
    let plain = temp_dir("compare-simulate").join("plain");
    let (code, text, err) = cli(&[
        "compare",
        script.to_str().unwrap(),
        "--seeds",
        "1",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!text.contains("min_resistance"), "{text}");
}
