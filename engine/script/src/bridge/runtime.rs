//! The compiled script: loaded once (its top level run to collect the
//! study), then called per design (`score`) and once at the end (`finish`).

use super::*;

/// A compiled study script.
pub struct Script {
    engine: Engine,
    ast: AST,
    path: String,
    source: String,
    /// The top level's constants, visible to functions as `global::NAME`.
    constants: Scope<'static>,
}

pub(super) fn is_fatal(e: &EvalAltResult) -> bool {
    use EvalAltResult as E;
    match e {
        E::ErrorInFunctionCall(_, _, inner, _) => is_fatal(inner),
        E::ErrorRuntime(..) => false,
        _ => true,
    }
}

/// An error that is a bug in the script whatever the design (an unknown
/// metric or grasp): it stops the run with its position, exit status 2.
pub(super) fn script_bug(msg: String) -> Box<EvalAltResult> {
    // ErrorSystem prints "{first}: {second}" unless the first is empty.
    Box::new(EvalAltResult::ErrorSystem(String::new(), msg.into()))
}

/// The project root: the nearest ancestor holding `.git` or a workspace
/// `Cargo.toml`; the script's directory when there is none.
pub(super) fn project_root(dir: &Path) -> PathBuf {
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

pub(super) fn innermost(e: &EvalAltResult) -> Position {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, _, inner, pos) => {
            let p = innermost(inner);
            if p.is_none() { *pos } else { p }
        }
        _ => e.position(),
    }
}

/// The script language's function table: one `rhai::Module` per topic
/// (`bridge/*.rs`), registered globally so scripts call them unqualified.
pub(super) fn register(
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
