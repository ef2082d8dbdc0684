//! Units: one run of a comparison's objective or of a study's stage, in its
//! own directory — kept when finished, resumed when interrupted, else new —
//! run by the same [`StudyRun`] as any study; and a run's completion (its
//! stages, then `finish`), which is where a study meets its units. Data flows
//! one way: this module uses [`crate::run`], never the reverse.

use crate::run::{Optimised, RunConfig, RunOutcome, Settings, StageResult, StudyRun};
use handopt_core::{Budget, Design, Error, Registry};
use handopt_optim::rundir::{self, Report, fnv1a};
use handopt_optim::runner::{Evaluation, Observer, Termination};
use std::io::Write;
use std::path::{Path, PathBuf};

/// One unit of a comparison or a study.
#[derive(Debug)]
pub struct Unit<'a> {
    /// The script (a comparison script or a study with stages).
    pub script: &'a Path,
    /// Its run directory.
    pub dir: &'a Path,
    /// The objective's or stage's label.
    pub label: &'a str,
    /// The seed.
    pub seed: u64,
    /// Its budget.
    pub budget: Budget,
    /// Threads, plugins, Ctrl-C.
    pub settings: Settings,
}

impl StudyRun {
    /// [`optimise`](Self::optimise), then [`Optimised::complete`].
    pub fn execute(
        self,
        progress: &mut dyn Observer,
        log: &mut dyn Write,
    ) -> Result<RunOutcome, Error> {
        self.optimise(progress)?.complete(log)
    }
}

impl Optimised {
    /// The stages (each a unit, notes on `log`) and `finish`, after a whole
    /// study only: an interrupted one leaves them to its resume.
    pub fn complete(self, log: &mut dyn Write) -> Result<RunOutcome, Error> {
        let Optimised {
            run,
            summary,
            mut report,
            threads,
            first_error,
            evaluated,
        } = self;
        // A shard is a part of a run: its stages and `finish` are the
        // merged run's (they would see a shard's evaluations only).
        let shard = run.manifest().optimiser.config.get("shard").is_some();
        let stages = match summary.termination {
            Termination::Interrupted => None,
            _ if shard => Some(Vec::new()),
            _ => run_stages(&run, threads, log)?,
        };
        if let (Some(best), Some(stages), false) = (&summary.best, &stages, shard) {
            let bests: Vec<(String, Design)> = stages
                .iter()
                .map(|s| (s.label.clone(), Design(s.best.design.clone())))
                .collect();
            report.finish = run
                .script()
                .finish(
                    run.study(),
                    &run.study().space.design(&best.x),
                    &bests,
                    &evaluated,
                )
                .map_err(Error::Script)?;
            if let Some(f) = report.finish.take() {
                // The report first (what finish returned, its files by
                // size): a file finish names badly must not lose it.
                report.finish = Some(crate::outputs::summarised(&f));
                run.rundir().write_report(&report)?;
                if let Some(md) = f.get("markdown").and_then(|m| m.as_str()) {
                    run.rundir().write_file("report.md", md.as_bytes())?;
                }
                crate::outputs::write(run.rundir(), &run.manifest().script, &f)?;
            }
        }
        let variables = run
            .study()
            .space
            .variables()
            .iter()
            .map(|v| v.name().to_string())
            .collect();
        Ok(RunOutcome {
            dir: run.dir().to_path_buf(),
            report,
            summary,
            variables,
            stages,
            first_error,
        })
    }
}

/// Observes nothing: a unit's progress stays quiet.
pub(crate) struct Quiet;

impl Observer for Quiet {
    fn observe(&mut self, _: &Evaluation) -> Result<(), Error> {
        Ok(())
    }
}

impl Unit<'_> {
    /// Run it (its progress and notes stay quiet; its errors come back, with
    /// its notes written to `log`) and return its report; an interrupted
    /// unit's report says so and the caller decides.
    pub fn run(&self, registry: &Registry, log: &mut dyn Write) -> Result<Report, Error> {
        self.check_same_unit()?;
        if let Some(r) = rundir::read_report(self.dir)? {
            let done = match r.termination {
                Termination::Interrupted => false,
                Termination::Budget => r.evaluations >= self.budget.get(),
                _ => true,
            };
            if done {
                return Ok(r);
            }
        }
        let config = RunConfig {
            seed: self.seed,
            budget: Some(self.budget),
            settings: self.settings.clone(),
            unit: Some(self.label.to_string()),
            out: Some(self.dir.to_path_buf()),
            ..RunConfig::default()
        };
        let mut quiet = Vec::new();
        let outcome = if rundir::holds_run(self.dir) {
            StudyRun::resume(registry, self.dir, config, &mut quiet)
        } else {
            StudyRun::new(registry, self.script, config, &mut quiet)
        }
        .and_then(|run| run.execute(&mut Quiet, &mut quiet));
        let checked = outcome.and_then(|o| match o.status() {
            Ok(()) | Err(Error::Interrupted(_)) => Ok(o.report),
            Err(e) => Err(e),
        });
        if checked.is_err() {
            let _ = log.write_all(&quiet);
        }
        checked
    }

    /// A unit directory that already holds a run must hold this unit's:
    /// the same script (path and contents), objective, seed and budget.
    /// Anything else is refused by name: its results would be another
    /// comparison's, printed under this one.
    fn check_same_unit(&self) -> Result<(), Error> {
        if !rundir::holds_run(self.dir) {
            return Ok(());
        }
        let m = rundir::read_manifest(self.dir)?;
        let source = std::fs::read(self.script).map_err(Error::io_at(self.script))?;
        let now = fnv1a(&source);
        let mut changed = Vec::new();
        let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
        if canon(Path::new(&m.script)) != canon(self.script) {
            changed.push(format!(
                "script {} then, {} now",
                m.script,
                self.script.display()
            ));
        } else if m.script_hash != now {
            changed.push(format!(
                "the script's contents (hash {} then, {now} now)",
                m.script_hash
            ));
        }
        // Every file the unit read (hand files, designs, plugins): a unit
        // scored on another hand is another unit.
        for f in m.inputs.iter().chain(&m.plugins) {
            if let Some(c) = f.change() {
                changed.push(format!("the input {c}"));
            }
        }
        if m.unit.as_deref() != Some(self.label) {
            changed.push(format!("objective {:?} then, {:?} now", m.unit, self.label));
        }
        if m.seed != self.seed {
            changed.push(format!("seed {} then, {} now", m.seed, self.seed));
        }
        if m.budget != self.budget.get() {
            changed.push(format!("budget {} then, {} now", m.budget, self.budget));
        }
        if changed.is_empty() {
            return Ok(());
        }
        Err(Error::input(
            self.dir.display().to_string(),
            "manifest.json",
            format!(
                "the run of this unit, but it holds another: {}; choose another directory or remove this one",
                changed.join("; ")
            ),
        ))
    }
}

/// The study's stages, each a unit in `DIR/stages/<label>` (kept when
/// finished, resumed when interrupted); their best designs, or None when
/// one was interrupted.
pub(crate) fn run_stages(
    run: &StudyRun,
    threads: usize,
    log: &mut dyn Write,
) -> Result<Option<Vec<StageResult>>, Error> {
    let (study, manifest) = (run.study(), run.manifest());
    let mut bests = Vec::new();
    for st in &study.stages {
        let sdir = run.dir().join("stages").join(&st.label);
        let budget = st.budget.unwrap_or(study.budget);
        let _ = writeln!(
            log,
            "stage {}: {budget} evaluations of {}",
            st.label, st.objective
        );
        let unit = Unit {
            script: Path::new(&manifest.script),
            dir: &sdir,
            label: &st.label,
            seed: manifest.seed,
            budget: Budget::try_from(budget)
                .map_err(|e| Error::input(&manifest.script, "budget", e))?,
            settings: Settings {
                threads: run.config().settings.threads.or(Some(threads)),
                plugins: manifest
                    .plugins
                    .iter()
                    .map(|p| PathBuf::from(&p.path))
                    .collect(),
                interrupt: run.config().settings.interrupt,
            },
        };
        let report = unit.run(run.registry(), log)?;
        if report.termination == Termination::Interrupted {
            // No `finish` on a partial stage: the resume finishes it.
            let _ = writeln!(
                log,
                "stage {} interrupted; resuming the run in {} continues it",
                st.label,
                run.dir().display()
            );
            return Ok(None);
        }
        let Some(best) = report.best else {
            return Err(Error::Failed(format!(
                "stage {}: no evaluation succeeded (see {})",
                st.label,
                sdir.join("trace.jsonl").display()
            )));
        };
        bests.push(StageResult {
            label: st.label.clone(),
            objective: st
                .objectives
                .first()
                .cloned()
                .unwrap_or_else(|| "value".into()),
            dir: sdir,
            best,
        });
    }
    Ok(Some(bests))
}
