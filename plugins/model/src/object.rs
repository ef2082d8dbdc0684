//! Object geometry: closest surface points, outward normals and the torque
//! scale ρ (largest distance from the centre to the surface).

use nalgebra::{Matrix3, Vector3};

/// A grasped object with its reference point at `center`.
#[derive(Clone, Debug, PartialEq)]
pub enum Object {
    /// Centre = centroid of the contacts, normals toward it (SynGrasp's auto object).
    Auto {
        /// centroid of the contact points
        center: Vector3<f64>,
    },
    /// Sphere.
    Sphere {
        /// centre
        center: Vector3<f64>,
        /// radius
        radius: f64,
    },
    /// Finite capped cylinder.
    Cylinder {
        /// centre
        center: Vector3<f64>,
        /// unit axis
        axis: Vector3<f64>,
        /// radius
        radius: f64,
        /// length
        length: f64,
    },
    /// Box with axes as the columns of `axes`.
    Box {
        /// centre
        center: Vector3<f64>,
        /// half extents along the axes
        half: Vector3<f64>,
        /// orthonormal axes (columns)
        axes: Matrix3<f64>,
    },
}

impl Object {
    /// Reference point o.
    pub fn center(&self) -> Vector3<f64> {
        match self {
            Object::Auto { center }
            | Object::Sphere { center, .. }
            | Object::Cylinder { center, .. }
            | Object::Box { center, .. } => *center,
        }
    }

    /// Largest distance from the centre to the surface (None for the auto object).
    pub fn max_radius(&self) -> Option<f64> {
        match self {
            Object::Auto { .. } => None,
            Object::Sphere { radius, .. } => Some(*radius),
            Object::Cylinder { radius, length, .. } => {
                Some((radius * radius + 0.25 * length * length).sqrt())
            }
            Object::Box { half, .. } => Some(half.norm()),
        }
    }

    /// Closest point of the surface to `p`, its outward unit normal, and the
    /// signed distance of `p` (negative inside). `None` for the auto object.
    pub fn closest(&self, p: &Vector3<f64>) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
        match self {
            Object::Auto { .. } => None,
            Object::Sphere { center, radius } => {
                let d = p - center;
                let r = d.norm();
                let n = if r > 1e-15 { d / r } else { Vector3::z() };
                Some((center + n * *radius, n, r - radius))
            }
            Object::Cylinder {
                center,
                axis,
                radius,
                length,
            } => {
                // Local frame: a = axis, radial in the plane ⟂ a.
                let d = p - center;
                let t = d.dot(axis);
                let radial = d - axis * t;
                let rho = radial.norm();
                let rhat = if rho > 1e-15 {
                    radial / rho
                } else {
                    any_perpendicular(axis)
                };
                let h = 0.5 * length;
                let sign = if t >= 0.0 { 1.0 } else { -1.0 };
                let inside = rho <= *radius && t.abs() <= h;
                if inside {
                    let d_side = radius - rho;
                    let d_cap = h - t.abs();
                    if d_side <= d_cap {
                        Some((center + axis * t + rhat * *radius, rhat, -d_side))
                    } else {
                        Some((center + axis * (sign * h) + rhat * rho, axis * sign, -d_cap))
                    }
                } else {
                    let tc = t.clamp(-h, h);
                    let rc = rho.min(*radius);
                    let q = center + axis * tc + rhat * rc;
                    let dist = (p - q).norm();
                    let n = if rho > *radius && t.abs() <= h {
                        rhat
                    } else if rho <= *radius {
                        axis * sign
                    } else {
                        (p - q) / dist
                    };
                    Some((q, n, dist))
                }
            }
            Object::Box { center, half, axes } => {
                let l = axes.transpose() * (p - center);
                let inside = (0..3).all(|i| l[i].abs() <= half[i]);
                if inside {
                    // Nearest face.
                    let (i, gap) = (0..3)
                        .map(|i| (i, half[i] - l[i].abs()))
                        .min_by(|a, b| a.1.total_cmp(&b.1))
                        .expect("three axes");
                    let s = if l[i] >= 0.0 { 1.0 } else { -1.0 };
                    let mut q = l;
                    q[i] = s * half[i];
                    let mut n = Vector3::zeros();
                    n[i] = s;
                    Some((center + axes * q, axes * n, -gap))
                } else {
                    let q = Vector3::from_fn(|i, _| l[i].clamp(-half[i], half[i]));
                    let dl = l - q;
                    let dist = dl.norm();
                    Some((center + axes * q, axes * (dl / dist), dist))
                }
            }
        }
    }
}

fn any_perpendicular(a: &Vector3<f64>) -> Vector3<f64> {
    handopt_core::tangent_basis(a).0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_side_and_cap() {
        let c = Object::Cylinder {
            center: Vector3::zeros(),
            axis: Vector3::z(),
            radius: 0.02,
            length: 0.1,
        };
        let (q, n, d) = c.closest(&Vector3::new(0.03, 0.0, 0.01)).unwrap();
        assert!((q - Vector3::new(0.02, 0.0, 0.01)).norm() < 1e-15);
        assert!((n - Vector3::x()).norm() < 1e-15 && (d - 0.01).abs() < 1e-15);
        let (_, n, d) = c.closest(&Vector3::new(0.0, 0.005, 0.06)).unwrap();
        assert!((n - Vector3::z()).norm() < 1e-15 && (d - 0.01).abs() < 1e-12);
        let (_, n, d) = c.closest(&Vector3::new(0.019, 0.0, 0.0)).unwrap();
        assert!((n - Vector3::x()).norm() < 1e-15 && (d + 0.001).abs() < 1e-12);
    }

    #[test]
    fn box_faces() {
        let b = Object::Box {
            center: Vector3::zeros(),
            half: Vector3::new(0.01, 0.02, 0.03),
            axes: Matrix3::identity(),
        };
        let (_, n, d) = b.closest(&Vector3::new(0.0, 0.025, 0.0)).unwrap();
        assert!((n - Vector3::y()).norm() < 1e-15 && (d - 0.005).abs() < 1e-12);
        assert!((b.max_radius().unwrap() - (0.0014f64).sqrt()).abs() < 1e-12);
    }
}
