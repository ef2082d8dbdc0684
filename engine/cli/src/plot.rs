//! Small SVG plots for run directories: the convergence plot of the
//! article's Fig. 7 and a bar chart of the best design's per-grasp values.

use std::fmt::Write;

const W: f64 = 760.0;
const H: f64 = 260.0;
const L: f64 = 70.0;
const R: f64 = 20.0;
const T: f64 = 30.0;
const B: f64 = 40.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-300 {
        return (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0));
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn axes(svg: &mut String, y0: f64, title: &str, xlabel: &str, (lo, hi): (f64, f64), n: usize) {
    let _ = write!(
        svg,
        r##"<text x="{L}" y="{}" font-size="14">{}</text><rect x="{L}" y="{y0}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        y0 - 8.0,
        esc(title),
        W - L - R,
        H - T - B
    );
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let y = y0 + (H - T - B) * (1.0 - k as f64 / 4.0);
        let _ = write!(
            svg,
            r##"<text x="{}" y="{}" font-size="11" text-anchor="end">{:.4}</text><line x1="{L}" x2="{}" y1="{y}" y2="{y}" stroke="#ddd"/>"##,
            L - 4.0,
            y + 4.0,
            v,
            W - R
        );
    }
    // n > 0: the horizontal axis counts evaluations 1 … n.
    let label = if n > 0 {
        format!("{} (1 … {n})", esc(xlabel))
    } else {
        esc(xlabel)
    };
    let _ = write!(
        svg,
        r##"<text x="{}" y="{}" font-size="11" text-anchor="middle">{label}</text>"##,
        0.5 * (L + W - R),
        y0 + H - T - B + 28.0,
    );
}

/// Current (dots) and best-so-far (line) objective over evaluations, and the
/// design variables of the best design over evaluations (each scaled to its
/// bounds), stacked: the two top panels of the article's Fig. 7.
pub fn convergence(
    values: &[Option<f64>],
    best_x: &[Vec<f64>],
    names: &[String],
    bounds: &[(f64, f64)],
) -> String {
    let n = values.len().max(1);
    let mut svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"##,
        2.0 * H
    );
    let x_of = |i: usize| L + (W - L - R) * (i as f64 + 0.5) / n as f64;
    let r = range(values.iter().flatten().copied());
    axes(
        &mut svg,
        T,
        "objective: current (dots) and best so far (line)",
        "evaluation",
        r,
        n,
    );
    let y_of = |v: f64| T + (H - T - B) * (1.0 - (v - r.0) / (r.1 - r.0));
    for (i, v) in values.iter().enumerate() {
        if let Some(v) = v {
            let _ = write!(
                svg,
                r##"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="#999"/>"##,
                x_of(i),
                y_of(*v)
            );
        }
    }
    let mut best = f64::INFINITY;
    let mut pts = String::new();
    for (i, v) in values.iter().enumerate() {
        if let Some(v) = v {
            best = best.min(*v);
        }
        if best.is_finite() {
            let _ = write!(pts, "{:.1},{:.1} ", x_of(i), y_of(best));
        }
    }
    let _ = write!(
        svg,
        r##"<polyline points="{pts}" fill="none" stroke="#c0392b" stroke-width="2"/>"##
    );
    // Design variables of the best design, scaled to [0, 1].
    let y0 = H + T;
    axes(
        &mut svg,
        y0,
        "best design's variables (each scaled to its bounds)",
        "evaluation",
        (0.0, 1.0),
        n,
    );
    let palette = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
        "#bcbd22", "#17becf",
    ];
    for (k, name) in names.iter().enumerate() {
        let (lo, hi) = bounds[k];
        let mut pts = String::new();
        for (i, x) in best_x.iter().enumerate() {
            if let Some(&v) = x.get(k) {
                let s = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                let _ = write!(pts, "{:.1},{:.1} ", x_of(i), y0 + (H - T - B) * (1.0 - s));
            }
        }
        let c = palette[k % palette.len()];
        let _ = write!(
            svg,
            r##"<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="1.2"><title>{}</title></polyline>"##,
            esc(name)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// A bar chart of named values.
pub fn bars(title: &str, items: &[(String, f64)]) -> String {
    let n = items.len().max(1);
    let mut svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"##
    );
    let hi = items.iter().map(|x| x.1).fold(0.0f64, f64::max);
    let lo = items.iter().map(|x| x.1).fold(0.0f64, f64::min);
    let r = range([lo, hi].into_iter());
    let r = (r.0.min(0.0), r.1);
    axes(&mut svg, T, title, "", r, 0);
    let y_of = |v: f64| T + (H - T - B) * (1.0 - (v - r.0) / (r.1 - r.0));
    let bw = (W - L - R) / n as f64;
    for (i, (name, v)) in items.iter().enumerate() {
        let x = L + bw * i as f64 + 0.15 * bw;
        let (y1, y2) = (y_of(v.max(0.0)), y_of(v.min(0.0)));
        let _ = write!(
            svg,
            r##"<rect x="{x:.1}" y="{y1:.1}" width="{:.1}" height="{:.1}" fill="#2c7fb8"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">{:.4}</text>"##,
            0.7 * bw,
            (y2 - y1).max(0.5),
            x + 0.35 * bw,
            H - B + 14.0,
            esc(name),
            x + 0.35 * bw,
            y1 - 3.0,
            v
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// All evaluated points (grey) and the Pareto front (red) of two objectives.
pub fn pareto(names: (&str, &str), all: &[(f64, f64)], front: &[(f64, f64)]) -> String {
    let mut svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"##,
        H + 40.0
    );
    let rx = range(all.iter().map(|p| p.0));
    let ry = range(all.iter().map(|p| p.1));
    axes(
        &mut svg,
        T,
        &format!("Pareto front: {} vs {}", names.0, names.1),
        names.0,
        ry,
        all.len(),
    );
    let x_of = |v: f64| L + (W - L - R) * (v - rx.0) / (rx.1 - rx.0);
    let y_of = |v: f64| T + (H - T - B) * (1.0 - (v - ry.0) / (ry.1 - ry.0));
    let _ = write!(
        svg,
        r##"<text x="{L}" y="{}" font-size="11">{}: {:.4} … {:.4} (left to right); {} on the vertical axis</text>"##,
        H + 20.0,
        esc(names.0),
        rx.0,
        rx.1,
        esc(names.1)
    );
    for p in all {
        let _ = write!(
            svg,
            r##"<circle cx="{:.1}" cy="{:.1}" r="2" fill="#bbb"/>"##,
            x_of(p.0),
            y_of(p.1)
        );
    }
    let mut f = front.to_vec();
    f.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pts: String = f
        .iter()
        .map(|p| format!("{:.1},{:.1} ", x_of(p.0), y_of(p.1)))
        .collect();
    let _ = write!(
        svg,
        r##"<polyline points="{pts}" fill="none" stroke="#c0392b" stroke-width="1.5"/>"##
    );
    for p in &f {
        let _ = write!(
            svg,
            r##"<circle cx="{:.1}" cy="{:.1}" r="3" fill="#c0392b"/>"##,
            x_of(p.0),
            y_of(p.1)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Named series of (x, y) points.
pub type Series = Vec<(String, Vec<(f64, f64)>)>;

/// One panel per design variable: every series of the report against that
/// variable, the others held at the base design.
pub fn sensitivity(panels: &[(String, Series)]) -> String {
    let ph = 170.0;
    let pw = 360.0;
    let cols = 2usize;
    let rows = panels.len().div_ceil(cols);
    let mut svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"##,
        cols as f64 * (pw + 30.0) + 20.0,
        rows as f64 * (ph + 40.0) + 40.0
    );
    let palette = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    ];
    // Legend from the first panel.
    if let Some((_, series)) = panels.first() {
        for (k, (name, _)) in series.iter().enumerate() {
            let _ = write!(
                svg,
                r##"<rect x="{}" y="10" width="10" height="10" fill="{}"/><text x="{}" y="19" font-size="11">{}</text>"##,
                20.0 + 110.0 * k as f64,
                palette[k % palette.len()],
                34.0 + 110.0 * k as f64,
                esc(name)
            );
        }
    }
    for (p, (var, series)) in panels.iter().enumerate() {
        let ox = 20.0 + (p % cols) as f64 * (pw + 30.0) + 40.0;
        let oy = 40.0 + (p / cols) as f64 * (ph + 40.0);
        let rx = range(series.iter().flat_map(|s| s.1.iter().map(|q| q.0)));
        let ry = range(series.iter().flat_map(|s| s.1.iter().map(|q| q.1)));
        let (w, h) = (pw - 50.0, ph - 30.0);
        let _ = write!(
            svg,
            r##"<rect x="{ox}" y="{oy}" width="{w}" height="{h}" fill="none" stroke="#444"/><text x="{}" y="{}" font-size="11" text-anchor="middle">{} ({:.4} … {:.4})</text><text x="{}" y="{}" font-size="10" text-anchor="end">{:.3}</text><text x="{}" y="{}" font-size="10" text-anchor="end">{:.3}</text>"##,
            ox + w / 2.0,
            oy + h + 14.0,
            esc(var),
            rx.0,
            rx.1,
            ox - 3.0,
            oy + 8.0,
            ry.1,
            ox - 3.0,
            oy + h,
            ry.0
        );
        for (k, (_, pts)) in series.iter().enumerate() {
            let s: String = pts
                .iter()
                .map(|q| {
                    format!(
                        "{:.1},{:.1} ",
                        ox + w * (q.0 - rx.0) / (rx.1 - rx.0),
                        oy + h * (1.0 - (q.1 - ry.0) / (ry.1 - ry.0))
                    )
                })
                .collect();
            let _ = write!(
                svg,
                r##"<polyline points="{s}" fill="none" stroke="{}" stroke-width="1.5"/>"##,
                palette[k % palette.len()]
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}
