//! `handopt physics-stats`: the decisive study's analysis — does a grasp
//! measure predict the simulated resistance beyond the spring stiffness? —
//! (docs/physics.md "Do the measures predict the physics?"). The rows of
//! the discovery and confirmation samples (`rows.csv` of
//! `scripts/decisive_study.rhai`'s merged runs) in; per sample, condition
//! and arm the per-grasp correlations of every measure with the resistance
//! given the spring stiffness, the design-level test of each objective, and
//! the verdicts of the rule written before the run, out.
//!
//! The rule: a measure (or objective) *predicts* in a condition when, on
//! the confirmation sample, its partial-ρ interval excludes 0 with the
//! expected sign and its Holm-adjusted p is below α on at least one grasp,
//! and no grasp's interval excludes 0 with the other sign; otherwise *no
//! evidence*. Only the step-2 arm (the article's pre-loads) is judged; the
//! random-pre-load arm and the discovery sample are reported beside it.
//!
//! | module | role |
//! |---|---|
//! | [`rows`] | `rows.csv` read and checked; the combined CSV |
//! | [`cells`] | one sample's analysis of one (condition, arm) |
//! | [`objectives`] | the design-level objectives against the mean resistance |
//! | [`report`] | `report.md`, `metrics_vs_physics.json`, the residual plots |

pub mod cells;
pub mod objectives;
pub mod report;
pub mod rows;

pub use cells::{Analysis, Correlation, Settings};
pub use rows::{Rows, Sample};

use handopt_core::Error;
use serde::Serialize;
use std::path::Path;

/// What the rule says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Predicts,
    NoEvidence,
    /// No confirmation sample was given: the rule cannot be applied.
    Unconfirmed,
    /// Constant, round-off or undefined on every member: no ρ to judge.
    NotCorrelated,
}

impl Verdict {
    /// As the report prints it.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Predicts => "PREDICTS",
            Verdict::NoEvidence => "no evidence",
            Verdict::Unconfirmed => "unconfirmed",
            Verdict::NotCorrelated => "not correlated (constant)",
        }
    }
}

/// The rule applied to one sample's members (the grasps of a measure, or
/// an objective alone).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Judged {
    pub verdict: Verdict,
    /// Members whose interval excludes 0 with the expected sign at Holm p < α.
    pub supporting: Vec<String>,
    /// Members whose interval excludes 0 with the other sign.
    pub contradicting: Vec<String>,
}

/// A verdict on one measure or objective in one condition (step-2 arm).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerdictRow {
    pub condition: String,
    pub name: String,
    pub verdict: Verdict,
    pub discovery: Judged,
    pub confirmation: Option<Judged>,
}

/// The whole analysis: what `metrics_vs_physics.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhysicsStats {
    pub schema: &'static str,
    /// The correlated outcome: per (design, grasp) the mean resistance
    /// over the directions (N), 0 where the release did not rest.
    pub outcome: &'static str,
    pub settings: Settings,
    pub sources: Vec<Source>,
    pub grasps: Vec<String>,
    pub measures: Vec<String>,
    pub analyses: Vec<Analysis>,
    pub verdicts: Vec<VerdictRow>,
    pub objective_verdicts: Vec<VerdictRow>,
}

/// A sample's file and size.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Source {
    pub sample: Sample,
    pub path: String,
    pub rows: usize,
}

/// Whether a correlation supports (`Some(true)`), contradicts
/// (`Some(false)`) or says nothing about its expected sign.
fn direction(c: &Correlation, alpha: f64) -> Option<bool> {
    let [lo, hi] = c.partial_ci?;
    let sign = c.expected_sign as f64;
    let (near, far) = if sign > 0.0 { (lo, hi) } else { (-hi, -lo) };
    if near > 0.0 && c.p_holm.is_some_and(|p| p < alpha) {
        Some(true)
    } else if far < 0.0 {
        Some(false)
    } else {
        None
    }
}

/// The rule over one sample's members; members without a partial ρ
/// (constant, round-off) neither support nor contradict.
pub fn judge(members: &[(String, &Correlation)], alpha: f64) -> Judged {
    let with = |want: bool| -> Vec<String> {
        members
            .iter()
            .filter(|(_, c)| direction(c, alpha) == Some(want))
            .map(|(n, _)| n.clone())
            .collect()
    };
    let (supporting, contradicting) = (with(true), with(false));
    let verdict = if members.iter().all(|(_, c)| c.partial.is_none()) {
        Verdict::NotCorrelated
    } else if !supporting.is_empty() && contradicting.is_empty() {
        Verdict::Predicts
    } else {
        Verdict::NoEvidence
    };
    Judged {
        verdict,
        supporting,
        contradicting,
    }
}

/// The two samples' rows: the discovery sample's, and the confirmation
/// sample's when given, with the same measure columns.
pub fn read_samples(discovery: &Path, confirmation: Option<&Path>) -> Result<Vec<Rows>, Error> {
    let mut out = vec![rows::read(discovery, Sample::Discovery)?];
    if let Some(c) = confirmation {
        let conf = rows::read(c, Sample::Confirmation)?;
        if conf.measures != out[0].measures {
            return Err(Error::input(
                conf.source.display().to_string(),
                "line 1",
                format!(
                    "the discovery sample's measures ({}), got {}",
                    out[0].measures.join(","),
                    conf.measures.join(",")
                ),
            ));
        }
        out.push(conf);
    }
    Ok(out)
}

/// The grasps in order of first appearance.
fn grasps(samples: &[Rows]) -> Vec<String> {
    let mut g: Vec<String> = Vec::new();
    for r in samples.iter().flat_map(|s| &s.rows) {
        if !g.contains(&r.grasp) {
            g.push(r.grasp.clone());
        }
    }
    g
}

/// Analyse both samples and judge each measure and objective.
pub fn analyse(samples: &[Rows], settings: &Settings) -> Result<PhysicsStats, Error> {
    settings.check()?;
    let grasps = grasps(samples);
    let mut analyses = Vec::new();
    for s in samples {
        for group in cells::groups(s) {
            analyses.push(cells::analyse(s, &group, &grasps, settings));
        }
    }
    if !analyses.iter().any(|a| a.condition == settings.primary) {
        let known: Vec<&str> = analyses.iter().map(|a| a.condition.as_str()).collect();
        return Err(Error::setting(
            "primary",
            format!(
                "a condition of the rows ({}), got {:?}",
                known.join(", "),
                settings.primary
            ),
        ));
    }
    if let Some(c) = settings
        .judged
        .iter()
        .find(|c| !analyses.iter().any(|a| &a.condition == *c))
    {
        let known: Vec<&str> = analyses.iter().map(|a| a.condition.as_str()).collect();
        return Err(Error::setting(
            "judged",
            format!("a condition of the rows ({}), got {c:?}", known.join(", ")),
        ));
    }
    let (verdicts, objective_verdicts) = verdicts(&analyses, settings);
    Ok(PhysicsStats {
        schema: "handopt-physics-stats/1",
        outcome: "resist_mean",
        settings: settings.clone(),
        sources: samples
            .iter()
            .map(|s| Source {
                sample: s.rows[0].sample,
                path: s.source.display().to_string(),
                rows: s.rows.len(),
            })
            .collect(),
        grasps,
        measures: samples[0].measures.clone(),
        analyses,
        verdicts,
        objective_verdicts,
    })
}

type Members = for<'a> fn(&'a Analysis, &str) -> Vec<(String, &'a Correlation)>;

/// A measure's members: its grasps.
fn of_measure<'a>(a: &'a Analysis, m: &str) -> Vec<(String, &'a Correlation)> {
    a.cells
        .iter()
        .filter(|c| c.measure == m)
        .map(|c| (c.grasp.clone(), &c.correlation))
        .collect()
}

/// An objective's member: itself.
fn of_objective<'a>(a: &'a Analysis, o: &str) -> Vec<(String, &'a Correlation)> {
    a.objectives
        .iter()
        .filter(|c| c.objective == o)
        .map(|c| (c.objective.clone(), &c.correlation))
        .collect()
}

/// The rule on both samples of one condition for one name.
fn verdict_row(
    d: &Analysis,
    conf: Option<&Analysis>,
    name: &str,
    of: Members,
    alpha: f64,
) -> VerdictRow {
    let discovery = judge(&of(d, name), alpha);
    let confirmation = conf.map(|c| judge(&of(c, name), alpha));
    VerdictRow {
        condition: d.condition.clone(),
        name: name.into(),
        verdict: confirmation
            .as_ref()
            .map_or(Verdict::Unconfirmed, |j| j.verdict),
        discovery,
        confirmation,
    }
}

/// The step-2 arm's verdicts per condition: measures, then objectives.
fn verdicts(analyses: &[Analysis], settings: &Settings) -> (Vec<VerdictRow>, Vec<VerdictRow>) {
    let alpha = settings.alpha;
    let judged = |c: &str| settings.judged.is_empty() || settings.judged.iter().any(|j| j == c);
    let (mut measures, mut objectives) = (Vec::new(), Vec::new());
    let step2 = |sample: Sample| {
        analyses
            .iter()
            .filter(move |a| a.arm == "step2" && a.sample == sample)
    };
    for d in step2(Sample::Discovery).filter(|a| judged(&a.condition)) {
        let conf = step2(Sample::Confirmation).find(|a| a.condition == d.condition);
        let mut names: Vec<&str> = Vec::new();
        for c in &d.cells {
            if !names.contains(&c.measure.as_str()) {
                names.push(&c.measure);
            }
        }
        for m in names {
            measures.push(verdict_row(d, conf, m, of_measure, alpha));
        }
        for o in &d.objectives {
            objectives.push(verdict_row(d, conf, &o.objective, of_objective, alpha));
        }
    }
    (measures, objectives)
}
