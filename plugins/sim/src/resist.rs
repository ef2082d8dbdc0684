//! Simulated disturbance resistance (issue 23): from the released grasp at
//! rest, a slowly ramped external wrench on the object along each of a set
//! of directions until the object has moved 2 mm or turned 2° from its
//! rested pose, or the ramp reaches its cap. What Q_eps promises ("the
//! largest perturbation wrench the grasp can resist in any direction"),
//! measured in the engine.
//!
//! A direction is a unit 6-vector `[f; m/ρ]` (ρ the grasp's torque scale,
//! as Q_eps uses): the wrench applied at ramp value s is the force s f (N)
//! at the object's centre and the torque s ρ (m/ρ) (N·m). Each direction
//! runs on its own copy of the rested world (in parallel; each copy steps
//! alone, so the results do not depend on the threads).

use crate::contacts;
use crate::options::{HELD_DISTANCE_M, HELD_TURN_RAD, SimOptions};
use crate::step::{self, SimStatus};
use crate::world::{World, v};
use nalgebra::Vector3;
use rapier3d_f64::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

/// The 12 axis directions: ±x, ±y, ±z forces, then ±x, ±y, ±z torques.
pub const AXIS_DIRECTIONS: usize = 12;

/// How one direction's ramp ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RampEnd {
    /// The object moved 2 mm or turned 2° from its rested pose.
    Moved,
    /// The ramp reached its cap (and held it 0.2 s) with the object in place.
    Capped,
    /// The state became non-finite.
    Diverged,
}

/// One direction's measurement.
#[derive(Clone, Debug, Serialize)]
pub struct ResistDirection {
    /// The unit wrench direction `[fx, fy, fz, mx/ρ, my/ρ, mz/ρ]`.
    pub wrench: [f64; 6],
    /// The ramp value the grasp resisted (N; for the torque part, N of
    /// ρ-scaled torque): the last value before the object left its place.
    pub resisted: f64,
    /// The ramp reached its cap: `resisted` is a lower bound.
    pub capped: bool,
    /// How the ramp ended.
    pub end: RampEnd,
    /// The links whose contacts first reached their friction limit during
    /// the ramp (sampled every 10 ms; at rest already at the limit do not
    /// count), else those at the limit when the object left its place.
    pub first_slip: Vec<String>,
    /// The deepest contact penetration seen during the ramp (m).
    pub max_penetration_m: f64,
    /// Simulated time of the ramp (s).
    pub time_s: f64,
}

/// The resistance of one grasp.
#[derive(Clone, Debug, Serialize)]
pub struct Resistance {
    /// Every direction, the 12 axis ones first.
    pub directions: Vec<ResistDirection>,
    /// The smallest resisted value (N).
    pub min: f64,
    /// The mean resisted value (N).
    pub mean: f64,
    /// The ramp rate (N/s).
    pub rate_n_per_s: f64,
    /// The cap (N).
    pub cap_n: f64,
    /// The torque scale ρ the torque parts are divided by (m).
    pub torque_scale_m: f64,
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

/// A copy of a world to step on its own (the pipelines are workspaces and
/// start empty; bodies, colliders, joints, contacts and their warm starts
/// are copied).
fn fork(w: &World) -> World {
    let p = &w.world;
    World {
        world: PhysicsWorld {
            gravity: p.gravity,
            integration_parameters: p.integration_parameters,
            physics_pipeline: PhysicsPipeline::new(),
            collision_pipeline: CollisionPipeline::new(),
            islands: p.islands.clone(),
            broad_phase: p.broad_phase.clone(),
            narrow_phase: p.narrow_phase.clone(),
            bodies: p.bodies.clone(),
            colliders: p.colliders.clone(),
            impulse_joints: p.impulse_joints.clone(),
            multibody_joints: p.multibody_joints.clone(),
            soft_bodies: p.soft_bodies.clone(),
            ccd_solver: p.ccd_solver.clone(),
        },
        joints: w.joints.clone(),
        links: w.links.clone(),
        object: w.object,
        object_collider: w.object_collider,
    }
}

/// Measure every direction from the rested world `w`.
pub(crate) fn measure(
    w: &World,
    rho: f64,
    mu: f64,
    opts: &SimOptions,
    dirs: &[[f64; 6]],
) -> Resistance {
    let at_rest: Vec<String> = contacts::read(w, opts.dt_s, mu)
        .contacts
        .iter()
        .filter(|c| c.at_friction_limit)
        .map(|c| c.link.clone())
        .collect();
    let directions: Vec<ResistDirection> = dirs
        .par_iter()
        .map(|d| ramp(fork(w), d, rho, mu, opts, &at_rest))
        .collect();
    let n = directions.len().max(1) as f64;
    Resistance {
        min: directions
            .iter()
            .map(|d| d.resisted)
            .fold(f64::INFINITY, f64::min),
        mean: directions.iter().map(|d| d.resisted).sum::<f64>() / n,
        directions,
        rate_n_per_s: opts.resist_rate_n_per_s,
        cap_n: opts.resist_cap_n,
        torque_scale_m: rho,
    }
}

/// One direction's ramp on its own world.
fn ramp(
    mut w: World,
    d: &[f64; 6],
    rho: f64,
    mu: f64,
    opts: &SimOptions,
    at_rest: &[String],
) -> ResistDirection {
    let (x0, r0) = {
        let b = &w.world.bodies[w.object];
        (b.translation(), *b.rotation())
    };
    let force = Vector3::new(d[0], d[1], d[2]);
    let torque = Vector3::new(d[3], d[4], d[5]) * rho;
    let dt = opts.dt_s;
    let (rate, cap) = (opts.resist_rate_n_per_s, opts.resist_cap_n);
    let sample = ((0.01 / dt).round() as usize).max(1);
    let hold = (0.2 / dt).round() as usize;
    let ramp_steps = (cap / rate / dt).ceil() as usize;
    let mut out = ResistDirection {
        wrench: *d,
        resisted: 0.0,
        capped: false,
        end: RampEnd::Capped,
        first_slip: Vec::new(),
        max_penetration_m: 0.0,
        time_s: 0.0,
    };
    let mut last_at_limit: Vec<String> = Vec::new();
    for k in 1..=ramp_steps + hold {
        let s = (rate * k as f64 * dt).min(cap);
        {
            let b = &mut w.world.bodies[w.object];
            b.reset_forces(true);
            b.reset_torques(true);
            b.add_force(v(&(force * s)), true);
            b.add_torque(v(&(torque * s)), true);
        }
        step::advance(&mut w);
        out.time_s = k as f64 * dt;
        let b = &w.world.bodies[w.object];
        if !(b.translation().is_finite() && b.linvel().is_finite()) {
            out.end = RampEnd::Diverged;
            break;
        }
        let moved = (b.translation() - x0).length() > HELD_DISTANCE_M
            || b.rotation().angle_between(r0) > HELD_TURN_RAD;
        if moved {
            out.end = RampEnd::Moved;
            if out.first_slip.is_empty() {
                out.first_slip = last_at_limit;
            }
            return out;
        }
        out.resisted = s;
        if k % sample == 0 {
            let reading = contacts::read(&w, dt, mu);
            out.max_penetration_m = out.max_penetration_m.max(reading.max_penetration_m);
            last_at_limit = reading
                .contacts
                .iter()
                .filter(|c| c.at_friction_limit)
                .map(|c| c.link.clone())
                .collect();
            if out.first_slip.is_empty() {
                out.first_slip = last_at_limit
                    .iter()
                    .filter(|l| !at_rest.contains(l))
                    .cloned()
                    .collect();
            }
        }
    }
    out.capped = out.end == RampEnd::Capped;
    out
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
