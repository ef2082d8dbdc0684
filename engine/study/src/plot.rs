//! The plots of a run directory, drawn with `plotters` (SVG backend): the
//! convergence plot of the article's Fig. 7, the best design's report as
//! bars, the Pareto front and the sensitivity panels. Every axis has a title;
//! every line is named in a legend or by its panel.

use plotters::coord::Shift;
use plotters::prelude::*;

/// (median, min, max) per evaluation.
pub type Band = Vec<(f64, f64, f64)>;

/// Named series of (x, y) points.
pub type Series = Vec<(String, Vec<(f64, f64)>)>;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Distinct colours for series (the Tableau 10 palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A padded range of finite values (a unit range around a constant).
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1e-300) {
        let d = 0.5 * lo.abs().max(1e-3);
        return (lo - d, hi + d);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Render into an SVG string; a drawing error (never expected with the SVG
/// backend) gives a small SVG saying so instead of a half file.
fn render(w: u32, h: u32, draw: impl FnOnce(&Area) -> Result<(), String>) -> String {
    let mut svg = String::new();
    let res = {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| e.to_string())
            .and_then(|_| draw(&root))
            .and_then(|_| root.present().map_err(|e| e.to_string()))
    };
    match res {
        Ok(()) => svg,
        Err(e) => format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}"><text x="10" y="20">plot failed: {}</text></svg>"#,
            e.replace('<', "&lt;")
        ),
    }
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Current (dots) and best-so-far (line) objective over evaluations, then one
/// small panel per design variable with the best design's value over
/// evaluations on the variable's own bounds: the article's Fig. 7.
pub fn convergence(
    objective: &str,
    values: &[Option<f64>],
    best_x: &[Vec<f64>],
    names: &[String],
    bounds: &[(f64, f64)],
) -> String {
    let cols = 4usize;
    let rows = names.len().div_ceil(cols);
    let (w, top, cell) = (1000u32, 320u32, 150u32);
    render(w, top + cell * rows as u32 + 10, |root| {
        let (upper, lower) = root.split_vertically(top);
        objective_panel(&upper, objective, values)?;
        let cells = lower.split_evenly((rows.max(1), cols));
        for (i, name) in names.iter().enumerate() {
            let series: Vec<(f64, f64)> = best_x
                .iter()
                .enumerate()
                .map(|(k, x)| ((k + 1) as f64, x[i]))
                .collect();
            variable_panel(&cells[i], name, bounds[i], &series, colour(i))?;
        }
        Ok(())
    })
}

fn objective_panel(area: &Area, objective: &str, values: &[Option<f64>]) -> Result<(), String> {
    let n = values.len().max(2) as f64;
    let best: Vec<(f64, f64)> = values
        .iter()
        .enumerate()
        .scan(f64::INFINITY, |b, (k, v)| {
            if let Some(v) = v {
                *b = b.min(*v);
            }
            Some(((k + 1) as f64, *b))
        })
        .filter(|p| p.1.is_finite())
        .collect();
    let (lo, hi) = range(values.iter().flatten().copied());
    let mut c = ChartBuilder::on(area)
        .caption(
            format!("{objective} over the run: every evaluation and the best so far"),
            ("sans-serif", 18),
        )
        .margin(10)
        .margin_right(24)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(1.0..n, lo..hi)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("evaluation")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_desc(objective)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let grey = RGBColor(150, 150, 150);
    c.draw_series(
        values
            .iter()
            .enumerate()
            .filter_map(|(k, v)| v.map(|v| Circle::new(((k + 1) as f64, v), 2, grey.filled()))),
    )
    .map_err(err)?
    .label("evaluation")
    .legend(move |(x, y)| Circle::new((x + 10, y), 3, grey.filled()));
    c.draw_series(LineSeries::new(best, colour(0).stroke_width(3)))
        .map_err(err)?
        .label("best so far")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour(0).stroke_width(3)));
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)
}

fn variable_panel(
    area: &Area,
    name: &str,
    (lo, hi): (f64, f64),
    series: &[(f64, f64)],
    col: RGBColor,
) -> Result<(), String> {
    let n = series.len().max(2) as f64;
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        range([lo, hi].into_iter())
    };
    let pad = 0.05 * (hi - lo);
    let mut c = ChartBuilder::on(area)
        .caption(format!("best {name}"), ("sans-serif", 13))
        .margin(6)
        .margin_right(16)
        .x_label_area_size(28)
        .y_label_area_size(50)
        .build_cartesian_2d(1.0..n, (lo - pad)..(hi + pad))
        .map_err(err)?;
    c.configure_mesh()
        .x_labels(4)
        .y_labels(4)
        .x_desc("evaluation")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .label_style(("sans-serif", 10))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    c.draw_series(LineSeries::new(series.iter().copied(), col.stroke_width(2)))
        .map_err(err)?;
    Ok(())
}

/// A bar chart of named values, on an axis that starts at 0.
pub fn bars(title: &str, items: &[(String, f64)]) -> String {
    let n = items.len();
    let hi = items.iter().map(|x| x.1).fold(0.0f64, f64::max);
    let lo = items.iter().map(|x| x.1).fold(0.0f64, f64::min);
    let (lo, hi) = if hi > lo { (lo, hi * 1.08) } else { (0.0, 1.0) };
    let names: Vec<String> = items.iter().map(|x| x.0.clone()).collect();
    render(760, 320, |root| {
        let mut c = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((0..n).into_segmented(), lo..hi)
            .map_err(err)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_desc("report entry")
            .y_desc("value")
            .x_label_formatter(&|s| match s {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .draw()
            .map_err(err)?;
        c.draw_series(items.iter().enumerate().map(|(i, (_, v))| {
            let mut r = Rectangle::new(
                [
                    (SegmentValue::Exact(i), 0.0),
                    (SegmentValue::Exact(i + 1), *v),
                ],
                colour(0).filled(),
            );
            r.set_margin(0, 0, 12, 12);
            r
        }))
        .map_err(err)?;
        Ok(())
    })
}

/// Every evaluated design (grey) and the non-dominated front (red), both
/// objectives minimised.
pub fn pareto(names: (&str, &str), all: &[(f64, f64)], front: &[(f64, f64)]) -> String {
    let (x0, x1) = range(all.iter().chain(front).map(|p| p.0));
    let (y0, y1) = range(all.iter().chain(front).map(|p| p.1));
    let mut fr = front.to_vec();
    fr.sort_by(|a, b| a.0.total_cmp(&b.0));
    render(760, 460, |root| {
        let mut c = ChartBuilder::on(root)
            .caption(
                format!("Pareto front: {} against {}", names.1, names.0),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        c.configure_mesh()
            .x_desc(names.0)
            .y_desc(names.1)
            .draw()
            .map_err(err)?;
        let grey = RGBColor(170, 170, 170);
        c.draw_series(all.iter().map(|p| Circle::new(*p, 2, grey.filled())))
            .map_err(err)?
            .label("evaluated designs")
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, grey.filled()));
        let red = colour(3);
        c.draw_series(LineSeries::new(fr.iter().copied(), red.stroke_width(1)))
            .map_err(err)?;
        c.draw_series(fr.iter().map(|p| Circle::new(*p, 4, red.filled())))
            .map_err(err)?
            .label("non-dominated front")
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, red.filled()));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)
    })
}

/// A scatter plot: one colour per named group of (x, y) points.
pub fn scatter(title: &str, labels: (&str, &str), groups: &[(String, Vec<(f64, f64)>)]) -> String {
    render(760, 460, |root| scatter_panel(root, title, labels, groups))
}

/// Scatter panels on a grid (two columns), each with its own axes and one
/// colour per named group, the same group the same colour in every panel;
/// a panel without points says so.
pub fn scatter_panels(title: &str, labels: (&str, &str), panels: &[(String, Series)]) -> String {
    let cols = 2usize;
    let rows = panels.len().div_ceil(cols).max(1);
    render(1000, 40 + 300 * rows as u32, |root| {
        let body = root.titled(title, ("sans-serif", 16)).map_err(err)?;
        for (cell, (name, groups)) in body.split_evenly((rows, cols)).iter().zip(panels) {
            scatter_panel(cell, name, labels, groups)?;
        }
        Ok(())
    })
}

fn scatter_panel(
    area: &Area,
    name: &str,
    labels: (&str, &str),
    groups: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let pts = || groups.iter().flat_map(|g| g.1.iter());
    let empty = pts().next().is_none();
    let (x0, x1) = range(pts().map(|p| p.0));
    let (y0, y1) = range(pts().map(|p| p.1));
    let caption = if empty {
        format!("{name}: no points")
    } else {
        name.to_string()
    };
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(err)?;
    for (k, (label, points)) in groups.iter().enumerate() {
        let col = colour(k);
        c.draw_series(points.iter().map(|p| Circle::new(*p, 3, col.filled())))
            .map_err(err)?
            .label(label.as_str())
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, col.filled()));
    }
    if !empty {
        legend(&mut c, 10)?;
    }
    Ok(())
}

/// One panel per design variable: every series of the report against that
/// variable, as the change from the base design in percent.
pub fn sensitivity(panels: &[(String, Series)]) -> String {
    let cols = 2usize;
    let rows = panels.len().div_ceil(cols).max(1);
    render(1000, 280 * rows as u32, |root| {
        let cells = root.split_evenly((rows, cols));
        for (cell, (name, series)) in cells.iter().zip(panels) {
            sensitivity_panel(cell, name, series)?;
        }
        Ok(())
    })
}

fn sensitivity_panel(area: &Area, name: &str, series: &Series) -> Result<(), String> {
    let (x0, x1) = range(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)));
    let (y0, y1) = range(
        series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.1))
            .chain([0.0]),
    );
    let mut c = ChartBuilder::on(area)
        .caption(format!("varying {name}"), ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(name)
        .y_desc("change from base (%)")
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(err)?;
    for (k, (label, pts)) in series.iter().enumerate() {
        let col = colour(k);
        c.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))
            .map_err(err)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
    }
    if !series.is_empty() {
        legend(&mut c, 10)?;
    }
    Ok(())
}

/// The series' legend, boxed, at the chart's upper right.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    c: &mut ChartContext<'a, DB, CT>,
    size: u32,
) -> Result<(), String> {
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", size))
        .draw()
        .map_err(err)
}

/// One panel per compared objective: the best-so-far value over evaluations,
/// median over seeds (line) and min–max band (shaded). Objectives have their
/// own scales, so each has its own axes.
pub fn bands(panels: &[(String, Band)]) -> String {
    let cols = 2usize;
    let rows = panels.len().div_ceil(cols).max(1);
    render(1000, 280 * rows as u32, |root| {
        let cells = root.split_evenly((rows, cols));
        for (k, (cell, (name, band))) in cells.iter().zip(panels).enumerate() {
            band_panel(cell, name, band, colour(k))?;
        }
        Ok(())
    })
}

fn band_panel(
    area: &Area,
    name: &str,
    band: &[(f64, f64, f64)],
    col: RGBColor,
) -> Result<(), String> {
    let n = band.len().max(2) as f64;
    let (y0, y1) = range(band.iter().flat_map(|b| [b.1, b.2]));
    let mut c = ChartBuilder::on(area)
        .caption(format!("objective {name} (minimised)"), ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(1f64..n, y0..y1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("evaluation")
        .y_desc("best so far")
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(err)?;
    let upper: Vec<(f64, f64)> = band
        .iter()
        .enumerate()
        .map(|(i, b)| ((i + 1) as f64, b.2))
        .collect();
    let lower: Vec<(f64, f64)> = band
        .iter()
        .enumerate()
        .rev()
        .map(|(i, b)| ((i + 1) as f64, b.1))
        .collect();
    let poly: Vec<(f64, f64)> = upper
        .into_iter()
        .chain(lower)
        .filter(|p| p.1.is_finite())
        .collect();
    c.draw_series(std::iter::once(Polygon::new(poly, col.mix(0.2).filled())))
        .map_err(err)?
        .label("min–max over seeds")
        .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 16, y + 4)], col.mix(0.2).filled()));
    let med: Vec<(f64, f64)> = band
        .iter()
        .enumerate()
        .map(|(i, b)| ((i + 1) as f64, b.0))
        .filter(|p| p.1.is_finite())
        .collect();
    c.draw_series(LineSeries::new(med, col.stroke_width(2)))
        .map_err(err)?
        .label("median over seeds")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
    legend(&mut c, 10)
}

/// Bars grouped by category (e.g. grasp), one colour per series (e.g.
/// objective), with a legend.
pub fn grouped_bars(
    title: &str,
    groups: &[String],
    series: &[(String, Vec<f64>)],
    y_desc: &str,
) -> String {
    let ng = groups.len().max(1);
    let ns = series.len().max(1);
    let vals = series.iter().flat_map(|s| s.1.iter().copied());
    let hi = vals.clone().fold(0.0f64, f64::max);
    let lo = vals.fold(0.0f64, f64::min);
    let (lo, hi) = if hi > lo { (lo, hi * 1.45) } else { (0.0, 1.0) };
    render(900, 380, |root| {
        let mut c = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..ng as f64, lo..hi)
            .map_err(err)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_desc("grasp")
            .y_desc(y_desc)
            .draw()
            .map_err(err)?;
        for (gi, g) in groups.iter().enumerate() {
            c.draw_series(std::iter::once(Text::new(
                g.clone(),
                (gi as f64 + 0.4, lo),
                ("sans-serif", 12),
            )))
            .map_err(err)?;
        }
        let w = 0.8 / ns as f64;
        for (si, (name, v)) in series.iter().enumerate() {
            let col = colour(si);
            c.draw_series(v.iter().enumerate().map(|(gi, &y)| {
                let x0 = gi as f64 + 0.1 + si as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w * 0.9, y)], col.filled())
            }))
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 12, y + 4)], col.filled()));
        }
        legend(&mut c, 11)
    })
}

/// 2-D convex hull (monotone chain), counter-clockwise.
fn hull2(mut p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut h: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Vec<(f64, f64)> = if pass == 0 {
            p.clone()
        } else {
            p.iter().rev().copied().collect()
        };
        for q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// The grasp wrench space of a simulation, like the article's Fig. 10: its
/// points projected on the force plane (f_x, f_y) and on the moment plane
/// (m_x/ρ, m_y/ρ), each with the outline of the projection's hull and the
/// circle of radius Q_eps (the ball inscribed in the 6-D hull, cut by the
/// plane).
pub fn gws_projections(title: &str, points: &[[f64; 6]], q_eps: f64) -> String {
    let panels = [
        ((0, 1), "f_x (N)", "f_y (N)", "force subspace"),
        ((3, 4), "m_x / ρ (N)", "m_y / ρ (N)", "moment subspace"),
    ];
    render(980, 480, |root| {
        let root = root.titled(title, ("sans-serif", 16)).map_err(err)?;
        let areas = root.split_evenly((1, 2));
        for (area, ((i, j), xd, yd, name)) in areas.iter().zip(panels) {
            let pts: Vec<(f64, f64)> = points.iter().map(|p| (p[i], p[j])).collect();
            let m = pts
                .iter()
                .fold(q_eps, |a, p| a.max(p.0.abs()).max(p.1.abs()))
                .max(1e-6)
                * 1.1;
            let mut c = ChartBuilder::on(area)
                .caption(name, ("sans-serif", 14))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(-m..m, -m..m)
                .map_err(err)?;
            c.configure_mesh()
                .x_desc(xd)
                .y_desc(yd)
                .draw()
                .map_err(err)?;
            let grey = RGBColor(150, 150, 150);
            c.draw_series(pts.iter().map(|p| Circle::new(*p, 2, grey.filled())))
                .map_err(err)?
                .label("primitive wrenches (force-weighted)")
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, grey.filled()));
            let mut h = hull2(pts.clone());
            if let Some(first) = h.first().copied() {
                h.push(first);
            }
            let blue = colour(0);
            c.draw_series(LineSeries::new(h, blue.stroke_width(2)))
                .map_err(err)?
                .label("hull of the projection")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2))
                });
            let red = colour(3);
            let circle: Vec<(f64, f64)> = (0..=96)
                .map(|k| {
                    let t = k as f64 / 96.0 * std::f64::consts::TAU;
                    (q_eps * t.cos(), q_eps * t.sin())
                })
                .collect();
            c.draw_series(LineSeries::new(circle, red.stroke_width(2)))
                .map_err(err)?
                .label(format!("Q_eps = {q_eps:.4} (inscribed ball)"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2))
                });
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_convergence_plot_names_every_variable_and_titles_its_axes() {
        let names: Vec<String> = (0..16).map(|i| format!("r_{i}_mm")).collect();
        let bounds = vec![(5.0, 9.0); 16];
        let values = vec![Some(0.7), None, Some(0.69), Some(0.695)];
        let best_x = vec![vec![6.0; 16]; 4];
        let svg = convergence("cv_pgr", &values, &best_x, &names, &bounds);
        for n in &names {
            assert!(svg.contains(&format!("best {n}")), "{n} not named");
        }
        for t in ["evaluation", "cv_pgr", "best so far"] {
            assert!(svg.contains(t), "{t} missing");
        }
    }

    #[test]
    fn bars_start_at_zero() {
        let svg = bars("t", &[("power".into(), 2.5), ("pinch".into(), 1.0)]);
        assert!(svg.contains("power") && svg.contains("pinch"));
        assert!(!svg.contains("-0.25"));
    }

    #[test]
    fn the_projection_hull_is_the_convex_outline() {
        let pts = vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.5),
            (0.5, 0.0),
        ];
        let h = super::hull2(pts);
        assert_eq!(h.len(), 4, "{h:?}");
        for c in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            assert!(h.contains(&c));
        }
    }
}
