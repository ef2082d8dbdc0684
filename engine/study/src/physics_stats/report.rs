//! The analysis written out: `report.md` (the verdicts, then per condition
//! and sample the tables), `metrics_vs_physics.json`, `rows.csv` (both
//! samples), and per measure a residual plot of the primary condition.

use super::cells::{Analysis, Correlation, Spread};
use super::{PhysicsStats, Rows, VerdictRow, rows};
use crate::plot;
use handopt_core::{Error, stats};
use handopt_optim::rundir::write_atomic;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn f3(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:+.2}"))
}

fn ci(x: Option<[f64; 2]>) -> String {
    x.map_or("–".into(), |[a, b]| format!("[{a:+.2}, {b:+.2}]"))
}

fn p(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| {
        if v < 1e-3 {
            "<0.001".into()
        } else {
            format!("{v:.3}")
        }
    })
}

/// A table cell: partial ρ, its interval and Holm p; or why there is none.
fn cell_text(spread: Spread, c: &Correlation) -> String {
    match spread {
        Spread::Varies if c.partial.is_none() => "undefined given k".into(),
        Spread::Varies => format!("{} {} p={}", f3(c.partial), ci(c.partial_ci), p(c.p_holm)),
        Spread::OutcomeConstant => "resistance constant".into(),
        Spread::Constant => "constant".into(),
        Spread::RoundOff => "round-off (≈ 0)".into(),
        Spread::TooFew => "too few".into(),
    }
}

fn verdict_table(md: &mut String, title: &str, rows: &[VerdictRow]) {
    let _ = writeln!(
        md,
        "| condition | {title} | verdict (confirmation) | on discovery | supported on | contradicted on |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for v in rows {
        let list = |f: fn(&super::Judged) -> &Vec<String>| {
            v.confirmation.as_ref().map_or("–".into(), |j| {
                if f(j).is_empty() {
                    "–".into()
                } else {
                    f(j).join(", ")
                }
            })
        };
        let _ = writeln!(
            md,
            "| {} | {} | **{}** | {} | {} | {} |",
            v.condition,
            v.name,
            v.verdict.name(),
            v.discovery.verdict.name(),
            list(|j| &j.supporting),
            list(|j| &j.contradicting)
        );
    }
}

/// One (sample, condition, arm): k alone, then measure × grasp, then the
/// objectives.
fn analysis_tables(md: &mut String, a: &Analysis, grasps: &[String]) {
    let _ = writeln!(
        md,
        "\n### {} — {} ({} engine, {}), arm {}\n\n{} designs, {} rows, {} releases that did not rest (counted, 0 N).\n",
        a.sample.name(),
        a.condition,
        a.engine,
        a.effort,
        a.arm,
        a.designs,
        a.rows,
        a.failures
    );
    let _ = writeln!(
        md,
        "| partial ρ given k [95 % CI] Holm p | {} |",
        grasps.join(" | ")
    );
    let _ = writeln!(md, "|---|{}", "---|".repeat(grasps.len()));
    let ks: Vec<String> = a
        .k_vs_outcome
        .iter()
        .map(|k| format!("ρ {} {}", f3(k.rho), ci(k.rho_ci)))
        .collect();
    let _ = writeln!(md, "| *k alone (plain ρ)* | {} |", ks.join(" | "));
    let mut names: Vec<&str> = Vec::new();
    a.cells.iter().for_each(|c| {
        if !names.contains(&c.measure.as_str()) {
            names.push(&c.measure)
        }
    });
    for m in names {
        let row: Vec<String> = a
            .cells
            .iter()
            .filter(|c| c.measure == m)
            .map(|c| cell_text(c.spread, &c.correlation))
            .collect();
        let _ = writeln!(md, "| {m} | {} |", row.join(" | "));
    }
    if a.objectives.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n| objective (minimised) vs mean resistance over the grasps | n | ρ [95 % CI] | partial ρ given k [95 % CI] | Holm p |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for o in &a.objectives {
        let c = &o.correlation;
        let _ = writeln!(
            md,
            "| {}: {} | {} | {} {} | {} {} | {} |",
            o.objective,
            o.what,
            o.n,
            f3(c.rho),
            ci(c.rho_ci),
            f3(c.partial),
            ci(c.partial_ci),
            p(c.p_holm)
        );
    }
}

/// The report's text.
pub fn markdown(s: &PhysicsStats) -> String {
    let mut md =
        String::from("# Do the measures predict the physics? The decisive study's analysis\n\n");
    for src in &s.sources {
        let _ = writeln!(
            md,
            "- {} sample: `{}` ({} rows)",
            src.sample.name(),
            src.path,
            src.rows
        );
    }
    let _ = writeln!(
        md,
        "- outcome: per (design, grasp) the mean resistance over the directions (N); a release that did not rest resists 0 N\n\
         - primary condition (named before the run): **{}**; intervals: {} cluster-bootstrap resamples of the designs; p: {} permutations of the partial ρ, Holm-adjusted over measures × grasps per sample and condition (α = {})\n\
         - rule: a measure *predicts* when, on the confirmation sample, its partial-ρ interval excludes 0 with the expected sign and its Holm p < α on at least one grasp, and no grasp's interval excludes 0 with the other sign\n\
         - a measure whose relative spread within a grasp is below 1e-9 is `constant`, one below 1e-9 of its largest magnitude over the grasps `round-off`: never correlated\n",
        s.settings.primary, s.settings.resamples, s.settings.permutations, s.settings.alpha
    );
    if !s.settings.judged.is_empty() {
        let mut reported: Vec<&str> = s
            .analyses
            .iter()
            .map(|a| a.condition.as_str())
            .filter(|c| !s.settings.judged.iter().any(|j| j == c))
            .collect();
        // Each condition once, in order (the analyses run per sample).
        let mut seen = std::collections::BTreeSet::new();
        reported.retain(|c| seen.insert(*c));
        let _ = writeln!(
            md,
            "- judged: {}; reported without a verdict: {}\n",
            s.settings.judged.join(", "),
            if reported.is_empty() {
                "none".into()
            } else {
                reported.join(", ")
            }
        );
    }
    md += "## Verdicts (step-2 pre-loads)\n\n";
    verdict_table(&mut md, "measure", &s.verdicts);
    md += "\n";
    verdict_table(&mut md, "objective", &s.objective_verdicts);
    md += "\n## Per condition and sample\n";
    // The primary condition first, the step-2 arm before the others.
    let mut order: Vec<&Analysis> = s.analyses.iter().collect();
    order.sort_by_key(|a| (a.condition != s.settings.primary, a.arm != "step2"));
    for a in order {
        analysis_tables(&mut md, a, &s.grasps);
    }
    md += "\nResidual plots (the primary condition, rank residuals on k of the measure and of the resistance, per grasp, coloured by sample): `residuals_<measure>.svg`.\n";
    md
}

/// The primary condition's step-2 rows of one sample, grasp and measure
/// column, as (rank residual of the measure, rank residual of the
/// resistance) given k.
fn residual_points(rows: &Rows, primary: &str, grasp: &str, m: usize) -> Vec<(f64, f64)> {
    let rs: Vec<&rows::Row> = rows
        .rows
        .iter()
        .filter(|r| {
            r.arm == "step2"
                && r.condition == primary
                && r.grasp == grasp
                && r.measures[m].is_some()
        })
        .collect();
    let k: Vec<f64> = rs.iter().map(|r| r.k).collect();
    let x: Vec<f64> = rs.iter().filter_map(|r| r.measures[m]).collect();
    let y: Vec<f64> = rs.iter().map(|r| r.resist_mean).collect();
    if stats::is_constant(&x) {
        return Vec::new();
    }
    match (stats::rank_residuals(&x, &k), stats::rank_residuals(&y, &k)) {
        (Some(ex), Some(ey)) => ex.into_iter().zip(ey).collect(),
        _ => Vec::new(),
    }
}

/// Per measure, the residual plot: one panel per grasp.
fn residual_plots(s: &PhysicsStats, samples: &[Rows]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (m, name) in s.measures.iter().enumerate() {
        let panels: Vec<(String, plot::Series)> = s
            .grasps
            .iter()
            .map(|g| {
                let groups = samples
                    .iter()
                    .map(|r| {
                        (
                            r.rows[0].sample.name().to_string(),
                            residual_points(r, &s.settings.primary, g, m),
                        )
                    })
                    .collect();
                (g.clone(), groups)
            })
            .collect();
        let title = format!(
            "{name} vs resistance, both given k (rank residuals), {}",
            s.settings.primary
        );
        let svg = plot::scatter_panels(&title, (&format!("{name} | k"), "resistance | k"), &panels);
        out.push((format!("residuals_{name}.svg"), svg));
    }
    out
}

/// Write every file into `out` (created); the paths written.
pub fn write(s: &PhysicsStats, samples: &[Rows], out: &Path) -> Result<Vec<PathBuf>, Error> {
    std::fs::create_dir_all(out).map_err(Error::io_at(out))?;
    let json = serde_json::to_string_pretty(s).map_err(|e| Error::Failed(e.to_string()))?;
    let refs: Vec<&Rows> = samples.iter().collect();
    let mut files = vec![
        ("report.md".to_string(), markdown(s)),
        ("metrics_vs_physics.json".to_string(), json + "\n"),
        ("rows.csv".to_string(), rows::combined_csv(&refs)),
    ];
    files.extend(residual_plots(s, samples));
    let mut written = Vec::new();
    for (name, text) in files {
        let path = out.join(name);
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
