//! `handopt preload FILE [--design D] [--grasp G]... [--method qp|grid]
//! [--aggregate l2|sum|max] [--step RAD] [--json]`: the spring pre-loads
//! that minimise the unbalanced joint torque of a design (the article's
//! step 2; `handopt_metrics::unbalanced`).

use crate::args::{AggregateArg, MethodArg};
use clap::Args;
use handopt_core::{Error, GraspSystem, Registry};
use handopt_metrics::preload::{PreloadOptions, PreloadReport};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct PreloadArgs {
    /// A hand file with tendons, springs and grasps.
    pub file: PathBuf,
    /// Design file (TOML or JSON table of parameter = value).
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Grasp(s) (default: all).
    #[arg(long)]
    pub grasp: Vec<String>,
    /// qp: exact convex solve, then rounded to the grid and polished
    /// (default); grid: the article's exhaustive search.
    #[arg(long, value_enum, default_value_t = MethodArg::Qp)]
    pub method: MethodArg,
    /// How the grasps' torques combine: l2 (the article), sum or max.
    #[arg(long, value_enum, default_value_t = AggregateArg::L2)]
    pub aggregate: AggregateArg,
    /// Grid step of the pre-loads (rad; the article's precision 0.01).
    #[arg(long, default_value_t = 0.01)]
    pub step: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Grid searches of at least this many points report progress.
const PROGRESS_MIN_POINTS: u64 = 1_000_000;

/// Progress of a grid search: a bar with an estimate on a terminal, else a
/// line to `err` at each tenth of the grid (searches of at least
/// [`PROGRESS_MIN_POINTS`] points only, so small solves stay quiet).
struct GridProgress<'a> {
    bar: Option<ProgressBar>,
    err: &'a mut dyn Write,
    start: Instant,
    tenths: u64,
}

impl GridProgress<'_> {
    fn seen(&mut self, done: u64, total: u64) {
        if total < PROGRESS_MIN_POINTS {
            return;
        }
        if let Some(b) = &self.bar {
            b.set_length(total);
            b.set_position(done);
            return;
        }
        let tenths = done * 10 / total;
        if tenths > self.tenths {
            self.tenths = tenths;
            let el = self.start.elapsed().as_secs_f64();
            let eta = el / done as f64 * (total - done) as f64;
            let _ = writeln!(
                self.err,
                "grid {done}/{total} points, elapsed {el:.1} s, eta {eta:.0} s"
            );
        }
    }
}

/// Solve for the pre-loads (errors name the options; `flags` shows them as flags).
pub fn solve(
    grasps: &[GraspSystem],
    a: &PreloadArgs,
    err: &mut dyn Write,
) -> Result<PreloadReport, Error> {
    let o = PreloadOptions::new(a.method.into(), a.aggregate.into(), a.step)?;
    let bar = crate::bar_on_stderr().then(|| {
        let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr_with_hz(10));
        b.set_style(
            ProgressStyle::with_template(
                "grid [{bar:30}] {human_pos}/{human_len} points eta {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        b
    });
    let p = RefCell::new(GridProgress {
        bar,
        err,
        start: Instant::now(),
        tenths: 0,
    });
    let r = handopt_metrics::preload::solve(grasps, &o, &|d, t| p.borrow_mut().seen(d, t));
    if let Some(b) = &p.borrow().bar {
        b.finish_and_clear();
    }
    r
}

pub fn run(
    registry: &Registry,
    a: &PreloadArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    let hand = registry.load_hand(&a.file)?;
    let arg = crate::args::DesignArg::load(a.design.as_deref())?;
    let design = &arg.design;
    let names = crate::args::chosen_grasps(&a.grasp, || hand.grasps());
    let grasps = names
        .iter()
        .map(|g| hand.grasp_system(g, design).map_err(|e| arg.blame(e)))
        .collect::<Result<Vec<_>, _>>()?;
    let doc = solve(&grasps, a, err)?;
    if a.json {
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
        return Ok(());
    }
    let _ = writeln!(
        out,
        "{} ({}): pre-loads by {} ({} aggregate), {:.3} ms",
        hand.name(),
        a.file.display(),
        doc.method,
        doc.aggregate,
        doc.seconds * 1e3
    );
    let _ = writeln!(
        out,
        "objective {:.6e} N·m on the {} rad grid (continuous optimum {:.6e})",
        doc.objective, a.step, doc.objective_continuous
    );
    for (k, v) in &doc.theta0 {
        let _ = writeln!(out, "  {k:<20} {v:.2} rad");
    }
    for g in &doc.per_grasp {
        let _ = writeln!(
            out,
            "  {:<12} unbalanced torque {:.4e} N·m",
            g.grasp, g.unbalanced_torque
        );
    }
    Ok(())
}
