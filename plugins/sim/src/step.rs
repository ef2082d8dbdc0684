//! Stepping a world until rest, in any engine: the rest test, the force
//! balance, divergence and a lost object.

use crate::engine::{Ended, Engine, Watch, turn};
use crate::options::{MAX_UNBALANCED_FRACTION, MAX_UNBALANCED_N, SimOptions};
use crate::trajectory::Recorder;
use handopt_core::Error;
use nalgebra::Vector3;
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
pub(crate) fn run<E: Engine>(
    w: &mut E,
    opts: &SimOptions,
    origin: Vector3<f64>,
) -> Result<(SimStatus, f64), Error> {
    run_until(w, opts, Watch::lost_from(origin), CLOSING_REST, None)
}

/// [`run`], recording the phase's frames (the `trajectory` setting).
pub(crate) fn run_recorded<E: Engine>(
    w: &mut E,
    opts: &SimOptions,
    origin: Vector3<f64>,
    rec: Option<&mut Recorder>,
) -> Result<(SimStatus, f64), Error> {
    run_until(w, opts, Watch::lost_from(origin), CLOSING_REST, rec)
}

/// [`run`] with the rest test `rest`, stopping early (status `lost`, at
/// the time it happened) as soon as the object is lost or has left what
/// `watch` watches (the resistance's 2 mm or 2°), checked every step;
/// with `rec`, a frame every so many steps (the runs of steps end on them
/// too, which changes nothing the engine computes).
pub(crate) fn run_until<E: Engine>(
    w: &mut E,
    opts: &SimOptions,
    watch: Watch,
    rest: Rest,
    mut rec: Option<&mut Recorder>,
) -> Result<(SimStatus, f64), Error> {
    let steps = (opts.max_time_s / opts.dt_s).ceil() as usize;
    let every = (rest.every_s / opts.dt_s).round().max(1.0) as usize;
    let window = (rest.window_s / opts.dt_s / every as f64).round().max(1.0) as usize * every;
    let scale = window as f64 * opts.dt_s / CLOSING_REST.window_s;
    // The states every `every` steps over the last window, oldest first.
    let mut kept = std::collections::VecDeque::from([Snapshot::of(w, 0)]);
    let mut step = 0;
    if let Some(r) = rec.as_deref_mut() {
        r.at(w, 0)?;
    }
    while step < steps {
        // Runs end on the checks (multiples of `every`), the frames and the last step.
        let to_frame = rec.as_deref().map_or(usize::MAX, |r| r.steps_to_next(step));
        let run = (every - step % every).min(steps - step).min(to_frame);
        let a = w.advance(run, None, &watch)?;
        step += a.steps;
        if let Some(r) = rec.as_deref_mut() {
            r.at(w, step)?;
        }
        let t = step as f64 * opts.dt_s;
        match a.ended {
            Ended::Diverged => return Ok((SimStatus::Diverged, t)),
            Ended::Lost | Ended::Left => return Ok((SimStatus::Lost, t)),
            Ended::Ran => {}
        }
        if step % every != 0 {
            continue;
        }
        let now = Snapshot::of(w, step);
        if now.q.iter().any(|a| !a.is_finite()) {
            return Ok((SimStatus::Diverged, t));
        }
        if kept[0].step + window == step {
            if now.rests_since(&kept[0], scale) && balanced(w, a.v_before, opts.dt_s)? {
                return Ok((SimStatus::Settled, t));
            }
            kept.pop_front();
        }
        kept.push_back(now);
    }
    Ok((SimStatus::NotSettled, steps as f64 * opts.dt_s))
}

/// The forces on the object balance: the net force over the last step
/// (from velocity `v0`) is below 1 % of its contact forces' sum of
/// magnitudes, or below 1 mN ([`MAX_UNBALANCED_FRACTION`]). A
/// pose can stay put over a window while the object turns back or starts
/// to slip; a fixed object always balances (the fixture carries it). The
/// force only: an object turning is left to the pose test's turn.
fn balanced<E: Engine>(w: &E, v0: Vector3<f64>, dt: f64) -> Result<bool, Error> {
    let net = (w.object().v - v0).norm() * w.mass() / dt;
    if net <= MAX_UNBALANCED_N {
        return Ok(true);
    }
    Ok(!w.read(0.0)?.unbalanced(net, MAX_UNBALANCED_FRACTION))
}

/// The joint angles and the object's pose at one step (for the rest test).
struct Snapshot {
    q: Vec<f64>,
    x: Vector3<f64>,
    r: [f64; 4],
    step: usize,
}

impl Snapshot {
    fn of<E: Engine>(w: &E, step: usize) -> Self {
        let o = w.object();
        Snapshot {
            q: w.angles(),
            x: o.x,
            r: o.r,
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
        let dx = (self.x - before.x).norm();
        let turn = turn(&self.r, &before.r);
        dq < 2e-3 * scale && dx < 1e-4 * scale && turn < 2e-3 * scale
    }
}
