//! SVG drawing of one grasp in three orthogonal views (looking along −z, +x
//! and −y): links as capsules of their phalanx radius, joints, the object
//! (filled silhouette plus wireframe), contacts (red) and inward normals (blue).

use handopt_model::Scene;
use handopt_model::object::Object;
use nalgebra::Vector3;
use std::fmt::Write;

type P2 = (f64, f64);

struct View {
    title: &'static str,
    /// (horizontal axis, vertical axis), each an index 0..3 with a sign.
    h: (usize, f64),
    v: (usize, f64),
}

const VIEWS: [View; 3] = [
    View {
        title: "front (x right, y up)",
        h: (0, 1.0),
        v: (1, 1.0),
    },
    View {
        title: "side (z right, y up)",
        h: (2, 1.0),
        v: (1, 1.0),
    },
    View {
        title: "top (x right, z up)",
        h: (0, 1.0),
        v: (2, 1.0),
    },
];

fn project(view: &View, p: &Vector3<f64>) -> P2 {
    (view.h.1 * p[view.h.0], view.v.1 * p[view.v.0])
}

fn object_wire(o: &Object) -> Vec<Vec<Vector3<f64>>> {
    let circle = |c: Vector3<f64>, a: Vector3<f64>, r: f64| -> Vec<Vector3<f64>> {
        let (t1, t2) = handopt_core::tangent_basis(&a);
        (0..=48)
            .map(|k| {
                let th = k as f64 / 48.0 * std::f64::consts::TAU;
                c + (t1 * th.cos() + t2 * th.sin()) * r
            })
            .collect()
    };
    match o {
        Object::Auto { center } => {
            let d = 0.004;
            vec![
                vec![center - Vector3::x() * d, center + Vector3::x() * d],
                vec![center - Vector3::y() * d, center + Vector3::y() * d],
                vec![center - Vector3::z() * d, center + Vector3::z() * d],
            ]
        }
        Object::Sphere { center, radius } => {
            vec![
                circle(*center, Vector3::x(), *radius),
                circle(*center, Vector3::y(), *radius),
                circle(*center, Vector3::z(), *radius),
            ]
        }
        Object::Cylinder {
            center,
            axis,
            radius,
            length,
        } => {
            let h = axis * (0.5 * length);
            let mut w = vec![
                circle(center + h, *axis, *radius),
                circle(center - h, *axis, *radius),
                circle(*center, *axis, *radius),
            ];
            let (t1, t2) = handopt_core::tangent_basis(axis);
            for t in [t1, -t1, t2, -t2] {
                w.push(vec![center - h + t * *radius, center + h + t * *radius]);
            }
            w
        }
        Object::Box { center, half, axes } => {
            let corner = |s: [f64; 3]| {
                center + axes * Vector3::new(s[0] * half[0], s[1] * half[1], s[2] * half[2])
            };
            let mut w = Vec::new();
            for a in 0..3 {
                for s1 in [-1.0, 1.0] {
                    for s2 in [-1.0, 1.0] {
                        let mut lo = [0.0; 3];
                        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                        lo[b] = s1;
                        lo[c] = s2;
                        let mut hi = lo;
                        lo[a] = -1.0;
                        hi[a] = 1.0;
                        w.push(vec![corner(lo), corner(hi)]);
                    }
                }
            }
            w
        }
    }
}

fn hull(mut pts: Vec<P2>) -> Vec<P2> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: P2, a: P2, b: P2| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut lower: Vec<P2> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<P2> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Draw a scene as an SVG document.
// Long (≈160 lines) for a reason: the three views share one projection and
// one scale, and the drawing is a straight sequence (palm, object, links,
// contacts, normals, legend) per view; split it when a fourth view or a
// second picture kind needs its pieces.
pub fn svg(scene: &Scene, title: &str) -> String {
    let wire = object_wire(&scene.object);
    let mut all: Vec<Vector3<f64>> = scene.chains.iter().flatten().copied().collect();
    all.extend(wire.iter().flatten().copied());
    all.extend(scene.palm.iter().copied());
    let size = {
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in &all {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (hi - lo).max().max(1e-3)
    };
    let nlen = 0.18 * size;
    for c in &scene.contacts {
        all.push(c.point);
        all.push(c.point + c.normal * nlen);
    }
    let panel = 360.0;
    let margin = 24.0;
    let mut s = String::new();
    let width = 3.0 * panel;
    let height = panel + 40.0;
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="8" y="20" font-size="15">{}</text>"#,
        escape(title)
    );
    let _ = writeln!(
        s,
        r##"<text x="{}" y="20" font-size="11" text-anchor="end" fill="#555">grey: links (phalanx radius) · red: contacts · blue: inward normals · scale bar 10 mm</text>"##,
        width - 8.0
    );
    for (vi, view) in VIEWS.iter().enumerate() {
        let pts: Vec<P2> = all.iter().map(|p| project(view, p)).collect();
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in &pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let span = (x1 - x0).max(y1 - y0).max(1e-6);
        let scale = (panel - 2.0 * margin) / span;
        let ox = vi as f64 * panel + margin + 0.5 * ((panel - 2.0 * margin) - (x1 - x0) * scale);
        let oy = 40.0 + margin + 0.5 * ((panel - 2.0 * margin) - (y1 - y0) * scale);
        let tr = |p: &Vector3<f64>| -> P2 {
            let (x, y) = project(view, p);
            (ox + (x - x0) * scale, oy + (y1 - y) * scale)
        };
        let _ = writeln!(
            s,
            r##"<g><rect x="{}" y="40" width="{panel}" height="{panel}" fill="none" stroke="#ddd"/>"##,
            vi as f64 * panel
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="56" font-size="12">{}</text>"#,
            vi as f64 * panel + 8.0,
            view.title
        );
        // Scale bar: 10 mm.
        let bx = vi as f64 * panel + 12.0;
        let _ = writeln!(
            s,
            r#"<line x1="{bx}" y1="{y}" x2="{}" y2="{y}" stroke="black" stroke-width="2"/>"#,
            bx + 0.01 * scale,
            y = 40.0 + panel - 10.0
        );
        if scene.palm.len() >= 3 {
            let poly: Vec<String> = scene
                .palm
                .iter()
                .map(|p| {
                    let (x, y) = tr(p);
                    format!("{x:.2},{y:.2}")
                })
                .collect();
            let _ = writeln!(
                s,
                r##"<polygon points="{}" fill="#f3e3d3" stroke="#b98" stroke-width="1"/>"##,
                poly.join(" ")
            );
        }
        let sil: Vec<P2> = wire.iter().flatten().map(tr).collect();
        if !matches!(scene.object, Object::Auto { .. }) {
            let h = hull(sil);
            let poly: Vec<String> = h.iter().map(|(x, y)| format!("{x:.2},{y:.2}")).collect();
            let _ = writeln!(
                s,
                r##"<polygon points="{}" fill="#cfe3f7" fill-opacity="0.6" stroke="none"/>"##,
                poly.join(" ")
            );
        }
        for line in &wire {
            let pl: Vec<String> = line
                .iter()
                .map(|p| {
                    let (x, y) = tr(p);
                    format!("{x:.2},{y:.2}")
                })
                .collect();
            let _ = writeln!(
                s,
                r##"<polyline points="{}" fill="none" stroke="#6a9bd1" stroke-width="0.8"/>"##,
                pl.join(" ")
            );
        }
        for (chain, radii) in scene.chains.iter().zip(&scene.radii) {
            for (k, w) in chain.windows(2).enumerate() {
                let (a, b) = (tr(&w[0]), tr(&w[1]));
                let r = radii.get(k).copied().unwrap_or(0.0);
                let sw = (2.0 * r * scale).max(2.0);
                let _ = writeln!(
                    s,
                    r##"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="#888" stroke-opacity="0.55" stroke-width="{sw:.2}" stroke-linecap="round"/>"##,
                    a.0, a.1, b.0, b.1
                );
            }
            for p in chain {
                let (x, y) = tr(p);
                let _ = writeln!(
                    s,
                    r##"<circle cx="{x:.2}" cy="{y:.2}" r="2" fill="#333"/>"##
                );
            }
        }
        for c in &scene.contacts {
            let (x, y) = tr(&c.point);
            let (nx, ny) = tr(&(c.point + c.normal * nlen));
            let _ = writeln!(
                s,
                r##"<line x1="{x:.2}" y1="{y:.2}" x2="{nx:.2}" y2="{ny:.2}" stroke="#1f5fbf" stroke-width="1.5"/>"##
            );
            let _ = writeln!(
                s,
                r##"<circle cx="{x:.2}" cy="{y:.2}" r="3.5" fill="#d62728"/>"##
            );
        }
        let _ = writeln!(s, "</g>");
    }
    let _ = writeln!(s, "</svg>");
    s
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
