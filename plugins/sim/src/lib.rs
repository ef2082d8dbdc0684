//! # handopt-sim
//!
//! Closing simulations in a physics engine (rapier3d, f64): a tendon-form
//! hand closes on its grasp's object under equal tendon forces, the
//! article's Eq. 19 (τ = R f_t − K(q + θ0) − τ_d q̇); the contact forces at
//! rest give the force-weighted grasp wrench space and its Q_eps.
//!
//! Two phases by default, as grasp simulators run them: the object held at
//! its planned pose while the hand closes until it rests (`closing`), then
//! released and run until rest (`release`); `held` when it stays within
//! 2 mm and 2° of its pose, in force closure. The contacts are stiff (3 kHz
//! contact natural frequency: at rest they sink less than 0.1 mm); how far
//! the results converge in the engine's settings, and where they cannot
//! (contacts at their friction limit on a held object), is measured in the
//! docs/physics.md, "Closing simulations".
//!
//! | module | what |
//! |---|---|
//! | `options.rs` | settings, protocol, ranges |
//! | `engine.rs` | what the protocol asks of an engine (the `Engine` trait): the protocol is written once against it |
//! | `world.rs` | rapier's world: palm, links, joints, object; engine settings and why |
//! | `rapier.rs` | rapier as an `Engine`: its step, joint angles, forks |
//! | `step.rs` | stepping until rest (the rest and force-balance tests), statuses |
//! | `contacts.rs` | the engine's contacts merged per link, friction, penetration |
//! | `result.rs` | what a closing reports: `SimResult`, its phases, shake steps, settings |
//! | `resist.rs` | the disturbance resistance after the release (`--resist`) |
//! | `mujoco.rs` | MuJoCo as an `Engine`: the exported model stepped by `scripts/mujoco/worker.py` over a pipe |
//! | `mjcf.rs` | the MJCF export: the same model for MuJoCo (`handopt hand export --mjcf`) |
//! | `shapes.rs` | the colliding shapes and the planned contacts' model forces, for views |
//! | `trajectory.rs` | a phase's frames for playback (`trajectory`) |
//! | `statics.rs` | torque balance, fixture wrench, the compliant model's forces, wrench spaces |
//!
//! One thread, fixed order: the same inputs give bit-identical results on
//! one machine.

#![forbid(unsafe_code)]

mod contacts;
mod drive;
mod effort;
mod engine;
pub mod mjcf;
pub mod mujoco;
mod options;
mod rapier;
mod resist;
mod result;
pub mod shapes;
mod statics;
mod step;
mod trajectory;
mod world;

pub use contacts::SimContact;
pub use options::EngineKind;
pub use options::{
    HELD_DISTANCE_M, HELD_TURN_RAD, MAX_LIMIT_VIOLATION, MAX_READING_IMBALANCE,
    MAX_RESIST_DIRECTIONS, MAX_REST_PENETRATION_M, MAX_STROKE_M, MAX_TENDON_FORCE_N,
    MAX_UNBALANCED_FRACTION, MAX_UNBALANCED_N, Protocol, RESIST_CAP_N, RESIST_RATE_N_PER_S,
    SimOptions,
};
pub use resist::{
    AXIS_DIRECTIONS, Limit, LimitCounts, RESIST_FLOOR, RESIST_TOLERANCE, RampEnd, ResistDirection,
    Resistance,
};
pub use result::{EffortUsed, Phase, Settings, ShakeStep, SimResult};
pub use step::SimStatus;
pub use trajectory::{Frame, FrameContact, MAX_FRAMES};
pub use world::PGS_ITERATIONS;

use drive::Drive;
use engine::Engine;
use handopt_core::{ContactModel, Design, Error, GraspSystem, HandModel};
use handopt_model::TomlHand;
use handopt_model::object::Object;
use nalgebra::Vector3;
use world::{Setup, World};

/// Register the `simulate` hand tool (scripts: `simulate(hand, grasp,
/// design, opts)`).
pub fn register(registry: &mut handopt_core::Registry) {
    registry.add_hand_tool("simulate", simulate_tool);
}

/// The `simulate` hand tool: the options of [`SimOptions`] by name (each
/// optional, unknown keys refused); the result as `handopt simulate
/// --json` gives one grasp.
pub fn simulate_tool(
    file: &std::path::Path,
    grasp: &str,
    design: &Design,
    opts: &serde_json::Value,
) -> Result<serde_json::Value, Error> {
    let hand = TomlHand::load(file)?;
    let o = match opts {
        serde_json::Value::Null => SimOptions::default(),
        v => SimOptions::from_json(v)?,
    };
    let r = simulate(&hand, grasp, design, &o)?;
    serde_json::to_value(&r).map_err(|e| Error::input("simulate", grasp, e.to_string()))
}

/// What a closing needs from the hand file and design.
struct Prepared {
    gs: GraspSystem,
    object: Object,
    drive: Drive,
    /// Posture at the start (opened), and the opening used.
    start: Vec<f64>,
    open_used: f64,
}

/// Simulate one grasp of a tendon-form hand closing on its object.
pub fn simulate(
    hand: &TomlHand,
    grasp: &str,
    design: &Design,
    opts: &SimOptions,
) -> Result<SimResult, Error> {
    opts.check()?;
    let p = match prepare(hand, grasp, design, opts)? {
        Ok(p) => p,
        Err(stop) => return Ok(stop),
    };
    let model = ContactModel::of(&p.gs.params)?.0;
    let fixed = opts.protocol != Protocol::Free;
    match opts.engine {
        EngineKind::Rapier => {
            refuse_coupling(hand, &p.drive)?;
            if model != ContactModel::HardFinger {
                return Err(Error::input(
                    &hand.file,
                    format!("{grasp}.params.contact_model"),
                    "hard_finger for simulate in rapier (it realises the hard finger only; a soft finger's moment about its normal is MuJoCo's condim 4: --engine mujoco)",
                ));
            }
            let w = build_at(hand, &p, &p.start, fixed, opts)?;
            close(hand, grasp, &p, w, opts, settings(opts, model, None))
        }
        EngineKind::Mujoco => {
            let xml = mjcf::export(hand, design, Some(grasp), opts)?;
            let mut w = mujoco::MjWorld::load(&xml, &hand.body.names(), opts)?;
            if !fixed {
                w.release()?;
            }
            let settings = settings(opts, model, Some(w.settings.clone()));
            close(hand, grasp, &p, w, opts, settings)
        }
    }
}

/// rapier has no joint coupling: a mimic joint is refused by name, pointing
/// to the engine that keeps it.
fn refuse_coupling(hand: &TomlHand, d: &Drive) -> Result<(), Error> {
    let Some(c) = &d.coupling else {
        return Ok(());
    };
    let Some((k, (driver, _))) = c.of.iter().enumerate().find_map(|(k, x)| x.map(|x| (k, x)))
    else {
        return Ok(());
    };
    let (j, names) = (&hand.body.joints[k], hand.body.names());
    Err(Error::input(
        &hand.file,
        &j.key,
        format!(
            "a joint rapier can move on its own; {} mimics {} (rapier has no joint coupling: --engine mujoco keeps it, as a joint equality)",
            j.name, names[driver]
        ),
    ))
}

/// The rapier3d-f64 release the workspace builds (Cargo.lock's: tested).
pub const RAPIER_VERSION: &str = "0.36.1";

/// The engine settings a result reports: rapier's from the options,
/// MuJoCo's as its model compiled them (`mj`; none before it ran).
fn settings(
    opts: &SimOptions,
    model: ContactModel,
    mj: Option<mujoco::MujocoSettings>,
) -> Settings {
    let rapier = opts.engine == EngineKind::Rapier;
    Settings {
        engine: match (&mj, rapier) {
            (Some(m), _) => format!("mujoco {}", m.version),
            (None, true) => format!("rapier3d-f64 {RAPIER_VERSION}"),
            (None, false) => "mujoco".into(),
        },
        dt_s: opts.dt_s,
        contact_model: model.name(),
        contact_hz: rapier.then_some(opts.contact_hz),
        iterations: rapier.then_some(opts.iterations),
        mujoco: mj,
    }
}

/// The protocol in any engine, from its world built at the start posture.
fn close<E: Engine>(
    hand: &TomlHand,
    grasp: &str,
    p: &Prepared,
    mut w: E,
    opts: &SimOptions,
    settings: Settings,
) -> Result<SimResult, Error> {
    let fixed = opts.protocol != Protocol::Free;
    let planned = Planned::of(&w);
    if opts.protocol == Protocol::Free && opts.gravity {
        w.set_gravity(Some(-Vector3::z()))?;
    }
    let mut rec = opts.trajectory.then(|| planned.recorder(opts, fixed));
    let (status, time) = step::run_recorded(&mut w, opts, planned.x, rec.as_mut())?;
    let mut closing = phase(hand, p, &w, &planned, status, time, fixed)?;
    closing.trajectory = finish(rec, &w, opts, time)?;
    let mut result = SimResult {
        grasp: grasp.into(),
        protocol: opts.protocol,
        status: closing.status,
        held: false,
        q_eps: closing.q_eps,
        closing,
        release: None,
        shake: None,
        resist: None,
        resist_reason: None,
        effort: effort_used(opts, &p.drive),
        joints: hand.body.names(),
        mu: p.gs.params.mu,
        open_rad: p.open_used,
        settings,
        reason: None,
    };
    match opts.protocol {
        Protocol::Fixed => {}
        Protocol::Free => result.held = planned.holds(&result.closing),
        Protocol::TwoPhase if result.status != SimStatus::Settled => {
            result.reason = Some(format!(
                "the closing ended {}: the object was not released",
                result.status.name()
            ));
            if opts.resist {
                result.resist = Some(None);
                result.resist_reason = result.reason.clone();
            }
        }
        Protocol::TwoPhase => release(hand, p, &mut w, &planned, opts, &mut result)?,
    }
    Ok(result)
}

/// Phase 2 (and the shake): the object freed, run until rest.
fn release<E: Engine>(
    hand: &TomlHand,
    p: &Prepared,
    w: &mut E,
    planned: &Planned,
    opts: &SimOptions,
    result: &mut SimResult,
) -> Result<(), Error> {
    w.release()?;
    w.set_gravity(opts.gravity.then(|| -Vector3::z()))?;
    let mut rec = opts.trajectory.then(|| planned.recorder(opts, false));
    let (status, time) = step::run_recorded(w, opts, planned.x, rec.as_mut())?;
    let mut r = phase(hand, p, w, planned, status, time, false)?;
    r.trajectory = finish(rec, w, opts, time)?;
    result.status = r.status;
    result.held = planned.holds(&r);
    result.q_eps = r.q_eps;
    result.release = Some(r);
    if opts.resist {
        match resist::why_not(result.status) {
            None => {
                let dirs = resist::directions(opts.resist_directions, opts.resist_seed);
                match resist::measure(w, p.gs.torque_scale, p.gs.params.mu, opts, &dirs)? {
                    Ok(m) => result.resist = Some(Some(m)),
                    Err(why) => {
                        result.resist = Some(None);
                        result.resist_reason = Some(why);
                    }
                }
            }
            Some(why) => {
                result.resist = Some(None);
                result.resist_reason = Some(why);
            }
        }
    }
    if opts.shake && result.status == SimStatus::Settled {
        let mut steps = Vec::new();
        for (name, d) in SHAKE {
            w.set_gravity(Some(Vector3::from(d)))?;
            let (status, _) = step::run(w, opts, planned.x)?;
            let (dx, turn) = planned.offset(w);
            let held = status == SimStatus::Settled && planned.within(dx, turn);
            steps.push(ShakeStep {
                direction: name.into(),
                status,
                object_displacement_m: dx,
                object_turn_rad: turn,
                held,
            });
            if status == SimStatus::Lost || status == SimStatus::Diverged {
                break;
            }
        }
        result.held &= steps.len() == SHAKE.len() && steps.iter().all(|s| s.held);
        result.shake = Some(steps);
    }
    Ok(())
}

/// A phase's frames, its state at `time` (its end) the last.
fn finish<E: Engine>(
    rec: Option<trajectory::Recorder>,
    w: &E,
    opts: &SimOptions,
    time: f64,
) -> Result<Option<Vec<Frame>>, Error> {
    rec.map(|r| r.finish(w, (time / opts.dt_s).round() as usize))
        .transpose()
}

const SHAKE: [(&str, [f64; 3]); 6] = [
    ("+x", [1.0, 0.0, 0.0]),
    ("-x", [-1.0, 0.0, 0.0]),
    ("+y", [0.0, 1.0, 0.0]),
    ("-y", [0.0, -1.0, 0.0]),
    ("+z", [0.0, 0.0, 1.0]),
    ("-z", [0.0, 0.0, -1.0]),
];

/// The object's planned pose (its pose when the world is built).
struct Planned {
    x: Vector3<f64>,
    r: [f64; 4],
}

impl Planned {
    fn of<E: Engine>(w: &E) -> Self {
        let o = w.object();
        Planned { x: o.x, r: o.r }
    }

    /// Distance and turn of the object from here (m, rad).
    fn offset<E: Engine>(&self, w: &E) -> (f64, f64) {
        let o = w.object();
        ((o.x - self.x).norm(), engine::turn(&o.r, &self.r))
    }

    /// A recorder of a phase's frames from this pose.
    fn recorder(&self, opts: &SimOptions, fixed: bool) -> trajectory::Recorder {
        trajectory::Recorder::new(opts.dt_s, self.x, self.r, fixed)
    }

    fn within(&self, dx: f64, turn: f64) -> bool {
        dx <= HELD_DISTANCE_M && turn <= HELD_TURN_RAD
    }

    /// At rest within 2 mm and 2° of the planned pose, its contacts in
    /// force closure. Without gravity nothing pushes a released object: one
    /// touched by two fingertips stays in place as well as one gripped, and
    /// only the contacts' wrench space tells them apart.
    fn holds(&self, ph: &Phase) -> bool {
        ph.in_place && ph.force_closure
    }
}

/// The hand file's grasp as a closing: the drive, and the start posture
/// opened from the grasp posture (or the result of a closing that cannot
/// start).
fn prepare(
    hand: &TomlHand,
    grasp: &str,
    design: &Design,
    opts: &SimOptions,
) -> Result<Result<Prepared, SimResult>, Error> {
    let gs = hand.grasp_system(grasp, design)?;
    let scene = hand.scene(grasp)?;
    let drive = drive::of(hand, &gs, design, opts)?;
    let mut p = Prepared {
        gs,
        object: scene.object.clone(),
        drive,
        start: Vec::new(),
        open_used: 0.0,
    };
    // Opened by open_rad; where that swings a link into the object (a wrap
    // around a cylinder), by less: 3/4, 1/2, 1/4, then not at all.
    let mut inside = (String::new(), 0.0);
    for f in [1.0, 0.75, 0.5, 0.25, 0.0] {
        let q = p.drive.opened(opts.open_rad * f);
        let w = build_at(hand, &p, &q, true, opts)?;
        match world::start_penetration(&w) {
            None => {
                p.drive.tendons.open = q.clone();
                p.start = q;
                p.open_used = opts.open_rad * f;
                return Ok(Ok(p));
            }
            Some(hit) => inside = hit,
        }
    }
    let why = format!(
        "{} is {:.2} mm inside the object at the grasp posture itself",
        if inside.0 == "palm" {
            "the palm".to_string()
        } else {
            format!("link {}", inside.0)
        },
        inside.1 * 1e3
    );
    Ok(Err(stopped(
        grasp,
        hand.body.names(),
        &p.drive,
        &p.gs,
        opts,
        (p.object.center(), why),
    )))
}

fn build_at(
    hand: &TomlHand,
    p: &Prepared,
    q: &[f64],
    object_fixed: bool,
    opts: &SimOptions,
) -> Result<World, Error> {
    let d = &p.drive;
    // Springs −k(q + θ0) and servos as position motors: implicit, stable.
    let motors: Vec<(f64, f64)> = (0..q.len())
        .map(|k| match d.servo[k] {
            Some(kk) => (d.target[k], kk),
            None => (-d.preload[k], d.ks[k]),
        })
        .collect();
    world::build(
        &Setup {
            hand,
            object: &p.object,
            q,
            tendons: &d.tendons,
            limits: &d.limits,
            motors: &motors,
            mu: p.gs.params.mu,
            object_fixed,
        },
        opts,
    )
}

/// The released world at rest of one grasp of a hand file (as
/// [`simulate`] leaves it before the resistance), with the grasp's torque
/// scale and μ: for the resistance's tests.
#[cfg(test)]
pub(crate) fn rested(file: &str, grasp: &str, opts: &SimOptions) -> (World, f64, f64) {
    let hand = TomlHand::load(std::path::Path::new(file)).expect("the fixture loads");
    let Ok(Ok(p)) = prepare(&hand, grasp, &Design::new(), opts) else {
        panic!("{file}: {grasp} does not prepare");
    };
    let mut w = build_at(&hand, &p, &p.start, true, opts).expect("the world builds");
    let x = Planned::of(&w).x;
    assert_eq!(step::run(&mut w, opts, x).unwrap().0, SimStatus::Settled);
    w.release().unwrap();
    assert_eq!(step::run(&mut w, opts, x).unwrap().0, SimStatus::Settled);
    (w, p.gs.torque_scale, p.gs.params.mu)
}

/// A phase's numbers at its end.
fn phase<E: Engine>(
    hand: &TomlHand,
    p: &Prepared,
    w: &E,
    planned: &Planned,
    mut status: SimStatus,
    time: f64,
    fixed: bool,
) -> Result<Phase, Error> {
    let q = w.angles();
    let reading = w.read(p.gs.params.mu)?;
    let at_end = matches!(status, SimStatus::Settled | SimStatus::NotSettled);
    if at_end && reading.max_penetration_m > MAX_REST_PENETRATION_M {
        status = SimStatus::Penetrating;
    }
    let past = q
        .iter()
        .zip(&p.drive.limits)
        .map(|(x, (lo, hi))| (lo - x).max(x - hi).max(0.0))
        .fold(0.0, f64::max);
    if at_end && past > MAX_LIMIT_VIOLATION {
        status = SimStatus::PastLimits;
    }
    let (q_eps, q_eps_unweighted) = statics::wrench_quality(&p.gs, &reading.contacts)?;
    let (dx, turn) = planned.offset(w);
    let mut f = reading
        .contacts
        .iter()
        .fold(Vector3::zeros(), |a, c| a + c.force);
    if !fixed && w.gravity().norm() > 0.0 {
        f += w.gravity() * w.mass();
    }
    let unbalanced = reading.unbalanced(f.norm(), MAX_READING_IMBALANCE);
    if !fixed && status == SimStatus::Settled && unbalanced {
        status = SimStatus::Unbalanced;
    }
    let center = w.object().x;
    let fixture = fixed.then(|| statics::fixture_wrench(&reading.contacts, &center));
    let model = if fixed {
        statics::model_forces(hand, &p.gs, &reading.contacts, &q, &p.drive)
    } else {
        None
    };
    let split = |pick: fn(&(f64, f64)) -> f64| model.as_ref().map(|m| m.iter().map(pick).collect());
    Ok(Phase {
        status,
        time_s: time,
        object_displacement_m: dx,
        object_turn_rad: turn,
        in_place: status == SimStatus::Settled && planned.within(dx, turn),
        torque_balance_residual: statics::torque_residual(hand, &reading.contacts, &q, &p.drive),
        tendon_tension_n: p.drive.tendons.tensions(&q),
        locked_links: statics::locked(hand, &reading.contacts, &q),
        contacts: reading.contacts,
        contacts_per_link: reading.per_link,
        max_penetration_m: reading.max_penetration_m,
        max_limit_violation: past,
        max_gap_m: reading.max_gap_m,
        q_eps,
        q_eps_unweighted,
        force_closure: q_eps_unweighted > 0.0,
        object_force_residual: f.norm(),
        fixture_force_n: fixture.map(|x| [x[0], x[1], x[2]]),
        fixture_moment_nm: fixture.map(|x| [x[3], x[4], x[5]]),
        model_normal_forces: split(|f| f.0),
        model_tangential_forces: split(|f| f.1),
        object_center_m: center.into(),
        object_rotation: rotation_since(w, planned),
        posture_rad: q,
        trajectory: None,
    })
}

fn stopped(
    grasp: &str,
    names: Vec<String>,
    d: &Drive,
    gs: &GraspSystem,
    opts: &SimOptions,
    (center, reason): (Vector3<f64>, String),
) -> SimResult {
    let mu = gs.params.mu;
    let model = ContactModel::of(&gs.params).map_or(ContactModel::HardFinger, |m| m.0);
    let closing = Phase {
        status: SimStatus::StartPenetration,
        time_s: 0.0,
        object_displacement_m: 0.0,
        object_turn_rad: 0.0,
        in_place: false,
        contacts: Vec::new(),
        tendon_tension_n: Vec::new(),
        locked_links: Vec::new(),
        contacts_per_link: Default::default(),
        max_penetration_m: 0.0,
        max_limit_violation: 0.0,
        max_gap_m: 0.0,
        q_eps: 0.0,
        q_eps_unweighted: 0.0,
        force_closure: false,
        torque_balance_residual: 0.0,
        object_force_residual: 0.0,
        fixture_force_n: None,
        fixture_moment_nm: None,
        model_normal_forces: None,
        model_tangential_forces: None,
        posture_rad: d.posture.clone(),
        object_center_m: center.into(),
        object_rotation: [1.0, 0.0, 0.0, 0.0],
        trajectory: None,
    };
    SimResult {
        grasp: grasp.into(),
        protocol: opts.protocol,
        status: SimStatus::StartPenetration,
        held: false,
        q_eps: 0.0,
        closing,
        release: None,
        shake: None,
        resist: opts.resist.then_some(None),
        resist_reason: opts.resist.then(|| reason.clone()),
        effort: effort_used(opts, d),
        joints: names,
        mu,
        open_rad: 0.0,
        settings: settings(opts, model, None),
        reason: Some(reason),
    }
}

/// The effort a closing was driven with.
fn effort_used(opts: &SimOptions, d: &Drive) -> EffortUsed {
    let (effort, tendon_force_n, stroke_m) = match (d.drive_torque_nm, opts.stroke_m) {
        (Some(_), _) => ("drive_torque", None, None),
        (None, Some(m)) => ("stroke", None, Some(m)),
        (None, None) => ("tendon_force", Some(opts.tendon_force_n), None),
    };
    EffortUsed {
        effort,
        tendon_force_n,
        stroke_m,
        drive_torque_nm: d.drive_torque_nm,
    }
}

/// The object's rotation since the start, [w, i, j, k] (world).
fn rotation_since<E: Engine>(w: &E, planned: &Planned) -> [f64; 4] {
    engine::rotation_since(&w.object(), planned.r)
}

/// The scene of a simulation's end for pictures: the links at the final
/// posture, the object moved with its body, the simulated contacts.
pub fn final_scene(hand: &TomlHand, result: &SimResult) -> Result<handopt_model::Scene, Error> {
    let mut scene = hand.scene(&result.grasp)?;
    let last = result.last();
    let frames = hand.body.frames(&last.posture_rad);
    let (chains, radii) = hand.body.chains(&frames);
    scene.chains = chains;
    scene.radii = radii;
    if result.status != SimStatus::StartPenetration {
        let (r, c) = last.object_motion();
        scene.object = match scene.object {
            Object::Sphere { radius, .. } => Object::Sphere { center: c, radius },
            Object::Cylinder {
                axis,
                radius,
                length,
                ..
            } => Object::Cylinder {
                center: c,
                axis: r * axis,
                radius,
                length,
            },
            Object::Box { half, axes, .. } => Object::Box {
                center: c,
                half,
                axes: r * axes,
            },
            o => o,
        };
    }
    scene.contacts = last.contacts.iter().map(SimContact::contact).collect();
    scene.gaps = vec![0.0; scene.contacts.len()];
    Ok(scene)
}

/// The force-weighted wrench points of a simulation's last phase (for the
/// GWS pictures) and the grasp's torque scale ρ.
pub fn weighted_wrench_points(
    hand: &TomlHand,
    design: &Design,
    result: &SimResult,
) -> Result<(Vec<[f64; 6]>, f64), Error> {
    wrench_points_of(hand, design, &result.grasp, &result.last().contacts)
}

/// The force-weighted wrench points of a grasp's simulated `contacts` (each
/// cone edge scaled by its contact's normal force, torques ÷ ρ: the
/// wrench space the phase's `q_eps` scores; none without contacts) and
/// the grasp's torque scale ρ.
pub fn wrench_points_of(
    hand: &TomlHand,
    design: &Design,
    grasp: &str,
    contacts: &[SimContact],
) -> Result<(Vec<[f64; 6]>, f64), Error> {
    let gs = hand.grasp_system(grasp, design)?;
    if contacts.is_empty() {
        return Ok((Vec::new(), gs.torque_scale));
    }
    Ok((
        statics::wrench_points(&gs, contacts, true)?,
        gs.torque_scale,
    ))
}
