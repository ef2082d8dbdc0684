//! Classic measures expected by SynGrasp users (docs/design.md §4.4), computed on
//! dimensionless matrices so that they do not depend on the length unit:
//! the torque rows of G are divided by the torque scale ρ.
//!
//! - `min_sv_g`: σ_min(Ĝ), Ĝ = diag(I, I/ρ) G (SynGrasp `SGminSVG` on Ĝ).
//! - `isotropy`: σ_min(Ĝ) / σ_max(Ĝ) (`SGgraspIsotropyIndex`).
//! - `manip_volume`: volume of the manipulability ellipsoid of the object,
//!   ∏ σ_i(H) over the r = rank(H) non-zero singular values of
//!   H = diag(I, ρ I)(Gᵀ)⁺ J T_a, object twists per unit active input, with
//!   rotations scaled by ρ to lengths (`SGmanipEllipsoid`). Unit: length^r.
//! - `dist_singular`: σ_min of the dimensionless hand–object Jacobian
//!   Ĥ = (Ĝᵀ)⁺ J / ρ (object twist [v/ρ; ω] per joint radian) over its
//!   min(6, nq) singular values (`SGdistSingularConfiguration`).
//! - `uniformity`: σ_min(Ĥ) / σ_max(Ĥ) (`SGunifTransf`).

use handopt_core::linalg::{pinv, rank, singular_values};
use handopt_core::{ContactModel, Error, GraspSystem, MetricParams, MetricValue, QualityMetric};
use nalgebra::DMatrix;

fn g_hat(g: &GraspSystem) -> DMatrix<f64> {
    let mut gh = g.g.clone();
    let rho = if g.torque_scale > 0.0 {
        g.torque_scale
    } else {
        1.0
    };
    for r in 3..6 {
        gh.row_mut(r).scale_mut(1.0 / rho);
    }
    gh
}

fn h_hat(g: &GraspSystem) -> DMatrix<f64> {
    let rho = if g.torque_scale > 0.0 {
        g.torque_scale
    } else {
        1.0
    };
    pinv(&g_hat(g).transpose()) * &g.j / rho
}

/// Which classic measure.
#[derive(Clone, Copy, Debug)]
pub enum Classic {
    /// σ_min(Ĝ)
    MinSvG,
    /// σ_min / σ_max of Ĝ
    Isotropy,
    /// manipulability-ellipsoid volume
    ManipVolume,
    /// σ_min of Ĥ
    DistSingular,
    /// σ_min / σ_max of Ĥ
    Uniformity,
}

impl QualityMetric for Classic {
    fn id(&self) -> &str {
        match self {
            Classic::MinSvG => "min_sv_g",
            Classic::Isotropy => "isotropy",
            Classic::ManipVolume => "manip_volume",
            Classic::DistSingular => "dist_singular",
            Classic::Uniformity => "uniformity",
        }
    }

    fn description(&self) -> &str {
        match self {
            Classic::MinSvG => "smallest singular value of G (torque rows over the torque scale)",
            Classic::Isotropy => "grasp isotropy: σ_min / σ_max of the normalised G",
            Classic::ManipVolume => {
                "volume of the object manipulability ellipsoid per unit active input"
            }
            Classic::DistSingular => {
                "distance from singular configurations: σ_min of the hand–object Jacobian"
            }
            Classic::Uniformity => {
                "uniformity of transformation: σ_min / σ_max of the hand–object Jacobian"
            }
        }
    }

    fn evaluate(&self, g: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        // G and J here are the hard-finger model's (three rows per contact).
        if let Some(why) = ContactModel::hard_only(p, self.id())? {
            return Ok(MetricValue::refused(why));
        }
        let rho = g.torque_scale;
        let v = match self {
            Classic::MinSvG | Classic::Isotropy => {
                let s = singular_values(&g_hat(g));
                let (mx, mn) = (
                    s.first().copied().unwrap_or(0.0),
                    if s.len() >= 6 { s[5] } else { 0.0 },
                );
                let v = if matches!(self, Classic::MinSvG) {
                    mn
                } else if mx > 0.0 {
                    mn / mx
                } else {
                    0.0
                };
                let mut m = MetricValue::ok(v)
                    .detail("torque_scale", rho)
                    .detail("singular_values", s);
                if rank(&g.g) < 6 {
                    m.status = handopt_core::MetricStatus::LowRank;
                }
                m
            }
            Classic::ManipVolume => {
                let ta = match g.actuation.active_map() {
                    Ok(t) => t,
                    Err(s) => return Ok(MetricValue::singular(&s)),
                };
                let mut h = pinv(&g.g.transpose()) * &g.j * ta;
                for r in 3..6 {
                    h.row_mut(r).scale_mut(rho);
                }
                let r = rank(&h);
                let s = singular_values(&h);
                let vol: f64 = s.iter().take(r).product();
                MetricValue::ok(if r == 0 { 0.0 } else { vol })
                    .detail("rank", r)
                    .detail("singular_values", s)
                    .detail("torque_scale", rho)
            }
            Classic::DistSingular | Classic::Uniformity => {
                let h = h_hat(g);
                let s = singular_values(&h);
                let n = s.len().min(6);
                let (mx, mn) = (
                    s.first().copied().unwrap_or(0.0),
                    if n > 0 { s[n - 1] } else { 0.0 },
                );
                let v = if matches!(self, Classic::DistSingular) {
                    mn
                } else if mx > 0.0 {
                    mn / mx
                } else {
                    0.0
                };
                MetricValue::ok(v)
                    .detail("singular_values", s)
                    .detail("torque_scale", rho)
            }
        };
        Ok(v)
    }
}
