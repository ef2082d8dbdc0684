//! The data of a view: per grasp the hand as the engine collides it at the
//! grasp posture, its link frames and joint axes, the object, the planned
//! contacts with their normals, friction and the compliant model's forces,
//! the grasp wrench space's primitive wrenches and Q_eps, and (with a
//! simulation) its phases frame by frame and its resistance. The page
//! (`viewer.js`) draws what this holds and computes nothing of its own but
//! the hulls it draws.

use crate::sim::{SimPhase, SimRun};
use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use handopt_model::object::Object;
use handopt_sim::shapes::{Capsule, capsules, palm, planned_forces};
use handopt_sim::{Frame, SimOptions};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// The schema name of a view's data.
pub const SCHEMA: &str = "handopt-view/1";

/// A view: its hand and grasps.
#[derive(Clone, Debug, Serialize)]
pub struct View {
    pub schema: &'static str,
    /// The hand's name and file.
    pub hand: String,
    pub file: String,
    pub grasps: Vec<GraspView>,
}

/// One grasp.
#[derive(Clone, Debug, Serialize)]
pub struct GraspView {
    pub name: String,
    /// Friction coefficient.
    pub mu: f64,
    /// Q_eps of the planned contacts (the `q_eps` metric's value).
    pub q_eps: f64,
    /// The torque scale ρ the wrench space's torques are divided by (m).
    pub torque_scale_m: f64,
    /// The link capsules at the grasp posture.
    pub links: Vec<LinkView>,
    /// Every link's world frame at the grasp posture (as `handopt hand frames`).
    pub frames: Vec<LinkFrame>,
    /// Every hand joint's axis at the grasp posture.
    pub joints: Vec<JointAxis>,
    /// The palm's collision slab's vertices (m), if it has one.
    pub palm: Option<Vec<[f64; 3]>>,
    pub object: ObjectView,
    pub contacts: Vec<ContactView>,
    /// What the compliant model's forces are for (e.g. "10 N per tendon"),
    /// or why there are none.
    pub model_forces: String,
    /// The grasp wrench space's primitive wrenches: force parts (N) and
    /// torque parts (÷ ρ, N), one per friction-cone edge of unit normal force.
    pub gws_force: Vec<[f64; 3]>,
    pub gws_torque: Vec<[f64; 3]>,
    /// The closing simulation of this grasp, when given.
    pub sim: Option<SimView>,
}

/// A link's capsule.
#[derive(Clone, Debug, Serialize)]
pub struct LinkView {
    /// The joint moving the link.
    pub name: String,
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub radius_m: f64,
}

/// A link frame: 4 × 4, row-major.
#[derive(Clone, Debug, Serialize)]
pub struct LinkFrame {
    pub name: String,
    pub frame: [f64; 16],
}

/// A joint axis.
#[derive(Clone, Debug, Serialize)]
pub struct JointAxis {
    pub name: String,
    pub origin: [f64; 3],
    pub axis: [f64; 3],
}

/// The object: `sphere`, `cylinder` (its axis the local y), `box` or
/// `point` (an auto object, its contacts' centroid).
#[derive(Clone, Debug, Serialize)]
pub struct ObjectView {
    pub kind: &'static str,
    pub center: [f64; 3],
    /// Local to world, row-major.
    pub rotation: [f64; 9],
    /// Full extents along the local axes (m): a sphere's and cylinder's
    /// diameters, a cylinder's length along y.
    pub size: [f64; 3],
}

/// A planned contact.
#[derive(Clone, Debug, Serialize)]
pub struct ContactView {
    pub label: String,
    pub p: [f64; 3],
    /// Inward normal.
    pub n: [f64; 3],
    /// The compliant model's force on the object (N), if it has one.
    pub force: Option<[f64; 3]>,
}

/// A closing simulation.
#[derive(Clone, Debug, Serialize)]
pub struct SimView {
    pub engine: String,
    pub status: String,
    pub held: bool,
    /// Its effort, as a reader says it.
    pub effort: String,
    pub phases: Vec<PhaseView>,
    /// The resistance per direction, if measured.
    pub resist: Option<Vec<ResistView>>,
    /// Why the resistance is missing, when it was asked.
    pub resist_reason: Option<String>,
}

/// A phase: its frames (its end alone without a trajectory).
#[derive(Clone, Debug, Serialize)]
pub struct PhaseView {
    pub name: &'static str,
    pub status: String,
    pub time_s: f64,
    /// Q_eps of the phase's end, force-weighted (the JSON's `q_eps`).
    pub q_eps: f64,
    /// The wrench space it scores: the primitive wrenches of the engine's
    /// contacts at the phase's end, each scaled by its normal force (force
    /// parts, N; torque parts ÷ ρ, N); empty without contacts.
    pub gws_force: Vec<[f64; 3]>,
    pub gws_torque: Vec<[f64; 3]>,
    pub frames: Vec<FrameView>,
}

/// One frame: the links' capsule ends (6 numbers per link, in `links`'
/// order), the object's centre and rotation since the start, the contacts
/// (6 numbers each: point, force on the object), the fixture's wrench.
#[derive(Clone, Debug, Serialize)]
pub struct FrameView {
    pub t: f64,
    pub links: Vec<f64>,
    pub x: [f64; 3],
    pub r: [f64; 4],
    pub contacts: Vec<f64>,
    pub fixture: Option<[f64; 6]>,
    /// Distance (m) and turn (rad) from the planned pose.
    pub dx: f64,
    pub turn: f64,
}

/// One resistance direction.
#[derive(Clone, Debug, Serialize)]
pub struct ResistView {
    /// [fx, fy, fz, mx/ρ, my/ρ, mz/ρ].
    pub wrench: [f64; 6],
    pub resisted: f64,
    /// slip, compliance, cap or diverged.
    pub limit: String,
}

/// Rounded to `d` decimals (the page's numbers: µm, 0.1 mN).
fn round(x: f64, d: i32) -> f64 {
    let s = 10f64.powi(d);
    (x * s).round() / s
}

fn m3(v: &Vector3<f64>) -> [f64; 3] {
    [round(v.x, 7), round(v.y, 7), round(v.z, 7)]
}

/// Build the view of `grasps` of a hand at a design, with their
/// simulations where given (`sims`, checked against the hand by
/// [`crate::sim::read`]).
pub fn build(
    hand: &TomlHand,
    design: &Design,
    grasps: &[String],
    sims: &[SimRun],
    opts: &SimOptions,
) -> Result<View, Error> {
    let grasps = grasps
        .iter()
        .map(|g| {
            let sim = sims.iter().find(|s| &s.grasp == g);
            grasp_view(hand, design, g, sim, opts)
        })
        .collect::<Result<_, _>>()?;
    Ok(View {
        schema: SCHEMA,
        hand: hand.spec.name.clone(),
        file: hand.file.clone(),
        grasps,
    })
}

fn grasp_view(
    hand: &TomlHand,
    design: &Design,
    grasp: &str,
    sim: Option<&SimRun>,
    opts: &SimOptions,
) -> Result<GraspView, Error> {
    let gs = hand.grasp_system(grasp, design)?;
    let scene = hand.scene(grasp)?;
    let q = hand.grasp_posture(grasp)?;
    let object = scene.object.clone();
    let forces = planned_forces(hand, grasp, design, opts)?;
    let contacts = scene
        .contacts
        .iter()
        .enumerate()
        .map(|(i, c)| ContactView {
            label: c.label.clone(),
            p: m3(&c.point),
            n: m3(&c.normal),
            force: forces.as_ref().map(|f| f4(&f[i])),
        })
        .collect();
    let w = handopt_metrics::wrench::primitive_wrenches(&gs, &gs.params)?;
    let q_eps = handopt_metrics::gws::evaluate(&gs, &gs.params, false)?.q_eps;
    let part = |k: usize| -> Vec<[f64; 3]> {
        (0..w.nrows())
            .map(|i| std::array::from_fn(|j| round(w[(i, k + j)], 6)))
            .collect()
    };
    let model_forces = match &forces {
        Some(_) => effort(opts),
        None => "none: the closing cannot drive this hand (no tendons, or coupled joints)".into(),
    };
    Ok(GraspView {
        name: grasp.into(),
        mu: gs.params.mu,
        q_eps,
        torque_scale_m: gs.torque_scale * gs.length_unit.metres(),
        links: capsules(hand, &q).iter().map(link_view).collect(),
        frames: link_frames(hand, &q),
        joints: joint_axes(hand, &q),
        palm: palm(hand, &object.center()).map(|p| p.iter().map(m3).collect()),
        object: object_view(&object),
        contacts,
        model_forces,
        gws_force: part(0),
        gws_torque: part(3),
        sim: sim.map(|s| sim_view(hand, design, s)).transpose()?,
    })
}

fn f4(v: &Vector3<f64>) -> [f64; 3] {
    [round(v.x, 4), round(v.y, 4), round(v.z, 4)]
}

fn effort(opts: &SimOptions) -> String {
    handopt_sim::EffortUsed::phrase(Some(opts.tendon_force_n), opts.stroke_m, None)
}

fn link_view(c: &Capsule) -> LinkView {
    LinkView {
        name: c.link.clone(),
        a: m3(&c.a),
        b: m3(&c.b),
        radius_m: c.radius_m,
    }
}

fn link_frames(hand: &TomlHand, q: &[f64]) -> Vec<LinkFrame> {
    let frames = hand.body.frames(q);
    hand.body
        .tree
        .links
        .iter()
        .zip(&frames)
        .map(|(name, m)| LinkFrame {
            name: name.clone(),
            frame: std::array::from_fn(|k| m[(k / 4, k % 4)]),
        })
        .collect()
}

fn joint_axes(hand: &TomlHand, q: &[f64]) -> Vec<JointAxis> {
    let frames = hand.body.frames(q);
    let tree = &hand.body.tree;
    hand.body
        .joints
        .iter()
        .map(|j| {
            let tj = &tree.joints[j.tree];
            let at = frames[tj.parent] * tj.origin;
            let r = at.fixed_view::<3, 3>(0, 0).into_owned();
            JointAxis {
                name: j.name.clone(),
                origin: m3(&at.fixed_view::<3, 1>(0, 3).into_owned()),
                axis: m3(&(r * tj.axis.into_inner())),
            }
        })
        .collect()
}

fn object_view(o: &Object) -> ObjectView {
    let rows = |m: &Matrix3<f64>| std::array::from_fn(|k| m[(k / 3, k % 3)]);
    let (kind, rotation, size) = match o {
        Object::Sphere { radius, .. } => ("sphere", Matrix3::identity(), [2.0 * radius; 3]),
        Object::Cylinder {
            axis,
            radius,
            length,
            ..
        } => {
            let r =
                nalgebra::Rotation3::rotation_between(&Vector3::y(), axis).unwrap_or_else(|| {
                    nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                });
            (
                "cylinder",
                r.into_inner(),
                [2.0 * radius, *length, 2.0 * radius],
            )
        }
        Object::Box { half, axes, .. } => {
            ("box", *axes, [2.0 * half.x, 2.0 * half.y, 2.0 * half.z])
        }
        Object::Auto { .. } => ("point", Matrix3::identity(), [0.0; 3]),
    };
    ObjectView {
        kind,
        center: m3(&o.center()),
        rotation: rows(&rotation),
        size,
    }
}

fn sim_view(hand: &TomlHand, design: &Design, s: &SimRun) -> Result<SimView, Error> {
    let mut phases = vec![phase_view(hand, design, &s.grasp, "closing", &s.closing)?];
    if let Some(r) = &s.release {
        phases.push(phase_view(hand, design, &s.grasp, "release", r)?);
    }
    let resist = s.resist.as_ref().and_then(|r| r.as_ref()).map(|r| {
        r.directions
            .iter()
            .map(|d| ResistView {
                wrench: d.wrench,
                resisted: round(d.resisted, 4),
                limit: d.limit.clone(),
            })
            .collect()
    });
    Ok(SimView {
        engine: s.settings.engine.clone(),
        status: s.status.clone(),
        held: s.held,
        effort: s.effort(),
        phases,
        resist,
        resist_reason: s.resist_reason.clone(),
    })
}

fn phase_view(
    hand: &TomlHand,
    design: &Design,
    grasp: &str,
    name: &'static str,
    p: &SimPhase,
) -> Result<PhaseView, Error> {
    let frames = match &p.trajectory {
        Some(t) => t.iter().map(|f| frame_view(hand, f)).collect(),
        None => vec![frame_view(hand, &p.end())],
    };
    let (w, _) = handopt_sim::wrench_points_of(hand, design, grasp, &p.contacts)?;
    let part = |k: usize| -> Vec<[f64; 3]> {
        w.iter()
            .map(|r| std::array::from_fn(|j| round(r[k + j], 6)))
            .collect()
    };
    Ok(PhaseView {
        name,
        status: p.status.clone(),
        time_s: p.time_s,
        q_eps: p.q_eps,
        gws_force: part(0),
        gws_torque: part(3),
        frames,
    })
}

fn frame_view(hand: &TomlHand, f: &Frame) -> FrameView {
    let links = capsules(hand, &f.posture_rad)
        .iter()
        .flat_map(|c| m3(&c.a).into_iter().chain(m3(&c.b)))
        .collect();
    let contacts = f
        .contacts
        .iter()
        .flat_map(|c| {
            let p = m3(&Vector3::from(c.p));
            let v = f4(&Vector3::from(c.f));
            p.into_iter().chain(v)
        })
        .collect();
    let q = f.object_rotation;
    FrameView {
        t: round(f.t_s, 4),
        links,
        x: m3(&Vector3::from(f.object_center_m)),
        r: std::array::from_fn(|k| round(q[k], 7)),
        contacts,
        fixture: f.fixture.map(|w| std::array::from_fn(|k| round(w[k], 5))),
        dx: round(f.object_displacement_m, 7),
        turn: round(f.object_turn_rad, 6),
    }
}
