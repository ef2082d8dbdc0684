//! The three extension points: hand models, quality metrics, optimisers.

use crate::Error;
use crate::design::{Design, DesignSpace};
use crate::grasp::{GraspSystem, Singularity};
use crate::params::MetricParams;
use serde::Serialize;
use serde_json::{Map, Value};

/// A hand that produces one [`GraspSystem`] per grasp for a given design.
pub trait HandModel: Send + Sync {
    /// Hand name.
    fn name(&self) -> &str;
    /// Names of the grasps it knows, in file order.
    fn grasps(&self) -> Vec<String>;
    /// Named design parameters with their current values.
    fn parameters(&self) -> Vec<(String, f64)>;
    /// The linearised grasp `grasp` for `design` (values override the file's).
    fn grasp_system(&self, grasp: &str, design: &Design) -> Result<GraspSystem, Error>;
}

/// Outcome of a metric: `ok`, or a named reason why the value is what it is
/// (e.g. `indeterminate`, `not_force_closure`, `low_rank`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricValue {
    /// The value (never NaN; 0 where the measure does not exist).
    pub value: f64,
    /// `ok` or the reason.
    pub status: String,
    /// Metric-specific details.
    pub details: Map<String, Value>,
}

impl MetricValue {
    /// A plain value.
    pub fn ok(value: f64) -> Self {
        Self {
            value,
            status: "ok".into(),
            details: Map::new(),
        }
    }

    /// Value 0 with the reason of a singular grasp.
    pub fn singular(s: &Singularity) -> Self {
        let mut details = Map::new();
        details.insert("reason".into(), Value::String(s.reason()));
        Self {
            value: 0.0,
            status: s.status().into(),
            details,
        }
    }

    /// Add a detail.
    pub fn detail(mut self, key: &str, value: impl Into<Value>) -> Self {
        self.details.insert(key.into(), value.into());
        self
    }
}

/// A grasp-quality measure: `GraspSystem` → value plus details.
pub trait QualityMetric: Send + Sync {
    /// Stable id (`pgr`, `q_eps`, ...).
    fn id(&self) -> &str;
    /// One line for `handopt plugins list`.
    fn description(&self) -> &str;
    /// Parameter keys ([`MetricParams::KEYS`]) that this metric reads.
    fn keys(&self) -> &[&str] {
        &[]
    }
    /// Evaluate. Singular grasps are `Ok` values with a status; `Err` is for
    /// misuse or a failure that is not an outcome.
    fn evaluate(&self, grasp: &GraspSystem, params: &MetricParams) -> Result<MetricValue, Error>;
}

/// Ask/tell optimiser over a [`DesignSpace`]: it proposes batches, the engine
/// evaluates them (in parallel) and tells the results back in proposal order.
pub trait Optimiser: Send {
    /// Solver name.
    fn name(&self) -> &str;
    /// Propose the next batch of points (empty when finished).
    fn ask(&mut self, space: &DesignSpace) -> Vec<Vec<f64>>;
    /// Results for the last batch, in the order asked: one objective vector per point.
    fn tell(&mut self, results: &[Result<Vec<f64>, String>]);
    /// Best point so far and its objective values.
    fn best(&self) -> Option<(Vec<f64>, Vec<f64>)>;
    /// For multi-objective optimisers: the non-dominated points found
    /// (point, objective values). Empty for single-objective ones.
    fn front(&self) -> Vec<(Vec<f64>, Vec<f64>)> {
        Vec::new()
    }
}
