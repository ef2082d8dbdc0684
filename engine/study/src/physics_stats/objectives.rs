//! The design-level test: each objective `compare` knows
//! (`scripts/compare_objectives.rhai`), computed from a design's measures
//! over the grasps, against the design's mean resistance over the grasps.
//! Objectives are minimised, so a predictive one correlates negatively.

use super::cells::{Correlation, ObjectiveCell, Settings, correlate, seed_of};
use super::rows::{Row, Rows};
use std::collections::BTreeMap;

/// An objective: its name in `compare`, what it is, the measures it reads
/// (one value per grasp each), and its value.
struct Objective {
    name: &'static str,
    what: &'static str,
    needs: &'static [&'static str],
    value: fn(&[Vec<f64>]) -> Option<f64>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

const OBJECTIVES: [Objective; 5] = [
    Objective {
        name: "cv_pgr",
        what: "the CV of pgr_margin over the grasps (the article's objective)",
        needs: &["pgr_margin"],
        value: |v| handopt_core::stats::cv(&v[0]),
    },
    Objective {
        name: "mean_pgr",
        what: "minus the mean pgr_margin",
        needs: &["pgr_margin"],
        value: |v| Some(-mean(&v[0])),
    },
    Objective {
        name: "min_pgr",
        what: "minus the smallest pgr_margin",
        needs: &["pgr_margin"],
        value: |v| Some(-v[0].iter().copied().fold(f64::INFINITY, f64::min)),
    },
    Objective {
        name: "pgr_and_q",
        what: "minus (mean pgr_margin / 10 + mean q_eps)",
        needs: &["pgr_margin", "q_eps"],
        value: |v| Some(-(mean(&v[0]) / 10.0 + mean(&v[1]))),
    },
    Objective {
        name: "unbalanced_torque",
        what: "the L2 norm of the grasps' unbalanced torques at step 2's pre-loads",
        needs: &["unbalanced_torque"],
        value: |v| Some(v[0].iter().map(|x| x * x).sum::<f64>().sqrt()),
    },
];

/// Per design with a row for every grasp: (k, mean resistance, its rows in
/// the grasps' order).
fn designs<'a>(rows: &[&'a Row], grasps: &[String]) -> Vec<(f64, f64, Vec<&'a Row>)> {
    let mut by: BTreeMap<&str, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        by.entry(&r.design).or_default().push(r);
    }
    by.into_values()
        .filter_map(|rs| {
            let ordered: Option<Vec<&Row>> = grasps
                .iter()
                .map(|g| rs.iter().copied().find(|r| &r.grasp == g))
                .collect();
            let ordered = ordered?;
            let y = mean(&ordered.iter().map(|r| r.resist_mean).collect::<Vec<_>>());
            Some((ordered[0].k, y, ordered))
        })
        .collect()
}

/// The objectives' cells of one (sample, condition, arm); an objective
/// whose measures are not columns of the rows is left out.
pub fn cells(
    all: &Rows,
    rows: &[&Row],
    grasps: &[String],
    tag: &[&str],
    s: &Settings,
) -> Vec<ObjectiveCell> {
    let designs = designs(rows, grasps);
    let column = |m: &str| all.measures.iter().position(|c| c == m);
    let mut out = Vec::new();
    for o in &OBJECTIVES {
        let Some(cols) = o
            .needs
            .iter()
            .map(|m| column(m))
            .collect::<Option<Vec<usize>>>()
        else {
            continue;
        };
        let (mut x, mut y, mut k) = (Vec::new(), Vec::new(), Vec::new());
        for (kd, yd, rs) in &designs {
            let values: Option<Vec<Vec<f64>>> = cols
                .iter()
                .map(|&c| rs.iter().map(|r| r.measures[c]).collect())
                .collect();
            if let Some(v) = values.and_then(|v| (o.value)(&v)).filter(|v| v.is_finite()) {
                x.push(v);
                y.push(*yd);
                k.push(*kd);
            }
        }
        let correlation = if handopt_core::stats::is_constant(&x) {
            Correlation {
                expected_sign: -1,
                ..Default::default()
            }
        } else {
            correlate(&x, &y, &k, -1, seed_of(&[tag, &[o.name]].concat()), s)
        };
        out.push(ObjectiveCell {
            objective: o.name.into(),
            what: o.what.into(),
            n: x.len(),
            correlation,
        });
    }
    out
}
