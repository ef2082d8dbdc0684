//! NSGA-II (Deb et al. 2002) for several objectives: a population evolved by
//! binary tournaments on (Pareto rank, crowding distance), simulated binary
//! crossover and polynomial mutation on coordinates scaled to [0, 1] (then
//! projected, so integers and choices stay admissible), and elitist
//! selection from parents ∪ offspring. `front()` is the first
//! non-dominated front of the final population. Failed evaluations are
//! dominated by everything.

use crate::rng::Rng;
use crate::sa::random_point;
use handopt_core::{DesignSpace, Error, Optimiser, Point, Told, Variable};
use serde::{Deserialize, Serialize};

/// Configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Nsga2Config {
    /// Random seed.
    pub seed: u64,
    /// Population size (also the batch size).
    pub population: usize,
    /// Crossover probability.
    pub crossover: f64,
    /// SBX distribution index.
    pub eta_c: f64,
    /// Polynomial-mutation distribution index.
    pub eta_m: f64,
}

impl Default for Nsga2Config {
    fn default() -> Self {
        Nsga2Config {
            seed: 1,
            population: 24,
            crossover: 0.9,
            eta_c: 15.0,
            eta_m: 20.0,
        }
    }
}

/// The optimiser.
#[derive(Debug)]
pub struct Nsga2 {
    cfg: Nsga2Config,
    rng: Rng,
    pop: Vec<(Vec<f64>, Vec<f64>)>,
    asked: Vec<Vec<f64>>,
}

fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// Fronts of a set of objective vectors (indices), best first.
pub fn fronts(f: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let n = f.len();
    let mut dominated_by = vec![0usize; n];
    let mut dominates_list = vec![Vec::new(); n];
    for i in 0..n {
        for j in 0..n {
            if i != j && dominates(&f[i], &f[j]) {
                dominates_list[i].push(j);
            } else if i != j && dominates(&f[j], &f[i]) {
                dominated_by[i] += 1;
            }
        }
    }
    let mut out = Vec::new();
    let mut cur: Vec<usize> = (0..n).filter(|&i| dominated_by[i] == 0).collect();
    while !cur.is_empty() {
        let mut next = Vec::new();
        for &i in &cur {
            for &j in &dominates_list[i] {
                dominated_by[j] -= 1;
                if dominated_by[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        out.push(std::mem::replace(&mut cur, next));
    }
    out
}

fn crowding(f: &[Vec<f64>], front: &[usize]) -> Vec<f64> {
    let mut d = vec![0.0; front.len()];
    if front.is_empty() {
        return d;
    }
    for k in 0..f[front[0]].len() {
        let mut idx: Vec<usize> = (0..front.len()).collect();
        idx.sort_by(|&a, &b| f[front[a]][k].total_cmp(&f[front[b]][k]).then(a.cmp(&b)));
        let lo = f[front[idx[0]]][k];
        let hi = f[front[*idx.last().unwrap()]][k];
        d[idx[0]] = f64::INFINITY;
        d[*idx.last().unwrap()] = f64::INFINITY;
        if hi > lo && hi.is_finite() && lo.is_finite() {
            for w in 1..idx.len().saturating_sub(1) {
                d[idx[w]] += (f[front[idx[w + 1]]][k] - f[front[idx[w - 1]]][k]) / (hi - lo);
            }
        }
    }
    d
}

impl Nsga2 {
    /// A new optimiser.
    pub fn new(cfg: Nsga2Config) -> Result<Self, Error> {
        if cfg.population < 4 || cfg.population % 2 == 1 {
            return Err(Error::input(
                "optimiser",
                "population",
                "an even number ≥ 4",
            ));
        }
        if !(0.0..=1.0).contains(&cfg.crossover) {
            return Err(Error::input(
                "optimiser",
                "crossover",
                "a probability in [0, 1]",
            ));
        }
        Ok(Nsga2 {
            rng: Rng::new(cfg.seed),
            cfg,
            pop: Vec::new(),
            asked: Vec::new(),
        })
    }

    fn ranks(&self) -> (Vec<usize>, Vec<f64>) {
        let f: Vec<Vec<f64>> = self.pop.iter().map(|p| p.1.clone()).collect();
        let mut rank = vec![0; f.len()];
        let mut crowd = vec![0.0; f.len()];
        for (r, fr) in fronts(&f).iter().enumerate() {
            let c = crowding(&f, fr);
            for (k, &i) in fr.iter().enumerate() {
                rank[i] = r;
                crowd[i] = c[k];
            }
        }
        (rank, crowd)
    }

    fn tournament(&mut self, rank: &[usize], crowd: &[f64]) -> usize {
        let a = self.rng.below(self.pop.len());
        let b = self.rng.below(self.pop.len());
        if rank[a] != rank[b] {
            if rank[a] < rank[b] { a } else { b }
        } else if crowd[a] >= crowd[b] {
            a
        } else {
            b
        }
    }

    fn offspring(&mut self, space: &DesignSpace) -> Vec<Vec<f64>> {
        let (rank, crowd) = self.ranks();
        let n = space.variables().len();
        let b: Vec<(f64, f64)> = space.variables().iter().map(Variable::bounds).collect();
        let scale = |x: &[f64]| -> Vec<f64> {
            x.iter()
                .zip(&b)
                .map(|(v, (lo, hi))| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 })
                .collect()
        };
        let mut kids = Vec::with_capacity(self.cfg.population);
        while kids.len() < self.cfg.population {
            let (i, j) = (
                self.tournament(&rank, &crowd),
                self.tournament(&rank, &crowd),
            );
            let (mut c1, mut c2) = (scale(&self.pop[i].0), scale(&self.pop[j].0));
            if self.rng.uniform() < self.cfg.crossover {
                for k in 0..n {
                    if self.rng.uniform() < 0.5 {
                        continue;
                    }
                    let u = self.rng.uniform();
                    let beta = if u <= 0.5 {
                        (2.0 * u).powf(1.0 / (self.cfg.eta_c + 1.0))
                    } else {
                        (1.0 / (2.0 * (1.0 - u))).powf(1.0 / (self.cfg.eta_c + 1.0))
                    };
                    let (a, bb) = (c1[k], c2[k]);
                    c1[k] = 0.5 * ((1.0 + beta) * a + (1.0 - beta) * bb);
                    c2[k] = 0.5 * ((1.0 - beta) * a + (1.0 + beta) * bb);
                }
            }
            for c in [&mut c1, &mut c2] {
                for x in c.iter_mut() {
                    if self.rng.uniform() < 1.0 / n as f64 {
                        let u = self.rng.uniform();
                        let d = if u < 0.5 {
                            (2.0 * u).powf(1.0 / (self.cfg.eta_m + 1.0)) - 1.0
                        } else {
                            1.0 - (2.0 * (1.0 - u)).powf(1.0 / (self.cfg.eta_m + 1.0))
                        };
                        *x += d;
                    }
                    *x = x.clamp(0.0, 1.0);
                }
            }
            for c in [c1, c2] {
                if kids.len() < self.cfg.population {
                    let raw: Vec<f64> = c
                        .iter()
                        .zip(&b)
                        .map(|(s, (lo, hi))| lo + s * (hi - lo))
                        .collect();
                    kids.push(space.project(&raw));
                }
            }
        }
        kids
    }
}

impl Optimiser for Nsga2 {
    fn name(&self) -> &str {
        "nsga2"
    }
    fn ask(&mut self, space: &DesignSpace) -> Vec<Vec<f64>> {
        self.asked = if self.pop.is_empty() {
            (0..self.cfg.population)
                .map(|_| random_point(&mut self.rng, space))
                .collect()
        } else {
            self.offspring(space)
        };
        self.asked.clone()
    }
    fn tell(&mut self, results: &[Told]) {
        let m = results
            .iter()
            .find_map(|r| r.as_ref().ok().map(|v| v.len()))
            .or_else(|| self.pop.first().map(|p| p.1.len()))
            .unwrap_or(1);
        let asked = std::mem::take(&mut self.asked);
        for (x, r) in asked.into_iter().zip(results) {
            let f = match r {
                Ok(v) if v.len() == m && v.iter().all(|x| x.is_finite()) => v.clone(),
                _ => vec![f64::INFINITY; m],
            };
            self.pop.push((x, f));
        }
        // Elitist selection back to the population size.
        if self.pop.len() > self.cfg.population {
            let f: Vec<Vec<f64>> = self.pop.iter().map(|p| p.1.clone()).collect();
            let mut keep = Vec::with_capacity(self.cfg.population);
            for fr in fronts(&f) {
                if keep.len() + fr.len() <= self.cfg.population {
                    keep.extend(fr);
                } else {
                    let c = crowding(&f, &fr);
                    let mut idx: Vec<usize> = (0..fr.len()).collect();
                    idx.sort_by(|&a, &b| c[b].total_cmp(&c[a]).then(fr[a].cmp(&fr[b])));
                    for k in idx.into_iter().take(self.cfg.population - keep.len()) {
                        keep.push(fr[k]);
                    }
                    break;
                }
            }
            keep.sort_unstable();
            self.pop = keep.into_iter().map(|i| self.pop[i].clone()).collect();
        }
    }
    fn best(&self) -> Option<Point> {
        self.front()
            .into_iter()
            .min_by(|a, b| a.values[0].total_cmp(&b.values[0]))
    }
    fn front(&self) -> Vec<Point> {
        let f: Vec<Vec<f64>> = self.pop.iter().map(|p| p.1.clone()).collect();
        let Some(first) = fronts(&f).into_iter().next() else {
            return Vec::new();
        };
        let mut out: Vec<(Vec<f64>, Vec<f64>)> = first
            .into_iter()
            .map(|i| self.pop[i].clone())
            .filter(|p| p.1.iter().all(|x| x.is_finite()))
            .collect();
        out.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
        out.dedup_by(|a, b| a.0 == b.0);
        out.into_iter()
            .map(|(x, values)| Point { x, values })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Schaffer's problem: f1 = x², f2 = (x − 2)²; the front is x ∈ [0, 2].
    #[test]
    fn finds_the_schaffer_front() {
        let space =
            DesignSpace::with_variables(vec![Variable::float("x", -5.0, 5.0, None).unwrap()])
                .unwrap();
        let mut o = Nsga2::new(Nsga2Config::default()).unwrap();
        for _ in 0..40 {
            let pts = o.ask(&space);
            let r: Vec<_> = pts
                .iter()
                .map(|p| Ok(vec![p[0] * p[0], (p[0] - 2.0).powi(2)]))
                .collect();
            o.tell(&r);
        }
        let front = o.front();
        assert!(front.len() >= 10, "{}", front.len());
        for Point { x, .. } in &front {
            assert!((-0.05..=2.05).contains(&x[0]), "{x:?}");
        }
        let xs: Vec<f64> = front.iter().map(|p| p.x[0]).collect();
        assert!(xs.iter().cloned().fold(f64::INFINITY, f64::min) < 0.3);
        assert!(xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) > 1.7);
    }
}
