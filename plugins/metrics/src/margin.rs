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

use crate::barrier::Kept;
use crate::keys::{
    KS, MAX_COMBINATIONS, MODE, Mode, PCR_MARGIN_KEYS, PGR_MARGIN_KEYS, PGR_SEARCH, Search,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{NonnegativeConeT, SecondOrderConeT, SupportedConeT};
use handopt_core::linalg::{pinv, singular_values};
use handopt_core::tangent_basis;
use handopt_core::{
    Error, GraspSystem, MetricParams, MetricStatus, MetricValue, ParamKey, QualityMetric,
};
use nalgebra::{DMatrix, DVector, Vector3};
use std::sync::{Arc, Mutex};

/// The largest internal-force margin d* and the forces that reach it.
pub fn margin(
    grasp: &GraspSystem,
    lambda0: &DVector<f64>,
    e: &DMatrix<f64>,
    p: &MetricParams,
) -> Result<(f64, DVector<f64>), String> {
    let kept: Vec<Kept> = grasp
        .contacts
        .iter()
        .enumerate()
        .map(|(i, c)| Kept::Full {
            at: 3 * i,
            normal: c.normal,
        })
        .collect();
    margin_of(&kept, lambda0, e, p.mu, p.fmin, p.fmax)
}

/// d* for any set of kept contacts (PGR's reduced models): a full contact
/// has the three distances above; a normal-only contact (force λ_s along its
/// normal) has d_m = λ_s − f_min and d_M = f_max − |λ_s| (no friction
/// constraint, as in PGR's cost).
pub fn margin_of(
    kept: &[Kept],
    lambda0: &DVector<f64>,
    e: &DMatrix<f64>,
    mu: f64,
    fmin: f64,
    fmax: f64,
) -> Result<(f64, DVector<f64>), String> {
    let h = e.ncols();
    let n = h + 1; // x = (y, t)
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    let s1 = (1.0 + mu * mu).sqrt();
    let row = |coef: Vec<f64>, t: f64| -> Vec<f64> {
        let mut r = coef;
        r.push(t);
        r
    };
    // −(d·E y) as a row, and d·λ0, for a direction d over rows at..at+3.
    let along = |at: usize, d: &Vector3<f64>| -> (Vec<f64>, f64) {
        let coef = (0..h)
            .map(|k| -(0..3).map(|r| d[r] * e[(at + r, k)]).sum::<f64>())
            .collect();
        let c0 = (0..3).map(|r| d[r] * lambda0[at + r]).sum();
        (coef, c0)
    };
    let unit =
        |at: usize| -> (Vec<f64>, f64) { ((0..h).map(|k| -e[(at, k)]).collect(), lambda0[at]) };
    // Nonnegative block: λ_n − f_min − t ≥ 0 (all contacts); for scalar
    // contacts also f_max ∓ λ_s − t ≥ 0.
    let mut nonneg = 0;
    for k in kept {
        let (coef, c0) = match k {
            Kept::Full { at, normal } => along(*at, normal),
            Kept::Scalar { at } => unit(*at),
        };
        rows.push(row(coef, 1.0));
        b.push(c0 - fmin);
        nonneg += 1;
        if let Kept::Scalar { at } = k {
            let (coef, c0) = unit(*at);
            // f_max − λ_s ≥ t  ⇔  E y + t ≤ f_max − λ0
            rows.push(row(coef.iter().map(|x| -x).collect(), 1.0));
            b.push(fmax - c0);
            // f_max + λ_s ≥ t  ⇔  −E y + t ≤ f_max + λ0
            rows.push(row(coef, 1.0));
            b.push(fmax + c0);
            nonneg += 2;
        }
    }
    cones.push(NonnegativeConeT(nonneg));
    for k in kept {
        let Kept::Full { at, normal } = k else {
            continue;
        };
        // (f_max − t, λ_i) ∈ SOC.
        rows.push(row(vec![0.0; h], 1.0));
        b.push(fmax);
        for r in 0..3 {
            let (coef, c0) = unit(at + r);
            rows.push(row(coef, 0.0));
            b.push(c0);
        }
        cones.push(SecondOrderConeT(4));
        // (μ λ_n − √(1+μ²) t, λ_t) ∈ SOC.
        let (t1, t2) = tangent_basis(normal);
        let (coef, c0) = along(*at, normal);
        rows.push(row(coef.iter().map(|x| mu * x).collect(), s1));
        b.push(mu * c0);
        for t in [t1, t2] {
            let (coef, c0) = along(*at, &t);
            rows.push(row(coef, 0.0));
            b.push(c0);
        }
        cones.push(SecondOrderConeT(3));
    }
    let a = CscMatrix::from(rows.iter());
    let pm = CscMatrix::<f64>::zeros((n, n));
    let mut q = vec![0.0; n];
    q[h] = -1.0;
    let x = crate::conic::solve(&pm, &q, &a, &b, &cones, crate::conic::MARGIN_TOL)
        .map_err(|e| e.to_string())?;
    let y = DVector::from_column_slice(&x[..h]);
    Ok((x[h], lambda0 + e * y))
}

/// An upper bound on [`margin_of`]'s d* from a linear program: each
/// constraint replaced by linear ones its set lies inside — the friction
/// cone by eight tangent planes (‖λ_t‖ ≥ e·λ_t for unit e in the tangent
/// plane), the force sphere by the plane λ_n ≤ f_max − t — so the LP's
/// feasible set holds the SOCP's and its optimum is at least d*. On the
/// bundled oblique grasp it lies 1–20 % above d* and costs a few
/// microseconds (the SOCP ~300 µs). `stop_below`: see [`crate::lp::upper_bound`].
pub fn margin_relaxed(
    kept: &[Kept],
    lambda0: &DVector<f64>,
    e: &DMatrix<f64>,
    (mu, fmin, fmax): (f64, f64, f64),
    stop_below: f64,
) -> f64 {
    let h = e.ncols();
    let n = h + 1;
    let s1 = (1.0 + mu * mu).sqrt();
    let mut a: Vec<f64> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    // d·(λ0 + E y) ≥ ct·t + rhs over rows at.., as −(d·E) y + ct t ≤ d·λ0 − rhs.
    let mut row = |at: usize, d: &[f64], ct: f64, rhs: f64| {
        a.extend((0..h).map(|k| -(0..d.len()).map(|r| d[r] * e[(at + r, k)]).sum::<f64>()));
        a.push(ct);
        b.push((0..d.len()).map(|r| d[r] * lambda0[at + r]).sum::<f64>() - rhs);
    };
    let r2 = std::f64::consts::FRAC_1_SQRT_2;
    for k in kept {
        match k {
            Kept::Full { at, normal } => {
                row(*at, normal.as_slice(), 1.0, fmin);
                row(*at, (-normal).as_slice(), 1.0, -fmax);
                let (t1, t2) = tangent_basis(normal);
                for (c1, c2) in [(1.0, 0.0), (0.0, 1.0), (r2, r2), (r2, -r2)] {
                    for s in [1.0, -1.0] {
                        let d = mu * normal - s * (c1 * t1 + c2 * t2);
                        row(*at, d.as_slice(), s1, 0.0);
                    }
                }
            }
            Kept::Scalar { at } => {
                row(*at, &[1.0], 1.0, fmin); // λ_s − f_min ≥ t
                row(*at, &[-1.0], 1.0, -fmax); // f_max − λ_s ≥ t
                row(*at, &[1.0], 1.0, -fmax); // f_max + λ_s ≥ t
            }
        }
    }
    let mut c = vec![0.0; n];
    c[h] = 1.0;
    crate::lp::upper_bound(&a, &b, &c, stop_below)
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
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &PCR_MARGIN_KEYS
    }
    fn evaluate(&self, grasp: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        let mode = MODE.get(p)?;
        let c = match grasp.analyse() {
            Ok(c) => c,
            Err(s) => return Ok(MetricValue::singular(&s)),
        };
        let w = DVector::from_column_slice(&p.w);
        let lambda0 = match mode {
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
            mv.status = MetricStatus::Infeasible;
        }
        Ok(mv)
    }
}

/// The `pgr_margin` metric: PGR in the margin form of the article's
/// Appendix B (Eq. 27–28),
///
/// ```text
/// PGR_margin = max over admissible C of  d*(C) / σ_max(Ĝ_K^R(C))
/// ```
///
/// with the reduced model of each combination exactly as in `pgr` (same
/// states, admissibility, modes and searches). Unlike the barrier form, it
/// depends on the hand's compliance even when every internal force of the
/// winning combination is controllable: σ_max(G_K^R) says how strongly an
/// object-wrench disturbance loads the contacts, and that is set by the
/// stiffness distribution, hence by pulley radii and springs.
///
/// Exact, and fast across designs of one hand. Two facts bound every
/// combination by numbers that do not depend on the compliance:
/// d*(C) ≤ d̄(C), the margin with every internal force of N(G_C) allowed
/// (E_C ⊆ N(G_C), and λ0 + N(G_C) is the set of all equilibrium forces
/// whatever K is), and σ_max(Ĝ_K^R) ≥ 1/σ_min(Ĝ_C) (any right inverse of
/// Ĝ_C is at least as large as the pseudo-inverse). So
/// d*(C)/σ_max ≤ U(C) = d̄(C) σ_min(Ĝ_C). U and d̄ are computed once per grasp
/// geometry and kept (a cache of the metric object, keyed by G, the contact normals
/// and the parameters); each evaluation then visits combinations in
/// decreasing U, reuses d̄ wherever E_C = N(G_C), solves an SOCP only for the
/// others — unless d̄(C)/σ_max(Ĝ_K^R(C)), which needs no SOCP, already
/// cannot beat the best value found — and stops when U falls below it.
///
/// The bounds are kept by the metric object itself (the registry's one
/// instance serves a whole run), not by the process: two instances share
/// nothing, and no value or detail depends on what was evaluated before.
#[derive(Debug, Default)]
pub struct PgrMargin {
    bounds: BoundsCache,
}

/// CPU time of one combination's bound (an SOCP), measured on the bundled
/// hand's 9-contact power grasp (2.95 s for 3^9 on 2 cores, rounded up); used
/// only for the estimate of a refusal.
const MARGIN_CPU_SECONDS: f64 = 3.5e-4;

/// Per-geometry bounds: (U, combination index, d̄), sorted by U descending.
struct Bounds {
    combinations: usize,
    cands: Vec<(f64, usize, f64)>,
    admissible: usize,
    socps: usize,
}

/// Bounds by geometry key, the last [`BOUNDS_KEEP`] geometries. Concurrent
/// first evaluations of one grasp may both compute them (the first stored
/// wins); waiting on a lock instead could deadlock, as rayon runs other
/// evaluations on a thread that waits.
#[derive(Default)]
struct BoundsCache(Mutex<Vec<(u64, Arc<Bounds>)>>);

impl std::fmt::Debug for BoundsCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.0.lock().map_or(0, |c| c.len());
        write!(f, "BoundsCache({n} geometries)")
    }
}

const BOUNDS_KEEP: usize = 32;

fn fnv(h: &mut u64, x: u64) {
    for b in x.to_le_bytes() {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

fn geometry_key(grasp: &GraspSystem, p: &MetricParams, mode: Mode, search: &Search) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for x in grasp.g.iter() {
        fnv(&mut h, x.to_bits());
    }
    for c in &grasp.contacts {
        for x in c.normal.iter() {
            fnv(&mut h, x.to_bits());
        }
    }
    for x in [grasp.torque_scale, p.mu, p.fmin, p.fmax]
        .into_iter()
        .chain(p.w)
    {
        fnv(&mut h, x.to_bits());
    }
    fnv(&mut h, mode as u64);
    for b in search.name().bytes() {
        fnv(&mut h, b as u64);
    }
    h
}

fn scaled_rows(g: &DMatrix<f64>, rho: f64) -> DMatrix<f64> {
    let mut s = g.clone();
    for r in 3..6 {
        s.row_mut(r).scale_mut(1.0 / rho);
    }
    s
}

impl QualityMetric for PgrMargin {
    fn id(&self) -> &str {
        "pgr_margin"
    }
    fn description(&self) -> &str {
        "PGR in the margin form (Appendix B, Eq. 27): best d*/σ_max(G_K^R) over admissible contact-state combinations"
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &PGR_MARGIN_KEYS
    }
    fn evaluate(&self, grasp: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        use crate::robustness::{Definition, Prepared, combination_of, too_large};
        use handopt_core::linalg::null_basis;
        use rayon::prelude::*;
        let nc = grasp.n_contacts();
        let search = PGR_SEARCH.get(p)?;
        let mode = MODE.get(p)?;
        let ks = KS.get(p)?;
        if matches!(search, Search::H1(_)) {
            return Err(Error::input(
                "parameters",
                "pgr_search",
                "exact, h2, h3 or h4 for pgr_margin (h1 needs the PCR forces of the barrier form)",
            ));
        }
        let budget = MAX_COMBINATIONS.get(p)?;
        if let Some(why) = too_large("pgr_margin", &search, nc, None, budget, MARGIN_CPU_SECONDS) {
            return Ok(MetricValue::refused(why));
        }
        let prep = match Prepared::new(grasp, p, Definition::of(mode, grasp, ks)) {
            Ok(x) => x,
            Err(s) => return Ok(MetricValue::singular(&s)),
        };
        let rho = grasp.torque_scale;
        let key = geometry_key(grasp, p, mode, &search);
        let cached = self
            .bounds
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, b)| b.clone());
        let bounds = match cached {
            Some(b) => b,
            None => {
                type Row = Option<Result<(f64, usize, f64), String>>;
                let rows: Vec<Row> = search
                    .visit(nc, None)
                    .map(|(i, c)| {
                        let r = prep.reduce(&c).ok()?;
                        let smin = singular_values(&scaled_rows(&r.g, rho)).last().copied()?;
                        let nb = null_basis(&r.g);
                        Some(
                            margin_of(&r.kept, &r.lambda0, &nb, p.mu, p.fmin, p.fmax)
                                .map(|(d, _)| (d * smin, i, d)),
                        )
                    })
                    .collect();
                let visited_all = rows.len();
                let admissible = rows.iter().filter(|r| r.is_some()).count();
                let mut cands = Vec::new();
                for r in rows.into_iter().flatten() {
                    let (u, i, d) = r.map_err(Error::Failed)?;
                    if d > 0.0 {
                        cands.push((u, i, d));
                    }
                }
                cands.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                let b = Arc::new(Bounds {
                    combinations: visited_all,
                    cands,
                    admissible,
                    socps: admissible,
                });
                let mut c = self.bounds.0.lock().unwrap_or_else(|e| e.into_inner());
                if !c.iter().any(|(k, _)| *k == key) {
                    if c.len() >= BOUNDS_KEEP {
                        c.remove(0);
                    }
                    c.push((key, b.clone()));
                }
                b
            }
        };
        let found = best_first(&prep, &bounds.cands, nc, rho, p)?;
        let best = found.best;
        let (visited, solved, pruned_lp) = (found.visited, found.solved, found.pruned_lp);
        let cands = &bounds.cands;
        let mut mv = MetricValue::ok(best.as_ref().map_or(0.0, |b| b.v))
            .detail("admissible", bounds.admissible)
            .detail("candidates", cands.len())
            .detail("visited", visited)
            .detail("socp_solved", solved)
            .detail("lp_pruned", pruned_lp)
            .detail("bound_socps", bounds.socps)
            .detail("combinations", bounds.combinations)
            .detail("search", search.name())
            .detail("torque_scale", rho);
        match best {
            Some(Winner { d, smax: s, i, .. }) => {
                mv = mv
                    .detail("combination", serde_json::json!(combination_of(i, nc)))
                    .detail("margin_n", d)
                    .detail("sigma_max_gkr", s);
            }
            None => mv.status = MetricStatus::Infeasible,
        }
        Ok(mv)
    }
}

/// The best combination of one design: its value d/σ_max, margin, σ_max and
/// index.
struct Winner {
    v: f64,
    d: f64,
    smax: f64,
    i: usize,
}

/// What [`best_first`] found and what it cost.
struct Found {
    best: Option<Winner>,
    /// combinations whose reduced model was built (σ_max known)
    visited: usize,
    /// SOCPs solved for d*(C)
    solved: usize,
    /// candidates the LP relaxation ruled out without an SOCP
    pruned_lp: usize,
}

/// A visited combination whose value needs its SOCP: d̄(C)/σ_max, the
/// design's bound on its value, first.
struct Pending {
    bound: f64,
    i: usize,
    smax: f64,
    reduced: crate::robustness::Reduced,
}

/// The design's best combination, exactly, by best-first search on upper
/// bounds. Every candidate starts with the geometry's bound U(C) (`cands`,
/// sorted by U descending). Building its reduced model (cheap: no SOCP)
/// gives σ_max(Ĝ_K^R) and so the tighter bound d̄(C)/σ_max, and where
/// E_C = N(G_C) the value itself (d* = d̄). Only a combination whose
/// tighter bound still leads is given its SOCP. The search ends when no
/// bound beats the best value found, so the result is the maximum over all
/// candidates whatever the order; the order only decides how few SOCPs
/// that takes (on the bundled oblique grasp, 100 → … per design).
fn best_first(
    prep: &crate::robustness::Prepared,
    cands: &[(f64, usize, f64)],
    nc: usize,
    rho: f64,
    p: &MetricParams,
) -> Result<Found, Error> {
    use rayon::prelude::*;
    let threads = rayon::current_num_threads().max(1);
    let mut found = Found {
        best: None,
        visited: 0,
        solved: 0,
        pruned_lp: 0,
    };
    let beats = |b: &Option<Winner>, x: f64| b.as_ref().is_none_or(|w| x > w.v);
    let mut pending: Vec<Pending> = Vec::new(); // sorted by bound ascending
    let mut at = 0;
    // Reduced models built since the last SOCP: an SOCP costs about as much
    // as REDUCES_PER_SOCP of them, so the search alternates rather than
    // building every model above the best pending bound first.
    let mut since_socp = 0;
    loop {
        let next_u = cands
            .get(at)
            .map(|c| c.0)
            .filter(|&u| beats(&found.best, u));
        let next_p = pending
            .last()
            .map(|q| q.bound)
            .filter(|&b| beats(&found.best, b));
        let balanced = since_socp < REDUCES_PER_SOCP;
        match (next_u, next_p) {
            (None, None) => break,
            (Some(u), np) if np.is_none_or(|b| u >= b || balanced) => {
                since_socp += (cands.len() - at).min(4 * threads);
                let end = (at + 4 * threads).min(cands.len());
                let floor = found.best.as_ref().map(|w| w.v);
                let built: Vec<_> = cands[at..end]
                    .par_iter()
                    .map(|&(_, i, dbar)| visit(prep, (i, dbar), nc, rho, p, floor))
                    .collect();
                at = end;
                for v in built.into_iter().flatten() {
                    found.visited += 1;
                    match v {
                        Visit::Exact(w) if beats(&found.best, w.v) => found.best = Some(w),
                        Visit::Pending(q) if beats(&found.best, q.bound) => {
                            let k = pending.partition_point(|x| x.bound < q.bound);
                            pending.insert(k, q);
                        }
                        Visit::Pruned => found.pruned_lp += 1,
                        _ => {}
                    }
                }
            }
            _ => {
                since_socp = 0;
                let mut take = Vec::new();
                while take.len() < threads
                    && pending.last().is_some_and(|q| beats(&found.best, q.bound))
                {
                    take.extend(pending.pop());
                }
                let solved: Vec<Result<(f64, f64, usize), String>> = take
                    .par_iter()
                    .map(|q| {
                        let r = &q.reduced;
                        margin_of(&r.kept, &r.lambda0, &r.e, p.mu, p.fmin, p.fmax)
                            .map(|(d, _)| (d, q.smax, q.i))
                    })
                    .collect();
                for o in solved {
                    let (d, smax, i) = o.map_err(Error::Failed)?;
                    found.solved += 1;
                    let v = d / smax;
                    if d > 0.0 && beats(&found.best, v) {
                        found.best = Some(Winner { v, d, smax, i });
                    }
                }
            }
        }
    }
    Ok(found)
}

/// Reduced models worth about one SOCP (measured: ~20 µs against ~300 µs).
const REDUCES_PER_SOCP: usize = 16;

/// What building one candidate's reduced model tells.
enum Visit {
    /// E_C = N(G_C): its value is d̄(C)/σ_max.
    Exact(Winner),
    /// Its value needs the SOCP; `bound` is the least of d̄/σ_max and the
    /// LP relaxation's bound.
    Pending(Pending),
    /// The LP relaxation shows it cannot beat `floor` (or cannot be > 0).
    Pruned,
}

/// Build candidate `i`'s reduced model (None where it is not admissible
/// for this design) and bound its value; `floor` the best value so far.
fn visit(
    prep: &crate::robustness::Prepared,
    (i, dbar): (usize, f64),
    nc: usize,
    rho: f64,
    p: &MetricParams,
    floor: Option<f64>,
) -> Option<Visit> {
    use crate::lp::SLACK;
    let r = prep
        .reduce(&crate::robustness::combination_of(i, nc))
        .ok()?;
    let mut gkr = r.gkr.clone();
    for col in 3..6 {
        gkr.column_mut(col).scale_mut(rho);
    }
    let smax = singular_values(&gkr)
        .first()
        .copied()
        .filter(|&s| s > 0.0)?;
    if r.e.ncols() + 6 == r.g.ncols() {
        let w = Winner {
            v: dbar / smax,
            d: dbar,
            smax,
            i,
        };
        return Some(Visit::Exact(w));
    }
    // Prune below the floor with a relative slack, and where d* ≤ 0.
    let need = floor.map_or(-SLACK, |f| f * (1.0 - SLACK) * smax);
    let lp = margin_relaxed(&r.kept, &r.lambda0, &r.e, (p.mu, p.fmin, p.fmax), need);
    if lp < need {
        return Some(Visit::Pruned);
    }
    let bound = (dbar / smax).min(lp * (1.0 + SLACK) / smax + SLACK);
    Some(Visit::Pending(Pending {
        bound,
        i,
        smax,
        reduced: r,
    }))
}
