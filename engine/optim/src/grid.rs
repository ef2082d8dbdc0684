//! Exhaustive grid search: every point of the lattice of the design space,
//! in lexicographic order (last variable fastest). Integers and stepped
//! floats use their lattice, choices their values, free floats `points`
//! evenly spaced values (ends included). A grid larger than `max_points` is
//! refused with its size.

use crate::Shard;
use handopt_core::{DesignSpace, Domain, Error, Optimiser, Point, Told, Variable};
use serde::{Deserialize, Serialize};

/// Configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridConfig {
    /// Values per free float variable.
    pub points: usize,
    /// Largest grid accepted.
    pub max_points: u64,
    /// Points per batch.
    pub batch: usize,
    /// Accepted so every optimiser takes `--seed`; a grid does not use it.
    pub seed: u64,
    /// Only the points k with k mod N = K (written `[K, N]`).
    pub shard: Option<Shard>,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig {
            points: 5,
            max_points: 1_000_000,
            batch: 16,
            seed: 0,
            shard: None,
        }
    }
}

/// The grid search.
#[derive(Debug)]
pub struct Grid {
    axes: Vec<Vec<f64>>,
    next: u64,
    total: u64,
    /// This shard's points are K, K + N, K + 2N, …
    shard: Shard,
    batch: usize,
    asked: Vec<Vec<f64>>,
    best: crate::Incumbent,
}

/// The values of one variable on the grid.
pub fn axis(v: &Variable, points: usize) -> Vec<f64> {
    match v.domain() {
        Domain::Integer { lo, hi, step, .. } => (0..=((hi - lo) / step))
            .map(|k| (lo + k * step) as f64)
            .collect(),
        Domain::Float {
            lo,
            hi,
            step: Some(s),
            ..
        } if *s > 0.0 => {
            let n = ((hi - lo) / s + 1e-9).floor() as usize;
            (0..=n).map(|k| v.project(lo + s * k as f64)).collect()
        }
        Domain::Float { lo, hi, .. } => {
            if points <= 1 {
                return vec![0.5 * (lo + hi)];
            }
            (0..points)
                .map(|k| lo + (hi - lo) * k as f64 / (points - 1) as f64)
                .collect()
        }
        Domain::Choice { values, .. } => values.clone(),
    }
}

impl Grid {
    /// A grid over `space`, or an error giving its size when too large.
    pub fn new(cfg: GridConfig, space: &DesignSpace) -> Result<Self, Error> {
        let axes: Vec<Vec<f64>> = space
            .variables()
            .iter()
            .map(|v| axis(v, cfg.points))
            .collect();
        let total = axes
            .iter()
            .try_fold(1u64, |acc, a| acc.checked_mul(a.len() as u64));
        match total {
            Some(t) if t <= cfg.max_points => Ok(Grid {
                axes,
                next: 0,
                total: t,
                shard: cfg.shard.unwrap_or(Shard::WHOLE),
                batch: cfg.batch.max(1),
                asked: Vec::new(),
                best: Default::default(),
            }),
            _ => {
                let size: String = axes
                    .iter()
                    .map(|a| a.len().to_string())
                    .collect::<Vec<_>>()
                    .join(" × ");
                let n: f64 = axes.iter().map(|a| a.len() as f64).product();
                Err(Error::input(
                    "optimiser",
                    "grid",
                    format!(
                        "a grid of {size} = {n:.3e} points exceeds max_points = {}; coarsen the steps or use simulated annealing",
                        cfg.max_points
                    ),
                ))
            }
        }
    }

    /// Number of grid points.
    pub fn size(&self) -> u64 {
        self.total
    }

    fn point(&self, mut k: u64) -> Vec<f64> {
        let mut x = vec![0.0; self.axes.len()];
        for (i, a) in self.axes.iter().enumerate().rev() {
            let n = a.len() as u64;
            x[i] = a[(k % n) as usize];
            k /= n;
        }
        x
    }
}

impl Optimiser for Grid {
    fn name(&self) -> &str {
        "grid"
    }
    fn ask(&mut self, _space: &DesignSpace) -> Vec<Vec<f64>> {
        // The shard's j-th point is the grid's point K + N j.
        let (k0, n) = (self.shard.k() as u64, self.shard.n() as u64);
        let count = self.total.saturating_sub(k0).div_ceil(n);
        let end = (self.next + self.batch as u64).min(count);
        self.asked = (self.next..end).map(|j| self.point(k0 + n * j)).collect();
        self.next = end;
        self.asked.clone()
    }
    fn tell(&mut self, results: &[Told]) {
        self.best.tell(&self.asked, results);
    }
    fn best(&self) -> Option<Point> {
        self.best.point()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_an_impossible_grid_and_says_how_large() {
        let space = DesignSpace::with_variables(
            (0..15)
                .map(|i| Variable::integer(format!("r{i}"), 5, 9, 1).unwrap())
                .collect(),
        )
        .unwrap();
        let e = Grid::new(GridConfig::default(), &space)
            .unwrap_err()
            .to_string();
        assert!(e.contains("3.052e10"), "{e}");
    }

    #[test]
    fn visits_every_point_once() {
        let space = DesignSpace::with_variables(vec![
            Variable::integer("a", 0, 2, 1).unwrap(),
            Variable::choice("b", vec![1.0, 4.0]).unwrap(),
        ])
        .unwrap();
        let mut g = Grid::new(GridConfig::default(), &space).unwrap();
        assert_eq!(g.size(), 6);
        let pts = g.ask(&space);
        assert_eq!(pts.len(), 6);
        assert_eq!(pts[1], vec![0.0, 4.0]);
        g.tell(
            &pts.iter()
                .map(|p| Ok(vec![(p[0] - 1.0).abs() + p[1]]))
                .collect::<Vec<_>>(),
        );
        assert_eq!(g.best().unwrap().x, vec![1.0, 1.0]);
        assert!(g.ask(&space).is_empty());
    }
}
