//! Metric plugins: real `.so` files built by cargo (the example plugin and
//! the failure fixtures under tests/plugin-fixtures), loaded by the host.

use handopt_core::{GraspSystem, HandModel, QualityMetric};
use handopt_model::TomlHand;
use handopt_plugin::host;
use handopt_tests::*;
use serde_json::Value;
use std::path::PathBuf;

/// A cdylib built beside the test binaries.
fn lib(crate_name: &str) -> PathBuf {
    let deps = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let file = format!(
        "{}{}{}",
        std::env::consts::DLL_PREFIX,
        crate_name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    );
    for d in [deps.clone(), deps.parent().unwrap().to_path_buf()] {
        if d.join(&file).exists() {
            return d.join(&file);
        }
    }
    panic!("{file} not found beside {}", deps.display());
}

fn grasps() -> Vec<GraspSystem> {
    let hand = TomlHand::load(&repo().join("hands/paradigmatic20.toml")).unwrap();
    let mut out: Vec<GraspSystem> = hand
        .grasps()
        .iter()
        .map(|g| hand.grasp_system(g, &Default::default()).unwrap())
        .collect();
    let a = TomlHand::load(&repo().join("hands/anthropomorphic16.toml")).unwrap();
    out.extend(
        a.grasps()
            .iter()
            .map(|g| a.grasp_system(g, &Default::default()).unwrap()),
    );
    out
}

/// det(Ĝ K Ĝᵀ)^(1/6) computed here with nalgebra.
fn stiffness_volume(g: &GraspSystem) -> f64 {
    let k = g.analyse().unwrap().k;
    let mut gs = g.g.clone();
    for r in 3..6 {
        gs.row_mut(r).scale_mut(1.0 / g.torque_scale);
    }
    (&gs * k * gs.transpose()).determinant().powf(1.0 / 6.0)
}

#[test]
fn the_example_plugin_gives_the_same_values_as_a_shared_library_and_statically() {
    let dynamic = host::load(&lib("handopt-stiffness-volume"), "{}").unwrap();
    let stat = host::from_entry(
        handopt_stiffness_volume::__handopt_plugin_export::handopt_plugin_v1,
        "static",
        "{}",
    )
    .unwrap();
    assert_eq!(dynamic.name, "stiffness-volume");
    assert_eq!(dynamic.abi_version, handopt_plugin::ABI_VERSION);
    let (d, s) = (
        dynamic.metrics[0].as_ref().unwrap(),
        stat.metrics[0].as_ref().unwrap(),
    );
    assert_eq!(d.id(), "stiffness_volume");
    let mut n = 0;
    for g in grasps() {
        let a = d.evaluate(&g, &g.params).unwrap().value;
        let b = s.evaluate(&g, &g.params).unwrap().value;
        assert_eq!(a.to_bits(), b.to_bits(), "{}: {a} vs {b}", g.name);
        let want = stiffness_volume(&g);
        assert!(
            (a - want).abs() <= 1e-9 * want,
            "{}: {a} vs nalgebra {want}",
            g.name
        );
        assert!(a > 0.0);
        n += 1;
    }
    assert_eq!(n, 9);
    // The stiffness depends on the transmission (that is why a user wants it).
    let hand = TomlHand::load(&repo().join("hands/anthropomorphic16.toml")).unwrap();
    let soft = hand
        .grasp_system(
            "power",
            &handopt_core::Design::new().with("k_spring_nm_per_rad", 0.05),
        )
        .unwrap();
    let stiff = hand
        .grasp_system(
            "power",
            &handopt_core::Design::new().with("k_spring_nm_per_rad", 0.10),
        )
        .unwrap();
    assert!(
        d.evaluate(&stiff, &stiff.params).unwrap().value
            > d.evaluate(&soft, &soft.params).unwrap().value
    );
    // Its configuration is checked by the plugin.
    let bad = host::load(&lib("handopt-stiffness-volume"), "{\"colour\": 1}").unwrap();
    let e = bad.metrics[0].as_ref().unwrap_err();
    assert!(e.contains("unknown configuration"), "{e}");
}

#[test]
fn eval_list_and_check_use_the_example_plugin() {
    let so = lib("handopt-stiffness-volume");
    let so = so.to_str().unwrap();
    let (code, out, err) = cli(&[
        "eval",
        &repo()
            .join("hands/paradigmatic20.toml")
            .display()
            .to_string(),
        "--grasp",
        "tips5",
        "--plugin",
        so,
        "--metric",
        "stiffness_volume",
        "--metric",
        "pcr",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let r = &v["results"][0];
    assert_eq!(r["metric"], "stiffness_volume");
    assert!(r["value"].as_f64().unwrap() > 0.0);
    assert_eq!(r["details"]["plugin"], so);
    let (code, out, _) = cli(&["plugins", "list", "--plugin", so]);
    assert_eq!(code, 0);
    let line = out
        .lines()
        .find(|l| l.starts_with("stiffness_volume"))
        .unwrap();
    assert!(line.contains(so) && line.contains("0.1.0"), "{line}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("pgr ") && l.contains("handopt-metrics")),
        "{out}"
    );
    let (code, out, err) = cli(&["plugins", "check", so]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("ABI       host 1, plugin 1") && out.contains("all checks passed"),
        "{out}"
    );
}

#[test]
fn broken_libraries_give_clear_errors_and_the_host_survives() {
    let (code, _, err) = cli(&[
        "plugins",
        "check",
        lib("handopt-fixture-no-entry").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("not a handopt plugin") && err.contains("no_entry"),
        "{err}"
    );
    let (code, _, err) = cli(&[
        "plugins",
        "check",
        lib("handopt-fixture-wrong-abi").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("declares plugin ABI 99") && err.contains("rebuild"),
        "{err}"
    );
    let (code, _, err) = cli(&["plugins", "check", "/nonexistent/libnothing.so"]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot be opened"), "{err}");
    // The misbehaving library: one good metric, three bad ones.
    let so = lib("handopt-fixture-misbehaving");
    let so = so.to_str().unwrap();
    let hand = repo()
        .join("hands/paradigmatic20.toml")
        .display()
        .to_string();
    let eval = |metric: &str| {
        cli(&[
            "eval", &hand, "--grasp", "tips3", "--plugin", so, "--metric", metric, "--json",
        ])
    };
    let (code, out, err) = eval("fixture_contacts");
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("fixture_ctor_fails") && err.contains("no licence file found"),
        "{err}"
    );
    assert_eq!(
        serde_json::from_str::<Value>(&out).unwrap()["results"][0]["value"],
        3.0
    );
    let (code, _, err) = eval("fixture_ctor_fails");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown metric"), "{err}");
    let (code, _, err) = eval("fixture_panics");
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("panicked")
            && err.contains("outside a 6×9 matrix")
            && err.contains("report it"),
        "{err}"
    );
    let (code, _, err) = eval("fixture_nan");
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("returned NaN"), "{err}");
    // Still alive: a healthy metric after the panic.
    assert_eq!(eval("fixture_contacts").0, 0);
    let (code, out, _) = cli(&["plugins", "check", so]);
    assert_eq!(code, 1);
    assert!(
        out.contains("FAIL no panic on a degenerate grasp") && out.contains("FAILED to construct"),
        "{out}"
    );
}

#[test]
fn a_panicking_plugin_metric_fails_evaluations_not_the_run() {
    let so = lib("handopt-fixture-misbehaving");
    let dir = temp_dir("plugin-run").join("run");
    let script = repo()
        .join("tests/fixtures/plugin_study.rhai")
        .display()
        .to_string();
    let (code, out, err) = cli(&[
        "run",
        &script,
        "--plugin",
        so.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    // Every evaluation failed: the run is complete (report written) and says
    // so with a non-zero exit and the first reason.
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        err.contains("every evaluation failed") && err.contains("panic"),
        "{err}"
    );
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["evaluations"], 6);
    assert_eq!(r["failures"], 6);
    let line = std::fs::read_to_string(dir.join("trace.jsonl")).unwrap();
    assert!(line.contains("panicked"), "{line}");
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert!(
        m["plugins"][0]["path"]
            .as_str()
            .unwrap()
            .contains("misbehaving")
    );
}

#[test]
fn a_plugin_metric_works_in_a_script_and_in_bench() {
    let so = lib("handopt-stiffness-volume");
    let so = so.to_str().unwrap();
    let dir = temp_dir("plugin-script").join("run");
    let script = repo()
        .join("tests/fixtures/stiffness_study.rhai")
        .display()
        .to_string();
    let (code, out, err) = cli(&[
        "run",
        &script,
        "--plugin",
        so,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["evaluations"], 3);
    assert_eq!(r["failures"], 0);
    // Stiffer springs, stiffer grasp: the grid's best is the upper bound.
    assert_eq!(r["best"]["design"]["k_spring_nm_per_rad"], 0.10);
    let (code, out, err) = cli(&[
        "bench",
        &repo()
            .join("hands/paradigmatic20.toml")
            .display()
            .to_string(),
        "--plugin",
        so,
        "--metric",
        "stiffness_volume",
        "--repeat",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let rows = v["results"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for row in rows {
        assert!(row["median_s"].as_f64().unwrap() > 0.0);
        assert!(row["value"].as_f64().unwrap() > 0.0);
        assert!(
            row["provenance"]
                .as_str()
                .unwrap()
                .contains("stiffness_volume")
        );
    }
}
