//! The engine's world of one closing: the palm, the links as capsules on
//! revolute joints of the kinematic tree, the springs and servos as joint
//! motors, the object; the engine settings and why each.

use crate::effort::Tendons;
use crate::options::SimOptions;
use handopt_core::Error;
use handopt_model::TomlHand;
use handopt_model::object::Object;
use handopt_model::tree::Motion;
use nalgebra::{Matrix4, Vector3};
use rapier3d_f64::prelude::*;

pub(crate) fn v(x: &Vector3<f64>) -> Vector {
    Vector::new(x.x, x.y, x.z)
}

pub(crate) fn n3(x: Vector) -> Vector3<f64> {
    Vector3::new(x.x, x.y, x.z)
}

fn rot(m: &Matrix4<f64>) -> Rotation {
    let c = |j: usize| Vector::new(m[(0, j)], m[(1, j)], m[(2, j)]);
    Rotation::from_mat3(&glamx::DMat3::from_cols(c(0), c(1), c(2))).normalize()
}

fn pose(m: &Matrix4<f64>) -> Pose {
    Pose::from_parts(Vector::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rot(m))
}

/// Gauss–Seidel sweeps per solver iteration (see [`build`]).
pub const PGS_ITERATIONS: usize = 4;

const HAND: Group = Group::GROUP_1;
const OBJECT: Group = Group::GROUP_2;

/// One hand joint in the world.
#[derive(Clone)]
pub(crate) struct SimJoint {
    pub child: RigidBodyHandle,
    pub parent: RigidBodyHandle,
    /// The joint axis in the child body's frame.
    pub axis: Vector,
    /// Joint frame rotations in parent and child body frames.
    pub frame1: Rotation,
    pub frame2: Rotation,
    /// Tendon torque R f_t at this joint (N·m).
    pub torque: f64,
}

/// The world of one closing.
pub(crate) struct World {
    pub world: PhysicsWorld,
    pub joints: Vec<SimJoint>,
    /// (name, collider, body) of the palm ("palm") and each link (the
    /// joint moving it).
    pub links: Vec<(String, ColliderHandle, RigidBodyHandle)>,
    pub object: RigidBodyHandle,
    pub object_collider: ColliderHandle,
    /// Under a stroke, the tendons whose tensions follow the posture: the
    /// joints' torques are recomputed every step. None under equal force.
    pub tendons: Option<Tendons>,
}

/// What a world is built from.
pub(crate) struct Setup<'a> {
    pub hand: &'a TomlHand,
    pub object: &'a Object,
    /// Start posture (rad).
    pub q: &'a [f64],
    /// The tendons and their effort (R f_t per joint at a posture).
    pub tendons: &'a Tendons,
    pub limits: &'a [(f64, f64)],
    /// (target angle, stiffness) of each joint's motor: a spring −k(q + θ0)
    /// or a servo k(q* − q).
    pub motors: &'a [(f64, f64)],
    pub mu: f64,
    /// The object starts fixed (phase 1) or free.
    pub object_fixed: bool,
}

/// The engine settings of a closing and why each. Time step 1 ms by
/// default (a 15 Hz finger mode, ten times faster contact dynamics);
/// `iterations` solver iterations (substeps; default 32: at 16 the
/// released grasps still moved with the substep, docs/physics.md, "Closing
/// simulations"); four Gauss–Seidel sweeps each
/// (with one, friction does not converge and fingers creep along their
/// objects for seconds); no contact recycling (the engine's 5 cm reuse
/// distance is for metre-sized scenes); the contact stiffness as one
/// natural frequency for contacts with moving and with fixed bodies (the
/// engine's 30/60 Hz defaults soften 10 g phalanges to ~350 N/m: contacts
/// sank millimetres in), so releasing the object in phase 2 does
/// not change the contacts' stiffness.
fn configure(p: &mut IntegrationParameters, opts: &SimOptions) {
    p.dt = opts.dt_s;
    p.num_solver_iterations = opts.iterations;
    p.num_internal_pgs_iterations = PGS_ITERATIONS;
    p.contact_recycling = false;
    let soft = SpringCoefficients::new(
        opts.contact_hz,
        SpringCoefficients::<Real>::contact_defaults().damping_ratio,
    );
    p.contact_softness = soft;
    p.static_contact_softness = soft;
    // The engine's length unit stays at 1 m (its speculative contacts
    // reach 2 cm, more than a link moves in a step at the largest tendon
    // force). Measured: at 1 cm, 40 N put both fingers of the two-finger
    // case through their ball.
}

/// Gravity along a unit direction (world), 9.81 m/s².
pub(crate) fn set_gravity(w: &mut World, dir: Option<Vector3<f64>>) {
    w.world.gravity = dir.map_or(Vector::ZERO, |d| v(&(d * 9.81)));
}

/// Build the world. Links touch only the object (and the palm touches only
/// the object); joints are impulse joints (or multibody joints).
pub(crate) fn build(s: &Setup, opts: &SimOptions) -> Result<World, Error> {
    let hand = s.hand;
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    configure(&mut world.integration_parameters, opts);
    let palm = world.insert_body(RigidBodyBuilder::fixed());
    let mut links = Vec::new();
    if let Some(slab) = palm_slab(&hand.spec.palm_outline_m, Some(&s.object.center())) {
        if let Some(c) = ColliderBuilder::convex_hull(&slab) {
            let c = world.insert_collider(
                c.friction(s.mu).collision_groups(groups(HAND, OBJECT)),
                Some(palm),
            );
            links.push(("palm".to_string(), c, palm));
        }
    }
    let frames = hand.body.frames(s.q);
    let tree = &hand.body.tree;
    let segs = segments(hand, s.q);
    let mut body_of_link = std::collections::BTreeMap::new();
    for (k, j) in hand.body.joints.iter().enumerate() {
        let link = tree.joints[j.tree].child;
        let f = &frames[link];
        let (_, a, b, r) = &segs[k];
        // A link of (near) zero length (a DH row with a = d = 0, such as a
        // thumb's rotation stage) would be a body of almost no inertia
        // between two others, which an impulse-joint chain cannot hold
        // still: give it the mass of a 10 mm ball of the links' density.
        // CCD: a closing at the largest tendon force must not pass a link
        // through the object in one step.
        let mut builder = RigidBodyBuilder::dynamic()
            .pose(pose(f))
            .can_sleep(false)
            .ccd_enabled(true);
        if (b - a).norm() < 0.01 {
            builder = builder.additional_mass_properties(MassProperties::from_ball(1000.0, 0.01));
        }
        let rb = world.insert_body(builder);
        let inv = f.try_inverse().unwrap_or_else(Matrix4::identity);
        let (la, lb) = ((inv * a.push(1.0)).xyz(), (inv * b.push(1.0)).xyz());
        let c = world.insert_collider(
            ColliderBuilder::capsule_from_endpoints(v(&la), v(&lb), *r)
                .density(1000.0)
                .friction(s.mu)
                .collision_groups(groups(HAND, OBJECT)),
            Some(rb),
        );
        body_of_link.insert(link, rb);
        links.push((j.name.clone(), c, rb));
    }
    let joints = insert_joints(&mut world, s, opts, &frames, &body_of_link, palm)?;
    let (object, object_collider) =
        object_body(&mut world, s.object, s.mu, &hand.file, s.object_fixed)?;
    Ok(World {
        world,
        joints,
        links,
        object,
        object_collider,
        tendons: s.tendons.vary().then(|| s.tendons.clone()),
    })
}

fn groups(m: Group, f: Group) -> InteractionGroups {
    InteractionGroups::new(m, f, InteractionTestMode::And)
}

/// The body a link is attached to: its own, or (through fixed joints) the
/// nearest ancestor's; the palm at the root.
fn carrier(
    hand: &TomlHand,
    link: usize,
    body_of_link: &std::collections::BTreeMap<usize, RigidBodyHandle>,
) -> Option<(usize, RigidBodyHandle)> {
    let tree = &hand.body.tree;
    let mut l = link;
    loop {
        if let Some(&b) = body_of_link.get(&l) {
            return Some((l, b));
        }
        l = tree.joints[tree.parent_joint(l)?].parent;
    }
}

fn insert_joints(
    world: &mut PhysicsWorld,
    s: &Setup,
    opts: &SimOptions,
    frames: &[Matrix4<f64>],
    body_of_link: &std::collections::BTreeMap<usize, RigidBodyHandle>,
    palm: RigidBodyHandle,
) -> Result<Vec<SimJoint>, Error> {
    let hand = s.hand;
    let tree = &hand.body.tree;
    let tau = s.tendons.torques(s.q);
    let mut joints = Vec::new();
    for (k, j) in hand.body.joints.iter().enumerate() {
        let tj = &tree.joints[j.tree];
        if tj.motion != Motion::Rotation {
            return Err(Error::input(
                &hand.file,
                &j.key,
                "a revolute joint: the closing simulation has no prismatic joints",
            ));
        }
        // A mimic joint moves free here: rapier has no joint coupling, and
        // `simulate` refuses a coupled hand in rapier before it runs (its
        // world is built for the start's penetration test alone).
        // The joint's frame in its parent body's frame: through fixed
        // joints (a URDF's rotated root joint) to the body that carries it.
        let (parent_link, parent) = match carrier(hand, tj.parent, body_of_link) {
            Some((l, b)) => (Some(l), b),
            None => (None, palm),
        };
        let parent_pose = parent_link.map_or_else(Matrix4::identity, |l| frames[l]);
        let inv = parent_pose.try_inverse().unwrap_or_else(Matrix4::identity);
        let origin = inv * frames[tj.parent] * tj.origin;
        let child = body_of_link[&tj.child];
        let axis = v(&tj.axis.into_inner());
        // X of both joint frames along the axis: the engine's angle is q.
        let align = Rotation::from_rotation_arc(Vector::X, axis.normalize());
        let frame1 = rot(&origin) * align;
        let (target, stiffness) = s.motors[k];
        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(Pose::from_parts(
                Vector::new(origin[(0, 3)], origin[(1, 3)], origin[(2, 3)]),
                frame1,
            ))
            .local_frame2(Pose::from_parts(Vector::ZERO, align))
            .limits(JointAxis::AngX, [s.limits[k].0, s.limits[k].1])
            .motor_model(JointAxis::AngX, MotorModel::ForceBased)
            .motor_position(JointAxis::AngX, target, stiffness, opts.damping_nms_per_rad)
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
    Ok(joints)
}

/// The palm outline as a 4 mm slab behind its plane, on the side away from
/// the object (an object resting on the palm touches its surface; a slab
/// centred on the plane put 2 mm of it inside the power grasp's cylinder;
/// without an object, behind the outline's own normal).
pub(crate) fn palm_slab(
    outline: &[[f64; 3]],
    object: Option<&Vector3<f64>>,
) -> Option<Vec<Vector>> {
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
    let mut n = n.try_normalize(1e-12)?;
    if object.is_some_and(|o| n.dot(&(o - p[0])) < 0.0) {
        n = -n;
    }
    Some(p.iter().flat_map(|x| [v(x), v(&(x - n * 0.004))]).collect())
}

/// The engine frame of an object at the start: a cylinder's axis is the
/// engine cylinder's y, a box's axes its own.
pub(crate) fn object_rotation(o: &Object) -> Rotation {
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
    let rb = world.insert_body(builder.pose(pos).can_sleep(false).ccd_enabled(true));
    let c = world.insert_collider(
        shape
            .density(500.0)
            .friction(mu)
            .collision_groups(groups(OBJECT, HAND))
            // Every pair touches the object: its contacts go through the
            // hard-finger model (crate::contacts::HardFinger).
            .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS),
        Some(rb),
    );
    Ok((rb, c))
}

/// Free a fixed object (the release of phase 2): a dynamic body with its
/// collider's mass, at rest.
pub(crate) fn release(w: &mut World) {
    let b = &mut w.world.bodies[w.object];
    b.set_body_type(RigidBodyType::Dynamic, true);
    b.set_linvel(Vector::ZERO, true);
    b.set_angvel(Vector::ZERO, true);
}

/// The link segments (world) of the hand at posture q: (joint name, a, b, radius).
pub(crate) fn segments(
    hand: &TomlHand,
    q: &[f64],
) -> Vec<(String, Vector3<f64>, Vector3<f64>, f64)> {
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

/// The first collider (a link's joint name, or "palm") that starts inside
/// the object by more than 0.5 mm, with its depth (m), if any: the engine's
/// own shapes, exact distances.
pub(crate) fn start_penetration(w: &World) -> Option<(String, f64)> {
    let o = &w.world.colliders[w.object_collider];
    for (name, c, _) in &w.links {
        let c = &w.world.colliders[*c];
        let hit = rapier3d_f64::parry::query::contact(
            c.position(),
            c.shape(),
            o.position(),
            o.shape(),
            0.0,
        );
        if let Ok(Some(contact)) = hit {
            if contact.dist < -5e-4 {
                return Some((name.clone(), -contact.dist));
            }
        }
    }
    None
}
