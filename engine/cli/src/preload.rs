//! `handopt preload FILE [--design D] [--grasp G]... [--method qp|grid]
//! [--aggregate l2|sum|max] [--step RAD] [--json]`: the spring pre-loads
//! that minimise the unbalanced joint torque of a design (the article's
//! step 2; `handopt_metrics::unbalanced`).

use clap::Args;
use handopt_core::{Design, Error, GraspSystem, Registry};
use handopt_metrics::unbalanced;
use serde_json::Value;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PreloadArgs {
    /// A hand file with tendons, springs and grasps.
    pub file: PathBuf,
    /// Design file (TOML or JSON table of parameter = value).
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Grasp(s) (default: all).
    #[arg(long)]
    pub grasp: Vec<String>,
    /// qp: exact convex solve, then rounded to the grid and polished
    /// (default); grid: the article's exhaustive search.
    #[arg(long, default_value = "qp")]
    pub method: String,
    /// How the grasps' torques combine: l2 (the article), sum or max.
    #[arg(long, default_value = "l2")]
    pub aggregate: String,
    /// Grid step of the pre-loads (rad; the article's precision 0.01).
    #[arg(long, default_value_t = 0.01)]
    pub step: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Solve for the pre-loads; the JSON document of the command.
pub fn solve(
    grasps: &[GraspSystem],
    method: &str,
    aggregate: &str,
    step: f64,
) -> Result<Value, Error> {
    // JSON has no NaN or infinity (they would arrive as null, the default).
    if !step.is_finite() {
        return Err(Error::input(
            "--step",
            "",
            format!("a finite step in rad, got {step}"),
        ));
    }
    let opts = serde_json::json!({"method": method, "aggregate": aggregate, "step": step});
    unbalanced::preload_tool(grasps, &opts).map_err(|e| match e {
        // Name the command-line flags.
        Error::Input(mut ps) => {
            for p in &mut ps {
                if ["method", "aggregate", "step"].contains(&p.key.as_str()) {
                    p.key = format!("--{}", p.key);
                }
            }
            Error::Input(ps)
        }
        e => e,
    })
}

pub fn run(registry: &Registry, a: &PreloadArgs, out: &mut dyn Write) -> Result<(), Error> {
    let hand = registry.load_hand(&a.file)?;
    let design = match &a.design {
        Some(p) => Design::load(p)?,
        None => Design::new(),
    };
    let names = if a.grasp.is_empty() {
        hand.grasps()
    } else {
        a.grasp.clone()
    };
    let grasps = names
        .iter()
        .map(|g| hand.grasp_system(g, &design))
        .collect::<Result<Vec<_>, _>>()?;
    let doc = solve(&grasps, &a.method, &a.aggregate, a.step)?;
    if a.json {
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
        return Ok(());
    }
    let _ = writeln!(
        out,
        "{} ({}): pre-loads by {} ({} aggregate), {:.3} ms",
        hand.name(),
        a.file.display(),
        a.method,
        a.aggregate,
        doc["seconds"].as_f64().unwrap_or(0.0) * 1e3
    );
    let _ = writeln!(
        out,
        "objective {:.6e} N·m on the {} rad grid (continuous optimum {:.6e})",
        doc["objective"].as_f64().unwrap_or(0.0),
        a.step,
        doc["objective_continuous"].as_f64().unwrap_or(0.0)
    );
    if let Some(t) = doc["theta0"].as_object() {
        for (k, v) in t {
            let _ = writeln!(out, "  {k:<20} {:.2} rad", v.as_f64().unwrap_or(0.0));
        }
    }
    for g in doc["per_grasp"].as_array().into_iter().flatten() {
        let _ = writeln!(
            out,
            "  {:<12} unbalanced torque {:.4e} N·m",
            g["grasp"].as_str().unwrap_or(""),
            g["unbalanced_torque"].as_f64().unwrap_or(0.0)
        );
    }
    Ok(())
}
