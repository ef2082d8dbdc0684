//! `handopt physics-stats` on samples built to a known answer: a measure
//! that carries information beyond the spring stiffness k predicts, one
//! that only tracks k does not, a constant and a round-off measure are
//! reported as such, failed releases count as rows, the numbers are the
//! closed-form partial ρ, and bad input is refused by file, line and column.

use handopt_core::stats::spearman;
use handopt_tests::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

const HEADER: &str = "design,arm,engine,effort,condition,grasp,k_spring_nm_per_rad,held,rested,status,resist_min,resist_mean,slip_min,slip_mean,limit_slip,limit_compliance,limit_cap,limit_diverged,good,tracks_k,pgr,pcr,unbalanced_torque,pgr_margin,q_eps";

/// A uniform number in [0, 1) from a counter (splitmix64).
fn uniform(seed: u64, i: u64) -> f64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(i.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// A sample of `n` designs, two grasps: resistance falls with k and rises
/// with a hidden quality u; `good` is u with noise, `tracks_k` is k with
/// noise, `pgr` constant to 1e-12, `pcr` 1e-13 on grasp `a` (1 on `b`),
/// `unbalanced_torque` is 1 − u (lower better). A design with u < 0.08 does
/// not rest: 0 N.
fn sample(dir: &Path, seed: u64, n: u64) -> PathBuf {
    let mut s = format!("{HEADER}\n");
    for i in 0..n {
        let r = |j: u64| uniform(seed, 16 * i + j);
        let k = 0.05 + 0.05 * (i as f64 + r(0)) / n as f64;
        let u = r(1);
        for (g, grasp) in ["a", "b"].iter().enumerate() {
            let noise = r(2 + g as u64);
            let rests = u >= 0.08;
            let resist = if rests {
                10.0 - 80.0 * (k - 0.05) + 3.0 * u + noise
            } else {
                0.0
            };
            let good = u + 0.3 * r(4 + g as u64);
            let tracks = k + 0.01 * r(6 + g as u64);
            let pcr = if g == 0 { 1e-13 * r(8) } else { 1.0 + r(9) };
            let pgr = 0.7 * (1.0 + 1e-12 * r(10));
            let margin = 1.0 + u + 0.1 * r(11 + g as u64);
            let limits = if rests { "2,10,0,0" } else { ",,," };
            let slip = if rests {
                format!("{resist},{resist}")
            } else {
                ",".into()
            };
            s += &format!(
                "lhs {i},step2,rapier,tendon_force,rapier_force,{grasp},{k},{rests},{rests},held,{resist},{resist},{slip},{limits},{good},{tracks},{pgr},{pcr},{},{margin},{}\n",
                1.0 - u,
                0.1 + 0.01 * r(13)
            );
        }
    }
    // The named designs: not of the plan, never correlated.
    s += "article Table III,named,rapier,tendon_force,rapier_force,a,0.07,true,true,held,99,99,99,99,0,12,0,0,9,9,9,9,9,9,9\n";
    let path = dir.join(format!("seed{seed}.csv"));
    std::fs::write(&path, s).unwrap();
    path
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn cell<'a>(a: &'a Value, grasp: &str, measure: &str) -> &'a Value {
    a["cells"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["grasp"] == grasp && c["measure"] == measure)
        .unwrap()
}

fn verdict<'a>(v: &'a Value, name: &str) -> &'a Value {
    v["verdicts"]
        .as_array()
        .unwrap()
        .iter()
        .chain(v["objective_verdicts"].as_array().unwrap())
        .find(|r| r["name"] == name)
        .unwrap()
}

/// The column `name` of the CSV's step-2 rows of `grasp`.
fn column(path: &Path, grasp: &str, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let col = HEADER.split(',').position(|c| c == name).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[1] == "step2" && f[5] == grasp)
        .map(|f| f[col].parse().unwrap())
        .collect()
}

#[test]
fn a_measure_that_carries_more_than_k_predicts_and_one_that_tracks_k_does_not() {
    let dir = temp_dir("physics-stats");
    let (d, c) = (sample(&dir, 1, 100), sample(&dir, 2, 100));
    let out = dir.join("out");
    let (code, stdout, stderr) = cli(&[
        "physics-stats",
        "--discovery",
        d.to_str().unwrap(),
        "--confirmation",
        c.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resamples",
        "400",
        "--permutations",
        "400",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v = json(&out.join("metrics_vs_physics.json"));
    assert_eq!(v["schema"], "handopt-physics-stats/1");
    // Two analyses (one per sample); the named design is left out.
    let analyses = v["analyses"].as_array().unwrap();
    assert_eq!(analyses.len(), 2);
    let disc = &analyses[0];
    assert_eq!(
        (disc["designs"].as_u64(), disc["rows"].as_u64()),
        (Some(100), Some(200))
    );
    // Failed releases are rows (0 N), counted.
    assert_eq!(column(&d, "a", "resist_mean").len(), 100);
    let failed = disc["failures"].as_u64().unwrap();
    assert!((8..=30).contains(&failed), "{failed} failures");
    assert_eq!(cell(disc, "a", "good")["n"], 100);
    // The numbers are the closed form (ρxy − ρxz ρyz)/√((1 − ρxz²)(1 − ρyz²)).
    let (x, y, k) = (
        column(&d, "a", "good"),
        column(&d, "a", "resist_mean"),
        column(&d, "a", "k_spring_nm_per_rad"),
    );
    let (rxy, rxz, ryz) = (
        spearman(&x, &y).unwrap(),
        spearman(&x, &k).unwrap(),
        spearman(&y, &k).unwrap(),
    );
    let closed = (rxy - rxz * ryz) / ((1.0 - rxz * rxz) * (1.0 - ryz * ryz)).sqrt();
    let good = cell(disc, "a", "good");
    assert!((good["partial"].as_f64().unwrap() - closed).abs() < 1e-12);
    assert!((good["rho"].as_f64().unwrap() - rxy).abs() < 1e-12);
    assert!(closed > 0.5, "{closed}");
    let [lo, hi] = [
        good["partial_ci"][0].as_f64().unwrap(),
        good["partial_ci"][1].as_f64().unwrap(),
    ];
    assert!(lo < closed && closed < hi && lo > 0.0, "{lo} {closed} {hi}");
    assert!(good["p_holm"].as_f64().unwrap() >= good["p"].as_f64().unwrap());
    // k alone drives the resistance (negative), and tracks_k has nothing beyond it.
    assert!(disc["k_vs_outcome"][0]["rho"].as_f64().unwrap() < -0.3);
    let tracks = cell(disc, "a", "tracks_k");
    assert!(
        tracks["rho"].as_f64().unwrap() < -0.3,
        "plain ρ shows k through"
    );
    let [lo, hi] = [
        tracks["partial_ci"][0].as_f64().unwrap(),
        tracks["partial_ci"][1].as_f64().unwrap(),
    ];
    assert!(lo < 0.0 && 0.0 < hi, "[{lo}, {hi}]");
    // Constant and round-off measures are reported as such, never correlated.
    assert_eq!(cell(disc, "a", "pgr")["spread"], "constant");
    assert!(cell(disc, "a", "pgr")["rho"].is_null());
    assert_eq!(cell(disc, "a", "pcr")["spread"], "round_off");
    assert!(cell(disc, "a", "pcr")["partial"].is_null());
    assert_eq!(cell(disc, "b", "pcr")["spread"], "varies");
    // The verdicts by the rule.
    assert_eq!(verdict(&v, "good")["verdict"], "predicts");
    assert_eq!(
        verdict(&v, "good")["confirmation"]["supporting"],
        serde_json::json!(["a", "b"])
    );
    assert_eq!(verdict(&v, "tracks_k")["verdict"], "no_evidence");
    assert_eq!(verdict(&v, "pgr")["verdict"], "not_correlated");
    // pcr is round-off on a and varies (at random) on b: judged on b alone.
    assert_eq!(verdict(&v, "pcr")["verdict"], "no_evidence");
    // unbalanced_torque (1 − u) is lower-better: a negative ρ supports it.
    assert_eq!(verdict(&v, "unbalanced_torque")["verdict"], "predicts");
    // Design level: mean_pgr (−mean margin, margin grows with u) predicts;
    // the objectives are minimised, so the supporting sign is negative.
    let objectives = disc["objectives"].as_array().unwrap();
    let names: Vec<&str> = objectives
        .iter()
        .map(|o| o["objective"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "cv_pgr",
            "mean_pgr",
            "min_pgr",
            "pgr_and_q",
            "unbalanced_torque"
        ]
    );
    assert!(objectives[1]["partial"].as_f64().unwrap() < -0.5);
    assert_eq!(verdict(&v, "mean_pgr")["verdict"], "predicts");
    assert!(
        stdout.contains("PREDICTS") && stdout.contains("no evidence"),
        "{stdout}"
    );
    // The combined CSV: both samples, a sample column; the report and one
    // residual plot per measure with a point per design and sample.
    let rows = std::fs::read_to_string(out.join("rows.csv")).unwrap();
    assert!(rows.starts_with("design,sample,arm,engine"));
    assert_eq!(rows.lines().count(), 1 + 2 * 201);
    assert_eq!(
        rows.lines()
            .filter(|l| l.contains(",confirmation,"))
            .count(),
        201
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("| rapier_force | good | **PREDICTS** |"),
        "{md}"
    );
    assert!(md.contains("round-off (≈ 0)") && md.contains("constant"));
    let svg = std::fs::read_to_string(out.join("residuals_good.svg")).unwrap();
    assert_eq!(
        svg.matches("<circle").count(),
        2 * 2 * 100 + 2 * 2,
        "points and legend marks"
    );
    assert!(
        std::fs::read_to_string(out.join("residuals_pgr.svg"))
            .unwrap()
            .contains("a: no points")
    );
}

#[test]
fn without_a_confirmation_sample_nothing_is_confirmed_and_the_same_input_gives_the_same_file() {
    let dir = temp_dir("physics-stats-one");
    let d = sample(&dir, 1, 40);
    let run = |out: &str| {
        let out = dir.join(out);
        let (code, _, stderr) = cli(&[
            "physics-stats",
            "--discovery",
            d.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resamples",
            "200",
            "--permutations",
            "1000",
        ]);
        assert_eq!(code, 0, "{stderr}");
        std::fs::read_to_string(out.join("metrics_vs_physics.json")).unwrap()
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a, b);
    let v: Value = serde_json::from_str(&a).unwrap();
    assert_eq!(verdict(&v, "good")["verdict"], "unconfirmed");
    // Holm's smallest p over the 11 members with 1000 permutations: 11/1001.
    assert_eq!(verdict(&v, "good")["discovery"]["verdict"], "predicts");
    // Judging one named condition: the same verdicts, the report says so.
    let judged = dir.join("judged");
    let (code, _, stderr) = cli(&[
        "physics-stats",
        "--discovery",
        d.to_str().unwrap(),
        "--out",
        judged.to_str().unwrap(),
        "--resamples",
        "200",
        "--permutations",
        "1000",
        "--judge",
        "rapier_force",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let j = json(&judged.join("metrics_vs_physics.json"));
    assert_eq!(j["verdicts"], v["verdicts"]);
    assert!(
        std::fs::read_to_string(judged.join("report.md"))
            .unwrap()
            .contains("- judged: rapier_force; reported without a verdict: none")
    );
    // Two more conditions, on both samples: each named once among those reported.
    let text = std::fs::read_to_string(&d).unwrap();
    let twin: String = text
        .lines()
        .skip(1)
        .filter(|l| l.contains(",step2,"))
        .flat_map(|l| {
            [
                ("tendon_force", "mujoco_force"),
                ("stroke", "mujoco_stroke"),
            ]
            .map(|(e, c)| {
                l.replace(
                    ",rapier,tendon_force,rapier_force,",
                    &format!(",mujoco,{e},{c},"),
                ) + "\n"
            })
        })
        .collect();
    let both = dir.join("both.csv");
    std::fs::write(&both, text + twin.as_str()).unwrap();
    let out = dir.join("both");
    let (code, _, stderr) = cli(&[
        "physics-stats",
        "--discovery",
        both.to_str().unwrap(),
        "--confirmation",
        both.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resamples",
        "100",
        "--permutations",
        "100",
        "--judge",
        "rapier_force",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(
            "- judged: rapier_force; reported without a verdict: mujoco_force, mujoco_stroke\n"
        ),
        "{md}"
    );
    // Every release of grasp b failed: its measures have nothing to
    // correlate with, and say so.
    let text = std::fs::read_to_string(&d).unwrap();
    let failed: String = text
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split(',').map(String::from).collect();
            if f[5] == "b" && f[1] == "step2" {
                f[8] = "false".into();
                (10..14).for_each(|c| f[c] = if c < 12 { "0".into() } else { String::new() });
                (14..18).for_each(|c| f[c] = String::new());
            }
            f.join(",") + "\n"
        })
        .collect();
    let all_failed = dir.join("failed.csv");
    std::fs::write(&all_failed, failed).unwrap();
    let out = dir.join("failed");
    let (code, _, stderr) = cli(&[
        "physics-stats",
        "--discovery",
        all_failed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resamples",
        "200",
        "--permutations",
        "200",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v = json(&out.join("metrics_vs_physics.json"));
    let a = &v["analyses"][0];
    assert_eq!(cell(a, "b", "good")["spread"], "outcome_constant");
    assert!(cell(a, "b", "good")["partial"].is_null());
    assert_eq!(cell(a, "a", "good")["spread"], "varies");
    assert!(
        std::fs::read_to_string(out.join("report.md"))
            .unwrap()
            .contains("resistance constant")
    );
}

#[test]
fn bad_rows_and_settings_are_refused_by_file_line_and_column() {
    let dir = temp_dir("physics-stats-bad");
    let good = sample(&dir, 1, 10);
    let text = std::fs::read_to_string(&good).unwrap();
    let bad = |name: &str, body: String| {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        let (code, _, err) = cli(&[
            "physics-stats",
            "--discovery",
            p.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{name}: {err}");
        err
    };
    let err = bad("header.csv", text.replacen("resist_mean", "resistance", 1));
    assert!(
        err.contains("header.csv: line 1:") && err.contains("decisive-study rows.csv"),
        "{err}"
    );
    let err = bad(
        "number.csv",
        text.replacen(
            ",step2,rapier,tendon_force,rapier_force,a,0.0",
            ",step2,rapier,tendon_force,rapier_force,a,x0.0",
            1,
        ),
    );
    assert!(
        err.contains("number.csv: line 2, column k_spring_nm_per_rad: a finite number, got \"x0.0"),
        "{err}"
    );
    let err = bad(
        "short.csv",
        text.lines()
            .take(2)
            .map(|l| format!("{l}\n"))
            .collect::<String>()
            + "lhs 9,step2\n",
    );
    assert!(
        err.contains("short.csv: line 3: 25 fields as in the header, got 2"),
        "{err}"
    );
    let line2 = text.lines().nth(1).unwrap();
    let err = bad("twice.csv", format!("{text}{line2}\n"));
    assert!(
        err.contains("twice.csv: lhs 0: one row per (design, arm, condition, grasp)"),
        "{err}"
    );
    let mut fields: Vec<&str> = line2.split(',').collect();
    fields[11] = "-1";
    let err = bad("negative.csv", format!("{HEADER}\n{}\n", fields.join(",")));
    assert!(
        err.contains("negative.csv: line 2, column resist_mean: a load of at least 0 N, got -1"),
        "{err}"
    );
    let err = bad("empty.csv", String::new());
    assert!(err.contains("empty.csv: line 1: a header line"), "{err}");
    let d = good.to_str().unwrap();
    let (code, _, err) = cli(&[
        "physics-stats",
        "--discovery",
        d,
        "--judge",
        "mujoco_force",
        "--out",
        dir.join("j").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--judge: a condition of the rows (rapier_force), got \"mujoco_force\""),
        "{err}"
    );
    let (code, _, err) = cli(&["physics-stats", "--discovery", d, "--resamples", "5"]);
    assert_eq!(code, 2);
    assert!(err.contains("--resamples: 100 to 1000000, got 5"), "{err}");
    let (code, _, err) = cli(&[
        "physics-stats",
        "--discovery",
        d,
        "--primary",
        "mujoco_force",
        "--out",
        dir.join("p").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--primary: a condition of the rows (rapier_force), got \"mujoco_force\""),
        "{err}"
    );
    let (code, _, err) = cli(&[
        "physics-stats",
        "--discovery",
        dir.join("missing").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("missing"), "{err}");
}
