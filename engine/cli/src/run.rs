//! `handopt run SCRIPT`: run a study script (README "Writing a study").
//!
//! Arguments → run directory (`handopt_optim::rundir`, new or resumed) →
//! executor (`handopt_optim::runner::Executor`, with the trace writer, the
//! progress bar and the history as observers) → report and plots.
//! `--resume DIR` rebuilds the optimiser from the manifest's seed and
//! replays the trace, so the continued run is bit-identical to an
//! uninterrupted one.

use crate::{plot, progress::Progress};
use clap::Args;
use handopt_core::{Design, Error, Registry, Variable};
use handopt_optim::rundir::{
    FileHash, Manifest, OptimiserRecord, RUN_SCHEMA, Report, RunDir, ScoredDesign, TraceRecord,
    fnv1a,
};
use handopt_optim::runner::{
    Evaluation, Executor, Observer, Outcome, Scored, Summary, Termination,
};
use handopt_script::study::{Script, Study};
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Set by Ctrl-C (process-wide); each run polls it into its own stop flag,
/// so runs in one process (the tests) cannot stop each other.
static CTRL_C: AtomicBool = AtomicBool::new(false);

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
    pub budget: Option<usize>,
    /// Load metric plugins from these libraries (repeatable; a resumed run
    /// loads the ones its manifest lists).
    #[arg(long = "plugin", value_name = "LIB")]
    pub plugins: Vec<PathBuf>,
    /// Run only this objective of a comparison script (`compare(#{…})`) or
    /// this stage of a study, as an ordinary run (`handopt compare` and a
    /// study's stages run each this way).
    #[arg(long, value_name = "LABEL")]
    pub unit: Option<String>,
    /// Run only shard K of N (0 ≤ K < N) of a grid or sweep study: the
    /// designs k with k mod N = K. Merge the shards with --merge.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Merge the run directories of a sharded grid or sweep study into --out.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub merge: Vec<PathBuf>,
    /// Testing aid: behave as if Ctrl-C came after N evaluations.
    #[arg(long, hide = true)]
    pub interrupt_after: Option<usize>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

/// A study ready to run: its directory (locked), script, manifest and the
/// trace to replay.
struct Prepared {
    dir: RunDir,
    registry: Arc<Registry>,
    script: Script,
    study: Study,
    manifest: Manifest,
    replay: Vec<TraceRecord>,
    resumed: bool,
}

pub fn run(
    registry: &Registry,
    a: &RunArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    if let Some(b) = a
        .budget
        .filter(|&b| b == 0 || b as i64 > handopt_script::study::MAX_BUDGET)
    {
        return Err(Error::input(
            "handopt run",
            "--budget",
            format!(
                "1 to {} evaluations, got {b}",
                handopt_script::study::MAX_BUDGET
            ),
        ));
    }
    if !a.merge.is_empty() {
        return merge(registry, a, out, err);
    }
    CTRL_C.store(false, Ordering::SeqCst);
    let _ = ctrlc::set_handler(|| CTRL_C.store(true, Ordering::SeqCst));
    let mut p = match &a.resume {
        Some(dir) => prepare_resume(registry, a, dir, err)?,
        None => prepare_new(registry, a, err)?,
    };
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let (summary, history) = execute(&mut p, a, threads, err)?;
    let Prepared {
        dir,
        registry,
        script,
        study,
        manifest,
        replay,
        resumed,
    } = p;
    let (summary, history) = match (summary, history) {
        (Ok(s), h) => (s, h),
        (Err(msg), _) => {
            // A script bug: leave no half-made run behind (a resumed one keeps its trace).
            if !resumed {
                dir.discard();
            }
            return Err(Error::Script(msg));
        }
    };
    let mut report = report_of(&study, &manifest, &summary, &history, replay.len(), threads);
    // The report first, so a failing `finish` loses nothing of the run.
    dir.write_report(&report)?;
    let caps = registry.optimiser_capabilities(&study.optimiser.name)?;
    write_plots(&dir, &study, &manifest, &summary, &history, caps)?;
    // Stages and `finish` only after a whole study (a resume completes them).
    let stages = match summary.termination {
        Termination::Interrupted => None,
        _ => run_stages(&registry, &dir, &study, &manifest, a, threads, out, err)?,
    };
    if let (Some((x, _)), Some(stages)) = (&summary.best, &stages) {
        report.finish = finish_step(&script, &study, x, stages)?;
        if let Some(f) = &report.finish {
            dir.write_report(&report)?;
            if let Some(md) = f.get("markdown").and_then(|m| m.as_str()) {
                dir.write_file("report.md", md.as_bytes())?;
            }
        }
    }
    print_summary(out, &dir, &study, &summary, &report);
    if summary.termination == Termination::Interrupted || stages.is_none() {
        return Err(Error::Interrupted(format!(
            "continue with handopt run --resume {}",
            dir.path().display()
        )));
    }
    if summary.evaluations > 0 && summary.failures == summary.evaluations {
        return Err(Error::Failed(format!(
            "every evaluation failed ({}); the first: {}",
            summary.evaluations,
            history.first_error.as_deref().unwrap_or("(from the trace)")
        )));
    }
    Ok(())
}

/// The study's `finish` step on the best point (a script bug is exit 2).
fn finish_step(
    script: &Script,
    study: &Study,
    x: &[f64],
    stages: &[(String, Design)],
) -> Result<Option<Value>, Error> {
    script
        .finish(study, &study.space.design(x), stages)
        .map_err(Error::Script)
}

/// The study's stages, each an ordinary run in `DIR/stages/<label>` (kept
/// when finished, resumed when interrupted); their best designs, or None
/// when one was interrupted.
#[allow(clippy::too_many_arguments)]
fn run_stages(
    registry: &Registry,
    dir: &RunDir,
    study: &Study,
    manifest: &Manifest,
    a: &RunArgs,
    threads: usize,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<Option<Vec<(String, Design)>>, Error> {
    let mut bests = Vec::new();
    for st in &study.stages {
        let sdir = dir.path().join("stages").join(&st.label);
        let budget = st.budget.unwrap_or(study.budget);
        let _ = writeln!(
            err,
            "stage {}: {budget} evaluations of {}",
            st.label, st.objective
        );
        let unit = Unit {
            script: Path::new(&manifest.script),
            dir: &sdir,
            label: &st.label,
            seed: manifest.seed,
            budget,
            threads: a.threads.or(Some(threads)),
            plugins: manifest
                .plugins
                .iter()
                .map(|p| PathBuf::from(&p.path))
                .collect(),
        };
        let report = unit.run(registry, err)?;
        if report.termination == Termination::Interrupted {
            // No `finish` on a partial stage: the resume finishes it.
            let _ = writeln!(
                err,
                "stage {} interrupted; continue with handopt run --resume {}",
                st.label,
                dir.path().display()
            );
            return Ok(None);
        }
        let Some(b) = report.best else {
            return Err(Error::Failed(format!(
                "stage {}: no evaluation succeeded (see {})",
                st.label,
                sdir.join("trace.jsonl").display()
            )));
        };
        let _ = writeln!(
            out,
            "stage {}: best {} = {:.6} ({})",
            st.label,
            st.objectives.first().map_or("value", |s| s.as_str()),
            b.values.first().copied().unwrap_or(f64::NAN),
            sdir.display()
        );
        bests.push((st.label.clone(), Design(b.design)));
    }
    Ok(Some(bests))
}

/// One run of a comparison's objective or a study's stage, in its own
/// directory: kept when finished, resumed when interrupted, else new.
pub(crate) struct Unit<'a> {
    pub script: &'a Path,
    pub dir: &'a Path,
    pub label: &'a str,
    pub seed: u64,
    pub budget: usize,
    pub threads: Option<usize>,
    pub plugins: Vec<PathBuf>,
}

impl Unit<'_> {
    /// Run it (its summary and progress stay quiet; its errors come back)
    /// and return its report.
    pub fn run(&self, registry: &Registry, err: &mut dyn Write) -> Result<Report, Error> {
        self.check_same_unit()?;
        if let Some(r) = read_report(self.dir)? {
            let done = match r.termination {
                Termination::Interrupted => false,
                Termination::Budget => r.evaluations >= self.budget,
                _ => true,
            };
            if done {
                return Ok(r);
            }
        }
        let resume = self.dir.join("manifest.json").exists();
        let args = RunArgs {
            script: (!resume).then(|| self.script.to_path_buf()),
            seed: self.seed,
            out: (!resume).then(|| self.dir.to_path_buf()),
            resume: resume.then(|| self.dir.to_path_buf()),
            threads: self.threads,
            budget: Some(self.budget),
            plugins: self.plugins.clone(),
            unit: (!resume).then(|| self.label.to_string()),
            shard: None,
            merge: Vec::new(),
            interrupt_after: None,
        };
        let (mut sink, mut quiet) = (Vec::new(), Vec::new());
        match run(registry, &args, &mut sink, &mut quiet) {
            // Interrupted: the report says so; the caller decides.
            Ok(()) | Err(Error::Interrupted(_)) => {}
            Err(e) => {
                let _ = err.write_all(&quiet);
                return Err(e);
            }
        }
        read_report(self.dir)?.ok_or_else(|| {
            Error::Failed(format!("{}: the run wrote no report", self.dir.display()))
        })
    }
}

impl Unit<'_> {
    /// A unit directory that already holds a run must hold this unit's:
    /// the same script (path and contents), objective, seed and budget.
    /// Anything else is refused by name: its results would be another
    /// comparison's, printed under this one (issue 22, item 6).
    fn check_same_unit(&self) -> Result<(), Error> {
        if !self.dir.join("manifest.json").exists() {
            return Ok(());
        }
        let m = handopt_optim::rundir::read_manifest(self.dir)?;
        let source = std::fs::read(self.script).map_err(io(self.script))?;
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
        if m.unit.as_deref() != Some(self.label) {
            changed.push(format!("objective {:?} then, {:?} now", m.unit, self.label));
        }
        if m.seed != self.seed {
            changed.push(format!("seed {} then, {} now", m.seed, self.seed));
        }
        if m.budget != self.budget {
            changed.push(format!("budget {} then, {} now", m.budget, self.budget));
        }
        if changed.is_empty() {
            return Ok(());
        }
        Err(Error::input(
            self.dir.display().to_string(),
            "manifest.json",
            format!(
                "the run of this unit, but it holds another: {}; choose another --out or remove this directory",
                changed.join("; ")
            ),
        ))
    }
}

/// A run directory's `report.json`, if it has one.
pub(crate) fn read_report(dir: &Path) -> Result<Option<Report>, Error> {
    let p = dir.join("report.json");
    if !p.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| Error::input(p.display().to_string(), "", format!("a run report: {e}")))
}

/// A new run: load the script, build the manifest, create the directory.
fn prepare_new(registry: &Registry, a: &RunArgs, err: &mut dyn Write) -> Result<Prepared, Error> {
    let script_path = a.script.clone().ok_or_else(|| {
        Error::input(
            "handopt run",
            "SCRIPT",
            "give a study script or --resume DIR",
        )
    })?;
    let source = std::fs::read(&script_path).map_err(io(&script_path))?;
    let registry = with_plugins(registry, &a.plugins, err)?;
    let (script, study) = Script::load(&script_path, registry.clone()).map_err(Error::Script)?;
    let mut study = select_unit(&script_path, study, a.unit.as_deref())?;
    if let Some(b) = a.budget {
        study.budget = b;
    }
    let mut config = seeded(&study, a.seed);
    if let Some(sh) = &a.shard {
        let (k, n) = crate::compare::parse_shard(sh).map_err(|_| {
            Error::input(
                "handopt run",
                "--shard",
                format!("K/N with 0 ≤ K < N, got {sh:?}"),
            )
        })?;
        if !registry
            .optimiser_capabilities(&study.optimiser.name)?
            .shardable
        {
            return Err(Error::input(
                "handopt run",
                "--shard",
                format!(
                    "a grid or sweep study (its designs are split between shards); this one uses {} (run seeds in parallel instead, or handopt compare --shard)",
                    study.optimiser.name
                ),
            ));
        }
        if let Value::Object(o) = &mut config {
            o.insert("shard".into(), json!([k, n]));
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
        None => create_default_dir(&script_path, a.seed, &manifest)?,
    };
    Ok(Prepared {
        dir,
        registry,
        script,
        study,
        manifest,
        replay: Vec::new(),
        resumed: false,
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
        "999 runs of this script and seed exist; choose a directory with --out",
    ))
}

/// A resumed run: lock the directory, check that nothing it depends on changed.
fn prepare_resume(
    registry: &Registry,
    a: &RunArgs,
    dir: &Path,
    err: &mut dyn Write,
) -> Result<Prepared, Error> {
    if let Some(s) = &a.script {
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
    let (rundir, manifest, replay) = RunDir::resume(dir)?;
    let script_path = PathBuf::from(&manifest.script);
    let source = std::fs::read(&script_path).map_err(io(&script_path))?;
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
    for p in &a.plugins {
        if !plugins.contains(p) {
            plugins.push(p.clone());
        }
    }
    let registry = with_plugins(registry, &plugins, err)?;
    let (script, study) = Script::load(&script_path, registry.clone()).map_err(Error::Script)?;
    let mut study = select_unit(&script_path, study, manifest.unit.as_deref())?;
    study.budget = a.budget.unwrap_or(manifest.budget);
    Ok(Prepared {
        dir: rundir,
        registry,
        script,
        study,
        manifest,
        replay,
        resumed: true,
    })
}

/// `--merge DIR…`: the shards' traces in the unsharded order (shard K's
/// j-th design is design K + N j) into a new run directory, then a resume of
/// it, which replays every design and writes the report and plots exactly as
/// an unsharded run would.
fn merge(
    registry: &Registry,
    a: &RunArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    let bad = |m: String| Error::input("handopt run", "--merge", m);
    let target = a
        .out
        .clone()
        .ok_or_else(|| bad("give the merged run directory with --out".into()))?;
    if a.script.is_some() || a.resume.is_some() || a.shard.is_some() {
        return Err(bad("only shard directories and --out".into()));
    }
    let mut shards = Vec::new();
    for d in &a.merge {
        let text = std::fs::read_to_string(d.join("manifest.json")).map_err(io(d))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::input(d.display().to_string(), "manifest.json", e.to_string()))?;
        let shard = m
            .optimiser
            .config
            .get("shard")
            .and_then(|v| serde_json::from_value::<[usize; 2]>(v.clone()).ok());
        let Some([k, n]) = shard else {
            return Err(bad(format!(
                "{} is not a shard (run with --shard K/N)",
                d.display()
            )));
        };
        let records = handopt_optim::rundir::read_trace(&d.join("trace.jsonl"))?;
        // Each shard's designs are numbered 1, 2, … in its trace: a gap is
        // a deleted or damaged line, named here (the replay could only say
        // that the designs differ).
        if let Some((j, r)) = records.iter().enumerate().find(|(j, r)| r.i != j + 1) {
            return Err(Error::input(
                d.join("trace.jsonl").display().to_string(),
                format!("line {}", j + 1),
                format!(
                    "design {} of shard {k}/{n} in order, got design {}: a line of this trace is missing, repeated or out of order; rerun this shard",
                    j + 1,
                    r.i
                ),
            ));
        }
        shards.push((d.clone(), m, k, n, records));
    }
    let unsharded = |m: &Manifest| {
        let mut m = m.clone();
        if let Value::Object(o) = &mut m.optimiser.config {
            o.remove("shard");
        }
        m
    };
    let manifest = unsharded(&shards[0].1);
    let n = shards[0].3;
    let mut seen: Vec<Option<&PathBuf>> = vec![None; n];
    for (d, m, k, nn, _) in &shards {
        if unsharded(m) != manifest || *nn != n {
            return Err(bad(format!(
                "{} and {} are shards of different runs (script, seed, budget, space or shard count differ)",
                shards[0].0.display(),
                d.display()
            )));
        }
        if let Some(prev) = seen[*k] {
            return Err(bad(format!(
                "shard {k}/{n} twice: {} and {}",
                prev.display(),
                d.display()
            )));
        }
        seen[*k] = Some(d);
    }
    let missing: Vec<String> = (0..n)
        .filter(|k| seen[*k].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(bad(format!("missing shards {}", missing.join(", "))));
    }
    // Global order: shard K's j-th record is design K + N j.
    let mut all: Vec<(usize, TraceRecord)> = shards
        .iter()
        .flat_map(|(_, _, k, n, recs)| {
            recs.iter()
                .enumerate()
                .map(move |(j, r)| (k + n * j, r.clone()))
        })
        .collect();
    all.sort_by_key(|(g, _)| *g);
    let mut dir = RunDir::create(&target, &manifest)?;
    // From here the merged directory is ours: a failure removes it, so the
    // same merge can be run again once its cause is fixed.
    let written = dir_records(&mut dir, all);
    // The lock is released before the replay takes it again.
    drop(dir);
    let result = written.and_then(|()| replay(registry, a, &manifest, &target, out, err));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&target);
    }
    result
}

/// The merged trace appended to the new run directory, renumbered.
fn dir_records(dir: &mut RunDir, all: Vec<(usize, TraceRecord)>) -> Result<(), Error> {
    let mut best: Option<f64> = None;
    for (i, (_, mut r)) in all.into_iter().enumerate() {
        r.i = i + 1;
        if let Some(v) = r.values.as_ref().and_then(|v| v.first()) {
            best = Some(best.map_or(*v, |b| b.min(*v)));
        }
        r.best = best;
        dir.append(&r)?;
    }
    Ok(())
}

/// The merged directory resumed: every design replayed, the report and
/// plots written as an unsharded run writes them.
fn replay(
    registry: &Registry,
    a: &RunArgs,
    manifest: &Manifest,
    target: &Path,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    let resume = RunArgs {
        script: None,
        seed: manifest.seed,
        out: None,
        resume: Some(target.to_path_buf()),
        threads: a.threads,
        budget: None,
        plugins: Vec::new(),
        unit: None,
        shard: None,
        merge: Vec::new(),
        interrupt_after: None,
    };
    run(registry, &resume, out, err)
}

/// A comparison script runs one objective at a time (`--unit LABEL`); a
/// plain study takes no `--unit`.
fn select_unit(script: &Path, study: Study, unit: Option<&str>) -> Result<Study, Error> {
    let bad = |m: String| Error::input(script.display().to_string(), "--unit", m);
    match (unit, &study.compare) {
        (None, None) => Ok(study),
        (Some(l), _) => study.unit(l).map_err(bad),
        (None, Some(c)) => Err(bad(format!(
            "a comparison script: run it with handopt compare, or one objective with --unit ({})",
            c.objectives
                .iter()
                .map(|o| o.0.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

fn with_plugins(
    registry: &Registry,
    plugins: &[PathBuf],
    err: &mut dyn Write,
) -> Result<Arc<Registry>, Error> {
    let mut registry = registry.clone();
    crate::load_plugins(&mut registry, plugins, err)?;
    Ok(Arc::new(registry))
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
    p: &mut Prepared,
    a: &RunArgs,
    threads: usize,
    err: &mut dyn Write,
) -> Result<(Result<Summary, String>, History), Error> {
    let Prepared {
        dir,
        registry,
        script,
        study,
        manifest,
        replay,
        ..
    } = p;
    let stop = AtomicBool::new(false);
    let fatal: Mutex<Option<String>> = Mutex::new(None);
    let computed = AtomicUsize::new(0);
    let objective = |d: &Design| -> Outcome {
        if fatal.lock().unwrap_or_else(|e| e.into_inner()).is_some() {
            return Err("the run is stopping".into());
        }
        let r = script.score(study, d);
        let n = computed.fetch_add(1, Ordering::SeqCst) + 1;
        if a.interrupt_after.is_some_and(|k| n >= k) || CTRL_C.load(Ordering::SeqCst) {
            stop.store(true, Ordering::SeqCst);
        }
        match r {
            Ok(s) => Ok(Scored {
                values: s.values,
                report: s.report,
            }),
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
    let mut progress = Progress::new(study.budget, a.interrupt_after.is_none(), err);
    let mut writer = TraceWriter(dir);
    let summary = Executor::new(&study.space, &objective)
        .budget(study.budget)
        .threads(threads)
        .replay(replay.iter().map(TraceRecord::recorded).collect())
        .stop_flag(&stop)
        .observe(&mut writer)
        .observe(&mut history)
        .observe(&mut progress)
        .run(opt.as_mut())?;
    progress.finish();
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

fn report_of(
    study: &Study,
    manifest: &Manifest,
    s: &Summary,
    h: &History,
    replayed: usize,
    threads: usize,
) -> Report {
    Report {
        schema: RUN_SCHEMA.into(),
        script: manifest.script.clone(),
        seed: manifest.seed,
        termination: s.termination,
        best: s
            .best
            .as_ref()
            .map(|(x, v)| scored(study, x, v, h.report_of(x))),
        pareto_front: s
            .front
            .iter()
            .map(|(x, v)| scored(study, x, v, None))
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
    dir: &RunDir,
    study: &Study,
    manifest: &Manifest,
    s: &Summary,
    h: &History,
    caps: handopt_core::Capabilities,
) -> Result<(), Error> {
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
    if let Some(Value::Object(m)) = s.best.as_ref().and_then(|(x, _)| h.report_of(x)) {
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
        let fr: Vec<(f64, f64)> = s.front.iter().map(|(_, v)| (v[0], v[1])).collect();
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

fn print_summary(out: &mut dyn Write, dir: &RunDir, study: &Study, s: &Summary, r: &Report) {
    let _ = writeln!(
        out,
        "{}: {} after {} evaluations ({} from the trace, {} cache hits, {} failed) in {:.1} s",
        dir.path().display(),
        s.termination.name(),
        s.evaluations,
        r.replayed,
        s.cache_hits,
        s.failures,
        s.seconds
    );
    if let Some((x, v)) = &s.best {
        let _ = writeln!(
            out,
            "best {} = {:.6}",
            study.objectives.first().map_or("objective", |s| s),
            v[0]
        );
        for (var, val) in study.space.variables().iter().zip(x) {
            let _ = writeln!(out, "  {} = {val}", var.name());
        }
    }
    if s.termination == Termination::Interrupted {
        let _ = writeln!(
            out,
            "stopped early; continue with: handopt run --resume {}",
            dir.path().display()
        );
    }
}
