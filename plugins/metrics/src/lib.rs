//! # handopt-metrics
//!
//! Built-in grasp-quality metrics. Each module opens with its definition.
//!
//! | file | metrics |
//! |---|---|
//! | `classic.rs` | `min_sv_g`, `isotropy`, `manip_volume`, `dist_singular`, `uniformity` |
//! | `diagnostics.rs` | `dim_e`, `dim_null_g` |

#![forbid(unsafe_code)]

pub mod classic;
pub mod diagnostics;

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
    ];
    for m in all {
        registry
            .add_metric(m, Provenance::BuiltIn("handopt-metrics"))
            .expect("built-in metric ids are unique");
    }
}
