//! Simulated disturbance resistance: from the released grasp at
//! rest, the largest external wrench along each of a set of directions
//! under which the object comes to rest within 2 mm and 2° of its rested
//! pose. What Q_eps promises ("the largest perturbation wrench the grasp
//! can resist in any direction"), measured in the engine.
//!
//! A direction is a unit 6-vector `[f; m/ρ]` (ρ the grasp's torque scale,
//! as Q_eps uses): the wrench at load s is the force s f (N) at the
//! object's centre and the torque s ρ (m/ρ) (N·m).
//!
//! Quasi-static by construction: each trial load is ramped in at the rate
//! and then *held until the hand and object rest* (the rest test over
//! 0.05 s windows, at the closing's rates of motion), so the answer does
//! not follow the rate. A continuous ramp did: the hand yields through its
//! joint damping with a time constant of a few tenths of a second, so the
//! object reached 2 mm later than the load that moves it there, and
//! halving the rate lowered the minimum by 12–30 % (measured on the
//! bundled hand; docs/physics.md, "Disturbance resistance"). The resisted load is
//! found by bisection between a load held and one not held, to 1 % of the
//! load (or 10⁻⁴ of the cap, where that is coarser).
//!
//! Every trial of a direction follows one ramp: the load rises by
//! `rate · dt` a step from the rested world, and a trial at load s is that
//! ramp up to s, then held. The ramp is run once, to the cap or until it
//! loses the object, and its state is kept every few steps; a trial starts
//! from the kept state just below its load. Only the holds are simulated
//! anew (the ramps were half of all simulated time).
//!
//! Directions run in parallel, each direction's trials one after another
//! on copies of its ramp's states, so the results do not depend on the
//! threads.

use crate::contacts;
use crate::engine::{Ended, Engine, Leave, LoadRamp, ObjectState, Watch};
use crate::options::{HELD_DISTANCE_M, HELD_TURN_RAD, SimOptions};
use crate::step::{self, Rest, SimStatus};
use handopt_core::Error;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// The 12 axis directions: ±x, ±y, ±z forces, then ±x, ±y, ±z torques.
pub const AXIS_DIRECTIONS: usize = 12;

/// Relative resolution of the bisection on the load.
pub const RESIST_TOLERANCE: f64 = 0.01;

/// The smallest load told apart from nothing, as a fraction of the cap
/// (2 mN at the default 20 N): a direction not held at it resists
/// nothing, and loads are resolved to it where 1 % of them is finer.
pub const RESIST_FLOOR: f64 = 1e-4;

/// The rest test under a held load: 0.05 s windows (a quarter of the
/// closing's, at the same rates of motion), checked every 10 ms. Measured
/// on the bundled hand: checking 0.1 s windows every 10 ms rather than at
/// their ends gave the same numbers to the bit in 13 % less simulated
/// time; 0.05 s windows against 0.1 s, the same minima, means within
/// 0.5 %, 8–15 % less (docs/physics.md, "Disturbance resistance").
pub(crate) const RESIST_REST: Rest = Rest {
    window_s: 0.05,
    every_s: 0.01,
};

/// How one direction's search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RampEnd {
    /// Bracketed: `resisted` held, 1 % more (or 10⁻⁴ of the cap more,
    /// where that is coarser) did not.
    Bracketed,
    /// The cap itself was held: `resisted` is a lower bound.
    Capped,
    /// Not even the floor (10⁻⁴ of the cap) was held.
    Nothing,
    /// The state became non-finite in a trial.
    Diverged,
}

/// What ended a direction's load: what its number measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    /// A contact reached its friction limit: under the largest load held
    /// (or, when not even the floor was held, as the object left) some
    /// contact was at μ f_n. The grip's strength.
    Slip,
    /// The object yielded or turned past 2 mm / 2° with every contact
    /// inside its friction cone: the hand's and contacts' compliance, not
    /// a slip.
    Compliance,
    /// The cap itself was held: the number is a lower bound.
    Cap,
    /// The engine's state became non-finite: nothing measured.
    Diverged,
}

/// One direction's measurement.
#[derive(Clone, Debug, Serialize)]
pub struct ResistDirection {
    /// The unit wrench direction `[fx, fy, fz, mx/ρ, my/ρ, mz/ρ]`.
    pub wrench: [f64; 6],
    /// The largest load held (N; for the torque part, N of ρ-scaled torque).
    pub resisted: f64,
    /// The smallest load not held (N; the cap when capped).
    pub failed_at: f64,
    /// The cap was held: `resisted` is a lower bound.
    pub capped: bool,
    /// How the search ended.
    pub end: RampEnd,
    /// What ended the load (what `resisted` measures).
    pub limit: Limit,
    /// The links whose contacts were at their friction limit under the
    /// largest load held and not at rest (else all at the limit under it):
    /// where the slip that loses the grasp begins.
    pub first_slip: Vec<String>,
    /// The deepest contact penetration at rest under a held load (m).
    pub max_penetration_m: f64,
    /// Trials (load levels) run.
    pub trials: usize,
    /// Simulated time of every trial (s).
    pub time_s: f64,
}

/// The resistance of one grasp.
#[derive(Clone, Debug, Serialize)]
pub struct Resistance {
    /// Every direction, the 12 axis ones first.
    pub directions: Vec<ResistDirection>,
    /// The smallest resisted load (N), over the directions that did not diverge.
    pub min: f64,
    /// The mean resisted load (N), over the same.
    pub mean: f64,
    /// Directions whose engine state diverged (left out of min and mean).
    pub diverged: usize,
    /// The smallest resisted load over the slip-limited directions (N):
    /// the grip's strength, apart from compliance and the cap. None when
    /// no direction ended in a slip.
    pub slip_min: Option<f64>,
    /// The mean over the same (N).
    pub slip_mean: Option<f64>,
    /// Directions by what ended them.
    pub limits: LimitCounts,
    /// The rate each trial load is ramped in at (N/s).
    pub rate_n_per_s: f64,
    /// The cap (N).
    pub cap_n: f64,
    /// The bisection's relative resolution.
    pub tolerance: f64,
    /// The smallest load told apart from nothing (N): a direction not held
    /// at it resists nothing, and loads are resolved to it where the
    /// relative resolution is finer.
    pub floor_n: f64,
    /// The torque scale ρ the torque parts are divided by (m).
    pub torque_scale_m: f64,
}

/// How many directions ended in each way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LimitCounts {
    /// Ended by a slip.
    pub slip: usize,
    /// Ended by compliance, no contact at its friction limit.
    pub compliance: usize,
    /// Held at the cap.
    pub cap: usize,
    /// Diverged.
    pub diverged: usize,
}

impl LimitCounts {
    fn of(dirs: &[ResistDirection]) -> Self {
        let mut c = LimitCounts::default();
        for d in dirs {
            match d.limit {
                Limit::Slip => c.slip += 1,
                Limit::Compliance => c.compliance += 1,
                Limit::Cap => c.cap += 1,
                Limit::Diverged => c.diverged += 1,
            }
        }
        c
    }
}

/// The unit directions: the 12 axis ones, then `extra` spread on the 6-D
/// sphere (normalised Gaussian vectors of a seeded xoshiro256** stream).
pub fn directions(extra: usize, seed: u64) -> Vec<[f64; 6]> {
    use rand_xoshiro::Xoshiro256StarStar;
    use rand_xoshiro::rand_core::{RngCore, SeedableRng};
    let mut out = Vec::with_capacity(AXIS_DIRECTIONS + extra);
    for axis in 0..6 {
        for sign in [1.0, -1.0] {
            let mut d = [0.0; 6];
            d[axis] = sign;
            out.push(d);
        }
    }
    let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    while out.len() < AXIS_DIRECTIONS + extra {
        // Box–Muller, six normals.
        let mut d = [0.0; 6];
        for pair in d.chunks_mut(2) {
            let (u1, u2) = (unit().max(1e-300), unit());
            let r = (-2.0 * u1.ln()).sqrt();
            pair[0] = r * (std::f64::consts::TAU * u2).cos();
            pair[1] = r * (std::f64::consts::TAU * u2).sin();
        }
        let n = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 1e-9 {
            out.push(d.map(|x| x / n));
        }
    }
    out
}

/// Measure every direction from the rested world `w`.
/// `Ok(Err(why))` when nothing could be measured; `Err` when the engine
/// failed (a MuJoCo worker gone).
pub(crate) fn measure<E: Engine>(
    w: &E,
    rho: f64,
    mu: f64,
    opts: &SimOptions,
    dirs: &[[f64; 6]],
) -> Result<Result<Resistance, String>, Error> {
    let at_rest = at_limit(&w.read(mu)?);
    let directions = dirs
        .par_iter()
        .map(|d| {
            let load = Load {
                force: Vector3::new(d[0], d[1], d[2]),
                torque: Vector3::new(d[3], d[4], d[5]) * rho,
            };
            search(w, d, &load, mu, opts, &at_rest)
        })
        .collect::<Result<Vec<ResistDirection>, Error>>()?;
    // A direction whose engine state diverged measured nothing: it is
    // reported, counted, and kept out of the min and mean.
    let measured: Vec<f64> = directions
        .iter()
        .filter(|d| d.end != RampEnd::Diverged)
        .map(|d| d.resisted)
        .collect();
    if measured.is_empty() {
        return Ok(Err(format!(
            "the engine diverged in every one of the {} directions",
            directions.len()
        )));
    }
    let slips: Vec<f64> = directions
        .iter()
        .filter(|d| d.limit == Limit::Slip)
        .map(|d| d.resisted)
        .collect();
    Ok(Ok(Resistance {
        min: measured.iter().copied().fold(f64::INFINITY, f64::min),
        mean: measured.iter().sum::<f64>() / measured.len() as f64,
        diverged: directions.len() - measured.len(),
        slip_min: slips.iter().copied().reduce(f64::min),
        slip_mean: (!slips.is_empty()).then(|| slips.iter().sum::<f64>() / slips.len() as f64),
        limits: LimitCounts::of(&directions),
        directions,
        rate_n_per_s: opts.resist_rate_n_per_s,
        cap_n: opts.resist_cap_n,
        tolerance: RESIST_TOLERANCE,
        floor_n: RESIST_FLOOR * opts.resist_cap_n,
        torque_scale_m: rho,
    }))
}

/// The wrench of unit load along one direction: force (N) and torque (N·m).
struct Load {
    force: Vector3<f64>,
    torque: Vector3<f64>,
}

/// One load level: held (at rest within 2 mm and 2°) or not.
struct Trial {
    held: bool,
    /// The load at which the object left (during the ramp: below the load asked).
    gone_at: Option<f64>,
    diverged: bool,
    /// Links at their friction limit: at rest under the load when held, as
    /// the object left when not.
    at_limit: Vec<String>,
    penetration: f64,
    time: f64,
}

fn at_limit(r: &contacts::ContactReading) -> Vec<String> {
    r.contacts
        .iter()
        .filter(|c| c.at_friction_limit)
        .map(|c| c.link.clone())
        .collect()
}

/// Steps of the ramp between two kept states, at least.
const SNAPSHOT_STEPS: usize = 10;

/// The most states a ramp keeps: a world copy every 10 steps grew memory as
/// 1/rate (0.9 GB and growing at 0.01 N/s on the bundled power grasp). At
/// the default rate and cap a ramp has 2000 steps, 200 states: unchanged.
const MAX_KEPT_STATES: usize = 200;

/// Steps between kept states for a ramp of `steps` steps: every 10, or
/// sparser so that at most [`MAX_KEPT_STATES`] are kept.
fn snapshot_every(steps: f64) -> usize {
    let needed = (steps / MAX_KEPT_STATES as f64).ceil();
    if needed.is_finite() && needed > SNAPSHOT_STEPS as f64 {
        needed.min(usize::MAX as f64) as usize
    } else {
        SNAPSHOT_STEPS
    }
}

/// One direction's ramp, run once: the load rises at the rate from the
/// rested world (by `rate · dt` a step) to the cap, or until the object
/// leaves. Every `every` steps (10, or sparser: [`snapshot_every`]) its state is kept, so that a
/// trial at a load below where the object left starts from the ramp's
/// state at that load instead of ramping again from zero: the same
/// loading path, and only the hold is simulated anew.
struct Ramp<'a, E> {
    load: &'a Load,
    /// The object's rested pose, that 2 mm and 2° are measured from.
    rested: ObjectState,
    /// The ramp's state after `i · every` steps.
    states: Vec<E>,
    /// Steps between kept states.
    every: usize,
    /// The load added per step (N).
    per_step: f64,
}

impl<'a, E: Engine> Ramp<'a, E> {
    /// Run the ramp to the cap (and hold it there): the cap's trial.
    fn run(
        base: &E,
        load: &'a Load,
        mu: f64,
        opts: &SimOptions,
    ) -> Result<(Ramp<'a, E>, Trial), Error> {
        let mut w = base.fork()?;
        w.for_loading();
        let mut ramp = Ramp {
            load,
            rested: w.object(),
            states: vec![w.fork()?],
            per_step: opts.resist_rate_n_per_s * opts.dt_s,
            every: snapshot_every(opts.resist_cap_n / (opts.resist_rate_n_per_s * opts.dt_s)),
        };
        let mut states = Vec::new();
        let every = ramp.every;
        let t = ramp.ramp_and_hold(w, 0, opts.resist_cap_n, mu, opts, |k, w| {
            if k % every == 0 {
                states.push(w.fork()?);
            }
            Ok(())
        })?;
        ramp.states.append(&mut states);
        Ok((ramp, t))
    }

    /// The trial at load `s`: from the latest kept state whose loads were
    /// all below `s` (the test the ramp from rest makes, in the same
    /// arithmetic), ramp on to `s` and hold it.
    fn trial(&self, s: f64, mu: f64, opts: &SimOptions) -> Result<Trial, Error> {
        let under = |i: usize| ((i * self.every) as f64 * self.per_step) < s;
        let steps = (s / self.per_step).floor() as usize;
        let mut below = (steps / self.every).min(self.states.len() - 1);
        while below > 0 && !under(below) {
            below -= 1;
        }
        let w = self.states[below].fork()?;
        self.ramp_and_hold(w, below * self.every, s, mu, opts, |_, _| Ok(()))
    }

    /// From the ramp's state after `k0` steps, raise the load a ramp step
    /// at a time to `s` (the last step short), then hold it until the hand
    /// and object rest, or the object leaves 2 mm / 2°. `keep` sees the
    /// world after each run of `every` ramp steps.
    fn ramp_and_hold(
        &self,
        mut w: E,
        k0: usize,
        s: f64,
        mu: f64,
        opts: &SimOptions,
        mut keep: impl FnMut(usize, &E) -> Result<(), Error>,
    ) -> Result<Trial, Error> {
        let r = self.rested;
        let watch = Watch {
            leave: Some(Leave {
                x0: r.x,
                r0: r.r,
                distance: HELD_DISTANCE_M,
                turn: HELD_TURN_RAD,
            }),
            ..Watch::lost_from(r.x)
        };
        let dt = opts.dt_s;
        let mut out = Trial {
            held: false,
            gone_at: None,
            diverged: false,
            at_limit: Vec::new(),
            penetration: 0.0,
            time: 0.0,
        };
        let mut k = k0;
        loop {
            let ramp = LoadRamp {
                force: self.load.force,
                torque: self.load.torque,
                k0: k,
                per_step: self.per_step,
                until: s,
            };
            let a = w.advance(self.every - k % self.every, Some(&ramp), &watch)?;
            k += a.steps;
            for _ in 0..a.steps {
                out.time += dt;
            }
            match a.ended {
                Ended::Diverged => {
                    out.diverged = true;
                    return Ok(out);
                }
                Ended::Lost | Ended::Left => {
                    out.gone_at = Some(a.load);
                    out.at_limit = at_limit(&w.read(mu)?);
                    return Ok(out);
                }
                Ended::Ran => {}
            }
            keep(k, &w)?;
            if a.load >= s {
                break;
            }
        }
        // The load stays applied while it rests.
        let (status, t) = step::run_until(&mut w, opts, watch, RESIST_REST, None)?;
        out.time += t;
        out.diverged = status == SimStatus::Diverged;
        out.held = status == SimStatus::Settled;
        if status == SimStatus::Lost {
            out.gone_at = Some(s);
        }
        if !out.diverged {
            let r = w.read(mu)?;
            out.at_limit = at_limit(&r);
            if out.held {
                out.penetration = r.max_penetration_m;
            }
        }
        Ok(out)
    }
}

/// The largest load held along one direction: the cap (the ramp's own
/// trial), else a bracket —
/// a load not held is at most where its ramp lost the object (the hand
/// lags the ramp, so the load that moves it there is lower still); halve
/// down from there until one is held — then bisected to 1 %.
fn search<E: Engine>(
    base: &E,
    d: &[f64; 6],
    load: &Load,
    mu: f64,
    opts: &SimOptions,
    at_rest: &[String],
) -> Result<ResistDirection, Error> {
    let cap = opts.resist_cap_n;
    let mut out = ResistDirection {
        wrench: *d,
        resisted: 0.0,
        failed_at: cap,
        capped: false,
        end: RampEnd::Nothing,
        limit: Limit::Compliance,
        first_slip: Vec::new(),
        max_penetration_m: 0.0,
        trials: 0,
        time_s: 0.0,
    };
    let (ramp, first) = Ramp::run(base, load, mu, opts)?;
    let mut first = Some(first);
    let mut run = |s: f64, out: &mut ResistDirection| -> Result<Trial, Error> {
        // The cap's trial is the ramp itself.
        let t = match first.take() {
            Some(t) => t,
            None => ramp.trial(s, mu, opts)?,
        };
        out.trials += 1;
        out.time_s += t.time;
        if t.held {
            out.max_penetration_m = out.max_penetration_m.max(t.penetration);
        }
        Ok(t)
    };
    let mut held: Option<(f64, Trial)> = None;
    let mut slipped_leaving = false;
    let mut s = cap;
    while s >= cap * RESIST_FLOOR {
        let t = run(s, &mut out)?;
        if t.diverged {
            out.end = RampEnd::Diverged;
            out.limit = Limit::Diverged;
            return Ok(out);
        }
        if t.held {
            held = Some((s, t));
            break;
        }
        slipped_leaving = !t.at_limit.is_empty();
        out.failed_at = t.gone_at.unwrap_or(s).min(s);
        s = out.failed_at / 2.0;
    }
    let Some((mut lo, mut lo_trial)) = held else {
        // Not even the floor held: a slip if a contact was at its limit
        // as the object left.
        out.limit = if slipped_leaving {
            Limit::Slip
        } else {
            Limit::Compliance
        };
        return Ok(out);
    };
    if lo == cap {
        out.capped = true;
        out.end = RampEnd::Capped;
    } else {
        out.end = RampEnd::Bracketed;
        let resolution = |hi: f64| (RESIST_TOLERANCE * hi).max(RESIST_FLOOR * cap);
        while out.failed_at - lo > resolution(out.failed_at) {
            let mid = 0.5 * (lo + out.failed_at);
            let t = run(mid, &mut out)?;
            if t.diverged {
                out.end = RampEnd::Diverged;
                break;
            }
            if t.held {
                (lo, lo_trial) = (mid, t);
            } else {
                // Where its ramp lost the object, when that is still above
                // the load held (a dynamic overshoot could put it lower).
                out.failed_at = t.gone_at.filter(|&g| g > lo).unwrap_or(mid).min(mid);
            }
        }
    }
    out.resisted = lo;
    let fresh: Vec<String> = lo_trial
        .at_limit
        .iter()
        .filter(|l| !at_rest.contains(l))
        .cloned()
        .collect();
    out.first_slip = if fresh.is_empty() {
        lo_trial.at_limit
    } else {
        fresh
    };
    out.limit = match out.end {
        RampEnd::Capped => Limit::Cap,
        RampEnd::Diverged => Limit::Diverged,
        _ if out.first_slip.is_empty() => Limit::Compliance,
        _ => Limit::Slip,
    };
    Ok(out)
}

/// Why a released grasp cannot be loaded, if it cannot: a lost, diverged
/// or unsettled release has no rested pose to measure from.
pub(crate) fn why_not(release: SimStatus) -> Option<String> {
    (release != SimStatus::Settled).then(|| {
        format!(
            "the release ended {}: no rested grasp to load",
            release.name()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trial started from a state the ramp kept is the trial ramped from
    /// the rested world: the same loads step by step, the same outcome to
    /// the bit (three-finger fixture, upward load, at 0.6, 0.9 and 0.999 of
    /// where the ramp lost the ball: held, held, not held; and at a load
    /// the ramp reaches at a kept state).
    #[test]
    fn a_trial_from_a_kept_state_is_the_trial_ramped_from_rest() {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/three_finger_resist.toml"
        );
        let opts = SimOptions::default();
        let (w, _, mu) = crate::rested(file, "tripod", &opts);
        let load = Load {
            force: Vector3::z(),
            torque: Vector3::zeros(),
        };
        let (ramp, cap) = Ramp::run(&w, &load, mu, &opts).unwrap();
        let gone = cap.gone_at.expect("the ramp to 20 N loses the ball");
        assert!(ramp.states.len() > 10, "{} states kept", ramp.states.len());
        assert_eq!(
            ramp.every, SNAPSHOT_STEPS,
            "the default rate keeps every 10 steps"
        );
        let from_rest = Ramp {
            load: &load,
            rested: ramp.rested,
            states: vec![ramp.states[0].fork().unwrap()],
            per_step: ramp.per_step,
            every: ramp.every,
        };
        // The last: a load the ramp reaches exactly at a kept state.
        let on_kept = (30 * SNAPSHOT_STEPS) as f64 * ramp.per_step;
        for (s, held) in [
            (0.6 * gone, true),
            (0.9 * gone, true),
            (0.999 * gone, false),
            (on_kept, true),
        ] {
            let (a, b) = (
                ramp.trial(s, mu, &opts).unwrap(),
                from_rest.trial(s, mu, &opts).unwrap(),
            );
            assert_eq!(a.held, held, "at {s} N");
            assert_eq!((a.held, a.gone_at), (b.held, b.gone_at), "at {s} N");
            // The kept state's trial did not simulate the ramp below it:
            // every kept step whose loads were all below s.
            let skipped = (0..)
                .map(|i| i * SNAPSHOT_STEPS)
                .take_while(|&m| (m as f64 * ramp.per_step) < s)
                .last()
                .unwrap_or(0);
            assert!(skipped > 0);
            let dt = opts.dt_s;
            assert!(
                (b.time - a.time - skipped as f64 * dt).abs() < 1e-9,
                "at {s} N"
            );
            assert_eq!(a.at_limit, b.at_limit);
            assert_eq!(a.penetration.to_bits(), b.penetration.to_bits());
        }
    }

    /// A ramp keeps at most 200 states whatever the rate: every 10 steps at
    /// the default 2000-step ramp, sparser at slower rates (found by the
    /// hostile round: memory grew as 1/rate).
    #[test]
    fn a_ramp_keeps_a_bounded_number_of_states() {
        assert_eq!(snapshot_every(2000.0), 10);
        assert_eq!(snapshot_every(10.0), 10);
        // 20 N at 0.01 N/s and 1 ms: 2·10⁶ steps, a state every 10⁴.
        assert_eq!(snapshot_every(20.0 / (0.01 * 1e-3)), 10_000);
        for steps in [1e3, 1e5, 2e6, 1e8, 1e12] {
            let kept = (steps / snapshot_every(steps) as f64).floor() + 1.0;
            assert!(
                kept <= (MAX_KEPT_STATES + 1) as f64,
                "{steps}: {kept} states"
            );
        }
        assert_eq!(snapshot_every(f64::INFINITY), 10);
    }
}
