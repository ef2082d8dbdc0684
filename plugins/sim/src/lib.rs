//! # handopt-sim
//!
//! Closing simulations in a physics engine (rapier3d, f64): a tendon-form
//! hand closes on its grasp's object under equal tendon forces, the
//! article's Eq. 19 (τ = R f_t − K(q + θ0) − τ_d q̇); the contact forces at
//! rest give the force-weighted grasp wrench space and its Q_eps.
//!
//! The world: the palm fixed (its outline as a thin convex slab), each link
//! a dynamic capsule of its phalanx radius from its joint to the next,
//! revolute impulse joints from the kinematic tree (multibody joints on
//! request: measured on anthropomorphic16 they lose the power grasp's
//! cylinder and settle no grasp the impulse joints do not) (joint frames chosen so
//! that the engine's joint angle is the hand's q), springs and the
//! thumb-rotation servo as the joints' force-based position motors (stiff,
//! implicit, stable), the tendon torques as external torques on the two
//! bodies of each joint; the object a dynamic body (gravity off unless
//! asked), friction μ of the grasp. Links touch only the object.
//!
//! Settings and why: time step 1 ms (a 15 Hz finger mode, ten times
//! faster contact dynamics), 16 solver iterations (the reported contact
//! impulses converge to the applied force with the iterations) of four
//! Gauss–Seidel sweeps each (with one, friction does not converge and
//! fingers creep along their objects for seconds), no contact recycling
//! (the engine's 5 cm reuse distance is for metre-sized scenes), joint
//! damping 2·10⁻³ N·m·s/rad (about critical for a 0.075 N·m/rad spring on
//! a 10 g phalanx), density 1000 kg/m³ for links and 500 kg/m³ for the
//! object, no sleeping (rest is decided here: over 0.2 s no joint moves
//! more than 2 mrad and the object neither more than 0.1 mm nor turns more
//! than 2 mrad; time limit 10 s).
//! The engine's contact softness is left at its default (30 Hz): a grasp
//! with many contacts is statically indeterminate, and how its force
//! spreads over the contacts follows the contacts' compliance (measured:
//! at 100 and 300 Hz one design's pinch Q_eps moved from 0.10 to 0.22 and
//! 0.26). One thread, fixed
//! order: the same inputs give bit-identical results on one machine.

#![forbid(unsafe_code)]

use handopt_core::{Actuation, Contact, ContactKind, Design, Error, GraspSystem, HandModel};
use handopt_model::TomlHand;
use handopt_model::object::Object;
use nalgebra::{DMatrix, Matrix4, Vector3};
use rapier3d_f64::prelude::*;
use serde::Serialize;

/// Simulation settings.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// Force of every tendon (N): the equal effort.
    pub tendon_force_n: f64,
    /// Gravity (−9.81 m/s² along world −z, the palm's normal) on the object.
    pub gravity: bool,
    /// How far each tendon-driven joint starts opened from the grasp posture (rad).
    pub open_rad: f64,
    /// Time limit (s).
    pub max_time_s: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Joint damping τ_d (N·m·s/rad).
    pub damping_nms_per_rad: f64,
    /// How far the object may move and still be held (m).
    pub held_tolerance_m: f64,
    /// Hold the object fixed (measure the forces the hand closes with).
    pub fixed_object: bool,
    /// Multibody (reduced-coordinate) joints instead of impulse joints.
    pub multibody: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            tendon_force_n: 10.0,
            gravity: false,
            open_rad: 0.3,
            max_time_s: 10.0,
            dt_s: 1e-3,
            damping_nms_per_rad: 2e-3,
            held_tolerance_m: 0.01,
            fixed_object: false,
            multibody: false,
        }
    }
}

/// How a simulation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SimStatus {
    /// At rest within the time limit.
    Settled,
    /// Still moving at the time limit.
    NotSettled,
    /// A non-finite state, or bodies flying apart.
    Diverged,
    /// A link starts inside the object (opening it was not enough).
    StartPenetration,
    /// The object left the hand (more than 0.5 m away).
    Lost,
}

/// One link–object contact at rest, merged over the engine's points.
#[derive(Clone, Debug, Serialize)]
pub struct SimContact {
    /// The joint moving the link.
    pub link: String,
    /// Force-weighted mean contact point (m, world).
    pub p: [f64; 3],
    /// Inward normal (into the object).
    pub n: [f64; 3],
    /// Normal force (N).
    pub normal_force: f64,
    /// Friction force magnitude (N).
    pub tangential_force: f64,
    /// The force the link applies to the object (N, world).
    #[serde(skip)]
    pub force: Vector3<f64>,
}

impl SimContact {
    /// As a contact of the grasp model (for the wrench space and pictures).
    pub fn contact(&self) -> Contact {
        Contact {
            label: self.link.clone(),
            point: Vector3::from(self.p),
            normal: Vector3::from(self.n),
            kind: ContactKind::HardFinger,
        }
    }
}

/// The result of one closing simulation.
#[derive(Clone, Debug, Serialize)]
pub struct SimResult {
    /// The grasp.
    pub grasp: String,
    /// How it ended.
    pub status: SimStatus,
    /// At rest.
    pub settled: bool,
    /// At rest, the object within `held_tolerance_m` of its start, and the
    /// contacts at rest in force closure (`q_eps_unweighted` > 0); always
    /// false with a fixed object.
    pub held: bool,
    /// Simulated time (s).
    pub time_s: f64,
    /// How far the object moved (m).
    pub object_displacement_m: f64,
    /// Contacts at the end.
    pub contacts: Vec<SimContact>,
    /// Contacts per link (joint name → count of engine contact points).
    pub contacts_per_link: std::collections::BTreeMap<String, usize>,
    /// Q_eps of the force-weighted grasp wrench space.
    pub q_eps: f64,
    /// Q_eps of the unweighted (unit normal force) grasp wrench space.
    pub q_eps_unweighted: f64,
    /// max_j |(J_cᵀ f_c − (R f_t − K(q + θ0) + servo))_j| over joints off their limits (N·m).
    pub torque_balance_residual: f64,
    /// |Σ contact forces on the object| at rest (N; gravity included when on).
    pub object_force_residual: f64,
    /// Joint angles at the end (rad), in the hand's joint order.
    pub posture_rad: Vec<f64>,
    /// The tendon force used (N).
    pub tendon_force_n: f64,
    /// The opening the start posture used (rad; less than asked where a
    /// link would start inside the object).
    pub open_rad: f64,
    /// The object's final pose: rotation since the start (rows) and centre (m).
    #[serde(skip)]
    pub object_motion: (nalgebra::Matrix3<f64>, Vector3<f64>),
    /// Why it stopped early, when it did (e.g. the link starting inside the object).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

fn v(x: &Vector3<f64>) -> Vector {
    Vector::new(x.x, x.y, x.z)
}

fn n3(x: Vector) -> Vector3<f64> {
    Vector3::new(x.x, x.y, x.z)
}

fn rot(m: &Matrix4<f64>) -> Rotation {
    let c = |j: usize| Vector::new(m[(0, j)], m[(1, j)], m[(2, j)]);
    Rotation::from_mat3(&glamx::DMat3::from_cols(c(0), c(1), c(2))).normalize()
}

fn pose(m: &Matrix4<f64>) -> Pose {
    Pose::from_parts(Vector::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rot(m))
}

/// Solver iterations per step.
pub const SOLVER_ITERATIONS: usize = 16;
/// Gauss–Seidel sweeps per solver iteration (see `build`).
pub const PGS_ITERATIONS: usize = 4;

const HAND: Group = Group::GROUP_1;
const OBJECT: Group = Group::GROUP_2;

/// One hand joint in the world.
struct SimJoint {
    child: RigidBodyHandle,
    parent: RigidBodyHandle,
    /// The joint axis in the child body's frame.
    axis: Vector,
    /// Joint frame rotations in parent and child body frames.
    frame1: Rotation,
    frame2: Rotation,
    /// Tendon torque R f_t at this joint (N·m).
    torque: f64,
}

struct World {
    world: PhysicsWorld,
    joints: Vec<SimJoint>,
    links: Vec<(String, ColliderHandle, RigidBodyHandle)>,
    object: RigidBodyHandle,
    object_collider: ColliderHandle,
}

/// Register the `simulate` hand tool (scripts: `simulate(hand, grasp,
/// design, opts)`).
pub fn register(registry: &mut handopt_core::Registry) {
    registry.add_hand_tool("simulate", simulate_tool);
}

/// The `simulate` hand tool: options `tendon_force_n`, `gravity`,
/// `fixed_object`, `open_rad`, `max_time_s` (each optional); the result as
/// `handopt simulate --json` gives one grasp.
pub fn simulate_tool(
    file: &std::path::Path,
    grasp: &str,
    design: &Design,
    opts: &serde_json::Value,
) -> Result<serde_json::Value, Error> {
    let hand = TomlHand::load(file)?;
    let mut o = SimOptions::default();
    let map = opts.as_object().cloned().unwrap_or_default();
    for (k, v) in &map {
        let num = || {
            v.as_f64()
                .ok_or_else(|| Error::input("simulate", k, "a number"))
        };
        let flag = || {
            v.as_bool()
                .ok_or_else(|| Error::input("simulate", k, "true or false"))
        };
        match k.as_str() {
            "tendon_force_n" => o.tendon_force_n = num()?,
            "open_rad" => o.open_rad = num()?,
            "max_time_s" => o.max_time_s = num()?,
            "gravity" => o.gravity = flag()?,
            "fixed_object" => o.fixed_object = flag()?,
            "multibody" => o.multibody = flag()?,
            _ => {
                return Err(Error::input(
                    "simulate",
                    k,
                    "one of tendon_force_n, open_rad, max_time_s, gravity, fixed_object, multibody",
                ));
            }
        }
    }
    let r = simulate(&hand, grasp, design, &o)?;
    serde_json::to_value(&r).map_err(|e| Error::input("simulate", grasp, e.to_string()))
}

/// Simulate one grasp of a tendon-form hand closing on its object.
pub fn simulate(
    hand: &TomlHand,
    grasp: &str,
    design: &Design,
    opts: &SimOptions,
) -> Result<SimResult, Error> {
    check_options(opts)?;
    let gs = hand.grasp_system(grasp, design)?;
    let scene = hand.scene(grasp)?;
    let Actuation::Tendon { r, kt, ks } = &gs.actuation else {
        return Err(Error::input(
            &hand.file,
            "tendons",
            "a tendon-form hand ([[tendons]]): the closing simulation pulls tendons",
        ));
    };
    let Some(js) = gs.joints.as_ref() else {
        return Err(Error::input(&hand.file, "grasps", "joint-level state"));
    };
    let nq = js.posture.len();
    let nt = js.n_tendons;
    // Equal effort: τ = R f_t, every tendon at the same force.
    let tau: Vec<f64> = (0..nq)
        .map(|k| (0..nt).map(|t| r[(k, t)]).sum::<f64>() * opts.tendon_force_n)
        .collect();
    // Direct drives (servos) hold their joints at the grasp's angle.
    let servo: Vec<Option<f64>> = (0..nq)
        .map(|k| (nt..r.ncols()).find(|&a| r[(k, a)] != 0.0).map(|a| kt[a]))
        .collect();
    let limits: Vec<(f64, f64)> = hand
        .body
        .joints
        .iter()
        .map(|j| {
            j.limits
                .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI))
        })
        .collect();
    // Opened by open_rad; where that swings a link into the object (a wrap
    // around a cylinder), by less: 3/4, 1/2, 1/4, then not at all.
    let opened = |open: f64| -> Vec<f64> {
        (0..nq)
            .map(|k| {
                let q = js.posture[k];
                let o = if tau[k] != 0.0 && servo[k].is_none() {
                    open * tau[k].signum()
                } else {
                    0.0
                };
                (q - o).clamp(limits[k].0, limits[k].1)
            })
            .collect()
    };
    let mut open_used = None;
    let mut inside = String::new();
    for f in [1.0, 0.75, 0.5, 0.25, 0.0] {
        match penetrating(hand, &scene.object, &opened(opts.open_rad * f)) {
            None => {
                open_used = Some(opts.open_rad * f);
                break;
            }
            Some(link) => inside = link,
        }
    }
    let mu = gs.params.mu;
    let Some(open_used) = open_used else {
        let why = format!("link {inside} is inside the object at the grasp posture itself");
        return Ok(stopped(
            grasp,
            SimStatus::StartPenetration,
            &js.posture,
            opts,
            why,
        ));
    };
    let q_start = opened(open_used);
    // Springs −k(q + θ0) and servos as position motors: implicit, stable.
    let motors: Vec<(f64, f64)> = (0..nq)
        .map(|k| match servo[k] {
            Some(kk) => (js.posture[k], kk),
            None => (-js.preload[k], ks[k]),
        })
        .collect();
    let mut w = build(
        hand,
        &scene.object,
        &q_start,
        &tau,
        &limits,
        &motors,
        mu,
        opts,
    )?;
    let start = w.world.bodies[w.object].translation();
    let (status, time) = run(&mut w, opts, start);
    let q = angles(&w);
    let contacts = read_contacts(&w, opts.dt_s);
    let displacement = (w.world.bodies[w.object].translation() - start).length();
    let settled = status == SimStatus::Settled;
    let (q_eps, q_eps_unweighted) = wrench_quality(&gs, &contacts)?;
    // Held: at rest, in place, and the contacts at rest resist every small
    // wrench (force closure: their wrench space holds the origin inside).
    // A fixed object cannot fall out: `held` is a free object's verdict.
    let held = settled
        && !opts.fixed_object
        && q_eps_unweighted > 0.0
        && displacement <= opts.held_tolerance_m;
    let residual = torque_residual(
        hand,
        &contacts,
        &q,
        &tau,
        ks,
        &js.preload,
        &servo,
        &js.posture,
        &limits,
    );
    let mut f = contacts.iter().fold(Vector3::zeros(), |a, c| a + c.force);
    if opts.gravity && !opts.fixed_object {
        let m = w.world.bodies[w.object].mass();
        f += Vector3::new(0.0, 0.0, -9.81 * m);
    }
    let mut per_link = std::collections::BTreeMap::new();
    for (name, col, _) in &w.links {
        if let Some(pair) = w.world.contact_pair(*col, w.object_collider) {
            // Points that carry force (not the engine's speculative ones).
            let n: usize = pair
                .solver_manifolds()
                .iter()
                .map(|m| {
                    solved_points(m)
                        .iter()
                        .filter(|p| p.data.impulse > 0.0)
                        .count()
                })
                .sum();
            if n > 0 {
                per_link.insert(name.clone(), n);
            }
        }
    }
    Ok(SimResult {
        grasp: grasp.into(),
        status,
        settled,
        held,
        time_s: time,
        object_displacement_m: displacement,
        contacts,
        contacts_per_link: per_link,
        q_eps,
        q_eps_unweighted,
        torque_balance_residual: residual,
        object_force_residual: f.norm(),
        posture_rad: q,
        tendon_force_n: opts.tendon_force_n,
        open_rad: open_used,
        object_motion: object_motion(&w, &scene.object),
        reason: None,
    })
}

fn check_options(o: &SimOptions) -> Result<(), Error> {
    let checks = [
        (
            "--tendon-force",
            o.tendon_force_n,
            0.0,
            1e4,
            "a tendon force in N, > 0 and ≤ 10000",
        ),
        (
            "--open",
            o.open_rad,
            -1e-12,
            1.5,
            "an opening angle in rad, 0 to 1.5",
        ),
        (
            "--max-time",
            o.max_time_s,
            0.0,
            60.0,
            "a time limit in s, > 0 and ≤ 60",
        ),
    ];
    for (key, x, lo, hi, what) in checks {
        if !(x.is_finite() && x > lo && x <= hi) {
            return Err(Error::input(
                key,
                "",
                format!("{what}, got {}", handopt_core::short(x)),
            ));
        }
    }
    Ok(())
}

fn stopped(
    grasp: &str,
    status: SimStatus,
    q: &[f64],
    opts: &SimOptions,
    reason: String,
) -> SimResult {
    SimResult {
        grasp: grasp.into(),
        status,
        settled: false,
        held: false,
        time_s: 0.0,
        object_displacement_m: 0.0,
        contacts: Vec::new(),
        contacts_per_link: Default::default(),
        q_eps: 0.0,
        q_eps_unweighted: 0.0,
        torque_balance_residual: 0.0,
        object_force_residual: 0.0,
        posture_rad: q.to_vec(),
        tendon_force_n: opts.tendon_force_n,
        open_rad: 0.0,
        object_motion: (nalgebra::Matrix3::identity(), Vector3::zeros()),
        reason: Some(reason),
    }
}

/// The link segments (world) of the hand at posture q: (joint name, a, b, radius).
fn segments(hand: &TomlHand, q: &[f64]) -> Vec<(String, Vector3<f64>, Vector3<f64>, f64)> {
    let frames = hand.body.frames(q);
    let tree = &hand.body.tree;
    hand.body
        .joints
        .iter()
        .map(|j| {
            let link = tree.joints[j.tree].child;
            let end = tree
                .joints
                .iter()
                .find(|c| c.parent == link)
                .map_or(Vector3::zeros(), |c| {
                    c.origin.fixed_view::<3, 1>(0, 3).into_owned()
                });
            let f = &frames[link];
            let a = f.fixed_view::<3, 1>(0, 3).into_owned();
            let b = (f * end.push(1.0)).xyz();
            (j.name.clone(), a, b, j.link_radius.max(1e-3))
        })
        .collect()
}

/// The first link that starts inside the object, if any.
fn penetrating(hand: &TomlHand, object: &Object, q: &[f64]) -> Option<String> {
    for (name, a, b, r) in segments(hand, q) {
        for i in 0..=16 {
            let p = a + (b - a) * (i as f64 / 16.0);
            if let Some((.., d)) = object.closest(&p) {
                if d - r < -5e-4 {
                    return Some(name);
                }
            }
        }
    }
    None
}

fn build(
    hand: &TomlHand,
    object: &Object,
    q: &[f64],
    tau: &[f64],
    limits: &[(f64, f64)],
    motors: &[(f64, f64)],
    mu: f64,
    opts: &SimOptions,
) -> Result<World, Error> {
    let mut world = PhysicsWorld::new();
    world.gravity = if opts.gravity {
        Vector::new(0.0, 0.0, -9.81)
    } else {
        Vector::ZERO
    };
    world.integration_parameters.dt = opts.dt_s;
    // The contact impulses the engine reports fall short of the force it
    // applies by 30 % at 1 iteration, 7 % at its default 4, 2.5 % at 16
    // (measured on the known-forces test): 16.
    world.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
    // Four Gauss–Seidel sweeps per iteration: with one (the engine's
    // default) friction does not converge and fingers creep along their
    // objects at 0.01–0.03 rad/s for seconds (torque balance residual
    // 10–15 mN·m); with four every anthropomorphic16 grasp comes to rest
    // and the residual falls to ~1 mN·m.
    world.integration_parameters.num_internal_pgs_iterations = PGS_ITERATIONS;
    // No contact recycling: the engine keeps a pair's contact points while
    // the pair moves less than 5 cm (tuned for metre-sized scenes), stale
    // on 2 cm objects; with recycling the pinch ball was lost.
    world.integration_parameters.contact_recycling = false;
    let groups = |m: Group, f: Group| InteractionGroups::new(m, f, InteractionTestMode::And);
    let palm = world.insert_body(RigidBodyBuilder::fixed());
    let mut links = Vec::new();
    if let Some(slab) = palm_slab(&hand.spec.palm_outline_m) {
        if let Some(c) = ColliderBuilder::convex_hull(&slab) {
            let c = world.insert_collider(
                c.friction(mu).collision_groups(groups(HAND, OBJECT)),
                Some(palm),
            );
            links.push(("palm".to_string(), c, palm));
        }
    }
    let frames = hand.body.frames(q);
    let tree = &hand.body.tree;
    let segs = segments(hand, q);
    let mut body_of_link = std::collections::BTreeMap::new();
    for (k, j) in hand.body.joints.iter().enumerate() {
        let link = tree.joints[j.tree].child;
        let f = &frames[link];
        let (_, a, b, r) = &segs[k];
        // A link of (near) zero length (a DH row with a = d = 0, such as a
        // thumb's rotation stage) would be a body of almost no inertia
        // between two others, which an impulse-joint chain cannot hold
        // still: give it the mass of a 10 mm ball of the links' density.
        let mut builder = RigidBodyBuilder::dynamic().pose(pose(f)).can_sleep(false);
        if (b - a).norm() < 0.01 {
            builder = builder.additional_mass_properties(MassProperties::from_ball(1000.0, 0.01));
        }
        let rb = world.insert_body(builder);
        let inv = f.try_inverse().unwrap_or_else(Matrix4::identity);
        let (la, lb) = ((inv * a.push(1.0)).xyz(), (inv * b.push(1.0)).xyz());
        let c = world.insert_collider(
            ColliderBuilder::capsule_from_endpoints(v(&la), v(&lb), *r)
                .density(1000.0)
                .friction(mu)
                .collision_groups(groups(HAND, OBJECT)),
            Some(rb),
        );
        body_of_link.insert(link, rb);
        links.push((j.name.clone(), c, rb));
    }
    let mut joints = Vec::new();
    for (k, j) in hand.body.joints.iter().enumerate() {
        let tj = &tree.joints[j.tree];
        let parent = body_of_link.get(&tj.parent).copied().unwrap_or(palm);
        let child = body_of_link[&tj.child];
        let axis = v(&tj.axis.into_inner());
        // X of both joint frames along the axis: the engine's angle is q.
        let align = Rotation::from_rotation_arc(Vector::X, axis.normalize());
        let frame1 = rot(&tj.origin) * align;
        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(Pose::from_parts(
                Vector::new(tj.origin[(0, 3)], tj.origin[(1, 3)], tj.origin[(2, 3)]),
                frame1,
            ))
            .local_frame2(Pose::from_parts(Vector::ZERO, align))
            .limits(JointAxis::AngX, [limits[k].0, limits[k].1])
            .motor_model(JointAxis::AngX, MotorModel::ForceBased)
            .motor_position(
                JointAxis::AngX,
                motors[k].0,
                motors[k].1,
                opts.damping_nms_per_rad,
            )
            .contacts_enabled(false)
            .build();
        if opts.multibody {
            world.insert_multibody_joint(parent, child, joint);
        } else {
            world.insert_impulse_joint(parent, child, joint);
        }
        joints.push(SimJoint {
            child,
            parent,
            axis,
            frame1,
            frame2: align,
            torque: tau[k],
        });
    }
    let (object, object_collider) = object_body(
        &mut world,
        object,
        mu,
        groups(OBJECT, HAND),
        &hand.file,
        opts.fixed_object,
    )?;
    Ok(World {
        world,
        joints,
        links,
        object,
        object_collider,
    })
}

/// The palm outline as a 4 mm slab (its points ± 2 mm along its normal).
fn palm_slab(outline: &[[f64; 3]]) -> Option<Vec<Vector>> {
    if outline.len() < 3 {
        return None;
    }
    let p: Vec<Vector3<f64>> = outline
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect();
    // Newell's normal of the polygon.
    let mut n = Vector3::zeros();
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        n += Vector3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    let n = n.try_normalize(1e-12)?;
    Some(
        p.iter()
            .flat_map(|x| [v(&(x + n * 0.002)), v(&(x - n * 0.002))])
            .collect(),
    )
}

/// The engine frame of an object at the start: a cylinder's axis is the
/// engine cylinder's y, a box's axes its own.
fn object_rotation(o: &Object) -> Rotation {
    match o {
        Object::Cylinder { axis, .. } => {
            Rotation::from_rotation_arc(Vector::Y, v(axis).normalize())
        }
        Object::Box { axes, .. } => {
            let c = |j: usize| Vector::new(axes[(0, j)], axes[(1, j)], axes[(2, j)]);
            Rotation::from_mat3(&glamx::DMat3::from_cols(c(0), c(1), c(2))).normalize()
        }
        _ => Rotation::IDENTITY,
    }
}

fn object_body(
    world: &mut PhysicsWorld,
    o: &Object,
    mu: f64,
    groups: InteractionGroups,
    file: &str,
    fixed: bool,
) -> Result<(RigidBodyHandle, ColliderHandle), Error> {
    let pos = Pose::from_parts(v(&o.center()), object_rotation(o));
    let shape = match o {
        Object::Sphere { radius, .. } => ColliderBuilder::ball(*radius),
        Object::Cylinder { radius, length, .. } => ColliderBuilder::cylinder(length / 2.0, *radius),
        Object::Box { half, .. } => ColliderBuilder::cuboid(half.x, half.y, half.z),
        Object::Auto { .. } => {
            return Err(Error::input(
                file,
                "grasps.object",
                "an object the physics engine can build (sphere, cylinder or box); the auto object has no shape",
            ));
        }
    };
    let builder = if fixed {
        RigidBodyBuilder::fixed()
    } else {
        RigidBodyBuilder::dynamic()
    };
    let rb = world.insert_body(builder.pose(pos).can_sleep(false));
    let c = world.insert_collider(
        shape.density(500.0).friction(mu).collision_groups(groups),
        Some(rb),
    );
    Ok((rb, c))
}

/// Step until rest, divergence or the time limit. At rest: over the last
/// 0.2 s no joint moved more than 2 mrad, and the object neither more than
/// 0.1 mm nor turned more than 2 mrad (positions, not velocities: the
/// contact solver leaves velocities of a few cm/s that move nothing; the
/// turn, because a ball rolling in place keeps its centre).
fn run(w: &mut World, opts: &SimOptions, start: Vector) -> (SimStatus, f64) {
    let steps = (opts.max_time_s / opts.dt_s).ceil() as usize;
    let window = (0.2 / opts.dt_s).round().max(1.0) as usize;
    let mut reference = Snapshot::of(w, 0);
    for step in 1..=steps {
        advance(w);
        let t = step as f64 * opts.dt_s;
        let o = &w.world.bodies[w.object];
        let x = o.translation();
        if !(x.is_finite() && o.linvel().is_finite() && o.angvel().is_finite()) {
            return (SimStatus::Diverged, t);
        }
        if (x - start).length() > 0.5 {
            return (SimStatus::Lost, t);
        }
        if step - reference.step < window {
            continue;
        }
        let now = Snapshot::of(w, step);
        if now.q.iter().any(|a| !a.is_finite()) {
            return (SimStatus::Diverged, t);
        }
        let dq = now
            .q
            .iter()
            .zip(&reference.q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let dx = (now.x - reference.x).length();
        let turn = now.r.angle_between(reference.r);
        if dq < 2e-3 && dx < 1e-4 && turn < 2e-3 {
            return (SimStatus::Settled, t);
        }
        reference = now;
    }
    (SimStatus::NotSettled, steps as f64 * opts.dt_s)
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
}

/// One time step: the tendon torques on the two bodies of each joint, then
/// the engine.
fn advance(w: &mut World) {
    for j in &w.joints {
        w.world.bodies[j.child].reset_torques(true);
        w.world.bodies[j.parent].reset_torques(true);
    }
    for j in &w.joints {
        let axis_w = *w.world.bodies[j.child].rotation() * j.axis;
        w.world.bodies[j.child].add_torque(axis_w * j.torque, true);
        w.world.bodies[j.parent].add_torque(-axis_w * j.torque, true);
    }
    w.world.step();
}

/// The object's rotation since the start and its final centre.
fn object_motion(w: &World, start: &Object) -> (nalgebra::Matrix3<f64>, Vector3<f64>) {
    let b = &w.world.bodies[w.object];
    let r0 = object_rotation(start);
    let d = *b.rotation() * r0.inverse();
    let m = glamx::DMat3::from_quat(d);
    let r = nalgebra::Matrix3::from_fn(|i, j| m.col(j)[i]);
    (r, n3(b.translation()))
}

/// The scene of a simulation's end for pictures: the links at the final
/// posture, the object moved with its body, the simulated contacts.
pub fn final_scene(hand: &TomlHand, result: &SimResult) -> Result<handopt_model::Scene, Error> {
    let mut scene = hand.scene(&result.grasp)?;
    let frames = hand.body.frames(&result.posture_rad);
    let (chains, radii) = hand.body.chains(&frames);
    scene.chains = chains;
    scene.radii = radii;
    if result.status != SimStatus::StartPenetration {
        let (r, c) = result.object_motion;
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
    scene.contacts = result.contacts.iter().map(SimContact::contact).collect();
    scene.gaps = vec![0.0; scene.contacts.len()];
    Ok(scene)
}

/// Joint angles from the bodies' rotations (the engine's revolute angle).
fn angles(w: &World) -> Vec<f64> {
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

/// The link–object contacts, merged per link.
fn read_contacts(w: &World, dt: f64) -> Vec<SimContact> {
    let mut out = Vec::new();
    for (name, col, _) in &w.links {
        let Some(pair) = w.world.contact_pair(*col, w.object_collider) else {
            continue;
        };
        if !pair.has_any_active_contact() {
            continue;
        }
        // Sign: the normal points from collider1 to collider2.
        let link_first = pair.collider1 == *col;
        let c1 = &w.world.colliders[pair.collider1];
        let (mut fsum, mut psum, mut fn_sum) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        let mut nsum = Vector3::zeros();
        for m in pair.solver_manifolds() {
            let n_in = if link_first {
                n3(m.data.normal)
            } else {
                -n3(m.data.normal)
            };
            let points = solved_points(m);
            for pt in &points {
                let fnorm = pt.data.impulse / dt;
                let p = n3(c1.position().transform_point(pt.local_p1));
                fsum += n_in * fnorm;
                psum += p * fnorm;
                fn_sum += fnorm;
                nsum += n_in * fnorm;
            }
            // The friction acts on body 1; on the object it is the opposite
            // when the link is body 1.
            let t = manifold_friction(&points) / dt;
            fsum += if link_first { -t } else { t };
        }
        if fn_sum <= 0.0 {
            continue;
        }
        let n = nsum.try_normalize(1e-15).unwrap_or(Vector3::z());
        let p = psum / fn_sum;
        let tangential = (fsum - n * fsum.dot(&n)).norm();
        out.push(SimContact {
            link: name.clone(),
            p: [p.x, p.y, p.z],
            n: [n.x, n.y, n.z],
            normal_force: fsum.dot(&n),
            tangential_force: tangential,
            force: fsum,
        });
    }
    out
}

/// The points of a manifold the solver used this step (those its solver
/// contacts name). The others keep the impulses of the last step they were
/// solved in: a cylinder on the palm slab gives a five-point manifold of
/// which four are solved, and reading the fifth counted a stale force.
fn solved_points(m: &ContactManifold) -> Vec<&TrackedContact<ContactData>> {
    m.data
        .solver_contacts
        .iter()
        .filter_map(|c| m.points.get((c.contact_id[0] & !NEW_CONTACT_BIT) as usize))
        .collect()
}

/// The world friction impulse of one manifold's solved points over the
/// whole step. The engine applies friction once per manifold and reports,
/// on each of its points, the last substep's friction impulse in world
/// coordinates (the same on every point) beside each point's step total
/// and last-substep normal impulse; the step total of the friction is not
/// filled in. At rest every substep applies the same impulses, so the
/// step's friction is the last substep's scaled by the ratio of the normal
/// impulses (for the normal this ratio is the substep count, 16).
fn manifold_friction(points: &[&TrackedContact<ContactData>]) -> Vector3<f64> {
    let (total, last) = points.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + p.data.impulse, b + p.data.warmstart_impulse)
    });
    match points.iter().find(|p| p.data.warmstart_impulse > 0.0) {
        Some(p) if last > 0.0 => n3(p.data.warmstart_tangent_world) * (total / last),
        _ => Vector3::zeros(),
    }
}

/// The grasp system with the simulated contacts in place of the file's.
fn simulated_system(gs: &GraspSystem, contacts: &[SimContact]) -> GraspSystem {
    let mut g = gs.clone();
    g.contacts = contacts.iter().map(SimContact::contact).collect();
    g
}

/// The primitive wrenches of the simulated contacts (torques divided by
/// the grasp's torque scale): each cone edge scaled by its contact's normal
/// force when `weighted`, unit normal components otherwise.
fn wrench_points(
    gs: &GraspSystem,
    contacts: &[SimContact],
    weighted: bool,
) -> Result<Vec<[f64; 6]>, Error> {
    let g = simulated_system(gs, contacts);
    let forces: Vec<f64> = contacts.iter().map(|c| c.normal_force).collect();
    let w =
        handopt_metrics::wrench::weighted_wrenches(&g, &g.params, weighted.then_some(&forces[..]))?;
    Ok((0..w.nrows())
        .map(|i| std::array::from_fn(|k| w[(i, k)]))
        .collect())
}

/// Q_eps of the force-weighted and of the unweighted wrench space of the
/// simulated contacts (the grasp's μ, cone edges and torque scale).
fn wrench_quality(gs: &GraspSystem, contacts: &[SimContact]) -> Result<(f64, f64), Error> {
    if contacts.is_empty() {
        return Ok((0.0, 0.0));
    }
    let q = |weighted| -> Result<f64, Error> {
        let pts = wrench_points(gs, contacts, weighted)?;
        Ok(handopt_metrics::gws::evaluate_points(&pts, false).q_eps)
    };
    Ok((q(true)?, q(false)?))
}

/// The force-weighted wrench points of a simulation's contacts (for the
/// GWS pictures) and the grasp's torque scale ρ.
pub fn weighted_wrench_points(
    hand: &TomlHand,
    design: &Design,
    result: &SimResult,
) -> Result<(Vec<[f64; 6]>, f64), Error> {
    let gs = hand.grasp_system(&result.grasp, design)?;
    if result.contacts.is_empty() {
        return Ok((Vec::new(), gs.torque_scale));
    }
    Ok((wrench_points(&gs, &result.contacts, true)?, gs.torque_scale))
}

/// The joint torque balance at rest: J_cᵀ f_c (the torques the contact
/// forces on the links exert: −force on the object) against the actuation
/// R f_t − K(q + θ0), servos k(q* − q); joints at a limit are left out.
fn torque_residual(
    hand: &TomlHand,
    contacts: &[SimContact],
    q: &[f64],
    tau: &[f64],
    ks: &[f64],
    preload: &[f64],
    servo: &[Option<f64>],
    target: &[f64],
    limits: &[(f64, f64)],
) -> f64 {
    let frames = hand.body.frames(q);
    let nq = q.len();
    let mut jt_f = vec![0.0; nq];
    for c in contacts {
        let Some(k) = hand.body.joints.iter().position(|j| j.name == c.link) else {
            continue;
        };
        let link = hand.body.tree.joints[hand.body.joints[k].tree].child;
        let mut jac = DMatrix::zeros(3, nq);
        hand.body
            .jacobian_into(&frames, link, &Vector3::from(c.p), 0, &mut jac);
        // The object pushes the link with −force.
        let f = -c.force;
        for j in 0..nq {
            jt_f[j] += jac[(0, j)] * f.x + jac[(1, j)] * f.y + jac[(2, j)] * f.z;
        }
    }
    (0..nq)
        .filter(|&k| q[k] > limits[k].0 + 1e-3 && q[k] < limits[k].1 - 1e-3)
        .map(|k| {
            let act = match servo[k] {
                Some(kk) => kk * (target[k] - q[k]),
                None => tau[k] - ks[k] * (q[k] + preload[k]),
            };
            // Statics: actuation + contact torques = 0.
            (act + jt_f[k]).abs()
        })
        .fold(0.0, f64::max)
}
