//! A study run: a study script (docs/studies.md, "Writing a study") run into its run
//! directory, or a run resumed from one.
//!
//! Configuration → run directory (`handopt_optim::rundir`, new or resumed) →
//! executor (`handopt_optim::runner::Executor`, with the trace writer, the
//! history and the caller's progress as observers) → report, plots, stages
//! and `finish`. A resume rebuilds the optimiser from the manifest's seed and
//! replays the trace, so the continued run is bit-identical to an
//! uninterrupted one.

use crate::plugins::with_plugins;
use crate::{Shard, plot};
use handopt_core::{Budget, Design, Error, Registry, Variable};
use handopt_optim::rundir::{
    FileHash, Manifest, OptimiserRecord, RUN_SCHEMA, Report, RunDir, ScoredDesign, TraceRecord,
    fnv1a,
};
use handopt_optim::runner::{
    Evaluation, Executor, Observer, Outcome, Scored, Summary, Termination,
};
use handopt_script::{Evaluated, Script, Study};
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// What a study run, a comparison and each of their units are given alike.
#[derive(Clone, Debug, Default)]
pub struct Settings {
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Plugin libraries to load (a resume adds the manifest's).
    pub plugins: Vec<PathBuf>,
    /// Stop at the next batch once this is set (the caller's Ctrl-C).
    pub interrupt: Option<&'static AtomicBool>,
}

impl Settings {
    /// The worker threads: as set, else all cores.
    pub fn threads(&self) -> usize {
        self.threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }
}

/// How to run a study. A resume takes its seed, unit and shard from the
/// manifest; `budget` raises or keeps the manifest's.
#[derive(Clone, Debug, Default)]
pub struct RunConfig {
    /// Seed of the optimiser (same seed, same run), unless the script sets one.
    pub seed: u64,
    /// The evaluation budget instead of the script's.
    pub budget: Option<Budget>,
    /// Threads, plugins, Ctrl-C.
    pub settings: Settings,
    /// One objective of a comparison script, or one stage of a study.
    pub unit: Option<String>,
    /// One shard of a grid or sweep study.
    pub shard: Option<Shard>,
    /// The run directory (default `runs/<script>-seed<N>`, numbered when taken).
    pub out: Option<PathBuf>,
    /// Testing aid: stop as if interrupted after this many evaluations.
    pub interrupt_after: Option<usize>,
}

/// A study ready to run: its directory (locked), script, manifest and the
/// trace to replay.
pub struct StudyRun {
    dir: RunDir,
    registry: Arc<Registry>,
    script: Script,
    study: Study,
    manifest: Manifest,
    replay: Vec<TraceRecord>,
    resumed: bool,
    config: RunConfig,
}

/// The best design of one stage.
#[derive(Clone, Debug)]
pub struct StageResult {
    /// The stage's label.
    pub label: String,
    /// Its objective's first measure.
    pub objective: String,
    /// Its run directory.
    pub dir: PathBuf,
    /// Its best design.
    pub best: ScoredDesign,
}

/// A finished (or interrupted) run.
#[derive(Debug)]
pub struct RunOutcome {
    /// The run directory.
    pub dir: PathBuf,
    /// What `report.json` holds.
    pub report: Report,
    /// The executor's summary.
    pub summary: Summary,
    /// The names of the design variables, in the order of `summary.best`'s point.
    pub variables: Vec<String>,
    /// The stages' best designs; None when one was interrupted (or the run was).
    pub stages: Option<Vec<StageResult>>,
    /// Why the first failed evaluation failed.
    pub first_error: Option<String>,
}

impl RunOutcome {
    /// Whether the run is complete: `Interrupted` (resumable, with the
    /// directory that continues it) or `Failed` when every evaluation failed.
    pub fn status(&self) -> Result<(), Error> {
        if self.summary.termination == Termination::Interrupted || self.stages.is_none() {
            return Err(Error::Interrupted(self.dir.clone()));
        }
        if self.summary.evaluations > 0 && self.summary.failures == self.summary.evaluations {
            return Err(Error::Failed(format!(
                "every evaluation failed ({}); the first: {}",
                self.summary.evaluations,
                self.first_error.as_deref().unwrap_or("(from the trace)")
            )));
        }
        Ok(())
    }
}

impl StudyRun {
    /// A new run of the script at `script`.
    pub fn new(
        registry: &Registry,
        script: &Path,
        config: RunConfig,
        log: &mut dyn Write,
    ) -> Result<Self, Error> {
        prepare_new(registry, script, config, log)
    }

    /// The run in `dir`, continued: nothing it depends on may have changed.
    pub fn resume(
        registry: &Registry,
        dir: &Path,
        config: RunConfig,
        log: &mut dyn Write,
    ) -> Result<Self, Error> {
        prepare_resume(registry, dir, config, log)
    }

    /// The number of evaluations it will have made when finished.
    pub fn budget(&self) -> usize {
        self.study.budget
    }

    /// Its run directory.
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// Run it to its budget (or an interruption) and write the report and
    /// plots; `Optimised::complete` (in [`crate::stages`]) then runs the stages and `finish`.
    /// `progress` observes every evaluation. A script bug stops the run with
    /// `Error::Script` and leaves no new run directory behind (a resumed
    /// one keeps its trace).
    pub fn optimise(mut self, progress: &mut dyn Observer) -> Result<Optimised, Error> {
        let threads = self.config.settings.threads();
        let (summary, history) = execute(&mut self, threads, progress)?;
        let summary = match summary {
            Ok(s) => s,
            Err(msg) => {
                if !self.resumed {
                    self.dir.discard();
                }
                return Err(Error::Script(msg));
            }
        };
        let report = report_of(&self, &summary, &history, threads);
        // The report first, so a failing `finish` loses nothing of the run.
        self.dir.write_report(&report)?;
        let caps = self
            .registry
            .optimiser_capabilities(&self.study.optimiser.name)?;
        write_plots(&self, &summary, &history, caps)?;
        // Only a `finish` reads them (a 2000-design study without one
        // copies nothing).
        let evaluated = history
            .all
            .iter()
            .filter(|_| self.study.finish.is_some())
            .map(|(x, r)| Evaluated {
                design: self.study.space.design(x),
                values: r.as_ref().map(|s| s.values.clone()),
                report: r.as_ref().and_then(|s| s.report.clone()),
            })
            .collect();
        Ok(Optimised {
            run: self,
            summary,
            report,
            threads,
            first_error: history.first_error,
            evaluated,
        })
    }

    pub(crate) fn study(&self) -> &Study {
        &self.study
    }
    pub(crate) fn manifest(&self) -> &Manifest {
        &self.manifest
    }
    pub(crate) fn registry(&self) -> &Registry {
        &self.registry
    }
    pub(crate) fn config(&self) -> &RunConfig {
        &self.config
    }
    pub(crate) fn script(&self) -> &Script {
        &self.script
    }
    pub(crate) fn rundir(&self) -> &RunDir {
        &self.dir
    }
}

/// A run whose optimisation ended (its report and plots written).
pub struct Optimised {
    pub(crate) run: StudyRun,
    pub(crate) summary: Summary,
    pub(crate) report: Report,
    pub(crate) threads: usize,
    pub(crate) first_error: Option<String>,
    /// Every evaluation (for `finish`).
    pub(crate) evaluated: Vec<Evaluated>,
}

/// A new run: load the script, build the manifest, create the directory.
fn prepare_new(
    registry: &Registry,
    script_path: &Path,
    a: RunConfig,
    log: &mut dyn Write,
) -> Result<StudyRun, Error> {
    let source = std::fs::read(script_path).map_err(Error::io_at(script_path))?;
    let registry = with_plugins(registry, &a.settings.plugins, log)?;
    let (script, study) = Script::load(script_path, registry.clone()).map_err(Error::Script)?;
    let mut study = select_unit(script_path, study, a.unit.as_deref())?;
    if let Some(b) = a.budget {
        study.budget = b.get();
    }
    let mut config = seeded(&study, a.seed);
    if let Some(shard) = a.shard {
        if !registry
            .optimiser_capabilities(&study.optimiser.name)?
            .shardable
        {
            return Err(Error::setting(
                "shard",
                format!(
                    "a grid, sweep or latin_hypercube study (its designs are split between shards); this one uses {} (run seeds in parallel instead, or shard a comparison)",
                    study.optimiser.name
                ),
            ));
        }
        if let Value::Object(o) = &mut config {
            o.insert("shard".into(), json!(shard));
        }
    }
    let manifest = Manifest {
        schema: RUN_SCHEMA.into(),
        handopt_version: env!("CARGO_PKG_VERSION").into(),
        script: script_path.display().to_string(),
        script_hash: fnv1a(&source),
        seed: a.seed,
        budget: study.budget,
        optimiser: OptimiserRecord {
            name: study.optimiser.name.clone(),
            config,
        },
        space: study.space.clone(),
        objectives: study.objectives.clone(),
        plugins: a
            .settings
            .plugins
            .iter()
            .map(|p| FileHash::of(p))
            .collect::<Result<_, _>>()?,
        inputs: study
            .inputs
            .iter()
            .map(|p| FileHash::of(Path::new(p)))
            .collect::<Result<_, _>>()?,
        unit: a.unit.clone(),
    };
    let dir = match &a.out {
        Some(d) => RunDir::create(d, &manifest)?,
        None => create_default_dir(script_path, a.seed, &manifest)?,
    };
    Ok(StudyRun {
        dir,
        registry,
        script,
        study,
        manifest,
        replay: Vec::new(),
        resumed: false,
        config: a,
    })
}

/// `runs/<stem>-seed<N>`, or the first of `…-2`, `…-3`, … that holds no run:
/// the README's first command works on a rerun.
fn create_default_dir(script: &Path, seed: u64, manifest: &Manifest) -> Result<RunDir, Error> {
    let stem = script
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("study");
    let base = PathBuf::from("runs").join(format!("{stem}-seed{seed}"));
    for k in 1..1000 {
        let d = if k == 1 {
            base.clone()
        } else {
            PathBuf::from(format!("{}-{k}", base.display()))
        };
        if !d.join("manifest.json").exists() && !d.join("trace.jsonl").exists() {
            return RunDir::create(&d, manifest);
        }
    }
    Err(Error::input(
        base.display().to_string(),
        "",
        "999 runs of this script and seed exist; choose a directory (out)",
    ))
}

/// A resumed run: lock the directory, check that nothing it depends on changed.
fn prepare_resume(
    registry: &Registry,
    dir: &Path,
    a: RunConfig,
    log: &mut dyn Write,
) -> Result<StudyRun, Error> {
    let (rundir, manifest, replay) = RunDir::resume(dir)?;
    let script_path = PathBuf::from(&manifest.script);
    let source = std::fs::read(&script_path).map_err(Error::io_at(&script_path))?;
    let hash = fnv1a(&source);
    if hash != manifest.script_hash {
        return Err(Error::input(
            script_path.display().to_string(),
            "",
            format!(
                "changed since the run in {} started (hash {} now, {} then); a resumed run must use the same script",
                dir.display(),
                hash,
                manifest.script_hash
            ),
        ));
    }
    for f in &manifest.inputs {
        f.check_unchanged("this input file")?;
    }
    for f in &manifest.plugins {
        f.check_unchanged("this plugin")?;
    }
    let mut plugins: Vec<PathBuf> = manifest
        .plugins
        .iter()
        .map(|p| PathBuf::from(&p.path))
        .collect();
    for p in &a.settings.plugins {
        if !plugins.contains(p) {
            plugins.push(p.clone());
        }
    }
    let registry = with_plugins(registry, &plugins, log)?;
    let (script, study) = Script::load(&script_path, registry.clone()).map_err(Error::Script)?;
    let mut study = select_unit(&script_path, study, manifest.unit.as_deref())?;
    study.budget = a.budget.map_or(manifest.budget, Budget::get);
    Ok(StudyRun {
        dir: rundir,
        registry,
        script,
        study,
        manifest,
        replay,
        resumed: true,
        config: a,
    })
}

/// A comparison script runs one objective at a time (`--unit LABEL`); a
/// plain study takes no `--unit`.
fn select_unit(script: &Path, study: Study, unit: Option<&str>) -> Result<Study, Error> {
    let bad = |m: String| Error::setting("unit", format!("{}: {m}", script.display()));
    match (unit, &study.compare) {
        (None, None) => Ok(study),
        (Some(l), _) => study.unit(l).map_err(bad),
        (None, Some(c)) => Err(bad(format!(
            "a comparison script: run it as a comparison, or one objective as its unit ({})",
            c.objectives
                .iter()
                .map(|o| o.0.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// The optimiser's configuration with the run's seed unless the script set one.
fn seeded(study: &Study, seed: u64) -> Value {
    let mut config = study.optimiser.config.clone();
    if let Value::Object(o) = &mut config {
        o.entry("seed").or_insert(json!(seed));
    }
    config
}

/// Every evaluation as told, for the plots and the sensitivity study.
#[derive(Default)]
struct History {
    /// First objective per evaluation (None = failed).
    values: Vec<Option<f64>>,
    /// The best point after each evaluation.
    best_x: Vec<Vec<f64>>,
    best: Option<(f64, Vec<f64>)>,
    /// Point and outcome of each evaluation.
    all: Vec<(Vec<f64>, Option<Scored>)>,
    /// Why the first failed evaluation failed.
    first_error: Option<String>,
}

impl History {
    /// The report of the evaluation at `x`.
    fn report_of(&self, x: &[f64]) -> Option<Value> {
        self.all
            .iter()
            .find(|(y, _)| y.as_slice() == x)
            .and_then(|(_, s)| s.as_ref()?.report.clone())
    }
}

impl Observer for History {
    fn observe(&mut self, e: &Evaluation) -> Result<(), Error> {
        let v = e.result.as_ref().ok().map(|s| s.values[0]);
        if let Err(m) = &e.result {
            self.first_error.get_or_insert_with(|| m.clone());
        }
        self.values.push(v);
        self.all
            .push((e.x.clone(), e.result.as_ref().ok().cloned()));
        if let Some(v) = v {
            if self.best.as_ref().is_none_or(|b| v < b.0) {
                self.best = Some((v, e.x.clone()));
            }
        }
        let bx = self
            .best
            .as_ref()
            .map_or_else(|| e.x.clone(), |b| b.1.clone());
        self.best_x.push(bx);
        Ok(())
    }
}

/// Appends every computed (not replayed) evaluation to the trace.
struct TraceWriter<'a>(&'a mut RunDir);

impl Observer for TraceWriter<'_> {
    fn observe(&mut self, e: &Evaluation) -> Result<(), Error> {
        if e.replayed {
            return Ok(());
        }
        let (values, error, report) = match &e.result {
            Ok(s) => (Some(s.values.clone()), None, s.report.clone()),
            Err(m) => (None, Some(m.clone()), None),
        };
        let rec = TraceRecord {
            i: e.index,
            x: e.x.clone(),
            design: e.design.0.clone(),
            values,
            error,
            report,
            seconds: e.seconds,
            best: e.best,
        };
        self.0.append(&rec)
    }
}

/// Run the executor. The outer `Err` is a failure of handopt (I/O, a
/// resume mismatch); the inner one a script bug that stopped the run.
fn execute(
    p: &mut StudyRun,
    threads: usize,
    progress: &mut dyn Observer,
) -> Result<(Result<Summary, String>, History), Error> {
    let StudyRun {
        dir,
        registry,
        script,
        study,
        manifest,
        replay,
        config: a,
        ..
    } = p;
    let interrupted = || {
        a.settings
            .interrupt
            .is_some_and(|f| f.load(Ordering::SeqCst))
    };
    let stop = AtomicBool::new(false);
    let fatal: Mutex<Option<String>> = Mutex::new(None);
    let computed = AtomicUsize::new(0);
    let objective = |d: &Design| -> Outcome {
        if fatal.lock().unwrap_or_else(|e| e.into_inner()).is_some() {
            return Err("the run is stopping".into());
        }
        let r = script.score(study, d);
        let n = computed.fetch_add(1, Ordering::SeqCst) + 1;
        if a.interrupt_after.is_some_and(|k| n >= k) || interrupted() {
            stop.store(true, Ordering::SeqCst);
        }
        match r {
            Ok(s) => Ok(s),
            Err(e) => {
                if e.fatal {
                    *fatal.lock().unwrap_or_else(|x| x.into_inner()) = Some(e.message.clone());
                    stop.store(true, Ordering::SeqCst);
                }
                Err(e.message)
            }
        }
    };
    let factory = registry.optimiser(&study.optimiser.name)?;
    let mut opt = factory(&manifest.optimiser.config, &study.space).map_err(|e| match e {
        Error::Input(mut ps) => {
            for q in &mut ps {
                q.file = format!("{}: {}", manifest.script, study.optimiser.name);
            }
            Error::Input(ps)
        }
        e => e,
    })?;
    let mut history = History::default();
    let mut writer = TraceWriter(dir);
    let summary = Executor::new(&study.space, &objective)
        .budget(study.budget)
        .threads(threads)
        .replay(replay.iter().map(TraceRecord::recorded).collect())
        .stop_flag(&stop)
        .observe(&mut writer)
        .observe(&mut history)
        .observe(progress)
        .run(opt.as_mut())?;
    let fatal = fatal.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok((fatal.map_or(Ok(summary), Err), history))
}

fn scored(study: &Study, x: &[f64], values: &[f64], report: Option<Value>) -> ScoredDesign {
    ScoredDesign {
        design: study.space.design(x).0,
        values: values.to_vec(),
        report,
    }
}

fn report_of(run: &StudyRun, s: &Summary, h: &History, threads: usize) -> Report {
    let (study, manifest, replayed) = (&run.study, &run.manifest, run.replay.len());
    Report {
        schema: RUN_SCHEMA.into(),
        script: manifest.script.clone(),
        seed: manifest.seed,
        termination: s.termination,
        best: s
            .best
            .as_ref()
            .map(|p| scored(study, &p.x, &p.values, h.report_of(&p.x))),
        pareto_front: s
            .front
            .iter()
            .map(|p| scored(study, &p.x, &p.values, None))
            .collect(),
        objectives: study.objectives.clone(),
        evaluations: s.evaluations,
        replayed: replayed.min(s.evaluations),
        proposals: s.proposals,
        cache_hits: s.cache_hits,
        failures: s.failures,
        seconds: s.seconds,
        threads,
        finish: None,
    }
}

fn write_plots(
    run: &StudyRun,
    s: &Summary,
    h: &History,
    caps: handopt_core::Capabilities,
) -> Result<(), Error> {
    let (dir, study, manifest) = (&run.dir, &run.study, &run.manifest);
    let names: Vec<String> = study
        .space
        .variables()
        .iter()
        .map(|v| v.name().to_string())
        .collect();
    let bounds: Vec<(f64, f64)> = study
        .space
        .variables()
        .iter()
        .map(Variable::bounds)
        .collect();
    let objective = study.objectives.first().map_or("objective", |s| s);
    dir.write_file(
        "convergence.svg",
        plot::convergence(objective, &h.values, &h.best_x, &names, &bounds).as_bytes(),
    )?;
    if let Some(Value::Object(m)) = s.best.as_ref().and_then(|p| h.report_of(&p.x)) {
        let items: Vec<(String, f64)> = m
            .iter()
            .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
            .collect();
        if !items.is_empty() {
            dir.write_file(
                "best_report.svg",
                plot::bars("best design: the objective's report", &items).as_bytes(),
            )?;
        }
    }
    if !s.front.is_empty() && study.objectives.len() >= 2 {
        let pts: Vec<(f64, f64)> = h
            .all
            .iter()
            .filter_map(|(_, v)| v.as_ref().filter(|v| v.values.len() >= 2))
            .map(|v| (v.values[0], v.values[1]))
            .collect();
        let fr: Vec<(f64, f64)> = s.front.iter().map(|p| (p.values[0], p.values[1])).collect();
        dir.write_file(
            "pareto.svg",
            plot::pareto((&study.objectives[0], &study.objectives[1]), &pts, &fr).as_bytes(),
        )?;
    }
    if caps.sweep {
        write_sensitivity(dir, study, manifest, h)?;
    }
    Ok(())
}

fn write_sensitivity(
    dir: &RunDir,
    study: &Study,
    manifest: &Manifest,
    h: &History,
) -> Result<(), Error> {
    use handopt_optim::sweep;
    let cfg: sweep::SweepConfig = serde_json::from_value(manifest.optimiser.config.clone())
        .map_err(|e| Error::input("optimiser", "sweep", e.to_string()))?;
    let base = sweep::base_point(&cfg, &study.space)?;
    let evaluated: Vec<(Vec<f64>, Option<Value>)> = h
        .all
        .iter()
        .map(|(x, s)| (x.clone(), s.as_ref().and_then(|s| s.report.clone())))
        .collect();
    let panels = sweep::sensitivity(&study.space, &base, &evaluated);
    let plotted: Vec<(String, plot::Series)> = panels
        .iter()
        .map(|p| (p.variable.clone(), p.series.clone()))
        .collect();
    dir.write_file("sensitivity.svg", plot::sensitivity(&plotted).as_bytes())?;
    let table: serde_json::Map<String, Value> = panels
        .iter()
        .map(|p| {
            let rows: Vec<Value> = p
                .points
                .iter()
                .map(|(x, r)| json!({"value": x, "report": r}))
                .collect();
            (p.variable.clone(), Value::Array(rows))
        })
        .collect();
    let doc = json!({"base": study.space.design(&base).0, "variables": table});
    dir.write_file(
        "sensitivity.json",
        serde_json::to_string_pretty(&doc)
            .expect("serialisable")
            .as_bytes(),
    )
}
