//! One-at-a-time sweep: from a base design, vary each variable over its
//! grid axis (see [`crate::grid::axis`]) with the others held at the base.
//! The sensitivity study: `handopt run` plots every value of the
//! objective's report against each variable (`sensitivity.svg`).

use crate::grid::axis;
use handopt_core::{DesignSpace, Error, Optimiser, Variable};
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
}

/// The base point of a sweep, in variable order.
pub fn base_point(cfg: &SweepConfig, space: &DesignSpace) -> Result<Vec<f64>, Error> {
    for k in cfg.base.keys() {
        if !space.variables.iter().any(|v| v.name() == k) {
            return Err(Error::input(
                "optimiser",
                format!("base.{k}"),
                "not a variable of the design space",
            ));
        }
    }
    Ok(space
        .variables
        .iter()
        .map(|v| {
            let mid = match v {
                Variable::Integer { lo, hi, .. } => 0.5 * (*lo + *hi) as f64,
                Variable::Float { lo, hi, .. } => 0.5 * (lo + hi),
                Variable::Choice { values, .. } => values[values.len() / 2],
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
    best: Option<(Vec<f64>, f64)>,
}

impl Sweep {
    /// Every point of the sweep.
    pub fn new(cfg: SweepConfig, space: &DesignSpace) -> Result<Self, Error> {
        let base = base_point(&cfg, space)?;
        let mut points = vec![base.clone()];
        for (i, v) in space.variables.iter().enumerate() {
            for a in axis(v, cfg.points.unwrap_or(7)) {
                let mut x = base.clone();
                x[i] = a;
                if x != base {
                    points.push(x);
                }
            }
        }
        Ok(Sweep {
            points,
            done: false,
            asked: Vec::new(),
            best: None,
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
    fn tell(&mut self, results: &[Result<Vec<f64>, String>]) {
        for (x, r) in self.asked.iter().zip(results) {
            if let Some(&f) = r.as_ref().ok().and_then(|v| v.first()) {
                if self.best.as_ref().is_none_or(|b| f < b.1) {
                    self.best = Some((x.clone(), f));
                }
            }
        }
    }
    fn best(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.best.as_ref().map(|(x, f)| (x.clone(), vec![*f]))
    }
}
