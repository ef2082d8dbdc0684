//! Small dense linear-algebra helpers on nalgebra matrices: ranks, bases of
//! ranges and null spaces, pseudo-inverses and subspace distances, all by SVD
//! with an explicit relative tolerance.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Relative tolerance used to decide ranks: a singular value `s` counts when
/// `s > RANK_RTOL * s_max`. Stated once so every rank decision agrees.
pub const RANK_RTOL: f64 = 1e-9;

/// Thin SVD by faer (U: m × k, singular values largest first, k = min(m, n)).
/// faer is used rather than nalgebra's SVD, which returned singular vectors off
/// by 1e-2 on rank-deficient maps (a test in `tests/actuation_forms.rs` caught it).
pub fn thin_svd(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let (m, n) = a.shape();
    let k = m.min(n);
    if k == 0 {
        return (DMatrix::zeros(m, 0), Vec::new());
    }
    let fa = faer::Mat::<f64>::from_fn(m, n, |i, j| a[(i, j)]);
    match fa.thin_svd() {
        Ok(svd) => {
            let u = svd.U();
            let s = svd.S().column_vector();
            let uu = DMatrix::from_fn(m, k, |i, j| u[(i, j)]);
            let ss = (0..k).map(|i| s[i]).collect();
            (uu, ss)
        }
        Err(_) => {
            // Fall back to nalgebra if faer's iteration does not converge.
            let svd = a.clone().svd(true, false);
            let mut idx: Vec<usize> = (0..k).collect();
            idx.sort_by(|&x, &y| svd.singular_values[y].total_cmp(&svd.singular_values[x]));
            let u = svd.u.expect("computed");
            let uu = DMatrix::from_fn(m, k, |i, j| u[(i, idx[j])]);
            (uu, idx.iter().map(|&i| svd.singular_values[i]).collect())
        }
    }
}

/// Singular values, largest first (empty for an empty matrix). nalgebra's
/// values are accurate (only its singular vectors were not, see [`thin_svd`])
/// and it is faster than faer on matrices this small.
pub fn singular_values(a: &DMatrix<f64>) -> Vec<f64> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Vec::new();
    }
    let mut s: Vec<f64> = a.singular_values().iter().copied().collect();
    s.sort_by(|x, y| y.total_cmp(x));
    s
}

/// Numerical rank with [`RANK_RTOL`].
pub fn rank(a: &DMatrix<f64>) -> usize {
    let s = singular_values(a);
    count_above(&s, RANK_RTOL)
}

fn count_above(s: &[f64], rtol: f64) -> usize {
    let smax = s.first().copied().unwrap_or(0.0);
    if smax <= 0.0 || !smax.is_finite() {
        return 0;
    }
    s.iter().filter(|&&x| x > rtol * smax).count()
}

/// Orthonormal basis (columns) of the range of `a`, with relative tolerance `rtol`.
pub fn range_basis(a: &DMatrix<f64>, rtol: f64) -> DMatrix<f64> {
    let (m, n) = a.shape();
    if m == 0 || n == 0 {
        return DMatrix::zeros(m, 0);
    }
    let (u, s) = thin_svd(a);
    let smax = s.first().copied().unwrap_or(0.0);
    let r = s.iter().filter(|&&x| smax > 0.0 && x > rtol * smax).count();
    u.columns(0, r).into_owned()
}

/// Orthonormal basis of the range of `a` keeping singular values above the
/// absolute threshold `tol` (use when `a` is a projection of a map whose own
/// scale sets what counts as zero).
pub fn range_basis_abs(a: &DMatrix<f64>, tol: f64) -> DMatrix<f64> {
    let (u, s) = thin_svd(a);
    let r = s.iter().filter(|&&x| x > tol).count();
    u.columns(0, r).into_owned()
}

/// Orthonormal basis (columns) of the null space of `a` (relative tolerance [`RANK_RTOL`]).
pub fn null_basis(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.ncols();
    if n == 0 {
        return DMatrix::zeros(0, 0);
    }
    // Null space of A = orthogonal complement of range(Aᵀ) in R^n.
    let r = range_basis(&a.transpose(), RANK_RTOL);
    complement(&r, n)
}

/// Orthonormal basis of N(A) for A of full row rank (r × n, r ≤ n), by a
/// Householder QR of Aᵀ: the last n − r columns of its Q. Two orders of
/// magnitude cheaper than [`null_basis`] (no SVD), and as orthonormal; it
/// does not decide the rank, and A's rows must be independent.
pub fn null_basis_full_rank(a: &DMatrix<f64>) -> DMatrix<f64> {
    let (r, n) = a.shape();
    let mut m = a.transpose();
    let mut vs: Vec<DVector<f64>> = Vec::with_capacity(r);
    for k in 0..r.min(n) {
        let mut v = m
            .view((k, k), (n - k, 1))
            .clone_owned()
            .column(0)
            .into_owned();
        let norm = v.norm();
        if norm == 0.0 {
            vs.push(DVector::zeros(n - k));
            continue;
        }
        v[0] += if v[0] >= 0.0 { norm } else { -norm };
        let vn = v.norm();
        v /= vn;
        // Apply H = I − 2 v vᵀ to the trailing block.
        for c in k..r {
            let mut col = m.view_mut((k, c), (n - k, 1));
            let d = 2.0 * v.dot(&col.column(0));
            col.column_mut(0).axpy(-d, &v, 1.0);
        }
        vs.push(v);
    }
    let mut q = DMatrix::<f64>::zeros(n, n.saturating_sub(r));
    for j in 0..n.saturating_sub(r) {
        q[(r + j, j)] = 1.0;
    }
    for (k, v) in vs.iter().enumerate().rev() {
        for j in 0..q.ncols() {
            let mut col = q.view_mut((k, j), (n - k, 1));
            let d = 2.0 * v.dot(&col.column(0));
            col.column_mut(0).axpy(-d, v, 1.0);
        }
    }
    q
}

/// Orthonormal basis of the orthogonal complement of the span of the
/// orthonormal columns `q` in R^n.
pub fn complement(q: &DMatrix<f64>, n: usize) -> DMatrix<f64> {
    let p = DMatrix::<f64>::identity(n, n) - q * q.transpose();
    // A projector's singular values are 0 or 1: an absolute threshold (a
    // relative one picks round-off when the complement is empty).
    range_basis_abs(&p, 0.5)
}

/// Moore–Penrose pseudo-inverse with [`RANK_RTOL`].
pub fn pinv(a: &DMatrix<f64>) -> DMatrix<f64> {
    let (m, n) = a.shape();
    if m == 0 || n == 0 {
        return DMatrix::zeros(n, m);
    }
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.iter().copied().fold(0.0_f64, f64::max);
    let tol = RANK_RTOL * smax;
    svd.pseudo_inverse(tol)
        .unwrap_or_else(|_| DMatrix::zeros(n, m))
}

/// Largest principal-angle sine between the spans of two orthonormal bases:
/// 0 when the subspaces are equal, 1 when one holds a direction orthogonal to
/// the other (or the dimensions differ).
pub fn subspace_distance(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    if a.ncols() != b.ncols() || a.nrows() != b.nrows() {
        return 1.0;
    }
    if a.ncols() == 0 {
        return 0.0;
    }
    let ra = a - b * (b.transpose() * a);
    let rb = b - a * (a.transpose() * b);
    let s1 = singular_values(&ra).first().copied().unwrap_or(0.0);
    let s2 = singular_values(&rb).first().copied().unwrap_or(0.0);
    s1.max(s2).min(1.0)
}

/// Cross-product matrix: `skew(r) * f == r × f`.
pub fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// Inverse of a symmetric positive-definite matrix by Cholesky, `None` when it
/// is not positive definite.
pub fn spd_inverse(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let sym = (a + a.transpose()) * 0.5;
    sym.cholesky().map(|c| c.inverse())
}

/// General inverse by LU, `None` when singular.
pub fn inverse(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    a.clone().try_inverse()
}

/// Reciprocal condition number `s_min / s_max` (0 for an empty or zero matrix).
pub fn rcond(a: &DMatrix<f64>) -> f64 {
    let s = singular_values(a);
    match (s.first(), s.last()) {
        (Some(&mx), Some(&mn)) if mx > 0.0 => mn / mx,
        _ => 0.0,
    }
}

/// Build a matrix from rows (all rows must have `ncols` entries; checked by callers).
pub fn from_rows(rows: &[Vec<f64>], ncols: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

/// Rows of a matrix, for writing human-readable files.
pub fn to_rows(a: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..a.nrows())
        .map(|i| a.row(i).iter().copied().collect())
        .collect()
}

/// Block-diagonal matrix of the given square blocks.
pub fn block_diag(blocks: &[DMatrix<f64>]) -> DMatrix<f64> {
    let n: usize = blocks.iter().map(|b| b.nrows()).sum();
    let m: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = DMatrix::zeros(n, m);
    let (mut r, mut c) = (0, 0);
    for b in blocks {
        out.view_mut((r, c), b.shape()).copy_from(b);
        r += b.nrows();
        c += b.ncols();
    }
    out
}

#[cfg(test)]
mod complement_tests {
    use super::*;

    #[test]
    fn null_basis_of_a_full_rank_square_matrix_is_empty() {
        let a = DMatrix::from_fn(6, 6, |i, j| if i == j { 2.0 } else { 0.1 * (i + j) as f64 });
        assert_eq!(null_basis(&a).ncols(), 0);
        let b = DMatrix::from_fn(2, 4, |i, j| (i * 4 + j) as f64 + 1.0);
        let n = null_basis(&b);
        assert_eq!(n.ncols(), 2);
        assert!((&b * &n).amax() < 1e-12);
    }

    /// The QR basis spans what the SVD basis spans, orthonormally, for
    /// 6 × m matrices like a grasp's G_C (and the square case is empty).
    #[test]
    fn the_full_rank_null_basis_equals_the_svd_one_as_a_subspace() {
        for m in [6usize, 7, 12, 27] {
            let a = DMatrix::from_fn(6, m, |i, j| {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * (i * j) as f64
            });
            let q = null_basis_full_rank(&a);
            let n = null_basis(&a);
            assert_eq!(q.ncols(), m - 6);
            assert_eq!(n.ncols(), m - 6);
            assert!((&a * &q).amax() < 1e-12 * a.amax());
            let eye = DMatrix::<f64>::identity(m - 6, m - 6);
            assert!((q.transpose() * &q - eye).amax() < 1e-12);
            if m > 6 {
                assert!((&q * q.transpose() - &n * n.transpose()).amax() < 1e-12);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_and_range_are_complementary() {
        let a = DMatrix::from_row_slice(2, 4, &[1.0, 2.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0]);
        let n = null_basis(&a);
        assert_eq!(n.ncols(), 2);
        assert!((&a * &n).norm() < 1e-12);
        assert_eq!(rank(&a), 2);
    }

    #[test]
    fn subspace_distance_ignores_basis_choice() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let b = DMatrix::from_row_slice(3, 2, &[s, s, s, -s, 0.0, 0.0]);
        assert!(subspace_distance(&a, &b) < 1e-12);
        let c = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((subspace_distance(&a, &c) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn skew_is_cross_product() {
        let r = Vector3::new(1.0, -2.0, 0.5);
        let f = Vector3::new(0.3, 0.1, -4.0);
        assert!((skew(&r) * f - r.cross(&f)).norm() < 1e-15);
    }
}
