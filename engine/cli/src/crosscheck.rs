//! `handopt crosscheck FILE [--grasp G]... [--design D] [--python PY]
//! [--json]`: each grasp closed in rapier (`handopt simulate`) and in
//! MuJoCo (the exported MJCF run by `scripts/mujoco/close.py` in a Python
//! that has the `mujoco` package), both scored by handopt, side by side.

use crate::args::ClosingArgs;
use clap::Args;
use handopt_core::{Design, Error};
use handopt_model::TomlHand;
use handopt_sim::crosscheck::{ForeignClosing, ForeignScore, score};
use handopt_sim::{SimOptions, SimResult, simulate};
use rayon::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The MuJoCo closing, carried in the binary (written next to each model).
const CLOSE_PY: &str = include_str!("../../../scripts/mujoco/close.py");

#[derive(Args, Debug)]
pub struct CrosscheckArgs {
    #[command(flatten)]
    pub on: ClosingArgs,
    /// A Python with the `mujoco` and `numpy` packages (`bash
    /// scripts/mujoco/setup.sh` makes one: target/mujoco-venv/bin/python).
    #[arg(long, env = "HANDOPT_MUJOCO_PYTHON", default_value = "python3")]
    pub python: PathBuf,
    /// Print JSON: per grasp both closings and their scores.
    #[arg(long)]
    pub json: bool,
}

/// One grasp in both engines.
#[derive(Serialize)]
struct Row {
    grasp: String,
    rapier: SimResult,
    mujoco: ForeignClosing,
    mujoco_scored: Option<ForeignScore>,
    /// Σ of rapier's normal forces in its last phase (N).
    rapier_normal_force_n: f64,
    /// Σ normal force, MuJoCo relative to rapier, of the last phases.
    normal_force_difference: Option<f64>,
    /// The largest joint difference at the end of the last phases (rad).
    posture_difference_rad: Option<f64>,
}

pub fn run(a: &CrosscheckArgs, out: &mut dyn Write) -> Result<(), Error> {
    let (hand, arg, grasps) = a.on.load()?;
    let opts = SimOptions {
        tendon_force_n: a.on.tendon_force,
        ..Default::default()
    };
    opts.check()?;
    let dir = scratch()?;
    let rows: Result<Vec<Row>, Error> = grasps
        .par_iter()
        .map(|g| one(&hand, g, &arg.design, &opts, &a.python, &dir).map_err(|e| arg.blame(e)))
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    let rows = rows?;
    if a.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| Error::input("crosscheck", "", e.to_string()))?;
        let _ = writeln!(out, "{text}");
    } else {
        table(out, &hand, &opts, &rows);
    }
    Ok(())
}

/// A private folder for the models and the script.
fn scratch() -> Result<PathBuf, Error> {
    let dir = std::env::temp_dir().join(format!("handopt-crosscheck-{}", std::process::id()));
    let io = |e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    };
    std::fs::create_dir_all(&dir).map_err(io)?;
    std::fs::write(dir.join("close.py"), CLOSE_PY).map_err(io)?;
    Ok(dir)
}

fn one(
    hand: &TomlHand,
    grasp: &str,
    design: &Design,
    opts: &SimOptions,
    python: &Path,
    dir: &Path,
) -> Result<Row, Error> {
    let rapier = simulate(hand, grasp, design, opts)?;
    let xml = handopt_sim::mjcf::export(hand, design, Some(grasp), opts)?;
    let model = dir.join(format!("{grasp}.xml"));
    std::fs::write(&model, xml).map_err(|e| Error::Io {
        path: model.display().to_string(),
        source: e,
    })?;
    let mujoco = run_mujoco(python, &dir.join("close.py"), &model, opts)?;
    let mujoco_scored = mujoco
        .last()
        .map(|p| score(hand, grasp, design, p))
        .transpose()?;
    let last = rapier.last();
    // + 0.0: an empty sum is −0.
    let rapier_sum = last.contacts.iter().map(|c| c.normal_force).sum::<f64>() + 0.0;
    let normal_force_difference = mujoco_scored
        .as_ref()
        .filter(|_| rapier_sum > 0.0)
        .map(|s| s.summed_normal_force_n / rapier_sum - 1.0);
    let names = hand.body.names();
    let posture_difference_rad = mujoco.last().map(|p| {
        names
            .iter()
            .zip(&last.posture_rad)
            .filter_map(|(n, q)| p.posture_rad.get(n).map(|m| (m - q).abs()))
            .fold(0.0, f64::max)
    });
    Ok(Row {
        grasp: grasp.into(),
        rapier,
        mujoco,
        mujoco_scored,
        rapier_normal_force_n: rapier_sum,
        normal_force_difference,
        posture_difference_rad,
    })
}

/// The exit status of `close.py` when MuJoCo refused the model.
const MUJOCO_REFUSED: i32 = 3;

/// Run `close.py` on one model; its JSON, or an error that says how to get
/// a Python with MuJoCo.
fn run_mujoco(
    python: &Path,
    script: &Path,
    model: &Path,
    opts: &SimOptions,
) -> Result<ForeignClosing, Error> {
    let fail = |why: String| {
        Error::input(
            "--python",
            python.display().to_string(),
            format!(
                "a Python with the mujoco and numpy packages (`bash scripts/mujoco/setup.sh` makes target/mujoco-venv/bin/python): {why}"
            ),
        )
    };
    let output = std::process::Command::new(python)
        .arg(script)
        .arg(model)
        .arg("--max-time")
        .arg(opts.max_time_s.to_string())
        .output()
        .map_err(|e| fail(e.to_string()))?;
    if !output.status.success() {
        let err = String::from_utf8_lossy(&output.stderr);
        let last = err
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| !l.is_empty())
            .unwrap_or("")
            .to_string();
        // close.py's REFUSED: the Python and MuJoCo work; the exported model
        // is what MuJoCo would not compile.
        if output.status.code() == Some(MUJOCO_REFUSED) {
            return Err(Error::Failed(format!(
                "MuJoCo refused the exported model {} (a defect of the export; {last})",
                model.display()
            )));
        }
        let why = if last.is_empty() {
            format!("it exited with {} and printed nothing", output.status)
        } else {
            last
        };
        return Err(fail(why));
    }
    serde_json::from_slice(&output.stdout).map_err(|e| {
        Error::Failed(format!(
            "{}: MuJoCo's closing printed what handopt cannot read: {e}",
            script.display()
        ))
    })
}

fn table(out: &mut dyn Write, hand: &TomlHand, opts: &SimOptions, rows: &[Row]) {
    let _ = writeln!(
        out,
        "{} at {} N per tendon: rapier against MuJoCo, the last phase of each closing",
        hand.spec.name, opts.tendon_force_n
    );
    let _ = writeln!(
        out,
        "{:<12} {:>14} {:>14} {:>11} {:>11} {:>8} {:>9} {:>9} {:>9}",
        "grasp", "rapier", "mujoco", "ΣFn rap N", "ΣFn mj N", "ΔΣFn", "max Δq", "Qε rap", "Qε mj"
    );
    for r in rows {
        let last = r.rapier.last();
        let verdict =
            |status: &str, held: bool| format!("{status}{}", if held { ", held" } else { "" });
        let mj_status = r.mujoco.last().map_or("—", |p| p.status.name());
        let (mj_held, mj_sum, mj_q) = r
            .mujoco_scored
            .as_ref()
            .map_or((false, f64::NAN, f64::NAN), |s| {
                (s.held, s.summed_normal_force_n, s.q_eps)
            });
        let pct = |x: Option<f64>| x.map_or("—".into(), |d| format!("{:+.1} %", 100.0 * d));
        let _ = writeln!(
            out,
            "{:<12} {:>14} {:>14} {:>11.3} {:>11.3} {:>8} {:>9} {:>9.4} {:>9.4}",
            r.grasp,
            verdict(last.status.name(), r.rapier.held),
            verdict(mj_status, mj_held),
            r.rapier_normal_force_n,
            mj_sum,
            pct(r.normal_force_difference),
            r.posture_difference_rad
                .map_or("—".into(), |d| format!("{d:.3}")),
            r.rapier.q_eps,
            mj_q
        );
    }
}
