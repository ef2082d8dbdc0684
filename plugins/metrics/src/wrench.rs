//! The grasp wrench space (docs/design.md §4.3): primitive wrenches, force closure,
//! Q_eps (L1 and L∞) and the hull volume.
//!
//! Each contact's friction cone is linearised with m edges of unit normal
//! component, f_ij = n_i + μ (cos(2πj/m) t1 + sin(2πj/m) t2) (or unit-length
//! edges), with the tangent basis of [`handopt_core::tangent_basis`]; the
//! primitive wrench is [f_ij ; (p_i − o) × f_ij / ρ], ρ the torque scale, in
//! contact-major order (row i·m + j). Force closure holds when the wrenches
//! have rank 6 and the origin is strictly inside their convex hull: the
//! min-weight LP  max s  s.t.  Σ α_k w_k = 0, Σ α_k = 1, α_k ≥ s  has s* > 1e-9
//! (solved by clarabel; s* < 0 measures how far the origin is outside).
//!
//! Soft-finger contacts (`contact_model = soft_finger`, torsional friction
//! γ) also carry a moment about their normal of up to γ f_n, independent of
//! the friction force (the linear soft-finger model): each edge gives two
//! wrenches, [f_ij ; ((p_i − o) × f_ij ± γ n_i) / ρ] (rows i·2m + 2j and
//! i·2m + 2j + 1), still contact-major.

use crate::keys::{CONE_KEYS, EDGE_UNIT, NUM_EDGES};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{NonnegativeConeT, ZeroConeT};
use handopt_core::linalg::rank;
use handopt_core::{
    ContactModel, Error, GraspSystem, MetricParams, MetricStatus, MetricValue, ParamKey,
    QualityMetric,
};
use nalgebra::{DMatrix, Vector3};

/// Threshold on the min-weight LP optimum for force closure.
pub const FC_MIN_WEIGHT: f64 = 1e-9;

/// Primitive wrenches (one row each) of a grasp's contacts.
pub fn primitive_wrenches(g: &GraspSystem, p: &MetricParams) -> Result<DMatrix<f64>, Error> {
    weighted_wrenches(g, p, None)
}

/// Primitive wrenches with contact i's edges scaled by `normal_forces[i]`
/// (the force-weighted GWS of the article's validation); `None` = unit.
pub fn weighted_wrenches(
    g: &GraspSystem,
    p: &MetricParams,
    normal_forces: Option<&[f64]>,
) -> Result<DMatrix<f64>, Error> {
    contact_wrenches(
        &g.name,
        &g.contacts,
        &g.object_center,
        (g.torque_scale, g.length_unit),
        p,
        normal_forces,
    )
}

/// [`weighted_wrenches`] of any contacts about `center` with torque scale
/// ρ, both in the grasp's length unit (e.g. the contacts an engine
/// reports, about the grasp's reference point): no grasp system of
/// mismatched parts is built for them. A soft finger's γ is given in
/// metres and taken into that unit.
pub fn contact_wrenches(
    name: &str,
    contacts: &[handopt_core::Contact],
    center: &Vector3<f64>,
    (torque_scale, unit): (f64, handopt_core::LengthUnit),
    p: &MetricParams,
    normal_forces: Option<&[f64]>,
) -> Result<DMatrix<f64>, Error> {
    let m = NUM_EDGES.get(p)?;
    let edge_unit = EDGE_UNIT.get(p)?;
    let gamma = ContactModel::of(p)?.1 / unit.metres();
    // ±γ about the normal (soft finger), or none.
    let twists: &[f64] = if gamma > 0.0 { &[1.0, -1.0] } else { &[0.0] };
    let per = m * twists.len();
    let rho = if torque_scale > 0.0 {
        torque_scale
    } else {
        1.0
    };
    let mut w = DMatrix::zeros(contacts.len() * per, 6);
    for (i, c) in contacts.iter().enumerate() {
        let (t1, t2) = c.tangents();
        let r = c.point - center;
        for j in 0..m {
            let th = std::f64::consts::TAU * j as f64 / m as f64;
            let f = c.normal + (t1 * th.cos() + t2 * th.sin()) * p.mu;
            // The edge's scale: unit length, and its contact's normal force.
            let scale = if edge_unit { 1.0 / f.norm() } else { 1.0 }
                * normal_forces.map_or(1.0, |fz| fz[i]);
            for (s, sign) in twists.iter().enumerate() {
                let tq = (r.cross(&f) + c.normal * (sign * gamma)) * (scale / rho);
                let row = i * per + j * twists.len() + s;
                for k in 0..3 {
                    w[(row, k)] = f[k] * scale;
                    w[(row, 3 + k)] = tq[k];
                }
            }
        }
    }
    // Overflowing coordinates (a contact at 1e308) would make the hulls
    // spin on infinities: refuse them here, for every wrench metric.
    if w.iter().any(|x| !x.is_finite()) {
        return Err(Error::input(
            name,
            "contacts",
            "contact points and normals whose wrenches are finite (a coordinate overflows)",
        ));
    }
    Ok(w)
}

/// The min-weight LP optimum s* (None if the solver fails).
pub fn min_weight(w: &DMatrix<f64>) -> Option<f64> {
    let n = w.nrows();
    if n == 0 {
        return None;
    }
    // x = (α_1..α_n, s); minimise −s.
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(7 + n);
    let mut b = Vec::with_capacity(7 + n);
    for k in 0..6 {
        let mut r: Vec<f64> = (0..n).map(|i| w[(i, k)]).collect();
        r.push(0.0);
        rows.push(r);
        b.push(0.0);
    }
    let mut r = vec![1.0; n];
    r.push(0.0);
    rows.push(r);
    b.push(1.0);
    for i in 0..n {
        let mut r = vec![0.0; n + 1];
        r[i] = -1.0;
        r[n] = 1.0;
        rows.push(r);
        b.push(0.0);
    }
    let a = CscMatrix::from(rows.iter());
    let pm = CscMatrix::<f64>::zeros((n + 1, n + 1));
    let mut q = vec![0.0; n + 1];
    q[n] = -1.0;
    let cones = [ZeroConeT(7), NonnegativeConeT(n)];
    let x = crate::conic::solve(&pm, &q, &a, &b, &cones, crate::conic::LP_TOL).ok()?;
    Some(x[n])
}

/// The `force_closure` metric: 1 or 0, with rank and the LP optimum.
#[derive(Clone, Copy, Debug)]
pub struct ForceClosure;

impl QualityMetric for ForceClosure {
    fn id(&self) -> &str {
        "force_closure"
    }
    fn description(&self) -> &str {
        "force closure of the linearised friction cones: rank 6 and the origin strictly inside (min-weight LP)"
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &CONE_KEYS
    }
    fn evaluate(&self, g: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        let w = primitive_wrenches(g, p)?;
        if w.nrows() == 0 {
            return Ok(MetricValue {
                value: 0.0,
                status: MetricStatus::Empty,
                details: Default::default(),
            }
            .detail("rank", 0));
        }
        let r = rank(&w.transpose());
        if r < 6 {
            let mut mv = MetricValue::ok(0.0)
                .detail("rank", r)
                .detail("min_weight", 0.0)
                .detail("num_wrenches", w.nrows());
            mv.status = MetricStatus::LowRank;
            return Ok(mv);
        }
        let s = min_weight(&w)
            .ok_or_else(|| Error::Failed("the force-closure LP did not solve".into()))?;
        let fc = s > FC_MIN_WEIGHT;
        Ok(MetricValue::ok(if fc { 1.0 } else { 0.0 })
            .detail("rank", r)
            .detail("min_weight", s)
            .detail("num_wrenches", w.nrows())
            .detail("torque_scale", g.torque_scale)
            .detail("force_closure", fc))
    }
}
