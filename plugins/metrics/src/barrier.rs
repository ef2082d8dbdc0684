//! The contact-constraint cost of PCR and PGR (Pozzi et al. 2017; docs/design.md §4.1).
//!
//! Per contact i, with λ_i the force the finger applies and n_i the inward
//! normal, three constraint functions (σ < 0 means satisfied),
//! η = 1/√(1+μ²):
//!
//! ```text
//! σ_f = η‖λ_i‖ − λ_i·n_i        friction
//! σ_m = f_min − λ_i·n_i         minimum normal force
//! σ_M = ‖λ_i‖ − f_max           maximum force magnitude
//! ```
//!
//! A state-2 contact (normal force only, λ_i = λ_s n_i) keeps σ_m = f_min − λ_s
//! and σ_M = |λ_s| − f_max. The barrier is φ(σ) = 1/(2σ²) for σ < −ε and
//! aσ² + bσ + c for σ ≥ −ε, a = 3/(2ε⁴), b = 4/ε³, c = 3/ε² (value and slope
//! continuous at −ε), and V(y) = (1/n) Σ_i Σ_k φ(σ_ik(λ(y))), n the number of
//! contacts in the sum, λ(y) = λ0 + E y. V is convex in y (φ is increasing and
//! convex, each σ convex in λ, λ affine in y), so it is minimised by damped
//! Newton with a backtracking line search to tight tolerance.

use nalgebra::{DMatrix, DVector, Vector3};

/// Friction and force limits.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// friction coefficient
    pub mu: f64,
    /// minimum normal force
    pub fmin: f64,
    /// maximum force magnitude
    pub fmax: f64,
    /// barrier switch
    pub epsilon: f64,
}

/// How one kept contact enters λ: three components, or one scalar along a direction.
#[derive(Clone, Copy, Debug)]
pub enum Kept {
    /// Full contact at offset `at` of λ, with its inward normal.
    Full {
        /// offset of λ_i in the reduced force vector
        at: usize,
        /// inward normal
        normal: Vector3<f64>,
    },
    /// Normal-force-only contact: one scalar at `at`.
    Scalar {
        /// offset in the reduced force vector
        at: usize,
    },
}

/// φ, φ′, φ″ at σ.
#[inline]
pub fn phi(s: f64, eps: f64) -> (f64, f64, f64) {
    if s < -eps {
        let s2 = s * s;
        (0.5 / s2, -1.0 / (s2 * s), 3.0 / (s2 * s2))
    } else {
        let a = 1.5 / eps.powi(4);
        let b = 4.0 / eps.powi(3);
        let c = 3.0 / (eps * eps);
        (a * s * s + b * s + c, 2.0 * a * s + b, 2.0 * a)
    }
}

/// The three constraint values of a full contact: (σ_f, σ_m, σ_M).
pub fn sigmas(l: &Vector3<f64>, n: &Vector3<f64>, lim: &Limits) -> (f64, f64, f64) {
    let eta = 1.0 / (1.0 + lim.mu * lim.mu).sqrt();
    let norm = l.norm();
    let ln = l.dot(n);
    (eta * norm - ln, lim.fmin - ln, norm - lim.fmax)
}

/// V at λ, with its gradient and Hessian with respect to λ (all kept components).
pub fn cost(
    lambda: &DVector<f64>,
    kept: &[Kept],
    lim: &Limits,
    want_derivs: bool,
) -> (f64, DVector<f64>, DMatrix<f64>) {
    let m = lambda.len();
    let mut v = 0.0;
    let mut g = DVector::zeros(if want_derivs { m } else { 0 });
    let mut h = DMatrix::zeros(
        if want_derivs { m } else { 0 },
        if want_derivs { m } else { 0 },
    );
    let eta = 1.0 / (1.0 + lim.mu * lim.mu).sqrt();
    let eps = lim.epsilon;
    for k in kept {
        match *k {
            Kept::Full { at, normal } => {
                let l = Vector3::new(lambda[at], lambda[at + 1], lambda[at + 2]);
                let norm = l.norm();
                let ln = l.dot(&normal);
                let (sf, sm, sx) = (eta * norm - ln, lim.fmin - ln, norm - lim.fmax);
                let (pf, df, ddf) = phi(sf, eps);
                let (pm, dm, ddm) = phi(sm, eps);
                let (px, dx, ddx) = phi(sx, eps);
                v += pf + pm + px;
                if want_derivs {
                    // At λ_i = 0 the norm has no gradient: use the zero subgradient.
                    let (u, curv) = if norm > 1e-12 * lim.fmax {
                        let u = l / norm;
                        (
                            u,
                            (nalgebra::Matrix3::identity() - u * u.transpose()) / norm,
                        )
                    } else {
                        (Vector3::zeros(), nalgebra::Matrix3::zeros())
                    };
                    let gf = u * eta - normal;
                    let gm = -normal;
                    let gx = u;
                    let gi = gf * df + gm * dm + gx * dx;
                    let hi = gf * gf.transpose() * ddf
                        + gm * gm.transpose() * ddm
                        + gx * gx.transpose() * ddx
                        + curv * (eta * df + dx);
                    for r in 0..3 {
                        g[at + r] += gi[r];
                        for c in 0..3 {
                            h[(at + r, at + c)] += hi[(r, c)];
                        }
                    }
                }
            }
            Kept::Scalar { at } => {
                let s = lambda[at];
                let (pm, dm, ddm) = phi(lim.fmin - s, eps);
                let (px, dx, ddx) = phi(s.abs() - lim.fmax, eps);
                v += pm + px;
                if want_derivs {
                    let sg = if s >= 0.0 { 1.0 } else { -1.0 };
                    g[at] += -dm + sg * dx;
                    h[(at, at)] += ddm + ddx;
                }
            }
        }
    }
    let n = kept.len().max(1) as f64;
    (v / n, g / n, h / n)
}

/// Floors under one kept contact's barrier terms over every force it could
/// carry: (full contact, normal-only contact). With s = λ_i·n_i (or λ_s),
/// ‖λ_i‖ ≥ |s| and φ increasing give σ_m = f_min − s, σ_M ≥ |s| − f_max and
/// σ_f ≥ η|s| − s, so a full contact's terms are at least
/// h(s) = φ(f_min − s) + φ(|s| − f_max) + φ(η|s| − s), a normal-only one's
/// the first two; h is convex, minimised here by golden section and
/// lowered by 1e-9 relative (a floor, never above the true minimum). No
/// geometry enters: the same floors hold for every combination of a grasp.
pub fn floors(lim: &Limits) -> (f64, f64) {
    let eta = 1.0 / (1.0 + lim.mu * lim.mu).sqrt();
    let eps = lim.epsilon;
    let h = |s: f64, full: bool| {
        let f = phi(lim.fmin - s, eps).0 + phi(s.abs() - lim.fmax, eps).0;
        if full {
            f + phi(eta * s.abs() - s, eps).0
        } else {
            f
        }
    };
    let span = lim.fmax.abs() + lim.fmin.abs() + 1.0;
    let floor = |full: bool| {
        let (mut a, mut b) = (-2.0 * span, 2.0 * span);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
        let (mut f1, mut f2) = (h(x1, full), h(x2, full));
        for _ in 0..200 {
            if f1 <= f2 {
                b = x2;
                (x2, f2) = (x1, f1);
                x1 = b - g * (b - a);
                f1 = h(x1, full);
            } else {
                a = x1;
                (x1, f1) = (x2, f2);
                x2 = a + g * (b - a);
                f2 = h(x2, full);
            }
        }
        f1.min(f2) * (1.0 - 1e-9)
    };
    (floor(true), floor(false))
}

/// Whether every contact constraint holds strictly at λ (σ < 0 for each):
/// the barrier's minimiser is then a force distribution the grasp can
/// really have; otherwise the value measures how badly they fail, and the
/// metrics report the status `infeasible`.
pub fn all_hold(lambda: &DVector<f64>, kept: &[Kept], lim: &Limits) -> bool {
    kept.iter().all(|k| match *k {
        Kept::Full { at, normal } => {
            let l = Vector3::new(lambda[at], lambda[at + 1], lambda[at + 2]);
            let (sf, sm, sx) = sigmas(&l, &normal, lim);
            sf < 0.0 && sm < 0.0 && sx < 0.0
        }
        Kept::Scalar { at } => {
            let s = lambda[at];
            lim.fmin - s < 0.0 && s.abs() - lim.fmax < 0.0
        }
    })
}

/// Result of minimising V over y.
#[derive(Clone, Debug)]
pub struct Minimum {
    /// minimiser
    pub y: DVector<f64>,
    /// λ(ŷ)
    pub lambda: DVector<f64>,
    /// V(ŷ)
    pub v: f64,
    /// Newton iterations used
    pub iterations: usize,
    /// whether the Newton decrement reached the tolerance
    pub converged: bool,
    /// ‖∇_y V‖ at ŷ (0 when there is no internal force)
    pub gradient_norm: f64,
}

/// Settings of the damped Newton minimiser.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonSettings {
    /// Iteration limit; a solve that reaches it is reported `not_converged`.
    pub max_iterations: usize,
    /// Stop when the Newton decrement is below this times |V|.
    pub decrement_rtol: f64,
    /// Stop when the step is below this times 1 + max |y|.
    pub step_rtol: f64,
    /// Armijo sufficient-decrease constant.
    pub armijo: f64,
    /// Step halvings tried per iteration.
    pub backtracks: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            max_iterations: 300,
            decrement_rtol: 2e-15,
            step_rtol: 1e-15,
            armijo: 1e-4,
            backtracks: 80,
        }
    }
}

/// Minimise V(λ0 + E y) by damped Newton with the default settings.
pub fn minimise(lambda0: &DVector<f64>, e: &DMatrix<f64>, kept: &[Kept], lim: &Limits) -> Minimum {
    minimise_with(lambda0, e, kept, lim, &NewtonSettings::default())
}

/// Minimise V(λ0 + E y) by damped Newton with Armijo backtracking.
pub fn minimise_with(
    lambda0: &DVector<f64>,
    e: &DMatrix<f64>,
    kept: &[Kept],
    lim: &Limits,
    cfg: &NewtonSettings,
) -> Minimum {
    let h_dim = e.ncols();
    if h_dim == 0 {
        let (v, _, _) = cost(lambda0, kept, lim, false);
        return Minimum {
            y: DVector::zeros(0),
            lambda: lambda0.clone(),
            v,
            iterations: 0,
            converged: true,
            gradient_norm: 0.0,
        };
    }
    // Start from the internal force closest to "every contact pushes along its
    // normal with (f_min + f_max)/2" (V is convex: the start only saves steps).
    let mid = 0.5 * (lim.fmin + lim.fmax);
    let mut target = DVector::zeros(lambda0.len());
    for k in kept {
        match *k {
            Kept::Full { at, normal } => {
                for r in 0..3 {
                    target[at + r] = mid * normal[r];
                }
            }
            Kept::Scalar { at } => target[at] = mid,
        }
    }
    let mut y = e.transpose() * (target - lambda0);
    let mut lambda = lambda0 + e * &y;
    let (mut v, _, _) = cost(&lambda, kept, lim, false);
    let mut converged = false;
    let mut gnorm = f64::INFINITY;
    let mut it = 0;
    while it < cfg.max_iterations {
        it += 1;
        let (_, gl, hl) = cost(&lambda, kept, lim, true);
        let g = e.transpose() * &gl;
        gnorm = g.norm();
        let h = e.transpose() * &hl * e;
        // Newton direction with Levenberg damping when H is not positive definite.
        let mut damp = 0.0;
        let scale = h.diagonal().amax().max(1e-300);
        let mut p = None;
        for _ in 0..40 {
            let mut hd = h.clone();
            for i in 0..h_dim {
                hd[(i, i)] += damp;
            }
            if let Some(ch) = hd.cholesky() {
                p = Some(ch.solve(&(-&g)));
                break;
            }
            damp = if damp == 0.0 {
                1e-12 * scale
            } else {
                damp * 10.0
            };
        }
        // A Hessian that no damping makes positive definite holds non-finite
        // entries: fall back to steepest descent.
        let p = p.unwrap_or_else(|| -&g / scale);
        let decrement = -g.dot(&p);
        if !(decrement.is_finite())
            || decrement <= cfg.decrement_rtol * v.abs()
            || p.amax() <= cfg.step_rtol * (1.0 + y.amax())
        {
            converged = decrement.is_finite();
            break;
        }
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..cfg.backtracks {
            let yt = &y + &p * t;
            let lt = lambda0 + e * &yt;
            let (vt, _, _) = cost(&lt, kept, lim, false);
            if vt <= v - cfg.armijo * t * decrement {
                y = yt;
                lambda = lt;
                v = vt;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            converged = true; // no decrease possible at double precision
            break;
        }
    }
    if !converged {
        // Stopped at the iteration limit: the gradient at the last point.
        let (_, gl, _) = cost(&lambda, kept, lim, true);
        gnorm = (e.transpose() * &gl).norm();
    }
    Minimum {
        gradient_norm: gnorm,
        y,
        lambda,
        v,
        iterations: it,
        converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_iteration_limit_is_reported_as_not_converged() {
        let lim = Limits {
            mu: 0.5,
            fmin: 1.0,
            fmax: 30.0,
            epsilon: 1e-3,
        };
        // Two opposite contacts along x: the internal force is the squeeze.
        let kept = [
            Kept::Full {
                at: 0,
                normal: Vector3::new(1.0, 0.0, 0.0),
            },
            Kept::Full {
                at: 3,
                normal: Vector3::new(-1.0, 0.0, 0.0),
            },
        ];
        let e = DMatrix::from_column_slice(6, 1, &[1.0, 0.0, 0.0, -1.0, 0.0, 0.0]);
        let l0 = DVector::from_vec(vec![0.0, 0.3, 0.0, 0.0, -0.3, 0.0]);
        let full = minimise(&l0, &e, &kept, &lim);
        assert!(full.converged && full.gradient_norm < 1e-6, "{full:?}");
        let cfg = NewtonSettings {
            max_iterations: 1,
            ..NewtonSettings::default()
        };
        let cut = minimise_with(&l0, &e, &kept, &lim, &cfg);
        assert!(!cut.converged, "{cut:?}");
        assert_eq!(cut.iterations, 1);
        assert!(
            cut.gradient_norm > 1e-6 && cut.v > full.v,
            "{cut:?} vs {full:?}"
        );
    }

    #[test]
    fn barrier_is_c1_at_the_switch() {
        let eps = 1e-3;
        let (a, da, _) = phi(-eps - 1e-12, eps);
        let (b, db, _) = phi(-eps + 1e-12, eps);
        assert!((a - b).abs() / a < 1e-6 && (da - db).abs() / da < 1e-6);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let lim = Limits {
            mu: 0.7,
            fmin: 1.0,
            fmax: 30.0,
            epsilon: 1e-3,
        };
        let kept = [
            Kept::Full {
                at: 0,
                normal: Vector3::new(0.0, 0.6, 0.8),
            },
            Kept::Scalar { at: 3 },
        ];
        let l = DVector::from_vec(vec![0.5, 2.0, 6.0, 4.0]);
        let (_, g, h) = cost(&l, &kept, &lim, true);
        for i in 0..4 {
            let mut lp = l.clone();
            lp[i] += 1e-6;
            let mut lm = l.clone();
            lm[i] -= 1e-6;
            let fd = (cost(&lp, &kept, &lim, false).0 - cost(&lm, &kept, &lim, false).0) / 2e-6;
            assert!(
                (fd - g[i]).abs() <= 1e-6 * g[i].abs().max(1e-3),
                "g[{i}]: {fd} vs {}",
                g[i]
            );
            let gd = (cost(&lp, &kept, &lim, true).1 - cost(&lm, &kept, &lim, true).1) / 2e-6;
            for j in 0..4 {
                assert!(
                    (gd[j] - h[(j, i)]).abs() <= 1e-5 * h[(j, i)].abs().max(1e-2),
                    "H[{j},{i}]"
                );
            }
        }
    }
}
