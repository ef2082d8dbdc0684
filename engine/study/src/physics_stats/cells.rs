//! One sample's analysis of one (condition, arm): per grasp and measure the
//! Spearman ρ and the partial ρ given the spring stiffness k with intervals
//! resampling designs and a permutation p-value, Holm-adjusted over the
//! family (measures × grasps); per design the objectives `compare` knows
//! against the design's mean resistance over the grasps.

use super::rows::{Row, Rows, Sample};
use handopt_core::stats;
use serde::Serialize;
use std::collections::BTreeMap;

/// How the correlations are computed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// The condition the verdict's headline is about (named before the run).
    pub primary: String,
    /// Cluster-bootstrap resamples of the designs per interval.
    pub resamples: usize,
    /// Shuffles per permutation p-value.
    pub permutations: usize,
    /// The family-wise error rate of the Holm-adjusted p-values.
    pub alpha: f64,
    /// The conditions the rule judges (empty: every one); the others are
    /// reported without a verdict (a condition with a known defect).
    pub judged: Vec<String>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            primary: "rapier_force".into(),
            resamples: 2000,
            permutations: 2000,
            alpha: 0.05,
            judged: Vec::new(),
        }
    }
}

impl Settings {
    /// Resamples and permutations 100 to 10^6 (fewer gives intervals and
    /// p-values too coarse for Holm's adjustment: p ≥ 1/(1 + permutations)).
    pub fn check(&self) -> Result<(), handopt_core::Error> {
        for (key, v) in [
            ("resamples", self.resamples),
            ("permutations", self.permutations),
        ] {
            if !(100..=1_000_000).contains(&v) {
                return Err(handopt_core::Error::setting(
                    key,
                    format!("100 to 1000000, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// A measure whose largest magnitude within a grasp is below this share of
/// its largest over all grasps is round-off of 0 (PCR ≈ 1e-12 where the
/// others are ≈ 1): reported as such, never correlated.
pub const ROUND_OFF: f64 = 1e-9;

/// Whether a measure varies enough within a grasp to be correlated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Spread {
    Varies,
    /// Relative spread below [`stats::TIE_RTOL`] (1e-9).
    Constant,
    /// Zero to round-off (see [`ROUND_OFF`]).
    RoundOff,
    /// Defined for fewer than 4 designs.
    TooFew,
    /// The measure varies but the resistance does not (every release
    /// failed, say): nothing to correlate it with.
    OutcomeConstant,
}

/// ρ and the partial ρ given k, with 95 % cluster-bootstrap intervals and
/// the permutation p-value of the partial ρ (Holm-adjusted in its family).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Correlation {
    /// +1 when more of the measure should mean more resistance, −1 when less.
    pub expected_sign: i8,
    pub rho: Option<f64>,
    pub rho_ci: Option<[f64; 2]>,
    pub partial: Option<f64>,
    pub partial_ci: Option<[f64; 2]>,
    pub p: Option<f64>,
    pub p_holm: Option<f64>,
}

/// One grasp and measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    pub grasp: String,
    pub measure: String,
    /// Designs with the measure defined (the rows correlated).
    pub n: usize,
    /// Designs whose measure is undefined there.
    pub undefined: usize,
    /// Of the n, the releases that did not rest (resistance 0).
    pub failures: usize,
    pub spread: Spread,
    #[serde(flatten)]
    pub correlation: Correlation,
}

/// The confounder alone: ρ(k, resistance) in a grasp.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KCell {
    pub grasp: String,
    pub rho: Option<f64>,
    pub rho_ci: Option<[f64; 2]>,
}

/// A design-level objective (minimised, as `compare` runs it) against the
/// design's mean resistance over the grasps.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectiveCell {
    pub objective: String,
    pub what: String,
    /// Designs where the objective is defined.
    pub n: usize,
    #[serde(flatten)]
    pub correlation: Correlation,
}

/// One sample's analysis of one (condition, arm).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Analysis {
    pub sample: Sample,
    pub condition: String,
    pub engine: String,
    pub effort: String,
    pub arm: String,
    pub designs: usize,
    /// Rows whose release did not rest (they count, resisting 0 N).
    pub failures: usize,
    pub rows: usize,
    pub k_vs_outcome: Vec<KCell>,
    pub cells: Vec<Cell>,
    pub objectives: Vec<ObjectiveCell>,
}

/// The expected sign of a measure: `unbalanced_torque` is lower-better,
/// every other measure of the study higher-better.
pub fn expected_sign(measure: &str) -> i8 {
    if measure == "unbalanced_torque" {
        -1
    } else {
        1
    }
}

/// A seed of its own for each cell (the same cell, the same interval).
pub(super) fn seed_of(parts: &[&str]) -> u64 {
    let h = handopt_optim::rundir::fnv1a(parts.join("/").as_bytes());
    u64::from_str_radix(&h, 16).unwrap_or(0)
}

/// The 95 % interval of a statistic of rows (one per design), resampling
/// designs.
fn interval(
    n: usize,
    seed: u64,
    s: &Settings,
    stat: impl Fn(&[usize]) -> Option<f64>,
) -> Option<[f64; 2]> {
    let designs: Vec<usize> = (0..n).collect();
    stats::cluster_bootstrap_ci(&designs, s.resamples, seed, stat).map(|(a, b)| [a, b])
}

fn pick(rows: &[usize], v: &[f64]) -> Vec<f64> {
    rows.iter().map(|&i| v[i]).collect()
}

/// Spearman's ρ of `x` and `y` (one row per design) and its interval.
fn rho_ci(x: &[f64], y: &[f64], seed: u64, s: &Settings) -> (Option<f64>, Option<[f64; 2]>) {
    let rho = stats::spearman(x, y);
    let ci = rho.and_then(|_| {
        interval(x.len(), seed, s, |r| {
            stats::spearman(&pick(r, x), &pick(r, y))
        })
    });
    (rho, ci)
}

/// The correlations of `x` with `y` over designs (one row each), given k.
pub(super) fn correlate(
    x: &[f64],
    y: &[f64],
    k: &[f64],
    sign: i8,
    seed: u64,
    s: &Settings,
) -> Correlation {
    let (rho, rho_ci) = rho_ci(x, y, seed, s);
    let partial = stats::partial_spearman(x, y, k);
    let partial_ci = partial.and_then(|_| {
        interval(x.len(), seed ^ 2, s, |r| {
            stats::partial_spearman(&pick(r, x), &pick(r, y), &pick(r, k))
        })
    });
    Correlation {
        expected_sign: sign,
        rho,
        rho_ci,
        partial,
        partial_ci,
        p: stats::permutation_p(x, y, Some(k), s.permutations, seed ^ 1),
        p_holm: None,
    }
}

/// Holm's adjustment over a family, written into each member.
fn adjust<'a>(family: impl Iterator<Item = &'a mut Correlation>) {
    let mut members: Vec<&mut Correlation> = family.filter(|c| c.p.is_some()).collect();
    let p: Vec<f64> = members.iter().map(|c| c.p.unwrap_or(1.0)).collect();
    for (c, h) in members.iter_mut().zip(stats::holm(&p)) {
        c.p_holm = Some(h);
    }
}

/// Whether the grasp's values of a measure can be correlated.
fn spread(v: &[f64], largest_over_grasps: f64) -> Spread {
    let largest = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if v.len() < 4 {
        Spread::TooFew
    } else if stats::is_constant(v) {
        Spread::Constant
    } else if largest <= ROUND_OFF * largest_over_grasps {
        Spread::RoundOff
    } else {
        Spread::Varies
    }
}

/// The analysis of `rows` (one sample, condition and arm: one row per
/// design and grasp) over `grasps`, in that order.
pub fn analyse(all: &Rows, rows: &[&Row], grasps: &[String], s: &Settings) -> Analysis {
    let first = rows[0];
    let tag = [first.sample.name(), &first.condition, &first.arm];
    let of_grasp = |g: &str| {
        rows.iter()
            .copied()
            .filter(|r| r.grasp == g)
            .collect::<Vec<_>>()
    };
    let mut cells = Vec::new();
    let mut k_vs_outcome = Vec::new();
    for g in grasps {
        let rs = of_grasp(g);
        let (k, y): (Vec<f64>, Vec<f64>) = rs.iter().map(|r| (r.k, r.resist_mean)).unzip();
        let (rho, rho_ci) = rho_ci(&k, &y, seed_of(&[&tag[..], &[g, "k"]].concat()), s);
        k_vs_outcome.push(KCell {
            grasp: g.clone(),
            rho,
            rho_ci,
        });
        for (m, name) in all.measures.iter().enumerate() {
            cells.push(cell(rows, &rs, g, m, name, &tag, s));
        }
    }
    adjust(cells.iter_mut().map(|c| &mut c.correlation));
    let mut objectives = super::objectives::cells(all, rows, grasps, &tag, s);
    adjust(objectives.iter_mut().map(|c| &mut c.correlation));
    let designs: std::collections::BTreeSet<&str> =
        rows.iter().map(|r| r.design.as_str()).collect();
    Analysis {
        sample: first.sample,
        condition: first.condition.clone(),
        engine: first.engine.clone(),
        effort: first.effort.clone(),
        arm: first.arm.clone(),
        designs: designs.len(),
        failures: rows.iter().filter(|r| !r.rested).count(),
        rows: rows.len(),
        k_vs_outcome,
        cells,
        objectives,
    }
}

/// One grasp's cell of measure `m` (`rs`: the grasp's rows).
fn cell(
    rows: &[&Row],
    rs: &[&Row],
    grasp: &str,
    m: usize,
    name: &str,
    tag: &[&str],
    s: &Settings,
) -> Cell {
    let defined: Vec<&Row> = rs
        .iter()
        .copied()
        .filter(|r| r.measures[m].is_some())
        .collect();
    let x: Vec<f64> = defined.iter().filter_map(|r| r.measures[m]).collect();
    let largest = rows
        .iter()
        .filter_map(|r| r.measures[m])
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let y: Vec<f64> = defined.iter().map(|r| r.resist_mean).collect();
    let spread = match spread(&x, largest) {
        Spread::Varies if stats::is_constant(&y) => Spread::OutcomeConstant,
        s => s,
    };
    let sign = expected_sign(name);
    let correlation = if spread == Spread::Varies {
        let k: Vec<f64> = defined.iter().map(|r| r.k).collect();
        correlate(
            &x,
            &y,
            &k,
            sign,
            seed_of(&[tag, &[grasp, name]].concat()),
            s,
        )
    } else {
        Correlation {
            expected_sign: sign,
            ..Default::default()
        }
    };
    Cell {
        grasp: grasp.into(),
        measure: name.into(),
        n: defined.len(),
        undefined: rs.len() - defined.len(),
        failures: defined.iter().filter(|r| !r.rested).count(),
        spread,
        correlation,
    }
}

/// The rows of each (condition, arm) of a sample, the named designs left
/// out (they are not of the plan), in the order of first appearance.
pub fn groups(rows: &Rows) -> Vec<Vec<&Row>> {
    let mut order: Vec<(String, String)> = Vec::new();
    let mut by: BTreeMap<(String, String), Vec<&Row>> = BTreeMap::new();
    for r in rows.rows.iter().filter(|r| r.arm != "named") {
        let key = (r.condition.clone(), r.arm.clone());
        if !by.contains_key(&key) {
            order.push(key.clone());
        }
        by.entry(key).or_default().push(r);
    }
    order.into_iter().filter_map(|k| by.remove(&k)).collect()
}
