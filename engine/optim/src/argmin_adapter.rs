//! argmin's simulated annealing, Nelder–Mead and particle swarm behind the
//! ask/tell `Optimiser` trait, through one adapter.
//!
//! argmin drives its own loop and pulls cost values; handopt's runner asks
//! for batches and pushes results. The adapter runs argmin's `Executor` on a
//! thread whose cost function hands each point (or, for the swarm, each
//! population) to `ask` and waits for `tell`. The two sides alternate
//! strictly, so a run is as deterministic as argmin's solver. One generator
//! kind serves the adapter: its start point and the annealer's moves draw
//! from stream 0 of the seed, argmin's solver (swarm, acceptance) from
//! stream 1 (xoshiro jumps: the streams never overlap). Points are projected into the design space before
//! evaluation (integers onto their lattice). Dropping the adapter (budget
//! spent, Ctrl-C) ends argmin's loop.
//!
//! Parameters are `Vec<f64>`: argmin-math has no backend for the nalgebra and
//! faer versions handopt uses (docs/design.md §6).

use crate::rng::Rng;
use crate::sa::random_point;
use argmin::core::{CostFunction, Error as ArgminError, Executor, SyncAlias};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use argmin::solver::simulatedannealing::{Anneal, SimulatedAnnealing};
use handopt_core::{
    DesignSpace, Domain, Error, EvaluationFailed, Optimiser, Point, Told, Variable,
};
use serde::{Deserialize, Serialize};
use std::borrow::Borrow;
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// Which argmin solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// `argmin::solver::simulatedannealing`
    SimulatedAnnealing,
    /// `argmin::solver::neldermead`
    NelderMead,
    /// `argmin::solver::particleswarm`
    ParticleSwarm,
}

/// Configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArgminConfig {
    /// Random seed.
    pub seed: u64,
    /// argmin iterations (the runner's budget usually ends the run first).
    pub max_iters: u64,
    /// Simulated annealing: initial temperature.
    pub t0: f64,
    /// Simulated annealing: move size at t0, as a fraction of each range.
    pub step: f64,
    /// Nelder–Mead: initial simplex edge, as a fraction of each range.
    pub simplex: f64,
    /// Particle swarm: number of particles (one batch).
    pub particles: usize,
}

impl Default for ArgminConfig {
    fn default() -> Self {
        ArgminConfig {
            seed: 1,
            max_iters: 1_000_000,
            t0: 1.0,
            step: 0.2,
            simplex: 0.25,
            particles: 16,
        }
    }
}

/// One batch of outcomes, runner → argmin.
type Outcomes = Vec<Told>;

enum ToRunner {
    Ask(Vec<Vec<f64>>),
    Done(String),
}

/// argmin's side: forwards every cost to the runner.
struct Bridge {
    space: DesignSpace,
    ask: SyncSender<ToRunner>,
    answer: Mutex<Receiver<Outcomes>>,
    rng: Mutex<Rng>,
    cfg: ArgminConfig,
}

impl Bridge {
    fn evaluate(&self, points: Vec<Vec<f64>>) -> Result<Vec<f64>, ArgminError> {
        let points: Vec<Vec<f64>> = points.iter().map(|p| self.space.project(p)).collect();
        self.ask
            .send(ToRunner::Ask(points))
            .map_err(|_| ArgminError::msg("the run has stopped"))?;
        let results = self
            .answer
            .lock()
            .map_err(|_| ArgminError::msg("poisoned"))?
            .recv()
            .map_err(|_| ArgminError::msg("the run has stopped"))?;
        Ok(results
            .into_iter()
            .map(|r| match r {
                Ok(v) if !v.is_empty() && v[0].is_finite() => v[0],
                // argmin needs a number: failed designs cost +∞ (a very large one).
                _ => f64::MAX / 4.0,
            })
            .collect())
    }
}

impl CostFunction for Bridge {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.evaluate(vec![p.clone()])?[0])
    }
    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, ArgminError>
    where
        P: Borrow<Vec<f64>> + SyncAlias,
        f64: argmin::core::SendAlias,
        Self: SyncAlias,
    {
        self.evaluate(params.iter().map(|p| p.borrow().clone()).collect())
    }
}

impl Anneal for Bridge {
    type Param = Vec<f64>;
    type Output = Vec<f64>;
    type Float = f64;
    fn anneal(&self, p: &Vec<f64>, temp: f64) -> Result<Vec<f64>, ArgminError> {
        let mut rng = self.rng.lock().map_err(|_| ArgminError::msg("poisoned"))?;
        let n = p.len();
        let k = rng.below(n);
        let scale = self.cfg.step * (temp / self.cfg.t0).clamp(1e-3, 1.0);
        let mut q = p.clone();
        for (i, v) in self.space.variables().iter().enumerate() {
            if i != k && rng.uniform() >= 1.0 / n as f64 {
                continue;
            }
            let (lo, hi) = v.bounds();
            // At least one lattice step for integers.
            let min_step = match v.domain() {
                Domain::Integer { step, .. } => *step as f64,
                Domain::Float { step: Some(s), .. } => *s,
                _ => 0.0,
            };
            let mut d = rng.normal() * scale * (hi - lo);
            if d.abs() < min_step {
                d = if d >= 0.0 { min_step } else { -min_step };
            }
            q[i] = (p[i] + d).clamp(lo, hi);
        }
        Ok(self.space.project(&q))
    }
}

/// The adapter.
pub struct ArgminAdapter {
    method: Method,
    cfg: ArgminConfig,
    from_solver: Option<Receiver<ToRunner>>,
    to_solver: Option<SyncSender<Outcomes>>,
    thread: Option<JoinHandle<()>>,
    asked: Vec<Vec<f64>>,
    best: crate::Incumbent,
    finished: Option<String>,
}

impl std::fmt::Debug for ArgminAdapter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ArgminAdapter({:?})", self.method)
    }
}

impl ArgminAdapter {
    /// A new adapter (argmin starts at the first `ask`).
    pub fn new(method: Method, cfg: ArgminConfig) -> Result<Self, Error> {
        if !(cfg.t0 > 0.0 && cfg.t0.is_finite()) {
            return Err(Error::input("optimiser", "t0", "a positive temperature"));
        }
        if cfg.particles < 2 {
            return Err(Error::input("optimiser", "particles", "at least 2"));
        }
        if !(cfg.simplex > 0.0 && cfg.step > 0.0) {
            return Err(Error::input(
                "optimiser",
                "simplex/step",
                "positive fractions of the range",
            ));
        }
        Ok(ArgminAdapter {
            method,
            cfg,
            from_solver: None,
            to_solver: None,
            thread: None,
            asked: Vec::new(),
            best: Default::default(),
            finished: None,
        })
    }

    /// Why argmin stopped, once it has.
    pub fn finished(&self) -> Option<&str> {
        self.finished.as_deref()
    }

    fn start(&mut self, space: &DesignSpace) {
        let (ask_tx, ask_rx) = sync_channel::<ToRunner>(0);
        let (ans_tx, ans_rx) = sync_channel(0);
        let mut rng = Rng::new(self.cfg.seed);
        let start = random_point(&mut rng, space);
        let bridge = Bridge {
            space: space.clone(),
            ask: ask_tx.clone(),
            answer: Mutex::new(ans_rx),
            rng: Mutex::new(rng),
            cfg: self.cfg.clone(),
        };
        let (method, cfg) = (self.method, self.cfg.clone());
        let bounds: Vec<(f64, f64)> = space.variables().iter().map(Variable::bounds).collect();
        self.thread = Some(std::thread::spawn(move || {
            let why = match method {
                Method::SimulatedAnnealing => {
                    SimulatedAnnealing::new_with_rng(cfg.t0, Rng::stream(cfg.seed, 1)).and_then(
                        |s| {
                            Executor::new(bridge, s.with_reannealing_best(300))
                                .configure(|st| st.param(start).max_iters(cfg.max_iters))
                                .run()
                                .map(|r| format!("{}", r.state.termination_status))
                        },
                    )
                }
                Method::NelderMead => {
                    let mut simplex = vec![start.clone()];
                    for (i, (lo, hi)) in bounds.iter().enumerate() {
                        let mut v = start.clone();
                        let d = cfg.simplex * (hi - lo);
                        v[i] = if v[i] + d <= *hi { v[i] + d } else { v[i] - d };
                        simplex.push(v);
                    }
                    Executor::new(bridge, NelderMead::new(simplex))
                        .configure(|st| st.max_iters(cfg.max_iters))
                        .run()
                        .map(|r| format!("{}", r.state.termination_status))
                }
                Method::ParticleSwarm => {
                    let lo: Vec<f64> = bounds.iter().map(|b| b.0).collect();
                    let hi: Vec<f64> = bounds.iter().map(|b| b.1).collect();
                    let pso = ParticleSwarm::new((lo, hi), cfg.particles)
                        .with_rng_generator(Rng::stream(cfg.seed, 1));
                    Executor::new(bridge, pso)
                        .configure(|st| st.max_iters(cfg.max_iters))
                        .run()
                        .map(|r| format!("{}", r.state.termination_status))
                }
            };
            let _ = ask_tx.send(ToRunner::Done(match why {
                Ok(s) => s,
                Err(e) => e.to_string(),
            }));
        }));
        self.from_solver = Some(ask_rx);
        self.to_solver = Some(ans_tx);
    }
}

impl Drop for ArgminAdapter {
    fn drop(&mut self) {
        // Closing both channels makes argmin's next cost call fail.
        self.to_solver = None;
        self.from_solver = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Optimiser for ArgminAdapter {
    fn name(&self) -> &str {
        match self.method {
            Method::SimulatedAnnealing => "argmin_sa",
            Method::NelderMead => "nelder_mead",
            Method::ParticleSwarm => "particle_swarm",
        }
    }
    fn ask(&mut self, space: &DesignSpace) -> Vec<Vec<f64>> {
        if self.finished.is_some() {
            return Vec::new();
        }
        if self.thread.is_none() {
            self.start(space);
        }
        let msg = self.from_solver.as_ref().and_then(|r| r.recv().ok());
        match msg {
            Some(ToRunner::Ask(p)) => {
                self.asked = p;
                self.asked.clone()
            }
            Some(ToRunner::Done(why)) => {
                self.finished = Some(why);
                Vec::new()
            }
            None => {
                self.finished = Some("argmin's thread ended".into());
                Vec::new()
            }
        }
    }
    fn tell(&mut self, results: &[Told]) {
        self.best.tell(&self.asked, results);
        // A truncated batch (budget spent) is padded; the run stops next.
        let mut all: Outcomes = results.to_vec();
        all.resize(
            self.asked.len(),
            Err(EvaluationFailed("not evaluated".into())),
        );
        if let Some(tx) = &self.to_solver {
            let _ = tx.send(all);
        }
    }
    fn best(&self) -> Option<Point> {
        self.best.point()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bowl(method: Method) -> (f64, Vec<f64>) {
        let space = DesignSpace::with_variables(vec![
            Variable::float("a", -2.0, 2.0, None).unwrap(),
            Variable::float("b", -2.0, 2.0, None).unwrap(),
        ])
        .unwrap();
        let mut o = ArgminAdapter::new(method, ArgminConfig::default()).unwrap();
        let mut n = 0;
        while n < 600 {
            let pts = o.ask(&space);
            if pts.is_empty() {
                break;
            }
            n += pts.len();
            let r: Vec<_> = pts
                .iter()
                .map(|p| Ok(vec![(p[0] - 0.5).powi(2) + (p[1] + 0.25).powi(2)]))
                .collect();
            o.tell(&r);
        }
        let Point { x, values: f } = o.best().unwrap();
        (f[0], x)
    }

    #[test]
    fn every_argmin_solver_finds_a_bowl_minimum_and_is_deterministic() {
        for m in [
            Method::NelderMead,
            Method::ParticleSwarm,
            Method::SimulatedAnnealing,
        ] {
            let (f, x) = bowl(m);
            assert!(f < 2e-2, "{m:?}: {f} at {x:?}");
            assert_eq!(bowl(m).1, x, "{m:?} is not deterministic");
        }
    }
}
