//! `study(#{…})` and `compare(#{…})`: the one declaration a script makes.

use super::*;

/// `study(#{…})` and `compare(#{…})`: the one declaration a script makes.
pub(super) fn module(sink: Arc<Mutex<Option<Study>>>) -> Module {
    let mut t = Topic::default();
    // The study, or a comparison of several objectives (one or the other).
    let sink2 = sink.clone();
    t.func("study", move |m: Map| -> Rhai<()> {
        known_keys(&m, "study", &[STUDY_KEYS, &["objective"]].concat())?;
        let objective = m
            .get("objective")
            .cloned()
            .and_then(|d| d.into_immutable_string().ok())
            .ok_or("study: `objective` must be the name of a function, e.g. \"objective\"")?
            .to_string();
        let objectives = match m.get("objectives").cloned() {
            Some(a) => a
                .into_array()
                .map_err(|_| "study: `objectives` must be an array of names")?
                .iter()
                .map(|x| x.to_string())
                .collect(),
            None => vec!["objective".to_string()],
        };
        let study = study_of(&m, "study", objective, objectives, None)?;
        declare(&sink, study)
    });
    t.func("compare", move |m: Map| -> Rhai<()> {
        known_keys(
            &m,
            "compare",
            &[STUDY_KEYS, &["hand", "grasps", "hand_design"]].concat(),
        )?;
        let c = comparison_of(&m)?;
        let (label, f) = c.objectives[0].clone();
        let study = study_of(&m, "compare", f, vec![label], Some(c))?;
        declare(&sink2, study)
    });
    t.into_module()
}
