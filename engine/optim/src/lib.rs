//! # handopt-optim
//!
//! Optimisers behind the core `Optimiser` trait (ask/tell on batches) and the
//! runner that evaluates batches in parallel (DESIGN 6).
//!
//! | file | what |
//! |---|---|
//! | `rng.rs` | the deterministic generator every optimiser uses |
//! | `sa.rs` | simulated annealing (Metropolis, reannealing, lattice moves) |
//! | `grid.rs` | exhaustive grid search with a size check |
//! | `runner.rs` | parallel batches, cache, budget, resume by replay |

#![forbid(unsafe_code)]

pub mod grid;
pub mod rng;
pub mod runner;
pub mod sa;

use handopt_core::{DesignSpace, Error, Optimiser, Registry};
use serde_json::Value;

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

fn make_grid(v: &Value, space: &DesignSpace) -> Result<Box<dyn Optimiser>, Error> {
    Ok(Box::new(grid::Grid::new(config("grid", v)?, space)?))
}

/// Register every optimiser.
pub fn register(r: &mut Registry) {
    r.add_optimiser("simulated_annealing", make_sa);
    r.add_optimiser("grid", make_grid);
}
