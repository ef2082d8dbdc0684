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

/// The keys `study` and `compare` share (each adds its own).
pub(super) const STUDY_KEYS: &[&str] = &[
    "space",
    "objectives",
    "optimiser",
    "budget",
    "context",
    "finish",
    "stages",
];

/// Every key of a map a script hands to handopt is one it reads: a typo
/// (`budgte`, `finsh`) is an error naming the key and the keys known,
/// never silently the default.
pub(super) fn known_keys(m: &Map, what: &str, known: &[&str]) -> Rhai<()> {
    for k in m.keys() {
        if !known.contains(&k.as_str()) {
            return err(format!(
                "{what}: unknown key `{k}`; the keys are {}",
                known.join(", ")
            ));
        }
    }
    Ok(())
}

/// A budget within 1 ..= [`Budget::MAX`].
pub(super) fn budget_in_range(what: &str, b: i64) -> Rhai<usize> {
    match Budget::new(b) {
        Ok(b) => Ok(b.get()),
        Err(_) => err(format!(
            "{what} must be an integer from 1 to {}, got {b}",
            Budget::MAX
        )),
    }
}

/// Store the script's one study.
pub(super) fn declare(sink: &Mutex<Option<Study>>, study: Study) -> Rhai<()> {
    let mut s = sink.lock().expect("study sink");
    if s.is_some() {
        return err(
            "study: called twice; a script declares one study or comparison (chain steps with `finish`)",
        );
    }
    *s = Some(study);
    Ok(())
}

/// The keys `study` and `compare` share: space, optimiser, budget, context, finish.
pub(super) fn study_of(
    m: &Map,
    what: &str,
    objective: String,
    objectives: Vec<String>,
    compare: Option<Comparison>,
) -> Rhai<Study> {
    let get = |k: &str| m.get(k).cloned();
    let space = get("space")
        .and_then(|d| d.try_cast::<SpaceRef>())
        .ok_or(format!("{what}: `space` must be a design_space()"))?;
    if space.0.variables().is_empty() {
        return err(format!("{what}: the design space has no variables"));
    }
    let mut optimiser = get("optimiser")
        .and_then(|d| d.try_cast::<OptimiserSpec>())
        .ok_or(format!(
            "{what}: `optimiser` must be e.g. simulated_annealing(#{{ budget: 200 }})"
        ))?;
    let budget = match get("budget") {
        Some(b) => b
            .as_int()
            .map_err(|_| format!("{what}: `budget` must be an integer"))?,
        None => optimiser
            .config
            .get("budget")
            .and_then(|b| b.as_f64())
            .map(|b| b as i64)
            .unwrap_or(200),
    };
    let budget = budget_in_range(&format!("{what}: `budget`"), budget)?;
    if let Value::Object(o) = &mut optimiser.config {
        o.remove("budget");
    }
    let finish = match get("finish") {
        None => None,
        Some(f) => Some(
            f.into_immutable_string()
                .map_err(|_| {
                    format!("{what}: `finish` must be the name of a function, e.g. \"finish\"")
                })?
                .to_string(),
        ),
    };
    let stages = match get("stages") {
        None => Vec::new(),
        Some(m) => stages_of(what, &m)?,
    };
    Ok(Study {
        space: space.0,
        objective,
        optimiser,
        budget,
        objectives,
        context: get("context").unwrap_or(Dynamic::UNIT),
        inputs: Vec::new(),
        finish,
        compare,
        stages,
    })
}

/// `stages: #{ label: #{ objective: "fn", objectives: [..], budget: N } }`.
pub(super) fn stages_of(what: &str, m: &Dynamic) -> Rhai<Vec<Stage>> {
    let map = m
        .read_lock::<Map>()
        .ok_or(format!(
            "{what}: `stages` must be a map of label: #{{ objective: \"fn\", … }}"
        ))?
        .clone();
    let mut out = Vec::new();
    for (label, st) in &map {
        let bad = |k: &str| format!("{what}: stages.{label}.{k}");
        if label.is_empty() || !label.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return err(format!(
                "{what}: stage label {label:?} must be letters, digits and _ (it names a run directory)"
            ));
        }
        let st = st
            .read_lock::<Map>()
            .ok_or_else(|| bad("") + " must be a map")?
            .clone();
        known_keys(
            &st,
            bad("").trim_end_matches('.'),
            &["objective", "objectives", "budget"],
        )?;
        let objective = st
            .get("objective")
            .and_then(|o| o.clone().into_immutable_string().ok())
            .ok_or_else(|| bad("objective") + " must name a function")?
            .to_string();
        let objectives = match st.get("objectives") {
            Some(a) => a
                .read_lock::<Array>()
                .ok_or_else(|| bad("objectives") + " must be an array of names")?
                .iter()
                .map(|x| x.to_string())
                .collect(),
            None => vec![label.to_string()],
        };
        let budget = match st.get("budget") {
            None => None,
            Some(b) => match b.as_int() {
                Ok(n) => Some(budget_in_range(&bad("budget"), n)?),
                _ => return err(bad("budget") + " must be an integer ≥ 1"),
            },
        };
        out.push(Stage {
            label: label.to_string(),
            objective,
            objectives,
            budget,
        });
    }
    Ok(out)
}

/// `compare`'s own keys: objectives (label → function), hand, grasps, hand_design.
pub(super) fn comparison_of(m: &Map) -> Rhai<Comparison> {
    let objectives: Vec<(String, String)> = m
        .get("objectives")
        .and_then(|d| d.read_lock::<Map>().map(|x| x.clone()))
        .ok_or("compare: `objectives` must be a map of label: \"function\"")?
        .iter()
        .map(|(l, f)| {
            f.clone()
                .into_immutable_string()
                .map(|f| (l.to_string(), f.to_string()))
                .map_err(|_| format!("compare: objective {l} must name a function, e.g. \"f\""))
        })
        .collect::<Result<_, _>>()?;
    if objectives.is_empty() {
        return err("compare: `objectives` names no objective");
    }
    for (l, _) in &objectives {
        if l.is_empty() || !l.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return err(format!(
                "compare: objective label {l:?} must be letters, digits and _ (it names run directories)"
            ));
        }
    }
    let hand = m
        .get("hand")
        .and_then(|h| h.clone().try_cast::<HandRef>())
        .ok_or(
            "compare: `hand` must be a load_hand(...) (the best designs are cross-scored on it)",
        )?;
    let grasps = match m.get("grasps") {
        Some(g) => g
            .read_lock::<Array>()
            .ok_or("compare: `grasps` must be an array of grasp names")?
            .iter()
            .map(|x| x.to_string())
            .collect(),
        None => hand.model.grasps(),
    };
    for g in &grasps {
        if !hand.model.grasps().contains(g) {
            return err(format!(
                "compare: unknown grasp \"{g}\"; the hand has {}",
                hand.model.grasps().join(", ")
            ));
        }
    }
    let hand_design = match m.get("hand_design") {
        None => None,
        Some(f) => Some(
            f.clone()
                .into_immutable_string()
                .map_err(|_| "compare: `hand_design` must name a function fn(design, context)")?
                .to_string(),
        ),
    };
    Ok(Comparison {
        objectives,
        hand: hand.model.clone(),
        hand_file: hand.file.clone(),
        grasps,
        hand_design,
    })
}
