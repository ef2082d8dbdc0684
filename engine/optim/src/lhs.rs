//! Latin hypercube sampling: `n` designs in which every variable's range,
//! cut into `n` equal strata, has exactly one design per stratum (so the
//! spring stiffness, the confounder of every measure, is spread evenly
//! over its range whatever the sample's size), the strata paired at random
//! across variables from a seeded stream. The whole plan is drawn from the
//! seed first, then asked in batches, so a shard (`--shard K/N`: designs
//! K, K + N, …) takes its designs from the same plan as an unsharded run.

use crate::Shard;
use crate::rng::Rng;
use handopt_core::{DesignSpace, Domain, Error, Optimiser, Point, Told, Variable};
use serde::{Deserialize, Serialize};

/// Configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LhsConfig {
    /// Designs in the plan.
    pub n: usize,
    /// Designs per batch (evaluated in parallel).
    pub batch: usize,
    /// Seed of the plan (the run's `--seed` unless the script sets one).
    pub seed: u64,
    /// Only the designs k with k mod N = K (written `[K, N]`).
    pub shard: Option<Shard>,
}

impl Default for LhsConfig {
    fn default() -> Self {
        LhsConfig {
            n: 100,
            batch: 8,
            seed: 1,
            shard: None,
        }
    }
}

/// The sampler.
#[derive(Debug)]
pub struct Lhs {
    plan: Vec<Vec<f64>>,
    next: usize,
    shard: Shard,
    batch: usize,
    asked: Vec<Vec<f64>>,
    best: crate::Incumbent,
}

/// Largest plan accepted.
pub const MAX_DESIGNS: usize = 1_000_000;

/// The value of `v` at the unit coordinate `u` ∈ [0, 1): a float's range
/// (on its step), an integer's or a choice's values by equal shares.
fn at(v: &Variable, u: f64) -> f64 {
    let share = |count: usize| ((u * count as f64) as usize).min(count - 1);
    match v.domain() {
        Domain::Integer { lo, hi, step } => {
            let count = ((hi - lo) / step + 1) as usize;
            (*lo + step * share(count) as i64) as f64
        }
        Domain::Float { lo, hi, .. } => v.project(lo + u * (hi - lo)),
        Domain::Choice { values, .. } => values[share(values.len())],
    }
}

impl Lhs {
    /// The plan of `cfg.n` designs over `space`.
    pub fn new(cfg: LhsConfig, space: &DesignSpace) -> Result<Self, Error> {
        let bad = |what: String| Error::input("optimiser", "latin_hypercube", what);
        if !(1..=MAX_DESIGNS).contains(&cfg.n) {
            return Err(bad(format!(
                "n from 1 to {MAX_DESIGNS} designs, got {}",
                cfg.n
            )));
        }
        if !(1..=4096).contains(&cfg.batch) {
            return Err(bad(format!("batch 1 to 4096 designs, got {}", cfg.batch)));
        }
        let mut rng = Rng::new(cfg.seed);
        let vars = space.variables();
        let mut plan = vec![vec![0.0; vars.len()]; cfg.n];
        for (j, v) in vars.iter().enumerate() {
            // A random permutation of the strata (Fisher–Yates), one
            // uniform draw inside each.
            let mut strata: Vec<usize> = (0..cfg.n).collect();
            for i in (1..cfg.n).rev() {
                strata.swap(i, rng.below(i + 1));
            }
            for (i, s) in strata.into_iter().enumerate() {
                plan[i][j] = at(v, (s as f64 + rng.uniform()) / cfg.n as f64);
            }
        }
        Ok(Lhs {
            plan,
            next: 0,
            shard: cfg.shard.unwrap_or(Shard::WHOLE),
            batch: cfg.batch,
            asked: Vec::new(),
            best: Default::default(),
        })
    }
}

impl Optimiser for Lhs {
    fn name(&self) -> &str {
        "latin_hypercube"
    }
    fn ask(&mut self, _space: &DesignSpace) -> Vec<Vec<f64>> {
        // The shard's j-th design is the plan's design K + N j.
        let end = (self.next + self.batch).min(self.shard.count(self.plan.len()));
        self.asked = (self.next..end)
            .map(|j| self.plan[self.shard.item(j)].clone())
            .collect();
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

    fn space() -> DesignSpace {
        DesignSpace::with_variables(vec![
            Variable::float("k", 0.05, 0.10, None).unwrap(),
            Variable::float("r", 0.005, 0.009, Some(0.001)).unwrap(),
            Variable::integer("m", 0, 4, 1).unwrap(),
        ])
        .unwrap()
    }

    fn all(cfg: LhsConfig) -> Vec<Vec<f64>> {
        let s = space();
        let mut l = Lhs::new(cfg, &s).unwrap();
        let mut out = Vec::new();
        loop {
            let b = l.ask(&s);
            if b.is_empty() {
                return out;
            }
            out.extend(b);
        }
    }

    /// One design per stratum of each free float; stepped and integer
    /// variables in equal shares; the same seed, the same plan.
    #[test]
    fn every_stratum_holds_one_design() {
        let n = 40;
        let pts = all(LhsConfig {
            n,
            ..Default::default()
        });
        assert_eq!(pts.len(), n);
        let mut strata: Vec<usize> = pts
            .iter()
            .map(|p| ((p[0] - 0.05) / 0.05 * n as f64) as usize)
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..n).collect::<Vec<_>>());
        for m in 0..5 {
            let count = pts.iter().filter(|p| p[2] == m as f64).count();
            assert_eq!(count, 8, "integer value {m}");
        }
        let s = space();
        assert!(
            pts.iter()
                .all(|p| s.variables().iter().zip(p).all(|(v, x)| v.contains(*x)))
        );
        assert_eq!(
            pts,
            all(LhsConfig {
                n,
                ..Default::default()
            })
        );
        assert_ne!(
            pts,
            all(LhsConfig {
                n,
                seed: 2,
                ..Default::default()
            })
        );
    }

    /// Shards take their designs from the one plan: together, the whole.
    #[test]
    fn shards_partition_the_plan() {
        let whole = all(LhsConfig {
            n: 25,
            ..Default::default()
        });
        let mut parts: Vec<Vec<f64>> = (0..3)
            .flat_map(|k| {
                all(LhsConfig {
                    n: 25,
                    shard: Some(Shard::new(k, 3).unwrap()),
                    ..Default::default()
                })
            })
            .collect();
        let key = |p: &Vec<f64>| p.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        parts.sort_by_key(key);
        let mut sorted = whole.clone();
        sorted.sort_by_key(key);
        assert_eq!(parts, sorted);
    }

    #[test]
    fn sizes_out_of_range_are_refused_by_name() {
        for cfg in [
            LhsConfig {
                n: 0,
                ..Default::default()
            },
            LhsConfig {
                batch: 0,
                ..Default::default()
            },
        ] {
            let e = Lhs::new(cfg, &space()).unwrap_err().to_string();
            assert!(e.contains("latin_hypercube"), "{e}");
        }
    }
}
