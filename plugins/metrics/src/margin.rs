//! `pcr_margin`: the margin form of contact robustness (article Appendix B).
//!
//! With λ(y) = λ0 + E y and, per contact, the Euclidean distances of λ_i to
//! the three constraint boundaries,
//!
//! ```text
//! d_f = (μ λ_n − ‖λ_t‖) / √(1+μ²)     to the friction-cone surface
//! d_m = λ_n − f_min                   to the minimum-normal-force plane
//! d_M = f_max − ‖λ_i‖                 to the maximum-force sphere
//! ```
//!
//! the margin is d* = max_y min_{i,k} d_k(λ_i(y)) (newtons): the radius of the
//! largest ball of contact-force perturbations that violates no constraint.
//! It is a second-order cone program in (y, t) — maximise t subject to
//! d_k ≥ t — solved by clarabel. The metric is d* / σ_max(Ĝ_K^R), the
//! radius of the ball of object wrenches [δf; δm/ρ] (ρ the torque scale)
//! that the grasp resists without any contact leaving its constraints; 0 with
//! status `infeasible` when d* < 0 (the signed margin is in the details).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT,
    SolverStatus, SupportedConeT,
};
use handopt_core::linalg::{pinv, singular_values};
use handopt_core::{Error, GraspSystem, MetricParams, MetricValue, Mode, QualityMetric};
use nalgebra::{DMatrix, DVector};

/// The largest internal-force margin d* and the forces that reach it.
pub fn margin(
    grasp: &GraspSystem,
    lambda0: &DVector<f64>,
    e: &DMatrix<f64>,
    p: &MetricParams,
) -> Result<(f64, DVector<f64>), String> {
    let h = e.ncols();
    let n = h + 1; // x = (y, t)
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    let s1 = (1.0 + p.mu * p.mu).sqrt();
    let row = |coef: &[f64], t: f64| -> Vec<f64> {
        let mut r = coef.to_vec();
        r.push(t);
        r
    };
    // Nonnegative block first: λ_n − f_min − t ≥ 0  ⇔  −nᵀE y + t ≤ nᵀλ0 − f_min.
    for (i, c) in grasp.contacts.iter().enumerate() {
        let ei = e.rows(3 * i, 3);
        let l0 = lambda0.rows(3 * i, 3);
        let ne: Vec<f64> = (0..h)
            .map(|k| -c.normal.dot(&ei.column(k).into_owned()))
            .collect();
        rows.push(row(&ne, 1.0));
        b.push(c.normal.dot(&l0.into_owned()) - p.fmin);
    }
    cones.push(NonnegativeConeT(grasp.n_contacts()));
    for (i, c) in grasp.contacts.iter().enumerate() {
        let ei = e.rows(3 * i, 3).into_owned();
        let l0 = lambda0.rows(3 * i, 3).into_owned();
        // (f_max − t, λ_i) ∈ SOC.
        rows.push(row(&vec![0.0; h], 1.0));
        b.push(p.fmax);
        for r in 0..3 {
            rows.push(row(&(0..h).map(|k| -ei[(r, k)]).collect::<Vec<_>>(), 0.0));
            b.push(l0[r]);
        }
        cones.push(SecondOrderConeT(4));
        // (μ λ_n − √(1+μ²) t, λ_t) ∈ SOC.
        let (t1, t2) = c.tangents();
        let ne: Vec<f64> = (0..h)
            .map(|k| -p.mu * c.normal.dot(&ei.column(k).into_owned()))
            .collect();
        rows.push(row(&ne, s1));
        b.push(p.mu * c.normal.dot(&l0));
        for t in [t1, t2] {
            rows.push(row(
                &(0..h)
                    .map(|k| -t.dot(&ei.column(k).into_owned()))
                    .collect::<Vec<_>>(),
                0.0,
            ));
            b.push(t.dot(&l0));
        }
        cones.push(SecondOrderConeT(3));
    }
    let m = rows.len();
    let dense: Vec<Vec<f64>> = rows;
    let a = CscMatrix::from(dense.iter());
    let pm = CscMatrix::<f64>::zeros((n, n));
    let mut q = vec![0.0; n];
    q[h] = -1.0;
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| format!("{e:?}"))?;
    let _ = m;
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings)
        .map_err(|e| format!("clarabel setup: {e:?}"))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let x = &solver.solution.x;
            let y = DVector::from_column_slice(&x[..h]);
            Ok((x[h], lambda0 + e * y))
        }
        s => Err(format!("clarabel stopped with status {s:?}")),
    }
}

/// The `pcr_margin` metric.
#[derive(Clone, Copy, Debug)]
pub struct PcrMargin;

impl QualityMetric for PcrMargin {
    fn id(&self) -> &str {
        "pcr_margin"
    }
    fn description(&self) -> &str {
        "contact-robustness margin: largest ball of object wrenches resisted with every contact constraint kept (Appendix B)"
    }
    fn keys(&self) -> &[&str] {
        &["mu", "fmin", "fmax", "w", "mode"]
    }
    fn evaluate(&self, grasp: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        let c = match grasp.analyse() {
            Ok(c) => c,
            Err(s) => return Ok(MetricValue::singular(&s)),
        };
        let w = DVector::from_column_slice(&p.w);
        let lambda0 = match p.mode {
            Mode::Consistent => -(&c.gkr * &w),
            Mode::Syngrasp => -(pinv(&grasp.g) * &w),
        };
        let (d, lambda) = margin(grasp, &lambda0, &c.e, p).map_err(Error::Failed)?;
        let mut gkr = c.gkr.clone();
        for col in 3..6 {
            gkr.column_mut(col).scale_mut(grasp.torque_scale);
        }
        let smax = singular_values(&gkr).first().copied().unwrap_or(0.0);
        let value = if d > 0.0 && smax > 0.0 { d / smax } else { 0.0 };
        let mut mv = MetricValue::ok(value)
            .detail("margin_n", d)
            .detail("sigma_max_gkr", smax)
            .detail("torque_scale", grasp.torque_scale)
            .detail("lambda", lambda.iter().copied().collect::<Vec<_>>());
        if d <= 0.0 {
            mv.status = "infeasible".into();
        }
        Ok(mv)
    }
}
