//! One-at-a-time sweep: from a base design, vary each variable over its
//! grid axis (see [`crate::grid::axis`]) with the others held at the base.
//! The sensitivity study: `handopt run` plots every value of the
//! objective's report against each variable (`sensitivity.svg`).

use crate::grid::axis;
use handopt_core::{DesignSpace, Domain, Error, Optimiser, Point, Told};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Configuration.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepConfig {
    /// The base design (variable → value); missing variables sit at the
    /// middle of their range.
    pub base: BTreeMap<String, f64>,
    /// Values per free float variable (default 7).
    pub points: Option<usize>,
    /// Accepted so every optimiser takes `--seed`; unused.
    pub seed: u64,
    /// Only the designs k with k mod N = K (written `[K, N]`).
    pub shard: Option<crate::Shard>,
}

/// The base point of a sweep, in variable order.
pub fn base_point(cfg: &SweepConfig, space: &DesignSpace) -> Result<Vec<f64>, Error> {
    for k in cfg.base.keys() {
        if !space.variables().iter().any(|v| v.name() == k) {
            return Err(Error::input(
                "optimiser",
                format!("base.{k}"),
                "not a variable of the design space",
            ));
        }
    }
    Ok(space
        .variables()
        .iter()
        .map(|v| {
            let mid = match v.domain() {
                Domain::Integer { lo, hi, .. } => 0.5 * (*lo + *hi) as f64,
                Domain::Float { lo, hi, .. } => 0.5 * (lo + hi),
                Domain::Choice { values, .. } => values[values.len() / 2],
            };
            v.project(cfg.base.get(v.name()).copied().unwrap_or(mid))
        })
        .collect())
}

/// The sweep.
#[derive(Debug)]
pub struct Sweep {
    points: Vec<Vec<f64>>,
    done: bool,
    asked: Vec<Vec<f64>>,
    best: crate::Incumbent,
}

impl Sweep {
    /// Every point of the sweep.
    pub fn new(cfg: SweepConfig, space: &DesignSpace) -> Result<Self, Error> {
        let base = base_point(&cfg, space)?;
        let mut points = vec![base.clone()];
        for (i, v) in space.variables().iter().enumerate() {
            for a in axis(v, cfg.points.unwrap_or(7)) {
                let mut x = base.clone();
                x[i] = a;
                if x != base {
                    points.push(x);
                }
            }
        }
        let shard = cfg.shard.unwrap_or(crate::Shard::WHOLE);
        let points = points
            .into_iter()
            .enumerate()
            .filter(|(k, _)| shard.holds(*k))
            .map(|(_, x)| x)
            .collect();
        Ok(Sweep {
            points,
            done: false,
            asked: Vec::new(),
            best: Default::default(),
        })
    }

    /// Number of designs.
    pub fn size(&self) -> usize {
        self.points.len()
    }
}

impl Optimiser for Sweep {
    fn name(&self) -> &str {
        "sweep"
    }
    fn ask(&mut self, _space: &DesignSpace) -> Vec<Vec<f64>> {
        if self.done {
            return Vec::new();
        }
        self.done = true;
        self.asked = self.points.clone();
        self.asked.clone()
    }
    fn tell(&mut self, results: &[Told]) {
        self.best.tell(&self.asked, results);
    }
    fn best(&self) -> Option<Point> {
        self.best.point()
    }
}

/// One variable's panel of a sensitivity study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Panel {
    /// The variable.
    pub variable: String,
    /// (value of the variable, the objective's report there), sorted by value.
    pub points: Vec<(f64, serde_json::Value)>,
    /// Per report key: (value, change from the base design in %).
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// The sensitivity study of a sweep's evaluations: for each variable, the
/// evaluated designs that differ from the base only in it, and every number
/// of their reports as the change from the base design in percent (so grasps
/// of very different PGR share one axis).
pub fn sensitivity(
    space: &DesignSpace,
    base: &[f64],
    evaluated: &[(Vec<f64>, Option<serde_json::Value>)],
) -> Vec<Panel> {
    let mut panels = Vec::new();
    for (i, var) in space.variables().iter().enumerate() {
        let mut pts: Vec<(f64, serde_json::Value)> = evaluated
            .iter()
            .filter(|(x, _)| {
                x.iter()
                    .zip(base)
                    .enumerate()
                    .all(|(k, (a, b))| k == i || a == b)
            })
            .filter_map(|(x, r)| r.clone().map(|r| (x[i], r)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let keys: Vec<String> = pts
            .first()
            .and_then(|p| p.1.as_object())
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default();
        let at_base = pts.iter().find(|(x, _)| *x == base[i]).map(|p| p.1.clone());
        let series = keys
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
        panels.push(Panel {
            variable: var.name().to_string(),
            points: pts,
            series,
        });
    }
    panels
}
