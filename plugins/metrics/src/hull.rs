//! Convex hulls of point sets in six dimensions, in pure Rust (docs/design.md §4.3).
//!
//! Two ways to use one incremental (beneath–beyond) hull:
//!
//! - [`nearest_facet`]: the expanding-polytope search. Start from a simplex of
//!   the points; repeatedly take the facet with the smallest offset (signed
//!   distance of the origin inside it) and ask for the support point of the
//!   set in that facet's normal; if it lies beyond the facet, add it, else the
//!   facet is a facet of the true hull. While some facet has the origin on
//!   its outer side, this grows the polytope towards the origin; once the
//!   origin is inside every current facet, the first true facet found is the
//!   nearest facet of the hull (the current polytope is inside the hull, so
//!   its nearest facet can only be nearer). Only the part of the hull that
//!   faces the origin is ever built.
//! - [`full_hull`]: quickhull (outside sets, furthest point first), every
//!   facet, for the volume and for the signed margin when the origin is
//!   outside.
//!
//! Facets are simplices (six vertices); coplanar points are not merged but
//! treated as inside: a point must be more than `tol` beyond a facet's
//! hyperplane to count as outside, `tol` = [`REL_TOL`] × the largest point
//! norm. Values are therefore exact to about `tol`.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

/// The dimension.
pub const D: usize = 6;
/// A point.
pub type Point = [f64; D];
/// Relative tolerance for "beyond a facet" (times the largest point norm).
pub const REL_TOL: f64 = 1e-12;

/// One facet of a finished hull: a ∙ x ≤ offset inside, |a| = 1.
#[derive(Clone, Debug)]
pub struct Facet {
    /// Vertex indices into the input points.
    pub vertices: [u32; D],
    /// Outward unit normal.
    pub normal: Point,
    /// Support value h(normal); the origin's signed distance inside the facet.
    pub offset: f64,
}

/// Why there is no six-dimensional hull.
#[derive(Clone, Debug, PartialEq)]
pub enum Degenerate {
    /// No points.
    Empty,
    /// The points span an affine subspace of this dimension (< 6).
    Flat(usize),
    /// Round-off broke the hull: two neighbouring facets fold inwards by more
    /// than the check tolerance (retry with merged points).
    NotConvex(f64),
    /// Round-off left a new facet's ridge without a neighbour (a horizon that
    /// is not a closed manifold); retry with merged points, as for NotConvex.
    Unlinked,
    /// More points than facet links can index (u32).
    TooMany(usize),
}

/// "No neighbour yet" in `Cell::nb`; never indexed: a facet still holding it
/// after its ridges are linked is [`Degenerate::Unlinked`].
const NONE: u32 = u32::MAX;

/// The nearest facet found by [`nearest_facet`].
#[derive(Clone, Debug)]
pub struct Nearest {
    /// The facet (of the true hull, to the tolerance).
    pub facet: Facet,
    /// True when the origin is strictly inside the hull.
    pub origin_inside: bool,
    /// Points added to the polytope (including the initial simplex).
    pub points_used: usize,
    /// Facets created.
    pub facets_created: usize,
}

/// A full hull.
#[derive(Clone, Debug)]
pub struct Hull {
    /// The facets.
    pub facets: Vec<Facet>,
    /// Indices of the points that are vertices, ascending.
    pub vertices: Vec<usize>,
    /// 6-volume.
    pub volume: f64,
    /// min over facets of the offset: the distance from the origin to the
    /// nearest facet plane when the origin is inside, negative otherwise.
    pub q_signed: f64,
}

#[derive(Clone, Debug)]
struct Cell {
    v: [u32; D],
    n: Point,
    off: f64,
    /// nb[k]: the facet across the ridge opposite v[k].
    nb: [u32; D],
    alive: bool,
    outside: Vec<u32>,
}

struct Builder<'a> {
    pts: &'a [Point],
    cells: Vec<Cell>,
    tol: f64,
    center: Point,
    // BFS scratch.
    seen: Vec<u32>,
    visible: Vec<bool>,
    stamp: u32,
    used: Vec<bool>,
    ridges: HashMap<[u32; D - 1], (u32, usize)>,
}

fn dot(a: &Point, b: &Point) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sub(a: &Point, b: &Point) -> Point {
    std::array::from_fn(|k| a[k] - b[k])
}

/// Unit normal of the hyperplane through six points (Householder QR of the
/// five edge vectors; the last column of Q).
fn plane_normal(p: [&Point; D]) -> Point {
    let mut a = [[0.0f64; D]; D - 1]; // columns
    for c in 0..D - 1 {
        a[c] = sub(p[c + 1], p[0]);
    }
    let mut vs = [[0.0f64; D]; D - 1];
    let mut betas = [0.0f64; D - 1];
    for c in 0..D - 1 {
        let norm: f64 = (c..D).map(|r| a[c][r] * a[c][r]).sum::<f64>().sqrt();
        let mut v = [0.0; D];
        if norm == 0.0 {
            vs[c] = v;
            betas[c] = 0.0;
            continue;
        }
        let alpha = if a[c][c] > 0.0 { -norm } else { norm };
        v[c..D].copy_from_slice(&a[c][c..D]);
        v[c] -= alpha;
        let vv: f64 = (c..D).map(|r| v[r] * v[r]).sum();
        let beta = if vv > 0.0 { 2.0 / vv } else { 0.0 };
        // Apply to the remaining columns.
        for cc in c..D - 1 {
            let s: f64 = (c..D).map(|r| v[r] * a[cc][r]).sum::<f64>() * beta;
            for r in c..D {
                a[cc][r] -= s * v[r];
            }
        }
        vs[c] = v;
        betas[c] = beta;
    }
    // q = H_0 H_1 … H_4 e_5.
    let mut q = [0.0; D];
    q[D - 1] = 1.0;
    for c in (0..D - 1).rev() {
        let s: f64 = (c..D).map(|r| vs[c][r] * q[r]).sum::<f64>() * betas[c];
        for r in c..D {
            q[r] -= s * vs[c][r];
        }
    }
    let n = dot(&q, &q).sqrt();
    q.map(|x| x / n)
}

/// |det| of the 6×6 matrix with these rows (partial pivoting).
fn abs_det(mut m: [[f64; D]; D]) -> f64 {
    let mut det = 1.0;
    for c in 0..D {
        let piv = (c..D)
            .max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
            .unwrap();
        if m[piv][c] == 0.0 {
            return 0.0;
        }
        m.swap(c, piv);
        det *= m[c][c];
        for r in c + 1..D {
            let f = m[r][c] / m[c][c];
            for k in c..D {
                m[r][k] -= f * m[c][k];
            }
        }
    }
    det.abs()
}

#[derive(PartialEq)]
struct ByOffset(f64, u32);
impl Eq for ByOffset {}
impl PartialOrd for ByOffset {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for ByOffset {
    // Reversed: BinaryHeap pops the smallest offset first.
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

impl<'a> Builder<'a> {
    /// The initial simplex: greedily the points farthest from the affine hull
    /// of those chosen.
    fn new(pts: &'a [Point]) -> Result<Self, Degenerate> {
        if pts.is_empty() {
            return Err(Degenerate::Empty);
        }
        if pts.len() >= NONE as usize {
            return Err(Degenerate::TooMany(pts.len()));
        }
        let scale = pts
            .iter()
            .map(|p| dot(p, p).sqrt())
            .fold(0.0f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let tol = REL_TOL * scale;
        // Affine-rank threshold: looser than tol, so a simplex is never a sliver.
        let flat = 1e-9 * scale;
        let first = (0..pts.len())
            .max_by(|&a, &b| pts[a][0].total_cmp(&pts[b][0]).then(b.cmp(&a)))
            .unwrap();
        let mut chosen = vec![first];
        let mut basis: Vec<Point> = Vec::new();
        for k in 0..D {
            let mut best = (0.0, usize::MAX);
            for (i, p) in pts.iter().enumerate() {
                let mut r = sub(p, &pts[first]);
                for b in &basis {
                    let s = dot(&r, b);
                    for t in 0..D {
                        r[t] -= s * b[t];
                    }
                }
                let d = dot(&r, &r).sqrt();
                if d > best.0 {
                    best = (d, i);
                }
            }
            if best.0 <= flat {
                return Err(Degenerate::Flat(k));
            }
            let mut r = sub(&pts[best.1], &pts[first]);
            for _ in 0..2 {
                for b in &basis {
                    let s = dot(&r, b);
                    for t in 0..D {
                        r[t] -= s * b[t];
                    }
                }
            }
            let n = dot(&r, &r).sqrt();
            basis.push(r.map(|x| x / n));
            chosen.push(best.1);
        }
        let mut center = [0.0; D];
        for &i in &chosen {
            for t in 0..D {
                center[t] += pts[i][t] / (D + 1) as f64;
            }
        }
        let mut b = Builder {
            pts,
            cells: Vec::new(),
            tol,
            center,
            seen: Vec::new(),
            visible: Vec::new(),
            stamp: 0,
            used: vec![false; pts.len()],
            ridges: HashMap::new(),
        };
        for &i in &chosen {
            b.used[i] = true;
        }
        // Facet k omits chosen[k]; its neighbour opposite vertex chosen[j] is facet j.
        for k in 0..=D {
            let others: Vec<usize> = (0..=D).filter(|&j| j != k).collect();
            let v: [u32; D] = std::array::from_fn(|t| chosen[others[t]] as u32);
            let nb: [u32; D] = std::array::from_fn(|t| others[t] as u32);
            b.push_cell(v, nb);
        }
        Ok(b)
    }

    /// The oriented plane through six points (outward: away from the centre).
    fn plane(&self, v: &[u32; D]) -> (Point, f64) {
        let p: [&Point; D] = std::array::from_fn(|t| &self.pts[v[t] as usize]);
        let mut n = plane_normal(p);
        let mut off = p.iter().map(|x| dot(&n, x)).sum::<f64>() / D as f64;
        if dot(&n, &self.center) > off {
            n = n.map(|x| -x);
            off = -off;
        }
        (n, off)
    }

    fn push_cell(&mut self, v: [u32; D], nb: [u32; D]) -> u32 {
        let (n, off) = self.plane(&v);
        self.push_cell_with(v, nb, n, off)
    }

    fn push_cell_with(&mut self, v: [u32; D], nb: [u32; D], n: Point, off: f64) -> u32 {
        self.cells.push(Cell {
            v,
            n,
            off,
            nb,
            alive: true,
            outside: Vec::new(),
        });
        self.seen.push(0);
        self.visible.push(false);
        (self.cells.len() - 1) as u32
    }

    fn distance(&self, f: u32, p: usize) -> f64 {
        let c = &self.cells[f as usize];
        dot(&c.n, &self.pts[p]) - c.off
    }

    /// Add point `p`, which is beyond facet `from`. Returns the new facets
    /// and the points of the removed facets' outside sets.
    fn add(&mut self, p: usize, from: u32) -> Result<(Vec<u32>, Vec<u32>), Degenerate> {
        self.stamp += 1;
        let stamp = self.stamp;
        let mut stack = vec![from];
        let mut vis = vec![from];
        self.seen[from as usize] = stamp;
        self.visible[from as usize] = true;
        while let Some(f) = stack.pop() {
            for k in 0..D {
                let g = self.cells[f as usize].nb[k];
                if self.seen[g as usize] == stamp {
                    continue;
                }
                self.seen[g as usize] = stamp;
                let is_vis = self.distance(g, p) > self.tol;
                self.visible[g as usize] = is_vis;
                if is_vis {
                    stack.push(g);
                    vis.push(g);
                }
            }
        }
        // Repair: a non-visible neighbour whose far vertex would lie beyond
        // the new facet on the shared ridge is (to round-off) visible too;
        // without this, near-coplanar points fold the hull.
        let horizon = loop {
            let mut horizon: Vec<(u32, usize, u32, Point, f64)> = Vec::new();
            let mut grew = false;
            for i in 0..vis.len() {
                let f = vis[i];
                for k in 0..D {
                    let g = self.cells[f as usize].nb[k];
                    if self.seen[g as usize] != stamp {
                        self.seen[g as usize] = stamp;
                        let is_vis = self.distance(g, p) > self.tol;
                        self.visible[g as usize] = is_vis;
                        if is_vis {
                            vis.push(g);
                            grew = true;
                            continue;
                        }
                    }
                    if self.visible[g as usize] {
                        continue;
                    }
                    let mut v = self.cells[f as usize].v;
                    v[k] = p as u32;
                    let (n, off) = self.plane(&v);
                    let fv = &self.cells[f as usize].v;
                    let far = self.cells[g as usize]
                        .v
                        .iter()
                        .find(|x| !fv.contains(x))
                        .copied();
                    if let Some(x) = far {
                        let d = dot(&n, &self.pts[x as usize]) - off;
                        if d > self.tol {
                            self.visible[g as usize] = true;
                            self.seen[g as usize] = stamp;
                            vis.push(g);
                            grew = true;
                            continue;
                        }
                    }
                    horizon.push((f, k, g, n, off));
                }
            }
            if !grew {
                break horizon;
            }
        };
        self.used[p] = true;
        let mut created = Vec::new();
        self.ridges.clear();
        for (f, k, g, n, off) in horizon {
            let mut v = self.cells[f as usize].v;
            v[k] = p as u32;
            let mut nb = [NONE; D];
            nb[k] = g;
            let id = self.push_cell_with(v, nb, n, off);
            // Re-point g's link from f to the new facet.
            let gc = &mut self.cells[g as usize];
            if let Some(s) = gc.nb.iter().position(|&x| x == f) {
                gc.nb[s] = id;
            }
            // Ridges of the new facet that contain p: link with other new facets.
            for s in 0..D {
                if s == k {
                    continue;
                }
                let mut key = [0u32; D - 1];
                let mut t = 0;
                for (u, &x) in v.iter().enumerate() {
                    if u != s {
                        key[t] = x;
                        t += 1;
                    }
                }
                key.sort_unstable();
                if let Some((other, os)) = self.ridges.remove(&key) {
                    self.cells[id as usize].nb[s] = other;
                    self.cells[other as usize].nb[os] = id;
                } else {
                    self.ridges.insert(key, (id, s));
                }
            }
            created.push(id);
        }
        if created
            .iter()
            .any(|&id| self.cells[id as usize].nb.contains(&NONE))
        {
            return Err(Degenerate::Unlinked);
        }
        let mut orphans = Vec::new();
        for &f in &vis {
            let c = &mut self.cells[f as usize];
            c.alive = false;
            orphans.append(&mut c.outside);
            self.visible[f as usize] = false;
        }
        Ok((created, orphans))
    }

    /// |Σ area·normal| and Σ area over the live facets (zero and the
    /// surface area for a closed hull).
    fn closure(&self) -> (f64, f64) {
        let mut sum = [0.0; D];
        let mut total = 0.0;
        for c in self.cells.iter().filter(|c| c.alive) {
            let x0 = &self.pts[c.v[0] as usize];
            // 5-volume of the facet: |det [edges; normal]| / 5!.
            let mut m = [[0.0; D]; D];
            for t in 1..D {
                m[t - 1] = sub(&self.pts[c.v[t] as usize], x0);
            }
            m[D - 1] = c.n;
            let a = abs_det(m) / 120.0;
            total += a;
            for t in 0..D {
                sum[t] += a * c.n[t];
            }
        }
        (dot(&sum, &sum).sqrt(), total)
    }

    /// Local convexity of the live facets: the largest distance of a
    /// neighbour's far vertex beyond a facet.
    fn fold(&self) -> f64 {
        let mut worst = 0.0f64;
        for c in self.cells.iter().filter(|c| c.alive) {
            for &g in &c.nb {
                let gc = &self.cells[g as usize];
                if let Some(&x) = gc.v.iter().find(|x| !c.v.contains(x)) {
                    worst = worst.max(dot(&c.n, &self.pts[x as usize]) - c.off);
                }
            }
        }
        worst
    }

    fn support(&self, n: &Point) -> (usize, f64) {
        let mut best = (0, f64::NEG_INFINITY);
        for (i, p) in self.pts.iter().enumerate() {
            let d = dot(n, p);
            if d > best.1 {
                best = (i, d);
            }
        }
        best
    }

    fn facet(&self, f: u32) -> Facet {
        let c = &self.cells[f as usize];
        Facet {
            vertices: c.v,
            normal: c.n,
            offset: c.off,
        }
    }
}

/// The facet of conv(points) nearest to the origin (expanding polytope).
///
/// When the origin is outside the hull (or on its boundary) the search stops
/// at the first true facet that has the origin on its outer side, with
/// `origin_inside = false`; use [`full_hull`] for the signed margin then.
pub fn nearest_facet(points: &[Point]) -> Result<Nearest, Degenerate> {
    let mut b = Builder::new(points)?;
    let mut heap: BinaryHeap<ByOffset> = (0..b.cells.len() as u32)
        .map(|f| ByOffset(b.cells[f as usize].off, f))
        .collect();
    let mut used = D + 1;
    while let Some(ByOffset(_, f)) = heap.pop() {
        if !b.cells[f as usize].alive {
            continue;
        }
        let n = b.cells[f as usize].n;
        let (p, h) = b.support(&n);
        if h - b.cells[f as usize].off > b.tol && !b.used[p] {
            let (created, _) = b.add(p, f)?;
            used += 1;
            for id in created {
                heap.push(ByOffset(b.cells[id as usize].off, id));
            }
            continue;
        }
        // A polytope folded by round-off could hide a nearer facet.
        let fold = b.fold();
        if fold > b.tol / REL_TOL * 1e-9 {
            return Err(Degenerate::NotConvex(fold));
        }
        let facet = b.facet(f);
        return Ok(Nearest {
            origin_inside: facet.offset > b.tol,
            facet,
            points_used: used,
            facets_created: b.cells.len(),
        });
    }
    unreachable!("a polytope always has a facet")
}

/// Every facet of conv(points), its vertices, volume and signed margin.
pub fn full_hull(points: &[Point]) -> Result<Hull, Degenerate> {
    full_hull_joggled(points, 0.0)
}

/// [`full_hull`] of the points with every coordinate multiplied by
/// (1 + joggle·u), u uniform in [−½, ½) from a fixed-seed generator (0: as
/// given). Then checks the result: every pair of neighbouring facets convex
/// to 1e-9 × the largest point norm, and the surface closed (Σ area·normal
/// = 0 to 1e-9 × Σ area); `NotConvex` otherwise. Near-degenerate sets
/// (many collinear contacts) can fold a hull built from the exact points;
/// a joggle of 1e-8 makes every decision well above round-off.
pub fn full_hull_joggled(points: &[Point], joggle: f64) -> Result<Hull, Degenerate> {
    let jogged: Vec<Point>;
    let pts = if joggle > 0.0 {
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        jogged = points
            .iter()
            .map(|p| p.map(|x| x * (1.0 + joggle * uniform())))
            .collect();
        &jogged[..]
    } else {
        points
    };
    let hull = build_full(pts)?;
    Ok(hull)
}

fn build_full(points: &[Point]) -> Result<Hull, Degenerate> {
    let mut b = Builder::new(points)?;
    let initial: Vec<u32> = (0..b.cells.len() as u32).collect();
    let all: Vec<u32> = (0..points.len() as u32)
        .filter(|&i| !b.used[i as usize])
        .collect();
    let mut todo = Vec::new();
    assign(&mut b, &initial, all, &mut todo);
    while let Some(f) = todo.pop() {
        let c = &b.cells[f as usize];
        if !c.alive || c.outside.is_empty() {
            continue;
        }
        // Furthest outside point.
        let mut best = (c.outside[0], f64::NEG_INFINITY);
        for &q in &c.outside {
            let d = b.distance(f, q as usize);
            if d > best.1 {
                best = (q, d);
            }
        }
        let (created, mut orphans) = b.add(best.0 as usize, f)?;
        orphans.retain(|&q| q != best.0);
        assign(&mut b, &created, orphans, &mut todo);
    }
    let check = b.tol / REL_TOL * 1e-9;
    let worst = b.fold();
    if worst > check {
        return Err(Degenerate::NotConvex(worst));
    }
    let (closure, area) = b.closure();
    if closure > 1e-9 * area {
        return Err(Degenerate::NotConvex(closure / area));
    }
    let mut facets = Vec::new();
    let mut is_vertex = vec![false; points.len()];
    let mut volume = 0.0;
    let mut q_signed = f64::INFINITY;
    for (f, c) in b.cells.iter().enumerate() {
        if !c.alive {
            continue;
        }
        let x0 = &points[c.v[0] as usize];
        let mut m = [[0.0; D]; D];
        for t in 1..D {
            m[t - 1] = sub(&points[c.v[t] as usize], x0);
        }
        m[D - 1] = sub(&b.center, x0);
        volume += abs_det(m) / 720.0;
        q_signed = q_signed.min(c.off);
        for &v in &c.v {
            is_vertex[v as usize] = true;
        }
        facets.push(b.facet(f as u32));
    }
    let vertices = (0..points.len()).filter(|&i| is_vertex[i]).collect();
    Ok(Hull {
        facets,
        vertices,
        volume,
        q_signed,
    })
}

/// Give each point to the first of `facets` it is beyond; facets that get
/// points go on the to-do stack.
fn assign(b: &mut Builder, facets: &[u32], pts: Vec<u32>, todo: &mut Vec<u32>) {
    for q in pts {
        for &f in facets {
            if b.distance(f, q as usize) > b.tol {
                let c = &mut b.cells[f as usize];
                if c.outside.is_empty() {
                    todo.push(f);
                }
                c.outside.push(q);
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cross-polytope ±e_k: 64 facets at distance 1/√6, volume 2⁶/6!.
    fn cross() -> Vec<Point> {
        let mut v = Vec::new();
        for k in 0..D {
            for s in [1.0, -1.0] {
                let mut p = [0.0; D];
                p[k] = s;
                v.push(p);
            }
        }
        v
    }

    #[test]
    fn cross_polytope() {
        let h = full_hull(&cross()).unwrap();
        assert_eq!(h.facets.len(), 64);
        assert_eq!(h.vertices.len(), 12);
        assert!((h.volume - 64.0 / 720.0).abs() < 1e-14);
        assert!((h.q_signed - 1.0 / 6f64.sqrt()).abs() < 1e-14);
        let n = nearest_facet(&cross()).unwrap();
        assert!(n.origin_inside);
        assert!((n.facet.offset - 1.0 / 6f64.sqrt()).abs() < 1e-14);
    }

    #[test]
    fn hypercube_with_interior_points() {
        // [−1, 1]⁶ plus points inside: volume 64, 12 facet planes at 1.
        let mut pts = Vec::new();
        for m in 0..64u32 {
            pts.push(std::array::from_fn(|k| {
                if m >> k & 1 == 1 { 1.0 } else { -1.0 }
            }));
        }
        for i in 0..50 {
            let t = i as f64 / 50.0;
            pts.push(std::array::from_fn(|k| (t * (k + 1) as f64).sin() * 0.9));
        }
        let h = full_hull(&pts).unwrap();
        assert_eq!(h.vertices.len(), 64);
        assert!((h.volume - 64.0).abs() < 1e-10, "{}", h.volume);
        assert!((h.q_signed - 1.0).abs() < 1e-12);
        let n = nearest_facet(&pts).unwrap();
        assert!((n.facet.offset - 1.0).abs() < 1e-12);
    }

    #[test]
    fn origin_outside() {
        let pts: Vec<Point> = cross()
            .into_iter()
            .map(|mut p| {
                p[0] += 2.0;
                p
            })
            .collect();
        let n = nearest_facet(&pts).unwrap();
        assert!(!n.origin_inside);
        let h = full_hull(&pts).unwrap();
        // The facet planes (±1,…,±1)·x/√6 ≤ (1 ± 2)/√6: the worst is −1/√6.
        assert!(
            (h.q_signed + 1.0 / 6f64.sqrt()).abs() < 1e-12,
            "{}",
            h.q_signed
        );
    }

    #[test]
    fn flat_sets_are_reported() {
        let pts: Vec<Point> = (0..10)
            .map(|i| [i as f64, (i * i) as f64, 0.0, 1.0, 0.0, 0.0])
            .collect();
        assert_eq!(full_hull(&pts).unwrap_err(), Degenerate::Flat(2));
        assert_eq!(nearest_facet(&[]).unwrap_err(), Degenerate::Empty);
    }

    /// Densely sampled friction cones (points on ellipses in
    /// 6-D, nearly coplanar in every facet) once left a ridge unlinked and
    /// the builder indexed with u32::MAX. Now a broken link is an error the
    /// caller retries, never an index.
    #[test]
    fn dense_cone_edges_never_index_an_unlinked_ridge() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for edges in [64, 100] {
            let mut pts = Vec::new();
            for _ in 0..4 {
                let a: [[f64; 3]; D] = std::array::from_fn(|_| [rnd(), rnd(), rnd()]);
                for e in 0..edges {
                    let t = std::f64::consts::TAU * e as f64 / edges as f64;
                    let f = [0.5 * t.cos(), 0.5 * t.sin(), 1.0];
                    pts.push(std::array::from_fn(|r| {
                        a[r][0] * f[0] + a[r][1] * f[1] + a[r][2] * f[2]
                    }));
                }
            }
            for r in [
                full_hull(&pts).map(|h| h.q_signed),
                nearest_facet(&pts).map(|n| n.facet.offset),
            ] {
                match r {
                    Ok(q) => assert!(q.is_finite()),
                    Err(e) => assert!(
                        matches!(e, Degenerate::NotConvex(_) | Degenerate::Unlinked),
                        "{e:?}"
                    ),
                }
            }
        }
    }
}
