//! Example handopt metric plugin: `stiffness_volume`, the object stiffness
//! of the compliant grasp.
//!
//! The quasi-static model gives the contact stiffness K (3nc × 3nc, contacts
//! in series with the hand's joints, springs and actuation); the object
//! then sits in a spring of stiffness K_o = Ĝ K Ĝᵀ (6 × 6), Ĝ the grasp
//! matrix with its torque rows divided by the torque scale ρ so that every
//! entry is in N/m. The metric is det(K_o)^(1/6), the geometric mean of its
//! eigenvalues: the radius of the sphere with the volume of the stiffness
//! ellipsoid, in N/m. Larger is stiffer. It depends on pulley radii and
//! springs through K, which handopt's built-in metrics expose only
//! indirectly.
//!
//! Configuration (JSON, optional): `{"log10": true}` reports log10 of the
//! value instead.

use handopt_plugin::{Grasp, PluginMetric};

/// The metric.
pub struct StiffnessVolume {
    log10: bool,
}

/// det of a small square matrix by Gaussian elimination with partial pivoting.
fn det(mut a: Vec<Vec<f64>>) -> f64 {
    let n = a.len();
    let mut d = 1.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        if a[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            a.swap(p, c);
            d = -d;
        }
        d *= a[c][c];
        let (top, rest) = a.split_at_mut(c + 1);
        let pivot = &top[c];
        for row in rest.iter_mut() {
            let f = row[c] / pivot[c];
            for (x, p) in row[c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
        }
    }
    d
}

impl PluginMetric for StiffnessVolume {
    const ID: &'static std::ffi::CStr = c"stiffness_volume";
    const DESCRIPTION: &'static std::ffi::CStr =
        c"object stiffness of the compliant grasp: det(G K Gᵀ)^(1/6) with torque rows over ρ, N/m (plugin example)";

    fn create(config: &str) -> Result<Self, String> {
        let c = config.trim();
        let log10 = match c {
            "" | "{}" => false,
            _ if c.replace(' ', "") == r#"{"log10":true}"# => true,
            _ if c.replace(' ', "") == r#"{"log10":false}"# => false,
            _ => {
                return Err(format!(
                    "unknown configuration {c}; expected {{}} or {{\"log10\": true}}"
                ));
            }
        };
        Ok(StiffnessVolume { log10 })
    }

    fn evaluate(&self, g: &Grasp<'_>) -> Result<f64, String> {
        let (gm, k) = (g.g(), g.k());
        let n = 3 * g.n_contacts();
        if k.nrows() != n || k.ncols() != n {
            return Err(
                "the grasp has no compliant stiffness (a singular grasp): nothing to measure"
                    .into(),
            );
        }
        let rho = if g.torque_scale() > 0.0 {
            g.torque_scale()
        } else {
            1.0
        };
        let gs = |r: usize, c: usize| gm.get(r, c) / if r >= 3 { rho } else { 1.0 };
        // K_o = Ĝ K Ĝᵀ.
        let gk: Vec<Vec<f64>> = (0..6)
            .map(|r| {
                (0..n)
                    .map(|c| (0..n).map(|m| gs(r, m) * k.get(m, c)).sum())
                    .collect()
            })
            .collect();
        let ko: Vec<Vec<f64>> = (0..6)
            .map(|r| {
                (0..6)
                    .map(|c| (0..n).map(|m| gk[r][m] * gs(c, m)).sum())
                    .collect()
            })
            .collect();
        let d = det(ko);
        if d <= 0.0 {
            return Ok(if self.log10 {
                f64::NEG_INFINITY.max(-300.0)
            } else {
                0.0
            });
        }
        let v = d.powf(1.0 / 6.0);
        Ok(if self.log10 { v.log10() } else { v })
    }
}

handopt_plugin::export_metric!("stiffness-volume", StiffnessVolume);
