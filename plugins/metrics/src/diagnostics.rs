//! Model diagnostics: dim E (controllable internal forces), dim N(G), ranks.

use handopt_core::linalg::rank;
use handopt_core::{
    ContactModel, Error, GraspSystem, MetricParams, MetricValue, QualityMetric, Singularity,
};

/// `dim_e` or `dim_null_g`.
#[derive(Clone, Copy, Debug)]
pub enum Diagnostic {
    /// dim E: the controllable internal forces.
    DimE,
    /// dim N(G): all internal forces.
    DimNullG,
}

impl QualityMetric for Diagnostic {
    fn id(&self) -> &str {
        match self {
            Diagnostic::DimE => "dim_e",
            Diagnostic::DimNullG => "dim_null_g",
        }
    }

    fn description(&self) -> &str {
        match self {
            Diagnostic::DimE => "dimension of the controllable internal forces E",
            Diagnostic::DimNullG => "dimension of the null space of G (all internal forces)",
        }
    }

    fn evaluate(&self, g: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        if let Some(why) = ContactModel::hard_only(p, self.id())? {
            return Ok(MetricValue::refused(why));
        }
        let n = 3 * g.n_contacts();
        let rank_g = rank(&g.g);
        let rank_j = rank(&g.j);
        let base = |v: f64| {
            MetricValue::ok(v)
                .detail("rank_g", rank_g)
                .detail("rank_j", rank_j)
                .detail("dim_null_g", n - rank_g)
                .detail("dim_null_jt", n - rank_j.min(n))
                .detail("n_contacts", g.n_contacts())
                .detail("n_joints", g.n_joints())
                .detail("n_inputs", g.actuation.n_active())
        };
        Ok(match self {
            Diagnostic::DimNullG => base((n - rank_g) as f64),
            Diagnostic::DimE => match g.analyse() {
                Ok(c) => {
                    let mut m = base(c.e.ncols() as f64);
                    let mut notes: Vec<String> =
                        c.notes.iter().map(|s| s.status().to_string()).collect();
                    if rank_j < n {
                        notes.push(
                            Singularity::Defective {
                                dim_null_jt: n - rank_j,
                            }
                            .status()
                            .to_string(),
                        );
                    }
                    m = m.detail("notes", notes);
                    m
                }
                Err(s) => {
                    let mut m = base(0.0);
                    m.status = s.status();
                    m.detail("reason", s.reason())
                }
            },
        })
    }
}
