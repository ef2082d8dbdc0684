//! Q_eps and the volume of the grasp wrench space (docs/design.md §4.3).
//!
//! - L1 (Ferrari–Canny): GWS = conv of the primitive wrenches.
//! - L∞: GWS = Minkowski sum over contacts of conv({0} ∪ that contact's
//!   edges). Built exactly by summing one contact at a time and keeping only
//!   the hull vertices of each partial sum once it is six-dimensional. Its
//!   size grows like (m+1)^contacts before pruning; past
//!   [`LINF_MAX_CONTACTS`] contacts handopt refuses (status `refused`) rather
//!   than run for minutes (BENCHMARKS.md has the measured times).
//!
//! Q_eps = the distance from the origin to the nearest facet of the GWS when
//! the origin is inside, else 0; `q_signed` (a detail) is min over facets of
//! the facet offset, negative when the origin is outside. Wrench-space rank
//! below 6 gives 0 with status `low_rank`; no contacts, status `empty`.
//! Q_eps uses the expanding-polytope search of [`crate::hull`], which only
//! builds the hull near the origin; the volume (metric `gws_volume`) needs
//! the whole hull (quickhull). Both are pure Rust: the default build needs
//! no C toolchain or libclang (docs/design.md §4.3's decision, written down in
//! BENCHMARKS.md).

use crate::hull::{self, D, Degenerate, Point};
use crate::keys::{GWS, GWS_KEYS, GwsNorm};
use crate::wrench::primitive_wrenches;
use handopt_core::linalg::rank;
use handopt_core::{
    Error, GraspSystem, MetricParams, MetricStatus, MetricValue, ParamKey, QualityMetric,
};
use nalgebra::DMatrix;
use std::collections::HashSet;

/// L∞ refuses grasps with more contacts than this (measured: BENCHMARKS.md).
pub const LINF_MAX_CONTACTS: usize = 4;

/// Quickhull attempts: merge distance (relative to the largest point norm)
/// and the `method` reported.
const RETRIES: [(f64, &str); 3] = [
    (0.0, "quickhull"),
    (1e-8, "quickhull_joggle_1e-8"),
    (1e-7, "quickhull_joggle_1e-7"),
];

/// Outcome of a wrench-space evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct Gws {
    /// `ok`, `low_rank`, `empty`, `flat` (rank 6 but the points lie in a
    /// hyperplane not through the origin), `refused` (L∞ too large) or
    /// `hull_failed` (every retry broke; never seen on the test cases).
    pub status: MetricStatus,
    /// max(q_signed, 0).
    pub q_eps: f64,
    /// Signed margin (see module docs).
    pub q_signed: f64,
    /// Hull volume, when asked for.
    pub volume: Option<f64>,
    /// Rank of the wrench set.
    pub rank: usize,
    /// Number of wrenches (L∞: points of the pruned Minkowski sum).
    pub num_points: usize,
    /// Hull vertices (only known when the full hull was built).
    pub num_vertices: Option<usize>,
    /// How the value was computed: `expanding_polytope` or `quickhull`
    /// (`quickhull_retry` when the first method disagreed with itself).
    pub method: &'static str,
}

impl Gws {
    fn degenerate(status: MetricStatus, rank: usize, n: usize) -> Self {
        Gws {
            status,
            q_eps: 0.0,
            q_signed: 0.0,
            volume: Some(0.0),
            rank,
            num_points: n,
            num_vertices: Some(0),
            method: "none",
        }
    }
}

fn rows(w: &DMatrix<f64>) -> Vec<Point> {
    (0..w.nrows())
        .map(|i| std::array::from_fn(|k| w[(i, k)]))
        .collect()
}

/// Q_eps (and optionally the volume) of conv(points).
pub fn evaluate_points(pts: &[Point], want_volume: bool) -> Gws {
    if pts.is_empty() {
        return Gws::degenerate(MetricStatus::Empty, 0, 0);
    }
    let m = DMatrix::from_fn(D, pts.len(), |r, c| pts[c][r]);
    let r = rank(&m);
    if r < D {
        return Gws::degenerate(MetricStatus::LowRank, r, pts.len());
    }
    // Quickhull; when round-off breaks the hull (near-degenerate point
    // sets), retry on joggled points, and say so in `method`.
    let full = |method: &'static str| {
        for (joggle, name) in RETRIES {
            match hull::full_hull_joggled(pts, joggle) {
                Ok(h) => {
                    return Gws {
                        status: MetricStatus::Ok,
                        q_eps: h.q_signed.max(0.0),
                        q_signed: h.q_signed,
                        volume: Some(h.volume),
                        rank: r,
                        num_points: pts.len(),
                        num_vertices: Some(h.vertices.len()),
                        method: if joggle == 0.0 { method } else { name },
                    };
                }
                Err(Degenerate::NotConvex(_) | Degenerate::Unlinked) => continue,
                Err(Degenerate::TooMany(_)) => break,
                Err(_) => return Gws::degenerate(MetricStatus::Flat, r, pts.len()),
            }
        }
        Gws {
            method: "failed",
            ..Gws::degenerate(MetricStatus::HullFailed, r, pts.len())
        }
    };
    if want_volume {
        return full("quickhull");
    }
    match hull::nearest_facet(pts) {
        Ok(n) if n.origin_inside => Gws {
            status: MetricStatus::Ok,
            q_eps: n.facet.offset,
            q_signed: n.facet.offset,
            volume: None,
            rank: r,
            num_points: pts.len(),
            num_vertices: None,
            method: "expanding_polytope",
        },
        // The origin is outside: the signed margin needs every facet.
        Ok(_) => full("quickhull"),
        Err(Degenerate::Empty) => Gws::degenerate(MetricStatus::Empty, 0, 0),
        Err(_) => full("quickhull_retry"),
    }
}

/// The points of the L∞ wrench space (pruned Minkowski sum), or None when
/// the grasp has more than [`LINF_MAX_CONTACTS`] contacts.
pub fn linf_points(w: &DMatrix<f64>, num_contacts: usize) -> Option<Vec<Point>> {
    if num_contacts > LINF_MAX_CONTACTS {
        return None;
    }
    if num_contacts == 0 {
        return Some(Vec::new());
    }
    let m = w.nrows() / num_contacts;
    let all = rows(w);
    // Contacts whose edge wrenches coincide (to 1e-6 of the largest) add the
    // same set twice: A ⊕ A = 2A for convex A, so sum them once with weight
    // 2 rather than feed the hull a cloud of near-coincident points.
    let scale = all
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |a, x| a.max(x.abs()));
    let mut groups: Vec<(usize, f64)> = Vec::new();
    for i in 0..num_contacts {
        let same = groups.iter_mut().find(|(j, _)| {
            (0..m).all(|e| {
                (0..D).all(|k| (all[i * m + e][k] - all[*j * m + e][k]).abs() <= 1e-6 * scale)
            })
        });
        match same {
            Some(g) => g.1 += 1.0,
            None => groups.push((i, 1.0)),
        }
    }
    let mut sum: Vec<Point> = vec![[0.0; D]];
    for (gi, &(i, weight)) in groups.iter().enumerate() {
        let mut next = Vec::with_capacity(sum.len() * (m + 1));
        let mut seen = HashSet::new();
        for s in &sum {
            for e in std::iter::once(&[0.0; D]).chain(&all[i * m..(i + 1) * m]) {
                let p: Point = std::array::from_fn(|k| s[k] + weight * e[k]);
                // Exact duplicates (μ = 0, repeated contacts) only once.
                if seen.insert(p.map(|x| (x * 1e12).round() as i64)) {
                    next.push(p);
                }
            }
        }
        sum = match hull::full_hull(&next) {
            Ok(h) if gi + 1 < groups.len() => h.vertices.iter().map(|&k| next[k]).collect(),
            _ => next,
        };
    }
    Some(sum)
}

/// Q_eps of a grasp in the norm of the `gws` key.
pub fn evaluate(g: &GraspSystem, p: &MetricParams, want_volume: bool) -> Result<Gws, Error> {
    let w = primitive_wrenches(g, p)?;
    match GWS.get(p)? {
        GwsNorm::L1 => Ok(evaluate_points(&rows(&w), want_volume)),
        GwsNorm::Linf => match linf_points(&w, g.n_contacts()) {
            Some(pts) => Ok(evaluate_points(&pts, want_volume)),
            None => Ok(Gws {
                status: MetricStatus::Refused,
                q_eps: 0.0,
                q_signed: 0.0,
                volume: None,
                rank: rank(&w.transpose()),
                num_points: 0,
                num_vertices: None,
                method: "none",
            }),
        },
    }
}

fn to_value(g: &GraspSystem, p: &MetricParams, r: &Gws, value: f64) -> Result<MetricValue, Error> {
    let mut mv = MetricValue::ok(value)
        .detail("q_signed", r.q_signed)
        .detail("rank", r.rank)
        .detail("num_points", r.num_points)
        .detail("method", r.method)
        .detail("gws", GWS.get(p)?.name())
        .detail("torque_scale", g.torque_scale);
    if let Some(v) = r.volume {
        mv = mv.detail("volume", v);
    }
    if let Some(v) = r.num_vertices {
        mv = mv.detail("num_vertices", v);
    }
    if r.status == MetricStatus::Refused {
        mv = mv.detail(
            "reason",
            format!(
                "the L∞ wrench space of {} contacts is too large to build exactly (limit {LINF_MAX_CONTACTS}); use gws=l1",
                g.n_contacts()
            ),
        );
    }
    mv.status = r.status;
    Ok(mv)
}

/// The `q_eps` metric.
#[derive(Clone, Copy, Debug)]
pub struct QEps;

impl QualityMetric for QEps {
    fn id(&self) -> &str {
        "q_eps"
    }
    fn description(&self) -> &str {
        "Ferrari–Canny Q_eps: distance from the origin to the nearest facet of the grasp wrench space (gws = l1 | linf), torques divided by the torque scale"
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &GWS_KEYS
    }
    fn evaluate(&self, g: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        let r = evaluate(g, p, false)?;
        to_value(g, p, &r, r.q_eps)
    }
}

/// The `gws_volume` metric.
#[derive(Clone, Copy, Debug)]
pub struct GwsVolume;

impl QualityMetric for GwsVolume {
    fn id(&self) -> &str {
        "gws_volume"
    }
    fn description(&self) -> &str {
        "volume of the grasp wrench space (gws = l1 | linf), torques divided by the torque scale"
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        &GWS_KEYS
    }
    fn evaluate(&self, g: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        let r = evaluate(g, p, true)?;
        to_value(g, p, &r, r.volume.unwrap_or(0.0))
    }
}
