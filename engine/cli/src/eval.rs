//! `handopt eval FILE [--grasp NAME]... [--metric ID]... [--mode M] [--set K=V]...
//! [--design FILE] [--json]`.

use clap::Args;
use handopt_core::{Error, MetricParams, MetricStatus, MetricValue, ParamKey, Registry};
use handopt_metrics::keys::Mode;
use serde_json::{Value, json};
use std::io::Write;
use std::path::PathBuf;

/// Metrics evaluated when no `--metric` is given.
pub const DEFAULT_METRICS: &[&str] = &[
    "pcr",
    "pgr",
    "pcr_margin",
    "pgr_margin",
    "q_eps",
    "force_closure",
    "dim_e",
    "dim_null_g",
    "min_sv_g",
    "isotropy",
    "manip_volume",
    "dist_singular",
    "uniformity",
];

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A hand file (TOML), a linearised-grasp file or a contact-set file (JSON).
    pub file: PathBuf,
    /// Grasp(s) to evaluate (default: all).
    #[arg(long)]
    pub grasp: Vec<String>,
    /// Metric id(s) (default: pcr, pgr, pcr_margin, the model diagnostics and the classic measures).
    #[arg(long)]
    pub metric: Vec<String>,
    /// PGR definition: consistent (default) or syngrasp.
    #[arg(long, value_enum)]
    pub mode: Option<crate::args::ModeArg>,
    /// Override a metric parameter, KEY=VALUE.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Design file (TOML or JSON table of parameter = value).
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Load metric plugins from these libraries (repeatable).
    #[arg(long = "plugin", value_name = "LIB")]
    pub plugins: Vec<PathBuf>,
}

pub fn run(registry: &Registry, a: &EvalArgs, out: &mut dyn Write) -> Result<(), Error> {
    let hand = registry.load_hand(&a.file)?;
    let arg = crate::args::DesignArg::load(a.design.as_deref())?;
    let design = &arg.design;
    let metric_ids: Vec<String> = if a.metric.is_empty() {
        DEFAULT_METRICS.iter().map(|s| s.to_string()).collect()
    } else {
        a.metric.clone()
    };
    let metrics = metric_ids
        .iter()
        .map(|id| registry.metric(id))
        .collect::<Result<Vec<_>, _>>()?;
    let mut sets: Vec<(String, String)> = Vec::new();
    if let Some(m) = a.mode {
        sets.push(("mode".into(), Mode::from(m).name().into()));
    }
    for s in &a.set {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| Error::input("--set", s, "KEY=VALUE"))?;
        sets.push((k.trim().to_string(), v.trim().to_string()));
    }
    let known: Vec<&dyn ParamKey> = metrics
        .iter()
        .flat_map(|m| m.metric.keys().iter().copied())
        .collect();
    // Check every --set value once, before any grasp is built.
    let mut checked = MetricParams::default();
    for (k, v) in &sets {
        checked.set(k, v, &known).map_err(|e| match e {
            Error::Input(_) if !known.iter().any(|x| x.name() == k) => Error::input(
                "--set",
                k,
                format!(
                    "a parameter read by one of the requested metrics ({}); none of them reads {k:?}",
                    metric_ids.join(", ")
                ),
            ),
            e => e,
        })?;
    }
    let grasps = crate::args::chosen_grasps(&a.grasp, || hand.grasps());
    let mut results = Vec::new();
    for gname in &grasps {
        let grasp = hand.grasp_system(gname, design).map_err(|e| arg.blame(e))?;
        let mut params = grasp.params.clone();
        for (k, v) in &sets {
            params.set(k, v, &known)?;
        }
        for m in &metrics {
            let mv = m.evaluate(&grasp, &params).map_err(|e| match e {
                Error::Input(_) => e,
                e => Error::Failed(format!("metric {} on grasp {gname}: {e}", m.metric.id())),
            })?;
            results.push(EvalRow {
                grasp: gname.clone(),
                metric: m.metric.id().to_string(),
                value: mv,
            });
        }
    }
    if a.json {
        let rows: Vec<Value> = results.iter().map(EvalRow::json).collect();
        let doc = json!({ "results": rows });
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
    } else {
        let _ = writeln!(out, "{}  ({})", hand.name(), a.file.display());
        let _ = writeln!(
            out,
            "{:<14} {:<14} {:>14}  status",
            "grasp", "metric", "value"
        );
        for r in &results {
            let _ = writeln!(
                out,
                "{:<14} {:<14} {:>14.6e}  {}",
                r.grasp, r.metric, r.value.value, r.value.status
            );
        }
        // Why a value is missing, below the table (e.g. a refused search).
        for r in &results {
            if r.value.status != MetricStatus::Ok {
                if let Some(why) = r.value.reason() {
                    let _ = writeln!(out, "  {} {}: {why}", r.grasp, r.metric);
                }
            }
        }
    }
    Ok(())
}

/// One (grasp, metric) answer of `handopt eval`.
struct EvalRow {
    grasp: String,
    metric: String,
    value: MetricValue,
}

impl EvalRow {
    /// The row of `--json`: the status among the details, as documented.
    fn json(&self) -> Value {
        let mut details = self.value.details.clone();
        details.insert(
            "status".into(),
            Value::String(self.value.status.to_string()),
        );
        json!({"grasp": self.grasp, "metric": self.metric, "value": self.value.value, "details": Value::Object(details)})
    }
}
