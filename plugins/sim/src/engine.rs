//! What the protocol asks of a physics engine, and nothing more: step a
//! run of steps under an optional load ramp, watching the object; read the
//! state and the contacts; free the object; set gravity; fork.
//!
//! The protocol — the phases, the rest and force-balance tests, the
//! resistance's ramp, trials and bisection, "held" — is written once
//! against this trait (`step.rs`, `resist.rs`, `lib.rs`), and every engine
//! runs it: rapier in process (`rapier.rs`), MuJoCo in a worker process
//! (`mujoco.rs`). What an engine does per step is given to it as numbers
//! ([`LoadRamp`], [`Watch`]): a worker steps a run of steps without a
//! round trip per step, and has no threshold of its own.

use crate::contacts::ContactReading;
use handopt_core::Error;
use nalgebra::{UnitQuaternion, Vector3};

/// The object's state after a step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ObjectState {
    /// Centre (m, world).
    pub x: Vector3<f64>,
    /// Orientation (unit quaternion w, i, j, k) in the engine's own body
    /// frame: compare it only with the same engine's.
    pub r: [f64; 4],
    /// Linear velocity (m/s).
    pub v: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub w: Vector3<f64>,
}

impl ObjectState {
    /// Whether every number is finite.
    pub fn finite(&self) -> bool {
        self.x
            .iter()
            .chain(&self.v)
            .chain(&self.w)
            .all(|v| v.is_finite())
            && self.r.iter().all(|v| v.is_finite())
    }

    /// The orientation as a rotation.
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        let [w, i, j, k] = self.r;
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k))
    }
}

/// The angle between two orientations (rad): 2 acos |⟨a, b⟩|.
pub(crate) fn turn(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    2.0 * d.abs().min(1.0).acos()
}

/// The rotation from orientation `r0` (the same engine's) to `o`'s, a
/// unit quaternion [w, i, j, k] in the world frame.
pub(crate) fn rotation_since(o: &ObjectState, r0: [f64; 4]) -> [f64; 4] {
    let start = ObjectState { r: r0, ..*o }.rotation();
    let q = (o.rotation() * start.inverse()).into_inner();
    [q.w, q.i, q.j, q.k]
}

/// A load on the object rising along a ramp: at ramp step k the object
/// carries `min(k · per_step, until)` times the unit wrench (`force` at its
/// centre, N; `torque`, N·m). A run under a ramp stops after the step whose
/// load reached `until`. Without a ramp the last load stays applied.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LoadRamp {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    /// The ramp step before the run's first.
    pub k0: usize,
    /// The load added per step (N).
    pub per_step: f64,
    /// The load the ramp stops at (N).
    pub until: f64,
}

impl LoadRamp {
    /// The load at ramp step k (N).
    pub fn at(&self, k: usize) -> f64 {
        (k as f64 * self.per_step).min(self.until)
    }
}

/// What a run checks after every step: a non-finite object (diverged), the
/// object beyond `lost_m` of `origin` (lost), and with `leave`, the object
/// past `distance` or `turn` of its pose there (left).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Watch {
    pub origin: Vector3<f64>,
    pub lost_m: f64,
    pub leave: Option<Leave>,
}

/// See [`Watch`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Leave {
    pub x0: Vector3<f64>,
    pub r0: [f64; 4],
    /// (m)
    pub distance: f64,
    /// (rad)
    pub turn: f64,
}

impl Watch {
    /// The watch of a phase: lost past 0.5 m of `origin`.
    pub fn lost_from(origin: Vector3<f64>) -> Self {
        Watch {
            origin,
            lost_m: 0.5,
            leave: None,
        }
    }

    /// What ended the run at state `o`, if anything did.
    pub fn ended(&self, o: &ObjectState) -> Option<Ended> {
        if !o.finite() {
            return Some(Ended::Diverged);
        }
        if (o.x - self.origin).norm() > self.lost_m {
            return Some(Ended::Lost);
        }
        let l = self.leave.as_ref()?;
        ((o.x - l.x0).norm() > l.distance || turn(&o.r, &l.r0) > l.turn).then_some(Ended::Left)
    }
}

/// How a run of steps ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Ended {
    /// Every step asked ran (or the ramp reached its load).
    Ran,
    Diverged,
    Lost,
    Left,
}

/// A run's end.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Advanced {
    /// Steps run.
    pub steps: usize,
    pub ended: Ended,
    /// The ramp's load at the last step run (N; 0 without a ramp).
    pub load: f64,
    /// The object's velocity before the last step (for the force balance).
    pub v_before: Vector3<f64>,
}

/// A physics engine's world of one closing.
pub(crate) trait Engine: Sized + Send + Sync {
    /// Run up to `steps` steps (the tendon torques of each step from its
    /// posture), under `ramp` when given, stopping at what `watch` sees.
    fn advance(
        &mut self,
        steps: usize,
        ramp: Option<&LoadRamp>,
        watch: &Watch,
    ) -> Result<Advanced, Error>;
    /// The object now.
    fn object(&self) -> ObjectState;
    /// Its mass (kg).
    fn mass(&self) -> f64;
    /// The hand's joint values now, in the hand file's joint order (rad).
    fn angles(&self) -> Vec<f64>;
    /// Gravity now (m/s², world).
    fn gravity(&self) -> Vector3<f64>;
    /// Gravity along a unit direction, 9.81 m/s² (none: off).
    fn set_gravity(&mut self, dir: Option<Vector3<f64>>) -> Result<(), Error>;
    /// Free the object held at its planned pose, at rest.
    fn release(&mut self) -> Result<(), Error>;
    /// The link–object contacts now, merged per link.
    fn read(&self, mu: f64) -> Result<ContactReading, Error>;
    /// A copy to step on its own.
    fn fork(&self) -> Result<Self, Error>;
    /// Ready for loading: what an engine needs only while the hand closes
    /// is turned off (rapier's CCD).
    fn for_loading(&mut self) {}
}
