//! `handopt run SCRIPT`: run a study script (docs/studies.md, "Writing a study").
//!
//! Arguments → `handopt_study::StudyRun` (new, resumed, or the merge of
//! shards) executed with the progress bar → the summary printed. Everything
//! a run is lives in `handopt-study`; this file parses and prints.

use crate::progress::Progress;
use clap::Args;
use handopt_core::{Budget, Error, Registry};
use handopt_study::{RunConfig, RunOutcome, Settings, Shard, StudyRun};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by Ctrl-C (process-wide); cleared when a run starts.
pub(crate) static CTRL_C: AtomicBool = AtomicBool::new(false);

/// Clear the Ctrl-C flag and make Ctrl-C set it.
pub(crate) fn catch_ctrl_c() -> &'static AtomicBool {
    CTRL_C.store(false, Ordering::SeqCst);
    let _ = ctrlc::set_handler(|| CTRL_C.store(true, Ordering::SeqCst));
    &CTRL_C
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The study script (.rhai); not with --resume.
    pub script: Option<PathBuf>,
    /// Seed of the optimiser (same seed, same run).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run directory (default runs/<script>-seed<N>, numbered -2, -3, … when taken).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in this directory.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override the script's evaluation budget.
    #[arg(long)]
    pub budget: Option<Budget>,
    /// Load metric plugins from these libraries (repeatable; a resumed run
    /// loads the ones its manifest lists).
    #[arg(long = "plugin", value_name = "LIB")]
    pub plugins: Vec<PathBuf>,
    /// Run only this objective of a comparison script (`compare(#{…})`) or
    /// this stage of a study, as an ordinary run (`handopt compare` and a
    /// study's stages run each this way).
    #[arg(long, value_name = "LABEL")]
    pub unit: Option<String>,
    /// Run only shard K of N (0 ≤ K < N) of a grid, sweep or latin_hypercube study: the
    /// designs k with k mod N = K. Merge the shards with --merge.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Merge the run directories of a sharded grid, sweep or latin_hypercube study into --out.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub merge: Vec<PathBuf>,
    /// Testing aid: behave as if Ctrl-C came after N evaluations.
    #[arg(long, hide = true)]
    pub interrupt_after: Option<usize>,
}

pub fn run(
    registry: &Registry,
    a: &RunArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    let config = RunConfig {
        seed: a.seed,
        budget: a.budget,
        settings: Settings {
            threads: a.threads,
            plugins: a.plugins.clone(),
            interrupt: Some(catch_ctrl_c()),
        },
        unit: a.unit.clone(),
        shard: a.shard,
        out: a.out.clone(),
        interrupt_after: a.interrupt_after,
    };
    let outcome = if !a.merge.is_empty() {
        merge(registry, a, err)?
    } else {
        let run = match (&a.resume, &a.script) {
            (Some(dir), None) => StudyRun::resume(registry, dir, config, err)?,
            (None, Some(script)) => StudyRun::new(registry, script, config, err)?,
            (Some(dir), Some(s)) => {
                return Err(Error::input(
                    "handopt run",
                    "SCRIPT",
                    format!(
                        "either a script or --resume DIR: the run in {} names its own script; drop {}",
                        dir.display(),
                        s.display()
                    ),
                ));
            }
            (None, None) => {
                return Err(Error::input(
                    "handopt run",
                    "SCRIPT",
                    "give a study script or --resume DIR",
                ));
            }
        };
        let mut progress = Progress::new(run.budget(), a.interrupt_after.is_none(), err);
        let optimised = run.optimise(&mut progress);
        progress.finish();
        optimised?.complete(err)?
    };
    print_summary(out, &outcome);
    outcome.status()
}

/// `--merge DIR…` into `--out`, nothing else.
fn merge(registry: &Registry, a: &RunArgs, err: &mut dyn Write) -> Result<RunOutcome, Error> {
    let bad = |m: &str| Error::input("handopt run", "--merge", m);
    let target = a
        .out
        .as_deref()
        .ok_or_else(|| bad("give the merged run directory with --out"))?;
    if a.script.is_some() || a.resume.is_some() || a.shard.is_some() {
        return Err(bad("only shard directories and --out"));
    }
    handopt_study::merge::merge(registry, &a.merge, target, a.threads, err)
}

fn print_summary(out: &mut dyn Write, o: &RunOutcome) {
    for st in o.stages.iter().flatten() {
        let _ = writeln!(
            out,
            "stage {}: best {} = {:.6} ({})",
            st.label,
            st.objective,
            st.best.values.first().copied().unwrap_or(f64::NAN),
            st.dir.display()
        );
    }
    let s = &o.summary;
    let _ = writeln!(
        out,
        "{}: {} after {} evaluations ({} from the trace, {} cache hits, {} failed) in {:.1} s",
        o.dir.display(),
        s.termination.name(),
        s.evaluations,
        o.report.replayed,
        s.cache_hits,
        s.failures,
        s.seconds
    );
    if let Some(best) = &s.best {
        let _ = writeln!(
            out,
            "best {} = {:.6}",
            o.report.objectives.first().map_or("objective", |s| s),
            best.values[0]
        );
        for (name, val) in o.variables.iter().zip(&best.x) {
            let _ = writeln!(out, "  {name} = {val}");
        }
    }
    if s.termination == handopt_optim::runner::Termination::Interrupted {
        let _ = writeln!(
            out,
            "stopped early; continue with: handopt run --resume {}",
            o.dir.display()
        );
    }
}
