//! A phase's trajectory (the opt-in `trajectory` setting): the state every
//! few milliseconds of simulated time — posture, object pose, the engine's
//! contact forces, the fixture's wrench — for playback (`handopt view
//! --sim`). Recording reads the engine between runs of steps and changes
//! nothing it computes: a result with a trajectory is the result without
//! one, plus its frames (tested).

use crate::contacts::SimContact;
use crate::engine::{Engine, rotation_since, turn};
use handopt_core::Error;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The most frames a phase keeps: when a phase fills them, every other
/// frame goes and the interval doubles (a phase of any length plays back
/// in at most this many frames, evenly spaced).
pub const MAX_FRAMES: usize = 200;

/// The first interval between frames (s of simulated time).
const FIRST_INTERVAL_S: f64 = 0.01;

/// One frame of a phase.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    /// Simulated time since the phase began (s).
    pub t_s: f64,
    /// Joint angles (rad), in the result's `joints` order.
    pub posture_rad: Vec<f64>,
    /// The object's centre (m, world).
    pub object_center_m: [f64; 3],
    /// The object's rotation since the start of the closing, a unit
    /// quaternion [w, i, j, k] in the world frame.
    pub object_rotation: [f64; 4],
    /// Distance of the object from its planned place (m).
    pub object_displacement_m: f64,
    /// Its turn from its planned orientation (rad).
    pub object_turn_rad: f64,
    /// The engine's contacts, merged per link.
    pub contacts: Vec<FrameContact>,
    /// With the object held: the wrench its fixture carries, [fx, fy, fz]
    /// (N) and [mx, my, mz] about the object's centre (N·m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixture: Option<[f64; 6]>,
}

/// A link's contact in a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameContact {
    /// The joint moving the link ("palm" for the palm).
    pub link: String,
    /// The force-weighted contact point (m, world).
    pub p: [f64; 3],
    /// The force the link applies to the object (N, world).
    pub f: [f64; 3],
}

impl From<&SimContact> for FrameContact {
    fn from(c: &SimContact) -> Self {
        FrameContact {
            link: c.link.clone(),
            p: c.p,
            f: [c.force.x, c.force.y, c.force.z],
        }
    }
}

/// Records a phase's frames as it runs.
pub(crate) struct Recorder {
    dt: f64,
    /// Steps between frames.
    every: usize,
    /// The step of the next frame.
    next: usize,
    frames: Vec<Frame>,
    x0: Vector3<f64>,
    r0: [f64; 4],
    fixed: bool,
}

impl Recorder {
    /// A recorder of a phase stepped at `dt`, the object's planned pose
    /// (`x0`, `r0` in the engine's frame) and whether it is held.
    pub fn new(dt: f64, x0: Vector3<f64>, r0: [f64; 4], fixed: bool) -> Self {
        Recorder {
            dt,
            every: (FIRST_INTERVAL_S / dt).round().max(1.0) as usize,
            next: 0,
            frames: Vec::new(),
            x0,
            r0,
            fixed,
        }
    }

    /// Steps from `step` to the next frame (≥ 1).
    pub fn steps_to_next(&self, step: usize) -> usize {
        self.next.saturating_sub(step).max(1)
    }

    /// Record the state at `step` if a frame is due.
    pub fn at<E: Engine>(&mut self, w: &E, step: usize) -> Result<(), Error> {
        if step >= self.next {
            self.record(w, step)?;
        }
        Ok(())
    }

    /// The frames (at most [`MAX_FRAMES`]), the state at `step` (the
    /// phase's end) the last.
    pub fn finish<E: Engine>(mut self, w: &E, step: usize) -> Result<Vec<Frame>, Error> {
        let t = step as f64 * self.dt;
        if self.frames.last().is_none_or(|f| f.t_s != t) {
            self.record(w, step)?;
        }
        Ok(self.frames)
    }

    fn record<E: Engine>(&mut self, w: &E, step: usize) -> Result<(), Error> {
        let o = w.object();
        self.next = step + self.every;
        let posture_rad = w.angles();
        // A diverged state has nothing to show (and NaN has no JSON).
        if !o.finite() || posture_rad.iter().any(|a| !a.is_finite()) {
            return Ok(());
        }
        let reading = w.read(0.0)?;
        let contacts = reading.contacts.iter().map(FrameContact::from).collect();
        let fixture = self
            .fixed
            .then(|| crate::statics::fixture_wrench(&reading.contacts, &o.x));
        self.frames.push(Frame {
            t_s: step as f64 * self.dt,
            posture_rad,
            object_center_m: [o.x.x, o.x.y, o.x.z],
            object_rotation: rotation_since(&o, self.r0),
            object_displacement_m: (o.x - self.x0).norm(),
            object_turn_rad: turn(&o.r, &self.r0),
            contacts,
            fixture,
        });
        if self.frames.len() >= MAX_FRAMES {
            // Keep the even frames (the first among them); the next is due
            // one doubled interval after the last kept.
            let mut k = 0;
            self.frames.retain(|_| {
                k += 1;
                k % 2 == 1
            });
            self.every *= 2;
            let t = self.frames.last().map_or(0.0, |f| f.t_s);
            self.next = (t / self.dt).round() as usize + self.every;
        }
        Ok(())
    }
}
