//! `handopt hand validate FILE` and `handopt hand show FILE --grasp NAME --out PICTURE`.

use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use std::io::Write;
use std::path::Path;

pub fn validate(file: &Path, out: &mut dyn Write) -> Result<(), Error> {
    let hand = TomlHand::load(file)?;
    let s = &hand.spec;
    let form = if s.synergies.is_some() {
        "synergy form"
    } else {
        "tendon form"
    };
    let _ = writeln!(
        out,
        "ok: {} — {} fingers, {} joints, {form}, {} parameters, {} grasps",
        s.name,
        s.fingers.len(),
        s.n_joints(),
        s.parameters.len(),
        s.grasps.len()
    );
    for g in hand.grasps() {
        let gs = hand.grasp_system(&g, &Design::new())?;
        let scene = hand.scene(&g)?;
        let worst = scene.gaps.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let status = match gs.analyse() {
            Ok(c) => format!("dim N(G) = {}, dim E = {}", c.dim_null_g, c.e.ncols()),
            Err(sing) => sing.reason(),
        };
        let _ = writeln!(
            out,
            "  {g:<12} {} contacts, largest gap {:.3} mm, {status}",
            gs.n_contacts(),
            worst * 1e3
        );
    }
    Ok(())
}

pub fn show(file: &Path, grasp: &str, picture: &Path, out: &mut dyn Write) -> Result<(), Error> {
    let hand = TomlHand::load(file)?;
    let scene = hand.scene(grasp)?;
    match picture.extension().and_then(|e| e.to_str()) {
        Some("svg") => {}
        _ => {
            return Err(Error::input(
                "--out",
                picture.display().to_string(),
                "a path ending in .svg",
            ));
        }
    }
    let title = format!(
        "{} — grasp {grasp} ({} contacts)",
        hand.spec.name,
        scene.contacts.len()
    );
    crate::write_atomic(picture, crate::picture::svg(&scene, &title).as_bytes())?;
    let _ = writeln!(out, "wrote {}", picture.display());
    Ok(())
}

/// `handopt hand frames FILE.urdf [--posture JOINT=RAD]... [--json]`: every
/// link's world frame (4 × 4, rows) at a posture; unnamed joints 0, mimic
/// joints follow their drivers.
pub fn frames(
    file: &Path,
    posture: &[String],
    json: bool,
    out: &mut dyn Write,
) -> Result<(), Error> {
    let tree = handopt_model::urdf::UrdfTree::load(file)?;
    let mut p = std::collections::BTreeMap::new();
    for s in posture {
        let (k, v) = s.split_once('=').ok_or_else(|| {
            Error::input(
                "--posture",
                s,
                "JOINT=RADIANS (metres for a prismatic joint)",
            )
        })?;
        let v: f64 = v.trim().parse().map_err(|_| {
            Error::input(
                "--posture",
                k.trim(),
                format!("a number, got {:?}", v.trim()),
            )
        })?;
        p.insert(k.trim().to_string(), v);
    }
    let q = tree.joint_values(&p)?;
    let f = tree.frames(&q);
    if json {
        let links: Vec<serde_json::Value> = tree
            .links
            .iter()
            .zip(&f)
            .map(|(name, m)| {
                let rows: Vec<Vec<f64>> = (0..4)
                    .map(|r| (0..4).map(|c| m[(r, c)]).collect())
                    .collect();
                serde_json::json!({ "name": name, "frame": rows })
            })
            .collect();
        let doc = serde_json::json!({ "robot": tree.name, "links": links });
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
    } else {
        let _ = writeln!(
            out,
            "{} ({}): {} links, {} joints",
            tree.name,
            file.display(),
            tree.links.len(),
            tree.joints.len()
        );
        let _ = writeln!(
            out,
            "{:<28} {:>10} {:>10} {:>10}  (m, root frame)",
            "link", "x", "y", "z"
        );
        for (name, m) in tree.links.iter().zip(&f) {
            let _ = writeln!(
                out,
                "{name:<28} {:>10.5} {:>10.5} {:>10.5}",
                m[(0, 3)],
                m[(1, 3)],
                m[(2, 3)]
            );
        }
    }
    Ok(())
}
