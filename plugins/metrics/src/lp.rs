//! Upper bounds from small linear programs, for pruning exact searches.
//!
//! The primal is max cᵀx subject to A x ≤ b (x free, A m × n with n small);
//! [`upper_bound`] solves its dual, min bᵀz subject to Aᵀz = c, z ≥ 0, by a
//! dense two-phase simplex (Dantzig's rule, then Bland's, which cannot
//! cycle). Every dual feasible z bounds the primal from above (weak
//! duality: cᵀx = zᵀA x ≤ bᵀz), so the phase-2 iterates are bounds all the
//! way down and the solve may stop as soon as one falls below what the
//! caller needs; the basis it stops on is solved afresh and checked before
//! its bound is returned ([`certified`]).
//!
//! The bound is for pruning only: a caller skips work when it is below a
//! best value by more than [`SLACK`] (relative), so that the rounding of a
//! few dozen pivots never prunes a combination that could win.

/// Relative slack a pruning caller leaves between a bound and a best value.
pub const SLACK: f64 = 1e-9;

/// A bound that holds for max cᵀx s.t. A x ≤ b, or `f64::INFINITY` when the
/// simplex could not give one (dual infeasible — the primal unbounded — or
/// its iteration cap reached). `a` holds the m rows of n entries each;
/// stops early once a bound below `stop_below` is found.
pub fn upper_bound(a: &[f64], b: &[f64], c: &[f64], stop_below: f64) -> f64 {
    let (m, n) = (b.len(), c.len());
    debug_assert_eq!(a.len(), m * n);
    let mut t = Tableau::phase_one(a, c, m, n);
    if !t.run(m + n, f64::NEG_INFINITY) || t.rhs_objective() > EPS * t.scale {
        return f64::INFINITY;
    }
    t.drive_out_artificials(m);
    t.set_costs(b, m);
    if !t.run(m, stop_below) {
        return f64::INFINITY;
    }
    certified(a, b, c, &t.basis).unwrap_or(f64::INFINITY)
}

/// bᵀz for the basis the simplex ended on, with z solved afresh from
/// A_Bᵀ z_B = c (an LU of the n × n basis, so no rounding carried over from
/// the pivots) and checked: z_B ≥ 0 and Aᵀz = c to 1e-12. None where the
/// basis holds an artificial (a redundant row) or fails the check.
fn certified(a: &[f64], b: &[f64], c: &[f64], basis: &[usize]) -> Option<f64> {
    use nalgebra::{DMatrix, DVector};
    let (m, n) = (b.len(), c.len());
    if basis.iter().any(|&k| k >= m) {
        return None;
    }
    let at_b = DMatrix::from_fn(n, n, |j, r| a[basis[r] * n + j]);
    let z = at_b.clone().lu().solve(&DVector::from_column_slice(c))?;
    let big = z.amax().max(1.0);
    if z.iter().any(|&x| x < -1e-12 * big || !x.is_finite()) {
        return None;
    }
    let z = z.map(|x| x.max(0.0));
    let residual = (&at_b * &z - DVector::from_column_slice(c)).amax();
    if residual > 1e-12 * big {
        return None;
    }
    Some((0..n).map(|r| b[basis[r]] * z[r]).sum())
}

const EPS: f64 = 1e-12;
/// The smallest pivot element the ratio test takes (relative to the
/// problem's scale): tiny pivots blow the tableau's rounding up.
const PIVOT_TOL: f64 = 1e-9;

/// Rows: the n equalities Aᵀz = c (signs flipped so that c ≥ 0), then the
/// reduced-cost row. Columns: z (m), the artificials (n), the right side.
struct Tableau {
    rows: usize,
    cols: usize,
    t: Vec<f64>,
    basis: Vec<usize>,
    scale: f64,
    pivots: usize,
}

impl Tableau {
    fn phase_one(a: &[f64], c: &[f64], m: usize, n: usize) -> Tableau {
        let cols = m + n + 1;
        let mut t = vec![0.0; (n + 1) * cols];
        let mut scale: f64 = 1.0;
        for j in 0..n {
            let s = if c[j] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..m {
                t[j * cols + k] = s * a[k * n + j];
                scale = scale.max(a[k * n + j].abs());
            }
            t[j * cols + m + j] = 1.0;
            t[j * cols + m + n] = s * c[j];
        }
        // Phase-1 costs: minimise the sum of the artificials.
        for k in 0..cols {
            if (m..m + n).contains(&k) {
                continue;
            }
            t[n * cols + k] = -(0..n).map(|j| t[j * cols + k]).sum::<f64>();
        }
        Tableau {
            rows: n,
            cols,
            t,
            basis: (m..m + n).collect(),
            scale,
            pivots: 0,
        }
    }

    fn at(&self, r: usize, k: usize) -> f64 {
        self.t[r * self.cols + k]
    }

    fn rhs_objective(&self) -> f64 {
        -self.at(self.rows, self.cols - 1)
    }

    /// Simplex iterations over columns 0..enter_below until
    /// optimal (true) or the cap (false); in phase 2, also stops once the
    /// objective is below `stop_below`.
    fn run(&mut self, enter_below: usize, stop_below: f64) -> bool {
        let cap = 50 * (self.cols + self.rows);
        let bland_after = 4 * (self.cols + self.rows);
        loop {
            if self.rhs_objective() < stop_below {
                return true;
            }
            let tol = EPS * self.scale;
            // Dantzig's rule (the most negative reduced cost), and Bland's
            // (the first negative) once the pivots pass `bland_after`, which
            // cannot cycle.
            let costs = (0..enter_below).map(|k| (k, self.at(self.rows, k)));
            let entering = if self.pivots < bland_after {
                costs
                    .filter(|c| c.1 < -tol)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
            } else {
                costs.clone().find(|c| c.1 < -tol)
            };
            let Some((e, _)) = entering else {
                return true;
            };
            let mut leave: Option<(usize, f64)> = None;
            for r in 0..self.rows {
                let p = self.at(r, e);
                if p > PIVOT_TOL * self.scale {
                    let ratio = self.at(r, self.cols - 1) / p;
                    let better = leave.is_none_or(|(l, best)| {
                        ratio < best || (ratio == best && self.basis[r] < self.basis[l])
                    });
                    if better {
                        leave = Some((r, ratio));
                    }
                }
            }
            let Some((r, _)) = leave else {
                return false; // unbounded direction: no bound from here
            };
            self.pivot(r, e);
            if self.pivots > cap {
                return false;
            }
        }
    }

    fn pivot(&mut self, r: usize, e: usize) {
        let cols = self.cols;
        let p = self.at(r, e);
        for k in 0..cols {
            self.t[r * cols + k] /= p;
        }
        for q in 0..=self.rows {
            if q == r {
                continue;
            }
            let f = self.at(q, e);
            if f == 0.0 {
                continue;
            }
            for k in 0..cols {
                self.t[q * cols + k] -= f * self.t[r * cols + k];
            }
        }
        self.basis[r] = e;
        self.pivots += 1;
    }

    /// Artificials still basic (at 0) leave for any z column with a nonzero
    /// entry in their row; a row with none is redundant and keeps its
    /// artificial, which phase 2 never lets enter.
    fn drive_out_artificials(&mut self, m: usize) {
        for r in 0..self.rows {
            if self.basis[r] < m {
                continue;
            }
            if let Some(k) = (0..m).find(|&k| self.at(r, k).abs() > 1e-9 * self.scale) {
                self.pivot(r, k);
            }
        }
    }

    /// Phase-2 reduced costs of min bᵀz.
    fn set_costs(&mut self, b: &[f64], m: usize) {
        let (rows, cols) = (self.rows, self.cols);
        for k in 0..cols {
            let mut v = if k < m { b[k] } else { 0.0 };
            for r in 0..rows {
                let cb = if self.basis[r] < m {
                    b[self.basis[r]]
                } else {
                    0.0
                };
                v -= cb * self.at(r, k);
            }
            self.t[rows * cols + k] = v;
        }
        self.scale = self.scale.max(b.iter().fold(0.0, |s, x| s.max(x.abs())));
    }
}

#[cfg(test)]
mod tests {
    use super::upper_bound;

    /// max t s.t. t ≤ 1 − y, t ≤ 1 + y, t ≤ 3: the optimum 1 at y = 0.
    #[test]
    fn a_two_variable_program_has_its_optimum() {
        let a = [1.0, 1.0, -1.0, 1.0, 0.0, 1.0];
        let b = [1.0, 1.0, 3.0];
        let v = upper_bound(&a, &b, &[0.0, 1.0], f64::NEG_INFINITY);
        assert!((v - 1.0).abs() < 1e-12, "{v}");
    }

    /// 200 random programs in (y, t), y boxed in [−1, 1]³: the bound
    /// equals clarabel's optimum, lies above every feasible point, and does
    /// not fall when a constraint is dropped.
    #[test]
    fn random_programs_give_their_optimum() {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::NonnegativeConeT;
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let n = 4;
        let mut c = vec![0.0; n];
        c[n - 1] = 1.0;
        for _ in 0..200 {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for _ in 0..12 {
                a.extend((0..n - 1).map(|_| rnd()));
                a.push(1.0);
                b.push(rnd() + 1.5);
            }
            for j in 0..n - 1 {
                for sign in [1.0, -1.0] {
                    a.extend((0..n).map(|k| if k == j { sign } else { 0.0 }));
                    b.push(1.0);
                }
            }
            let m = b.len();
            let v = upper_bound(&a, &b, &c, f64::NEG_INFINITY);
            let rows: Vec<Vec<f64>> = (0..m).map(|k| a[k * n..(k + 1) * n].to_vec()).collect();
            let q: Vec<f64> = c.iter().map(|x| -x).collect();
            let x = crate::conic::solve(
                &CscMatrix::<f64>::zeros((n, n)),
                &q,
                &CscMatrix::from(rows.iter()),
                &b,
                &[NonnegativeConeT(m)],
                1e-10,
            )
            .unwrap();
            assert!(
                (v - x[n - 1]).abs() < 1e-8,
                "simplex {v}, clarabel {}",
                x[n - 1]
            );
            for _ in 0..20 {
                let y: Vec<f64> = (0..n - 1).map(|_| rnd()).collect();
                let t = (0..12)
                    .map(|k| b[k] - (0..n - 1).map(|j| a[k * n + j] * y[j]).sum::<f64>())
                    .fold(f64::INFINITY, f64::min);
                assert!(t <= v + 1e-9, "feasible t {t} above the bound {v}");
            }
            let dropped = upper_bound(&a[n..], &b[1..], &c, f64::NEG_INFINITY);
            assert!(dropped >= v - 1e-9);
        }
    }

    /// Unbounded above (t alone, no row bounds it): no bound.
    #[test]
    fn an_unbounded_program_gives_no_bound() {
        let v = upper_bound(&[1.0, 0.0], &[1.0], &[0.0, 1.0], f64::NEG_INFINITY);
        assert_eq!(v, f64::INFINITY);
    }
}
