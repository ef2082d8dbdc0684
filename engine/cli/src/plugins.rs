//! `handopt plugins check LIB`: load a plugin, print host and plugin
//! versions and its metrics, and run the conformance checks on SynGrasp's
//! paradigmatic hand (embedded) and on a degenerate one-contact grasp.

use handopt_core::{Error, GraspSystem, HandModel};
use handopt_model::spec::ContactsSpec;
use handopt_model::{ContactSet, TomlHand};
use handopt_plugin::abi::{ABI_VERSION, SDK_VERSION};
use std::io::Write;
use std::path::Path;

const PARADIGMATIC: &str = include_str!("../../../hands/paradigmatic20.toml");

fn test_grasps() -> Result<(Vec<(String, GraspSystem)>, GraspSystem), Error> {
    let dir = std::env::temp_dir().join(format!("handopt-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let path = dir.join("paradigmatic20.toml");
    std::fs::write(&path, PARADIGMATIC).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let hand = TomlHand::load(&path)?;
    let _ = std::fs::remove_dir_all(&dir);
    let mut grasps = Vec::new();
    for g in hand.grasps() {
        grasps.push((g.clone(), hand.grasp_system(&g, &Default::default())?));
    }
    let one: ContactsSpec = serde_json::from_value(serde_json::json!({
        "schema": "handopt-contacts/1",
        "contacts": [{"p": [0.04, 0.0, 0.0], "n": [-1.0, 0.0, 0.0], "mu": 0.5}],
        "num_edges": 8,
        "torque_ref": [0.0, 0.0, 0.0],
        "char_length": 0.04,
    }))
    .map_err(|e| Error::Failed(format!("built-in degenerate grasp: {e}")))?;
    let degenerate = ContactSet::from_spec("built-in", "one_contact", &one)?
        .grasp()
        .clone();
    Ok((grasps, degenerate))
}

pub fn check(lib: &Path, out: &mut dyn Write) -> Result<(), Error> {
    let p = handopt_plugin::host::load(lib, "{}")?;
    let _ = writeln!(out, "library   {}", p.path);
    let _ = writeln!(out, "plugin    {}", p.name);
    let _ = writeln!(
        out,
        "ABI       host {ABI_VERSION}, plugin {}",
        p.abi_version
    );
    let _ = writeln!(
        out,
        "SDK       host {}, plugin {}",
        SDK_VERSION.trim_end_matches('\0'),
        p.sdk_version
    );
    let (grasps, degenerate) = test_grasps()?;
    let mut failed = 0;
    // An id the host already has, or one the library gives twice, would be
    // refused when loaded for use: a failure here, before anyone relies on it.
    let builtin = crate::builtin_registry();
    let ids: Vec<String> = p
        .metrics
        .iter()
        .flatten()
        .map(|m| handopt_core::QualityMetric::id(m.as_ref()).to_string())
        .collect();
    for (k, id) in ids.iter().enumerate() {
        let why = if builtin.metrics().any(|(b, _)| b == id) {
            Some("clashes with a built-in metric of the same id")
        } else if ids[..k].contains(id) {
            Some("is given twice by this library")
        } else {
            None
        };
        if let Some(why) = why {
            failed += 1;
            let _ = writeln!(out, "  FAIL metric id {id} {why}");
        }
    }
    for m in &p.metrics {
        match m {
            Err(e) => {
                failed += 1;
                let _ = writeln!(out, "metric    FAILED to construct: {e}");
            }
            Ok(m) => {
                use handopt_core::QualityMetric;
                let _ = writeln!(
                    out,
                    "metric    {} — {}{}",
                    m.id(),
                    m.description(),
                    if m.thread_safe {
                        ""
                    } else {
                        " (not thread-safe: calls are serialised)"
                    }
                );
                for (name, ok, detail) in handopt_plugin::host::conformance(m, &grasps, &degenerate)
                {
                    // A panic or a non-finite value is a failure wherever it happens.
                    let ok =
                        ok && !detail.contains(" panicked on ") && !detail.contains(" returned ");
                    if !ok {
                        failed += 1;
                    }
                    let _ = writeln!(
                        out,
                        "  {} {name}: {detail}",
                        if ok { "ok  " } else { "FAIL" }
                    );
                }
            }
        }
    }
    if failed > 0 {
        return Err(Error::Failed(format!(
            "{}: {failed} conformance check(s) failed",
            p.path
        )));
    }
    let _ = writeln!(out, "all checks passed");
    Ok(())
}
