//! The one way the metrics call clarabel: a conic problem
//! min ½xᵀPx + qᵀx s.t. Ax + s = b, s ∈ cones, solved to a named tolerance
//! (gap and feasibility alike), its status turned into a result.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// The margins' SOCPs (`pcr_margin`, `pgr_margin`): newtons of margin, read to ~1e-10.
pub const MARGIN_TOL: f64 = 1e-10;
/// The pre-load QP/SOCP: torques in N·m, then rounded to the grid.
pub const PRELOAD_TOL: f64 = 1e-11;
/// The force-closure LP and the NNLS cross-check in tests: decisions at 0.
pub const LP_TOL: f64 = 1e-12;

/// A problem clarabel did not solve, with its status.
#[derive(Clone, Debug, PartialEq)]
pub struct Unsolved(pub String);

impl std::fmt::Display for Unsolved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "clarabel: {}", self.0)
    }
}

/// Solve to `tol`; the primal solution x when clarabel reports `Solved` or
/// `AlmostSolved`.
pub fn solve(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    tol: f64,
) -> Result<Vec<f64>, Unsolved> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .build()
        .map_err(|e| Unsolved(format!("settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(p, q, a, b, cones, settings)
        .map_err(|e| Unsolved(format!("setup: {e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
        s => Err(Unsolved(format!("stopped with status {s:?}"))),
    }
}
