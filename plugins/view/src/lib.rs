//! # handopt-view
//!
//! One self-contained HTML file per view (`handopt view`): the hand as the
//! engine collides it, the object, the planned contacts with their normals,
//! friction cones and the compliant model's forces, the grasp wrench
//! space's force and torque hulls with Q_eps, and with a simulation its
//! closing and release played back frame by frame, its contact forces and
//! its resistance per direction. The page opens from disk, with no server
//! and no network: three.js (vendored from the npm registry, `assets/three`)
//! and the data are inlined.
//!
//! | module | what |
//! |---|---|
//! | `scene.rs` | the data of a view, built from the hand, the design and a simulation |
//! | `sim.rs` | reading `simulate --json` and checking it is of the hand |
//! | `page.rs` | the HTML: template, three.js, the viewer script, the data |

#![forbid(unsafe_code)]

pub mod page;
pub mod scene;
pub mod sim;

pub use page::{MAX_PAGE_BYTES, html};
pub use scene::{SCHEMA, View, build};

use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use handopt_sim::SimOptions;

/// Register the `view` hand tool (studies: a view of their validation).
pub fn register(registry: &mut handopt_core::Registry) {
    registry.add_hand_tool("view", view_tool);
}

/// The `view` hand tool: `grasp` empty for every grasp of the hand;
/// `opts` (each optional): `results`, the maps `simulate` returned for
/// this hand (their grasps shown simulated), `options`, the simulation
/// options their effort was (the model's forces at the same effort), and
/// `title`; returns `{ "html": … }`.
pub fn view_tool(
    file: &std::path::Path,
    grasp: &str,
    design: &Design,
    opts: &serde_json::Value,
) -> Result<serde_json::Value, Error> {
    let hand = TomlHand::load(file)?;
    if let Some(k) = opts.as_object().and_then(|m| {
        m.keys()
            .find(|k| !["results", "options", "title"].contains(&k.as_str()))
    }) {
        return Err(Error::setting(
            k.clone(),
            "one of results, options, title (the view's settings)",
        ));
    }
    let grasps = if grasp.is_empty() {
        hand.grasps()
    } else {
        vec![grasp.to_string()]
    };
    let sims = match opts.get("results") {
        Some(r) => {
            let doc = serde_json::json!({ "hand": hand.spec.name, "results": r });
            sim::from_value(&doc, &hand, "view: results")?
        }
        None => Vec::new(),
    };
    let sim_opts = match opts.get("options") {
        Some(v) => SimOptions::from_json(v)?,
        None => SimOptions::default(),
    };
    let title = opts
        .get("title")
        .and_then(|t| t.as_str())
        .unwrap_or(&hand.spec.name)
        .to_string();
    let v = build(&hand, design, &grasps, &sims, &sim_opts)?;
    Ok(serde_json::json!({ "html": html(&v, &title) }))
}
