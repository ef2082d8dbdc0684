//! Another engine's closing, scored as handopt scores its own.
//!
//! `scripts/mujoco/close.py` runs the two-phase closing of an exported
//! model in MuJoCo and prints its phases in the contract below; here its
//! contacts get the same force-weighted wrench space, Q_eps and held
//! verdict as a rapier closing ([`crate::simulate`]), so the two engines
//! differ only in what they simulated.

use crate::contacts::SimContact;
use crate::options::{HELD_DISTANCE_M, HELD_TURN_RAD};
use crate::statics;
use crate::step::SimStatus;
use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One phase as another engine reports it.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ForeignPhase {
    /// How it ended (`settled`, `not_settled`, `diverged` or `lost`).
    pub status: SimStatus,
    /// Simulated time (s).
    pub time_s: f64,
    /// Joint values at the end, by joint name (rad; m for a slide).
    pub posture_rad: BTreeMap<String, f64>,
    /// Distance of the object from its planned pose (m).
    pub object_displacement_m: f64,
    /// Its turn from the planned pose (rad).
    pub object_turn_rad: f64,
    /// The deepest contact (m, ≥ 0).
    pub max_penetration_m: f64,
    /// The contacts, merged per link (their `force` is not in the JSON).
    pub contacts: Vec<SimContact>,
}

/// A closing in another engine (`close.py`'s output).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ForeignClosing {
    /// Engine and version.
    pub engine: String,
    /// Its time step (s).
    pub timestep_s: f64,
    /// `closing`, and `release` when the closing rested.
    pub phases: BTreeMap<String, ForeignPhase>,
}

impl ForeignClosing {
    /// The last phase run: the release, else the closing.
    pub fn last(&self) -> Option<&ForeignPhase> {
        self.phases
            .get("release")
            .or_else(|| self.phases.get("closing"))
    }
}

/// What handopt makes of another engine's last phase.
#[derive(Clone, Debug, Serialize)]
pub struct ForeignScore {
    /// Q_eps of the force-weighted wrench space of its contacts.
    pub q_eps: f64,
    /// Q_eps of the unweighted one (> 0: force closure).
    pub q_eps_unweighted: f64,
    /// At rest within 2 mm and 2° of the planned pose, in force closure
    /// (as a rapier closing is judged).
    pub held: bool,
    /// Σ of the contacts' normal forces (N).
    pub summed_normal_force_n: f64,
}

/// Score another engine's last phase of `grasp` with the grasp's μ, cone
/// edges and torque scale.
pub fn score(
    hand: &TomlHand,
    grasp: &str,
    design: &Design,
    phase: &ForeignPhase,
) -> Result<ForeignScore, Error> {
    let gs = hand.grasp_system(grasp, design)?;
    // The JSON carries no force vector; the wrench space needs none.
    let contacts = &phase.contacts;
    let (q_eps, q_eps_unweighted) = statics::wrench_quality(&gs, contacts)?;
    let held = phase.status == SimStatus::Settled
        && phase.object_displacement_m <= HELD_DISTANCE_M
        && phase.object_turn_rad <= HELD_TURN_RAD
        && q_eps_unweighted > 0.0;
    Ok(ForeignScore {
        q_eps,
        q_eps_unweighted,
        held,
        // + 0.0: an empty sum is −0.
        summed_normal_force_n: contacts.iter().map(|c| c.normal_force).sum::<f64>() + 0.0,
    })
}
