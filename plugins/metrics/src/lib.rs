//! # handopt-metrics
//!
//! Built-in grasp-quality metrics. Each module opens with its definition.
//!
//! | file | metrics |
//! |---|---|
//! | `classic.rs` | `min_sv_g`, `isotropy`, `manip_volume`, `dist_singular`, `uniformity` |
//! | `diagnostics.rs` | `dim_e`, `dim_null_g` |
//! | `barrier.rs` | the PCR/PGR cost V and its Newton minimiser |
//! | `robustness.rs` | `pcr`, `pgr` (exact and heuristic searches, two modes) |
//! | `margin.rs` | `pcr_margin`, `pgr_margin` (SOCPs with clarabel) |
//! | `wrench.rs` | primitive wrenches, `force_closure` (LP with clarabel) |
//! | `hull.rs` | six-dimensional convex hulls: expanding polytope and quickhull |
//! | `conic.rs` | the one clarabel call: named tolerances, status → result |
//! | `nnls.rs` | Lawson–Hanson non-negative least squares with free variables |
//! | `unbalanced.rs` | `unbalanced_torque`, the pre-load solvers (convex QP/SOCP, exhaustive grid) |
//! | `gws.rs` | `q_eps`, `gws_volume` (L1 and L∞ wrench spaces) |

#![forbid(unsafe_code)]

pub mod barrier;
pub mod classic;
pub mod conic;
pub mod diagnostics;
pub mod gws;
pub mod hull;
pub mod keys;
pub mod lp;
pub mod margin;
pub mod nnls;
pub mod preload;
pub mod robustness;
pub mod unbalanced;
pub mod wrench;

use handopt_core::{Provenance, QualityMetric, Registry};
use std::sync::Arc;

/// Register every built-in metric.
pub fn register(registry: &mut Registry) {
    use classic::Classic::*;
    use diagnostics::Diagnostic::*;
    let all: Vec<Arc<dyn QualityMetric>> = vec![
        Arc::new(MinSvG),
        Arc::new(Isotropy),
        Arc::new(ManipVolume),
        Arc::new(DistSingular),
        Arc::new(Uniformity),
        Arc::new(DimE),
        Arc::new(DimNullG),
        Arc::new(robustness::Pcr::default()),
        Arc::new(robustness::Pgr),
        Arc::new(margin::PcrMargin),
        Arc::new(margin::PgrMargin::default()),
        Arc::new(wrench::ForceClosure),
        Arc::new(gws::QEps),
        Arc::new(gws::GwsVolume),
        Arc::new(unbalanced::UnbalancedTorque),
    ];
    for m in all {
        registry
            .add_metric(m, Provenance::BuiltIn("handopt-metrics"))
            .expect("built-in metric ids are unique");
    }
    registry.add_tool("preload", preload::preload_tool);
}
