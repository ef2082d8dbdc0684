//! `handopt simulate FILE [--grasp G]... [--design D] [--tendon-force N]
//! [--gravity] [--max-time S] [--json] [--out DIR]`: close the hand on each
//! grasp's object in the physics engine (grasps in parallel) and report the
//! contact forces, whether the object is held, and the force-weighted Q_eps.

use crate::args::ClosingArgs;
use clap::Args;
use handopt_core::{Design, Error};
use handopt_model::TomlHand;
use handopt_sim::{EngineKind, Protocol, SimOptions, SimResult, simulate};
use rayon::prelude::*;
use std::io::Write;
use std::path::PathBuf;

/// `--engine`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum EngineArg {
    /// rapier3d (f64), in process (default).
    Rapier,
    /// MuJoCo (the PyPI wheel) in a worker process: `--python`, or the venv
    /// `bash scripts/mujoco/setup.sh` makes.
    Mujoco,
}

impl From<EngineArg> for EngineKind {
    fn from(e: EngineArg) -> Self {
        match e {
            EngineArg::Rapier => EngineKind::Rapier,
            EngineArg::Mujoco => EngineKind::Mujoco,
        }
    }
}

/// `--protocol`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ProtocolArg {
    /// Close on the object held at its planned pose, then release it (default).
    TwoPhase,
    /// Close on the object held fixed (phase 1 alone).
    Fixed,
    /// Close on a free object from the start.
    Free,
}

impl From<ProtocolArg> for Protocol {
    fn from(p: ProtocolArg) -> Self {
        match p {
            ProtocolArg::TwoPhase => Protocol::TwoPhase,
            ProtocolArg::Fixed => Protocol::Fixed,
            ProtocolArg::Free => Protocol::Free,
        }
    }
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub on: ClosingArgs,
    /// Equal effort as equal stroke instead of equal force: every actuator
    /// pulls its tendon by M metres through the tendon's series stiffness.
    #[arg(long, value_name = "M", conflicts_with = "tendon_force")]
    pub stroke: Option<f64>,
    /// How the closing runs: the object held then released, held
    /// throughout, or free from the start.
    #[arg(long, value_enum, default_value = "two-phase")]
    pub protocol: ProtocolArg,
    /// Gravity on the free object (−9.81 m/s² along world −z).
    #[arg(long)]
    pub gravity: bool,
    /// After the release, gravity along ±x, ±y, ±z in turn, each until rest.
    #[arg(long)]
    pub shake: bool,
    /// How far each tendon-driven joint starts opened from the grasp posture, rad.
    #[arg(long, default_value_t = SimOptions::default().open_rad)]
    pub open: f64,
    /// Multibody (reduced-coordinate) joints instead of impulse joints.
    #[arg(long)]
    pub multibody: bool,
    /// Time limit of each phase, s.
    #[arg(long, default_value_t = SimOptions::default().max_time_s)]
    pub max_time: f64,
    /// Time step, s.
    #[arg(long, default_value_t = SimOptions::default().dt_s)]
    pub dt: f64,
    /// Solver iterations (substeps) per step.
    #[arg(long, default_value_t = SimOptions::default().iterations)]
    pub iterations: usize,
    /// Contact stiffness as the engine's contact natural frequency, Hz.
    #[arg(long, default_value_t = SimOptions::default().contact_hz)]
    pub contact_hz: f64,
    /// Joint damping, N·m·s/rad.
    #[arg(long, default_value_t = SimOptions::default().damping_nms_per_rad)]
    pub damping: f64,
    /// After the release, the disturbance resistance: along ±x, ±y, ±z
    /// forces and ±x, ±y, ±z torques (÷ the torque scale ρ), each from the
    /// rested grasp, the largest load under which the object comes to rest
    /// within 2 mm and 2° (each trial load ramped in, then held until rest).
    #[arg(long)]
    pub resist: bool,
    /// With --resist: N more directions spread on the 6-D sphere (seeded).
    #[arg(long, value_name = "N")]
    pub directions: Option<usize>,
    /// Seed of the extra directions.
    #[arg(long, default_value_t = SimOptions::default().resist_seed)]
    pub resist_seed: u64,
    /// Ramp rate of the load, N/s.
    #[arg(long, default_value_t = SimOptions::default().resist_rate_n_per_s)]
    pub resist_rate: f64,
    /// Cap of the load, N.
    #[arg(long, default_value_t = SimOptions::default().resist_cap_n)]
    pub resist_cap: f64,
    /// The physics engine.
    #[arg(long, value_enum, default_value = "rapier")]
    pub engine: EngineArg,
    /// With --engine mujoco: MuJoCo's solver iterations per step.
    #[arg(long, default_value_t = SimOptions::default().mujoco_iterations)]
    pub mujoco_iterations: usize,
    /// With --engine mujoco: MuJoCo's no-slip iterations per step.
    #[arg(long, default_value_t = SimOptions::default().mujoco_noslip_iterations)]
    pub mujoco_noslip: usize,
    /// With --engine mujoco: a Python with the `mujoco` and `numpy`
    /// packages (default: $HANDOPT_MUJOCO_PYTHON, else target/mujoco-venv
    /// made by `bash scripts/mujoco/setup.sh`, else python3).
    #[arg(long, value_name = "PY")]
    pub python: Option<PathBuf>,
    /// Record each phase's frames in the JSON (`trajectory`: at most 200 per
    /// phase), for playback by `handopt view --sim`.
    #[arg(long)]
    pub trajectory: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write `simulate.json`, a picture of each grasp's final pose
    /// (`<grasp>.svg`: three views, the simulated contacts and normals),
    /// its force-weighted wrench space (`<grasp>_gws.svg`) and the 3-D view
    /// of them all (`view.html`, as `handopt view --sim`) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl SimulateArgs {
    fn options(&self) -> Result<SimOptions, Error> {
        if self.directions == Some(0) {
            return Err(Error::input(
                "--directions",
                "",
                "1 or more extra directions (the 12 axis directions are always loaded)",
            ));
        }
        Ok(SimOptions {
            tendon_force_n: self.on.tendon_force,
            stroke_m: self.stroke,
            drive_torque_nm: self.on.drive_torque,
            gravity: self.gravity,
            shake: self.shake,
            open_rad: self.open,
            max_time_s: self.max_time,
            dt_s: self.dt,
            iterations: self.iterations,
            contact_hz: self.contact_hz,
            damping_nms_per_rad: self.damping,
            protocol: self.protocol.into(),
            multibody: self.multibody,
            resist: self.resist,
            resist_directions: self.directions.unwrap_or(0),
            resist_seed: self.resist_seed,
            resist_rate_n_per_s: self.resist_rate,
            resist_cap_n: self.resist_cap,
            engine: self.engine.into(),
            mujoco_iterations: self.mujoco_iterations,
            mujoco_noslip_iterations: self.mujoco_noslip,
            python: self.python.clone(),
            trajectory: self.trajectory,
        })
    }
}

pub fn run(a: &SimulateArgs, out: &mut dyn Write) -> Result<(), Error> {
    let opts = a.options()?;
    opts.check()?;
    if let Some(dir) = &a.out {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::input(
                dir.display().to_string(),
                "--out",
                "a directory to write into (this is a file)",
            ));
        }
    }
    let (hand, arg, grasps) = a.on.load()?;
    let design = &arg.design;
    let results: Vec<SimResult> = grasps
        .par_iter()
        .map(|g| simulate(&hand, g, design, &opts).map_err(|e| arg.blame(e)))
        .collect::<Result<_, _>>()?;
    let doc = serde_json::json!({
        "hand": hand.spec.name,
        "file": a.on.file.display().to_string(),
        "tendon_force_n": a.stroke.is_none().then_some(a.on.tendon_force),
        "stroke_m": a.stroke,
        "protocol": opts.protocol,
        "gravity": a.gravity,
        "results": results,
    });
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::input("simulate", "", e.to_string()))?;
    if let Some(dir) = &a.out {
        write_out(dir, &text, &hand, design, &results, &opts)?;
    }
    if a.json {
        let _ = writeln!(out, "{text}");
        return Ok(());
    }
    table(out, &hand, &opts, &results);
    if opts.resist {
        resist_table(out, &opts, &results);
    }
    Ok(())
}

fn write_out(
    dir: &std::path::Path,
    text: &str,
    hand: &TomlHand,
    design: &Design,
    results: &[SimResult],
    opts: &SimOptions,
) -> Result<(), Error> {
    let effort = &effort(opts, results);
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::input(dir.display().to_string(), "", e.to_string()))?;
    crate::write_atomic(&dir.join("simulate.json"), text.as_bytes())?;
    for r in results {
        let scene = handopt_sim::final_scene(hand, r)?;
        let last = r.last();
        let title = format!(
            "{} at {}: {}{} · {} contacts · Σ fn {:.2} N · Q_eps {:.4}",
            r.grasp,
            effort,
            r.status.name(),
            if r.held { ", held" } else { "" },
            last.contacts.len(),
            last.contacts.iter().map(|c| c.normal_force).sum::<f64>(),
            r.q_eps
        );
        let svg = crate::picture::svg(&scene, &title);
        crate::write_atomic(&dir.join(format!("{}.svg", r.grasp)), svg.as_bytes())?;
        let (points, rho) = handopt_sim::weighted_wrench_points(hand, design, r)?;
        let gws = handopt_study::plot::gws_projections(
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
    // The 3-D view of the same results (played back with --trajectory).
    let doc: serde_json::Value = serde_json::from_str(text).expect("the JSON just written");
    let sims = handopt_view::sim::from_value(&doc, hand, "simulate.json")?;
    let grasps: Vec<String> = results.iter().map(|r| r.grasp.clone()).collect();
    let view = handopt_view::build(hand, design, &grasps, &sims, opts)?;
    let title = format!("{} — simulate at {effort}", hand.spec.name);
    crate::write_atomic(
        &dir.join("view.html"),
        handopt_view::html(&view, &title).as_bytes(),
    )?;
    Ok(())
}

/// The effort, as a reader says it (the results' own: a coupled hand's
/// is its drive torque).
fn effort(opts: &SimOptions, results: &[SimResult]) -> String {
    match results.first() {
        Some(r) => r.effort.describe(),
        None => handopt_sim::EffortUsed::phrase(Some(opts.tendon_force_n), opts.stroke_m, None),
    }
}

/// The engine and its settings, as the results report them.
fn engine_line(opts: &SimOptions, results: &[SimResult]) -> String {
    let Some(s) = results.first().map(|r| &r.settings) else {
        return opts.engine.name().to_string();
    };
    match (&s.mujoco, s.contact_hz, s.iterations) {
        (Some(m), ..) => format!(
            "{}: step {} ms, {} solver and {} no-slip iterations, solref {:?}",
            s.engine,
            s.dt_s * 1e3,
            m.iterations,
            m.noslip_iterations,
            m.solref
        ),
        (None, Some(hz), Some(it)) => format!(
            "{}: contacts {hz} Hz, step {} ms, {it} iterations",
            s.engine,
            s.dt_s * 1e3
        ),
        _ => s.engine.clone(),
    }
}

/// One line per grasp and phase.
fn table(out: &mut dyn Write, hand: &TomlHand, opts: &SimOptions, results: &[SimResult]) {
    let _ = writeln!(
        out,
        "{} — {}, {} protocol{} ({})",
        hand.spec.name,
        effort(opts, results),
        opts.protocol.name(),
        if opts.gravity { ", gravity on" } else { "" },
        engine_line(opts, results)
    );
    let _ = writeln!(
        out,
        "{:<12} {:<8} {:<17} {:>5} {:>7} {:>9} {:>8} {:>8} {:>9} {:>11} {:>10}",
        "grasp",
        "phase",
        "status",
        "held",
        "time s",
        "moved mm",
        "contacts",
        "Σ fn N",
        "depth µm",
        "q_eps (fw)",
        "q_eps (1)"
    );
    for r in results {
        let phases = [
            Some(("closing", &r.closing)),
            r.release.as_ref().map(|p| ("release", p)),
        ];
        for (name, p) in phases.into_iter().flatten() {
            // The verdict goes on the phase it is made on.
            let verdict = match (r.protocol, name) {
                (Protocol::Fixed, _) | (Protocol::TwoPhase, "closing") => "",
                _ if r.held => "yes",
                _ => "no",
            };
            let _ = writeln!(
                out,
                "{:<12} {:<8} {:<17} {:>5} {:>7.3} {:>9.3} {:>8} {:>8.3} {:>9.1} {:>11.4e} {:>10.4e}",
                r.grasp,
                name,
                p.status.name(),
                verdict,
                p.time_s,
                p.object_displacement_m * 1e3,
                p.contacts.len(),
                p.contacts.iter().map(|c| c.normal_force).sum::<f64>(),
                p.max_penetration_m * 1e6,
                p.q_eps,
                p.q_eps_unweighted
            );
            for l in &p.locked_links {
                let f: f64 = p
                    .contacts
                    .iter()
                    .filter(|c| &c.link == l)
                    .map(|c| c.normal_force)
                    .sum();
                let _ = writeln!(
                    out,
                    "{:<12} {name}: {l}'s contact is locked ({f:.3} N through its joints' axes: no actuation sets it; docs/physics.md, \"Locked contacts\")",
                    ""
                );
            }
        }
        if let Some(why) = &r.reason {
            let _ = writeln!(out, "{:<12} {why}", "");
        }
    }
}

/// The axis directions' names, in `resist::directions` order.
pub(crate) const AXES: [&str; 12] = [
    "+fx", "-fx", "+fy", "-fy", "+fz", "-fz", "+mx", "-mx", "+my", "-my", "+mz", "-mz",
];

/// The resistance per grasp: min, mean, the weakest direction, then each
/// axis direction's resisted load (N; torques in N of ρ-scaled torque;
/// `≥` where capped).
fn resist_table(out: &mut dyn Write, opts: &SimOptions, results: &[SimResult]) {
    let _ = writeln!(
        out,
        "\nresistance: the largest load held (at rest within 2 mm and 2°; each trial ramped in at {} N/s, then held), cap {} N, torques ÷ ρ",
        opts.resist_rate_n_per_s, opts.resist_cap_n
    );
    let _ = writeln!(
        out,
        "{:<12} {:>7} {:>7} {:<24} {}",
        "grasp",
        "min N",
        "mean N",
        "weakest",
        AXES.map(|a| format!("{a:>6}")).join("")
    );
    for r in results {
        let Some(res) = &r.resist else { continue };
        let Some(m) = res else {
            let why = r.resist_reason.as_deref().unwrap_or("");
            let _ = writeln!(out, "{:<12} — {why}", r.grasp);
            continue;
        };
        let weakest = m
            .directions
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.resisted.total_cmp(&b.1.resisted))
            .map_or("—".to_string(), |(k, d)| {
                let name = AXES.get(k).map_or_else(
                    || format!("extra {}", k + 1 - AXES.len()),
                    |a| a.to_string(),
                );
                match d.first_slip.is_empty() {
                    true => name,
                    false => format!("{name} ({})", d.first_slip.join(", ")),
                }
            });
        let cells: String = m
            .directions
            .iter()
            .take(AXES.len())
            .map(|d| {
                let c = if d.capped { "≥" } else { "" };
                format!("{:>6}", format!("{c}{:.2}", d.resisted))
            })
            .collect();
        let _ = writeln!(
            out,
            "{:<12} {:>7.3} {:>7.3} {:<24} {cells}",
            r.grasp, m.min, m.mean, weakest
        );
    }
}
