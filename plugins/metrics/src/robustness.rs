//! PCR and PGR: potential contact and grasp robustness (Pozzi, Malvezzi,
//! Prattichizzo, RA-L 2017; article §3.3 and Appendix B; docs/design.md §4.1–4.2).
//!
//! - **PCR** = 1 / min_y V(y) with λ(y) = λ0 + E y over all contacts
//!   (cost in [`crate::barrier`]).
//! - **PGR** = max over admissible contact-state combinations C of
//!   1 / min_y V_C(y). Each contact is in state 1 (full contact, 3 force
//!   components), 2 (normal force only) or 3 (detached). For C the kept force
//!   components are λ = S_C λ_C; the reduced model is
//!   G_C = G S_C, J_C = S_Cᵀ J, K_C = (Kc_C⁻¹ + J_C (Cq + Ca) J_Cᵀ)⁻¹,
//!   and C is admissible when rank(K_C G_Cᵀ) = 6. The object stays where it is.
//!
//! Two modes:
//! - `consistent` (default): state 2 keeps the component along the contact
//!   normal, Kc_C is the grasp's contact stiffness restricted to the kept
//!   components, and the particular solution is λ0 = −G_K^R w.
//! - `syngrasp`: reproduces the published SynGrasp/Pozzi code: state 2 keeps
//!   the world-z component of the force (while the cost reads it as the normal
//!   one — a bug), Kc_C = ks·I, and λ0 = −pinv(G_C) w. E spans the same
//!   subspace either way; the values differ wherever a state-2 contact's normal
//!   is not the world z axis or w ≠ 0 (on the 5-fingertip reference case PGR
//!   is 29.86 in `syngrasp` mode and 59.75 in `consistent` mode).

use crate::barrier::{Kept, Limits, Minimum, NewtonSettings, minimise, minimise_with};
use crate::keys::{KS, MAX_COMBINATIONS, MODE, PCR_KEYS, PGR_KEYS, PGR_SEARCH};
pub use crate::keys::{Mode, Search};
use handopt_core::linalg::{pinv, rank, spd_inverse};
use handopt_core::{
    ContactModel, Error, GraspSystem, MetricParams, MetricStatus, MetricValue, ParamKey,
    QualityMetric, Singularity, internal_force_basis,
};
use nalgebra::{DMatrix, DVector, Matrix6, Vector3};
use rayon::prelude::*;
use serde_json::{Value, json};

/// Direction kept by a state-2 contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State2 {
    /// along the inward normal (consistent)
    Normal,
    /// the world z component (SynGrasp's code)
    WorldZ,
}

/// Particular solution of G λ = −w.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Particular {
    /// −G_K^R w, the compliant one
    Gkr,
    /// −pinv(G) w
    Pinv,
}

/// Contact stiffness of the reduced model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReducedStiffness {
    /// the grasp's Kc restricted to the kept components
    Model,
    /// ks · I (SynGrasp)
    Isotropic(f64),
}

/// The three choices that make a PGR definition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Definition {
    /// state-2 direction
    pub state2: State2,
    /// particular solution
    pub particular: Particular,
    /// reduced contact stiffness
    pub stiffness: ReducedStiffness,
}

impl Definition {
    /// The definition of a mode, with the `ks` of `syngrasp` mode (default:
    /// the first diagonal entry of Kc).
    pub fn of(mode: Mode, grasp: &GraspSystem, ks: Option<f64>) -> Self {
        match mode {
            Mode::Consistent => Definition {
                state2: State2::Normal,
                particular: Particular::Gkr,
                stiffness: ReducedStiffness::Model,
            },
            Mode::Syngrasp => Definition {
                state2: State2::WorldZ,
                particular: Particular::Pinv,
                stiffness: ReducedStiffness::Isotropic(ks.unwrap_or(grasp.kc[(0, 0)])),
            },
        }
    }
}

/// What is shared by every combination of one grasp.
pub struct Prepared<'a> {
    grasp: &'a GraspSystem,
    def: Definition,
    lim: Limits,
    /// Kc⁻¹ + J Cj Jᵀ
    c_model: DMatrix<f64>,
    /// J Cj Jᵀ
    m_hand: DMatrix<f64>,
    /// J T_a
    jt: DMatrix<f64>,
    w: DVector<f64>,
    /// Per contact, G_i G_iᵀ of its full and of its normal-only columns:
    /// G_C G_Cᵀ is their sum over a combination's kept contacts.
    grams: Vec<(Matrix6<f64>, Matrix6<f64>)>,
}

/// Outcome of one combination.
#[derive(Clone, Debug)]
pub enum Combo {
    /// rank(K_C G_Cᵀ) < 6
    Rejected {
        /// the rank found
        rank: usize,
    },
    /// admissible and minimised
    Evaluated {
        /// the minimum
        min: Minimum,
        /// dim E_C
        dim_e: usize,
    },
}

impl<'a> Prepared<'a> {
    /// Precompute the hand compliance for a grasp.
    pub fn new(
        grasp: &'a GraspSystem,
        params: &MetricParams,
        def: Definition,
    ) -> Result<Self, Singularity> {
        let cj = grasp.joint_compliance()?;
        let m_hand = &grasp.j * cj * grasp.j.transpose();
        let kc_inv = spd_inverse(&grasp.kc).ok_or(Singularity::SingularActuation {
            reason: "Kc is not positive definite".into(),
        })?;
        let jt = &grasp.j * grasp.actuation.active_map()?;
        let grams = (0..grasp.n_contacts())
            .map(|i| {
                let gi = grasp.g.fixed_view::<6, 3>(0, 3 * i).into_owned();
                let d = match def.state2 {
                    State2::Normal => grasp.contacts[i].normal,
                    State2::WorldZ => Vector3::z(),
                };
                let gn = gi * d;
                (gi * gi.transpose(), gn * gn.transpose())
            })
            .collect();
        Ok(Prepared {
            grams,
            grasp,
            def,
            lim: Limits {
                mu: params.mu,
                fmin: params.fmin,
                fmax: params.fmax,
                epsilon: params.epsilon,
            },
            c_model: kc_inv + &m_hand,
            m_hand,
            jt,
            w: DVector::from_column_slice(&params.w),
        })
    }

    /// Evaluate one combination (states 1/2/3 per contact).
    ///
    /// Each kept component is a column of S_C with at most three non-zeros
    /// (one contact's block), so G_C, C_C = S_Cᵀ C S_C and S_Cᵀ J T_a are
    /// gathered rather than multiplied; K_C is applied through a Cholesky
    /// factor of C_C, never formed.
    pub fn combination(&self, states: &[ContactState]) -> Combo {
        match self.reduce(states) {
            Err(rank) => Combo::Rejected { rank },
            Ok(r) => {
                let min = minimise(&r.lambda0, &r.e, &r.kept, &self.lim);
                Combo::Evaluated {
                    min,
                    dim_e: r.e.ncols(),
                }
            }
        }
    }

    /// Whether every kept constraint of combination `states` holds strictly at
    /// its minimiser's forces `lambda` (as `Minimum::lambda`).
    pub fn constraints_hold(&self, states: &[ContactState], lambda: &DVector<f64>) -> bool {
        match self.reduce(states) {
            Ok(r) => crate::barrier::all_hold(lambda, &r.kept, &self.lim),
            Err(_) => false,
        }
    }

    /// The kept force components of a combination (rows of λ and their
    /// weights, within one contact's block) and how each kept contact
    /// enters λ_C.
    fn components(&self, states: &[ContactState]) -> (Vec<Component>, Vec<Kept>) {
        let m = kept_components(states);
        let mut comp: Vec<Component> = Vec::with_capacity(m);
        let mut kept = Vec::with_capacity(states.len());
        for (i, &s) in states.iter().enumerate() {
            match s {
                ContactState::Full => {
                    kept.push(Kept::Full {
                        at: comp.len(),
                        normal: self.grasp.contacts[i].normal,
                    });
                    for k in 0..3 {
                        let mut w = [0.0; 3];
                        w[k] = 1.0;
                        comp.push(([3 * i, 3 * i + 1, 3 * i + 2], w, 3));
                    }
                }
                ContactState::Normal => {
                    let d = match self.def.state2 {
                        State2::Normal => self.grasp.contacts[i].normal,
                        State2::WorldZ => Vector3::z(),
                    };
                    kept.push(Kept::Scalar { at: comp.len() });
                    comp.push(([3 * i, 3 * i + 1, 3 * i + 2], [d.x, d.y, d.z], 3));
                }
                ContactState::Detached => {}
            }
        }
        (comp, kept)
    }

    /// Whether combination `states` passes the rank test of [`Self::reduce`]
    /// (rank G_C = 6) — what the `admissible` count needs of a combination
    /// the bound skips.
    pub fn rank_admits(&self, states: &[ContactState]) -> bool {
        kept_components(states) >= 6 && self.rank_admits_with(states, &self.gram(states))
    }

    /// G_C G_Cᵀ, summed from the contacts' 6 × 6 blocks.
    pub fn gram(&self, states: &[ContactState]) -> Matrix6<f64> {
        let mut gram = Matrix6::zeros();
        for (&st, (full, normal)) in states.iter().zip(&self.grams) {
            match st {
                ContactState::Full => gram += full,
                ContactState::Normal => gram += normal,
                ContactState::Detached => {}
            }
        }
        gram
    }

    /// [`Self::rank_admits`] with the combination's G_C G_Cᵀ at hand.
    pub fn rank_admits_with(&self, states: &[ContactState], gram: &Matrix6<f64>) -> bool {
        // The eigenvalues of G_C G_Cᵀ are the squared singular values of
        // G_C: a smallest one above 1e-8 of the largest (σ ratio > 1e-4, far
        // above RANK_RTOL) is rank 6 beyond doubt; anything closer is
        // decided by `rank` itself, as `reduce` decides it.
        let ev = gram.symmetric_eigenvalues();
        let (lo, hi) = (ev.min(), ev.max());
        if hi > 0.0 && lo > 1e-8 * hi {
            return true;
        }
        let (comp, _) = self.components(states);
        rank(&gather(&self.grasp.g, &comp)) == 6
    }

    /// The number of contacts of the grasp.
    pub fn n_contacts(&self) -> usize {
        self.grasp.n_contacts()
    }

    /// The design-independent part of one combination: its kept contacts
    /// and G_C (no rank test: for combinations already admitted).
    pub fn geometry(&self, states: &[ContactState]) -> (Vec<Kept>, DMatrix<f64>) {
        let (comp, kept) = self.components(states);
        (kept, gather(&self.grasp.g, &comp))
    }

    /// The reduced model of one combination, or the rank that rejects it.
    pub fn reduce(&self, states: &[ContactState]) -> Result<Reduced, usize> {
        let m = kept_components(states);
        if m < 6 {
            // rank G_C ≤ m < 6.
            return Err(m);
        }
        let (comp, kept) = self.components(states);
        let gr = gather(&self.grasp.g, &comp);
        let r = rank(&gr);
        if r < 6 {
            return Err(r);
        }
        self.reduce_ranked(comp, kept, gr)
    }

    fn reduce_ranked(
        &self,
        comp: Vec<Component>,
        kept: Vec<Kept>,
        gr: DMatrix<f64>,
    ) -> Result<Reduced, usize> {
        self.partial_ranked(comp, kept, gr).map(Partial::finish)
    }

    /// [`Self::reduce`] for a combination already known to have rank
    /// G_C = 6 (admitted by [`Self::rank_admits`]: no rank SVD), up to, not
    /// including, the basis E_C (an SVD): what a bound needs first.
    /// [`Partial::finish`] gives the same [`Reduced`] as `reduce`, to the bit.
    pub fn partial_admitted(&self, states: &[ContactState]) -> Result<Partial, usize> {
        let (comp, kept) = self.components(states);
        let gr = gather(&self.grasp.g, &comp);
        self.partial_ranked(comp, kept, gr)
    }

    fn partial_ranked(
        &self,
        comp: Vec<Component>,
        kept: Vec<Kept>,
        gr: DMatrix<f64>,
    ) -> Result<Partial, usize> {
        let (m, r) = (comp.len(), 6);
        let (base, iso) = match self.def.stiffness {
            ReducedStiffness::Model => (&self.c_model, None),
            ReducedStiffness::Isotropic(ks) => (&self.m_hand, Some(1.0 / ks)),
        };
        let mut cr = DMatrix::from_fn(m, m, |a, b| {
            let (ra, wa, na) = &comp[a];
            let (rb, wb, nb) = &comp[b];
            let mut v = 0.0;
            for x in 0..*na {
                if wa[x] == 0.0 {
                    continue;
                }
                for y in 0..*nb {
                    v += wa[x] * wb[y] * base[(ra[x], rb[y])];
                }
            }
            v
        });
        if let Some(c) = iso {
            for d in 0..m {
                cr[(d, d)] += c;
            }
        }
        let Some(chol) = cr.cholesky() else {
            return Err(r);
        };
        let jtr = DMatrix::from_fn(m, self.jt.ncols(), |a, c| {
            let (rows, w, n) = &comp[a];
            (0..*n).map(|k| w[k] * self.jt[(rows[k], c)]).sum()
        });
        let kg = chol.solve(&gr.transpose()); // K_C G_Cᵀ (m × 6)
        let kj = chol.solve(&jtr); // K_C J_C T_a (m × na)
        let Some(gkg) = (&gr * &kg).cholesky() else {
            return Err(r);
        };
        let gkr = gkg.solve(&kg.transpose()).transpose(); // K Gᵀ (G K Gᵀ)⁻¹
        let p = &kj - &gkr * (&gr * &kj);
        let lambda0 = match self.def.particular {
            Particular::Gkr => -(&gkr * &self.w),
            Particular::Pinv => -(pinv(&gr) * &self.w),
        };
        Ok(Partial {
            kept,
            lambda0,
            gkr,
            g: gr,
            p,
            kj,
        })
    }

    /// The force limits.
    pub fn limits(&self) -> &Limits {
        &self.lim
    }
}

/// One kept force component: rows of λ, their weights, how many.
type Component = ([usize; 3], [f64; 3], usize);

/// The columns of `a` a combination keeps (each a weighted sum of one
/// contact's three columns).
fn gather(a: &DMatrix<f64>, comp: &[Component]) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), comp.len(), |r, c| {
        let (rows, w, n) = &comp[c];
        (0..*n).map(|k| w[k] * a[(r, rows[k])]).sum()
    })
}

/// The reduced model of one contact-state combination.
#[derive(Clone, Debug)]
pub struct Reduced {
    /// the kept contacts and where their forces sit in λ_C
    pub kept: Vec<Kept>,
    /// particular solution λ0 (m)
    pub lambda0: DVector<f64>,
    /// controllable internal forces E_C (m × h)
    pub e: DMatrix<f64>,
    /// G_K^R of the reduced model (m × 6)
    pub gkr: DMatrix<f64>,
    /// G_C (6 × m)
    pub g: DMatrix<f64>,
}

/// A reduced model without its basis E_C yet ([`Prepared::partial_admitted`]).
pub struct Partial {
    /// the kept contacts and where their forces sit in λ_C
    pub kept: Vec<Kept>,
    /// particular solution λ0 (m)
    pub lambda0: DVector<f64>,
    /// G_K^R of the reduced model (m × 6)
    pub gkr: DMatrix<f64>,
    /// G_C (6 × m)
    pub g: DMatrix<f64>,
    /// the internal forces the inputs make, (I − G_K^R G_C) K_C J_C T_a
    p: DMatrix<f64>,
    kj: DMatrix<f64>,
}

impl Partial {
    /// The whole reduced model: E_C from P by its SVD, as `reduce` does.
    pub fn finish(self) -> Reduced {
        let e = internal_force_basis(&self.p, &self.kj, self.g.ncols() - 6);
        Reduced {
            kept: self.kept,
            lambda0: self.lambda0,
            e,
            gkr: self.gkr,
            g: self.g,
        }
    }

    /// Whether E_C = N(G_C), decided as [`Self::finish`] decides dim E_C
    /// (its SVD), without building the rest; false at once where the
    /// columns of P cannot span N(G_C).
    pub fn spans_all(&self) -> bool {
        let free = self.g.ncols() - 6;
        free <= self.p.ncols() && internal_force_basis(&self.p, &self.kj, free).ncols() == free
    }

    /// An orthonormal basis of a space holding E_C (range P, by a
    /// Householder QR: no SVD, no rank decision), for bounds.
    pub fn span(&self) -> DMatrix<f64> {
        let k = self.p.ncols().min(self.p.nrows());
        self.p.clone().qr().q().columns(0, k).into_owned()
    }
}

/// The state of one contact in a PGR combination; reports write it as the
/// number of the literature (1, 2, 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum ContactState {
    /// 1: full contact, three force components.
    Full = 1,
    /// 2: the normal force only.
    Normal = 2,
    /// 3: detached.
    Detached = 3,
}

impl ContactState {
    /// From 1, 2 or 3.
    pub fn from_number(n: u64) -> Option<Self> {
        match n {
            1 => Some(ContactState::Full),
            2 => Some(ContactState::Normal),
            3 => Some(ContactState::Detached),
            _ => None,
        }
    }
}

impl serde::Serialize for ContactState {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// Number of force components a combination keeps: 3 per full contact, 1 per
/// normal-only contact.
pub fn kept_components(states: &[ContactState]) -> usize {
    states
        .iter()
        .map(|s| match s {
            ContactState::Full => 3,
            ContactState::Normal => 1,
            ContactState::Detached => 0,
        })
        .sum()
}

/// Combination number k in SynGrasp's `permn` order (last contact fastest).
pub fn combination_of(mut k: usize, nc: usize) -> Vec<ContactState> {
    const BY_DIGIT: [ContactState; 3] = [
        ContactState::Full,
        ContactState::Normal,
        ContactState::Detached,
    ];
    let mut s = vec![ContactState::Full; nc];
    for i in (0..nc).rev() {
        s[i] = BY_DIGIT[k % 3];
        k /= 3;
    }
    s
}

impl Search {
    /// Whether combination `c` is one this search visits. `pcr_friction` is
    /// the PCR friction margin per contact (H1 only).
    pub fn admits(&self, c: &[ContactState], pcr_friction: Option<&[f64]>) -> bool {
        use ContactState::{Detached, Full, Normal};
        let count = |s: ContactState| c.iter().filter(|&&x| x == s).count();
        match self {
            Search::Exact => true,
            Search::H1(kg) => match pcr_friction {
                Some(sf) => c
                    .iter()
                    .zip(sf)
                    .all(|(&s, &f)| if f > -kg { s == Normal } else { true }),
                None => false,
            },
            // K larger than the contacts visits nothing (no underflow).
            Search::H2(k) => count(Full) == *k && c.len().checked_sub(*k) == Some(count(Detached)),
            Search::H3(k) => count(Full) == *k,
            Search::H4(k) => count(Full) == *k && (count(Normal) == *k || count(Normal) == k + 1),
        }
    }

    /// How many combinations of `nc` contacts this search visits, by
    /// counting (no enumeration); saturates at `u128::MAX`.
    pub fn count(&self, nc: usize, pcr_friction: Option<&[f64]>) -> u128 {
        let pow = |b: u128, e: usize| b.checked_pow(e as u32).unwrap_or(u128::MAX);
        let mul = |a: u128, b: u128| a.saturating_mul(b);
        match self {
            Search::Exact => pow(3, nc),
            Search::H1(kg) => {
                // Without the PCR forces H1 admits nothing (as `admits`).
                pcr_friction.map_or(0, |sf| pow(3, sf.iter().filter(|&&f| f <= -kg).count()))
            }
            Search::H2(k) => binomial(nc, *k),
            Search::H3(k) => mul(binomial(nc, *k), pow(2, nc.saturating_sub(*k))),
            Search::H4(k) => {
                let rest = nc.saturating_sub(*k);
                mul(
                    binomial(nc, *k),
                    binomial(rest, *k).saturating_add(binomial(rest, k + 1)),
                )
            }
        }
    }

    /// The combinations visited, by their number in `permn` order (streamed:
    /// nothing is held but the current one).
    pub fn visit(
        &self,
        nc: usize,
        pcr_friction: Option<&[f64]>,
    ) -> impl ParallelIterator<Item = (usize, Vec<ContactState>)> {
        (0..3usize.pow(nc as u32))
            .into_par_iter()
            .map(move |k| (k, combination_of(k, nc)))
            .filter(move |(_, c)| self.admits(c, pcr_friction))
    }
}

/// n choose k, saturating.
fn binomial(n: usize, k: usize) -> u128 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    let mut r: u128 = 1;
    for i in 0..k {
        // r · (n − i) / (i + 1) stays whole at every step.
        r = match r.checked_mul((n - i) as u128) {
            Some(x) => x / (i as u128 + 1),
            None => return u128::MAX,
        };
    }
    r
}

/// Largest contact count whose combinations are enumerated (3^16 ≈ 43 M
/// numbers, filtered in about a second); heuristics visit a subset of them.
pub const ENUMERATE_MAX_CONTACTS: usize = 16;

/// A PGR search too large to run under the `max_combinations` budget: why,
/// with the estimated time, and how to allow it. `None` when it may run.
/// `cpu_seconds_each` is the measured cost of one combination on one core.
pub fn too_large(
    metric: &str,
    search: &Search,
    nc: usize,
    pcr_friction: Option<&[f64]>,
    budget: u64,
    cpu_seconds_each: f64,
) -> Option<String> {
    if nc > ENUMERATE_MAX_CONTACTS {
        return Some(format!(
            "{metric} enumerates 3^{nc} contact-state combinations for {nc} contacts; at most {ENUMERATE_MAX_CONTACTS} contacts are supported"
        ));
    }
    let n = search.count(nc, pcr_friction);
    if n <= budget as u128 {
        return None;
    }
    let threads = rayon::current_num_threads().max(1) as f64;
    let secs = n as f64 * cpu_seconds_each / threads;
    Some(format!(
        "{metric} with search {} visits {n} combinations for {nc} contacts, about {} on {threads} threads; the limit is max_combinations = {budget} (allow it with max_combinations = {n}, or use a heuristic search, e.g. pgr_search=h4)",
        search.name(),
        human_seconds(secs),
    ))
}

fn human_seconds(s: f64) -> String {
    if s < 1.0 {
        "under 1 s".into()
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// Result of a PGR search.
#[derive(Clone, Debug)]
pub struct PgrResult {
    /// PGR (0 when no combination is admissible)
    pub value: f64,
    /// winning combination
    pub best: Option<Vec<ContactState>>,
    /// its minimum
    pub best_min: Option<Minimum>,
    /// combinations admissible (passed the rank test)
    pub admissible: usize,
    /// admissible combinations minimised (the others were skipped by the bound)
    pub evaluated: usize,
    /// combinations visited
    pub visited: usize,
}

/// The best of a stream of combinations: the largest value, the smallest
/// number among ties (so the answer does not depend on the thread count).
#[derive(Clone, Debug, Default)]
struct Best {
    best: Option<(f64, usize, Vec<ContactState>, Minimum)>,
    admissible: usize,
    evaluated: usize,
    visited: usize,
}

impl Best {
    /// One combination visited and not minimised.
    fn visited() -> Best {
        Best {
            visited: 1,
            ..Best::default()
        }
    }

    /// One combination visited and, if admissible, minimised.
    fn minimised(prep: &Prepared, k: usize, c: Vec<ContactState>) -> Best {
        match prep.combination(&c) {
            Combo::Evaluated { min, .. } => Best {
                admissible: 1,
                evaluated: 1,
                best: Some((1.0 / min.v, k, c, min)),
                ..Best::visited()
            },
            Combo::Rejected { .. } => Best::visited(),
        }
    }

    fn into_result(self) -> PgrResult {
        let (value, best, best_min) = match self.best {
            Some((v, _, c, m)) => (v, Some(c), Some(m)),
            None => (0.0, None, None),
        };
        PgrResult {
            value,
            best,
            best_min,
            admissible: self.admissible,
            evaluated: self.evaluated,
            visited: self.visited,
        }
    }

    fn merge(self, o: Best) -> Best {
        let best = match (self.best, o.best) {
            (Some(a), Some(b)) => Some(if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                b
            } else {
                a
            }),
            (a, b) => a.or(b),
        };
        Best {
            best,
            admissible: self.admissible + o.admissible,
            evaluated: self.evaluated + o.evaluated,
            visited: self.visited + o.visited,
        }
    }
}

/// The combination numbers (`permn` order, increasing) with exactly `nf`
/// full and `ns` normal-only contacts of `nc`.
fn group_members(nc: usize, nf: usize, ns: usize) -> Vec<usize> {
    fn rec(left: usize, k: usize, n: [usize; 3], out: &mut Vec<usize>) {
        if left == 0 {
            out.push(k);
            return;
        }
        for d in 0..3 {
            if n[d] > 0 {
                let mut m = n;
                m[d] -= 1;
                rec(left - 1, k * 3 + d, m, out);
            }
        }
    }
    let mut out = Vec::new();
    rec(nc, 0, [nf, ns, nc - nf - ns], &mut out);
    out
}

/// Run a PGR search (exact: the same value and combination as minimising
/// every admissible combination). The combinations are taken in groups of
/// equal counts (nf full, ns normal-only contacts), in decreasing order of
/// the group's bound on 1 / min V_C — V_C averages its kept contacts'
/// barrier terms, each at least the contact's floor
/// ([`crate::barrier::floors`], which needs no geometry) — and a group whose
/// bound is below the best value found is not minimised, only rank-tested
/// (so `admissible` still counts every combination). Memory holds one group
/// of numbers at a time.
pub fn pgr(prep: &Prepared, search: &Search, pcr_friction: Option<&[f64]>) -> PgrResult {
    let nc = prep.grasp.n_contacts();
    let (full, scalar) = crate::barrier::floors(prep.limits());
    let mut groups: Vec<(f64, usize, usize)> = Vec::new();
    for nf in 0..=nc {
        for ns in 0..=nc - nf {
            // 3 nf + ns < 6 components: rank G_C < 6, never admissible.
            let bound = if 3 * nf + ns < 6 {
                f64::NEG_INFINITY
            } else {
                (nf + ns) as f64 / (nf as f64 * full + ns as f64 * scalar)
            };
            groups.push((bound, nf, ns));
        }
    }
    groups.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut acc = Best::default();
    for &(bound, nf, ns) in &groups {
        let skip = acc.best.as_ref().is_some_and(|b| bound < b.0);
        let part = group_members(nc, nf, ns)
            .into_par_iter()
            .map(|k| {
                let c = combination_of(k, nc);
                if !search.admits(&c, pcr_friction) {
                    return Best::default();
                }
                if bound == f64::NEG_INFINITY {
                    Best::visited()
                } else if skip {
                    Best {
                        admissible: prep.rank_admits(&c) as usize,
                        ..Best::visited()
                    }
                } else {
                    Best::minimised(prep, k, c)
                }
            })
            .reduce(Best::default, Best::merge);
        acc = acc.merge(part);
    }
    acc.into_result()
}

/// Plain enumeration (every admissible combination minimised): the
/// reference the bounded search [`pgr`] is tested against.
pub fn pgr_enumerated(prep: &Prepared, search: &Search, pcr_friction: Option<&[f64]>) -> PgrResult {
    let nc = prep.grasp.n_contacts();
    let r = search
        .visit(nc, pcr_friction)
        .map(|(k, c)| Best::minimised(prep, k, c))
        .reduce(Best::default, Best::merge);
    r.into_result()
}

/// PCR of a grasp: the all-full combination of the grasp's own model.
pub fn pcr(
    grasp: &GraspSystem,
    params: &MetricParams,
    mode: Mode,
) -> Result<(Minimum, usize), Singularity> {
    pcr_with(grasp, params, mode, &NewtonSettings::default())
}

/// PCR with given Newton settings.
pub fn pcr_with(
    grasp: &GraspSystem,
    params: &MetricParams,
    mode: Mode,
    newton: &NewtonSettings,
) -> Result<(Minimum, usize), Singularity> {
    let c = grasp.analyse()?;
    let w = DVector::from_column_slice(&params.w);
    let lambda0 = match mode {
        Mode::Consistent => -(&c.gkr * &w),
        Mode::Syngrasp => -(pinv(&grasp.g) * &w),
    };
    let kept: Vec<Kept> = grasp
        .contacts
        .iter()
        .enumerate()
        .map(|(i, ct)| Kept::Full {
            at: 3 * i,
            normal: ct.normal,
        })
        .collect();
    let lim = Limits {
        mu: params.mu,
        fmin: params.fmin,
        fmax: params.fmax,
        epsilon: params.epsilon,
    };
    Ok((
        minimise_with(&lambda0, &c.e, &kept, &lim, newton),
        c.e.ncols(),
    ))
}

fn margins(
    grasp: &GraspSystem,
    lambda: &DVector<f64>,
    params: &MetricParams,
) -> (Vec<Value>, bool, Vec<f64>) {
    let lim = Limits {
        mu: params.mu,
        fmin: params.fmin,
        fmax: params.fmax,
        epsilon: params.epsilon,
    };
    let mut all = true;
    let mut fr = Vec::new();
    let rows = grasp
        .contacts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let l = Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]);
            let (sf, sm, sx) = crate::barrier::sigmas(&l, &c.normal, &lim);
            all &= sf < 0.0 && sm < 0.0 && sx < 0.0;
            fr.push(sf);
            json!({"contact": c.label, "friction": sf, "fmin": sm, "fmax": sx})
        })
        .collect();
    (rows, all, fr)
}

/// The `pcr` metric.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pcr {
    /// Settings of the Newton minimiser.
    pub newton: NewtonSettings,
}

impl QualityMetric for Pcr {
    fn id(&self) -> &str {
        "pcr"
    }
    fn description(&self) -> &str {
        "potential contact robustness: 1 / min V over the controllable internal forces"
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &PCR_KEYS
    }
    fn evaluate(&self, grasp: &GraspSystem, params: &MetricParams) -> Result<MetricValue, Error> {
        if let Some(why) = ContactModel::hard_only(params, self.id())? {
            return Ok(MetricValue::refused(why));
        }
        let mode = MODE.get(params)?;
        match pcr_with(grasp, params, mode, &self.newton) {
            Err(s) => Ok(MetricValue::singular(&s)),
            Ok((min, dim_e)) => {
                let (rows, all, _) = margins(grasp, &min.lambda, params);
                let mut mv = MetricValue::ok(1.0 / min.v)
                    .detail("v", min.v)
                    .detail("y", min.y.iter().copied().collect::<Vec<_>>())
                    .detail("lambda", min.lambda.iter().copied().collect::<Vec<_>>())
                    .detail("margins", rows)
                    .detail("all_constraints_hold", all)
                    .detail("dim_e", dim_e)
                    .detail("newton_iterations", min.iterations)
                    .detail("gradient_norm", min.gradient_norm)
                    .detail("mode", mode.name());
                if !min.converged {
                    mv.status = MetricStatus::NotConverged;
                } else if !all {
                    // No internal force keeps every constraint: the value
                    // (often ~1e-12) measures the violation, not robustness.
                    // The grasp is not robust at all: 0, so that a study
                    // ranks it below every feasible one rather than by the
                    // digits of its violation (1/V stays in `v`).
                    mv.status = MetricStatus::Infeasible;
                    mv.value = 0.0;
                }
                Ok(mv)
            }
        }
    }
}

/// The `pgr` metric.
#[derive(Clone, Copy, Debug)]
pub struct Pgr;

/// A heuristic search lists the combinations it tried when there are at
/// most this many.
const TRIED_LISTED: usize = 1000;

/// CPU time per combination of the bounded exact search (most are only
/// rank-tested), measured on the paradigmatic hand's benchmark grasps of
/// 12–16 contacts (2.6–3.3 µs, `tests/fixtures/paradigmatic20_bench.toml`,
/// rounded up); used only for the estimate of a refusal.
const PGR_CPU_SECONDS: f64 = 5e-6;

impl QualityMetric for Pgr {
    fn id(&self) -> &str {
        "pgr"
    }
    fn description(&self) -> &str {
        "potential grasp robustness: best PCR over admissible contact-state combinations"
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &PGR_KEYS
    }
    fn evaluate(&self, grasp: &GraspSystem, params: &MetricParams) -> Result<MetricValue, Error> {
        if let Some(why) = ContactModel::hard_only(params, self.id())? {
            return Ok(MetricValue::refused(why));
        }
        let nc = grasp.n_contacts();
        let search = PGR_SEARCH.get(params)?;
        let mode = MODE.get(params)?;
        let ks = KS.get(params)?;
        let friction = if matches!(search, Search::H1(_)) {
            match pcr(grasp, params, mode) {
                Ok((min, _)) => Some(margins(grasp, &min.lambda, params).2),
                Err(s) => return Ok(MetricValue::singular(&s)),
            }
        } else {
            None
        };
        let budget = MAX_COMBINATIONS.get(params)?;
        if let Some(why) = too_large(
            "pgr",
            &search,
            nc,
            friction.as_deref(),
            budget,
            PGR_CPU_SECONDS,
        ) {
            return Ok(MetricValue::refused(why));
        }
        let def = Definition::of(mode, grasp, ks);
        let prep = match Prepared::new(grasp, params, def) {
            Ok(p) => p,
            Err(s) => return Ok(MetricValue::singular(&s)),
        };
        let r = pgr(&prep, &search, friction.as_deref());
        let mut mv = MetricValue::ok(r.value)
            .detail(
                "combination",
                r.best.clone().map_or(Value::Null, |b| json!(b)),
            )
            .detail("admissible", r.admissible)
            .detail("evaluated", r.evaluated)
            .detail("visited", r.visited)
            .detail("search", search.name())
            .detail("mode", mode.name());
        if let Some(m) = &r.best_min {
            mv = mv
                .detail("v", m.v)
                .detail("lambda", m.lambda.iter().copied().collect::<Vec<_>>());
        }
        if !matches!(search, Search::Exact) && r.visited <= TRIED_LISTED {
            let tried: Vec<Vec<ContactState>> = search
                .visit(nc, friction.as_deref())
                .map(|(_, c)| c)
                .collect();
            mv = mv.detail("tried", json!(tried));
        }
        if r.best.is_none() {
            mv.status = MetricStatus::NoAdmissibleCombination;
        } else if r.best_min.as_ref().is_some_and(|m| !m.converged) {
            mv.status = MetricStatus::NotConverged;
        } else if let (Some(b), Some(m)) = (&r.best, &r.best_min) {
            if !prep.constraints_hold(b, &m.lambda) {
                mv.status = MetricStatus::Infeasible;
            }
        }
        Ok(mv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_counted_combinations_are_the_visited_ones() {
        let friction = [-0.5, 0.2, -0.01, -3.0, 0.0, -0.2, 1.0];
        for nc in 0..=7 {
            let sf = &friction[..nc];
            let searches = [
                Search::Exact,
                Search::H1(0.0),
                Search::H1(0.1),
                Search::H2(2),
                Search::H2(4),
                Search::H3(2),
                Search::H4(1),
                Search::H4(2),
                Search::H4(3),
            ];
            for s in searches {
                let visited = s.visit(nc, Some(sf)).count() as u128;
                assert_eq!(
                    s.count(nc, Some(sf)),
                    visited,
                    "{} at {nc} contacts",
                    s.name()
                );
            }
        }
        assert_eq!(Search::Exact.count(200, None), u128::MAX);
        // K above the contact count visits nothing, without overflow.
        for s in [Search::H2(9), Search::H3(9), Search::H4(9)] {
            assert_eq!(s.visit(3, None).count(), 0, "{}", s.name());
            assert_eq!(s.count(3, None), 0, "{}", s.name());
        }
        assert_eq!(Search::H1(0.0).count(3, None), 0);
        assert_eq!(binomial(100, 50), 100_891_344_545_564_193_334_812_497_256);
    }

    #[test]
    fn a_search_over_its_budget_is_refused_with_an_estimate_and_the_override() {
        let why = too_large("pgr", &Search::Exact, 13, None, 531_441, 4e-5).unwrap();
        assert!(why.contains("1594323 combinations"), "{why}");
        assert!(why.contains("max_combinations = 1594323"), "{why}");
        assert!(too_large("pgr", &Search::Exact, 12, None, 531_441, 4e-5).is_none());
        assert!(too_large("pgr", &Search::H2(3), 16, None, 531_441, 4e-5).is_none());
        let why = too_large("pgr", &Search::H2(3), 17, None, u64::MAX, 4e-5).unwrap();
        assert!(why.contains("at most 16 contacts"), "{why}");
    }
}
