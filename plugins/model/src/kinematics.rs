//! Serial DH chains (SynGrasp's convention): the frame after joint k is
//! `T_{k+1} = T_k · Rz(θ_k + q_k) · Tz(d_k) · Tx(a_k) · Rx(α_k)`, `T_0` the finger
//! base. Joint k turns about the z axis of `T_k`; link k (moved by joint k) runs
//! from the origin of `T_k` to the origin of `T_{k+1}`.

use nalgebra::{Matrix4, Unit, Vector3};

/// One DH row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dh {
    /// α (rad)
    pub alpha: f64,
    /// a (length)
    pub a: f64,
    /// θ offset (rad)
    pub theta: f64,
    /// d (length)
    pub d: f64,
}

/// Homogeneous transform of one DH row at joint angle q.
pub fn dh_transform(row: &Dh, q: f64) -> Matrix4<f64> {
    let (st, ct) = (row.theta + q).sin_cos();
    let (sa, ca) = row.alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        row.a * ct, //
        st,
        ct * ca,
        -ct * sa,
        row.a * st, //
        0.0,
        sa,
        ca,
        row.d, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Frames T_0 … T_n of a chain at posture q (n + 1 frames).
pub fn chain_frames(base: &Matrix4<f64>, rows: &[Dh], q: &[f64]) -> Vec<Matrix4<f64>> {
    let mut t = *base;
    let mut out = Vec::with_capacity(rows.len() + 1);
    out.push(t);
    for (row, &qk) in rows.iter().zip(q) {
        t *= dh_transform(row, qk);
        out.push(t);
    }
    out
}

/// Origin of a frame.
pub fn origin(t: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])
}

/// z axis of a frame.
pub fn z_axis(t: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(t[(0, 2)], t[(1, 2)], t[(2, 2)])
}

/// Translational Jacobian columns of a point `p` carried by link `link`:
/// column k (k ≤ link) is `z_k × (p − o_k)`, later joints give zero.
pub fn point_jacobian(frames: &[Matrix4<f64>], link: usize, p: &Vector3<f64>) -> Vec<Vector3<f64>> {
    (0..frames.len() - 1)
        .map(|k| {
            if k <= link {
                z_axis(&frames[k]).cross(&(p - origin(&frames[k])))
            } else {
                Vector3::zeros()
            }
        })
        .collect()
}

/// An axis as a unit vector: finite components, not zero; scaled by its
/// largest component first, so that 1e155 or 1e-200 components normalise
/// exactly instead of overflowing (URDF and MJCF axes alike).
pub fn unit_axis(a: [f64; 3]) -> Option<Unit<Vector3<f64>>> {
    let v = Vector3::from(a);
    let m = v.amax();
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    Unit::try_new(v / m, 1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let rows = [
            Dh {
                alpha: -1.2,
                a: 0.0,
                theta: 0.1,
                d: 0.01,
            },
            Dh {
                alpha: 0.0,
                a: 0.04,
                theta: 0.0,
                d: 0.0,
            },
            Dh {
                alpha: 0.7,
                a: 0.03,
                theta: -0.2,
                d: 0.002,
            },
        ];
        let base = Matrix4::new_translation(&Vector3::new(0.01, 0.02, -0.03));
        let q = [0.3, 0.5, -0.4];
        let point = |q: &[f64]| {
            let f = chain_frames(&base, &rows, q);
            origin(&f[2]) + 0.4 * (origin(&f[3]) - origin(&f[2]))
        };
        let frames = chain_frames(&base, &rows, &q);
        let jac = point_jacobian(&frames, 2, &point(&q));
        for k in 0..3 {
            // Moving joint k with the point fixed on link 2 (rigidly attached).
            let h = 1e-6;
            let mut qp = q;
            qp[k] += h;
            let mut qm = q;
            qm[k] -= h;
            let fd = (point(&qp) - point(&qm)) / (2.0 * h);
            assert!((fd - jac[k]).norm() < 1e-8, "joint {k}: {fd} vs {}", jac[k]);
        }
    }
}
