//! The unbalanced joint torque before contact (article Eq. 17, docs/design.md §5.2)
//! and the spring pre-loads that minimise it (article Algorithms 2 and 3).
//!
//! For grasp g at posture θ_g and pre-loads θ0,
//!
//! ```text
//! q_g(θ0) = min over t ≥ 0 (tendon tensions), u free (direct drives)
//!           of ‖ R t + D u − τ_s ‖₂,     τ_s,j = k_j (θ_g,j + θ0_j),
//! ```
//!
//! with R the tendons' moment arms (pulley radii), D the direct drives and
//! k_j the joint springs (N·m). The overall measure is Q(θ0) = ‖(q_1 … q_G)‖
//! with the aggregate `l2` (the article), `sum` or `max`.
//!
//! The residual is affine in (θ0, t_g, u_g), so minimising Q over θ0 in its
//! box and every t_g ≥ 0, u_g at once is one convex problem: a QP for `l2`,
//! SOCPs for `sum` and `max`, solved here by clarabel ([`solve_convex`]).
//! The article's exhaustive grid ([`solve_grid`]) is exact too where it
//! separates: when no tendon or drive spans two fingers, Q² under `l2` is a
//! sum over fingers, so each finger's pre-loads are searched alone.

use crate::nnls;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{NonnegativeConeT, SecondOrderConeT, SupportedConeT, ZeroConeT};
use handopt_core::{Actuation, Error, GraspSystem, MetricParams, MetricValue, QualityMetric};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// How the grasps' unbalanced torques combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aggregate {
    /// ‖(q_1 … q_G)‖₂ (the article).
    L2,
    /// Σ q_g.
    Sum,
    /// max q_g.
    Max,
}

impl Aggregate {
    /// Parse `l2`, `sum` or `max`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "l2" => Ok(Aggregate::L2),
            "sum" => Ok(Aggregate::Sum),
            "max" => Ok(Aggregate::Max),
            _ => Err("l2, sum or max".into()),
        }
    }
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Aggregate::L2 => "l2",
            Aggregate::Sum => "sum",
            Aggregate::Max => "max",
        }
    }
    /// Combine per-grasp values.
    pub fn of(self, q: &[f64]) -> f64 {
        match self {
            Aggregate::L2 => q.iter().map(|x| x * x).sum::<f64>().sqrt(),
            Aggregate::Sum => q.iter().sum(),
            Aggregate::Max => q.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// The joint-level model of a hand shared by its grasps: moment arms,
/// springs, and each grasp's posture.
#[derive(Clone, Debug)]
pub struct TorqueModel {
    /// nq × na: tendon columns, then direct-drive columns.
    pub r: DMatrix<f64>,
    /// Number of tendon columns (tensions ≥ 0); the rest are direct drives.
    pub n_tendons: usize,
    /// Spring stiffness per joint (N·m/rad).
    pub k: Vec<f64>,
    /// Joint names.
    pub joints: Vec<String>,
    /// Finger of each joint.
    pub finger: Vec<usize>,
    /// Pre-load bounds per joint.
    pub bounds: Vec<(f64, f64)>,
    /// The design parameter naming each joint's pre-load, if any.
    pub names: Vec<Option<String>>,
    /// The design's pre-loads.
    pub preload: Vec<f64>,
    /// (grasp name, posture) of each grasp.
    pub grasps: Vec<(String, Vec<f64>)>,
}

/// The unbalanced torque of one grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspTorque {
    /// q_g (N·m).
    pub value: f64,
    /// Tendon tensions t (N).
    pub tensions: Vec<f64>,
    /// Direct-drive torques u (N·m).
    pub drive_torques: Vec<f64>,
    /// R t + D u − τ_s per joint (N·m).
    pub residual: Vec<f64>,
    /// Tendons at zero tension.
    pub active_set: Vec<usize>,
}

impl TorqueModel {
    /// The model of these grasps (all of one hand with tendon actuation).
    pub fn of(grasps: &[&GraspSystem]) -> Result<Self, Error> {
        let first = grasps
            .first()
            .ok_or_else(|| Error::input("preload", "grasp", "at least one grasp"))?;
        let js = first.joints.as_ref().ok_or_else(|| {
            Error::input(
                &first.name,
                "posture",
                "a grasp with a hand posture (a hand file); a linearised grasp has none",
            )
        })?;
        let (r, k) = match &first.actuation {
            Actuation::Tendon { r, ks, .. } => (r.clone(), ks.clone()),
            Actuation::Synergy { .. } => {
                return Err(Error::input(
                    &first.name,
                    "actuation",
                    "tendon actuation (tendons, springs): the unbalanced torque needs moment arms and joint springs, and this grasp has synergies",
                ));
            }
        };
        if k.iter().all(|&x| x == 0.0) {
            return Err(Error::input(
                &first.name,
                "spring_nm_per_rad",
                "joint springs on the tendon joints: without springs the unbalanced torque does not depend on the pre-loads",
            ));
        }
        let mut model = TorqueModel {
            r,
            n_tendons: js.n_tendons,
            k,
            joints: first.joint_names.clone(),
            finger: js.finger.clone(),
            bounds: js.preload_bounds.clone(),
            names: js.preload_names.clone(),
            preload: js.preload.clone(),
            grasps: Vec::new(),
        };
        for g in grasps {
            let j = g
                .joints
                .as_ref()
                .ok_or_else(|| Error::input(&g.name, "posture", "a grasp with a hand posture"))?;
            model.grasps.push((g.name.clone(), j.posture.clone()));
        }
        Ok(model)
    }

    /// Joints whose pre-load matters (those with a spring).
    pub fn variables(&self) -> Vec<usize> {
        (0..self.k.len()).filter(|&j| self.k[j] > 0.0).collect()
    }

    fn nonneg(&self) -> Vec<bool> {
        (0..self.r.ncols()).map(|c| c < self.n_tendons).collect()
    }

    /// q_g for grasp `g` at pre-loads `theta0` (all joints): by NNLS, or in
    /// closed form per actuator when no two act on a common joint.
    pub fn grasp(&self, g: usize, theta0: &[f64]) -> GraspTorque {
        let q = &self.grasps[g].1;
        let tau = DVector::from_fn(self.k.len(), |j, _| self.k[j] * (q[j] + theta0[j]));
        let s = if self.columns_disjoint() {
            self.closed_form(&tau)
        } else {
            nnls::solve(&self.r, &tau, &self.nonneg())
        };
        GraspTorque {
            value: s.norm(),
            tensions: s.x.iter().take(self.n_tendons).copied().collect(),
            drive_torques: s.x.iter().skip(self.n_tendons).copied().collect(),
            residual: s.residual.iter().copied().collect(),
            active_set: s.active.clone(),
        }
    }

    /// Q(θ0) under an aggregate (closed form when the actuator columns are
    /// disjoint, as on hands with one tendon per finger; NNLS otherwise).
    pub fn objective(&self, theta0: &[f64], agg: Aggregate) -> f64 {
        let closed = self.columns_disjoint();
        let q: Vec<f64> = (0..self.grasps.len())
            .map(|g| {
                if closed {
                    self.grasp_sq_closed_form(g, theta0).sqrt()
                } else {
                    self.grasp(g, theta0).value
                }
            })
            .collect();
        agg.of(&q)
    }

    /// The least-squares solution when the columns are disjoint: each
    /// actuator's value is the projection rᵀτ / rᵀr (≥ 0 for a tendon).
    fn closed_form(&self, tau: &DVector<f64>) -> nnls::Nnls {
        let na = self.r.ncols();
        let mut x = DVector::zeros(na);
        let mut active = Vec::new();
        for c in 0..na {
            let col = self.r.column(c);
            let rr = col.norm_squared();
            let v = if rr > 0.0 { col.dot(tau) / rr } else { 0.0 };
            if c < self.n_tendons && v <= 0.0 {
                active.push(c);
            } else {
                x[c] = v;
            }
        }
        let residual = &self.r * &x - tau;
        nnls::Nnls {
            x,
            residual,
            active,
            iterations: 0,
        }
    }

    /// Whether no two actuator columns act on a common joint: then the
    /// least-squares problem splits per column and has a closed form
    /// ([`TorqueModel::grasp_sq_closed_form`]).
    pub fn columns_disjoint(&self) -> bool {
        (0..self.r.nrows()).all(|j| {
            (0..self.r.ncols())
                .filter(|&c| self.r[(j, c)] != 0.0)
                .count()
                <= 1
        })
    }

    /// q_g² in closed form when the columns are disjoint: per column c with
    /// joints S_c, the residual on S_c is τ_S minus its projection on r_c
    /// (for a tendon only when rᵀτ > 0: a tendon cannot push); joints no
    /// actuator reaches keep all of τ. Equal to the NNLS value (tested).
    pub fn grasp_sq_closed_form(&self, g: usize, theta0: &[f64]) -> f64 {
        let q = &self.grasps[g].1;
        let (nq, na) = self.r.shape();
        let mut total = 0.0;
        let mut covered = vec![false; nq];
        for c in 0..na {
            let (mut rt, mut rr, mut tt) = (0.0, 0.0, 0.0);
            for j in 0..nq {
                let rj = self.r[(j, c)];
                if rj != 0.0 {
                    let tau = self.k[j] * (q[j] + theta0[j]);
                    rt += rj * tau;
                    rr += rj * rj;
                    tt += tau * tau;
                    covered[j] = true;
                }
            }
            let tendon = c < self.n_tendons;
            total += if rr > 0.0 && (!tendon || rt > 0.0) {
                (tt - rt * rt / rr).max(0.0)
            } else {
                tt
            };
        }
        for j in (0..nq).filter(|&j| !covered[j]) {
            let tau = self.k[j] * (q[j] + theta0[j]);
            total += tau * tau;
        }
        total
    }

    /// Whether every tendon and drive acts on one finger only.
    pub fn separable(&self) -> bool {
        (0..self.r.ncols()).all(|c| {
            let fingers: Vec<usize> = (0..self.r.nrows())
                .filter(|&j| self.r[(j, c)] != 0.0)
                .map(|j| self.finger[j])
                .collect();
            fingers.windows(2).all(|w| w[0] == w[1])
        })
    }
}

/// The `unbalanced_torque` metric: q_g of the grasp at the design's pre-loads.
#[derive(Clone, Copy, Debug)]
pub struct UnbalancedTorque;

impl QualityMetric for UnbalancedTorque {
    fn id(&self) -> &str {
        "unbalanced_torque"
    }
    fn description(&self) -> &str {
        "unbalanced joint torque before contact (article Eq. 17): min over tensions ≥ 0 and drive torques of ‖R t + D u − K(θ + θ0)‖, N·m (lower is better)"
    }
    fn evaluate(&self, g: &GraspSystem, _: &MetricParams) -> Result<MetricValue, Error> {
        let m = TorqueModel::of(&[g])?;
        let t = m.grasp(0, &m.preload);
        Ok(MetricValue::ok(t.value)
            .detail("tensions", t.tensions)
            .detail("drive_torques", t.drive_torques)
            .detail("residual", t.residual)
            .detail("active_set", t.active_set))
    }
}

/// A pre-load solution.
#[derive(Clone, Debug)]
pub struct Preload {
    /// θ0 per joint (rad), on the grid of the step.
    pub theta0: Vec<f64>,
    /// Q at `theta0`.
    pub objective: f64,
    /// The continuous optimum's θ0 and Q (the convex method; the grid's own
    /// optimum for the grid method).
    pub continuous: (Vec<f64>, f64),
    /// Points evaluated by the grid search (0 for the convex method).
    pub grid_points: u64,
}

/// Exact continuous optimum of Q over θ0 in its box and all tensions and
/// drive torques: one QP (`l2`) or SOCP (`sum`, `max`) by clarabel.
pub fn solve_convex(m: &TorqueModel, agg: Aggregate) -> Result<(Vec<f64>, f64), Error> {
    let vars = m.variables();
    let (nq, na, ng, nv) = (m.k.len(), m.r.ncols(), m.grasps.len(), vars.len());
    // x = [θ0 (nv) | (t, u) per grasp (na each) | r per grasp (nq each) | s per grasp | z]
    let (o_a, o_r) = (nv, nv + ng * na);
    let o_s = o_r + ng * nq;
    let o_z = o_s + ng;
    let n = o_z + 1;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    // Residuals: r_g = R a_g − K θ0 − K θ_g  ⇔  R a_g − K S θ0 − r_g = K θ_g,
    // in units of the stiffest spring σ (tensions and residuals scaled by
    // 1/σ, the same minimiser): a stiffness of 1e12 N·m/rad, inside the
    // stated range, left clarabel "primal infeasible" unscaled.
    let sigma = m.k.iter().copied().fold(0.0, f64::max);
    let sigma = if sigma > 0.0 { sigma } else { 1.0 };
    let k: Vec<f64> = m.k.iter().map(|x| x / sigma).collect();
    for (g, (_, q)) in m.grasps.iter().enumerate() {
        for j in 0..nq {
            let mut row = vec![0.0; n];
            for c in 0..na {
                row[o_a + g * na + c] = m.r[(j, c)];
            }
            if let Some(v) = vars.iter().position(|&x| x == j) {
                row[v] = -k[j];
            }
            row[o_r + g * nq + j] = -1.0;
            rows.push(row);
            b.push(k[j] * (q[j] + if vars.contains(&j) { 0.0 } else { m.preload[j] }));
        }
    }
    let mut cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(ng * nq)];
    // Bounds and tensions: −θ0 ≤ −lo, θ0 ≤ hi, −t ≤ 0.
    let mut nonneg = 0;
    for (v, &j) in vars.iter().enumerate() {
        let (lo, hi) = m.bounds[j];
        let mut row = vec![0.0; n];
        row[v] = -1.0;
        rows.push(row);
        b.push(-lo);
        let mut row = vec![0.0; n];
        row[v] = 1.0;
        rows.push(row);
        b.push(hi);
        nonneg += 2;
    }
    for g in 0..ng {
        for c in 0..m.n_tendons {
            let mut row = vec![0.0; n];
            row[o_a + g * na + c] = -1.0;
            rows.push(row);
            b.push(0.0);
            nonneg += 1;
        }
    }
    if agg == Aggregate::Max {
        for g in 0..ng {
            // s_g ≤ z.
            let mut row = vec![0.0; n];
            row[o_s + g] = 1.0;
            row[o_z] = -1.0;
            rows.push(row);
            b.push(0.0);
            nonneg += 1;
        }
    }
    cones.push(NonnegativeConeT(nonneg));
    let mut p = vec![vec![0.0; n]; n];
    let mut qv = vec![0.0; n];
    match agg {
        Aggregate::L2 => {
            for i in o_r..o_s {
                p[i][i] = 2.0;
            }
        }
        Aggregate::Sum | Aggregate::Max => {
            // (s_g, r_g) ∈ SOC.
            for g in 0..ng {
                let mut row = vec![0.0; n];
                row[o_s + g] = -1.0;
                rows.push(row);
                b.push(0.0);
                for j in 0..nq {
                    let mut row = vec![0.0; n];
                    row[o_r + g * nq + j] = -1.0;
                    rows.push(row);
                    b.push(0.0);
                }
                cones.push(SecondOrderConeT(nq + 1));
            }
            if agg == Aggregate::Sum {
                for g in 0..ng {
                    qv[o_s + g] = 1.0;
                }
            } else {
                qv[o_z] = 1.0;
            }
        }
    }
    let pm = CscMatrix::from(p.iter());
    let am = CscMatrix::from(rows.iter());
    let x = crate::conic::solve(&pm, &qv, &am, &b, &cones, crate::conic::PRELOAD_TOL)
        .map_err(|e| Error::Failed(format!("the pre-load problem did not solve ({e})")))?;
    let mut theta0 = m.preload.clone();
    for (v, &j) in vars.iter().enumerate() {
        let (lo, hi) = m.bounds[j];
        theta0[j] = x[v].clamp(lo, hi);
    }
    let q = m.objective(&theta0, agg);
    Ok((theta0, q))
}

/// The smallest grid step accepted (rad): a microradian is far below any
/// spring's setting precision, and it bounds every grid axis.
pub const MIN_STEP_RAD: f64 = 1e-6;
/// The most values one pre-load's grid axis may have (8 MB of f64).
pub const MAX_AXIS_POINTS: f64 = 1e6;

/// The number of grid values of joint `j`'s pre-load, without forming them.
fn axis_len(m: &TorqueModel, j: usize, step: f64) -> f64 {
    let (lo, hi) = m.bounds[j];
    ((hi - lo) / step + 1e-9).floor() + 1.0
}

/// Every pre-load's grid axis within [`MAX_AXIS_POINTS`], checked before
/// any axis is allocated.
fn check_axes(m: &TorqueModel, step: f64) -> Result<(), Error> {
    for j in 0..m.bounds.len() {
        let n = axis_len(m, j, step);
        if !(n.is_finite() && n <= MAX_AXIS_POINTS) {
            let (lo, hi) = m.bounds[j];
            return Err(Error::input(
                "preload",
                "step",
                format!(
                    "a step giving at most {MAX_AXIS_POINTS:e} values per pre-load: bounds [{}, {}] at step {} give {n:.3e}",
                    handopt_core::short(lo),
                    handopt_core::short(hi),
                    handopt_core::short(step)
                ),
            ));
        }
    }
    Ok(())
}

/// The grid values of joint `j`'s pre-load: lo, lo + step, …, ≤ hi.
fn axis(m: &TorqueModel, j: usize, step: f64) -> Vec<f64> {
    let (lo, hi) = m.bounds[j];
    let n = ((hi - lo) / step + 1e-9).floor() as usize;
    (0..=n)
        .map(|i| round_grid(lo + i as f64 * step, step))
        .collect()
}

/// A value on the step's grid, free of accumulated round-off (0.01 · 7 = 0.07).
fn round_grid(x: f64, step: f64) -> f64 {
    let k = (x / step).round();
    let digits = (-step.log10()).ceil().max(0.0) as i32 + 2;
    let f = 10f64.powi(digits);
    (k * step * f).round() / f
}

/// Round a continuous θ0 to the grid, then polish it: move the pre-loads of
/// one finger at a time by −1, 0 or +1 step each (every combination: 26 moves
/// for three joints) while Q decreases. Joint moves matter: Q is flat along
/// K⁻¹r of each finger (the tendon takes up the difference), so the best
/// grid point often differs from the rounded optimum in several joints.
pub fn round_and_polish(m: &TorqueModel, theta: &[f64], step: f64, agg: Aggregate) -> Vec<f64> {
    let vars = m.variables();
    let mut x = theta.to_vec();
    for &j in &vars {
        let (lo, hi) = m.bounds[j];
        let k = ((x[j] - lo) / step).round();
        x[j] = round_grid((lo + k * step).clamp(lo, hi), step);
    }
    let mut fingers: Vec<usize> = vars.iter().map(|&j| m.finger[j]).collect();
    fingers.dedup();
    let groups: Vec<Vec<usize>> = fingers
        .iter()
        .map(|&f| vars.iter().copied().filter(|&j| m.finger[j] == f).collect())
        .collect();
    for grp in &groups {
        slide_along_tendon(m, &mut x, theta, grp, step, agg);
    }
    let mut q_prev = f64::INFINITY;
    // For `max`, moves are compared by the grasps' torques sorted from the
    // largest down (lexicographic minimax), so a move that lowers one of
    // several tied maxima counts as progress.
    let closed = m.columns_disjoint();
    let score = |t: &[f64]| -> Vec<f64> {
        let mut q: Vec<f64> = (0..m.grasps.len())
            .map(|g| {
                if closed {
                    m.grasp_sq_closed_form(g, t).sqrt()
                } else {
                    m.grasp(g, t).value
                }
            })
            .collect();
        match agg {
            Aggregate::Max => {
                q.sort_by(|a, b| b.total_cmp(a));
                q
            }
            _ => vec![agg.of(&q)],
        }
    };
    let better = |a: &[f64], b: &[f64]| -> bool {
        for (x, y) in a.iter().zip(b) {
            if *x < y - 1e-15 * y.abs().max(1.0) {
                return true;
            }
            if *x > y + 1e-15 * y.abs().max(1.0) {
                return false;
            }
        }
        false
    };
    let mut best = score(&x);
    for _ in 0..10_000 {
        let mut improved = false;
        for grp in &groups {
            let moves = 3usize.pow(grp.len() as u32);
            for mv in 0..moves {
                let mut y = x.clone();
                let mut rem = mv;
                let mut ok = true;
                for &j in grp {
                    let d = (rem % 3) as f64 - 1.0;
                    rem /= 3;
                    let v = round_grid(x[j] + d * step, step);
                    ok &= v >= m.bounds[j].0 - 1e-12 && v <= m.bounds[j].1 + 1e-12;
                    y[j] = v;
                }
                if !ok || y == x {
                    continue;
                }
                let q = score(&y);
                if better(&q, &best) {
                    best = q;
                    x = y;
                    improved = true;
                }
            }
        }
        if !improved {
            // Slide again along each tendon's segment through the current point.
            let q_now = m.objective(&x, agg);
            if q_now >= q_prev {
                break;
            }
            q_prev = q_now;
            for grp in &groups {
                let base = x.clone();
                slide_along_tendon(m, &mut x, &base, grp, step, agg);
            }
            best = score(&x);
        }
    }
    x
}

/// The continuous optimum is not a point: moving a finger's pre-loads along
/// d = K⁻¹ r (r its tendon's moment arms) raises τ_s by r·s, which the
/// tendon takes up, so no grasp's torque changes while the tensions stay
/// ≥ 0. Round points along that segment and keep the best for this finger
/// (of equal ones, the smallest total pre-load).
fn slide_along_tendon(
    m: &TorqueModel,
    x: &mut [f64],
    theta: &[f64],
    grp: &[usize],
    step: f64,
    agg: Aggregate,
) {
    let cols: Vec<usize> = (0..m.n_tendons)
        .filter(|&c| grp.iter().any(|&j| m.r[(j, c)] != 0.0))
        .collect();
    let [c] = cols[..] else {
        return;
    };
    let d: Vec<f64> = grp.iter().map(|&j| m.r[(j, c)] / m.k[j]).collect();
    let (mut s_lo, mut s_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (k, &j) in grp.iter().enumerate() {
        if d[k] != 0.0 {
            let (a, b) = (
                (m.bounds[j].0 - theta[j]) / d[k],
                (m.bounds[j].1 - theta[j]) / d[k],
            );
            s_lo = s_lo.max(a.min(b));
            s_hi = s_hi.min(a.max(b));
        }
    }
    let dmax = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if !(s_lo.is_finite() && s_hi.is_finite() && s_hi > s_lo && dmax > 0.0) {
        return;
    }
    let n = (((s_hi - s_lo) * dmax / step).ceil() as usize * 2).clamp(1, 2000);
    // Ties (Q equal to round-off) go to the smaller total pre-load: the
    // least spring wind-up that reaches the optimum.
    let total = |y: &[f64]| grp.iter().map(|&j| y[j]).sum::<f64>();
    let mut best = (m.objective(x, agg), x.to_vec());
    for i in 0..=n {
        let sv = s_lo + (s_hi - s_lo) * i as f64 / n as f64;
        let mut y = x.to_vec();
        for (k, &j) in grp.iter().enumerate() {
            let (lo, hi) = m.bounds[j];
            let v = theta[j] + d[k] * sv;
            y[j] = round_grid((lo + ((v - lo) / step).round() * step).clamp(lo, hi), step);
        }
        let q = m.objective(&y, agg);
        let tie = (q - best.0).abs() <= 1e-12 * best.0.max(1e-300);
        if (q < best.0 && !tie) || (tie && total(&y) < total(&best.1)) {
            best = (q, y);
        }
    }
    x.copy_from_slice(&best.1);
}

/// The article's method with the exact convex solve: continuous optimum,
/// then rounded to the grid and polished.
///
/// The polish is a local search. For `sum` and `max` (which do not separate
/// by finger) it can miss the best grid point by a little; where the whole
/// grid has at most [`QP_GRID_CHECK`] points, that grid is searched too and
/// the better point kept, so the result is never worse than the grid's.
pub fn solve_qp(m: &TorqueModel, agg: Aggregate, step: f64) -> Result<Preload, Error> {
    check_axes(m, step)?;
    let (cont, qc) = solve_convex(m, agg)?;
    let theta0 = round_and_polish(m, &cont, step, agg);
    let mut p = Preload {
        objective: m.objective(&theta0, agg),
        theta0,
        continuous: (cont, qc),
        grid_points: 0,
    };
    let full: f64 = m
        .variables()
        .iter()
        .map(|&j| axis_len(m, j, step))
        .product();
    if agg != Aggregate::L2 && full <= QP_GRID_CHECK {
        let g = solve_grid(m, agg, step)?;
        p.grid_points = g.grid_points;
        if g.objective < p.objective {
            p.objective = g.objective;
            p.theta0 = g.theta0;
        }
    }
    Ok(p)
}

/// Largest full grid that `solve_qp` also searches for `sum` and `max`.
pub const QP_GRID_CHECK: f64 = 1e6;

/// Largest number of grid points one search may visit.
pub const GRID_MAX_POINTS: f64 = 1e9;

/// The article's exhaustive search on the grid (exact): per finger when the
/// problem separates (`l2` and no actuator spanning fingers), else the full
/// grid if it is small enough.
pub fn solve_grid(m: &TorqueModel, agg: Aggregate, step: f64) -> Result<Preload, Error> {
    solve_grid_observed(m, agg, step, &|_, _| {})
}

/// Points of the grid searched between two calls of a progress callback.
const GRID_BLOCK: usize = 1 << 16;

/// [`solve_grid`], calling `progress(done, total)` (grid points) after each
/// block of [`GRID_BLOCK`] points, from the calling thread.
pub fn solve_grid_observed(
    m: &TorqueModel,
    agg: Aggregate,
    step: f64,
    progress: &dyn Fn(u64, u64),
) -> Result<Preload, Error> {
    check_axes(m, step)?;
    let vars = m.variables();
    let sizes: Vec<f64> = vars.iter().map(|&j| axis_len(m, j, step)).collect();
    let full: f64 = sizes.iter().product();
    let groups: Vec<Vec<usize>> = if agg == Aggregate::L2 && m.separable() {
        let mut fingers: Vec<usize> = vars.iter().map(|&j| m.finger[j]).collect();
        fingers.dedup();
        fingers
            .iter()
            .map(|&f| vars.iter().copied().filter(|&j| m.finger[j] == f).collect())
            .collect()
    } else {
        if full > GRID_MAX_POINTS {
            return Err(Error::input(
                "preload",
                "method",
                format!(
                    "a grid search that can finish: the full grid has {full:.3e} points ({} pre-loads at step {step}), and it does not separate by finger ({}); use method qp (exact), or aggregate l2 on a hand whose tendons each act on one finger",
                    vars.len(),
                    if agg != Aggregate::L2 {
                        "the aggregate is not l2"
                    } else {
                        "an actuator spans fingers"
                    }
                ),
            ));
        }
        vec![vars.clone()]
    };
    for grp in &groups {
        let pts: f64 = grp.iter().map(|&j| axis_len(m, j, step)).product();
        if pts > GRID_MAX_POINTS {
            return Err(Error::input(
                "preload",
                "step",
                format!(
                    "a step giving at most {GRID_MAX_POINTS:.0e} points per finger, got {pts:.3e}"
                ),
            ));
        }
    }
    let all: u64 = groups
        .iter()
        .map(|g| g.iter().map(|&j| axis_len(m, j, step)).product::<f64>() as u64)
        .sum();
    let mut theta = m.preload.clone();
    let mut visited = 0u64;
    for grp in &groups {
        let seen = |k: u64| progress(visited + k, all);
        let (best, n) = search_group(m, grp, &theta, step, agg, groups.len() == 1, &seen);
        visited += n;
        for (k, &j) in grp.iter().enumerate() {
            theta[j] = best[k];
        }
    }
    let q = m.objective(&theta, agg);
    Ok(Preload {
        objective: q,
        continuous: (theta.clone(), q),
        theta0: theta,
        grid_points: visited,
    })
}

/// Exhaustive search of one group of pre-loads, the others held at `base`.
/// With `whole`, the objective is the aggregate itself; otherwise the group's
/// share of Q² (its fingers' joints only), which is exact for `l2`.
fn search_group(
    m: &TorqueModel,
    grp: &[usize],
    base: &[f64],
    step: f64,
    agg: Aggregate,
    whole: bool,
    progress: &dyn Fn(u64),
) -> (Vec<f64>, u64) {
    let axes: Vec<Vec<f64>> = grp.iter().map(|&j| axis(m, j, step)).collect();
    let total: usize = axes.iter().map(Vec::len).product();
    // The finger's sub-model: its joints and the actuators acting on them.
    let sub = if whole {
        None
    } else {
        Some(finger_model(m, grp))
    };
    let closed = sub.as_ref().is_some_and(|(sm, _)| sm.columns_disjoint());
    let decode = |k: usize| -> Vec<f64> {
        let mut rem = k;
        let mut x: Vec<f64> = Vec::with_capacity(grp.len());
        for a in &axes {
            x.push(a[rem % a.len()]);
            rem /= a.len();
        }
        x
    };
    let score = |x: &[f64]| -> f64 {
        match &sub {
            Some((sm, idx)) => {
                let mut t = sm.preload.clone();
                for (k2, &i) in idx.iter().enumerate() {
                    t[i] = x[k2];
                }
                (0..sm.grasps.len())
                    .map(|g| {
                        if closed {
                            sm.grasp_sq_closed_form(g, &t)
                        } else {
                            sm.grasp(g, &t).value.powi(2)
                        }
                    })
                    .sum()
            }
            None => {
                let mut t = base.to_vec();
                for (k2, &j) in grp.iter().enumerate() {
                    t[j] = x[k2];
                }
                m.objective(&t, agg)
            }
        }
    };
    // Ties (scores equal to 1e-12 of the objective's scale at the start:
    // round-off) go to the smaller total pre-load, as the QP's polish does
    // (the least spring wind-up that reaches the optimum), then to the lower
    // index. The key is compared exactly (scores quantised), so the
    // parallel reduction is deterministic.
    let start = m.objective(base, agg);
    let scale = if whole { start } else { start * start };
    let quantum = 1e-12 * scale.max(1e-300);
    let key = |k: usize| {
        let x = decode(k);
        let q = score(&x);
        let rounded = if q.is_finite() {
            (q / quantum).round() * quantum
        } else {
            q
        };
        (rounded, x.iter().sum::<f64>(), k, q)
    };
    let better =
        |a: &(f64, f64, usize, f64), b: &(f64, f64, usize, f64)| (b.0, b.1, b.2) < (a.0, a.1, a.2);
    // Blocks in turn, each searched in parallel: the order of the reduction
    // does not matter (the key is a total order), and progress is reported
    // between blocks.
    let none = (f64::INFINITY, f64::INFINITY, usize::MAX, f64::INFINITY);
    let pick = |a, b| if better(&a, &b) { b } else { a };
    let mut best4 = none;
    for lo in (0..total).step_by(GRID_BLOCK) {
        let hi = (lo + GRID_BLOCK).min(total);
        let b = (lo..hi).into_par_iter().map(key).reduce(|| none, pick);
        best4 = pick(best4, b);
        progress(hi as u64);
    }
    let best = (best4.3, best4.2);
    let mut rem = best.1;
    let mut x = Vec::with_capacity(grp.len());
    for a in &axes {
        x.push(a[rem % a.len()]);
        rem /= a.len();
    }
    (x, total as u64)
}

/// The joints of `grp`'s finger and the actuators acting on them, as a model
/// of its own (index map from the group's joints into it).
fn finger_model(m: &TorqueModel, grp: &[usize]) -> (TorqueModel, Vec<usize>) {
    let f = m.finger[grp[0]];
    let rows: Vec<usize> = (0..m.k.len()).filter(|&j| m.finger[j] == f).collect();
    let cols: Vec<usize> = (0..m.r.ncols())
        .filter(|&c| rows.iter().any(|&j| m.r[(j, c)] != 0.0))
        .collect();
    let r = DMatrix::from_fn(rows.len(), cols.len(), |a, b| m.r[(rows[a], cols[b])]);
    let pick = |v: &[f64]| rows.iter().map(|&j| v[j]).collect::<Vec<_>>();
    let sub = TorqueModel {
        r,
        n_tendons: cols.iter().filter(|&&c| c < m.n_tendons).count(),
        k: pick(&m.k),
        joints: rows.iter().map(|&j| m.joints[j].clone()).collect(),
        finger: vec![f; rows.len()],
        bounds: rows.iter().map(|&j| m.bounds[j]).collect(),
        names: rows.iter().map(|&j| m.names[j].clone()).collect(),
        preload: pick(&m.preload),
        grasps: m.grasps.iter().map(|(n, q)| (n.clone(), pick(q))).collect(),
    };
    let idx = grp
        .iter()
        .map(|j| {
            rows.iter()
                .position(|r| r == j)
                .expect("joint of the finger")
        })
        .collect();
    (sub, idx)
}
