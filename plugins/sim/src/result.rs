//! What a closing simulation reports: the result, its phases, the shake,
//! the resistance and the engine settings (the `handopt simulate --json`
//! contract).

use crate::contacts::SimContact;
use crate::options::Protocol;
use crate::resist::Resistance;
use crate::step::SimStatus;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;

/// One phase of a closing at its end.
#[derive(Clone, Debug, Serialize)]
pub struct Phase {
    /// How it ended.
    pub status: SimStatus,
    /// Simulated time of this phase (s).
    pub time_s: f64,
    /// How far the object is from its planned place (m).
    pub object_displacement_m: f64,
    /// How far it turned from its planned orientation (rad).
    pub object_turn_rad: f64,
    /// At rest (`settled`) within 2 mm and 2° of its planned pose: `held`
    /// when its contacts are also in force closure. Readers take this, not
    /// their own thresholds.
    pub in_place: bool,
    /// Contacts at the end.
    pub contacts: Vec<SimContact>,
    /// Each tendon's tension at the end (N): the force under equal force,
    /// k_a times the stroke left under a stroke.
    pub tendon_tension_n: Vec<f64>,
    /// The links whose contact force is locked: its line through the axes
    /// of every joint moving the link (lever < 5 %), so no actuation sets it
    /// — a phalanx's side wedged against the object, its force whatever
    /// the contact's compliance left (docs/physics.md, "Locked contacts").
    pub locked_links: Vec<String>,
    /// Contacts per link (joint name → count of force-bearing engine points).
    pub contacts_per_link: BTreeMap<String, usize>,
    /// The deepest force-bearing contact point inside the object (m).
    pub max_penetration_m: f64,
    /// The farthest a joint is past its limit (rad or m; 0 within them).
    pub max_limit_violation: f64,
    /// The widest gap a contact carries force across (m; 0 when every
    /// contact touches).
    pub max_gap_m: f64,
    /// Q_eps of the force-weighted grasp wrench space.
    pub q_eps: f64,
    /// Q_eps of the unweighted (unit normal force) grasp wrench space.
    pub q_eps_unweighted: f64,
    /// The contacts at rest resist every small wrench (`q_eps_unweighted` > 0).
    pub force_closure: bool,
    /// max_j |J_cᵀ f_c + R f_t − K(q + θ0)| (servos k(q* − q)) over joints
    /// off their limits (N·m).
    pub torque_balance_residual: f64,
    /// |Σ contact forces on the object| at rest (N; gravity included when
    /// on). In the closing phase the fixture carries it.
    pub object_force_residual: f64,
    /// Closing phase: the wrench the fixture holding the object carries,
    /// [fx, fy, fz] (N) and [mx, my, mz] about the object's centre (N·m):
    /// the part of the grip that does not balance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixture_force_n: Option<[f64; 3]>,
    /// See `fixture_force_n`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixture_moment_nm: Option<[f64; 3]>,
    /// Closing phase: the normal force of each contact (in `contacts`'
    /// order) that the quasi-static compliant model predicts for the same
    /// tendon forces at this posture (object held; negative: a pull).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_normal_forces: Option<Vec<f64>>,
    /// Closing phase: the friction (tangential force magnitude) of each
    /// contact in the same model (its contacts stick: K_c has a tangential
    /// stiffness), which may lie outside the friction cone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_tangential_forces: Option<Vec<f64>>,
    /// Joint angles at the end (rad), in the hand's joint order.
    pub posture_rad: Vec<f64>,
    /// With `trajectory`: the phase's frames, its end the last.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<Vec<crate::trajectory::Frame>>,
    /// The object's centre at the end (m, world).
    pub object_center_m: [f64; 3],
    /// Its rotation since the start of the closing at the end, a unit
    /// quaternion [w, i, j, k] in the world frame.
    pub object_rotation: [f64; 4],
}

/// One direction of the shake: gravity along it until rest.
#[derive(Clone, Debug, Serialize)]
pub struct ShakeStep {
    /// "+x", "−x", … (world axes).
    pub direction: String,
    /// How it ended.
    pub status: SimStatus,
    /// Distance and turn from the planned pose at its end (m, rad).
    pub object_displacement_m: f64,
    /// See `object_displacement_m`.
    pub object_turn_rad: f64,
    /// Settled within 2 mm and 2° of the planned pose.
    pub held: bool,
}

/// The engine settings a result was computed with.
#[derive(Clone, Debug, Serialize)]
pub struct Settings {
    /// The engine and its version (`rapier3d-f64 0.36.1`, `mujoco 3.3.7`).
    pub engine: String,
    /// Time step (s).
    pub dt_s: f64,
    /// The contact model the engine realised (docs/physics.md, "The
    /// contact model").
    pub contact_model: &'static str,
    /// rapier: contact natural frequency (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_hz: Option<f64>,
    /// rapier: solver iterations (substeps) per step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// MuJoCo: the model's solver settings, as MuJoCo compiled them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mujoco: Option<crate::mujoco::MujocoSettings>,
}

/// What "equal effort" was for a closing, and its value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EffortUsed {
    /// `tendon_force`, `stroke`, or `drive_torque` (a hand coupled by
    /// mimic joints, driven by servos at its driver joints).
    pub effort: &'static str,
    /// The tendon force used (N), under equal force.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tendon_force_n: Option<f64>,
    /// The stroke used (m), under equal stroke.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stroke_m: Option<f64>,
    /// Each driver's torque at the grasp posture (N·m), under equal drive torque.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drive_torque_nm: Option<f64>,
}

impl EffortUsed {
    /// As a reader says it: "10 N per tendon", "a 6.5 mm stroke", "0.2 N·m per driver".
    pub fn describe(&self) -> String {
        Self::phrase(self.tendon_force_n, self.stroke_m, self.drive_torque_nm)
    }

    /// [`describe`](Self::describe) from the parts (a result read back from
    /// its JSON, or the options before a run): a drive torque first, then
    /// a stroke, else the tendon force.
    pub fn phrase(
        tendon_force_n: Option<f64>,
        stroke_m: Option<f64>,
        drive_torque_nm: Option<f64>,
    ) -> String {
        match (tendon_force_n, stroke_m, drive_torque_nm) {
            (_, _, Some(t)) => format!("{t} N·m per driver"),
            (_, Some(m), _) => format!("a {} mm stroke", m * 1e3),
            (f, ..) => format!("{} N per tendon", f.unwrap_or(0.0)),
        }
    }
}

/// The result of one closing simulation.
#[derive(Clone, Debug, Serialize)]
pub struct SimResult {
    /// The grasp.
    pub grasp: String,
    /// The protocol.
    pub protocol: Protocol,
    /// How it ended: the first phase that did not settle, else `settled`.
    pub status: SimStatus,
    /// Two-phase and free protocols: the object at rest within 2 mm and 2°
    /// of its planned pose after the release, its contacts in force closure
    /// (and, with `--shake`, within 2 mm and 2° after every shake
    /// direction). Always false with a fixed object.
    pub held: bool,
    /// Q_eps of the reported phase (the release; the closing with a fixed object).
    pub q_eps: f64,
    /// Phase 1 (the object held; the only phase of `free`, with the object free).
    pub closing: Phase,
    /// Phase 2: the object released (two-phase protocol).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub release: Option<Phase>,
    /// After the release, gravity along each axis in turn (`--shake`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shake: Option<Vec<ShakeStep>>,
    /// After the release, the disturbance resistance (`--resist`): absent
    /// when not asked, null (with `resist_reason`) when the grasp had no
    /// rested release to load.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resist: Option<Option<Resistance>>,
    /// Why `resist` is null.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resist_reason: Option<String>,
    /// What "equal effort" was, and its value.
    #[serde(flatten)]
    pub effort: EffortUsed,
    /// The hand's joints: the order of every phase's `posture_rad`.
    pub joints: Vec<String>,
    /// The grasp's friction coefficient μ (the engine's and the metrics').
    pub mu: f64,
    /// The opening the start posture used (rad; less than asked where a
    /// link would start inside the object).
    pub open_rad: f64,
    /// Engine settings.
    pub settings: Settings,
    /// Why it stopped early, when it did (e.g. the link starting inside the object).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl Phase {
    /// The object's rotation since the start and its centre at the end.
    pub fn object_motion(&self) -> (nalgebra::Matrix3<f64>, Vector3<f64>) {
        let [w, i, j, k] = self.object_rotation;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k));
        (
            q.to_rotation_matrix().into_inner(),
            Vector3::from(self.object_center_m),
        )
    }
}

impl SimResult {
    /// The last phase run (the release when there is one).
    pub fn last(&self) -> &Phase {
        self.release.as_ref().unwrap_or(&self.closing)
    }
}
