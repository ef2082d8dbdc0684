//! Non-negative least squares with free variables, by the active-set method
//! of Lawson and Hanson (Solving Least Squares Problems, 1974, ch. 23):
//!
//! ```text
//! min ½‖A x − b‖²  subject to  x_i ≥ 0 for i ∈ N,  x_i free otherwise.
//! ```
//!
//! Exact up to round-off: the passive set grows by the variable with the
//! largest positive gradient until the KKT conditions hold (w = Aᵀ(b − A x)
//! ≤ tol on the active constraints, = 0 on the passive ones); each
//! least-squares step is solved by SVD, so rank-deficient A is fine.

use nalgebra::{DMatrix, DVector};

/// A solution with its KKT data.
#[derive(Clone, Debug, PartialEq)]
pub struct Nnls {
    /// The minimiser.
    pub x: DVector<f64>,
    /// r = A x − b.
    pub residual: DVector<f64>,
    /// Constrained variables held at 0 (the active set), ascending.
    pub active: Vec<usize>,
    /// Outer iterations used.
    pub iterations: usize,
}

impl Nnls {
    /// ‖A x − b‖.
    pub fn norm(&self) -> f64 {
        self.residual.norm()
    }
}

/// Least squares on the columns `cols` of `a`: Householder QR when they
/// have full rank (the usual case, and fast), else the minimum-norm SVD
/// solution.
fn ls_on(a: &DMatrix<f64>, b: &DVector<f64>, cols: &[usize]) -> DVector<f64> {
    if cols.is_empty() {
        return DVector::zeros(0);
    }
    let sub = a.select_columns(cols);
    let eps = 1e-13 * sub.amax().max(f64::MIN_POSITIVE);
    if sub.nrows() >= sub.ncols() {
        let qr = sub.clone().qr();
        let r = qr.r();
        if r.diagonal().iter().all(|d| d.abs() > 1e3 * eps) {
            let qtb = qr.q().transpose() * b;
            if let Some(z) = r.solve_upper_triangular(&qtb) {
                return z;
            }
        }
    }
    sub.svd(true, true)
        .solve(b, eps)
        .unwrap_or_else(|_| DVector::zeros(cols.len()))
}

/// Solve `min ‖A x − b‖` with `x_i ≥ 0` where `nonneg[i]`.
pub fn solve(a: &DMatrix<f64>, b: &DVector<f64>, nonneg: &[bool]) -> Nnls {
    let n = a.ncols();
    assert_eq!(nonneg.len(), n, "one flag per column");
    let tol =
        1e-12 * a.amax().max(f64::MIN_POSITIVE) * b.amax().max(1.0) * (a.nrows().max(1) as f64);
    let mut passive: Vec<bool> = nonneg.iter().map(|c| !c).collect();
    let mut x = DVector::zeros(n);
    let cols = |p: &[bool]| -> Vec<usize> { (0..n).filter(|&i| p[i]).collect() };
    // Start from the free variables' least squares.
    let p0 = cols(&passive);
    for (k, &i) in p0.iter().enumerate() {
        x[i] = ls_on(a, b, &p0)[k];
    }
    let mut iterations = 0;
    let max_iter = 3 * n + 10;
    while iterations < max_iter {
        iterations += 1;
        let w = a.transpose() * (b - a * &x);
        let pick = (0..n)
            .filter(|&i| nonneg[i] && !passive[i])
            .max_by(|&i, &j| w[i].total_cmp(&w[j]));
        let Some(j) = pick.filter(|&j| w[j] > tol) else {
            break;
        };
        passive[j] = true;
        // Inner loop: keep the passive constrained variables positive.
        for _ in 0..=n {
            let p = cols(&passive);
            let z = ls_on(a, b, &p);
            let bad: Vec<(usize, usize)> = p
                .iter()
                .enumerate()
                .filter(|&(k, &i)| nonneg[i] && z[k] <= 0.0)
                .map(|(k, &i)| (k, i))
                .collect();
            if bad.is_empty() {
                for (k, &i) in p.iter().enumerate() {
                    x[i] = z[k];
                }
                break;
            }
            let alpha = bad
                .iter()
                .map(|&(k, i)| x[i] / (x[i] - z[k]))
                .fold(1.0f64, f64::min)
                .clamp(0.0, 1.0);
            for (k, &i) in p.iter().enumerate() {
                x[i] += alpha * (z[k] - x[i]);
            }
            for &i in &p {
                if nonneg[i] && x[i] <= tol {
                    x[i] = 0.0;
                    passive[i] = false;
                }
            }
        }
    }
    let residual = a * &x - b;
    let active = (0..n).filter(|&i| nonneg[i] && !passive[i]).collect();
    Nnls {
        x,
        residual,
        active,
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{NonnegativeConeT, ZeroConeT};

    /// The same problem as a QP for clarabel, in residual form:
    /// min ½‖r‖² over (x, r) with A x − r = b and x_N ≥ 0.
    fn by_clarabel(a: &DMatrix<f64>, b: &DVector<f64>, nonneg: &[bool]) -> DVector<f64> {
        let (m, n) = a.shape();
        let nv = n + m;
        let mut prow = vec![vec![0.0; nv]; nv];
        for k in 0..m {
            prow[n + k][n + k] = 1.0;
        }
        let p = CscMatrix::from(prow.iter());
        let q = vec![0.0; nv];
        let mut rows: Vec<Vec<f64>> = Vec::new();
        let mut rhs = Vec::new();
        for r in 0..m {
            let mut row = vec![0.0; nv];
            for j in 0..n {
                row[j] = a[(r, j)];
            }
            row[n + r] = -1.0;
            rows.push(row);
            rhs.push(b[r]);
        }
        let k = (0..n).filter(|&i| nonneg[i]).count();
        for i in (0..n).filter(|&i| nonneg[i]) {
            let mut row = vec![0.0; nv];
            row[i] = -1.0;
            rows.push(row);
            rhs.push(0.0);
        }
        let ac = CscMatrix::from(rows.iter());
        let mut cones = vec![ZeroConeT(m)];
        if k > 0 {
            cones.push(NonnegativeConeT(k));
        }
        let x = crate::conic::solve(&p, &q, &ac, &rhs, &cones, crate::conic::LP_TOL)
            .unwrap_or_else(|e| panic!("{e} on {m}×{n}"));
        DVector::from_vec(x[..n].to_vec())
    }

    #[test]
    fn agrees_with_clarabel_and_meets_kkt_on_random_problems() {
        let mut rng = crate::nnls::tests::Lcg(12345);
        // Tall problems (a unique minimiser) against clarabel; wide ones
        // (rank-deficient, many minimisers: clarabel stalls on them) by KKT.
        for case in 0..1400 {
            let n = 1 + rng.below(6);
            let wide = case >= 1200;
            let m = if wide {
                1 + rng.below(n)
            } else {
                n + rng.below(5)
            };
            let a = DMatrix::from_fn(m, n, |_, _| rng.normal());
            let b = DVector::from_fn(m, |_, _| 3.0 * rng.normal());
            let nonneg: Vec<bool> = (0..n).map(|_| rng.below(4) != 0).collect();
            let s = solve(&a, &b, &nonneg);
            let scale = b.norm().max(1.0);
            if !wide {
                let c = by_clarabel(&a, &b, &nonneg);
                let rc = (&a * &c - &b).norm();
                assert!(
                    (s.norm() - rc).abs() <= 1e-9 * scale,
                    "case {case}: NNLS {} vs clarabel {rc}",
                    s.norm()
                );
            }
            // KKT: feasibility, stationarity on the passive set, sign on the active one.
            let w = a.transpose() * -&s.residual;
            for i in 0..n {
                if nonneg[i] {
                    assert!(s.x[i] >= 0.0, "case {case}: x[{i}] < 0");
                }
                let g = w[i];
                let tol = 1e-8 * a.amax() * scale;
                if nonneg[i] && s.x[i] == 0.0 {
                    assert!(g <= tol, "case {case}: active {i} has gradient {g}");
                } else {
                    assert!(g.abs() <= tol, "case {case}: passive {i} has gradient {g}");
                }
            }
        }
    }

    #[test]
    fn one_tendon_matches_the_closed_form() {
        // min over t ≥ 0 of ‖r t − τ‖: t = max(0, rᵀτ / rᵀr).
        let r = DMatrix::from_column_slice(3, 1, &[0.009, 0.007, 0.005]);
        for tau in [[0.02, 0.01, 0.03], [-0.02, 0.01, -0.03], [0.0, 0.0, 0.0]] {
            let b = DVector::from_column_slice(&tau);
            let s = solve(&r, &b, &[true]);
            let t = (r.column(0).dot(&b) / r.column(0).norm_squared()).max(0.0);
            assert!(
                (s.x[0] - t).abs() <= 1e-12 * t.max(1.0),
                "{} vs {t}",
                s.x[0]
            );
            assert!(((&r * t - &b).norm() - s.norm()).abs() < 1e-14);
        }
    }

    /// A small deterministic generator for the tests.
    pub(crate) struct Lcg(pub u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
        }
        fn below(&mut self, n: usize) -> usize {
            ((self.next() * n as f64) as usize).min(n - 1)
        }
        fn normal(&mut self) -> f64 {
            let u = self.next().max(1e-300);
            let v = self.next();
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }
}
