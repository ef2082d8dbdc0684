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
