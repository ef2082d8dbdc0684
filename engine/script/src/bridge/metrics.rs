//! `metric(...)`, the registry's design tools (`preload`) and hand tools (`simulate`).

use super::*;

/// `metric(…)` through the one registry, its design tools and its hand tools.
pub(super) fn module(registry: Arc<Registry>) -> Module {
    let mut t = Topic::default();
    add_design_tools(&mut t, &registry);
    add_hand_tools(&mut t, &registry);
    add_metric(&mut t, registry);
    t.into_module()
}

/// `metric(hand, grasp, id, design[, params])`.
fn add_metric(t: &mut Topic, registry: Arc<Registry>) {
    // Metrics.
    let metric =
        move |h: &HandRef, grasp: &str, id: &str, design: &Map, params: &Map| -> Rhai<f64> {
            let m = registry
                .metric(id)
                .map_err(|x| script_bug(format!("metric(\"{id}\"): {x}")))?;
            if !h.model.grasps().iter().any(|g| g == grasp) {
                return Err(script_bug(format!(
                    "metric(\"{id}\"): unknown grasp \"{grasp}\"; the hand has {}",
                    h.model.grasps().join(", ")
                )));
            }
            let d = design_of(design)?;
            let g = h
                .model
                .grasp_system(grasp, &d)
                .map_err(|x| format!("metric(\"{id}\") on grasp \"{grasp}\": {x}"))?;
            let mut p = g.params.clone();
            for (k, v) in params {
                let text = number(v)
                    .map(|x| x.to_string())
                    .unwrap_or_else(|| v.to_string());
                // The same for every design: a script bug, not a failed evaluation.
                p.set(k, &text, m.metric.keys())
                    .map_err(|x| script_bug(format!("metric(\"{id}\") parameter {k}: {x}")))?;
            }
            p.validate()
                .map_err(|x| script_bug(format!("metric(\"{id}\"): {x}")))?;
            let r = m
                .evaluate(&g, &p)
                .map_err(|x| format!("metric(\"{id}\") on grasp \"{grasp}\": {x}"))?;
            if r.status == handopt_core::MetricStatus::Refused {
                // Too large for every design alike: a 0 would be a silent
                // wrong answer, so the study stops with the reason.
                let why = r.reason().unwrap_or("");
                return Err(script_bug(format!(
                    "metric(\"{id}\") on grasp \"{grasp}\" refused: {why}"
                )));
            }
            // A non-finite value is the registry's error above, never a number here.
            Ok(r.value)
        };
    let m2 = metric.clone();
    t.func(
        "metric",
        move |h: &mut HandRef, g: &str, id: &str, d: Map| -> Rhai<f64> {
            m2(h, g, id, &d, &Map::new())
        },
    );
    t.func(
        "metric",
        move |h: &mut HandRef, g: &str, id: &str, d: Map, p: Map| -> Rhai<f64> {
            metric(h, g, id, &d, &p)
        },
    );
}

/// A tool's error, its name in front once ("preload: step: …", never
/// "preload: preload: step: …" when the tool named itself already).
fn prefixed(tool: &str, e: impl std::fmt::Display) -> String {
    let m = e.to_string();
    if m.starts_with(&format!("{tool}:")) {
        m
    } else {
        format!("{tool}: {m}")
    }
}

/// The registry's design tools (`preload`, …): hand, design map, options map → a map.
fn add_design_tools(t: &mut Topic, registry: &Registry) {
    let tools: Vec<(String, handopt_core::GraspTool)> =
        registry.tools().map(|(n, t)| (n.clone(), *t)).collect();
    // Design tools (`preload`, …): hand, design map, options map → a map.
    for (name, tool) in tools {
        let n2 = name.clone();
        t.func(
            &name,
            move |h: &mut HandRef, design: Map, opts: Map| -> Rhai<Dynamic> {
                let d = design_of(&design)?;
                let grasps: Vec<String> = match opts.get("grasps") {
                    Some(g) => g
                        .read_lock::<Array>()
                        .ok_or_else(|| format!("{n2}: grasps must be an array of grasp names"))?
                        .iter()
                        .map(|x| x.to_string())
                        .collect(),
                    None => h.model.grasps(),
                };
                let systems = grasps
                    .iter()
                    .map(|g| h.model.grasp_system(g, &d))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|x| prefixed(&n2, x))?;
                let json = to_json(&Dynamic::from_map(opts));
                let r = tool(&systems, &json).map_err(|x| prefixed(&n2, x))?;
                Ok(from_json(&r))
            },
        );
    }
}

/// Hand tools (`simulate`, …): hand, grasp, design map, options map → a
/// map; with an array of grasps, the grasps in parallel → an array of maps
/// in the same order; with an array of grasps and an array of designs,
/// every (design, grasp) in one parallel pool → per design the array of
/// its grasps' maps.
fn add_hand_tools(t: &mut Topic, registry: &Registry) {
    let hand_tools: Vec<(String, handopt_core::HandTool)> = registry
        .hand_tools()
        .map(|(n, t)| (n.clone(), *t))
        .collect();
    for (name, tool) in hand_tools {
        let n2 = name.clone();
        t.func(
            &name,
            move |h: &mut HandRef, g: &str, design: Map, opts: Map| -> Rhai<Dynamic> {
                let d = design_of(&design)?;
                let json = to_json(&Dynamic::from_map(opts));
                let r = tool(&h.file, g, &d, &json).map_err(|x| prefixed(&n2, x))?;
                Ok(from_json(&r))
            },
        );
        let n3 = name.clone();
        t.func(
            &name,
            move |h: &mut HandRef, gs: Array, design: Map, opts: Map| -> Rhai<Array> {
                let mut per = pool(&n3, tool, h, &gs, vec![design], opts)?;
                Ok(per.pop().unwrap_or_default())
            },
        );
        let n4 = name.clone();
        t.func(
            &name,
            move |h: &mut HandRef, gs: Array, designs: Array, opts: Map| -> Rhai<Array> {
                let maps = designs
                    .into_iter()
                    .map(|d| {
                        d.try_cast::<Map>()
                            .ok_or_else(|| format!("{n4}: each design is a map"))
                    })
                    .collect::<Result<Vec<Map>, _>>()?;
                let per = pool(&n4, tool, h, &gs, maps, opts)?;
                Ok(per.into_iter().map(Dynamic::from_array).collect())
            },
        );
    }
}

/// Every (design, grasp) of a hand tool in one parallel pool; per design,
/// its grasps' maps in order.
fn pool(
    name: &str,
    tool: handopt_core::HandTool,
    h: &HandRef,
    gs: &Array,
    designs: Vec<Map>,
    opts: Map,
) -> Rhai<Vec<Array>> {
    use rayon::prelude::*;
    let json = to_json(&Dynamic::from_map(opts));
    let names = gs
        .iter()
        .map(|g| {
            g.clone()
                .into_string()
                .map_err(|_| format!("{name}: grasp names are strings"))
        })
        .collect::<Result<Vec<String>, _>>()?;
    let designs = designs
        .iter()
        .map(design_of)
        .collect::<Result<Vec<_>, _>>()?;
    let jobs: Vec<(usize, &String)> = (0..designs.len())
        .flat_map(|d| names.iter().map(move |g| (d, g)))
        .collect();
    let rs = jobs
        .par_iter()
        .map(|&(d, g)| tool(&h.file, g, &designs[d], &json).map_err(|x| prefixed(name, x)))
        .collect::<Result<Vec<_>, _>>()?;
    if names.is_empty() {
        return Ok(vec![Array::new(); designs.len()]);
    }
    Ok(rs
        .chunks(names.len())
        .map(|c| c.iter().map(from_json).collect())
        .collect())
}
