//! Simulation settings: the protocol, the effort, the engine's settings and
//! their ranges. One check for every entry (command line, script map).

use handopt_core::Error;
use serde::{Deserialize, Serialize};

/// How a closing is run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// Phase 1 (`closing`): the object held at its planned pose while the
    /// hand closes until it rests; phase 2 (`release`): the object freed
    /// and run until rest. `held`: it stays within 2 mm and 2° of its pose.
    #[default]
    TwoPhase,
    /// Phase 1 alone: the forces the hand closes with on a fixed object.
    Fixed,
    /// One phase with the object free from the start (the protocol of
    /// handopt before the two-phase closing): the fingers push the object
    /// along until they balance.
    Free,
}

impl Protocol {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::TwoPhase => "two_phase",
            Protocol::Fixed => "fixed",
            Protocol::Free => "free",
        }
    }
}

/// The physics engine a closing runs in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EngineKind {
    /// rapier3d (f64), in process: the default.
    #[default]
    Rapier,
    /// MuJoCo, from the PyPI wheel, in a worker process (`mujoco.rs`).
    Mujoco,
}

impl EngineKind {
    /// The name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Rapier => "rapier",
            EngineKind::Mujoco => "mujoco",
        }
    }
}

/// Simulation settings (a script's options map uses these names; unknown
/// keys are refused).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimOptions {
    /// Force of every tendon (N): equal effort as equal force (the default).
    pub tendon_force_n: f64,
    /// Equal effort as equal stroke instead: every actuator pulls its tendon
    /// by this much (m), through the tendon's series stiffness (the article's
    /// actuator displacement; `effort.rs`). Exclusive with `tendon_force_n`.
    pub stroke_m: Option<f64>,
    /// A hand coupled by mimic joints (no tendons): the torque each driver's
    /// servo pushes with at the grasp posture (N·m), its equal effort.
    pub drive_torque_nm: f64,
    /// Gravity (−9.81 m/s² along world −z, the palm's normal) on the object
    /// once it is free.
    pub gravity: bool,
    /// After the release, gravity along +x, −x, +y, −y, +z, −z in turn,
    /// each until rest (two-phase protocol only).
    pub shake: bool,
    /// How far each tendon-driven joint starts opened from the grasp posture (rad).
    pub open_rad: f64,
    /// Time limit of each phase (s).
    pub max_time_s: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Solver iterations (substeps) per time step.
    pub iterations: usize,
    /// Contact stiffness as the engine's contact natural frequency (Hz),
    /// the same against fixed and moving bodies.
    pub contact_hz: f64,
    /// Joint damping τ_d (N·m·s/rad).
    pub damping_nms_per_rad: f64,
    /// The protocol.
    pub protocol: Protocol,
    /// Multibody (reduced-coordinate) joints instead of impulse joints.
    pub multibody: bool,
    /// After the release, the disturbance resistance: a ramped wrench on
    /// the object along each direction (two-phase protocol only).
    pub resist: bool,
    /// Directions beyond the 12 axis ones, spread on the 6-D sphere.
    pub resist_directions: usize,
    /// Seed of the extra directions.
    pub resist_seed: u64,
    /// Rate each trial load is ramped in at before it is held (N/s; N of
    /// ρ-scaled torque for torques).
    pub resist_rate_n_per_s: f64,
    /// The load's cap (N).
    pub resist_cap_n: f64,
    /// The physics engine.
    pub engine: EngineKind,
    /// MuJoCo's solver iterations per step (its `<option iterations>`;
    /// its Newton solver stops earlier at its tolerance).
    pub mujoco_iterations: usize,
    /// MuJoCo's no-slip iterations per step (its `<option
    /// noslip_iterations>`): without them its friction creeps.
    pub mujoco_noslip_iterations: usize,
    /// The Python that runs MuJoCo (`engine = mujoco`); unset: see
    /// `mujoco::python`.
    pub python: Option<std::path::PathBuf>,
    /// Record each phase's frames (closing, release; at most
    /// `MAX_FRAMES` each) for playback (`handopt view --sim`).
    pub trajectory: bool,
}

/// The most extra resistance directions accepted.
pub const MAX_RESIST_DIRECTIONS: usize = 10_000;

/// The largest tendon force accepted (N): 100 N on a 9 mm pulley is 0.9 N·m
/// at a finger joint, past what the prosthetic and robotic hands handopt
/// designs apply; the tunnelling test runs at this force.
pub const MAX_TENDON_FORCE_N: f64 = 200.0;

/// The most time steps a phase may take: ten times the default's
/// (10 s at 1 ms); at about 0.1–1 ms of CPU a step, minutes at most.
pub const MAX_STEPS_PER_PHASE: f64 = 1e5;

/// The largest stroke accepted (m): 10 cm of tendon, past any finger's
/// travel (a 9 mm pulley over 1.5 rad runs 13.5 mm).
pub const MAX_STROKE_M: f64 = 0.1;

/// An object still within this distance of its phase-1 place is held (m).
pub const HELD_DISTANCE_M: f64 = 2e-3;
/// … and within this turn (rad): 2°.
pub const HELD_TURN_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// A closing whose contacts penetrate deeper than this at rest is reported
/// as `penetrating`, never with its numbers as if valid (m).
pub const MAX_REST_PENETRATION_M: f64 = 1e-3;
/// A phase whose joints end more than this past their limits (rad, or m
/// for a slide) is reported as `past_limits`: the engine's limit gave way
/// (found by the hostile round: 1 m pulleys, 10 N·m per joint, put the
/// Table IV thumb_dip 1.3 rad past its limit), its numbers not the hand's.
/// The limits hold to 1e-4 rad on the bundled hand.
pub const MAX_LIMIT_VIOLATION: f64 = 0.01;
/// A free object is at rest only if the forces on it balance: the net force
/// (its momentum change over a step, over the step) is below this fraction
/// of its contact forces' sum of magnitudes, or below [`MAX_UNBALANCED_N`].
/// Measured on the bundled hand: the Table III design's power cylinder
/// stayed within 0.1 mm over a 0.2 s window while 3.6 % of its contact
/// forces were accelerating it out of the hand (0.44 m/s²); released grasps
/// at rest leave ≤ 0.04 % (default design) and ≤ 0.72 % (the four named
/// designs).
pub const MAX_UNBALANCED_FRACTION: f64 = 0.01;
/// See [`MAX_UNBALANCED_FRACTION`] (N).
pub const MAX_UNBALANCED_N: f64 = 1e-3;
/// A phase at rest (its momentum balanced) whose contact forces, as read
/// from the engine, leave more than this fraction of their summed
/// magnitudes (and more than [`MAX_UNBALANCED_N`]) unbalanced on the free
/// object is `unbalanced`: the reading is not the forces holding it.
/// Measured: with impulse joints the reading is off by up to 1.7 % (the
/// torque design's cylinder at 20 N, a contact at its friction limit: the
/// step's friction is read from its last substep), with `--multibody` by
/// 23 % (the power grasp) under the engine's own multi-point manifolds, by
/// 8e-6 N under the hard finger (one solver point per contact).
pub const MAX_READING_IMBALANCE: f64 = 0.05;

/// The default rate each resistance trial load is ramped in at (N/s); the
/// load is then held until rest, and halving the rate changes the bundled
/// hand's minimum by less than 3 % (docs/physics.md, "Disturbance resistance").
pub const RESIST_RATE_N_PER_S: f64 = 10.0;
/// The default cap of the resistance load (N): twice the largest tendon force.
pub const RESIST_CAP_N: f64 = 20.0;

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            tendon_force_n: 10.0,
            stroke_m: None,
            drive_torque_nm: DRIVE_TORQUE_NM,
            gravity: false,
            shake: false,
            open_rad: 0.3,
            max_time_s: 10.0,
            dt_s: 1e-3,
            iterations: 32,
            contact_hz: 3000.0,
            damping_nms_per_rad: 2e-3,
            protocol: Protocol::TwoPhase,
            multibody: false,
            resist: false,
            resist_directions: 0,
            resist_seed: 1,
            resist_rate_n_per_s: RESIST_RATE_N_PER_S,
            resist_cap_n: RESIST_CAP_N,
            engine: EngineKind::Rapier,
            mujoco_iterations: 100,
            mujoco_noslip_iterations: 10,
            python: None,
            trajectory: false,
        }
    }
}

/// A numeric setting's range: (its field, the value, lower bound
/// (excluded), upper bound (included), what is expected).
type Range = (&'static str, fn(&SimOptions) -> f64, f64, f64, &'static str);

/// The default drive torque of a coupled hand (N·m): at the Inspire RH56's
/// fingertips (≈ 6 cm from the driver joints) ≈ 3 N, the contact forces
/// the bundled hand closes with at 10 N per tendon.
pub const DRIVE_TORQUE_NM: f64 = 0.2;

const RANGES: [Range; 9] = [
    (
        "tendon_force_n",
        |o| o.tendon_force_n,
        0.0,
        MAX_TENDON_FORCE_N,
        "a tendon force in N, > 0 and ≤ 200",
    ),
    (
        "drive_torque_nm",
        |o| o.drive_torque_nm,
        0.0,
        10.0,
        "a drive torque in N·m, > 0 and ≤ 10",
    ),
    (
        "open_rad",
        |o| o.open_rad,
        // Excluded: 0 (and −0) pass, −5e-13 does not.
        -f64::MIN_POSITIVE,
        1.5,
        "an opening angle in rad, 0 to 1.5",
    ),
    (
        "max_time_s",
        |o| o.max_time_s,
        0.0,
        60.0,
        "a time limit in s, > 0 and ≤ 60",
    ),
    (
        "dt_s",
        |o| o.dt_s,
        0.0,
        0.01,
        "a time step in s, > 0 and ≤ 0.01",
    ),
    (
        "contact_hz",
        |o| o.contact_hz,
        0.0,
        1e5,
        "a contact natural frequency in Hz, > 0 and ≤ 100000",
    ),
    (
        "damping_nms_per_rad",
        |o| o.damping_nms_per_rad,
        0.0,
        10.0,
        "a joint damping in N·m·s/rad, > 0 and ≤ 10",
    ),
    (
        "resist_rate_n_per_s",
        |o| o.resist_rate_n_per_s,
        0.0,
        1e4,
        "a load ramp rate in N/s, > 0 and ≤ 10000",
    ),
    (
        "resist_cap_n",
        |o| o.resist_cap_n,
        0.0,
        1e4,
        "a load cap in N, > 0 and ≤ 10000",
    ),
];

impl SimOptions {
    /// Every setting within its range, or an error naming the setting by
    /// its field ([`Error::setting`]) and the range.
    pub fn check(&self) -> Result<(), Error> {
        let bad = |key: &str, message: String| Error::setting(key, message);
        for (key, value, lo, hi, what) in RANGES {
            let x = value(self);
            if !(x.is_finite() && x > lo && x <= hi) {
                return Err(bad(key, format!("{what}, got {}", handopt_core::short(x))));
            }
        }
        if let Some(m) = self.stroke_m {
            if !(m.is_finite() && m > 0.0 && m <= MAX_STROKE_M) {
                let got = handopt_core::short(m);
                let message = format!("a tendon stroke in m, > 0 and ≤ {MAX_STROKE_M}, got {got}");
                return Err(bad("stroke_m", message));
            }
        }
        // A bound on the steps of a phase: dt 1e-6 took 111 s, 1e-9 never
        // answered, 5e-324 saturated the step count.
        let steps = self.max_time_s / self.dt_s;
        if steps > MAX_STEPS_PER_PHASE {
            let message = format!(
                "a time step giving at most {MAX_STEPS_PER_PHASE:e} steps per phase (max_time_s / dt_s), got {} s for {} s: {} steps",
                handopt_core::short(self.dt_s),
                handopt_core::short(self.max_time_s),
                handopt_core::short(steps)
            );
            return Err(bad("dt_s", message));
        }
        if !(1..=1000).contains(&self.iterations) {
            let got = self.iterations;
            let message = format!("solver iterations per step, 1 to 1000, got {got}");
            return Err(bad("iterations", message));
        }
        if self.resist_directions > MAX_RESIST_DIRECTIONS {
            let got = self.resist_directions;
            let message = format!("1 to {MAX_RESIST_DIRECTIONS} extra directions, got {got}");
            return Err(bad("resist_directions", message));
        }
        let two_phase = |what: &str| {
            format!(
                "the two-phase protocol (the {what} follows the release), got protocol {}",
                self.protocol.name()
            )
        };
        if self.resist_directions > 0 && !self.resist {
            let message = "resist (the extra directions are the resistance load's)".to_string();
            return Err(bad("resist_directions", message));
        }
        if self.gravity && self.protocol == Protocol::Fixed {
            let message = "a protocol that frees the object (two_phase or free): the fixed protocol holds it, gravity would never act, got protocol fixed".to_string();
            return Err(bad("gravity", message));
        }
        if self.resist && self.protocol != Protocol::TwoPhase {
            return Err(bad("resist", two_phase("load")));
        }
        if self.resist && self.resist_cap_n / self.resist_rate_n_per_s / self.dt_s > 1e8 {
            let message = format!(
                "a ramp that reaches its cap within 10^8 steps, got {} N/s to {} N at dt {} s",
                handopt_core::short(self.resist_rate_n_per_s),
                handopt_core::short(self.resist_cap_n),
                handopt_core::short(self.dt_s)
            );
            return Err(bad("resist_rate_n_per_s", message));
        }
        if self.shake && self.protocol != Protocol::TwoPhase {
            return Err(bad("shake", two_phase("shake")));
        }
        if self.engine == EngineKind::Mujoco {
            self.rapier_only()?;
        } else {
            self.mujoco_only()?;
        }
        if !(1..=1000).contains(&self.mujoco_iterations) {
            let message = format!(
                "MuJoCo solver iterations, 1 to 1000, got {}",
                self.mujoco_iterations
            );
            return Err(bad("mujoco_iterations", message));
        }
        if self.mujoco_noslip_iterations > 1000 {
            let message = format!(
                "MuJoCo no-slip iterations, 0 to 1000, got {}",
                self.mujoco_noslip_iterations
            );
            return Err(bad("mujoco_noslip_iterations", message));
        }
        Ok(())
    }

    /// rapier has none of MuJoCo's solver settings: a value other than the
    /// default is refused, never ignored.
    fn mujoco_only(&self) -> Result<(), Error> {
        let d = SimOptions::default();
        for (key, got, default) in [
            (
                "mujoco_iterations",
                self.mujoco_iterations,
                d.mujoco_iterations,
            ),
            (
                "mujoco_noslip_iterations",
                self.mujoco_noslip_iterations,
                d.mujoco_noslip_iterations,
            ),
        ] {
            if got != default {
                return Err(Error::setting(
                    key,
                    format!(
                        "{default} with engine rapier (MuJoCo's own setting: --engine mujoco), got {got}"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// MuJoCo has none of rapier's own settings: a value other than the
    /// default is refused, never ignored (MuJoCo's contacts are the
    /// export's: `solref` 2 dt, docs/physics.md, "MuJoCo").
    fn rapier_only(&self) -> Result<(), Error> {
        let d = SimOptions::default();
        let what = |key: &str, default: String, got: String| {
            Error::setting(
                key,
                format!(
                    "{default} with engine mujoco (rapier's own setting; MuJoCo's contacts and solver are the exported model's), got {got}"
                ),
            )
        };
        if self.multibody {
            return Err(what("multibody", "off".into(), "on".into()));
        }
        if self.contact_hz != d.contact_hz {
            let (default, got) = (d.contact_hz, self.contact_hz);
            return Err(what(
                "contact_hz",
                format!("{default}"),
                handopt_core::short(got),
            ));
        }
        if self.iterations != d.iterations {
            let (default, got) = (d.iterations, self.iterations);
            return Err(what("iterations", format!("{default}"), got.to_string()));
        }
        Ok(())
    }

    /// From a script's options map (the names of the fields), checked.
    pub fn from_json(v: &serde_json::Value) -> Result<Self, Error> {
        // serde's message names an unknown key (and every key known) but
        // not the key of a value of the wrong type: the first key that
        // fails on its own is named.
        let named = |e: serde_json::Error| {
            let culprit = v.as_object().and_then(|m| {
                m.iter()
                    .find(|&(k, x)| {
                        serde_json::from_value::<SimOptions>(serde_json::json!({ k: x })).is_err()
                    })
                    .map(|(k, _)| k.clone())
            });
            let key = culprit.unwrap_or_default();
            // A script's NaN or infinity reaches JSON as null.
            let message = if v.get(&key).is_some_and(|x| x.is_null()) {
                "a finite number, got NaN, an infinity or nothing (they all reach JSON as null)"
                    .to_string()
            } else {
                e.to_string()
            };
            Error::setting(key, message)
        };
        let o: SimOptions = serde_json::from_value(v.clone()).map_err(named)?;
        // Two definitions of equal effort: one or the other, never both.
        if v.get("stroke_m").is_some() && v.get("tendon_force_n").is_some() {
            return Err(Error::setting(
                "stroke_m",
                "a stroke or a tendon force (tendon_force_n), not both: they are two definitions of equal effort",
            ));
        }
        o.check()?;
        Ok(o)
    }
}
