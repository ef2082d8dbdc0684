//! # handopt-optim
//!
//! Optimisers behind the core `Optimiser` trait (ask/tell on batches) and the
//! runner that evaluates batches in parallel (docs/design.md §6).
//!
//! | file | what |
//! |---|---|
//! | `argmin_adapter.rs` | argmin's simulated annealing, Nelder–Mead and particle swarm through one adapter |
//! | `rng.rs` | the deterministic generator every optimiser uses |
//! | `sa.rs` | simulated annealing (Metropolis, reannealing, lattice moves) |
//! | `grid.rs` | exhaustive grid search with a size check |
//! | `nsga2.rs` | NSGA-II, a Pareto front of several objectives |
//! | `sample.rs` | uniform random sampling (`random_sample`) |
//! | `lhs.rs` | Latin hypercube sampling (`latin_hypercube`): one design per stratum of every variable |
//! | `sweep.rs` | one-at-a-time sweeps around a design (sensitivity) |
//! | `runner.rs` | the executor: parallel batches, cache, budget, observers, resume by replay |
//! | `rundir.rs` | the run directory (`handopt-run/1`): manifest, trace, report, lock |
//! | `shard.rs` | [`Shard`]: K of N, the one way work is split between processes |

#![forbid(unsafe_code)]

pub mod argmin_adapter;
pub mod grid;
pub mod lhs;
pub mod nsga2;
pub mod rng;
pub mod rundir;
pub mod runner;
pub mod sa;
pub mod sample;
pub mod shard;
pub mod sweep;

pub use shard::Shard;

use handopt_core::{Capabilities, DesignSpace, Error, Optimiser, Point, Registry, Told};
use serde_json::Value;

/// The best point told so far of a single-objective optimiser: the lowest
/// finite first value (the grid, sweep, sampler and argmin adapter keep it
/// alike).
#[derive(Clone, Debug, Default)]
pub(crate) struct Incumbent(Option<(Vec<f64>, f64)>);

impl Incumbent {
    /// Offer the results of the points asked, in order.
    pub(crate) fn tell(&mut self, asked: &[Vec<f64>], results: &[Told]) {
        for (x, r) in asked.iter().zip(results) {
            if let Some(&f) = r.as_ref().ok().and_then(|v| v.first()) {
                if f.is_finite() && self.0.as_ref().is_none_or(|b| f < b.1) {
                    self.0 = Some((x.clone(), f));
                }
            }
        }
    }

    /// The best point and its value.
    pub(crate) fn point(&self) -> Option<Point> {
        self.0.as_ref().map(|(x, f)| Point {
            x: x.clone(),
            values: vec![*f],
        })
    }
}

fn config<T: serde::de::DeserializeOwned>(name: &str, v: &Value) -> Result<T, Error> {
    serde_json::from_value(v.clone())
        .map_err(|e| Error::input("optimiser", name, format!("bad configuration: {e}")))
}

fn make_sa(v: &Value, _: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(sa::SimulatedAnnealing::new(config(
        "simulated_annealing",
        v,
    )?)?))
}

fn make_nsga2(v: &Value, _: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(nsga2::Nsga2::new(config("nsga2", v)?)?))
}

fn make_sweep(v: &Value, space: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(sweep::Sweep::new(config("sweep", v)?, space)?))
}

fn make_argmin(
    method: argmin_adapter::Method,
    name: &str,
    v: &Value,
) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(argmin_adapter::ArgminAdapter::new(
        method,
        config(name, v)?,
    )?))
}

fn make_sample(v: &Value, _: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(sample::Sample::new(config("random_sample", v)?)?))
}

fn make_lhs(v: &Value, space: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(lhs::Lhs::new(
        config("latin_hypercube", v)?,
        space,
    )?))
}

fn make_grid(v: &Value, space: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(grid::Grid::new(config("grid", v)?, space)?))
}

/// Register every optimiser.
pub fn register(r: &mut Registry) {
    r.add_optimiser("simulated_annealing", make_sa);
    let fixed = Capabilities {
        shardable: true,
        sweep: false,
    };
    r.add_optimiser_with("grid", make_grid, fixed);
    r.add_optimiser_with("latin_hypercube", make_lhs, fixed);
    r.add_optimiser("nsga2", make_nsga2);
    r.add_optimiser("random_sample", make_sample);
    r.add_optimiser_with(
        "sweep",
        make_sweep,
        Capabilities {
            sweep: true,
            ..fixed
        },
    );
    r.add_optimiser("argmin_sa", |v, _| {
        make_argmin(argmin_adapter::Method::SimulatedAnnealing, "argmin_sa", v)
    });
    r.add_optimiser("nelder_mead", |v, _| {
        make_argmin(argmin_adapter::Method::NelderMead, "nelder_mead", v)
    });
    r.add_optimiser("particle_swarm", |v, _| {
        make_argmin(argmin_adapter::Method::ParticleSwarm, "particle_swarm", v)
    });
}
