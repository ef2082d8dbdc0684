//! What a script declares (its study, stages, comparison) and what the
//! host hands back (an evaluation failed, the evaluations `finish` sees).

use super::*;

/// A hand loaded by a script.
#[derive(Clone)]
pub struct HandRef {
    pub(super) model: Arc<dyn HandModel>,
    pub(super) path: String,
    /// The file, canonical (hand tools read it).
    pub(super) file: PathBuf,
}

/// A design space under construction.
#[derive(Clone, Debug, Default)]
pub struct SpaceRef(pub DesignSpace);

/// An optimiser choice: registry name and configuration.
#[derive(Clone, Debug)]
pub struct OptimiserSpec {
    /// registered name
    pub name: String,
    /// configuration
    pub config: Value,
}

/// What a script's top level declared.
#[derive(Clone)]
pub struct Study {
    /// The design space.
    pub space: DesignSpace,
    /// The objective function's name.
    pub objective: String,
    /// The optimiser.
    pub optimiser: OptimiserSpec,
    /// Distinct evaluations allowed.
    pub budget: usize,
    /// Names of the objective values (for reports and plots).
    pub objectives: Vec<String>,
    /// Passed to the objective as its second argument.
    pub context: Dynamic,
    /// Hand files the script loaded (for the manifest).
    pub inputs: Vec<String>,
    /// A function called once with the best design after the run, whose
    /// map goes into the report (`finish`): the next step of a pipeline.
    pub finish: Option<String>,
    /// Set by `compare(#{…})`: the objectives compared, label → function.
    pub compare: Option<Comparison>,
    /// Further optimisations of the same script (`stages: #{ label: #{
    /// objective, objectives, budget } }`), each run after the study as an
    /// ordinary run in `stages/<label>`; `finish` sees their best designs as
    /// `context.stages.<label>`.
    pub stages: Vec<Stage>,
}

/// One extra optimisation of a study (a pipeline step with its own objective).
#[derive(Clone, Debug)]
pub struct Stage {
    /// Its name (the run directory `stages/<label>`).
    pub label: String,
    /// The objective function.
    pub objective: String,
    /// Names of its values.
    pub objectives: Vec<String>,
    /// Its budget (default: the study's).
    pub budget: Option<usize>,
}

/// What `compare(#{…})` adds to a study: several objectives over one
/// design space, cross-scored on one hand.
#[derive(Clone)]
pub struct Comparison {
    /// (label, function name), in label order.
    pub objectives: Vec<(String, String)>,
    /// The hand the best designs are cross-scored on.
    pub hand: Arc<dyn HandModel>,
    /// Its file (canonical; hand tools such as `simulate` read it).
    pub hand_file: PathBuf,
    /// Its grasps to score (default all).
    pub grasps: Vec<String>,
    /// `fn(design, context)` giving the hand file's parameters of a design
    /// (default: the design itself).
    pub hand_design: Option<String>,
}

impl Study {
    /// The ordinary study of one compared objective or one stage: its own
    /// objective, no stages and no `finish` of its own.
    pub fn unit(&self, label: &str) -> Result<Study, String> {
        let mut s = self.clone();
        s.stages = Vec::new();
        s.finish = None;
        if let Some(st) = self.stages.iter().find(|st| st.label == label) {
            s.objective = st.objective.clone();
            s.objectives = st.objectives.clone();
            s.budget = st.budget.unwrap_or(self.budget);
            return Ok(s);
        }
        let c = self.compare.as_ref().ok_or_else(|| {
            let labels: Vec<&str> = self.stages.iter().map(|st| st.label.as_str()).collect();
            if labels.is_empty() {
                "a comparison objective or a stage; this study has neither".to_string()
            } else {
                format!("no stage \"{label}\"; the study has {}", labels.join(", "))
            }
        })?;
        let (_, f) = c
            .objectives
            .iter()
            .find(|(l, _)| l == label)
            .ok_or_else(|| {
                let labels: Vec<&str> = c.objectives.iter().map(|o| o.0.as_str()).collect();
                format!(
                    "no objective \"{label}\"; the comparison has {}",
                    labels.join(", ")
                )
            })?;
        s.objective = f.clone();
        s.objectives = vec![label.to_string()];
        Ok(s)
    }
}

/// Why an objective evaluation failed.
#[derive(Clone, Debug)]
pub struct ScoreError {
    /// A bug in the script (unknown function, wrong type, operation limit):
    /// every evaluation would fail the same way, so the run stops.
    pub fatal: bool,
    /// The rendered message (`path:LINE:COL: …`).
    pub message: String,
}

/// One evaluation of a run, as `finish` sees it.
#[derive(Clone, Debug)]
pub struct Evaluated {
    /// The design.
    pub design: Design,
    /// Its objective values (None: it failed).
    pub values: Option<Vec<f64>>,
    /// The objective's report, if it gave one.
    pub report: Option<Value>,
}
