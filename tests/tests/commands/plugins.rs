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

/// `handopt eval` of one plugin metric on the paradigmatic hand's tips3
/// grasp: (exit code, stdout, stderr).
fn eval_tips3(so: &str, metric: &str) -> (i32, String, String) {
    let hand = repo()
        .join("hands/paradigmatic20.toml")
        .display()
        .to_string();
    cli(&[
        "eval", &hand, "--grasp", "tips3", "--plugin", so, "--metric", metric, "--json",
    ])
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
    let eval = |metric: &str| eval_tips3(so, metric);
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

/// A C source of the repository compiled with the system C compiler (`cc`,
/// or `$CC`) into a shared library or a program in a temporary directory,
/// with the plugin header on the include path.
pub(crate) fn compile_c(source: &str, out_name: &str, shared: bool) -> PathBuf {
    let dir = temp_dir("c-plugin");
    let out = dir.join(out_name);
    let cc = if source.ends_with(".cpp") {
        std::env::var("CXX").unwrap_or_else(|_| "c++".into())
    } else {
        std::env::var("CC").unwrap_or_else(|_| "cc".into())
    };
    let mut cmd = std::process::Command::new(&cc);
    if shared {
        cmd.args(["-shared", "-fPIC"]);
    }
    cmd.args(["-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(repo().join("engine/plugin/include"))
        .arg("-o")
        .arg(&out)
        .arg(repo().join(source));
    if !source.ends_with(".cpp") {
        cmd.arg("-lm");
    }
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc} cannot be run: {e}"));
    assert!(
        o.status.success(),
        "{cc} {source}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// The header's layout is the Rust layout: a C program prints the size and
/// every field offset of each struct (and the constants); each must equal
/// what Rust computes for `abi.rs`.
#[test]
fn the_c_header_matches_the_rust_abi() {
    use handopt_plugin::abi::*;
    use std::mem::{offset_of, size_of};
    let exe = compile_c("tests/plugin-fixtures/c/layout.c", "layout", false);
    let out = std::process::Command::new(&exe).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let c: std::collections::BTreeMap<&str, &str> =
        text.lines().filter_map(|l| l.split_once(' ')).collect();
    macro_rules! fields {
        ($c:literal, $t:ty, $($f:ident),*) => {
            vec![(concat!($c), size_of::<$t>()), $((concat!($c, ".", stringify!($f)), offset_of!($t, $f))),*]
        };
    }
    let mut rust = Vec::new();
    rust.extend(fields!(
        "HandoptMatView",
        MatView,
        data,
        nrows,
        ncols,
        row_stride,
        col_stride
    ));
    rust.extend(fields!(
        "HandoptGraspView",
        GraspView,
        size,
        n_contacts,
        g,
        j,
        k,
        e,
        s,
        kz,
        normals,
        points,
        object_center,
        torque_scale,
        mu,
        fmin,
        fmax,
        w
    ));
    rust.extend(fields!("HandoptErrorBuf", ErrorBuf, data, cap, len));
    rust.extend(fields!(
        "HandoptMetricEntry",
        MetricEntry,
        id,
        description,
        thread_safe,
        create,
        evaluate,
        destroy
    ));
    rust.extend(fields!(
        "HandoptDescriptor",
        Descriptor,
        abi_version,
        size,
        sdk_version,
        name,
        n_metrics,
        metrics
    ));
    assert_eq!(rust.len(), 41);
    for (name, value) in rust {
        assert_eq!(
            c.get(name).copied(),
            Some(value.to_string().as_str()),
            "{name}"
        );
    }
    assert_eq!(c["HANDOPT_ABI_VERSION"], ABI_VERSION.to_string());
    assert_eq!(c["HANDOPT_STATUS_OK"], STATUS_OK.to_string());
    assert_eq!(c["HANDOPT_STATUS_ERROR"], STATUS_ERROR.to_string());
    assert_eq!(c["HANDOPT_STATUS_PANIC"], STATUS_PANIC.to_string());
    assert_eq!(
        format!("{}\0", c["HANDOPT_ENTRY_SYMBOL"]).as_bytes(),
        ENTRY_SYMBOL
    );
    assert_eq!(format!("{}\0", c["HANDOPT_SDK_VERSION"]), SDK_VERSION);
}

/// The C example (plugins/c-example) built as its README says: it passes
/// `plugins check`, gives the Rust example's values on every bundled grasp,
/// works in `eval` and in a study script like a built-in.
#[test]
fn the_c_example_plugin_is_used_like_a_built_in() {
    let so = compile_c(
        "plugins/c-example/stiffness_volume.c",
        "libc_stiffness_volume.so",
        true,
    );
    let so = so.to_str().unwrap();
    let (code, out, err) = cli(&["plugins", "check", so]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("plugin    c-example") && out.contains("all checks passed"),
        "{out}"
    );
    let c = host::load(std::path::Path::new(so), "{}").unwrap();
    let c = c.metrics[0].as_ref().unwrap();
    assert_eq!(c.id(), "c_stiffness_volume");
    let rust = host::load(&lib("handopt-stiffness-volume"), "{}").unwrap();
    let rust = rust.metrics[0].as_ref().unwrap();
    let mut n = 0;
    for g in grasps() {
        let a = c.evaluate(&g, &g.params).unwrap().value;
        let want = stiffness_volume(&g);
        let b = rust.evaluate(&g, &g.params).unwrap().value;
        assert!((a - want).abs() < 1e-9 * want, "{}: {a} vs {want}", g.name);
        assert!((a - b).abs() < 1e-12 * b, "{}: C {a} vs Rust {b}", g.name);
        n += 1;
    }
    assert!(n >= 8);
    let log = host::load(std::path::Path::new(so), "{\"log10\": true}").unwrap();
    let g = &grasps()[0];
    let v = log.metrics[0]
        .as_ref()
        .unwrap()
        .evaluate(g, &g.params)
        .unwrap()
        .value;
    assert!((v - stiffness_volume(g).log10()).abs() < 1e-12);
    // The README's C++ variant.
    let cpp = compile_c("plugins/c-example/my_metric.cpp", "libmy_metric.so", true);
    let (code, out, err) = cli(&["plugins", "check", cpp.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("metric    my_metric") && out.contains("all checks passed"),
        "{out}"
    );
    let bad = host::load(std::path::Path::new(so), "{\"colour\": 1}").unwrap();
    assert!(
        bad.metrics[0]
            .as_ref()
            .unwrap_err()
            .contains("unknown configuration")
    );
    // eval --plugin and a study script.
    let hand = repo()
        .join("hands/paradigmatic20.toml")
        .display()
        .to_string();
    let (code, out, err) = cli(&[
        "eval",
        &hand,
        "--grasp",
        "tips5",
        "--plugin",
        so,
        "--metric",
        "c_stiffness_volume",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["results"][0]["details"]["plugin"], so);
    let tips5 = grasps().into_iter().find(|g| g.name == "tips5").unwrap();
    let value = v["results"][0]["value"].as_f64().unwrap();
    assert!((value - stiffness_volume(&tips5)).abs() < 1e-9 * value);
    let dir = temp_dir("c-plugin-script");
    let script = std::fs::read_to_string(repo().join("tests/fixtures/stiffness_study.rhai"))
        .unwrap()
        .replace("\"stiffness_volume\"", "\"c_stiffness_volume\"")
        .replace("../../hands/", &format!("{}/hands/", repo().display()));
    std::fs::write(dir.join("study.rhai"), script).unwrap();
    let out_dir = dir.join("run");
    let (code, out, err) = cli(&[
        "run",
        dir.join("study.rhai").to_str().unwrap(),
        "--plugin",
        so,
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(
        (r["evaluations"].as_u64(), r["failures"].as_u64()),
        (Some(3), Some(0))
    );
    assert_eq!(r["best"]["design"]["k_spring_nm_per_rad"], 0.10);
}

/// `plugins check` fails a library whose metric ids clash (with a built-in,
/// or twice in the library) and a metric that fails on every call (found by
/// the hostile round: "all checks passed" for both, then `eval --plugin`
/// refused the library).
#[test]
fn plugins_check_fails_clashing_ids_and_a_metric_that_always_fails() {
    let so = compile_c("tests/plugin-fixtures/c/clash.c", "libc_clash.so", true);
    let (code, out, err) = cli(&["plugins", "check", so.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("FAIL metric id pcr clashes with a built-in"),
        "{out}"
    );
    assert!(
        out.contains("FAIL metric id c_twice is given twice"),
        "{out}"
    );
    assert!(
        out.contains("FAIL a value on at least one test grasp: 0 of"),
        "{out}"
    );
    assert!(!out.contains("all checks passed"), "{out}");
}

/// C plugins that fail as C code can: an error message, an error whose
/// reported length is past the buffer (clamped by the host), a NaN; each a
/// clear error naming the library, the evaluation failed, the host alive.
#[test]
fn misbehaving_c_plugins_fail_their_evaluations_not_the_host() {
    let so = compile_c(
        "tests/plugin-fixtures/c/misbehaving.c",
        "libc_misbehaving.so",
        true,
    );
    let so = so.to_str().unwrap();
    let eval = |metric: &str| eval_tips3(so, metric);
    let (code, out, err) = eval("c_contacts");
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        serde_json::from_str::<Value>(&out).unwrap()["results"][0]["value"],
        3.0
    );
    let (code, _, err) = eval("c_error");
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("no calibration table for this hand")
            && err.contains(so)
            && err.contains("c_error"),
        "{err}"
    );
    let (code, _, err) = eval("c_overlong_error");
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("xxxx") && err.contains(so), "{err}");
    assert!(
        err.len() < 8192,
        "the message is the buffer's, no more: {} bytes",
        err.len()
    );
    let (code, _, err) = eval("c_nan");
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("returned NaN"), "{err}");
    assert_eq!(eval("c_contacts").0, 0);
    // A message with control codes is escaped, never sent to the terminal
    // raw; an unknown status without a message says so.
    let (code, _, err) = eval("c_ansi");
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("\\u{1b}[31mred") && err.contains("\\nsecond line"),
        "{err}"
    );
    assert!(!err.contains('\u{1b}'), "{err:?}");
    let (code, _, err) = eval("c_silent");
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("failed with status 42 and no message"),
        "{err}"
    );
    // NULL functions in a descriptor (found by the hostile round: SIGSEGV,
    // `plugins list` included, and at exit for a NULL destroy): each such
    // metric refused by name at load, the library's others kept.
    for (metric, null) in [
        ("c_null_evaluate", "evaluate is null"),
        ("c_null_create", "create is null"),
        ("c_null_destroy", "destroy is null"),
    ] {
        let (code, _, err) = eval(metric);
        assert_eq!(code, 2, "{metric}: {err}");
        assert!(
            err.contains(&format!("metric {metric}: {null}")) && err.contains(so),
            "{metric}: {err}"
        );
    }
    let (code, out, err) = cli(&["plugins", "list", "--plugin", so]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("c_contacts"), "{out}");
    assert!(err.contains("c_null_evaluate: evaluate is null"), "{err}");
}
