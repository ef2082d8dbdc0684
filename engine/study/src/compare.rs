//! `handopt compare SCRIPT [--seeds 1,2,3] [--budget N] [--shard K/N]` and
//! `handopt compare --merge DIR…`: several objectives of one comparison
//! script (`compare(#{…})`), each optimised under the same optimiser, budget
//! and seeds, then every best design cross-scored on one panel.
//!
//! Each (objective, seed) is a unit: an ordinary run directory
//! `OUT/units/<label>-seed<N>` made by `handopt run --unit`, so it resumes
//! like any run and a rerun of the same command continues where it stopped.
//! A shard runs the units `i` with `i mod N = K` (stable: the units are in
//! label order, then seed order) and writes `shard.json`; `--merge` checks
//! that the shards cover every unit exactly once and builds the same tables
//! as an unsharded run.

use crate::panel::{Column, Panel};
use crate::plugins::with_plugins;
use crate::run::Settings;
use crate::stages::Unit;
use crate::{Shard, plot};
use handopt_core::{Budget, Design, Error, GraspSystem, Registry};
use handopt_optim::rundir::{self, fnv1a, write_atomic};
use handopt_script::{Script, Study};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// How to run a comparison.
#[derive(Clone, Debug, Default)]
pub struct CompareConfig {
    /// Seeds; every objective runs once per seed.
    pub seeds: Vec<u64>,
    /// Distinct evaluations per run (default: the script's budget).
    pub budget: Option<Budget>,
    /// Threads (per run), plugins (their metrics join the panel), Ctrl-C.
    pub settings: Settings,
    /// Output directory (default runs/<script>-compare, or
    /// runs/<script>-compare-shardKofN for a shard).
    pub out: Option<PathBuf>,
    /// Run only this shard of the units.
    pub shard: Option<Shard>,
    /// Add each best design's closing simulations to the panel: the
    /// released grasp's Q_eps and the disturbance resistance per grasp,
    /// simulated with these options (the `simulate` tool's: `engine`,
    /// `stroke_m`, `tendon_force_n`, …; `resist` is always on).
    pub simulate: Option<serde_json::Value>,
}

/// What a comparison (or one shard of it) produced.
#[derive(Debug)]
pub enum CompareOutcome {
    /// A shard ran its units and wrote `shard.json`.
    Shard {
        /// Which shard.
        shard: Shard,
        /// Its units' names.
        units: Vec<String>,
        /// Its directory.
        dir: PathBuf,
    },
    /// The tables and plots were written.
    Tables {
        /// `report.md`.
        markdown: String,
        /// The output directory.
        dir: PathBuf,
        /// Designs cross-scored on the panel.
        designs: usize,
        /// Wall time of the cross-scoring, s.
        scoring_seconds: f64,
    },
}

/// What identifies a comparison: every shard of it must agree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The script.
    pub script: String,
    /// Its hash.
    pub script_hash: String,
    /// Objective labels, in order.
    pub labels: Vec<String>,
    /// Seeds, in order.
    pub seeds: Vec<u64>,
    /// Evaluations per run.
    pub budget: usize,
}

impl Plan {
    /// Every unit name, in the stable order shards split.
    pub fn units(&self) -> Vec<(String, u64)> {
        self.labels
            .iter()
            .flat_map(|l| self.seeds.iter().map(move |&s| (l.clone(), s)))
            .collect()
    }
}

fn unit_name(label: &str, seed: u64) -> String {
    format!("{label}-seed{seed}")
}

/// `shard.json` of a sharded run.
#[derive(Debug, Serialize, Deserialize)]
struct ShardFile {
    schema: String,
    plan: Plan,
    shard: usize,
    of: usize,
    units: Vec<String>,
}

const SHARD_SCHEMA: &str = "handopt-compare-shard/1";
const COMPARE_SCHEMA: &str = "handopt-compare/1";

fn bad(key: &str, message: impl Into<String>) -> Error {
    Error::setting(key, message)
}

/// Run a comparison script's objectives, each optimised per seed as a unit
/// (or one shard's units), then, unsharded, cross-score them:
/// the tables. Unit notes ("unit 2/6 …: done in 4.1 s") go to `log`.
/// An interrupted unit stops the comparison with `Error::Interrupted`:
/// the same call continues it.
pub fn run(
    registry: &Registry,
    script_path: &Path,
    a: &CompareConfig,
    log: &mut dyn Write,
) -> Result<CompareOutcome, Error> {
    let reg = with_plugins(registry, &a.settings.plugins, log)?;
    let (script, study) = Script::load(script_path, reg.clone()).map_err(Error::Script)?;
    let Some(c) = &study.compare else {
        return Err(Error::input(
            script_path.display().to_string(),
            "",
            "a comparison script: it must call compare(#{ objectives: #{ label: \"function\", … }, … }), not study()",
        ));
    };
    let source = std::fs::read(script_path).map_err(Error::io_at(script_path))?;
    let plan = Plan {
        script: script_path.display().to_string(),
        script_hash: fnv1a(&source),
        labels: c.objectives.iter().map(|o| o.0.clone()).collect(),
        seeds: a.seeds.clone(),
        budget: a.budget.map_or(study.budget, Budget::get),
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| default_dir(script_path, a.shard));
    if dir.exists() && !dir.is_dir() {
        return Err(Error::setting(
            "out",
            format!(
                "{}: a directory for the comparison (this path is a file)",
                dir.display()
            ),
        ));
    }
    let units = plan.units();
    let mine: Vec<usize> = (0..units.len())
        .filter(|&i| a.shard.is_none_or(|s| s.holds(i)))
        .collect();
    for (done, &i) in mine.iter().enumerate() {
        let (label, seed) = &units[i];
        let t = std::time::Instant::now();
        run_unit(
            registry,
            a,
            script_path,
            &dir,
            label,
            *seed,
            plan.budget,
            log,
        )?;
        let _ = writeln!(
            log,
            "unit {}/{} {}: done in {:.1} s",
            done + 1,
            mine.len(),
            unit_name(label, *seed),
            t.elapsed().as_secs_f64()
        );
    }
    if let Some(shard) = a.shard {
        let names = mine
            .iter()
            .map(|&i| unit_name(&units[i].0, units[i].1))
            .collect();
        return write_shard(plan, shard, names, dir);
    }
    let sources: BTreeMap<String, PathBuf> = units
        .iter()
        .map(|(l, s)| (unit_name(l, *s), dir.join("units").join(unit_name(l, *s))))
        .collect();
    tables(
        &script,
        &study,
        &reg,
        &plan,
        &sources,
        &dir,
        a.simulate.as_ref(),
    )
}
/// `runs/<stem>-compare`, each shard its own (shards never share shard.json).
fn default_dir(script: &Path, shard: Option<Shard>) -> PathBuf {
    let stem = script
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("compare");
    let tail = shard.map_or(String::new(), |s| format!("-shard{}of{}", s.k(), s.n()));
    PathBuf::from("runs").join(format!("{stem}-compare{tail}"))
}

/// A shard's `shard.json`. A shard with no units (a job array larger than
/// the comparison) is still a shard: its file says so, and the merge accepts it.
fn write_shard(
    plan: Plan,
    shard: Shard,
    units: Vec<String>,
    dir: PathBuf,
) -> Result<CompareOutcome, Error> {
    std::fs::create_dir_all(&dir)
        .map_err(|e| Error::setting("out", format!("{}: {e}", dir.display())))?;
    let f = ShardFile {
        schema: SHARD_SCHEMA.into(),
        plan,
        shard: shard.k(),
        of: shard.n(),
        units,
    };
    write_json(
        &dir.join("shard.json"),
        &serde_json::to_value(&f).expect("serialisable"),
    )?;
    Ok(CompareOutcome::Shard {
        shard,
        units: f.units,
        dir,
    })
}

/// Run (or resume, or keep) one unit; Err when it was interrupted.
#[allow(clippy::too_many_arguments)]
fn run_unit(
    registry: &Registry,
    a: &CompareConfig,
    script: &Path,
    dir: &Path,
    label: &str,
    seed: u64,
    budget: usize,
    log: &mut dyn Write,
) -> Result<(), Error> {
    let udir = dir.join("units").join(unit_name(label, seed));
    let unit = Unit {
        script,
        dir: &udir,
        label,
        seed,
        budget: Budget::try_from(budget)
            .map_err(|e| Error::input(script.display().to_string(), "budget", e))?,
        settings: a.settings.clone(),
    };
    let report = unit.run(registry, log)?;
    if report.termination == handopt_optim::runner::Termination::Interrupted {
        return Err(Error::Interrupted(udir));
    }
    Ok(())
}

fn write_json(path: &Path, v: &Value) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(v).expect("serialisable");
    write_atomic(path, format!("{text}\n").as_bytes())
}

/// The tables of a sharded comparison from its shards' directories
/// (every unit exactly once, the same plan, the script unchanged),
/// written to `out` (default: `merged` beside the first shard).
pub fn merge(
    registry: &Registry,
    shard_dirs: &[PathBuf],
    out: Option<&Path>,
    plugins: &[PathBuf],
    simulate: Option<&serde_json::Value>,
    log: &mut dyn Write,
) -> Result<CompareOutcome, Error> {
    let shards = read_shards(shard_dirs)?;
    let (d0, f0) = &shards[0];
    let plan = f0.plan.clone();
    let sources = merged_sources(&shards)?;
    let reg = with_plugins(registry, plugins, log)?;
    // The shards' script, unchanged: it scores the panel.
    let source = std::fs::read(&plan.script).map_err(Error::io_at(Path::new(&plan.script)))?;
    if fnv1a(&source) != plan.script_hash {
        return Err(Error::input(
            &plan.script,
            "",
            "changed since the shards ran (its hash differs from shard.json's); merge with the script they ran",
        ));
    }
    let (script, study) =
        Script::load(Path::new(&plan.script), reg.clone()).map_err(Error::Script)?;
    let dir = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| d0.parent().unwrap_or(Path::new(".")).join("merged"));
    tables(&script, &study, &reg, &plan, &sources, &dir, simulate)
}
/// Every shard's `shard.json`, all of one plan.
fn read_shards(dirs: &[PathBuf]) -> Result<Vec<(PathBuf, ShardFile)>, Error> {
    let mut shards = Vec::new();
    for d in dirs {
        let p = d.join("shard.json");
        let text = std::fs::read_to_string(&p).map_err(|e| {
            Error::input(
                p.display().to_string(),
                "",
                format!("a shard of a comparison (its shard.json): {e}"),
            )
        })?;
        let f: ShardFile = serde_json::from_str(&text)
            .map_err(|e| Error::input(p.display().to_string(), "", format!("a shard file: {e}")))?;
        if f.schema != SHARD_SCHEMA {
            return Err(Error::input(
                p.display().to_string(),
                "schema",
                format!("\"{SHARD_SCHEMA}\", got {:?}", f.schema),
            ));
        }
        shards.push((d.clone(), f));
    }
    let Some((d0, f0)) = shards.first() else {
        return Err(bad("merge", "at least one shard directory"));
    };
    if let Some((d, _)) = shards[1..].iter().find(|(_, f)| f.plan != f0.plan) {
        return Err(bad(
            "merge",
            format!(
                "{} and {} are shards of different comparisons (script, seeds, objectives or budget differ)",
                d0.display(),
                d.display()
            ),
        ));
    }
    Ok(shards)
}

/// Each unit's directory, from the one shard that ran it.
fn merged_sources(shards: &[(PathBuf, ShardFile)]) -> Result<BTreeMap<String, PathBuf>, Error> {
    let mut sources: BTreeMap<String, PathBuf> = BTreeMap::new();
    for (d, f) in shards {
        for u in &f.units {
            if let Some(prev) = sources.insert(u.clone(), d.join("units").join(u)) {
                return Err(bad(
                    "merge",
                    format!(
                        "unit {u} is in two shards: {} and {}",
                        prev.display(),
                        d.display()
                    ),
                ));
            }
        }
    }
    let missing: Vec<String> = shards[0]
        .1
        .plan
        .units()
        .iter()
        .map(|(l, s)| unit_name(l, *s))
        .filter(|u| !sources.contains_key(u))
        .collect();
    if !missing.is_empty() {
        let shards_seen: Vec<String> = shards
            .iter()
            .map(|(_, f)| format!("{}/{}", f.shard, f.of))
            .collect();
        return Err(bad(
            "merge",
            format!(
                "missing units {} (shards given: {}; a shard K/N holds units i with i mod N = K)",
                missing.join(", "),
                shards_seen.join(", ")
            ),
        ));
    }
    Ok(sources)
}

/// The comparison of a study (loaded scripts are checked to have one).
fn comparison(study: &Study) -> Result<&handopt_script::Comparison, Error> {
    study
        .compare
        .as_ref()
        .ok_or_else(|| Error::Failed("the script no longer calls compare(#{…})".into()))
}

/// One unit's outcome.
struct UnitResult {
    label: String,
    seed: u64,
    evaluations: usize,
    seconds: f64,
    best_value: Option<f64>,
    design: BTreeMap<String, f64>,
    panel: Panel,
    best_so_far: Vec<f64>,
}

/// Score every unit's best design on the panel; write the tables and plots.
fn tables(
    script: &Script,
    study: &Study,
    registry: &Registry,
    plan: &Plan,
    sources: &BTreeMap<String, PathBuf>,
    dir: &Path,
    simulate: Option<&serde_json::Value>,
) -> Result<CompareOutcome, Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    // Cross-scoring: the designs in parallel (results in unit order).
    let t = std::time::Instant::now();
    let results: Vec<UnitResult> = plan
        .units()
        .into_par_iter()
        .map(|(label, seed)| {
            unit_result(
                script,
                study,
                registry,
                &sources[&unit_name(&label, seed)],
                (label, seed),
                simulate,
            )
        })
        .collect::<Result<_, _>>()?;
    let scoring = t.elapsed().as_secs_f64();
    let doc = serde_json::to_value(document(plan, &results)).expect("serialisable");
    write_json(&dir.join("compare.json"), &doc)?;
    write_atomic(&dir.join("compare.csv"), csv(&results).as_bytes())?;
    let md = markdown(plan, &results, simulate);
    write_atomic(&dir.join("report.md"), md.as_bytes())?;
    write_plots(dir, plan, study, &results)?;
    Ok(CompareOutcome::Tables {
        markdown: md,
        dir: dir.to_path_buf(),
        designs: results.len(),
        scoring_seconds: scoring,
    })
}

/// One unit's report, trace and the panel scores of its best design.
fn unit_result(
    script: &Script,
    study: &Study,
    registry: &Registry,
    udir: &Path,
    (label, seed): (String, u64),
    simulate: Option<&serde_json::Value>,
) -> Result<UnitResult, Error> {
    let report = rundir::read_report(udir)?.ok_or_else(|| {
        Error::input(
            udir.display().to_string(),
            "report.json",
            "a finished unit run (rerun the compare command to finish it)",
        )
    })?;
    let panel = match &report.best {
        Some(b) => panel(script, study, registry, &Design(b.design.clone()), simulate)?,
        None => Panel::default(),
    };
    let best = report.best.as_ref();
    Ok(UnitResult {
        label,
        seed,
        evaluations: report.evaluations,
        seconds: report.seconds,
        best_value: best.and_then(|b| b.values.first().copied()),
        design: best.map(|b| b.design.clone()).unwrap_or_default(),
        panel,
        best_so_far: best_so_far(udir, report.evaluations)?,
    })
}

/// The panel scores of one design (see [`crate::panel`]).
fn panel(
    script: &Script,
    study: &Study,
    registry: &Registry,
    design: &Design,
    simulate: Option<&serde_json::Value>,
) -> Result<Panel, Error> {
    let c = comparison(study)?;
    let hd = script.hand_design(study, design).map_err(Error::Script)?;
    let systems: Vec<GraspSystem> = c
        .grasps
        .iter()
        .map(|g| c.hand.grasp_system(g, &hd))
        .collect::<Result<_, _>>()?;
    let mut p = Panel::score(registry, &c.grasps, &systems)?;
    if let Some(opts) = simulate {
        p.simulate(registry, &c.hand_file, &hd, opts)?;
    }
    Ok(p)
}

/// The best value after each evaluation, from the unit's trace, which must
/// hold every evaluation its report counts (an emptied or cut trace gave
/// a comparison with a curve missing and exit 0).
fn best_so_far(udir: &Path, evaluations: usize) -> Result<Vec<f64>, Error> {
    let p = udir.join("trace.jsonl");
    let records = rundir::read_trace(&p)?;
    if records.len() != evaluations {
        return Err(Error::input(
            p.display().to_string(),
            "",
            format!(
                "the trace of the {evaluations} evaluations its report.json counts, got {}: the trace was cut or emptied; remove this unit's directory and run the comparison (or its shard) again",
                records.len()
            ),
        ));
    }
    let mut best = f64::INFINITY;
    Ok(records
        .iter()
        .map(|r| {
            if let Some(x) = r.values.as_ref().and_then(|x| x.first()) {
                best = best.min(*x);
            }
            best
        })
        .collect())
}

/// Median, min and max (of finite values).
fn spread(x: &[f64]) -> Option<(f64, f64, f64)> {
    let mut v: Vec<f64> = x.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    Some((med, v[0], v[n - 1]))
}

fn of_label<'a>(results: &'a [UnitResult], label: &'a str) -> impl Iterator<Item = &'a UnitResult> {
    results.iter().filter(move |r| r.label == label)
}

/// Every panel score's key, sorted.
fn panel_keys(results: &[UnitResult]) -> Vec<String> {
    let set: std::collections::BTreeSet<String> = results
        .iter()
        .flat_map(|r| r.panel.columns().into_keys())
        .collect();
    set.into_iter().collect()
}

/// `compare.json` (schema `handopt-compare/1`).
#[derive(Debug, Serialize, Deserialize)]
pub struct CompareDoc {
    /// `handopt-compare/1`.
    pub schema: String,
    /// What was compared.
    pub plan: Plan,
    /// Every panel key (flattened: `<metric>.<grasp>` and the summaries), sorted.
    pub panel_keys: Vec<String>,
    /// Per objective, in the plan's label order.
    pub objectives: Vec<ObjectiveDoc>,
}

/// One objective of `compare.json`.
#[derive(Debug, Serialize, Deserialize)]
pub struct ObjectiveDoc {
    /// Its label.
    pub label: String,
    /// One entry per seed.
    pub units: Vec<UnitDoc>,
    /// Median, min and max over seeds of every panel key.
    pub panel: BTreeMap<String, Spread>,
    /// Median evaluations per seed.
    pub evaluations: Option<f64>,
    /// Summed run time over seeds (s).
    pub seconds: f64,
}

/// One (objective, seed) of `compare.json`.
#[derive(Debug, Serialize, Deserialize)]
pub struct UnitDoc {
    /// Its seed.
    pub seed: u64,
    /// Evaluations made.
    pub evaluations: usize,
    /// Run time (s).
    pub seconds: f64,
    /// Its best objective value.
    pub best_value: Option<f64>,
    /// Its best design.
    pub design: BTreeMap<String, f64>,
    /// The best design's panel, flattened.
    pub panel: BTreeMap<String, f64>,
}

/// Median, min and max over seeds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

fn document(plan: &Plan, results: &[UnitResult]) -> CompareDoc {
    let keys = panel_keys(results);
    let objectives = plan
        .labels
        .iter()
        .map(|l| {
            let rs: Vec<&UnitResult> = of_label(results, l).collect();
            let columns: Vec<BTreeMap<String, f64>> =
                rs.iter().map(|r| r.panel.columns()).collect();
            let panel = keys
                .iter()
                .filter_map(|k| {
                    let x: Vec<f64> = columns.iter().filter_map(|c| c.get(k).copied()).collect();
                    spread(&x).map(|(median, min, max)| (k.clone(), Spread { median, min, max }))
                })
                .collect();
            let evals: Vec<f64> = rs.iter().map(|r| r.evaluations as f64).collect();
            ObjectiveDoc {
                label: l.clone(),
                units: rs
                    .iter()
                    .zip(columns)
                    .map(|(r, panel)| UnitDoc {
                        seed: r.seed,
                        evaluations: r.evaluations,
                        seconds: r.seconds,
                        best_value: r.best_value,
                        design: r.design.clone(),
                        panel,
                    })
                    .collect(),
                panel,
                evaluations: spread(&evals).map(|s| s.0),
                seconds: rs.iter().map(|r| r.seconds).sum(),
            }
        })
        .collect();
    CompareDoc {
        schema: COMPARE_SCHEMA.into(),
        plan: plan.clone(),
        panel_keys: keys,
        objectives,
    }
}

fn csv(results: &[UnitResult]) -> String {
    let keys = panel_keys(results);
    let mut s = format!(
        "objective,seed,evaluations,seconds,best_value,{}\n",
        keys.join(",")
    );
    for r in results {
        let columns = r.panel.columns();
        let cells: Vec<String> = keys
            .iter()
            .map(|k| columns.get(k).map_or(String::new(), |v| format!("{v:e}")))
            .collect();
        s += &format!(
            "{},{},{},{:.3},{},{}\n",
            r.label,
            r.seed,
            r.evaluations,
            r.seconds,
            r.best_value.map_or(String::new(), |v| format!("{v:e}")),
            cells.join(",")
        );
    }
    s
}

fn cell(s: Option<(f64, f64, f64)>) -> String {
    match s {
        Some((m, lo, hi)) => format!("{m:.4} [{lo:.4}–{hi:.4}]"),
        None => "—".into(),
    }
}

fn markdown(plan: &Plan, results: &[UnitResult], sim: Option<&serde_json::Value>) -> String {
    let simulated = results
        .iter()
        .any(|r| r.panel.metric(crate::panel::SIM_Q_EPS).is_some());
    let columns: Vec<Column> = Column::TABLE
        .into_iter()
        .chain(Column::SIMULATED.into_iter().filter(|_| simulated))
        .collect();
    let mut s = format!(
        "# Objective comparison\n\n{} objectives × seeds {:?} × {} evaluations, script `{}`; every best design scored on the same panel (median [min–max] over seeds).\n\n",
        plan.labels.len(),
        plan.seeds,
        plan.budget,
        plan.script
    );
    s += &format!(
        "| objective | {} | evaluations | seconds |\n",
        columns
            .iter()
            .map(|c| c.name())
            .collect::<Vec<_>>()
            .join(" | ")
    );
    s += &format!("|---|{}---|---|\n", "---|".repeat(columns.len()));
    for l in &plan.labels {
        let rs: Vec<&UnitResult> = of_label(results, l).collect();
        let cols: Vec<String> = columns
            .iter()
            .map(|&k| {
                let x: Vec<f64> = rs.iter().filter_map(|r| r.panel.get(k)).collect();
                cell(spread(&x))
            })
            .collect();
        let evals: Vec<f64> = rs.iter().map(|r| r.evaluations as f64).collect();
        s += &format!(
            "| {l} | {} | {} | {:.1} |\n",
            cols.join(" | "),
            spread(&evals).map_or(0.0, |x| x.0),
            rs.iter().map(|r| r.seconds).sum::<f64>()
        );
    }
    s += "\nCV, mean and min of PGR over the grasps (pgr_margin: N, the article's Appendix B form); Q_eps of the L1 grasp wrench space (dimensionless); unbalanced torque in N·m with the pre-loads optimised (QP). Lower CV and torque, higher PGR and Q_eps are better. Plots: convergence.svg, panel.svg.\n";
    if simulated {
        let opts = sim.map_or("{}".into(), |o| o.to_string());
        s += &format!(
            "\nWith the closing simulations (`simulate`, options {opts}: the defaults are rapier, two-phase, 10 N per tendon): each best design closed in the physics engine: mean_sim_q_eps the released grasps' force-weighted Q_eps; min_resistance and mean_resistance (N) the disturbance resistance (the largest load held along 12 directions; min over grasps of the weakest direction, mean over grasps of the mean), a grasp whose release did not rest counted as 0 (it holds nothing); failed_releases how many grasps that is.\n"
        );
    }
    s
}

fn write_plots(
    dir: &Path,
    plan: &Plan,
    study: &Study,
    results: &[UnitResult],
) -> Result<(), Error> {
    let bands: Vec<(String, plot::Band)> = plan
        .labels
        .iter()
        .map(|l| {
            let curves: Vec<&Vec<f64>> = of_label(results, l).map(|r| &r.best_so_far).collect();
            let n = curves.iter().map(|c| c.len()).max().unwrap_or(0);
            let band = (0..n)
                .filter_map(|i| {
                    let x: Vec<f64> = curves.iter().filter_map(|c| c.get(i).copied()).collect();
                    spread(&x)
                })
                .collect();
            (l.clone(), band)
        })
        .collect();
    write_atomic(&dir.join("convergence.svg"), plot::bands(&bands).as_bytes())?;
    let c = comparison(study)?;
    let groups: Vec<(String, Vec<f64>)> = plan
        .labels
        .iter()
        .map(|l| {
            let v = c
                .grasps
                .iter()
                .map(|g| {
                    let x: Vec<f64> = of_label(results, l)
                        .filter_map(|r| r.panel.on("pgr_margin", g))
                        .collect();
                    spread(&x).map_or(0.0, |s| s.0)
                })
                .collect();
            (l.clone(), v)
        })
        .collect();
    let svg = plot::grouped_bars(
        "PGR (pgr_margin) of each objective's best designs, per grasp (median over seeds)",
        &c.grasps,
        &groups,
        "PGR margin (N)",
    );
    write_atomic(&dir.join("panel.svg"), svg.as_bytes())
}
