//! `handopt physics-stats --discovery RUN [--confirmation RUN] [--out DIR]`:
//! the decisive study's analysis (`handopt_study::physics_stats`) of the
//! merged runs' `rows.csv`, written to DIR, its verdicts printed.

use clap::Args;
use handopt_core::Error;
use handopt_study::physics_stats::{self, Settings};
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PhysicsStatsArgs {
    /// The discovery sample: a merged run directory of
    /// scripts/decisive_study.rhai (seed 1), or its rows.csv.
    #[arg(long, value_name = "RUN")]
    pub discovery: PathBuf,
    /// The confirmation sample (seed 2); without it no verdict is given.
    #[arg(long, value_name = "RUN")]
    pub confirmation: Option<PathBuf>,
    /// Output directory: report.md, metrics_vs_physics.json, rows.csv, residual plots.
    #[arg(long, default_value = "runs/physics-stats")]
    pub out: PathBuf,
    /// The primary condition, named before the run.
    #[arg(long, default_value = "rapier_force")]
    pub primary: String,
    /// Cluster-bootstrap resamples of the designs per interval.
    #[arg(long, default_value_t = 2000)]
    pub resamples: usize,
    /// Shuffles per permutation p-value.
    #[arg(long, default_value_t = 2000)]
    pub permutations: usize,
    /// Judge only these conditions (repeatable; default every one); the
    /// others are reported without a verdict.
    #[arg(long = "judge", value_name = "CONDITION")]
    pub judged: Vec<String>,
}

pub fn run(a: &PhysicsStatsArgs, out: &mut dyn Write) -> Result<(), Error> {
    let settings = Settings {
        primary: a.primary.clone(),
        resamples: a.resamples,
        permutations: a.permutations,
        judged: a.judged.clone(),
        ..Settings::default()
    };
    settings.check()?;
    let samples = physics_stats::read_samples(&a.discovery, a.confirmation.as_deref())?;
    let stats = physics_stats::analyse(&samples, &settings)?;
    let written = physics_stats::report::write(&stats, &samples, &a.out)?;
    let io = |e| Error::Io {
        path: "stdout".into(),
        source: e,
    };
    for v in stats.verdicts.iter().chain(&stats.objective_verdicts) {
        writeln!(
            out,
            "{:<14} {:<18} {}",
            v.condition,
            v.name,
            v.verdict.name()
        )
        .map_err(io)?;
    }
    writeln!(out, "wrote {} files to {}", written.len(), a.out.display()).map_err(io)
}
