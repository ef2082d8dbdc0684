//! Uniform random sampling of the design space: `batch` seeded uniform
//! random admissible points at a time until the budget, the best kept.
//! For studies that score a population rather than optimise (the
//! measures-against-the-physics study), and as the baseline every
//! optimiser must beat.

use crate::rng::Rng;
use crate::sa::random_point;
use handopt_core::{DesignSpace, Error, Optimiser, Point, Told};
use serde::{Deserialize, Serialize};

/// Configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SampleConfig {
    /// Points per batch (evaluated in parallel).
    pub batch: usize,
    /// Seed of the generator (the run's `--seed` unless the script sets one).
    pub seed: u64,
}

impl Default for SampleConfig {
    fn default() -> Self {
        SampleConfig { batch: 8, seed: 1 }
    }
}

/// The sampler.
#[derive(Debug)]
pub struct Sample {
    rng: Rng,
    batch: usize,
    asked: Vec<Vec<f64>>,
    best: crate::Incumbent,
}

impl Sample {
    /// A sampler, its batch checked.
    pub fn new(c: SampleConfig) -> Result<Self, Error> {
        if !(1..=4096).contains(&c.batch) {
            return Err(Error::input(
                "optimiser",
                "random_sample",
                format!("batch 1 to 4096 points, got {}", c.batch),
            ));
        }
        Ok(Sample {
            rng: Rng::new(c.seed),
            batch: c.batch,
            asked: Vec::new(),
            best: Default::default(),
        })
    }
}

impl Optimiser for Sample {
    fn name(&self) -> &str {
        "random_sample"
    }
    fn ask(&mut self, space: &DesignSpace) -> Vec<Vec<f64>> {
        self.asked = (0..self.batch)
            .map(|_| random_point(&mut self.rng, space))
            .collect();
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
    use handopt_core::Variable;

    #[test]
    fn samples_are_admissible_seeded_and_the_best_is_kept() {
        let space = DesignSpace::with_variables(vec![
            Variable::float("a", 1.0, 2.0, None).unwrap(),
            Variable::integer("n", 0, 3, 1).unwrap(),
        ])
        .unwrap();
        let mut s = Sample::new(SampleConfig { batch: 50, seed: 3 }).unwrap();
        let pts = s.ask(&space);
        assert_eq!(pts.len(), 50);
        for p in &pts {
            assert!(
                space.variables().iter().zip(p).all(|(v, x)| v.contains(*x)),
                "{p:?}"
            );
        }
        let again = Sample::new(SampleConfig { batch: 50, seed: 3 })
            .unwrap()
            .ask(&space);
        assert_eq!(pts, again);
        s.tell(&pts.iter().map(|p| Ok(vec![p[0]])).collect::<Vec<_>>());
        let lowest = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        assert_eq!(s.best().unwrap().values, vec![lowest]);
        assert!(Sample::new(SampleConfig { batch: 0, seed: 1 }).is_err());
    }
}
