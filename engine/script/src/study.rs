//! Study scripts: the modules a `.rhai` study sees and the bridge that runs
//! its objective (docs/design.md §6–7; docs/studies.md, "Writing a study").
//!
//! A script builds a design space and hands `study(#{...})` its objective
//! function's name, the optimiser and anything the objective needs
//! (`context`). The host compiles the script once, runs its top level once
//! to collect the study, then calls the objective `fn objective(d, ctx)` per
//! design with `d` the design as a map of variable → number. The objective
//! returns a number, an array of numbers (several objectives), or a map
//! `#{ value: …, report: #{…} }` whose report is kept with the evaluation.
//!
//! Modules (one `rhai::Module` per topic, registered globally, so every
//! function is called unqualified; declared for editors in
//! `scripts/handopt.d.rhai`, listed by `handopt script-functions`), one
//! file per topic in `study/`:
//! - `hands.rs`: `load_hand(path)`, `load_design(path)`, `h.name`, `h.grasps()`;
//! - `metrics.rs`: `metric(h, grasp, id, design[, params])` through the one
//!   registry, the design tools (`preload`) and hand tools (`simulate`);
//! - `statistics.rs`: `mean`, `std` (population), `cv` (std/mean), `min_of`,
//!   `max_of`, `sum_of`, `weighted_sum(xs, ws)`, `normalise(x, lo, hi)`,
//!   `spearman(xs, ys)`, `spearman_ci(xs, ys, resamples, seed)`;
//! - `space.rs`: `design_space()`, `s.integer(name, lo, hi, step)`,
//!   `s.float(name, lo, hi)`, `s.float(name, lo, hi, step)`,
//!   `s.choice(name, values)`;
//! - `optimisers.rs`: one constructor per registered optimiser
//!   (`simulated_annealing(#{…})`, `grid`, `nsga2`, `sweep`, `random_sample`, …)
//!   and `optimiser(name, #{…})`;
//! - `declare.rs`: `study(#{…})` and `compare(#{…})`;
//! - `topic.rs`: `Topic`, the module builder the others use.
//!
//! This file: the shared value conversions, the loaded `Script` and its calls.
//!
//! Files: `load_hand` reads only below the script's directory or the
//! project root (the nearest ancestor with `.git` or a workspace `Cargo.toml`).

mod declare;
mod hands;
mod metrics;
mod optimisers;
mod space;
mod statistics;
mod topic;

use topic::Topic;

use crate::{engine, render};
use handopt_core::{Design, DesignSpace, HandModel, Registry, Variable};
use rhai::{
    AST, Array, CallFnOptions, Dynamic, Engine, EvalAltResult, Map, Module, Position, Scope,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A hand loaded by a script.
#[derive(Clone)]
pub struct HandRef {
    model: Arc<dyn HandModel>,
    path: String,
    /// The file, canonical (hand tools read it).
    file: PathBuf,
}

/// A design space under construction.
#[derive(Clone, Debug, Default)]
pub struct SpaceRef(pub DesignSpace);

/// An optimiser choice: registry name and configuration.
#[derive(Clone, Debug)]
pub struct OptimiserSpec {
    /// registered name
    pub name: String,
    /// configuration
    pub config: Value,
}

/// What a script's top level declared.
#[derive(Clone)]
pub struct Study {
    /// The design space.
    pub space: DesignSpace,
    /// The objective function's name.
    pub objective: String,
    /// The optimiser.
    pub optimiser: OptimiserSpec,
    /// Distinct evaluations allowed.
    pub budget: usize,
    /// Names of the objective values (for reports and plots).
    pub objectives: Vec<String>,
    /// Passed to the objective as its second argument.
    pub context: Dynamic,
    /// Hand files the script loaded (for the manifest).
    pub inputs: Vec<String>,
    /// A function called once with the best design after the run, whose
    /// map goes into the report (`finish`): the next step of a pipeline.
    pub finish: Option<String>,
    /// Set by `compare(#{…})`: the objectives compared, label → function.
    pub compare: Option<Comparison>,
    /// Further optimisations of the same script (`stages: #{ label: #{
    /// objective, objectives, budget } }`), each run after the study as an
    /// ordinary run in `stages/<label>`; `finish` sees their best designs as
    /// `context.stages.<label>`.
    pub stages: Vec<Stage>,
}

/// One extra optimisation of a study (a pipeline step with its own objective).
#[derive(Clone, Debug)]
pub struct Stage {
    /// Its name (the run directory `stages/<label>`).
    pub label: String,
    /// The objective function.
    pub objective: String,
    /// Names of its values.
    pub objectives: Vec<String>,
    /// Its budget (default: the study's).
    pub budget: Option<usize>,
}

/// What `compare(#{…})` adds to a study: several objectives over one
/// design space, cross-scored on one hand.
#[derive(Clone)]
pub struct Comparison {
    /// (label, function name), in label order.
    pub objectives: Vec<(String, String)>,
    /// The hand the best designs are cross-scored on.
    pub hand: Arc<dyn HandModel>,
    /// Its file (canonical; hand tools such as `simulate` read it).
    pub hand_file: PathBuf,
    /// Its grasps to score (default all).
    pub grasps: Vec<String>,
    /// `fn(design, context)` giving the hand file's parameters of a design
    /// (default: the design itself).
    pub hand_design: Option<String>,
}

impl Study {
    /// The ordinary study of one compared objective or one stage: its own
    /// objective, no stages and no `finish` of its own.
    pub fn unit(&self, label: &str) -> Result<Study, String> {
        let mut s = self.clone();
        s.stages = Vec::new();
        s.finish = None;
        if let Some(st) = self.stages.iter().find(|st| st.label == label) {
            s.objective = st.objective.clone();
            s.objectives = st.objectives.clone();
            s.budget = st.budget.unwrap_or(self.budget);
            return Ok(s);
        }
        let c = self.compare.as_ref().ok_or_else(|| {
            let labels: Vec<&str> = self.stages.iter().map(|st| st.label.as_str()).collect();
            if labels.is_empty() {
                "a comparison objective or a stage; this study has neither".to_string()
            } else {
                format!("no stage \"{label}\"; the study has {}", labels.join(", "))
            }
        })?;
        let (_, f) = c
            .objectives
            .iter()
            .find(|(l, _)| l == label)
            .ok_or_else(|| {
                let labels: Vec<&str> = c.objectives.iter().map(|o| o.0.as_str()).collect();
                format!(
                    "no objective \"{label}\"; the comparison has {}",
                    labels.join(", ")
                )
            })?;
        s.objective = f.clone();
        s.objectives = vec![label.to_string()];
        Ok(s)
    }
}

/// A compiled study script.
pub struct Script {
    engine: Engine,
    ast: AST,
    path: String,
    source: String,
    /// The top level's constants, visible to functions as `global::NAME`.
    constants: Scope<'static>,
}

/// Why an objective evaluation failed.
#[derive(Clone, Debug)]
pub struct ScoreError {
    /// A bug in the script (unknown function, wrong type, operation limit):
    /// every evaluation would fail the same way, so the run stops.
    pub fatal: bool,
    /// The rendered message (`path:LINE:COL: …`).
    pub message: String,
}

fn is_fatal(e: &EvalAltResult) -> bool {
    use EvalAltResult as E;
    match e {
        E::ErrorInFunctionCall(_, _, inner, _) => is_fatal(inner),
        E::ErrorRuntime(..) => false,
        _ => true,
    }
}

/// An error that is a bug in the script whatever the design (an unknown
/// metric or grasp): it stops the run with its position, exit status 2.
fn script_bug(msg: String) -> Box<EvalAltResult> {
    // ErrorSystem prints "{first}: {second}" unless the first is empty.
    Box::new(EvalAltResult::ErrorSystem(String::new(), msg.into()))
}

/// One objective evaluation.
#[derive(Clone, Debug)]
pub struct Scored {
    /// The objective values.
    pub values: Vec<f64>,
    /// The script's report for this design (JSON), if any.
    pub report: Option<Value>,
}

type Rhai<T> = Result<T, Box<EvalAltResult>>;

fn err<T>(msg: impl Into<String>) -> Rhai<T> {
    Err(msg.into().into())
}

fn number(d: &Dynamic) -> Option<f64> {
    d.as_float()
        .ok()
        .or_else(|| d.as_int().ok().map(|i| i as f64))
}

fn numbers(xs: &Array, what: &str) -> Rhai<Vec<f64>> {
    xs.iter()
        .map(|x| {
            number(x).ok_or_else(|| {
                format!("{what}: expected numbers, found a {}", x.type_name()).into()
            })
        })
        .collect()
}

/// A Rhai value as JSON (maps, arrays, numbers, strings, booleans, unit).
pub fn to_json(d: &Dynamic) -> Value {
    if let Ok(i) = d.as_int() {
        return Value::from(i);
    }
    if let Some(x) = number(d) {
        return serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
    }
    if let Ok(b) = d.as_bool() {
        return Value::Bool(b);
    }
    if d.is_unit() {
        return Value::Null;
    }
    if let Some(a) = d.read_lock::<Array>() {
        return Value::Array(a.iter().map(to_json).collect());
    }
    if let Some(m) = d.read_lock::<Map>() {
        return Value::Object(m.iter().map(|(k, v)| (k.to_string(), to_json(v))).collect());
    }
    if let Ok(s) = d.clone().into_immutable_string() {
        return Value::String(s.to_string());
    }
    Value::String(d.to_string())
}

/// JSON as a Rhai value (objects become maps, numbers floats or integers).
pub fn from_json(v: &Value) -> Dynamic {
    match v {
        Value::Null => Dynamic::UNIT,
        Value::Bool(b) => Dynamic::from_bool(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) if n.is_i64() => Dynamic::from_int(i),
            _ => Dynamic::from_float(n.as_f64().unwrap_or(0.0)),
        },
        Value::String(s) => Dynamic::from(s.clone()),
        Value::Array(a) => Dynamic::from_array(a.iter().map(from_json).collect()),
        Value::Object(o) => {
            let m: Map = o.iter().map(|(k, v)| (k.into(), from_json(v))).collect();
            Dynamic::from_map(m)
        }
    }
}

fn design_of(map: &Map) -> Rhai<Design> {
    let mut d = Design::new();
    for (k, v) in map {
        let x = number(v).ok_or_else(|| {
            format!(
                "design key '{k}': expected a number, found a {}",
                v.type_name()
            )
        })?;
        d = d.with(k.to_string(), x);
    }
    Ok(d)
}

/// The project root: the nearest ancestor holding `.git` or a workspace
/// `Cargo.toml`; the script's directory when there is none.
fn project_root(dir: &Path) -> PathBuf {
    let mut d = Some(dir);
    while let Some(p) = d {
        let workspace =
            std::fs::read_to_string(p.join("Cargo.toml")).is_ok_and(|t| t.contains("[workspace]"));
        if workspace || p.join(".git").exists() {
            return p.to_path_buf();
        }
        d = p.parent();
    }
    dir.to_path_buf()
}

impl Script {
    /// Compile a script and run its top level; the study it declared.
    pub fn load(path: &Path, registry: Arc<Registry>) -> Result<(Script, Study), String> {
        let shown = path.display().to_string();
        let source = std::fs::read_to_string(path).map_err(|e| format!("{shown}: {e}"))?;
        let dir = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .unwrap_or(Path::new("."))
            .canonicalize()
            .map_err(|e| format!("{shown}: {e}"))?;
        let mut roots = vec![dir.clone(), project_root(&dir)];
        // One root when the script's folder is the project's (named once).
        roots.dedup();
        let sink: Arc<Mutex<Option<Study>>> = Arc::new(Mutex::new(None));
        let inputs: Arc<Mutex<Vec<String>>> = Arc::new(Mutex::new(Vec::new()));
        let mut e = engine();
        register(&mut e, registry, dir, roots, sink.clone(), inputs.clone());
        let ast = crate::compile(&e, &shown, &source)?;
        let mut script = Script {
            engine: e,
            ast,
            path: shown.clone(),
            source,
            constants: Scope::new(),
        };
        let mut scope = Scope::new();
        script
            .engine
            .run_ast_with_scope(&mut scope, &script.ast)
            .map_err(|x| script.explain(&x))?;
        for (name, is_const, value) in scope.iter_raw() {
            if is_const {
                script
                    .constants
                    .push_constant_dynamic(name.to_string(), value.clone());
            }
        }
        let mut study = sink
            .lock()
            .expect("study lock")
            .take()
            .ok_or_else(|| format!("{shown}: the script never called study(#{{ space: …, objective: \"…\", optimiser: … }})"))?;
        study.inputs = inputs.lock().expect("inputs lock").clone();
        let has_fn = |name: &str| {
            script
                .ast
                .iter_functions()
                .any(|f| f.name == name && f.params.len() == 2)
        };
        let mut wanted = vec![("study objective".to_string(), study.objective.clone())];
        for st in &study.stages {
            wanted.push((format!("stage {}", st.label), st.objective.clone()));
        }
        if let Some(c) = &study.compare {
            wanted = c
                .objectives
                .iter()
                .map(|(l, f)| (format!("compare objective {l}"), f.clone()))
                .chain(
                    c.hand_design
                        .iter()
                        .map(|f| ("compare hand_design".into(), f.clone())),
                )
                .collect();
        }
        // The step after the run is looked up the same way, now rather
        // than after the whole run has been spent (it failed then with
        // "Function not found" and no position).
        if let Some(f) = &study.finish {
            wanted.push(("study finish".into(), f.clone()));
        }
        for (what, f) in wanted {
            if !has_fn(&f) {
                return Err(format!(
                    "{shown}: {what} \"{f}\" must name a function of two parameters, fn {f}(design, context)"
                ));
            }
        }
        Ok((script, study))
    }

    /// A runtime error as `path:LINE:COL: message` with the source line.
    pub fn explain(&self, e: &EvalAltResult) -> String {
        self.explain_in(e, None)
    }

    /// As [`Script::explain`]; errors without a position (the operation
    /// limit) point at the definition of `function` when given.
    pub fn explain_in(&self, e: &EvalAltResult, function: Option<&str>) -> String {
        // The innermost error, positioned where it happened, then the calls.
        let mut chain = Vec::new();
        let mut inner = e;
        while let EvalAltResult::ErrorInFunctionCall(name, _, next, _) = inner {
            chain.push(name.clone());
            inner = next;
        }
        let mut msg = inner.to_string();
        if let Some(i) = msg.find(" (line ") {
            msg.truncate(i);
        }
        let mut pos = innermost(e);
        if pos.is_none() {
            let name = chain.last().map(|s| s.as_str()).or(function);
            if let Some(name) = name {
                let needle = format!("fn {name}(");
                if let Some((l, c)) = self
                    .source
                    .lines()
                    .enumerate()
                    .find_map(|(i, t)| t.find(&needle).map(|c| (i, c)))
                {
                    pos = Position::new(l as u16 + 1, c as u16 + 1);
                    msg = format!("{msg} (while running function {name})");
                }
            }
        }
        let mut out = render(&self.path, &self.source, &msg, pos);
        if !chain.is_empty() {
            chain.reverse();
            out.push_str(&format!("\n  in function {}", chain.join(", called from ")));
        }
        out
    }

    /// Call script function `name` with a design map and the study's context.
    fn call_with_design(
        &self,
        name: &str,
        study: &Study,
        design: &Design,
    ) -> Result<Dynamic, Box<EvalAltResult>> {
        let mut m = Map::new();
        for (k, v) in &design.0 {
            m.insert(k.as_str().into(), Dynamic::from_float(*v));
        }
        let mut scope = self.constants.clone();
        let opts = CallFnOptions::new().eval_ast(false).rewind_scope(true);
        self.engine.call_fn_with_options(
            opts,
            &mut scope,
            &self.ast,
            name,
            (m, study.context.clone()),
        )
    }

    /// Call the study's `finish` function with the best design and the
    /// context; its result as JSON (None when the study has no `finish`).
    /// `stages` are the best designs of the study's stages, seen by `finish`
    /// as `context.stages.<label>`; `evaluations` every evaluation of the
    /// run in order, as `context.evaluations`: an array of
    /// `#{ design, values, report }` (`values` and `report` unit () where
    /// the evaluation failed or had no report).
    pub fn finish(
        &self,
        study: &Study,
        design: &Design,
        stages: &[(String, Design)],
        evaluations: &[Evaluated],
    ) -> Result<Option<Value>, String> {
        let Some(name) = &study.finish else {
            return Ok(None);
        };
        let mut with = study.clone();
        let mut ctx = study
            .context
            .read_lock::<Map>()
            .map(|m| m.clone())
            .unwrap_or_default();
        if !stages.is_empty() {
            let bests: Map = stages
                .iter()
                .map(|(label, d)| (label.as_str().into(), Dynamic::from_map(design_map(d))))
                .collect();
            ctx.insert("stages".into(), Dynamic::from_map(bests));
        }
        let all: rhai::Array = evaluations
            .iter()
            .map(|e| {
                let mut m = Map::new();
                m.insert("design".into(), Dynamic::from_map(design_map(&e.design)));
                m.insert(
                    "values".into(),
                    e.values.as_ref().map_or(Dynamic::UNIT, |v| {
                        Dynamic::from_array(v.iter().map(|x| Dynamic::from_float(*x)).collect())
                    }),
                );
                m.insert(
                    "report".into(),
                    e.report.as_ref().map_or(Dynamic::UNIT, from_json),
                );
                Dynamic::from_map(m)
            })
            .collect();
        ctx.insert("evaluations".into(), Dynamic::from_array(all));
        with.context = Dynamic::from_map(ctx);
        let out = self
            .call_with_design(name, &with, design)
            .map_err(|e| self.explain_in(&e, Some(name)))?;
        Ok(Some(to_json(&out)))
    }

    /// The hand file's parameters of a design: the comparison's
    /// `hand_design` function applied to it, or the design itself.
    pub fn hand_design(&self, study: &Study, design: &Design) -> Result<Design, String> {
        let Some(f) = study.compare.as_ref().and_then(|c| c.hand_design.as_ref()) else {
            return Ok(design.clone());
        };
        let out = self
            .call_with_design(f, study, design)
            .map_err(|e| self.explain_in(&e, Some(f)))?;
        let map = out
            .read_lock::<Map>()
            .ok_or_else(|| format!("{}: {f} must return a map of parameters", self.path))?
            .clone();
        design_of(&map).map_err(|e| format!("{}: {f}: {e}", self.path))
    }

    /// Evaluate the objective for one design.
    pub fn score(&self, study: &Study, design: &Design) -> Result<Scored, ScoreError> {
        let bug = |message: String| ScoreError {
            fatal: true,
            message,
        };
        let out = self
            .call_with_design(&study.objective, study, design)
            .map_err(|e| ScoreError {
                fatal: is_fatal(&e),
                message: self.explain_in(&e, Some(&study.objective)),
            })?;
        let (value, report) = if let Some(map) = out.read_lock::<Map>() {
            let v = map.get("value").cloned().ok_or_else(|| {
                bug(format!(
                    "{}: the objective returned a map without `value`",
                    self.path
                ))
            })?;
            (v, map.get("report").map(to_json))
        } else {
            (out.clone(), None)
        };
        let values = if let Some(x) = number(&value) {
            vec![x]
        } else if let Some(a) = value.read_lock::<Array>() {
            numbers(&a, "objective").map_err(|e| bug(format!("{}: {e}", self.path)))?
        } else {
            return Err(bug(format!(
                "{}: the objective must return a number, an array of numbers or #{{ value, report }}, not a {}",
                self.path,
                value.type_name()
            )));
        };
        if values.len() != study.objectives.len() {
            return Err(bug(format!(
                "{}: the objective returned {} values but the study declares {} objective(s) ({}); set `objectives: [...]` in study(#{{…}}) to name each value",
                self.path,
                values.len(),
                study.objectives.len(),
                study.objectives.join(", ")
            )));
        }
        if let Some(bad) = values.iter().find(|x| !x.is_finite()) {
            return Err(ScoreError {
                fatal: false,
                message: format!("{}: the objective returned {bad}", self.path),
            });
        }
        Ok(Scored { values, report })
    }
}

/// The signatures of every function handopt adds to study scripts (for
/// checking `scripts/handopt.d.rhai`).
pub fn signatures(registry: Arc<Registry>) -> Vec<String> {
    let mut e = engine();
    register(
        &mut e,
        registry,
        PathBuf::from("."),
        vec![PathBuf::from(".")],
        Arc::new(Mutex::new(None)),
        Arc::new(Mutex::new(Vec::new())),
    );
    e.gen_fn_signatures(false)
}

fn innermost(e: &EvalAltResult) -> Position {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, _, inner, pos) => {
            let p = innermost(inner);
            if p.is_none() { *pos } else { p }
        }
        _ => e.position(),
    }
}

/// The script language's function table: one `rhai::Module` per topic
/// (`study/*.rs`), registered globally so scripts call them unqualified.
fn register(
    e: &mut Engine,
    registry: Arc<Registry>,
    dir: PathBuf,
    roots: Vec<PathBuf>,
    sink: Arc<Mutex<Option<Study>>>,
    inputs: Arc<Mutex<Vec<String>>>,
) {
    let topics = [
        hands::module(registry.clone(), dir, roots, inputs),
        metrics::module(registry.clone()),
        statistics::module(),
        space::module(),
        optimisers::module(&registry),
        declare::module(sink),
    ];
    for m in topics {
        e.register_global_module(m.into());
    }
}

/// One evaluation of a run, as `finish` sees it.
#[derive(Clone, Debug)]
pub struct Evaluated {
    /// The design.
    pub design: Design,
    /// Its objective values (None: it failed).
    pub values: Option<Vec<f64>>,
    /// The objective's report, if it gave one.
    pub report: Option<Value>,
}

fn design_map(d: &Design) -> Map {
    d.0.iter()
        .map(|(k, v)| (k.as_str().into(), Dynamic::from_float(*v)))
        .collect()
}

/// The most evaluations a study, stage or `--budget` may ask for: the
/// article runs 2000; a million designs is a trace of about 200 MB (a stage
/// budget of 10¹² wrote 216 MB in two minutes before it was stopped).
pub const MAX_BUDGET: i64 = 1_000_000;

/// The keys `study` and `compare` share (each adds its own).
const STUDY_KEYS: &[&str] = &[
    "space",
    "objectives",
    "optimiser",
    "budget",
    "context",
    "finish",
    "stages",
];

/// Every key of a map a script hands to handopt is one it reads: a typo
/// (`budgte`, `finsh`) is an error naming the key and the keys known,
/// never silently the default.
fn known_keys(m: &Map, what: &str, known: &[&str]) -> Rhai<()> {
    for k in m.keys() {
        if !known.contains(&k.as_str()) {
            return err(format!(
                "{what}: unknown key `{k}`; the keys are {}",
                known.join(", ")
            ));
        }
    }
    Ok(())
}

/// A budget within 1 ..= [`MAX_BUDGET`].
fn budget_in_range(what: &str, b: i64) -> Rhai<usize> {
    if !(1..=MAX_BUDGET).contains(&b) {
        return err(format!(
            "{what} must be an integer from 1 to {MAX_BUDGET}, got {b}"
        ));
    }
    Ok(b as usize)
}

/// Store the script's one study.
fn declare(sink: &Mutex<Option<Study>>, study: Study) -> Rhai<()> {
    let mut s = sink.lock().expect("study sink");
    if s.is_some() {
        return err(
            "study: called twice; a script declares one study or comparison (chain steps with `finish`)",
        );
    }
    *s = Some(study);
    Ok(())
}

/// The keys `study` and `compare` share: space, optimiser, budget, context, finish.
fn study_of(
    m: &Map,
    what: &str,
    objective: String,
    objectives: Vec<String>,
    compare: Option<Comparison>,
) -> Rhai<Study> {
    let get = |k: &str| m.get(k).cloned();
    let space = get("space")
        .and_then(|d| d.try_cast::<SpaceRef>())
        .ok_or(format!("{what}: `space` must be a design_space()"))?;
    if space.0.variables().is_empty() {
        return err(format!("{what}: the design space has no variables"));
    }
    let mut optimiser = get("optimiser")
        .and_then(|d| d.try_cast::<OptimiserSpec>())
        .ok_or(format!(
            "{what}: `optimiser` must be e.g. simulated_annealing(#{{ budget: 200 }})"
        ))?;
    let budget = match get("budget") {
        Some(b) => b
            .as_int()
            .map_err(|_| format!("{what}: `budget` must be an integer"))?,
        None => optimiser
            .config
            .get("budget")
            .and_then(|b| b.as_f64())
            .map(|b| b as i64)
            .unwrap_or(200),
    };
    let budget = budget_in_range(&format!("{what}: `budget`"), budget)?;
    if let Value::Object(o) = &mut optimiser.config {
        o.remove("budget");
    }
    let finish = match get("finish") {
        None => None,
        Some(f) => Some(
            f.into_immutable_string()
                .map_err(|_| {
                    format!("{what}: `finish` must be the name of a function, e.g. \"finish\"")
                })?
                .to_string(),
        ),
    };
    let stages = match get("stages") {
        None => Vec::new(),
        Some(m) => stages_of(what, &m)?,
    };
    Ok(Study {
        space: space.0,
        objective,
        optimiser,
        budget,
        objectives,
        context: get("context").unwrap_or(Dynamic::UNIT),
        inputs: Vec::new(),
        finish,
        compare,
        stages,
    })
}

/// `stages: #{ label: #{ objective: "fn", objectives: [..], budget: N } }`.
fn stages_of(what: &str, m: &Dynamic) -> Rhai<Vec<Stage>> {
    let map = m
        .read_lock::<Map>()
        .ok_or(format!(
            "{what}: `stages` must be a map of label: #{{ objective: \"fn\", … }}"
        ))?
        .clone();
    let mut out = Vec::new();
    for (label, st) in &map {
        let bad = |k: &str| format!("{what}: stages.{label}.{k}");
        if label.is_empty() || !label.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return err(format!(
                "{what}: stage label {label:?} must be letters, digits and _ (it names a run directory)"
            ));
        }
        let st = st
            .read_lock::<Map>()
            .ok_or_else(|| bad("") + " must be a map")?
            .clone();
        known_keys(
            &st,
            bad("").trim_end_matches('.'),
            &["objective", "objectives", "budget"],
        )?;
        let objective = st
            .get("objective")
            .and_then(|o| o.clone().into_immutable_string().ok())
            .ok_or_else(|| bad("objective") + " must name a function")?
            .to_string();
        let objectives = match st.get("objectives") {
            Some(a) => a
                .read_lock::<Array>()
                .ok_or_else(|| bad("objectives") + " must be an array of names")?
                .iter()
                .map(|x| x.to_string())
                .collect(),
            None => vec![label.to_string()],
        };
        let budget = match st.get("budget") {
            None => None,
            Some(b) => match b.as_int() {
                Ok(n) => Some(budget_in_range(&bad("budget"), n)?),
                _ => return err(bad("budget") + " must be an integer ≥ 1"),
            },
        };
        out.push(Stage {
            label: label.to_string(),
            objective,
            objectives,
            budget,
        });
    }
    Ok(out)
}

/// `compare`'s own keys: objectives (label → function), hand, grasps, hand_design.
fn comparison_of(m: &Map) -> Rhai<Comparison> {
    let objectives: Vec<(String, String)> = m
        .get("objectives")
        .and_then(|d| d.read_lock::<Map>().map(|x| x.clone()))
        .ok_or("compare: `objectives` must be a map of label: \"function\"")?
        .iter()
        .map(|(l, f)| {
            f.clone()
                .into_immutable_string()
                .map(|f| (l.to_string(), f.to_string()))
                .map_err(|_| format!("compare: objective {l} must name a function, e.g. \"f\""))
        })
        .collect::<Result<_, _>>()?;
    if objectives.is_empty() {
        return err("compare: `objectives` names no objective");
    }
    for (l, _) in &objectives {
        if l.is_empty() || !l.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return err(format!(
                "compare: objective label {l:?} must be letters, digits and _ (it names run directories)"
            ));
        }
    }
    let hand = m
        .get("hand")
        .and_then(|h| h.clone().try_cast::<HandRef>())
        .ok_or(
            "compare: `hand` must be a load_hand(...) (the best designs are cross-scored on it)",
        )?;
    let grasps = match m.get("grasps") {
        Some(g) => g
            .read_lock::<Array>()
            .ok_or("compare: `grasps` must be an array of grasp names")?
            .iter()
            .map(|x| x.to_string())
            .collect(),
        None => hand.model.grasps(),
    };
    for g in &grasps {
        if !hand.model.grasps().contains(g) {
            return err(format!(
                "compare: unknown grasp \"{g}\"; the hand has {}",
                hand.model.grasps().join(", ")
            ));
        }
    }
    let hand_design = match m.get("hand_design") {
        None => None,
        Some(f) => Some(
            f.clone()
                .into_immutable_string()
                .map_err(|_| "compare: `hand_design` must name a function fn(design, context)")?
                .to_string(),
        ),
    };
    Ok(Comparison {
        objectives,
        hand: hand.model.clone(),
        hand_file: hand.file.clone(),
        grasps,
        hand_design,
    })
}

fn push(s: &mut SpaceRef, v: Variable) -> Rhai<()> {
    s.0.push(v).or_else(err)
}
