//! The full fundamental grasp equation `A δx = δy` (article Eq. 5–8, appendix
//! A), with the geometric terms K_{J,u}, K_{J,q}, K_{S,z} zero, assembled as a
//! sparse system and solved by faer's sparse LU.
//!
//! Unknowns δx = [δλ; δu; δq; …] and rows, synergy form:
//!
//! ```text
//! Kc⁻¹ δλ − J δq + Gᵀ δu = 0        contact springs
//! G δλ                   = −δw      object equilibrium
//! δq − δq_r + Cq Jᵀ δλ   = 0        structural joint compliance
//! δq_r − S δz            = 0        synergies
//! δz + Kz⁻¹ Sᵀ Jᵀ δλ     = δz_r     synergy compliance (δz_r = 0 on passive columns)
//! ```
//!
//! tendon form (δq_m: mechanism angles, δt: tendon tensions):
//!
//! ```text
//! δq − δq_m + Cq Jᵀ δλ   = 0
//! K_s δq_m − R δt + Jᵀ δλ = 0        mechanism equilibrium
//! Kt⁻¹ δt + Rᵀ δq_m      = δz_a     tendon / actuator elasticity
//! ```
//!
//! Eliminating everything but δλ gives the reduced formulas of [`crate::grasp`];
//! a test checks both agree.

use crate::grasp::{Actuation, GraspSystem, Singularity};
use crate::linalg;
use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{DMatrix, DVector};

/// Quasi-static response to an input step and a wrench.
#[derive(Clone, Debug)]
pub struct Response {
    /// Contact-force change δλ (3nc).
    pub dlambda: DVector<f64>,
    /// Object displacement δu = [δx; δθ] (6).
    pub du: DVector<f64>,
    /// Joint displacement δq (nq).
    pub dq: DVector<f64>,
}

struct Triplets(Vec<Triplet<usize, usize, f64>>);

impl Triplets {
    fn block(&mut self, r0: usize, c0: usize, m: &DMatrix<f64>, scale: f64) {
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                let v = m[(i, j)];
                if v != 0.0 {
                    self.0.push(Triplet::new(r0 + i, c0 + j, scale * v));
                }
            }
        }
    }
    fn eye(&mut self, r0: usize, c0: usize, n: usize, scale: f64) {
        for i in 0..n {
            self.0.push(Triplet::new(r0 + i, c0 + i, scale));
        }
    }
}

/// Solve the full system for an active-input step `dz_a` (length = number of
/// active inputs) and an external wrench `dw` (6).
pub fn solve(grasp: &GraspSystem, dz_a: &[f64], dw: &[f64; 6]) -> Result<Response, Singularity> {
    let nl = 3 * grasp.n_contacts();
    let nq = grasp.n_joints();
    let g = &grasp.g;
    let j = &grasp.j;
    let kc_inv = linalg::spd_inverse(&grasp.kc).ok_or(Singularity::SingularActuation {
        reason: "the contact stiffness Kc is not positive definite".into(),
    })?;
    let jt = j.transpose();
    let cq_jt = &grasp.cq * &jt;
    let mut t = Triplets(Vec::new());
    // Column offsets.
    let (cl, cu, cqq) = (0, nl, nl + 6);
    let c_extra = cqq + nq;
    // Rows 0..nl: contact springs.
    t.block(0, cl, &kc_inv, 1.0);
    t.block(0, cqq, j, -1.0);
    t.block(0, cu, &g.transpose(), 1.0);
    // Rows nl..nl+6: object equilibrium.
    t.block(nl, cl, g, 1.0);
    let r_joint = nl + 6;
    // Rows: δq − δq_x + Cq Jᵀ δλ = 0, where δq_x is δq_r or δq_m (columns c_extra..+nq).
    t.eye(r_joint, cqq, nq, 1.0);
    t.eye(r_joint, c_extra, nq, -1.0);
    t.block(r_joint, cl, &cq_jt, 1.0);
    let r2 = r_joint + nq;
    let c2 = c_extra + nq;
    let mut rhs_extra: Vec<(usize, f64)> = Vec::new();
    let n = match &grasp.actuation {
        Actuation::Synergy { s, kz, active } => {
            let nz = s.ncols();
            if dz_a.len() != active.len() {
                return Err(Singularity::SingularActuation {
                    reason: format!("{} active inputs, step has {}", active.len(), dz_a.len()),
                });
            }
            let kz_inv = linalg::inverse(kz).ok_or(Singularity::SingularActuation {
                reason: "the synergy stiffness Kz is singular".into(),
            })?;
            // δq_r − S δz = 0
            t.eye(r2, c_extra, nq, 1.0);
            t.block(r2, c2, s, -1.0);
            // δz + Kz⁻¹ Sᵀ Jᵀ δλ = δz_r
            let r3 = r2 + nq;
            t.eye(r3, c2, nz, 1.0);
            t.block(r3, cl, &(kz_inv * s.transpose() * &jt), 1.0);
            for (k, &a) in active.iter().enumerate() {
                rhs_extra.push((r3 + a, dz_a[k]));
            }
            r3 + nz
        }
        Actuation::Tendon { r, kt, ks } => {
            let na = r.ncols();
            if dz_a.len() != na {
                return Err(Singularity::SingularActuation {
                    reason: format!("{na} actuators, step has {}", dz_a.len()),
                });
            }
            // K_s δq_m − R δt + Jᵀ δλ = 0
            for (i, &k) in ks.iter().enumerate() {
                if k != 0.0 {
                    t.0.push(Triplet::new(r2 + i, c_extra + i, k));
                }
            }
            t.block(r2, c2, r, -1.0);
            t.block(r2, cl, &jt, 1.0);
            // Kt⁻¹ δt + Rᵀ δq_m = δz_a
            let r3 = r2 + nq;
            for (a, &k) in kt.iter().enumerate() {
                t.0.push(Triplet::new(r3 + a, c2 + a, 1.0 / k));
            }
            t.block(r3, c_extra, &r.transpose(), 1.0);
            for (a, &v) in dz_a.iter().enumerate() {
                rhs_extra.push((r3 + a, v));
            }
            r3 + na
        }
    };
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t.0).map_err(|e| {
        Singularity::SingularActuation {
            reason: format!("assembling A: {e:?}"),
        }
    })?;
    let lu = a.sp_lu().map_err(|e| Singularity::SingularActuation {
        reason: format!("A is singular: {e:?}"),
    })?;
    let mut rhs = Mat::<f64>::zeros(n, 1);
    for i in 0..6 {
        rhs[(nl + i, 0)] = -dw[i];
    }
    for (i, v) in rhs_extra {
        rhs[(i, 0)] += v;
    }
    lu.solve_in_place(rhs.as_mut());
    let x: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
    if x.iter().any(|v| !v.is_finite()) {
        return Err(Singularity::GkgSingular { rcond: 0.0 });
    }
    Ok(Response {
        dlambda: DVector::from_column_slice(&x[cl..cl + nl]),
        du: DVector::from_column_slice(&x[cu..cu + 6]),
        dq: DVector::from_column_slice(&x[cqq..cqq + nq]),
    })
}
