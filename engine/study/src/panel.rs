//! The panel of a comparison: every best design scored alike, whatever
//! objective found it — per grasp `pgr_margin`, `pgr`, `pcr`, `q_eps` and
//! the plugins' metrics; across the grasps the CV, mean and minimum of the
//! PGRs, mean and minimum Q_eps, and the unbalanced torque with the
//! pre-loads optimised (the `preload` tool, QP).
//!
//! `compare.json` and `compare.csv` hold it flattened ([`Panel::columns`]:
//! `"<metric>.<grasp>"` and the summary names); the tables read it through
//! [`Column`].

use handopt_core::{Error, GraspSystem, Provenance, Registry};
use serde_json::json;
use std::collections::BTreeMap;

/// The simulated rows `--simulate` adds: the closing's Q_eps after the
/// release, and the disturbance resistance (min and mean over directions).
pub const SIM_Q_EPS: &str = "sim_q_eps";
/// See [`SIM_Q_EPS`].
pub const RESIST_MIN: &str = "resist_min";
/// See [`SIM_Q_EPS`].
pub const RESIST_MEAN: &str = "resist_mean";
/// See [`SIM_Q_EPS`]: 1 where the release rested (its resistance
/// measured), 0 where it did not (its resistance counted as 0).
pub const SIM_RESTED: &str = "sim_rested";

/// The built-in metrics every panel scores, in order.
pub const METRICS: [&str; 4] = ["pgr_margin", "pgr", "pcr", "q_eps"];

/// A summary across the grasps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    /// Coefficient of variation of `pgr_margin` (the article's objective).
    CvPgrMargin,
    /// Mean `pgr_margin`, N.
    MeanPgrMargin,
    /// Minimum `pgr_margin`, N.
    MinPgrMargin,
    /// CV of the barrier `pgr`.
    CvPgr,
    /// Mean `pgr`.
    MeanPgr,
    /// Minimum `pgr`.
    MinPgr,
    /// Mean Q_eps.
    MeanQEps,
    /// Minimum Q_eps.
    MinQEps,
    /// The unbalanced torque with optimised pre-loads, N·m.
    UnbalancedTorque,
    /// With `--simulate`: the mean over grasps of the closing's Q_eps
    /// (force-weighted, after the release).
    MeanSimQEps,
    /// With `--simulate`: the smallest disturbance resistance over the
    /// grasps (N; 0 for a grasp whose release did not rest: it holds
    /// nothing).
    MinResistance,
    /// With `--simulate`: the mean over the grasps of their mean
    /// resistance (N; 0 likewise).
    MeanResistance,
    /// With `--simulate`: how many grasps' releases did not rest.
    FailedReleases,
}

impl Column {
    /// Every summary, in `compare.json`'s names' order of appearance.
    pub const ALL: [Column; 13] = [
        Column::CvPgrMargin,
        Column::MeanPgrMargin,
        Column::MinPgrMargin,
        Column::CvPgr,
        Column::MeanPgr,
        Column::MinPgr,
        Column::MeanQEps,
        Column::MinQEps,
        Column::UnbalancedTorque,
        Column::MeanSimQEps,
        Column::MinResistance,
        Column::MeanResistance,
        Column::FailedReleases,
    ];

    /// The simulation's columns (`--simulate`), after [`TABLE`](Self::TABLE).
    pub const SIMULATED: [Column; 4] = [
        Column::MeanSimQEps,
        Column::MinResistance,
        Column::MeanResistance,
        Column::FailedReleases,
    ];

    /// The columns of the comparison's table, in order.
    pub const TABLE: [Column; 7] = [
        Column::CvPgrMargin,
        Column::MeanPgrMargin,
        Column::MinPgrMargin,
        Column::MeanPgr,
        Column::MeanQEps,
        Column::MinQEps,
        Column::UnbalancedTorque,
    ];

    /// Its name in `compare.json`, the CSV and the table.
    pub fn name(self) -> &'static str {
        match self {
            Column::CvPgrMargin => "cv_pgr_margin",
            Column::MeanPgrMargin => "mean_pgr_margin",
            Column::MinPgrMargin => "min_pgr_margin",
            Column::CvPgr => "cv_pgr",
            Column::MeanPgr => "mean_pgr",
            Column::MinPgr => "min_pgr",
            Column::MeanQEps => "mean_q_eps",
            Column::MinQEps => "min_q_eps",
            Column::UnbalancedTorque => "unbalanced_torque",
            Column::MeanSimQEps => "mean_sim_q_eps",
            Column::MinResistance => "min_resistance",
            Column::MeanResistance => "mean_resistance",
            Column::FailedReleases => "failed_releases",
        }
    }
}

/// One design's panel scores.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panel {
    /// The grasps, in the comparison's order.
    pub grasps: Vec<String>,
    /// Per metric (the built-ins, then plugins), its value on each grasp.
    pub metrics: Vec<(String, Vec<f64>)>,
    /// The unbalanced torque with optimised pre-loads (None without the `preload` tool).
    pub unbalanced_torque: Option<f64>,
}

/// Mean, coefficient of variation (population; NaN for a zero mean) and minimum.
fn stats(x: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let min = x.iter().copied().fold(f64::INFINITY, f64::min);
    (mean, if mean != 0.0 { sd / mean } else { f64::NAN }, min)
}

impl Panel {
    /// Score the grasp systems of one design (`grasps` names them).
    pub fn score(
        registry: &Registry,
        grasps: &[String],
        systems: &[GraspSystem],
    ) -> Result<Self, Error> {
        let mut ids: Vec<String> = METRICS.map(String::from).to_vec();
        for (id, e) in registry.metrics() {
            if matches!(e.provenance, Provenance::Library { .. }) {
                ids.push(id.clone());
            }
        }
        let mut metrics = Vec::new();
        for id in ids {
            let m = registry.metric(&id)?;
            let values = grasps
                .iter()
                .zip(systems)
                .map(|(g, sys)| {
                    m.evaluate(sys, &sys.params)
                        .map(|v| v.value)
                        .map_err(|e| Error::Failed(format!("panel: metric {id} on grasp {g}: {e}")))
                })
                .collect::<Result<_, _>>()?;
            metrics.push((id, values));
        }
        let unbalanced_torque = match registry.tools().find(|(n, _)| n.as_str() == "preload") {
            Some((_, tool)) => tool(systems, &json!({}))?
                .get("objective")
                .and_then(|v| v.as_f64()),
            None => None,
        };
        Ok(Self {
            grasps: grasps.to_vec(),
            metrics,
            unbalanced_torque,
        })
    }

    /// Add the closing simulations of the design (the registry's `simulate`
    /// hand tool, resistance on): per grasp the released grasp's Q_eps and
    /// its resistance, 0 where the release did not rest (a grasp that
    /// fails resists nothing; [`SIM_RESTED`] says which).
    pub fn simulate(
        &mut self,
        registry: &Registry,
        hand_file: &std::path::Path,
        design: &handopt_core::Design,
        opts: &serde_json::Value,
    ) -> Result<(), Error> {
        let Some((_, tool)) = registry
            .hand_tools()
            .find(|(n, _)| n.as_str() == "simulate")
        else {
            return Err(Error::Failed(
                "the comparison's closing simulations: no simulate tool is registered".into(),
            ));
        };
        let mut opts = opts.clone();
        opts["resist"] = json!(true);
        let (mut q, mut lo, mut mean, mut rested) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for g in &self.grasps {
            let r = tool(hand_file, g, design, &opts)?;
            let num =
                |v: Option<&serde_json::Value>| v.and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
            q.push(num(r.get("q_eps")));
            // `resist` is null (with its reason) when the release did not
            // rest: the grasp holds nothing, and counts so.
            let measured = r.pointer("/resist/min").is_some_and(|v| v.is_f64());
            lo.push(if measured {
                num(r.pointer("/resist/min"))
            } else {
                0.0
            });
            mean.push(if measured {
                num(r.pointer("/resist/mean"))
            } else {
                0.0
            });
            rested.push(if measured { 1.0 } else { 0.0 });
        }
        self.metrics.push((SIM_Q_EPS.into(), q));
        self.metrics.push((RESIST_MIN.into(), lo));
        self.metrics.push((RESIST_MEAN.into(), mean));
        self.metrics.push((SIM_RESTED.into(), rested));
        Ok(())
    }

    /// A metric's values per grasp.
    pub fn metric(&self, id: &str) -> Option<&[f64]> {
        self.metrics
            .iter()
            .find(|(m, _)| m == id)
            .map(|(_, v)| v.as_slice())
    }

    /// A metric's value on one grasp.
    pub fn on(&self, id: &str, grasp: &str) -> Option<f64> {
        let k = self.grasps.iter().position(|g| g == grasp)?;
        self.metric(id)?.get(k).copied()
    }

    /// A summary across the grasps (None when its metric or tool is absent).
    /// A failed release counts 0 in the resistance summaries; the simulated
    /// Q_eps skips a grasp whose value is not a number.
    pub fn get(&self, c: Column) -> Option<f64> {
        let of = |id: &str| self.metric(id).filter(|v| !v.is_empty()).map(stats);
        let finite = |id: &str| {
            let v: Vec<f64> = self
                .metric(id)?
                .iter()
                .copied()
                .filter(|x| x.is_finite())
                .collect();
            (!v.is_empty()).then(|| stats(&v))
        };
        match c {
            Column::CvPgrMargin => of("pgr_margin").map(|s| s.1),
            Column::MeanPgrMargin => of("pgr_margin").map(|s| s.0),
            Column::MinPgrMargin => of("pgr_margin").map(|s| s.2),
            Column::CvPgr => of("pgr").map(|s| s.1),
            Column::MeanPgr => of("pgr").map(|s| s.0),
            Column::MinPgr => of("pgr").map(|s| s.2),
            Column::MeanQEps => of("q_eps").map(|s| s.0),
            Column::MinQEps => of("q_eps").map(|s| s.2),
            Column::UnbalancedTorque => self.unbalanced_torque,
            Column::MeanSimQEps => finite(SIM_Q_EPS).map(|s| s.0),
            Column::MinResistance => of(RESIST_MIN).map(|s| s.2),
            Column::MeanResistance => of(RESIST_MEAN).map(|s| s.0),
            Column::FailedReleases => self
                .metric(SIM_RESTED)
                .map(|v| v.iter().filter(|&&x| x == 0.0).count() as f64),
        }
    }

    /// Flattened, as `compare.json` and the CSV hold it: `"<metric>.<grasp>"`
    /// for every metric and grasp, and every summary by its name.
    pub fn columns(&self) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        for (id, values) in &self.metrics {
            for (g, v) in self.grasps.iter().zip(values) {
                if v.is_finite() {
                    out.insert(format!("{id}.{g}"), *v);
                }
            }
        }
        for c in Column::ALL {
            if let Some(v) = self.get(c) {
                out.insert(c.name().to_string(), v);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel() -> Panel {
        Panel {
            grasps: vec!["a".into(), "b".into()],
            metrics: vec![
                ("pgr_margin".into(), vec![1.0, 3.0]),
                ("q_eps".into(), vec![0.2, 0.1]),
            ],
            unbalanced_torque: Some(0.5),
        }
    }

    #[test]
    fn the_summaries_are_the_population_statistics_of_the_grasps() {
        let p = panel();
        assert_eq!(p.get(Column::MeanPgrMargin), Some(2.0));
        assert_eq!(p.get(Column::MinPgrMargin), Some(1.0));
        assert_eq!(p.get(Column::CvPgrMargin), Some(0.5)); // sd 1, mean 2
        assert_eq!(p.get(Column::MinQEps), Some(0.1));
        assert_eq!(p.get(Column::UnbalancedTorque), Some(0.5));
        assert_eq!(p.on("q_eps", "b"), Some(0.1));
        // A metric the panel lacks gives no column, not a panic.
        assert_eq!(p.get(Column::MeanPgr), None);
        assert_eq!(p.on("pgr", "a"), None);
        let c = p.columns();
        assert_eq!(c["pgr_margin.b"], 3.0);
        assert_eq!(c["cv_pgr_margin"], 0.5);
        assert!(!c.contains_key("mean_pgr"));
    }

    /// A grasp whose release did not rest holds nothing: 0 in the
    /// resistance summaries, never a grasp left out, and counted.
    #[test]
    fn a_failed_release_counts_as_zero_resistance() {
        let mut p = panel();
        p.metrics.push((RESIST_MIN.into(), vec![2.0, 0.0]));
        p.metrics.push((RESIST_MEAN.into(), vec![4.0, 0.0]));
        p.metrics.push((SIM_RESTED.into(), vec![1.0, 0.0]));
        assert_eq!(p.get(Column::MinResistance), Some(0.0));
        assert_eq!(p.get(Column::MeanResistance), Some(2.0));
        assert_eq!(p.get(Column::FailedReleases), Some(1.0));
        assert_eq!(panel().get(Column::FailedReleases), None);
    }
}
