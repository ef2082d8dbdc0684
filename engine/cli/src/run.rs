//! `handopt run SCRIPT`: run a study script (README "Writing a study").
//!
//! The run directory holds `manifest.json` (versions, script hash, seed,
//! inputs), `trace.jsonl` (one line per distinct evaluation, appended and
//! flushed as they finish: the checkpoint), `report.json` (written
//! atomically at the end, also after Ctrl-C) and the plots
//! `convergence.svg` and `best_report.svg`. `--resume DIR` rebuilds the
//! optimiser from the manifest's seed and replays the trace, so the
//! continued run is bit-identical to an uninterrupted one.

use crate::{plot, write_atomic};
use clap::Args;
use handopt_core::{Design, Error, Registry, Variable};
use handopt_optim::runner::{self, Evaluation, Outcome, Recorded, RunOptions};
use handopt_script::study::Script;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Set by Ctrl-C (process-wide); each run polls it into its own stop flag,
/// so runs in one process (the tests) cannot stop each other.
static CTRL_C: AtomicBool = AtomicBool::new(false);

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The study script (.rhai); optional with --resume.
    pub script: Option<PathBuf>,
    /// Seed of the optimiser (same seed, same run).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run directory (default runs/<script>-seed<N>).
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
    /// Testing aid: behave as if Ctrl-C came after N evaluations.
    #[arg(long, hide = true)]
    pub interrupt_after: Option<usize>,
}

/// FNV-1a, 64 bits: a content hash for the manifest.
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

fn read_json(path: &Path) -> Result<Value, Error> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::input(
            path.display().to_string(),
            "",
            format!("not valid JSON: {e}"),
        )
    })
}

/// The recorded evaluations of a trace (a truncated last line is dropped).
fn read_trace(path: &Path) -> Result<Vec<Value>, Error> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<Value>(l) {
            Ok(v) => out.push(v),
            Err(_) if i + 1 == lines.len() => break,
            Err(e) => {
                return Err(Error::input(
                    path.display().to_string(),
                    format!("line {}", i + 1),
                    format!("not a trace record: {e}"),
                ));
            }
        }
    }
    Ok(out)
}

fn floats(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(|x| x.as_f64()).collect()
}

fn design_key(d: &Design) -> Vec<u64> {
    d.0.values().map(|v| v.to_bits()).collect()
}

struct Progress {
    tty: bool,
    total: usize,
    start: Instant,
    every: usize,
}

impl Progress {
    fn line(&self, e: &Evaluation, err: &mut dyn Write) {
        let done = e.index;
        let el = self.start.elapsed().as_secs_f64();
        let eta = if done > 0 {
            el / done as f64 * self.total.saturating_sub(done) as f64
        } else {
            0.0
        };
        let best = e.best.map_or("—".to_string(), |b| format!("{b:.6}"));
        if self.tty {
            let w = 30;
            let fill = (w * done / self.total.max(1)).min(w);
            let _ = write!(
                err,
                "\r[{}{}] {done}/{} best {best} eta {:.0} s   ",
                "=".repeat(fill),
                " ".repeat(w - fill),
                self.total,
                eta
            );
            let _ = err.flush();
        } else if done.is_multiple_of(self.every) || done == self.total {
            let _ = writeln!(
                err,
                "evaluation {done}/{} best {best} elapsed {el:.1} s eta {eta:.0} s",
                self.total
            );
        }
    }
}

pub fn run(
    registry: &Registry,
    a: &RunArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), Error> {
    CTRL_C.store(false, Ordering::SeqCst);
    let _ = ctrlc::set_handler(|| CTRL_C.store(true, Ordering::SeqCst));
    let stop = AtomicBool::new(false);
    // What to run: a script, or the manifest of a run to resume.
    let (script_path, seed, dir, manifest_old) = match &a.resume {
        Some(dir) => {
            let m = read_json(&dir.join("manifest.json"))?;
            let script = m["script"].as_str().ok_or_else(|| {
                Error::input(
                    dir.join("manifest.json").display().to_string(),
                    "script",
                    "missing",
                )
            })?;
            let seed = m["seed"].as_u64().ok_or_else(|| {
                Error::input(
                    dir.join("manifest.json").display().to_string(),
                    "seed",
                    "missing",
                )
            })?;
            (PathBuf::from(script), seed, dir.clone(), Some(m))
        }
        None => {
            let script = a.script.clone().ok_or_else(|| {
                Error::input(
                    "handopt run",
                    "SCRIPT",
                    "give a study script or --resume DIR",
                )
            })?;
            let stem = script
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("study")
                .to_string();
            let dir = a
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join(format!("{stem}-seed{}", a.seed)));
            (script, a.seed, dir, None)
        }
    };
    let source = std::fs::read(&script_path).map_err(io(&script_path))?;
    let hash = fnv1a(&source);
    if let Some(m) = &manifest_old {
        if m["script_hash"].as_str() != Some(hash.as_str()) {
            return Err(Error::input(
                script_path.display().to_string(),
                "",
                format!(
                    "changed since the run in {} started (hash {} now, {} then); a resumed run must use the same script",
                    dir.display(),
                    hash,
                    m["script_hash"]
                ),
            ));
        }
    } else if dir.join("trace.jsonl").exists() {
        return Err(Error::input(
            dir.display().to_string(),
            "",
            "already holds a run; continue it with --resume, or choose another --out",
        ));
    }
    // Plugins: those given, and on resume those the manifest lists.
    let mut plugins: Vec<PathBuf> = a.plugins.clone();
    if let Some(m) = &manifest_old {
        for p in m["plugins"].as_array().into_iter().flatten() {
            if let Some(path) = p["path"].as_str() {
                if !plugins.iter().any(|q| q.display().to_string() == path) {
                    plugins.push(PathBuf::from(path));
                }
            }
        }
    }
    let mut registry = registry.clone();
    crate::load_plugins(&mut registry, &plugins, err)?;
    let registry = Arc::new(registry);
    let (script, mut study) =
        Script::load(&script_path, registry.clone()).map_err(Error::Script)?;
    if let Some(b) = a.budget {
        study.budget = b;
    }
    if let Some(m) = &manifest_old {
        if let Some(b) = m["budget"].as_u64() {
            study.budget = a.budget.unwrap_or(b as usize);
        }
    }
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let mut config = study.optimiser.config.clone();
    if let Value::Object(o) = &mut config {
        o.entry("seed").or_insert(json!(seed));
    }
    let factory = registry.optimiser(&study.optimiser.name)?;
    let mut opt = factory(&config, &study.space).map_err(|e| match e {
        Error::Input(mut ps) => {
            for p in &mut ps {
                p.file = format!("{}: {}", script_path.display(), study.optimiser.name);
            }
            Error::Input(ps)
        }
        e => e,
    })?;
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let manifest = json!({
        "handopt_version": env!("CARGO_PKG_VERSION"),
        "rhai": "1",
        "script": script_path.display().to_string(),
        "script_hash": hash,
        "seed": seed,
        "budget": study.budget,
        "optimiser": {"name": study.optimiser.name, "config": config},
        "space": study.space,
        "objectives": study.objectives,
        "plugins": plugins.iter().map(|p| json!({
            "path": p.display().to_string(),
            "hash": std::fs::read(p).map(|b| fnv1a(&b)).unwrap_or_default(),
        })).collect::<Vec<_>>(),
        "inputs": study.inputs.iter().map(|p| json!({
            "path": p,
            "hash": std::fs::read(p).map(|b| fnv1a(&b)).unwrap_or_default(),
        })).collect::<Vec<_>>(),
    });
    if manifest_old.is_none() {
        write_atomic(
            &dir.join("manifest.json"),
            serde_json::to_string_pretty(&manifest).unwrap().as_bytes(),
        )?;
    }
    // Replay what the trace holds.
    let trace_path = dir.join("trace.jsonl");
    let old = read_trace(&trace_path)?;
    let replay: Vec<Recorded> = old
        .iter()
        .filter_map(|r| {
            Some(Recorded {
                x: floats(&r["x"])?,
                result: match floats(&r["values"]) {
                    Some(v) => Ok(v),
                    None => Err(r["error"].as_str().unwrap_or("failed").to_string()),
                },
            })
        })
        .collect();
    let mut trace = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&trace_path)
        .map_err(io(&trace_path))?;
    // The objective, with the script's report kept aside per design.
    let reports: Mutex<HashMap<Vec<u64>, Value>> = Mutex::new(HashMap::new());
    for r in &old {
        if let (Some(x), Some(rep)) = (floats(&r["x"]), r.get("report")) {
            let d = study.space.design(&x);
            reports
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .insert(design_key(&d), rep.clone());
        }
    }
    let fatal: Mutex<Option<String>> = Mutex::new(None);
    let computed = AtomicUsize::new(0);
    let interrupt_after = a.interrupt_after;
    let objective = |d: &Design| -> Outcome {
        if fatal.lock().unwrap_or_else(|e| e.into_inner()).is_some() {
            return Err("the run is stopping".into());
        }
        let r = script.score(&study, d);
        if let Some(n) = interrupt_after {
            if computed.fetch_add(1, Ordering::SeqCst) + 1 >= n {
                stop.store(true, Ordering::SeqCst);
            }
        }
        if CTRL_C.load(Ordering::SeqCst) {
            stop.store(true, Ordering::SeqCst);
        }
        match r {
            Ok(s) => {
                if let Some(rep) = s.report {
                    reports
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .insert(design_key(d), rep);
                }
                Ok(s.values)
            }
            Err(e) if e.fatal => {
                *fatal.lock().unwrap_or_else(|e| e.into_inner()) = Some(e.message.clone());
                stop.store(true, Ordering::SeqCst);
                Err(e.message)
            }
            Err(e) => Err(e.message),
        }
    };
    let progress = Progress {
        tty: std::io::stderr().is_terminal() && a.interrupt_after.is_none(),
        total: study.budget,
        start: Instant::now(),
        every: (study.budget / 20).max(1),
    };
    let mut values: Vec<Option<f64>> = Vec::new();
    let mut all: Vec<(Vec<f64>, Option<Vec<f64>>)> = Vec::new();
    let mut best_x: Vec<Vec<f64>> = Vec::new();
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut write_err: Option<Error> = None;
    let opts = RunOptions {
        budget: study.budget,
        threads,
        max_idle_batches: 1000,
    };
    let summary = runner::run(
        opt.as_mut(),
        &study.space,
        &objective,
        &opts,
        &replay,
        &stop,
        &mut |e: &Evaluation| {
            let v = e.result.as_ref().ok().map(|v| v[0]);
            values.push(v);
            all.push((e.x.clone(), e.result.as_ref().ok().cloned()));
            if let Some(v) = v {
                if best.as_ref().is_none_or(|b| v < b.0) {
                    best = Some((v, e.x.clone()));
                }
            }
            best_x.push(best.as_ref().map_or_else(|| e.x.clone(), |b| b.1.clone()));
            if !e.replayed {
                let rep = reports
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .get(&design_key(&e.design))
                    .cloned();
                let rec = json!({
                    "i": e.index,
                    "x": e.x,
                    "design": e.design.0,
                    "values": e.result.as_ref().ok(),
                    "error": e.result.as_ref().err(),
                    "report": rep,
                    "seconds": e.seconds,
                    "best": e.best,
                });
                if let Err(x) = writeln!(trace, "{rec}").and_then(|_| trace.flush()) {
                    write_err.get_or_insert(io(&trace_path)(x));
                }
            }
            progress.line(e, err);
        },
    )?;
    if progress.tty {
        let _ = writeln!(err);
    }
    if let Some(e) = write_err {
        return Err(e);
    }
    if let Some(msg) = fatal.into_inner().unwrap_or_else(|e| e.into_inner()) {
        // A script bug: leave no half-made run behind (a resumed one keeps its trace).
        if manifest_old.is_none() {
            drop(trace);
            let _ = std::fs::remove_file(&trace_path);
            let _ = std::fs::remove_file(dir.join("manifest.json"));
            let _ = std::fs::remove_dir(&dir);
        }
        return Err(Error::Script(msg));
    }
    let termination = summary.termination.name();
    let (best_design, best_values, best_report) = match &summary.best {
        Some((x, v)) => {
            let d = study.space.design(x);
            let rep = reports
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .get(&design_key(&d))
                .cloned();
            (json!(d.0), json!(v), rep)
        }
        None => (Value::Null, Value::Null, None),
    };
    let front: Vec<Value> = summary
        .front
        .iter()
        .map(|(x, v)| json!({"design": study.space.design(x).0, "values": v}))
        .collect();
    let report = json!({
        "pareto_front": front,
        "script": script_path.display().to_string(),
        "seed": seed,
        "termination": termination,
        "best": {"design": best_design, "values": best_values, "report": best_report},
        "objectives": study.objectives,
        "evaluations": summary.evaluations,
        "replayed": replay.len().min(summary.evaluations),
        "proposals": summary.proposals,
        "cache_hits": summary.cache_hits,
        "failures": summary.failures,
        "seconds": summary.seconds,
        "threads": threads,
    });
    write_atomic(
        &dir.join("report.json"),
        serde_json::to_string_pretty(&report).unwrap().as_bytes(),
    )?;
    // Plots.
    let names: Vec<String> = study
        .space
        .variables
        .iter()
        .map(|v| v.name().to_string())
        .collect();
    let bounds: Vec<(f64, f64)> = study.space.variables.iter().map(Variable::bounds).collect();
    write_atomic(
        &dir.join("convergence.svg"),
        plot::convergence(&values, &best_x, &names, &bounds).as_bytes(),
    )?;
    if let Some(Value::Object(m)) = &best_report {
        let items: Vec<(String, f64)> = m
            .iter()
            .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
            .collect();
        if !items.is_empty() {
            write_atomic(
                &dir.join("best_report.svg"),
                plot::bars("best design: the objective's report", &items).as_bytes(),
            )?;
        }
    }
    if !summary.front.is_empty() && study.objectives.len() >= 2 {
        let pts: Vec<(f64, f64)> = all
            .iter()
            .filter_map(|(_, v)| v.as_ref().filter(|v| v.len() >= 2).map(|v| (v[0], v[1])))
            .collect();
        let fr: Vec<(f64, f64)> = summary.front.iter().map(|(_, v)| (v[0], v[1])).collect();
        write_atomic(
            &dir.join("pareto.svg"),
            plot::pareto((&study.objectives[0], &study.objectives[1]), &pts, &fr).as_bytes(),
        )?;
    }
    if study.optimiser.name == "sweep" {
        let cfg: handopt_optim::sweep::SweepConfig = serde_json::from_value(config.clone())
            .map_err(|e| Error::input("optimiser", "sweep", e.to_string()))?;
        let base = handopt_optim::sweep::base_point(&cfg, &study.space)?;
        let reps = reports.lock().unwrap_or_else(|e| e.into_inner());
        let mut panels = Vec::new();
        let mut table = serde_json::Map::new();
        for (i, name) in names.iter().enumerate() {
            let mut pts: Vec<(f64, Value)> = all
                .iter()
                .filter(|(x, _)| {
                    x.iter()
                        .zip(&base)
                        .enumerate()
                        .all(|(k, (a, b))| k == i || a == b)
                })
                .filter_map(|(x, _)| {
                    reps.get(&design_key(&study.space.design(x)))
                        .map(|r| (x[i], r.clone()))
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let keys: Vec<String> = pts
                .first()
                .and_then(|p| p.1.as_object())
                .map(|m| m.keys().cloned().collect())
                .unwrap_or_default();
            // Plotted as the change from the base design, in percent, so
            // grasps of very different PGR share one axis.
            let at_base = pts.iter().find(|(x, _)| *x == base[i]).map(|p| p.1.clone());
            let series: Vec<(String, Vec<(f64, f64)>)> = keys
                .iter()
                .map(|k| {
                    let b = at_base
                        .as_ref()
                        .and_then(|r| r[k].as_f64())
                        .filter(|b| *b != 0.0);
                    let line = pts
                        .iter()
                        .filter_map(|(x, r)| {
                            let y = r[k].as_f64()?;
                            Some((*x, b.map_or(0.0, |b| 100.0 * (y / b - 1.0))))
                        })
                        .collect();
                    (k.clone(), line)
                })
                .collect();
            table.insert(
                name.clone(),
                json!(
                    pts.iter()
                        .map(|(x, r)| json!({"value": x, "report": r}))
                        .collect::<Vec<_>>()
                ),
            );
            panels.push((name.clone(), series));
        }
        write_atomic(
            &dir.join("sensitivity.svg"),
            plot::sensitivity(&panels).as_bytes(),
        )?;
        write_atomic(
            &dir.join("sensitivity.json"),
            serde_json::to_string_pretty(
                &json!({"base": study.space.design(&base).0, "variables": table}),
            )
            .unwrap()
            .as_bytes(),
        )?;
    }
    let _ = writeln!(
        out,
        "{}: {} after {} evaluations ({} from the trace, {} cache hits, {} failed) in {:.1} s",
        dir.display(),
        termination,
        summary.evaluations,
        replay.len().min(summary.evaluations),
        summary.cache_hits,
        summary.failures,
        summary.seconds
    );
    if let Some((x, v)) = &summary.best {
        let _ = writeln!(
            out,
            "best {} = {:.6}",
            study.objectives.first().map_or("objective", |s| s),
            v[0]
        );
        for (n, val) in names.iter().zip(x) {
            let _ = writeln!(out, "  {n} = {val}");
        }
    }
    if summary.termination == runner::Termination::Interrupted {
        let _ = writeln!(
            out,
            "stopped early; continue with: handopt run --resume {}",
            dir.display()
        );
    }
    Ok(())
}
