//! The three extension points: hand models, quality metrics, optimisers.

use crate::Error;
use crate::design::{Design, DesignSpace};
use crate::grasp::{GraspSystem, Singularity};
use crate::params::{MetricParams, ParamKey};
use serde::{Deserialize, Serialize};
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

/// What a metric's value means: `ok`, or the reason why the value is what it
/// is. Serialised as the snake-case names reports have always used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum MetricStatus {
    /// A value of the measure.
    Ok,
    /// rank G < 6: the contacts cannot balance every wrench.
    Indeterminate,
    /// dim N(Jᵀ) > 0 (a note: the value is still computed).
    Defective,
    /// G K Gᵀ is singular.
    GkgSingular,
    /// dim E = 0: no controllable internal force.
    NoInternalForce,
    /// The actuation compliance cannot be formed.
    SingularActuation,
    /// No internal force keeps every contact constraint (margin < 0).
    Infeasible,
    /// No contact-state combination of the search is admissible.
    NoAdmissibleCombination,
    /// An iterative solver stopped before its tolerance.
    NotConverged,
    /// The wrenches span fewer than six dimensions.
    LowRank,
    /// No contacts.
    Empty,
    /// The hull is flat (zero volume).
    Flat,
    /// The computation was refused as too large (the details say why).
    Refused,
    /// The hull could not be built.
    HullFailed,
}

impl MetricStatus {
    /// The name in reports (`ok`, `low_rank`, ...).
    pub fn as_str(self) -> &'static str {
        use MetricStatus::*;
        match self {
            Ok => "ok",
            Indeterminate => "indeterminate",
            Defective => "defective",
            GkgSingular => "gkg_singular",
            NoInternalForce => "no_internal_force",
            SingularActuation => "singular_actuation",
            Infeasible => "infeasible",
            NoAdmissibleCombination => "no_admissible_combination",
            NotConverged => "not_converged",
            LowRank => "low_rank",
            Empty => "empty",
            Flat => "flat",
            Refused => "refused",
            HullFailed => "hull_failed",
        }
    }
}

impl std::fmt::Display for MetricStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Outcome of a metric: the value, what it means, and details.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricValue {
    /// The value (never NaN; 0 where the measure does not exist).
    pub value: f64,
    /// `ok` or the reason.
    pub status: MetricStatus,
    /// Metric-specific details.
    pub details: Map<String, Value>,
}

impl MetricValue {
    /// A plain value.
    pub fn ok(value: f64) -> Self {
        Self {
            value,
            status: MetricStatus::Ok,
            details: Map::new(),
        }
    }

    /// Value 0 with the reason of a singular grasp.
    pub fn singular(s: &Singularity) -> Self {
        let mut details = Map::new();
        details.insert("reason".into(), Value::String(s.reason()));
        Self {
            value: 0.0,
            status: s.status(),
            details,
        }
    }

    /// Value 0, status `refused`, with the reason (too large to compute;
    /// the reason says how to allow it).
    pub fn refused(reason: impl Into<String>) -> Self {
        let mut details = Map::new();
        details.insert("reason".into(), Value::String(reason.into()));
        Self {
            value: 0.0,
            status: MetricStatus::Refused,
            details,
        }
    }

    /// Why the value is not a plain value (set by [`singular`](Self::singular)
    /// and [`refused`](Self::refused); the `reason` of the details in JSON).
    /// Readers ask this rather than fetching the detail by name.
    pub fn reason(&self) -> Option<&str> {
        self.details.get("reason").and_then(Value::as_str)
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
    /// The parameter keys this metric reads (shared physics keys included);
    /// `--set` and scripts may set only these.
    fn keys(&self) -> &[&'static dyn ParamKey] {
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
    /// Results for the last batch, in the order asked: one objective vector
    /// per point, or why the point has none.
    fn tell(&mut self, results: &[Told]);
    /// Best point so far and its objective values.
    fn best(&self) -> Option<Point>;
    /// For multi-objective optimisers: the non-dominated points found.
    /// Empty for single-objective ones.
    fn front(&self) -> Vec<Point> {
        Vec::new()
    }
}

/// A point of the design space (the optimiser's coordinates) and its
/// objective values.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The point.
    pub x: Vec<f64>,
    /// Its objective values (the first is minimised by single-objective solvers).
    pub values: Vec<f64>,
}

/// Why an evaluation gave no objective values: the objective's message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EvaluationFailed(pub String);

impl std::fmt::Display for EvaluationFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// What an optimiser is told of one point.
pub type Told = Result<Vec<f64>, EvaluationFailed>;
