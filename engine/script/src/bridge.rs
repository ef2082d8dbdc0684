//! The Rhai bridge: the modules a `.rhai` study sees and the host side that
//! runs its objective (docs/design.md §6–7; docs/studies.md, "Writing a study").
//!
//! A script builds a design space and hands `study(#{...})` its objective
//! function's name, the optimiser and anything the objective needs
//! (`context`). The host compiles the script once, runs its top level once
//! to collect the study, then calls the objective `fn objective(d, ctx)` per
//! design with `d` the design as a map of variable → number. The objective
//! returns a number, an array of numbers (several objectives), or a map
//! `#{ value: …, report: #{…} }` whose report is kept with the evaluation.
//!
//! Modules (one `rhai::Module` per topic, registered globally, so every
//! function is called unqualified; declared for editors in
//! `scripts/handopt.d.rhai`, listed by `handopt script-functions`), one
//! file per topic in `bridge/`:
//! - `hands.rs`: `load_hand(path)`, `load_design(path)`, `h.name`, `h.grasps()`;
//! - `metrics.rs`: `metric(h, grasp, id, design[, params])` through the one
//!   registry, the design tools (`preload`) and hand tools (`simulate`);
//! - `statistics.rs`: `mean`, `std` (population), `cv` (std/mean), `min_of`,
//!   `max_of`, `sum_of`, `weighted_sum(xs, ws)`, `normalise(x, lo, hi)`,
//!   `spearman(xs, ys)`, `spearman_ci(xs, ys, resamples, seed)`;
//! - `space.rs`: `design_space()`, `s.integer(name, lo, hi, step)`,
//!   `s.float(name, lo, hi)`, `s.float(name, lo, hi, step)`,
//!   `s.choice(name, values)`;
//! - `optimisers.rs`: one constructor per registered optimiser
//!   (`simulated_annealing(#{…})`, `grid`, `nsga2`, `sweep`, `random_sample`, …)
//!   and `optimiser(name, #{…})`;
//! - `declare.rs`: `study(#{…})` and `compare(#{…})`;
//! - `topic.rs`: `Topic`, the module builder the others use.
//!
//! Besides the topics: `types.rs` (what a script declares: [`Study`],
//! [`Stage`], [`Comparison`], and what a call returns), `runtime.rs` (the
//! compiled [`Script`]: load, score, finish) and, in `declare.rs`, how
//! `study(#{…})` and `compare(#{…})` are read. This file: the value
//! conversions they share.
//!
//! Files: `load_hand` reads only below the script's directory or the
//! project root (the nearest ancestor with `.git` or a workspace `Cargo.toml`).

mod declare;
mod hands;
mod metrics;
mod optimisers;
mod runtime;
mod space;
mod statistics;
mod topic;
mod types;

use topic::Topic;

use runtime::*;
pub use runtime::{Script, signatures};
pub use types::{
    Comparison, Evaluated, HandRef, OptimiserSpec, ScoreError, SpaceRef, Stage, Study,
};

use crate::{engine, render};
use handopt_core::{Budget, Design, DesignSpace, HandModel, Registry, Scored, Variable};
use rhai::{
    AST, Array, CallFnOptions, Dynamic, Engine, EvalAltResult, Map, Module, Position, Scope,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

type Rhai<T> = Result<T, Box<EvalAltResult>>;

fn err<T>(msg: impl Into<String>) -> Rhai<T> {
    Err(msg.into().into())
}

fn number(d: &Dynamic) -> Option<f64> {
    d.as_float()
        .ok()
        .or_else(|| d.as_int().ok().map(|i| i as f64))
}

fn numbers(xs: &Array, what: &str) -> Rhai<Vec<f64>> {
    xs.iter()
        .map(|x| {
            number(x).ok_or_else(|| {
                format!("{what}: expected numbers, found a {}", x.type_name()).into()
            })
        })
        .collect()
}

/// A Rhai value as JSON (maps, arrays, numbers, strings, booleans, unit).
pub fn to_json(d: &Dynamic) -> Value {
    if let Ok(i) = d.as_int() {
        return Value::from(i);
    }
    if let Some(x) = number(d) {
        return serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
    }
    if let Ok(b) = d.as_bool() {
        return Value::Bool(b);
    }
    if d.is_unit() {
        return Value::Null;
    }
    if let Some(a) = d.read_lock::<Array>() {
        return Value::Array(a.iter().map(to_json).collect());
    }
    if let Some(m) = d.read_lock::<Map>() {
        return Value::Object(m.iter().map(|(k, v)| (k.to_string(), to_json(v))).collect());
    }
    if let Ok(s) = d.clone().into_immutable_string() {
        return Value::String(s.to_string());
    }
    Value::String(d.to_string())
}

/// JSON as a Rhai value (objects become maps, numbers floats or integers).
pub fn from_json(v: &Value) -> Dynamic {
    match v {
        Value::Null => Dynamic::UNIT,
        Value::Bool(b) => Dynamic::from_bool(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) if n.is_i64() => Dynamic::from_int(i),
            _ => Dynamic::from_float(n.as_f64().unwrap_or(0.0)),
        },
        Value::String(s) => Dynamic::from(s.clone()),
        Value::Array(a) => Dynamic::from_array(a.iter().map(from_json).collect()),
        Value::Object(o) => {
            let m: Map = o.iter().map(|(k, v)| (k.into(), from_json(v))).collect();
            Dynamic::from_map(m)
        }
    }
}

fn design_of(map: &Map) -> Rhai<Design> {
    let mut d = Design::new();
    for (k, v) in map {
        let x = number(v).ok_or_else(|| {
            format!(
                "design key '{k}': expected a number, found a {}",
                v.type_name()
            )
        })?;
        d = d.with(k.to_string(), x);
    }
    Ok(d)
}

fn design_map(d: &Design) -> Map {
    d.0.iter()
        .map(|(k, v)| (k.as_str().into(), Dynamic::from_float(*v)))
        .collect()
}

fn push(s: &mut SpaceRef, v: Result<Variable, String>) -> Rhai<()> {
    s.0.push(v.or_else(err)?).or_else(err)
}
