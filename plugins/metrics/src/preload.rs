//! The pre-load solve as a typed contract: [`PreloadOptions`] in,
//! [`PreloadReport`] out. `handopt preload`, `handopt compare` and Rhai's
//! `preload()` (through the registry's JSON design tool [`preload_tool`])
//! all go through [`solve`].

use crate::unbalanced::{
    Aggregate, MIN_STEP_RAD, Preload, TorqueModel, solve_grid_observed, solve_qp,
};
use handopt_core::{Error, GraspSystem, short};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// How the pre-loads are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PreloadMethod {
    /// The exact convex problem (clarabel), rounded to the grid.
    Qp,
    /// The article's exhaustive grid search.
    Grid,
}

impl PreloadMethod {
    /// `qp` or `grid`.
    pub fn name(self) -> &'static str {
        match self {
            PreloadMethod::Qp => "qp",
            PreloadMethod::Grid => "grid",
        }
    }
}

impl std::str::FromStr for PreloadMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "qp" => Ok(PreloadMethod::Qp),
            "grid" => Ok(PreloadMethod::Grid),
            _ => Err(format!("qp or grid, got {s:?}")),
        }
    }
}

/// What to solve: method, aggregate over grasps, grid step (rad). Built
/// only by [`new`](Self::new), [`from_json`](Self::from_json) or
/// `default`: the step is always in range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreloadOptions {
    method: PreloadMethod,
    aggregate: Aggregate,
    step: f64,
}

impl Default for PreloadOptions {
    fn default() -> Self {
        Self {
            method: PreloadMethod::Qp,
            aggregate: Aggregate::L2,
            step: 0.01,
        }
    }
}

impl PreloadOptions {
    /// Options with a checked step (finite, [`MIN_STEP_RAD`] ≤ step ≤ 1).
    pub fn new(method: PreloadMethod, aggregate: Aggregate, step: f64) -> Result<Self, Error> {
        if !(step.is_finite() && (MIN_STEP_RAD..=1.0).contains(&step)) {
            return Err(Error::input(
                "preload",
                "step",
                format!(
                    "a step in rad, {MIN_STEP_RAD:e} ≤ step ≤ 1, got {}",
                    short(step)
                ),
            ));
        }
        Ok(Self {
            method,
            aggregate,
            step,
        })
    }

    /// The method.
    pub fn method(&self) -> PreloadMethod {
        self.method
    }

    /// How the grasps' torques combine.
    pub fn aggregate(&self) -> Aggregate {
        self.aggregate
    }

    /// The grid step (rad).
    pub fn step(&self) -> f64 {
        self.step
    }

    /// From the design tool's JSON map: `method`, `aggregate`, `step`
    /// (each optional; `grasps` is the caller's), unknown keys refused.
    pub fn from_json(opts: &Value) -> Result<Self, Error> {
        let d = Self::default();
        if let Some(o) = opts.as_object() {
            if let Some(k) = o
                .keys()
                .find(|k| !["method", "aggregate", "step", "grasps"].contains(&k.as_str()))
            {
                return Err(Error::input(
                    "preload",
                    k,
                    "one of method, aggregate, step, grasps",
                ));
            }
        }
        let text = |k: &str| -> Result<Option<&str>, Error> {
            match opts.get(k) {
                None | Some(Value::Null) => Ok(None),
                Some(Value::String(s)) => Ok(Some(s)),
                Some(v) => Err(Error::input("preload", k, format!("a string, got {v}"))),
            }
        };
        let method = match text("method")? {
            None => d.method,
            Some(s) => s
                .parse()
                .map_err(|e| Error::input("preload", "method", e))?,
        };
        let aggregate = match text("aggregate")? {
            None => d.aggregate,
            Some(s) => Aggregate::parse(s)
                .map_err(|e| Error::input("preload", "aggregate", format!("{e}, got {s:?}")))?,
        };
        let step = match opts.get("step") {
            None | Some(Value::Null) => d.step,
            Some(v) => v
                .as_f64()
                .ok_or_else(|| Error::input("preload", "step", format!("a number, got {v}")))?,
        };
        Self::new(method, aggregate, step)
    }
}

/// One grasp's share of the answer.
#[derive(Clone, Debug, Serialize)]
pub struct GraspTorque {
    pub grasp: String,
    /// q_g at the pre-loads found (N·m).
    pub unbalanced_torque: f64,
    /// The tendon tensions that achieve it (N).
    pub tensions: Vec<f64>,
}

/// The answer of `handopt preload --json` and Rhai's `preload()`.
#[derive(Clone, Debug, Serialize)]
pub struct PreloadReport {
    pub method: &'static str,
    pub aggregate: &'static str,
    /// Q at `theta0` (N·m).
    pub objective: f64,
    /// Q of the continuous optimum (the grid's own optimum for `grid`).
    pub objective_continuous: f64,
    /// θ0 per pre-load (rad), on the grid, by parameter (or joint) name.
    pub theta0: BTreeMap<String, f64>,
    pub theta0_continuous: BTreeMap<String, f64>,
    pub per_grasp: Vec<GraspTorque>,
    /// Points visited by the grid search (0 for `qp`).
    pub grid_points: u64,
    pub seconds: f64,
}

impl PreloadReport {
    fn of(m: &TorqueModel, p: &Preload, o: &PreloadOptions, seconds: f64) -> Self {
        let (mut theta0, mut cont) = (BTreeMap::new(), BTreeMap::new());
        for j in m.variables() {
            let name = m.names[j].clone().unwrap_or_else(|| m.joints[j].clone());
            theta0.insert(name.clone(), p.theta0[j]);
            cont.insert(name, p.continuous.0[j]);
        }
        let per_grasp = (0..m.grasps.len())
            .map(|g| {
                let t = m.grasp(g, &p.theta0);
                GraspTorque {
                    grasp: m.grasps[g].0.clone(),
                    unbalanced_torque: t.value,
                    tensions: t.tensions,
                }
            })
            .collect();
        Self {
            method: o.method.name(),
            aggregate: o.aggregate.name(),
            objective: p.objective,
            objective_continuous: p.continuous.1,
            theta0,
            theta0_continuous: cont,
            per_grasp,
            grid_points: p.grid_points,
            seconds,
        }
    }
}

/// The pre-loads of `grasps` (one hand, one design) that minimise the
/// aggregate unbalanced torque; `progress(done, total)` is called during a
/// grid search (grid points), from the calling thread.
pub fn solve(
    grasps: &[GraspSystem],
    o: &PreloadOptions,
    progress: &dyn Fn(u64, u64),
) -> Result<PreloadReport, Error> {
    let refs: Vec<&GraspSystem> = grasps.iter().collect();
    let m = TorqueModel::of(&refs)?;
    let t = std::time::Instant::now();
    let p = match o.method {
        PreloadMethod::Qp => solve_qp(&m, o.aggregate, o.step)?,
        PreloadMethod::Grid => solve_grid_observed(&m, o.aggregate, o.step, progress)?,
    };
    Ok(PreloadReport::of(&m, &p, o, t.elapsed().as_secs_f64()))
}

/// The `preload` design tool of the registry (JSON options in, the report
/// as JSON out; see [`PreloadOptions::from_json`]).
pub fn preload_tool(grasps: &[GraspSystem], opts: &Value) -> Result<Value, Error> {
    let o = PreloadOptions::from_json(opts)?;
    let r = solve(grasps, &o, &|_, _| {})?;
    Ok(serde_json::to_value(r).expect("a report serialises"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The step is checked however the options are built; there is no other way in.
    #[test]
    fn options_with_a_bad_step_cannot_be_built() {
        let o = PreloadOptions::new(PreloadMethod::Grid, Aggregate::Max, 0.02).unwrap();
        assert_eq!(
            (o.method(), o.aggregate(), o.step()),
            (PreloadMethod::Grid, Aggregate::Max, 0.02)
        );
        for step in [0.0, -0.01, 2.0, f64::NAN, f64::INFINITY, 1e-12] {
            let e = PreloadOptions::new(PreloadMethod::Qp, Aggregate::L2, step).unwrap_err();
            assert!(
                e.to_string().starts_with("preload: step: a step in rad"),
                "{e}"
            );
            // JSON has no NaN or infinity (serde_json writes null: the default).
            if step.is_finite() {
                assert!(
                    PreloadOptions::from_json(&json!({ "step": step })).is_err(),
                    "{step}"
                );
            }
        }
        assert_eq!(
            PreloadOptions::from_json(&json!({})).unwrap(),
            PreloadOptions::default()
        );
    }
}
