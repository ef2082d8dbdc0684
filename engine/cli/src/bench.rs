//! `handopt bench FILE [--grasp G]... [--metric ID]... [--plugin LIB]...
//! [--repeat N] [--json]`: how long each metric takes on each grasp
//! (median and fastest of N timed evaluations after one warm-up), for
//! built-in and plugin metrics alike.

use clap::Args;
use handopt_core::{Error, Registry};
use serde_json::{Value, json};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// A hand, linearised-grasp or contact-set file.
    pub file: PathBuf,
    /// Grasp(s) (default: all).
    #[arg(long)]
    pub grasp: Vec<String>,
    /// Metric id(s) (default: pcr, pgr, pgr_margin, q_eps).
    #[arg(long)]
    pub metric: Vec<String>,
    /// Load metric plugins from these libraries (repeatable).
    #[arg(long = "plugin", value_name = "LIB")]
    pub plugins: Vec<PathBuf>,
    /// PGR definition timed: consistent (default) or syngrasp.
    #[arg(long, value_enum)]
    pub mode: Option<crate::args::ModeArg>,
    /// Timed evaluations per grasp and metric.
    #[arg(long, default_value_t = 20)]
    pub repeat: usize,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn human(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.1} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

pub fn run(registry: &Registry, a: &BenchArgs, out: &mut dyn Write) -> Result<(), Error> {
    if a.repeat == 0 {
        return Err(Error::input("--repeat", "", "at least 1"));
    }
    let hand = registry.load_hand(&a.file)?;
    let grasps = crate::args::chosen_grasps(&a.grasp, || hand.grasps());
    let metrics: Vec<String> = if a.metric.is_empty() {
        ["pcr", "pgr", "pgr_margin", "q_eps"]
            .map(String::from)
            .to_vec()
    } else {
        a.metric.clone()
    };
    let mut rows = Vec::new();
    for g in &grasps {
        let gs = hand.grasp_system(g, &Default::default())?;
        for id in &metrics {
            let m = registry.metric(id)?;
            let mut params = gs.params.clone();
            if let Some(mode) = a.mode {
                // Only the metrics that have a mode take it.
                if m.metric.keys().iter().any(|k| k.name() == "mode") {
                    let mode = handopt_metrics::keys::Mode::from(mode);
                    params.set("mode", mode.name(), m.metric.keys())?;
                }
            }
            // Warm-up, through the registry's checks (also fills caches
            // such as pgr_margin's bounds); the timed calls go straight to
            // the metric.
            let first = m.evaluate(&gs, &params);
            let mut t: Vec<f64> = (0..a.repeat)
                .map(|_| {
                    let s = Instant::now();
                    let _ = m.metric.evaluate(&gs, &params);
                    s.elapsed().as_secs_f64()
                })
                .collect();
            t.sort_by(f64::total_cmp);
            let (median, fastest) = (t[t.len() / 2], t[0]);
            rows.push(BenchRow {
                grasp: g.to_string(),
                metric: id.to_string(),
                median_s: median,
                fastest_s: fastest,
                repeat: a.repeat,
                value: match &first {
                    Ok(v) => json!(v.value),
                    Err(e) => json!(e.to_string()),
                },
                provenance: m.provenance.to_string(),
            });
        }
    }
    if a.json {
        let _ = writeln!(out, "{}", json!({ "results": rows }));
        return Ok(());
    }
    let _ = writeln!(
        out,
        "{:<14} {:<18} {:>10} {:>10}  provenance",
        "grasp", "metric", "median", "fastest"
    );
    for r in &rows {
        let _ = writeln!(
            out,
            "{:<14} {:<18} {:>10} {:>10}  {}",
            r.grasp,
            r.metric,
            human(r.median_s),
            human(r.fastest_s),
            r.provenance
        );
    }
    Ok(())
}

/// One (grasp, metric) timing of `handopt bench` (a row of `--json`).
#[derive(serde::Serialize)]
struct BenchRow {
    grasp: String,
    metric: String,
    median_s: f64,
    fastest_s: f64,
    repeat: usize,
    /// The value, or the error's message.
    value: Value,
    provenance: String,
}
