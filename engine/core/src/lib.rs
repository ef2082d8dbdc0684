//! # handopt-core
//!
//! The vocabulary of handopt, in one place. Data flows one way:
//!
//! ```text
//! hand file ─► HandModel + Design ─► GraspSystem (one per grasp) ─► QualityMetric
//!           ─► Objective (composed in Rhai) ─► Optimiser ─► report
//! ```
//!
//! - [`HandModel`] turns a hand description and a [`Design`] into
//!   [`GraspSystem`]s: the linearised compliant grasp (G, J, Kc, Kq, actuation).
//! - [`GraspSystem::analyse`] gives K, G_K^R and the internal-force basis E, or
//!   a [`Singularity`] with its reason; [`fge::solve`] solves the full
//!   fundamental grasp equation.
//! - [`QualityMetric`] scores a grasp ([`MetricValue`]: value, status, details).
//! - [`Optimiser`] proposes designs from a [`DesignSpace`] (ask/tell on batches)
//!   to minimise an [`Objective`].
//! - [`Registry`] maps ids to metrics, hand loaders and optimisers.
//! - [`input`] reads a file once and finds its schema (each hand model owns
//!   its file formats); [`Error`] is for bad input and I/O.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod design;
mod error;
pub mod fge;
mod grasp;
pub mod input;
pub mod linalg;
pub mod params;
mod registry;
pub mod stats;
mod traits;

pub use design::{Budget, Design, DesignSpace, Domain, Objective, Scored, Variable};
pub use error::{Error, OPTIONS, Problem, short};
pub use grasp::{
    Actuation, Compliance, Contact, E_RTOL, GKG_RCOND_MIN, GraspParts, GraspSystem, JointState,
    LengthUnit, PRELOAD_BOUNDS, Singularity, analyse_with, internal_force_basis, tangent_basis,
};
pub use params::{ContactModel, Key, MetricParams, ParamKey};
pub use registry::{
    Capabilities, GraspTool, HandLoader, HandTool, MetricEntry, OptimiserFactory, Provenance,
    Registry,
};
pub use traits::{
    EvaluationFailed, HandModel, MetricStatus, MetricValue, Optimiser, Point, QualityMetric, Told,
};

/// handopt's version, for manifests and plugin checks.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub use nalgebra;
