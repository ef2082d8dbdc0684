//! The module's functions: `evaluate`, `metrics`, `load_plugin`,
//! `preload`, `simulate`, `run`; each goes through the library call the
//! command line makes, with its checks.

use crate::convert::{self, to_py};
use crate::guard::{bad, blocking, guarded, py_err};
use crate::hand::{Grasp, Hand, blame};
use crate::registry;
use handopt_core::{Budget, Error, GraspSystem, MetricParams, ParamKey};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// One metric's answer, as a row of `handopt eval --json`.
#[pyclass(module = "handopt", frozen, get_all)]
pub struct MetricResult {
    /// The grasp evaluated.
    grasp: String,
    /// The metric's id.
    metric: String,
    /// The value (what `status` says it is: `ok`, or why not).
    value: f64,
    /// `ok`, `refused`, `singular`, … as `eval --json` reports it.
    status: String,
    /// The metric's details, `status` among them (a dict).
    details: Py<PyAny>,
}

#[pymethods]
impl MetricResult {
    fn __repr__(&self) -> String {
        format!(
            "<handopt.MetricResult {} on {}: {} ({})>",
            self.metric, self.grasp, self.value, self.status
        )
    }
}

/// The grasp a call is about: a `Grasp` as given, or a hand's named grasp
/// (its only one when `grasp` is None) with the design applied.
fn grasp_of(
    call: &str,
    on: &Bound<'_, PyAny>,
    grasp: Option<&str>,
    design: Option<&Bound<'_, PyAny>>,
) -> PyResult<Arc<GraspSystem>> {
    if let Ok(g) = on.cast::<Grasp>() {
        if design.is_some_and(|d| !d.is_none()) {
            return Err(bad(
                call,
                "design",
                "no design with a Grasp (it has no parameters): give a Hand",
            ));
        }
        let gs = g.get().gs.clone();
        if let Some(name) = grasp.filter(|n| *n != gs.name) {
            return Err(bad(
                call,
                "grasp",
                format!("{:?}, the Grasp's own name, or None; got {name:?}", gs.name),
            ));
        }
        return Ok(gs);
    }
    let hand = on
        .cast::<Hand>()
        .map_err(|_| bad(call, "hand_or_grasp", "a handopt.Hand or handopt.Grasp"))?;
    let hand = hand.get();
    let all = hand.model.grasps();
    let name = match (grasp, all.as_slice()) {
        (Some(g), _) => g.to_string(),
        (None, [only]) => only.clone(),
        (None, _) => {
            return Err(bad(
                call,
                "grasp",
                format!("one of the hand's grasps ({})", all.join(", ")),
            ));
        }
    };
    let (d, from) = convert::design(call, design)?;
    guarded(call, || {
        hand.model
            .grasp_system(&name, &d)
            .map(Arc::new)
            .map_err(|e| blame(&d, from.as_deref(), e))
    })
}

/// A keyword parameter as the text `--set KEY=VALUE` would carry.
fn set_text(call: &str, key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            "true"
        } else {
            "false"
        }
        .into());
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(s);
    }
    if v.is_instance_of::<PyFloat>() || v.hasattr("__float__")? {
        // Rust's shortest round-trip form: parsed back, the same f64.
        return Ok(format!("{}", v.extract::<f64>()?));
    }
    Err(bad(
        call,
        key,
        format!("a number, string or bool, got {}", v.get_type().name()?),
    ))
}

/// The grasp's parameters with the keywords set, each checked against the
/// keys the metric reads (as `eval --set` checks them).
fn params_of(
    call: &str,
    gs: &GraspSystem,
    keys: &[&dyn ParamKey],
    kw: Option<&Bound<'_, PyDict>>,
) -> PyResult<MetricParams> {
    let mut p = gs.params.clone();
    for (k, v) in kw.into_iter().flat_map(|d| d.iter()) {
        let k: String = k.extract()?;
        if !keys.iter().any(|x| x.name() == k) {
            let mut names: Vec<&str> = keys.iter().map(|x| x.name()).collect();
            names.sort_unstable();
            names.dedup();
            return Err(bad(
                call,
                &k,
                format!(
                    "a parameter the metric reads ({}); it does not read {k:?}",
                    names.join(", ")
                ),
            ));
        }
        let text = set_text(call, &k, &v)?;
        p.set(&k, &text, keys).map_err(py_err)?;
    }
    Ok(p)
}

/// Evaluate a metric on a grasp: `evaluate(hand_or_grasp, metric,
/// grasp=None, design=None, **params)`; the params are the metric's `--set`
/// keys. The same value as `handopt eval --json` to the bit. The GIL is
/// released while it runs.
#[pyfunction]
#[pyo3(signature = (hand_or_grasp, metric, grasp=None, design=None, **params))]
fn evaluate(
    py: Python<'_>,
    hand_or_grasp: &Bound<'_, PyAny>,
    metric: &str,
    grasp: Option<&str>,
    design: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<MetricResult> {
    let call = "evaluate";
    let entry = {
        let reg = registry().read().unwrap_or_else(|e| e.into_inner());
        reg.metric(metric).map_err(py_err)?.clone()
    };
    let gs = grasp_of(call, hand_or_grasp, grasp, design)?;
    let p = params_of(call, &gs, entry.metric.keys(), params)?;
    let id = entry.metric.id().to_string();
    let mv = py.detach(|| {
        guarded(call, || {
            entry.evaluate(&gs, &p).map_err(|e| match e {
                Error::Input(_) => e,
                e => Error::Failed(format!("metric {id} on grasp {}: {e}", gs.name)),
            })
        })
    })?;
    let mut details = mv.details.clone();
    details.insert(
        "status".into(),
        serde_json::Value::String(mv.status.to_string()),
    );
    Ok(MetricResult {
        grasp: gs.name.clone(),
        metric: id,
        value: mv.value,
        status: mv.status.to_string(),
        details: to_py(py, &serde_json::Value::Object(details))?,
    })
}

/// The registered metrics' ids (built-in, then loaded plugins'), as
/// `handopt metrics` lists them.
#[pyfunction]
fn metrics() -> Vec<String> {
    let reg = registry().read().unwrap_or_else(|e| e.into_inner());
    reg.metrics().map(|(id, _)| id.clone()).collect()
}

/// Load a metric plugin library (Rust or C, `plugins check`'s checks); its
/// metrics join `metrics()` and `evaluate`. Returns their ids.
#[pyfunction]
fn load_plugin(path: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    let p = convert::path("load_plugin", "path", path)?;
    guarded("load_plugin", || {
        let mut reg = registry().write().unwrap_or_else(|e| e.into_inner());
        let before: Vec<String> = reg.metrics().map(|(id, _)| id.clone()).collect();
        handopt_study::load_plugins(&mut reg, &[p], &mut std::io::sink())?;
        Ok(reg
            .metrics()
            .map(|(id, _)| id.clone())
            .filter(|id| !before.contains(id))
            .collect())
    })
}

/// The grasps a call runs on: those named, else every grasp of the hand.
fn grasp_names(hand: &Hand, grasps: Option<Vec<String>>) -> Vec<String> {
    grasps
        .filter(|g| !g.is_empty())
        .unwrap_or_else(|| hand.model.grasps())
}

/// Step 2: the spring pre-loads that minimise the unbalanced torque over
/// the grasps (`handopt preload --json`'s report as a dict). Options:
/// `method` ("qp" or "grid"), `aggregate` ("l2", "sum", "max"), `step`
/// (rad), `grasps` (names; default all).
#[pyfunction]
#[pyo3(signature = (hand, design=None, **options))]
fn preload(
    py: Python<'_>,
    hand: &Bound<'_, Hand>,
    design: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    let call = "preload";
    let opts = convert::options(call, options)?;
    let names: Option<Vec<String>> = match opts.get("grasps") {
        None => None,
        Some(v) => Some(
            serde_json::from_value(v.clone())
                .map_err(|_| bad(call, "grasps", "a list of grasp names"))?,
        ),
    };
    let (d, from) = convert::design(call, design)?;
    let h = hand.get();
    let (model, names) = (h.model.clone(), grasp_names(h, names));
    let report = blocking(py, call, None, move || {
        let gs = names
            .iter()
            .map(|g| model.grasp_system(g, &d))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| blame(&d, from.as_deref(), e))?;
        handopt_metrics::preload::preload_tool(&gs, &opts)
    })?;
    to_py(py, &report)
}

/// Close the hand on each grasp in a physics engine (`handopt simulate
/// --json`'s results, one dict per grasp). Options are `simulate`'s by
/// their JSON names (`engine`, `resist`, `tendon_force_n`, `stroke_m`,
/// `protocol`, …), checked as the command line checks its flags.
#[pyfunction]
#[pyo3(signature = (hand, grasps=None, design=None, **options))]
fn simulate(
    py: Python<'_>,
    hand: &Bound<'_, Hand>,
    grasps: Option<Vec<String>>,
    design: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    let call = "simulate";
    let opts =
        handopt_sim::SimOptions::from_json(&convert::options(call, options)?).map_err(py_err)?;
    opts.check().map_err(py_err)?;
    let (d, from) = convert::design(call, design)?;
    let h = hand.get();
    let file = h.file(call)?;
    let names = grasp_names(h, grasps);
    let results = blocking(py, call, None, move || {
        use rayon::prelude::*;
        let r: Vec<handopt_sim::SimResult> = names
            .par_iter()
            .map(|g| {
                handopt_sim::simulate(&file, g, &d, &opts)
                    .map_err(|e| blame(&d, from.as_deref(), e))
            })
            .collect::<Result<_, _>>()?;
        serde_json::to_value(&r).map_err(|e| Error::Failed(e.to_string()))
    })?;
    to_py(py, &results)
}

/// Run a study script (`handopt run SCRIPT --seed S [--budget N] [--out
/// DIR]`) to its end; the report as a dict: its directory, how it ended,
/// the best design and its values, and `report.json`'s content. Ctrl-C
/// raises KeyboardInterrupt within 0.1 s and the run stops at its next
/// batch, resumable (`handopt run --resume DIR`).
#[pyfunction]
#[pyo3(signature = (script, seed=1, budget=None, out=None))]
fn run(
    py: Python<'_>,
    script: &Bound<'_, PyAny>,
    seed: u64,
    budget: Option<i64>,
    out: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let call = "run";
    let script = convert::path(call, "script", script)?;
    let out = out.map(|o| convert::path(call, "out", o)).transpose()?;
    let budget = budget
        .map(|b| Budget::new(b).map_err(|e| bad(call, "budget", e)))
        .transpose()?;
    let reg = registry().read().unwrap_or_else(|e| e.into_inner()).clone();
    // The run's own stop flag (Ctrl-C sets it): a run interrupted before
    // keeps its flag and stops, whatever a later run does. One byte a run.
    let stop: &'static AtomicBool = Box::leak(Box::new(AtomicBool::new(false)));
    let outcome = blocking(py, call, Some(stop), move || {
        let config = handopt_study::RunConfig {
            seed,
            budget,
            settings: handopt_study::Settings {
                interrupt: Some(stop),
                ..Default::default()
            },
            out,
            ..Default::default()
        };
        let mut log = std::io::sink();
        let run = handopt_study::StudyRun::new(&reg, &script, config, &mut log)?;
        let outcome = run.optimise(&mut Quiet)?.complete(&mut log)?;
        outcome.status()?;
        Ok(report_json(&outcome))
    })?;
    to_py(py, &outcome)
}

/// A run's outcome as the dict `run` returns.
fn report_json(o: &handopt_study::RunOutcome) -> serde_json::Value {
    let best = o.summary.best.as_ref().map(|b| {
        let design: serde_json::Map<String, serde_json::Value> = o
            .variables
            .iter()
            .zip(&b.x)
            .map(|(n, x)| (n.clone(), (*x).into()))
            .collect();
        serde_json::json!({ "design": design, "values": b.values })
    });
    serde_json::json!({
        "dir": o.dir.display().to_string(),
        "termination": o.summary.termination.name(),
        "evaluations": o.summary.evaluations,
        "best": best,
        "report": o.report,
    })
}

/// Observes nothing (a run from Python draws no progress bar).
struct Quiet;

impl handopt_optim::runner::Observer for Quiet {
    fn observe(&mut self, _: &handopt_optim::runner::Evaluation) -> Result<(), Error> {
        Ok(())
    }
}

/// Add the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(metrics, m)?)?;
    m.add_function(wrap_pyfunction!(load_plugin, m)?)?;
    m.add_function(wrap_pyfunction!(preload, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    Ok(())
}
