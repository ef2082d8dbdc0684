//! Stepping a world until rest: the tendon torques each step, the rest
//! test, divergence and a lost object.

use crate::contacts;
use crate::options::{MAX_UNBALANCED_FRACTION, MAX_UNBALANCED_N, SimOptions};
use crate::world::World;
use rapier3d_f64::prelude::*;
use serde::{Deserialize, Serialize};

/// How a phase ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SimStatus {
    /// At rest within the time limit.
    Settled,
    /// Still moving at the time limit.
    NotSettled,
    /// A non-finite state, or bodies flying apart.
    Diverged,
    /// A link (or the palm) starts inside the object (opening it was not enough).
    StartPenetration,
    /// At its end (at rest or at the time limit) a contact is more than
    /// 1 mm inside the object: the engine did not hold the contact, its
    /// numbers are not the grasp's.
    Penetrating,
    /// The object left the hand (more than 0.5 m away).
    Lost,
    /// At rest (its momentum balanced), but the contact forces read from
    /// the engine do not balance the free object: more than 5 % of their
    /// sum and 1 mN left over. They are not the forces holding it, nor is
    /// the Q_eps made from them (seen with `--multibody`).
    Unbalanced,
    /// At its end a joint is more than 0.01 rad past its limit
    /// (`MAX_LIMIT_VIOLATION`): the engine's joint limit gave way.
    PastLimits,
}

impl SimStatus {
    /// The name in JSON and tables.
    pub fn name(self) -> &'static str {
        match self {
            SimStatus::Settled => "settled",
            SimStatus::NotSettled => "not_settled",
            SimStatus::Diverged => "diverged",
            SimStatus::StartPenetration => "start_penetration",
            SimStatus::Penetrating => "penetrating",
            SimStatus::Lost => "lost",
            SimStatus::Unbalanced => "unbalanced",
            SimStatus::PastLimits => "past_limits",
        }
    }
}

/// The rest test: over the last `window_s` no joint moved more than
/// 10 mrad/s × the window, and the object neither more than 0.5 mm/s nor
/// turned more than 10 mrad/s (positions, not velocities: the contact
/// solver leaves velocities of a few cm/s that move nothing; the turn,
/// because a ball rolling in place keeps its centre), and the forces on
/// the object balance ([`balanced`]). Checked every `every_s` against the
/// state a window before.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rest {
    pub window_s: f64,
    pub every_s: f64,
}

/// A closing's rest test: 0.2 s windows, end to end.
pub(crate) const CLOSING_REST: Rest = Rest {
    window_s: 0.2,
    every_s: 0.2,
};

/// Step until rest, divergence or the time limit; returns the status and
/// the simulated time, with the closing's rest test. `origin`: where a
/// lost object (more than 0.5 m away) is measured from.
pub(crate) fn run(w: &mut World, opts: &SimOptions, origin: Vector) -> (SimStatus, f64) {
    run_until(w, opts, origin, CLOSING_REST, |_| false)
}

/// [`run`] with the rest test `rest`, stopping early (status `lost`, at
/// the time it happened) as soon as `gone` says the object has left where
/// it was to be measured (the resistance's 2 mm or 2°), checked every step.
pub(crate) fn run_until(
    w: &mut World,
    opts: &SimOptions,
    origin: Vector,
    rest: Rest,
    mut gone: impl FnMut(&World) -> bool,
) -> (SimStatus, f64) {
    let steps = (opts.max_time_s / opts.dt_s).ceil() as usize;
    let every = (rest.every_s / opts.dt_s).round().max(1.0) as usize;
    let window = (rest.window_s / opts.dt_s / every as f64).round().max(1.0) as usize * every;
    let scale = window as f64 * opts.dt_s / CLOSING_REST.window_s;
    // The states every `every` steps over the last window, oldest first.
    let mut kept = std::collections::VecDeque::from([Snapshot::of(w, 0)]);
    for step in 1..=steps {
        let check = step % every == 0;
        let v0 = w.world.bodies[w.object].linvel();
        advance(w);
        let t = step as f64 * opts.dt_s;
        let o = &w.world.bodies[w.object];
        let x = o.translation();
        if !(x.is_finite() && o.linvel().is_finite() && o.angvel().is_finite()) {
            return (SimStatus::Diverged, t);
        }
        if (x - origin).length() > 0.5 || gone(w) {
            return (SimStatus::Lost, t);
        }
        if !check {
            continue;
        }
        let now = Snapshot::of(w, step);
        if now.q.iter().any(|a| !a.is_finite()) {
            return (SimStatus::Diverged, t);
        }
        if kept[0].step + window == step {
            if now.rests_since(&kept[0], scale) && balanced(w, v0, opts.dt_s) {
                return (SimStatus::Settled, t);
            }
            kept.pop_front();
        }
        kept.push_back(now);
    }
    (SimStatus::NotSettled, steps as f64 * opts.dt_s)
}

/// The forces on the object balance: the net force over the last step
/// (from velocity `v0`) is below 1 % of its contact forces' sum of
/// magnitudes, or below 1 mN ([`MAX_UNBALANCED_FRACTION`]). A
/// pose can stay put over a window while the object turns back or starts
/// to slip; a fixed object always balances (the fixture carries it). The
/// force only: an object turning is left to the pose test's turn.
fn balanced(w: &World, v0: Vector, dt: f64) -> bool {
    let b = &w.world.bodies[w.object];
    let net = (b.linvel() - v0).length() * b.mass() / dt;
    if net <= MAX_UNBALANCED_N {
        return true;
    }
    !contacts::read(w, dt, 0.0).unbalanced(net, MAX_UNBALANCED_FRACTION)
}

/// The joint angles and the object's pose at one step (for the rest test).
struct Snapshot {
    q: Vec<f64>,
    x: Vector,
    r: Rotation,
    step: usize,
}

impl Snapshot {
    fn of(w: &World, step: usize) -> Self {
        let b = &w.world.bodies[w.object];
        Snapshot {
            q: angles(w),
            x: b.translation(),
            r: *b.rotation(),
            step,
        }
    }

    /// Moved less than the closing's limits × `scale` since `before`.
    fn rests_since(&self, before: &Snapshot, scale: f64) -> bool {
        let dq = self
            .q
            .iter()
            .zip(&before.q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let dx = (self.x - before.x).length();
        let turn = self.r.angle_between(before.r);
        dq < 2e-3 * scale && dx < 1e-4 * scale && turn < 2e-3 * scale
    }
}

/// One time step: the tendon torques on the two bodies of each joint, then
/// the engine.
pub(crate) fn advance(w: &mut World) {
    // Under a stroke the tensions follow the posture: this step's torques
    // from this step's angles.
    if let Some(t) = &w.tendons {
        let tau = t.torques(&angles(w));
        for (j, x) in w.joints.iter_mut().zip(tau) {
            j.torque = x;
        }
    }
    for j in &w.joints {
        w.world.bodies[j.child].reset_torques(true);
        w.world.bodies[j.parent].reset_torques(true);
    }
    for j in &w.joints {
        let axis_w = *w.world.bodies[j.child].rotation() * j.axis;
        w.world.bodies[j.child].add_torque(axis_w * j.torque, true);
        w.world.bodies[j.parent].add_torque(-axis_w * j.torque, true);
    }
    w.world.step_with_events(&crate::contacts::HardFinger, &());
}

/// Joint angles from the bodies' rotations (the engine's revolute angle).
pub(crate) fn angles(w: &World) -> Vec<f64> {
    w.joints
        .iter()
        .map(|j| {
            let r1 = *w.world.bodies[j.parent].rotation() * j.frame1;
            let r2 = *w.world.bodies[j.child].rotation() * j.frame2;
            let e = r1.inverse() * r2;
            let a = e.x.clamp(-1.0, 1.0).asin() * 2.0;
            if r1.dot(r2) < 0.0 { -a } else { a }
        })
        .collect()
}
