//! Simulated annealing built for hand design (docs/design.md §6).
//!
//! - Start: `init` random points of the space (uniform over each variable's
//!   admissible set); the best becomes the current point. The initial
//!   temperature is `t0`, or by default the standard deviation of those
//!   values (so the first uphill moves of about one "typical difference" are
//!   accepted with probability e⁻¹).
//! - Each batch: `batch` neighbours of the current point. A neighbour moves
//!   one variable (each other one with probability 1/n): integers and
//!   stepped floats by one lattice step up or down (reflected at the
//!   bounds), free floats by a normal step of `step` × range, choices to
//!   another value. Results are accepted in proposal order by the Metropolis
//!   rule, min(1, exp(−Δ/T)); T ← `alpha` · T after each.
//! - Reannealing: after `reanneal_after` proposals without a new best, the
//!   walk restarts from the best point at T = t0 · `reheat`ⁿ (n-th restart).
//! - The runner's cache means a design is never evaluated twice; the budget
//!   counts distinct evaluations. Failed evaluations count as +∞ (rejected).

use crate::rng::Rng;
use handopt_core::{DesignSpace, Domain, Error, Optimiser, Point, Told, Variable};
use serde::{Deserialize, Serialize};

/// Configuration (every field has a default).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SaConfig {
    /// Random seed.
    pub seed: u64,
    /// Proposals per batch (evaluated in parallel).
    pub batch: usize,
    /// Random starting points.
    pub init: usize,
    /// Initial temperature (default: std of the starting values).
    pub t0: Option<f64>,
    /// Cooling factor per proposal.
    pub alpha: f64,
    /// Proposals without improvement before reannealing.
    pub reanneal_after: usize,
    /// Temperature factor per reannealing.
    pub reheat: f64,
    /// Normal step of free floats, as a fraction of their range.
    pub step: f64,
}

impl Default for SaConfig {
    fn default() -> Self {
        SaConfig {
            seed: 1,
            batch: 8,
            init: 8,
            t0: None,
            alpha: 0.995,
            reanneal_after: 300,
            reheat: 0.5,
            step: 0.1,
        }
    }
}

/// The annealer.
#[derive(Debug)]
pub struct SimulatedAnnealing {
    cfg: SaConfig,
    rng: Rng,
    started: bool,
    asked: Vec<Vec<f64>>,
    current: Option<(Vec<f64>, f64)>,
    best: Option<(Vec<f64>, f64)>,
    t0: f64,
    t: f64,
    stall: usize,
    restarts: u32,
}

impl SimulatedAnnealing {
    /// A new annealer.
    pub fn new(cfg: SaConfig) -> Result<Self, Error> {
        let bad = |k: &str, what: &str| Err(Error::input("optimiser", k, what.to_string()));
        if cfg.batch == 0 {
            return bad("batch", "at least 1");
        }
        if cfg.init == 0 {
            return bad("init", "at least 1");
        }
        if !(cfg.alpha > 0.0 && cfg.alpha <= 1.0) {
            return bad("alpha", "a cooling factor in (0, 1]");
        }
        if !(cfg.reheat > 0.0 && cfg.reheat <= 1.0) {
            return bad("reheat", "a factor in (0, 1]");
        }
        if cfg.t0.is_some_and(|t| !(t > 0.0 && t.is_finite())) {
            return bad("t0", "a positive temperature");
        }
        if !(cfg.step > 0.0 && cfg.step.is_finite()) {
            return bad("step", "a positive fraction of the range");
        }
        Ok(SimulatedAnnealing {
            rng: Rng::new(cfg.seed),
            cfg,
            started: false,
            asked: Vec::new(),
            current: None,
            best: None,
            t0: 1.0,
            t: 1.0,
            stall: 0,
            restarts: 0,
        })
    }

    /// Current temperature.
    pub fn temperature(&self) -> f64 {
        self.t
    }

    /// Current point and value.
    pub fn current(&self) -> Option<&(Vec<f64>, f64)> {
        self.current.as_ref()
    }

    fn neighbour(&mut self, space: &DesignSpace, x: &[f64]) -> Vec<f64> {
        let n = space.variables().len();
        let first = self.rng.below(n);
        let mut y = x.to_vec();
        for (i, v) in space.variables().iter().enumerate() {
            if i != first && self.rng.uniform() >= 1.0 / n as f64 {
                continue;
            }
            y[i] = self.moved(v, x[i]);
        }
        y
    }

    fn moved(&mut self, v: &Variable, x: f64) -> f64 {
        let up = self.rng.uniform() < 0.5;
        let lattice = |lo: f64, hi: f64, step: f64| {
            let s = if up { step } else { -step };
            let y = x + s;
            if y > hi + 1e-12 * step || y < lo - 1e-12 * step {
                x - s
            } else {
                y
            }
        };
        match v.domain() {
            Domain::Integer { lo, hi, step, .. } => {
                if hi == lo {
                    return x;
                }
                v.project(lattice(*lo as f64, *hi as f64, *step as f64))
            }
            Domain::Float {
                lo,
                hi,
                step: Some(s),
                ..
            } if *s > 0.0 => v.project(lattice(*lo, *hi, *s)),
            Domain::Float { lo, hi, .. } => {
                let y = x + self.rng.normal() * self.cfg.step * (hi - lo);
                // Reflect into the box.
                let y = if y > *hi { 2.0 * hi - y } else { y };
                let y = if y < *lo { 2.0 * lo - y } else { y };
                v.project(y)
            }
            Domain::Choice { values, .. } => {
                if values.len() < 2 {
                    return x;
                }
                let others: Vec<f64> = values.iter().copied().filter(|&c| c != x).collect();
                others[self.rng.below(others.len())]
            }
        }
    }
}

/// A uniform random admissible point.
pub fn random_point(rng: &mut Rng, space: &DesignSpace) -> Vec<f64> {
    space
        .variables()
        .iter()
        .map(|v| match v.domain() {
            Domain::Integer { lo, hi, step, .. } => {
                let n = ((hi - lo) / step + 1) as usize;
                (*lo + step * rng.below(n) as i64) as f64
            }
            Domain::Float {
                lo,
                hi,
                step: Some(s),
                ..
            } if *s > 0.0 => {
                let n = ((hi - lo) / s + 1e-9).floor() as usize + 1;
                v.project(lo + s * rng.below(n) as f64)
            }
            Domain::Float { lo, hi, .. } => v.project(lo + rng.uniform() * (hi - lo)),
            Domain::Choice { values, .. } => values[rng.below(values.len())],
        })
        .collect()
}

impl Optimiser for SimulatedAnnealing {
    fn name(&self) -> &str {
        "simulated_annealing"
    }

    fn ask(&mut self, space: &DesignSpace) -> Vec<Vec<f64>> {
        self.asked = if !self.started {
            (0..self.cfg.init)
                .map(|_| random_point(&mut self.rng, space))
                .collect()
        } else {
            let Some((x, _)) = self.current.clone() else {
                // Every start failed: sample again.
                return (0..self.cfg.init)
                    .map(|_| random_point(&mut self.rng, space))
                    .collect();
            };
            (0..self.cfg.batch)
                .map(|_| self.neighbour(space, &x))
                .collect()
        };
        self.asked.clone()
    }

    fn tell(&mut self, results: &[Told]) {
        let value = |r: &Told| match r {
            Ok(v) if !v.is_empty() && v[0].is_finite() => v[0],
            _ => f64::INFINITY,
        };
        let asked = std::mem::take(&mut self.asked);
        if !self.started {
            let vals: Vec<f64> = results.iter().map(value).collect();
            let finite: Vec<f64> = vals.iter().copied().filter(|v| v.is_finite()).collect();
            for (x, &v) in asked.iter().zip(&vals) {
                if self.best.as_ref().is_none_or(|b| v < b.1) {
                    self.best = Some((x.clone(), v));
                }
            }
            if finite.is_empty() {
                return;
            }
            self.started = true;
            self.current = self.best.clone();
            let mean = finite.iter().sum::<f64>() / finite.len() as f64;
            let sd = (finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / finite.len() as f64)
                .sqrt();
            self.t0 = self.cfg.t0.unwrap_or(if sd > 0.0 {
                sd
            } else {
                mean.abs().max(1e-12) * 0.1
            });
            self.t = self.t0;
            return;
        }
        for (x, r) in asked.iter().zip(results) {
            let v = value(r);
            let cur = self.current.as_ref().map_or(f64::INFINITY, |c| c.1);
            let accept =
                v <= cur || (v.is_finite() && self.rng.uniform() < (-(v - cur) / self.t).exp());
            if accept {
                self.current = Some((x.clone(), v));
            }
            if self.best.as_ref().is_none_or(|b| v < b.1) {
                self.best = Some((x.clone(), v));
                self.stall = 0;
            } else {
                self.stall += 1;
            }
            self.t *= self.cfg.alpha;
            if self.stall >= self.cfg.reanneal_after {
                self.restarts += 1;
                self.t = self.t0 * self.cfg.reheat.powi(self.restarts as i32);
                self.current = self.best.clone();
                self.stall = 0;
            }
        }
    }

    fn best(&self) -> Option<Point> {
        self.best
            .as_ref()
            .filter(|b| b.1.is_finite())
            .map(|(x, v)| Point {
                x: x.clone(),
                values: vec![*v],
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space() -> DesignSpace {
        DesignSpace::with_variables(vec![
            Variable::integer("a", 5, 9, 1).unwrap(),
            Variable::float("b", -1.0, 1.0, None).unwrap(),
        ])
        .unwrap()
    }

    #[test]
    fn finds_the_minimum_of_a_separable_bowl_and_stays_in_bounds() {
        let s = space();
        let mut sa = SimulatedAnnealing::new(SaConfig::default()).unwrap();
        for _ in 0..100 {
            let pts = sa.ask(&s);
            for p in &pts {
                assert!(
                    s.variables().iter().zip(p).all(|(v, x)| v.contains(*x)),
                    "{p:?}"
                );
            }
            let r: Vec<_> = pts
                .iter()
                .map(|p| Ok(vec![(p[0] - 7.0).powi(2) + (p[1] - 0.3).powi(2)]))
                .collect();
            sa.tell(&r);
        }
        let Point { x, values: f } = sa.best().unwrap();
        assert_eq!(x[0], 7.0);
        assert!((x[1] - 0.3).abs() < 0.05, "{x:?}");
        assert!(f[0] < 3e-3);
    }

    #[test]
    fn bad_configuration_names_the_key() {
        let e = SimulatedAnnealing::new(SaConfig {
            alpha: 1.5,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("alpha"), "{e}");
    }
}
