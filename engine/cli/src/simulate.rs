//! `handopt simulate FILE [--grasp G]... [--design D] [--tendon-force N]
//! [--gravity] [--max-time S] [--json] [--out DIR]`: close the hand on each
//! grasp's object in the physics engine (grasps in parallel) and report the
//! contact forces, whether the object is held, and the force-weighted Q_eps.

use clap::Args;
use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use handopt_sim::{SimOptions, SimResult, simulate};
use rayon::prelude::*;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// A tendon-form hand file.
    pub file: PathBuf,
    /// Grasp(s) (default: all).
    #[arg(long)]
    pub grasp: Vec<String>,
    /// Design file (TOML or JSON table of parameter = value).
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Force of every tendon, N (the equal effort).
    #[arg(long, default_value_t = SimOptions::default().tendon_force_n)]
    pub tendon_force: f64,
    /// Gravity on the object (−9.81 m/s² along world −z).
    #[arg(long)]
    pub gravity: bool,
    /// How far each tendon-driven joint starts opened from the grasp posture, rad.
    #[arg(long, default_value_t = SimOptions::default().open_rad)]
    pub open: f64,
    /// Hold the object fixed: the forces the hand closes with.
    #[arg(long)]
    pub fixed_object: bool,
    /// Multibody (reduced-coordinate) joints instead of impulse joints.
    #[arg(long)]
    pub multibody: bool,
    /// Time limit, s.
    #[arg(long, default_value_t = SimOptions::default().max_time_s)]
    pub max_time: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write `simulate.json`, a picture of each grasp's final pose
    /// (`<grasp>.svg`: three views, the simulated contacts and normals) and
    /// its force-weighted wrench space (`<grasp>_gws.svg`) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: &SimulateArgs, out: &mut dyn Write) -> Result<(), Error> {
    let hand = TomlHand::load(&a.file)?;
    let design = match &a.design {
        Some(p) => Design::load(p)?,
        None => Design::new(),
    };
    let grasps = if a.grasp.is_empty() {
        hand.grasps()
    } else {
        a.grasp.clone()
    };
    let opts = SimOptions {
        tendon_force_n: a.tendon_force,
        gravity: a.gravity,
        max_time_s: a.max_time,
        open_rad: a.open,
        fixed_object: a.fixed_object,
        multibody: a.multibody,
        ..SimOptions::default()
    };
    let results: Vec<SimResult> = grasps
        .par_iter()
        .map(|g| simulate(&hand, g, &design, &opts))
        .collect::<Result<_, _>>()?;
    let doc = serde_json::json!({
        "hand": hand.spec.name,
        "file": a.file.display().to_string(),
        "tendon_force_n": a.tendon_force,
        "gravity": a.gravity,
        "results": results,
    });
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::input("simulate", "", e.to_string()))?;
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::input(dir.display().to_string(), "", e.to_string()))?;
        crate::write_atomic(&dir.join("simulate.json"), text.as_bytes())?;
        for r in &results {
            let scene = handopt_sim::final_scene(&hand, r)?;
            let status = serde_json::to_value(r.status)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default();
            let title = format!(
                "{} at {} N: {status}{} · {} contacts · Σ fn {:.2} N · Q_eps {:.4}",
                r.grasp,
                a.tendon_force,
                if r.held { ", held" } else { "" },
                r.contacts.len(),
                r.contacts.iter().map(|c| c.normal_force).sum::<f64>(),
                r.q_eps
            );
            let svg = crate::picture::svg(&scene, &title);
            crate::write_atomic(&dir.join(format!("{}.svg", r.grasp)), svg.as_bytes())?;
            let (points, rho) = handopt_sim::weighted_wrench_points(&hand, &design, r)?;
            let gws = crate::plot::gws_projections(
                &format!(
                    "{} — {}: force-weighted grasp wrench space (ρ = {:.1} mm)",
                    hand.spec.name,
                    r.grasp,
                    rho * 1e3
                ),
                &points,
                r.q_eps,
            );
            crate::write_atomic(&dir.join(format!("{}_gws.svg", r.grasp)), gws.as_bytes())?;
        }
    }
    if a.json {
        let _ = writeln!(out, "{text}");
        return Ok(());
    }
    let _ = writeln!(
        out,
        "{} — tendon force {} N{}",
        hand.spec.name,
        a.tendon_force,
        if a.gravity { ", gravity on" } else { "" }
    );
    let _ = writeln!(
        out,
        "{:<12} {:<12} {:>5} {:>7} {:>9} {:>8} {:>10} {:>11} {:>10}",
        "grasp",
        "status",
        "held",
        "time s",
        "moved mm",
        "contacts",
        "Σ fn N",
        "q_eps (fw)",
        "q_eps (1)"
    );
    for r in &results {
        let status = serde_json::to_value(r.status)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{:<12} {:<12} {:>5} {:>7.3} {:>9.3} {:>8} {:>10.3} {:>11.4e} {:>10.4e}",
            r.grasp,
            status,
            if r.held { "yes" } else { "no" },
            r.time_s,
            r.object_displacement_m * 1e3,
            r.contacts.len(),
            r.contacts.iter().map(|c| c.normal_force).sum::<f64>(),
            r.q_eps,
            r.q_eps_unweighted
        );
    }
    Ok(())
}
