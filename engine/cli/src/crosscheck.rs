//! `handopt crosscheck FILE [--grasp G]... [--design D] [--tendon-force N |
//! --stroke M] [--resist] [--python PY] [--json]`: each grasp simulated in
//! rapier and in MuJoCo (`simulate --engine rapier|mujoco`: one protocol,
//! one scoring), side by side; with `--resist`, the resistance per
//! direction in both.

use crate::args::ClosingArgs;
use clap::Args;
use handopt_core::Error;
use handopt_model::TomlHand;
use handopt_sim::{EngineKind, SimOptions, SimResult, simulate};
use rayon::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CrosscheckArgs {
    #[command(flatten)]
    pub on: ClosingArgs,
    /// Equal effort as equal stroke (m) instead of equal force.
    #[arg(long, value_name = "M", conflicts_with = "tendon_force")]
    pub stroke: Option<f64>,
    /// The disturbance resistance too (`simulate --resist`), in both engines.
    #[arg(long)]
    pub resist: bool,
    /// A Python with the `mujoco` and `numpy` packages (default:
    /// $HANDOPT_MUJOCO_PYTHON, else target/mujoco-venv made by `bash
    /// scripts/mujoco/setup.sh`, else python3).
    #[arg(long, value_name = "PY")]
    pub python: Option<PathBuf>,
    /// Print JSON: per grasp both results and their differences.
    #[arg(long)]
    pub json: bool,
}

/// One grasp in both engines.
#[derive(Serialize)]
struct Row {
    grasp: String,
    rapier: SimResult,
    mujoco: SimResult,
    /// Σ normal force of the last phases (N).
    rapier_normal_force_n: f64,
    mujoco_normal_force_n: f64,
    /// Σ normal force, MuJoCo relative to rapier.
    normal_force_difference: Option<f64>,
    /// The largest joint difference at the end of the last phases (rad).
    posture_difference_rad: f64,
}

pub fn run(a: &CrosscheckArgs, out: &mut dyn Write) -> Result<(), Error> {
    let (hand, arg, grasps) = a.on.load()?;
    let opts = SimOptions {
        tendon_force_n: a.on.tendon_force,
        stroke_m: a.stroke,
        drive_torque_nm: a.on.drive_torque,
        resist: a.resist,
        python: a.python.clone(),
        ..Default::default()
    };
    let mujoco = SimOptions {
        engine: EngineKind::Mujoco,
        ..opts.clone()
    };
    mujoco.check()?;
    let rows = grasps
        .par_iter()
        .map(|g| {
            let both = (
                simulate(&hand, g, &arg.design, &opts),
                simulate(&hand, g, &arg.design, &mujoco),
            );
            match both {
                (Ok(r), Ok(m)) => Ok(row(g, r, m)),
                (Err(e), _) | (_, Err(e)) => Err(arg.blame(e)),
            }
        })
        .collect::<Result<Vec<Row>, Error>>()?;
    if a.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| Error::input("crosscheck", "", e.to_string()))?;
        let _ = writeln!(out, "{text}");
    } else {
        table(out, &hand, &rows);
        if a.resist {
            resist_table(out, &rows);
        }
    }
    Ok(())
}

fn row(grasp: &str, rapier: SimResult, mujoco: SimResult) -> Row {
    // + 0.0: an empty sum is −0.
    let sum = |r: &SimResult| {
        r.last()
            .contacts
            .iter()
            .map(|c| c.normal_force)
            .sum::<f64>()
            + 0.0
    };
    let (rs, ms) = (sum(&rapier), sum(&mujoco));
    let posture_difference_rad = rapier
        .last()
        .posture_rad
        .iter()
        .zip(&mujoco.last().posture_rad)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    Row {
        grasp: grasp.into(),
        normal_force_difference: (rs > 0.0).then(|| ms / rs - 1.0),
        rapier_normal_force_n: rs,
        mujoco_normal_force_n: ms,
        posture_difference_rad,
        rapier,
        mujoco,
    }
}

fn verdict(r: &SimResult) -> String {
    format!(
        "{}{}",
        r.last().status.name(),
        if r.held { ", held" } else { "" }
    )
}

fn table(out: &mut dyn Write, hand: &TomlHand, rows: &[Row]) {
    let Some(first) = rows.first() else {
        return;
    };
    let effort = first.rapier.effort.describe();
    let _ = writeln!(
        out,
        "{} at {effort}: {} against {}, the last phase of each closing",
        hand.spec.name, first.rapier.settings.engine, first.mujoco.settings.engine
    );
    let _ = writeln!(
        out,
        "{:<12} {:>16} {:>16} {:>11} {:>11} {:>8} {:>9} {:>9} {:>9}",
        "grasp", "rapier", "mujoco", "ΣFn rap N", "ΣFn mj N", "ΔΣFn", "max Δq", "Qε rap", "Qε mj"
    );
    for r in rows {
        let pct = r
            .normal_force_difference
            .map_or("—".into(), |d| format!("{:+.1} %", 100.0 * d));
        let _ = writeln!(
            out,
            "{:<12} {:>16} {:>16} {:>11.3} {:>11.3} {:>8} {:>9.3} {:>9.4} {:>9.4}",
            r.grasp,
            verdict(&r.rapier),
            verdict(&r.mujoco),
            r.rapier_normal_force_n,
            r.mujoco_normal_force_n,
            pct,
            r.posture_difference_rad,
            r.rapier.q_eps,
            r.mujoco.q_eps
        );
    }
}

/// Per grasp, each engine's minimum and mean, then per direction the load
/// resisted in rapier / MuJoCo and what ended each (s slip, c compliance,
/// x cap, d diverged).
fn resist_table(out: &mut dyn Write, rows: &[Row]) {
    use crate::simulate::AXES as NAMES;
    let _ = writeln!(
        out,
        "\nresistance, rapier / MuJoCo (N; s slip, c compliance, x cap, d diverged)"
    );
    let _ = writeln!(
        out,
        "{:<12} {:>15} {:>15}  {}",
        "grasp",
        "min",
        "mean",
        NAMES.map(|n| format!("{n:>13}")).join("")
    );
    for r in rows {
        let (Some(Some(a)), Some(Some(b))) = (&r.rapier.resist, &r.mujoco.resist) else {
            let why = |s: &SimResult| match (&s.resist, &s.resist_reason) {
                (Some(Some(m)), _) => format!("min {:.3} N, mean {:.3} N", m.min, m.mean),
                (_, Some(why)) => why.clone(),
                _ => "not measured".into(),
            };
            let _ = writeln!(
                out,
                "{:<12} rapier: {}; mujoco: {}",
                r.grasp,
                why(&r.rapier),
                why(&r.mujoco)
            );
            continue;
        };
        let mark = |l: handopt_sim::Limit| match l {
            handopt_sim::Limit::Slip => 's',
            handopt_sim::Limit::Compliance => 'c',
            handopt_sim::Limit::Cap => 'x',
            handopt_sim::Limit::Diverged => 'd',
        };
        let cells: String = a
            .directions
            .iter()
            .zip(&b.directions)
            .take(NAMES.len())
            .map(|(x, y)| {
                let cell = format!(
                    "{:.2}{}/{:.2}{}",
                    x.resisted,
                    mark(x.limit),
                    y.resisted,
                    mark(y.limit)
                );
                format!("{cell:>13}")
            })
            .collect();
        let _ = writeln!(
            out,
            "{:<12} {:>15} {:>15}  {cells}",
            r.grasp,
            format!("{:.3}/{:.3}", a.min, b.min),
            format!("{:.3}/{:.3}", a.mean, b.mean)
        );
    }
}
