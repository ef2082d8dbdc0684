//! `handopt compare SCRIPT [--seeds 1,2,3] [--budget N] [--shard K/N]` and
//! `handopt compare --merge DIR…`: the arguments of
//! `handopt_study::compare`, and what it wrote, printed.

use clap::Args;
use handopt_core::Budget;
use handopt_core::{Error, Registry};
use handopt_study::{CompareConfig, CompareOutcome, Settings, Shard, compare};
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The comparison script (.rhai, calls compare(#{…})); not with --merge.
    pub script: Option<PathBuf>,
    /// Seeds, comma-separated; every objective runs once per seed.
    #[arg(long, default_value = "1,2,3")]
    pub seeds: String,
    /// Distinct evaluations per run (default: the script's budget).
    #[arg(long)]
    pub budget: Option<Budget>,
    /// Worker threads per run (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output directory (default runs/<script>-compare, or
    /// runs/<script>-compare-shardKofN for a shard).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard K of N (0 ≤ K < N), e.g. --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Build the tables from these shards' output directories.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub merge: Vec<PathBuf>,
    /// Load metric plugins (their metrics join the panel).
    #[arg(long = "plugin", value_name = "LIB")]
    pub plugins: Vec<PathBuf>,
    /// Close each best design in the physics engine: the released grasps'
    /// Q_eps and their disturbance resistance join the panel (a tendon-form
    /// hand; minutes per design on the bundled hand).
    #[arg(long)]
    pub simulate: bool,
    /// With --simulate: the physics engine.
    #[arg(long, value_enum, default_value = "rapier", requires = "simulate")]
    pub engine: crate::simulate::EngineArg,
    /// With --simulate: equal effort as equal stroke (m) instead of 10 N per tendon.
    #[arg(long, value_name = "M", requires = "simulate")]
    pub stroke: Option<f64>,
}

impl CompareArgs {
    /// The simulation options of --simulate, checked as `simulate` checks them.
    fn sim(&self) -> Result<Option<serde_json::Value>, Error> {
        if !self.simulate {
            return Ok(None);
        }
        let engine = handopt_sim::EngineKind::from(self.engine);
        let mut o = serde_json::json!({ "engine": engine.name(), "resist": true });
        if let Some(m) = self.stroke {
            o["stroke_m"] = serde_json::json!(m);
        }
        handopt_sim::SimOptions::from_json(&o)?;
        Ok(Some(o))
    }
}

fn bad(key: &str, message: impl Into<String>) -> Error {
    Error::input("handopt compare", key, message)
}

fn parse_seeds(s: &str) -> Result<Vec<u64>, Error> {
    let mut seeds = Vec::new();
    for t in s.split(',') {
        let v: u64 = t.trim().parse().map_err(|_| {
            bad(
                "--seeds",
                format!("whole numbers separated by commas, got {s:?}"),
            )
        })?;
        if seeds.contains(&v) {
            return Err(bad("--seeds", format!("each seed once; {v} repeats")));
        }
        seeds.push(v);
    }
    Ok(seeds)
}

pub fn run(
    registry: &Registry,
    a: &CompareArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    let outcome = if !a.merge.is_empty() {
        if a.script.is_some() || a.shard.is_some() {
            return Err(bad(
                "--merge",
                "only shard directories (no SCRIPT, no --shard)",
            ));
        }
        compare::merge(
            registry,
            &a.merge,
            a.out.as_deref(),
            &a.plugins,
            a.sim()?.as_ref(),
            err,
        )?
    } else {
        let script = a
            .script
            .as_deref()
            .ok_or_else(|| bad("SCRIPT", "a comparison script, or --merge DIR…"))?;
        let config = CompareConfig {
            seeds: parse_seeds(&a.seeds)?,
            budget: a.budget,
            settings: Settings {
                threads: a.threads,
                plugins: a.plugins.clone(),
                interrupt: Some(crate::run::catch_ctrl_c()),
            },
            out: a.out.clone(),
            shard: a.shard,
            simulate: a.sim()?,
        };
        compare::run(registry, script, &config, err)?
    };
    match outcome {
        CompareOutcome::Shard { shard, units, dir } => {
            let _ = writeln!(
                out,
                "shard {shard}: {} units in {}; merge with handopt compare --merge DIR…",
                units.len(),
                dir.display()
            );
        }
        CompareOutcome::Tables {
            markdown,
            dir,
            designs,
            scoring_seconds,
        } => {
            let _ = writeln!(out, "{markdown}");
            let _ = writeln!(
                out,
                "tables and plots in {} (cross-scoring {designs} designs: {scoring_seconds:.1} s)",
                dir.display()
            );
        }
    }
    Ok(())
}
