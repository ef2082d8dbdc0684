//! The linearised grasp (docs/design.md §3) and its compliant analysis.
//!
//! A [`GraspSystem`] holds, in world coordinates and consistent units:
//! the grasp matrix `G` (6 × 3nc, `G_i = [I₃; [p_i − o]×]`), the hand Jacobian
//! `J` (3nc × nq), the contact stiffness `Kc`, the structural joint compliance
//! `Cq = Kq⁻¹` (zero for rigid joints) and the [`Actuation`].
//!
//! The compliance seen at the contacts is
//! `C = Kc⁻¹ + J (Cq + Ca) Jᵀ`, `K = C⁻¹`, where the actuation compliance is
//! `Ca = S Kz⁻¹ Sᵀ` (synergy form) or `Ca = K_hand⁻¹`, `K_hand = K_s + R K_t Rᵀ`
//! (tendon form). Then `G_K^R = K Gᵀ (G K Gᵀ)⁻¹`, an external wrench `δw`
//! changes the contact forces by `δλ = −G_K^R δw`, and the controllable
//! internal forces are the range of `(I − G_K^R G) K J T_a`, with
//! `T_a = S_a` (active synergy columns) or `T_a = K_hand⁻¹ R K_t`.
//! [`Compliance::e`] is an orthonormal basis of that range.

use crate::linalg;
use crate::params::MetricParams;
use nalgebra::{DMatrix, Vector3};
use serde::Serialize;

/// Relative SVD tolerance for the internal-force basis E.
pub const E_RTOL: f64 = 1e-8;
/// G K Gᵀ counts as singular below this reciprocal condition number.
pub const GKG_RCOND_MIN: f64 = 1e-13;

/// Length unit of the numbers in a grasp. Metrics are unit-consistent; only
/// the declared unit changes (forces are always N).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// metres (hand files are always SI)
    M,
    /// millimetres (SynGrasp's unit)
    Mm,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Mm => 1e-3,
        }
    }
}

/// One contact: point, inward unit normal (pointing into the object), and where it sits.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// Label for reports (`index_dip@0.5`, `palm`, `c3` ...).
    pub label: String,
    /// Contact point (world frame).
    pub point: Vector3<f64>,
    /// Inward unit normal (into the object).
    pub normal: Vector3<f64>,
}

impl Contact {
    /// A right-handed tangent basis (t1, t2) with t1 × t2 = n, chosen
    /// deterministically from the normal.
    pub fn tangents(&self) -> (Vector3<f64>, Vector3<f64>) {
        tangent_basis(&self.normal)
    }
}

/// Deterministic tangent basis of a unit normal (the convention of
/// `reference/qeps/`): a = e_x if |n_x| ≤ 0.9 else e_y,
/// t1 = normalize(a − (a·n) n), t2 = n × t1.
pub fn tangent_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() <= 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = (a - n * n.dot(&a)).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

/// How the joints are driven (docs/design.md §3.2).
#[derive(Clone, Debug, PartialEq)]
pub enum Actuation {
    /// δq_r = S δz, synergy stiffness Kz; `active` lists the actuated columns.
    Synergy {
        /// nq × nz synergy matrix.
        s: DMatrix<f64>,
        /// nz × nz synergy stiffness.
        kz: DMatrix<f64>,
        /// Indices of active (actuated) columns of S.
        active: Vec<usize>,
    },
    /// Tendons (or direct drives) with moment arms R, actuator stiffnesses K_t
    /// and joint springs K_s: K_hand = K_s + R K_t Rᵀ.
    Tendon {
        /// nq × na moment-arm matrix.
        r: DMatrix<f64>,
        /// Actuator stiffnesses (na).
        kt: Vec<f64>,
        /// Joint spring stiffnesses (nq), ≥ 0.
        ks: Vec<f64>,
    },
}

impl Actuation {
    /// Number of active inputs.
    pub fn n_active(&self) -> usize {
        match self {
            Actuation::Synergy { active, .. } => active.len(),
            Actuation::Tendon { r, .. } => r.ncols(),
        }
    }

    /// K_hand = K_s + R K_t Rᵀ (tendon form only).
    pub fn k_hand(&self) -> Option<DMatrix<f64>> {
        match self {
            Actuation::Tendon { r, kt, ks } => {
                let kt_m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(kt));
                let ks_m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(ks));
                Some(ks_m + r * kt_m * r.transpose())
            }
            Actuation::Synergy { .. } => None,
        }
    }

    /// Joint-space compliance of the actuation: S Kz⁻¹ Sᵀ or K_hand⁻¹.
    pub fn compliance(&self) -> Result<DMatrix<f64>, Singularity> {
        match self {
            Actuation::Synergy { s, kz, .. } => {
                let kz_inv = linalg::inverse(kz).ok_or(Singularity::SingularActuation {
                    reason: "the synergy stiffness Kz is singular".into(),
                })?;
                Ok(s * kz_inv * s.transpose())
            }
            Actuation::Tendon { .. } => {
                let kh = self.k_hand().expect("tendon form");
                linalg::spd_inverse(&kh).ok_or(Singularity::SingularActuation {
                    reason: "K_hand = K_s + R K_t Rᵀ is singular: some joint has neither a \
                             spring nor a tendon"
                        .into(),
                })
            }
        }
    }

    /// Map from active inputs to free-hand joint displacements:
    /// S_a (synergy form) or K_hand⁻¹ R K_t (tendon form).
    pub fn active_map(&self) -> Result<DMatrix<f64>, Singularity> {
        match self {
            Actuation::Synergy { s, active, .. } => {
                let mut m = DMatrix::zeros(s.nrows(), active.len());
                for (c, &a) in active.iter().enumerate() {
                    m.set_column(c, &s.column(a));
                }
                Ok(m)
            }
            Actuation::Tendon { r, kt, .. } => {
                let kh_inv = self.compliance()?;
                let kt_m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(kt));
                Ok(kh_inv * r * kt_m)
            }
        }
    }
}

/// The parts of a linearised grasp, as a hand model assembles them; a
/// [`GraspSystem`] is made of parts that agree ([`GraspSystem::new`]).
#[derive(Clone, Debug)]
pub struct GraspParts {
    /// Grasp name.
    pub name: String,
    /// Contacts in order; force vectors stack [λ₁; λ₂; …].
    pub contacts: Vec<Contact>,
    /// Object reference point o.
    pub object_center: Vector3<f64>,
    /// Torque scale ρ (object's largest distance from o to its surface).
    pub torque_scale: f64,
    /// 6 × 3nc grasp matrix.
    pub g: DMatrix<f64>,
    /// 3nc × nq hand Jacobian.
    pub j: DMatrix<f64>,
    /// 3nc × 3nc contact stiffness.
    pub kc: DMatrix<f64>,
    /// nq × nq structural joint compliance Kq⁻¹ (zero: rigid).
    pub cq: DMatrix<f64>,
    /// Joint names (nq), for reports.
    pub joint_names: Vec<String>,
    /// Actuation.
    pub actuation: Actuation,
    /// Metric parameters given with the grasp.
    pub params: MetricParams,
    /// Unit of the lengths in G, J, points.
    pub length_unit: LengthUnit,
    /// The joints before contact (posture, springs' pre-loads), where the
    /// hand model knows them (hand files; not linearised grasps).
    pub joints: Option<JointState>,
}

/// The joint-level state of a grasp that the unbalanced-torque measure and
/// the pre-load solver read (docs/design.md §5.2).
#[derive(Clone, Debug, PartialEq)]
pub struct JointState {
    /// The grasp's posture θ_g (rad), one per joint.
    pub posture: Vec<f64>,
    /// The springs' pre-load angles θ0 (rad) of this design, one per joint.
    pub preload: Vec<f64>,
    /// Bounds of each joint's pre-load (rad): the hand file's, or 0..0.8.
    pub preload_bounds: Vec<(f64, f64)>,
    /// The design parameter that sets each joint's pre-load, if any
    /// (`theta0_imcp_rad`); reports name the pre-load by it.
    pub preload_names: Vec<Option<String>>,
    /// Finger index of each joint (tendons that span fingers break the
    /// separable pre-load search).
    pub finger: Vec<usize>,
    /// Number of tendon columns of the tendon actuation's R; the columns
    /// after them are direct drives (torque of either sign).
    pub n_tendons: usize,
}

/// Default pre-load bounds (rad): the range of the article's tables.
pub const PRELOAD_BOUNDS: (f64, f64) = (0.0, 0.8);

/// Why a grasp cannot be analysed, or a property it lacks. These are answers,
/// not errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Singularity {
    /// N(Gᵀ) ≠ 0: the contacts cannot resist every wrench (rank G < 6).
    Indeterminate {
        /// rank of G
        rank_g: usize,
    },
    /// N(Jᵀ) ≠ 0: some contact-force combinations load no joint. With compliant
    /// contacts the fundamental grasp equation stays solvable; reported as a note.
    Defective {
        /// dim N(Jᵀ)
        dim_null_jt: usize,
    },
    /// G K Gᵀ is singular (to the reciprocal condition number shown).
    GkgSingular {
        /// reciprocal condition number of G K Gᵀ
        rcond: f64,
    },
    /// No controllable internal force: dim E = 0.
    NoInternalForce,
    /// The actuation compliance cannot be formed.
    SingularActuation {
        /// why
        reason: String,
    },
}

impl Singularity {
    /// The status reports give it (`indeterminate`, `defective`, ...).
    pub fn status(&self) -> crate::MetricStatus {
        use crate::MetricStatus as S;
        match self {
            Singularity::Indeterminate { .. } => S::Indeterminate,
            Singularity::Defective { .. } => S::Defective,
            Singularity::GkgSingular { .. } => S::GkgSingular,
            Singularity::NoInternalForce => S::NoInternalForce,
            Singularity::SingularActuation { .. } => S::SingularActuation,
        }
    }

    /// A sentence for people.
    pub fn reason(&self) -> String {
        match self {
            Singularity::Indeterminate { rank_g } => {
                format!(
                    "indeterminate grasp: rank G = {rank_g} < 6, the contacts cannot balance every wrench"
                )
            }
            Singularity::Defective { dim_null_jt } => {
                format!(
                    "defective grasp: dim N(Jᵀ) = {dim_null_jt}, some contact forces load no joint"
                )
            }
            Singularity::GkgSingular { rcond } => {
                format!("G K Gᵀ is singular (reciprocal condition {rcond:.3e})")
            }
            Singularity::NoInternalForce => "no controllable internal force: dim E = 0".into(),
            Singularity::SingularActuation { reason } => reason.clone(),
        }
    }
}

/// Result of the compliant analysis of a grasp.
#[derive(Clone, Debug)]
pub struct Compliance {
    /// 3nc × 3nc stiffness K = C⁻¹ (actuation compliance included).
    pub k: DMatrix<f64>,
    /// 3nc × 6 G_K^R = K Gᵀ (G K Gᵀ)⁻¹.
    pub gkr: DMatrix<f64>,
    /// 3nc × h orthonormal basis of the controllable internal forces.
    pub e: DMatrix<f64>,
    /// 3nc × na map δz_a → δλ: (I − G_K^R G) K J T_a.
    pub p: DMatrix<f64>,
    /// rank G.
    pub rank_g: usize,
    /// dim N(G).
    pub dim_null_g: usize,
    /// Properties worth reporting that do not stop the analysis (no internal
    /// force). Defectiveness (dim N(Jᵀ) > 0) costs an SVD of J and is reported
    /// by the `dim_e` diagnostic, not here.
    pub notes: Vec<Singularity>,
}

/// The linearised grasp exchanged between hand models and metrics: parts
/// that agree in shape, every entry finite, checked when built
/// ([`new`](Self::new), the only way in). Its parts are read as fields
/// (`sys.g`, `sys.contacts`, through `Deref`) and never changed in place: a
/// changed grasp is [`into_parts`](Self::into_parts), changed, then `new`
/// again, so the metrics can index without checking.
#[derive(Clone, Debug)]
pub struct GraspSystem(GraspParts);

impl std::ops::Deref for GraspSystem {
    type Target = GraspParts;
    fn deref(&self) -> &GraspParts {
        &self.0
    }
}

impl GraspSystem {
    /// The grasp of these parts, if its matrices agree in shape (G 6 × 3nc,
    /// J 3nc × nq, Kc 3nc × 3nc, Cq nq × nq, the actuation and the joint
    /// state sized to nq) and every entry is finite with ρ > 0; else what
    /// does not.
    pub fn new(parts: GraspParts) -> Result<Self, String> {
        let this = &parts;
        let (nc, nq) = (this.contacts.len(), this.j.ncols());
        let shape = |what: &str, m: &DMatrix<f64>, r: usize, c: usize| {
            if m.shape() != (r, c) {
                Err(format!(
                    "{what} is {} × {}, expected {r} × {c}",
                    m.nrows(),
                    m.ncols()
                ))
            } else if m.iter().any(|x| !x.is_finite()) {
                Err(format!("{what} has a non-finite entry"))
            } else {
                Ok(())
            }
        };
        shape("G", &this.g, 6, 3 * nc)?;
        shape("J", &this.j, 3 * nc, nq)?;
        shape("Kc", &this.kc, 3 * nc, 3 * nc)?;
        shape("Cq", &this.cq, nq, nq)?;
        if this.joint_names.len() != nq {
            return Err(format!(
                "{} joint names for {nq} joints",
                this.joint_names.len()
            ));
        }
        if !(this.torque_scale.is_finite() && this.torque_scale > 0.0) {
            return Err(format!("torque scale {} (expected > 0)", this.torque_scale));
        }
        match &this.actuation {
            Actuation::Synergy { s, kz, active } => {
                let nz = s.ncols();
                shape("S", s, nq, nz)?;
                shape("Kz", kz, nz, nz)?;
                if let Some(a) = active.iter().find(|&&a| a >= nz) {
                    return Err(format!("active synergy {a} of {nz}"));
                }
            }
            Actuation::Tendon { r, kt, ks } => {
                shape("R", r, nq, r.ncols())?;
                if kt.len() != r.ncols() || ks.len() != nq {
                    return Err(format!(
                        "{} actuator and {} spring stiffnesses for {} actuators and {nq} joints",
                        kt.len(),
                        ks.len(),
                        r.ncols()
                    ));
                }
                if kt.iter().chain(ks).any(|x| !x.is_finite()) {
                    return Err("a non-finite stiffness".into());
                }
            }
        }
        if let Some(js) = &this.joints {
            let lens = [
                js.posture.len(),
                js.preload.len(),
                js.preload_bounds.len(),
                js.preload_names.len(),
                js.finger.len(),
            ];
            if lens.iter().any(|&n| n != nq) {
                return Err(format!("joint state of lengths {lens:?} for {nq} joints"));
            }
        }
        Ok(GraspSystem(parts))
    }

    /// The parts, to change and check again.
    pub fn into_parts(self) -> GraspParts {
        self.0
    }

    /// Number of contacts.
    pub fn n_contacts(&self) -> usize {
        self.contacts.len()
    }

    /// Number of joints.
    pub fn n_joints(&self) -> usize {
        self.j.ncols()
    }

    /// Grasp matrix of a set of contacts about `o`, in the same unit as the points.
    pub fn grasp_matrix(contacts: &[Contact], o: &Vector3<f64>) -> DMatrix<f64> {
        let mut g = DMatrix::zeros(6, 3 * contacts.len());
        for (i, c) in contacts.iter().enumerate() {
            g.view_mut((0, 3 * i), (3, 3)).fill_with_identity();
            let sk = linalg::skew(&(c.point - o));
            g.view_mut((3, 3 * i), (3, 3)).copy_from(&sk);
        }
        g
    }

    /// Isotropic (k_n = k_t) or anisotropic per-contact stiffness in world axes:
    /// `Kc_i = k_n n nᵀ + k_t (I − n nᵀ)`.
    pub fn contact_stiffness(contacts: &[Contact], kn: f64, kt: f64) -> DMatrix<f64> {
        let blocks: Vec<DMatrix<f64>> = contacts
            .iter()
            .map(|c| {
                let nn = c.normal * c.normal.transpose();
                let b = nn * kn + (nalgebra::Matrix3::identity() - nn) * kt;
                DMatrix::from_fn(3, 3, |i, j| b[(i, j)])
            })
            .collect();
        linalg::block_diag(&blocks)
    }

    /// Total joint compliance Cq + Ca.
    pub fn joint_compliance(&self) -> Result<DMatrix<f64>, Singularity> {
        Ok(&self.cq + self.actuation.compliance()?)
    }

    /// Contact stiffness seen through the hand: K = (Kc⁻¹ + J Cj Jᵀ)⁻¹ for a joint
    /// compliance Cj.
    pub fn stiffness_with(&self, cj: &DMatrix<f64>) -> Result<DMatrix<f64>, Singularity> {
        let kc_inv = linalg::spd_inverse(&self.kc).ok_or(Singularity::SingularActuation {
            reason: "the contact stiffness Kc is not positive definite".into(),
        })?;
        let c = kc_inv + &self.j * cj * self.j.transpose();
        linalg::spd_inverse(&c).ok_or(Singularity::SingularActuation {
            reason: "the contact compliance C is not positive definite".into(),
        })
    }

    /// SynGrasp's K_equiv = (Kc⁻¹ + J Kq⁻¹ Jᵀ)⁻¹, which leaves out the synergy
    /// compliance (SynGrasp adds it separately through its factor Y). E spans the
    /// same subspace with either K.
    pub fn stiffness_rigid_synergies(&self) -> Result<DMatrix<f64>, Singularity> {
        self.stiffness_with(&self.cq)
    }

    /// The compliant analysis: K, G_K^R, E. Fails with the reason when the grasp
    /// is indeterminate or G K Gᵀ is singular.
    pub fn analyse(&self) -> Result<Compliance, Singularity> {
        let k = self.stiffness_with(&self.joint_compliance()?)?;
        let ta = self.actuation.active_map()?;
        analyse_with(&self.g, &self.j, &k, &ta)
    }
}

/// Orthonormal basis of the controllable internal forces: the range of
/// `p = (I − G_K^R G) K J T_a`, with singular values counted against the scale
/// of the unprojected map `kjt = K J T_a` (relative tolerance [`E_RTOL`] of its
/// Frobenius norm) — a projection that should vanish (no internal forces)
/// leaves only round-off, which a tolerance relative to `p` itself would
/// count — and at most dim N(G) = `max_dim` directions.
pub fn internal_force_basis(p: &DMatrix<f64>, kjt: &DMatrix<f64>, max_dim: usize) -> DMatrix<f64> {
    // The Frobenius norm bounds σ_max within √(columns): a scale, without an SVD.
    let scale = kjt.norm();
    let e = linalg::range_basis_abs(p, E_RTOL * scale);
    if e.ncols() > max_dim {
        e.columns(0, max_dim).into_owned()
    } else {
        e
    }
}

/// The compliant analysis for given G, J, K and active-input map T_a (also used
/// on reduced contact sets by PGR).
pub fn analyse_with(
    g: &DMatrix<f64>,
    j: &DMatrix<f64>,
    k: &DMatrix<f64>,
    ta: &DMatrix<f64>,
) -> Result<Compliance, Singularity> {
    let n = g.ncols();
    let rank_g = linalg::rank(g);
    if rank_g < 6 {
        return Err(Singularity::Indeterminate { rank_g });
    }
    let gkg = g * k * g.transpose();
    let rc = linalg::rcond(&gkg);
    if rc < GKG_RCOND_MIN || !rc.is_finite() {
        return Err(Singularity::GkgSingular { rcond: rc });
    }
    let gkg_inv = linalg::inverse(&gkg).ok_or(Singularity::GkgSingular { rcond: rc })?;
    let gkr = k * g.transpose() * gkg_inv;
    let proj = DMatrix::<f64>::identity(n, n) - &gkr * g;
    let kjt = k * j * ta;
    let p = proj * &kjt;
    let e = internal_force_basis(&p, &kjt, n - rank_g);
    let mut notes = Vec::new();
    if e.ncols() == 0 {
        notes.push(Singularity::NoInternalForce);
    }
    Ok(Compliance {
        k: k.clone(),
        gkr,
        e,
        p,
        rank_g,
        dim_null_g: n - rank_g,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangent_basis_is_right_handed() {
        for n in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(1.0, 2.0, -0.5).normalize(),
        ] {
            let (t1, t2) = tangent_basis(&n);
            assert!(t1.dot(&n).abs() < 1e-15 && t2.dot(&n).abs() < 1e-15);
            assert!((t1.cross(&t2) - n).norm() < 1e-12);
        }
    }
}

#[cfg(test)]
mod checked_tests {
    use super::*;

    /// A system whose matrices disagree in shape is
    /// refused once, by `GraspSystem::new`, with what disagrees.
    #[test]
    fn a_grasp_of_parts_that_disagree_cannot_be_built() {
        let c = Contact {
            label: "c1".into(),
            point: Vector3::new(0.01, 0.0, 0.0),
            normal: Vector3::new(-1.0, 0.0, 0.0),
        };
        let ok = GraspParts {
            name: "g".into(),
            contacts: vec![c.clone()],
            object_center: Vector3::zeros(),
            torque_scale: 0.01,
            g: GraspSystem::grasp_matrix(&[c], &Vector3::zeros()),
            j: DMatrix::zeros(3, 2),
            kc: DMatrix::identity(3, 3),
            cq: DMatrix::zeros(2, 2),
            joint_names: vec!["a".into(), "b".into()],
            actuation: Actuation::Synergy {
                s: DMatrix::identity(2, 1),
                kz: DMatrix::identity(1, 1),
                active: vec![0],
            },
            params: MetricParams::default(),
            length_unit: LengthUnit::M,
            joints: None,
        };
        assert!(GraspSystem::new(ok.clone()).is_ok());
        let mut bad = ok.clone();
        bad.j = DMatrix::zeros(4, 2);
        assert!(
            GraspSystem::new(bad)
                .unwrap_err()
                .contains("J is 4 × 2, expected 3 × 2")
        );
        let mut bad = ok.clone();
        bad.joint_names.pop();
        assert!(
            GraspSystem::new(bad)
                .unwrap_err()
                .contains("1 joint names for 2 joints")
        );
        let mut bad = ok.clone();
        bad.actuation = Actuation::Synergy {
            s: DMatrix::identity(2, 1),
            kz: DMatrix::identity(1, 1),
            active: vec![1],
        };
        assert!(
            GraspSystem::new(bad)
                .unwrap_err()
                .contains("active synergy 1 of 1")
        );
        let mut bad = ok.clone();
        bad.kc[(0, 0)] = f64::NAN;
        assert!(
            GraspSystem::new(bad)
                .unwrap_err()
                .contains("Kc has a non-finite entry")
        );
        let mut bad = ok;
        bad.torque_scale = 0.0;
        assert!(GraspSystem::new(bad).unwrap_err().contains("torque scale"));
    }
}
