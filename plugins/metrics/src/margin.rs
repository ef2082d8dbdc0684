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
use crate::robustness::Prepared;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{NonnegativeConeT, SecondOrderConeT, SupportedConeT};
use handopt_core::linalg::{pinv, singular_values};
use handopt_core::tangent_basis;
use handopt_core::{
    ContactModel, Error, GraspSystem, MetricParams, MetricStatus, MetricValue, ParamKey,
    QualityMetric,
};
use nalgebra::{DMatrix, DVector, Vector3};
use std::sync::{Arc, Mutex, OnceLock};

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
/// bundled oblique grasp it lies 1–20 % above d* and costs ~5 µs (the step-1
/// profile: 16 % of 30 s of CPU over ~0.9 M LPs; the SOCP 230–580 µs). `stop_below`: see [`crate::lp::upper_bound`].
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
        if let Some(why) = ContactModel::hard_only(p, self.id())? {
            return Ok(MetricValue::refused(why));
        }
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
/// d*(C)/σ_max ≤ d̄(C) σ_min(Ĝ_C), and d̄ in turn is at most the LP
/// relaxation ℓ(C) (the cones replaced by tangent planes,
/// [`margin_relaxed`]) and the largest margin one contact can have. These
/// geometry bounds are kept per grasp geometry (a cache of the metric
/// object, keyed by G, the contact normals and the parameters: ℓ solved
/// once for grasps of up to [`REFINE_FIRST`] candidates, d̄ once per
/// candidate a design reaches). Each evaluation then searches best first
/// ([`best_first`]): a candidate's reduced model (no SOCP) gives
/// σ_max(Ĝ_K^R) and this design's LP relaxation of d*(C), and only a
/// candidate whose bound still leads is given its SOCP. On the bundled
/// hand's 9-contact grasps that is 2–6 SOCPs per design (99–110 before
/// the LP), and the search stops when no bound beats the best value.
///
/// The bounds are kept by the metric object itself (the registry's one
/// instance serves a whole run), not by the process: two instances share
/// nothing, and no value or detail depends on what was evaluated before.
#[derive(Debug)]
pub struct PgrMargin {
    bounds: BoundsCache,
    refine_first: usize,
}

impl Default for PgrMargin {
    fn default() -> Self {
        Self::with_refine_limit(REFINE_FIRST)
    }
}

impl PgrMargin {
    /// The metric with another limit on the candidates whose geometry
    /// bounds are refined (the default [`REFINE_FIRST`]); the value is the
    /// same whatever the limit, only the work differs (tests use 0).
    pub fn with_refine_limit(refine_first: usize) -> Self {
        PgrMargin {
            bounds: BoundsCache::default(),
            refine_first,
        }
    }
}

/// CPU time per combination of a whole evaluation, measured on the
/// 12-contact bench grasp (12.6–14.3 s of CPU for 3^12: the geometry pass and
/// the reduced models of 342,270 candidates), rounded up; used only for the
/// estimate of a refusal.
const MARGIN_CPU_SECONDS: f64 = 3e-5;

/// One combination's geometry bounds on its value for every design:
/// U = min(cap, ℓ) σ_min(Ĝ_C), cap the largest margin one contact can have
/// and ℓ ≥ d̄(C) the LP relaxation (solved in the geometry pass up to
/// [`REFINE_FIRST`] candidates); and d̄(C) itself, an SOCP solved the first
/// time a design needs it and kept (where E_C = N(G_C) it is the value's
/// margin).
struct Cand {
    u: f64,
    i: usize,
    smin: f64,
    /// ℓ(C), or ∞ where the geometry pass did not solve it
    lp: f64,
    dbar: OnceLock<Result<f64, String>>,
}

/// Per-geometry bounds, sorted by U descending (ties by index).
struct Bounds {
    combinations: usize,
    cands: Vec<Cand>,
    admissible: usize,
    /// whether ℓ was solved (and d̄ may be): at most [`REFINE_FIRST`] candidates
    refined: bool,
}

/// Relative slack on σ_min(Ĝ_C) from the eigenvalues of Ĝ_C Ĝ_Cᵀ (their
/// rounding is ~1e-16 κ² relative, κ ≤ 1e4 on that path; closer to rank 5
/// an SVD decides).
const SMIN_SLACK: f64 = 1e-6;

impl Bounds {
    /// Every admissible combination (rank G_C = 6, decided as `reduce`
    /// does) with cap · σ_min (no SVD but where the rank is close); then,
    /// for at most [`REFINE_FIRST`] of them, ℓ. Those with ℓ < 0 cannot
    /// have d* > 0 for any design and are dropped.
    fn new(
        prep: &Prepared,
        search: &Search,
        p: &MetricParams,
        rho: f64,
        refine_first: usize,
    ) -> Bounds {
        use rayon::prelude::*;
        let nc = prep.n_contacts();
        let (cap_full, cap_normal) = contact_caps(p.mu, p.fmin, p.fmax);
        let s = nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(
            1.0,
            1.0,
            1.0,
            1.0 / rho,
            1.0 / rho,
            1.0 / rho,
        ));
        let rows: Vec<Option<Cand>> = search
            .visit(nc, None)
            .map(|(i, c)| {
                if crate::robustness::kept_components(&c) < 6 {
                    return None;
                }
                let gram = prep.gram(&c);
                if !prep.rank_admits_with(&c, &gram) {
                    return None;
                }
                let ev = (s * gram * s).symmetric_eigenvalues();
                let smin = if ev.min() > 1e-8 * ev.max() {
                    ev.min().sqrt() * (1.0 + SMIN_SLACK)
                } else {
                    // Near rank 5, the Gram's rounding (~1e-16 κ²) is too
                    // coarse: the SVD of Ĝ_C itself.
                    let mut g = prep.geometry(&c).1;
                    for r in 3..6 {
                        g.row_mut(r).scale_mut(1.0 / rho);
                    }
                    singular_values(&g).last().copied().unwrap_or(0.0) * (1.0 + SMIN_SLACK)
                };
                let full = c.contains(&crate::robustness::ContactState::Full);
                let u = if full { cap_full } else { cap_normal } * smin;
                let (lp, dbar) = (f64::INFINITY, OnceLock::new());
                Some(Cand {
                    u,
                    i,
                    smin,
                    lp,
                    dbar,
                })
            })
            .collect();
        let combinations = rows.len();
        let admissible = rows.iter().filter(|r| r.is_some()).count();
        let mut cands: Vec<Cand> = rows.into_iter().flatten().collect();
        let refined = cands.len() <= refine_first;
        if refined {
            use crate::lp::SLACK;
            cands.par_iter_mut().for_each(|c| {
                c.lp = lp_of(prep, c.i, p);
                c.u = c.u.min((c.lp * (1.0 + SLACK) + SLACK) * c.smin);
            });
            cands.retain(|c| c.lp >= -SLACK);
        }
        cands.sort_by(|a, b| b.u.total_cmp(&a.u).then(a.i.cmp(&b.i)));
        Bounds {
            combinations,
            cands,
            admissible,
            refined,
        }
    }
}

/// The largest margin one contact can have, (full, normal-only): a full
/// contact's distances are all largest with λ along the normal, where
/// f_min + t ≤ λ_n ≤ f_max − t and μ λ_n ≥ √(1+μ²) t; a normal-only one has
/// only the first. d̄(C) is at most the least over its kept contacts.
fn contact_caps(mu: f64, fmin: f64, fmax: f64) -> (f64, f64) {
    let s1 = (1.0 + mu * mu).sqrt();
    let normal = 0.5 * (fmax - fmin);
    let full = normal.min(mu * fmax / (s1 + mu));
    (full * (1.0 + 1e-9), normal * (1.0 + 1e-9))
}

/// λ0 = −G_C⁺ w and a basis of N(G_C): every equilibrium force of G_C.
fn equilibrium(g: &DMatrix<f64>, w: &[f64; 6]) -> (DVector<f64>, DMatrix<f64>) {
    let w = DVector::from_column_slice(w);
    (-(pinv(g) * w), handopt_core::linalg::null_basis(g))
}

/// ℓ(C) ≥ d̄(C), the LP relaxation of the geometry's margin. Only a
/// bound, so N(G_C) by a Householder QR rather than the SVD basis d̄ uses
/// (the LP's value does not depend on the basis).
fn lp_of(prep: &Prepared, i: usize, p: &MetricParams) -> f64 {
    let states = crate::robustness::combination_of(i, prep.n_contacts());
    let (kept, g) = prep.geometry(&states);
    let lambda0 = if p.w.iter().all(|&x| x == 0.0) {
        DVector::zeros(g.ncols())
    } else {
        -(pinv(&g) * DVector::from_column_slice(&p.w))
    };
    let nb = handopt_core::linalg::null_basis_full_rank(&g);
    margin_relaxed(
        &kept,
        &lambda0,
        &nb,
        (p.mu, p.fmin, p.fmax),
        f64::NEG_INFINITY,
    )
}

/// d̄(C) by its SOCP (the geometry's margin with every internal force
/// allowed), the same numbers whichever design asks first.
fn dbar_of(prep: &Prepared, c: &Cand, p: &MetricParams) -> Result<f64, String> {
    c.dbar
        .get_or_init(|| {
            let states = crate::robustness::combination_of(c.i, prep.n_contacts());
            let (kept, g) = prep.geometry(&states);
            let (lambda0, nb) = equilibrium(&g, &p.w);
            margin_of(&kept, &lambda0, &nb, p.mu, p.fmin, p.fmax).map(|(d, _)| d)
        })
        .clone()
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
        if let Some(why) = ContactModel::hard_only(p, self.id())? {
            return Ok(MetricValue::refused(why));
        }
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
                let b = Arc::new(Bounds::new(&prep, &search, p, rho, self.refine_first));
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
        let found = best_first(&prep, &bounds, rho, p)?;
        let best = found.best;
        let (visited, solved, pruned_lp) = (found.visited, found.solved, found.pruned_lp);
        let cands = &bounds.cands;
        let mut mv = MetricValue::ok(best.as_ref().map_or(0.0, |b| b.v))
            .detail("admissible", bounds.admissible)
            .detail("candidates", cands.len())
            .detail("visited", visited)
            .detail("socp_solved", solved)
            .detail("lp_pruned", pruned_lp)
            .detail("refined", bounds.refined)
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
    /// its reduced model, E_C not yet computed
    partial: crate::robustness::Partial,
}

/// The most candidates whose bounds are refined through the geometry's LP
/// (in the geometry pass) and d̄ (when a design first reaches them) before
/// their reduced model is built: dearer than building the model the first
/// time, free for every later design of a study. A grasp with more (3^10
/// combinations and up) goes to the reduced models with the cap alone: a
/// one-off evaluation would otherwise pay an LP and an SOCP per combination.
const REFINE_FIRST: usize = 32_768;

/// The design's best combination, exactly, by best-first search on upper
/// bounds. A candidate's bound tightens in stages, each dearer than the
/// last: min(cap, ℓ(C)) σ_min(Ĝ_C) from the geometry pass (ℓ an LP, for
/// refined geometries); d̄(C) σ_min(Ĝ_C) (an SOCP, kept per geometry, for
/// refined geometries); then
/// this design's min(ℓ, ℓ_E)/σ_max(Ĝ_K^R) from the reduced model (ℓ_E the
/// LP relaxation of d*(C) itself; no SOCP), or the value itself where
/// E_C = N(G_C) (d* = d̄). The candidate with the highest bound is taken
/// next; one at the last stage is given its SOCP for d*(C). The search ends
/// when no bound beats the best value found, so the result is the maximum
/// over all candidates. Which candidates are touched depends only on their
/// bounds, never on what an earlier design left in the cache, so the
/// counts in the details are reproducible.
fn best_first(
    prep: &Prepared,
    bounds: &Bounds,
    rho: f64,
    p: &MetricParams,
) -> Result<Found, Error> {
    let (cands, refined) = (&bounds.cands, bounds.refined);
    let mut s = Staged {
        found: Found {
            best: None,
            visited: 0,
            solved: 0,
            pruned_lp: 0,
        },
        at: 0,
        queue: Vec::new(),
        pending: Vec::new(),
        chunk: rayon::current_num_threads().max(1),
    };
    loop {
        let best = s.found.best.as_ref().map(|w| w.v);
        let beats = |x: &f64| best.is_none_or(|b| *x > b);
        let c = cands.get(s.at).map(|c| c.u).filter(beats);
        let r = s.queue.last().map(|x| x.0).filter(beats);
        let q = s.pending.last().map(|x| x.bound).filter(beats);
        let top = [c, r, q]
            .into_iter()
            .flatten()
            .fold(f64::NEG_INFINITY, f64::max);
        if top == f64::NEG_INFINITY {
            break;
        }
        if c == Some(top) {
            s.take_next(prep, cands, refined, p)?;
        } else if r == Some(top) {
            s.advance(prep, (cands, refined), rho, p)?;
        } else {
            s.solve(p)?;
        }
    }
    Ok(s.found)
}

/// The state of [`best_first`]: candidates not yet taken (`cands[at..]`),
/// the taken ones by bound (ascending, best last), and those waiting for
/// their SOCP by bound.
struct Staged {
    found: Found,
    at: usize,
    queue: Vec<(f64, usize)>,
    pending: Vec<Pending>,
    chunk: usize,
}

fn insert_sorted<T>(v: &mut Vec<T>, x: T, key: impl Fn(&T) -> f64) {
    let k = v.partition_point(|y| key(y) < key(&x));
    v.insert(k, x);
}

impl Staged {
    /// The next candidates in U order to the queue: with their bound from
    /// d̄ where the geometry was refined (d̄ kept per geometry), else as
    /// they are.
    fn take_next(
        &mut self,
        prep: &Prepared,
        cands: &[Cand],
        refined: bool,
        p: &MetricParams,
    ) -> Result<(), Error> {
        use rayon::prelude::*;
        // A refined geometry's d̄ is an SOCP the first time: a few at once.
        let n = if refined { 2 } else { 8 } * self.chunk;
        let end = (self.at + n).min(cands.len());
        let d: Vec<Result<f64, String>> = cands[self.at..end]
            .par_iter()
            .map(|c| {
                if refined {
                    dbar_of(prep, c, p)
                } else {
                    Ok(f64::INFINITY)
                }
            })
            .collect();
        for (k, d) in (self.at..end).zip(d) {
            let d = d.map_err(Error::Failed)?;
            if d > 0.0 {
                let u = (d * cands[k].smin).min(cands[k].u);
                insert_sorted(&mut self.queue, (u, k), |x| x.0);
            }
        }
        self.at = end;
        Ok(())
    }

    /// The best queued candidates' reduced models.
    fn advance(
        &mut self,
        prep: &Prepared,
        (cands, refined): (&[Cand], bool),
        rho: f64,
        p: &MetricParams,
    ) -> Result<(), Error> {
        use rayon::prelude::*;
        let floor = self.found.best.as_ref().map(|w| w.v);
        let take: Vec<usize> = (0..4 * self.chunk)
            .map_while(|_| self.queue.pop().filter(|x| floor.is_none_or(|f| x.0 > f)))
            .map(|x| x.1)
            .collect();
        let out: Vec<_> = take
            .par_iter()
            .map(|&k| visit(prep, (&cands[k], refined), rho, p, floor))
            .collect();
        for o in out {
            if let Some(v) = o.map_err(Error::Failed)? {
                self.record(v);
            }
        }
        Ok(())
    }

    fn record(&mut self, v: Visit) {
        self.found.visited += 1;
        let beats = |x: f64| self.found.best.as_ref().is_none_or(|w| x > w.v);
        match v {
            Visit::Exact(w) if beats(w.v) => self.found.best = Some(w),
            Visit::Pending(q) if beats(q.bound) => {
                insert_sorted(&mut self.pending, *q, |x| x.bound)
            }
            Visit::Pruned => self.found.pruned_lp += 1,
            _ => {}
        }
    }

    /// The SOCPs of the best pending candidates.
    fn solve(&mut self, p: &MetricParams) -> Result<(), Error> {
        use rayon::prelude::*;
        let floor = self.found.best.as_ref().map(|w| w.v);
        let take: Vec<Pending> = (0..self.chunk)
            .map_while(|_| {
                self.pending
                    .pop()
                    .filter(|q| floor.is_none_or(|f| q.bound > f))
            })
            .collect();
        let solved: Vec<Result<(f64, f64, usize), String>> = take
            .into_par_iter()
            .map(|q| {
                let r = q.partial.finish();
                margin_of(&r.kept, &r.lambda0, &r.e, p.mu, p.fmin, p.fmax)
                    .map(|(d, _)| (d, q.smax, q.i))
            })
            .collect();
        for o in solved {
            let (d, smax, i) = o.map_err(Error::Failed)?;
            self.found.solved += 1;
            let v = d / smax;
            if d > 0.0 && self.found.best.as_ref().is_none_or(|w| v > w.v) {
                self.found.best = Some(Winner { v, d, smax, i });
            }
        }
        Ok(())
    }
}

/// What building one candidate's reduced model tells.
enum Visit {
    /// E_C = N(G_C): its value is d̄(C)/σ_max.
    Exact(Winner),
    /// Its value needs the SOCP; `bound` is the least of d̄/σ_max and the
    /// LP relaxation's bound.
    Pending(Box<Pending>),
    /// The LP relaxation shows it cannot beat `floor` (or cannot be > 0).
    Pruned,
}

/// Build candidate `i`'s reduced model (None where it is not admissible
/// for this design) and bound its value; `floor` the best value so far.
fn visit(
    prep: &Prepared,
    (c, refined): (&Cand, bool),
    rho: f64,
    p: &MetricParams,
    floor: Option<f64>,
) -> Result<Option<Visit>, String> {
    use crate::lp::SLACK;
    let states = crate::robustness::combination_of(c.i, prep.n_contacts());
    let Ok(r) = prep.partial_admitted(&states) else {
        return Ok(None);
    };
    let mut gkr = r.gkr.clone();
    for col in 3..6 {
        gkr.column_mut(col).scale_mut(rho);
    }
    let Some(smax) = singular_values(&gkr).first().copied().filter(|&s| s > 0.0) else {
        return Ok(None);
    };
    // ℓ and d̄ from the geometry, where it was refined: every candidate of
    // a refined geometry has passed through both before it gets here, so
    // the bound does not depend on what the cache held.
    let (known, dbar) = match (refined, c.dbar.get()) {
        (true, Some(Ok(d))) => (c.lp * (1.0 + SLACK) + SLACK, *d),
        _ => (f64::INFINITY, f64::INFINITY),
    };
    if floor.is_some_and(|f| known.min(dbar) / smax <= f) {
        return Ok(Some(Visit::Pruned));
    }
    // E_C, an SVD, only where it could be all of N(G_C); the LP below
    // needs only a space that holds it.
    if r.spans_all() {
        // E_C = N(G_C): d* = d̄.
        let d = dbar_of(prep, c, p)?;
        if d <= 0.0 {
            return Ok(Some(Visit::Pruned));
        }
        let w = Winner {
            v: d / smax,
            d,
            smax,
            i: c.i,
        };
        return Ok(Some(Visit::Exact(w)));
    }
    // Prune below the floor with a relative slack, and where d* ≤ 0.
    let need = floor.map_or(-SLACK, |f| f * (1.0 - SLACK) * smax);
    let lp = margin_relaxed(&r.kept, &r.lambda0, &r.span(), (p.mu, p.fmin, p.fmax), need);
    if lp < need {
        return Ok(Some(Visit::Pruned));
    }
    let bound = ((lp * (1.0 + SLACK) + SLACK).min(known).min(dbar)) / smax;
    let pending = Pending {
        bound,
        i: c.i,
        smax,
        partial: r,
    };
    Ok(Some(Visit::Pending(Box::new(pending))))
}
