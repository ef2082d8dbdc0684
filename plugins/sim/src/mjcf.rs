//! MJCF export: the model `handopt simulate` closes, as a
//! MuJoCo model a researcher can open, script and simulate.
//!
//! What is written, and how it maps the article's Eq. 19
//! (τ = R f_t − K(q + θ0) − τ_d q̇):
//! - the kinematic tree as nested bodies (`pos`, `quat` of each joint's
//!   origin in its parent's frame), `hinge`/`slide` joints on their axes
//!   with their ranges, `stiffness` = k and `springref` = −θ0 (MuJoCo's
//!   spring is −k(q − springref)), `damping` = the simulation's τ_d;
//! - one capsule per link along its segment with the phalanx radius, and
//!   the palm as the 4 mm slab `simulate` builds (a convex mesh), the same
//!   shapes the closing uses (a link under 5 mm thick given the mass of an
//!   8 mm one: [`THIN_LINK_M`]); links touch only the object (contype 1,
//!   conaffinity 0 on the hand; 0 and 1 on the object that is touched), the grasp's
//!   contact model (hard finger: `condim` 3, Coulomb friction μ; soft
//!   finger: `condim` 4 with its torsional friction), as stiff as MuJoCo allows at the
//!   time step (see [`stiff_defaults`]), and MuJoCo's no-slip pass (10
//!   iterations) so that static friction holds;
//! - one fixed tendon per handopt tendon, its coefficients the design's
//!   pulley radii (so its moment arms are R), and a `motor` on it whose
//!   control is the tendon force in N; a direct drive is a `position`
//!   actuator of its servo stiffness; a mimic joint is a joint `equality`
//!   (the design's multiplier: a `coupling` parameter where the file sets one);
//! - with a grasp: the object as a free body at its planned pose, held by
//!   the weld `hold`, and its fixed (mocap) twin `object_fixture`, which the
//!   links touch while the object is held (phase 1): to release (phase 2),
//!   deactivate the weld and give the object the twin's collision bits
//!   (contype 0, conaffinity 1) and the twin none; and the keyframe `open`:
//!   the opened start posture of the closing, each tendon at the closing's
//!   force.
//!
//! A hand coupled by its URDF's mimic joints alone (the default synergy
//! form) is written without tendons or springs: its kinematics, shapes,
//! mimic equalities and a `position` servo per driver joint of the file's
//! drive stiffness (`simulate`'s coupled drive, `drive.rs`). A synergy
//! matrix of the file's own is no MuJoCo joint coupling: written without
//! actuators.
//!
//! Names are handopt's: bodies are links, joints and their capsules are
//! the hand's joints (a capsule is named by the joint that moves it, as
//! `simulate` names contacts), tendons and actuators keep their names.

use crate::options::{MAX_TENDON_FORCE_N, SimOptions};
use handopt_core::{Actuation, ContactModel, Design, Error, HandModel};
use handopt_model::TomlHand;
use handopt_model::object::Object;
use handopt_model::tree::Motion;
use nalgebra::{Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3};
use quick_xml::Writer;

/// An element being built.
struct El {
    name: &'static str,
    attrs: Vec<(&'static str, String)>,
    children: Vec<El>,
}

impl El {
    fn new(name: &'static str) -> Self {
        El {
            name,
            attrs: Vec::new(),
            children: Vec::new(),
        }
    }

    fn a(mut self, key: &'static str, value: impl Into<String>) -> Self {
        self.attrs.push((key, value.into()));
        self
    }

    fn child(mut self, c: El) -> Self {
        self.children.push(c);
        self
    }

    fn write(&self, w: &mut Writer<Vec<u8>>) -> std::io::Result<()> {
        let e = w
            .create_element(self.name)
            .with_attributes(self.attrs.iter().map(|(k, v)| (*k, v.as_str())));
        if self.children.is_empty() {
            e.write_empty()?;
        } else {
            e.write_inner_content(|w| self.children.iter().try_for_each(|c| c.write(w)))?;
        }
        Ok(())
    }
}

/// Numbers as the shortest decimal that reads back to the same f64.
fn nums(x: &[f64]) -> String {
    x.iter()
        .map(|v| format!("{}", v + 0.0))
        .collect::<Vec<_>>()
        .join(" ")
}

fn pos_of(m: &Matrix4<f64>) -> String {
    nums(&[m[(0, 3)], m[(1, 3)], m[(2, 3)]])
}

/// A rotation as MJCF's `quat` (w x y z).
fn quat_of(r: &Matrix3<f64>) -> String {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    nums(&[q.w, q.i, q.j, q.k])
}

/// What the export needs of a design.
struct Drive {
    /// Tendon-form actuation: pulley radii (joint × actuator), stiffnesses.
    r: nalgebra::DMatrix<f64>,
    kt: Vec<f64>,
    ks: Vec<f64>,
    preload: Vec<f64>,
    /// The direct drive (actuator index) of each joint, if any.
    servo: Vec<Option<usize>>,
    /// A hand coupled by mimic joints: each driver's servo stiffness.
    drivers: Vec<Option<f64>>,
    /// Each joint's (driver, multiplier) for the design; None on drivers.
    couplings: Vec<Option<(usize, f64)>>,
}

/// The MJCF of a hand and design, with a grasp's object and start posture
/// when `grasp` is given.
pub fn export(
    hand: &TomlHand,
    design: &Design,
    grasp: Option<&str>,
    opts: &SimOptions,
) -> Result<String, Error> {
    opts.check()?;
    let drive = drive(hand, design)?;
    let nq = hand.body.joints.len();
    let Start {
        start,
        target,
        posture,
        object,
        params,
    } = start(hand, design, grasp, opts)?;
    debug_assert_eq!(start.len(), nq);
    let mut order = Vec::new();
    let center = object.as_ref().map(|o| o.center());
    let mut asset = El::new("asset");
    // The root link as a body without a joint (welded to the world), so
    // that it keeps its name (an import reads it back as that link). A root
    // named `world` (an imported MJCF hand's) is the world itself: its geoms
    // and children go in <worldbody> (a body named world is refused by
    // MuJoCo: "repeated name 'world' in body").
    let root = hand.body.tree.root;
    reserved_names(hand)?;
    let flat = hand.body.tree.links[root] == "world";
    let mut palm = if flat {
        El::new("worldbody")
    } else {
        El::new("body").a("name", hand.body.tree.links[root].clone())
    };
    if let Some(slab) = crate::world::palm_slab(&hand.spec.palm_outline_m, center.as_ref()) {
        let v: Vec<f64> = slab.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        asset = asset.child(El::new("mesh").a("name", "palm").a("vertex", nums(&v)));
        palm = palm.child(hand_geom(
            El::new("geom")
                .a("name", "palm")
                .a("type", "mesh")
                .a("mesh", "palm"),
        ));
    }
    for c in children(hand, root) {
        palm = palm.child(body(hand, &drive, opts, c, &mut order));
    }
    let mut world = if flat {
        palm
    } else {
        El::new("worldbody").child(palm)
    };
    if let Some(o) = &object {
        for b in object_body(o, &hand.file)? {
            world = world.child(b);
        }
    }
    let mut model = El::new("mujoco")
        .a("model", hand.spec.name.clone())
        .child(
            El::new("compiler")
                .a("angle", "radian")
                .a("autolimits", "true"),
        )
        .child(solver_options(opts))
        .child(stiff_defaults(&params, opts.dt_s)?);
    if !asset.children.is_empty() {
        model = model.child(asset);
    }
    model = model.child(world);
    let (tendons, actuators, ctrl) = actuation(hand, &drive, &start, &target, opts);
    if !tendons.children.is_empty() {
        model = model.child(tendons);
    }
    if !actuators.children.is_empty() {
        model = model.child(actuators);
    }
    let equality = equalities(hand, &drive, &posture, object.is_some());
    if !equality.children.is_empty() {
        model = model.child(equality);
    }
    if let Some(o) = &object {
        model = model.child(keyframe(o, &order, &start, &ctrl));
    }
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    model
        .write(&mut w)
        .map_err(|e| Error::Failed(format!("writing the MJCF: {e}")))?;
    // Every byte written came from a `&str`: valid UTF-8 by construction.
    let mut text = String::from_utf8(w.into_inner()).expect("UTF-8 names");
    text.push('\n');
    Ok(text)
}

/// The step and MuJoCo's solver. MuJoCo's friction is a soft constraint:
/// a released grasp creeps (the Table IV power grasp 6 mm in 10 s, never at
/// rest) unless the no-slip pass removes it (0.6 mm, at rest in 1 s).
fn solver_options(opts: &SimOptions) -> El {
    El::new("option")
        .a("timestep", format!("{}", opts.dt_s))
        .a("gravity", "0 0 0")
        .a("cone", "elliptic")
        .a("iterations", opts.mujoco_iterations.to_string())
        .a(
            "noslip_iterations",
            opts.mujoco_noslip_iterations.to_string(),
        )
}

/// The keyframe `open`: the hand's start posture in MuJoCo's qpos order
/// (`order`), the object at its planned pose, the actuators' controls.
fn keyframe(o: &Object, order: &[usize], start: &[f64], ctrl: &[f64]) -> El {
    let mut qpos: Vec<f64> = order.iter().map(|&k| start[k]).collect();
    let c = o.center();
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(object_axes(o)));
    qpos.extend([c.x, c.y, c.z, q.w, q.i, q.j, q.k]);
    let mut key = El::new("key").a("name", "open").a("qpos", nums(&qpos));
    if !ctrl.is_empty() {
        key = key.a("ctrl", nums(ctrl));
    }
    El::new("keyframe").child(key)
}

/// Where an export starts: the start posture, each servo's target, the
/// grasp posture (the mimic equalities' offsets), the object, the grasp's
/// parameters (μ and the contact model). Without a grasp: the hand at 0
/// (within its limits), the first grasp's parameters.
struct Start {
    start: Vec<f64>,
    target: Vec<f64>,
    posture: Vec<f64>,
    object: Option<Object>,
    params: handopt_core::MetricParams,
}

fn start(
    hand: &TomlHand,
    design: &Design,
    grasp: Option<&str>,
    opts: &SimOptions,
) -> Result<Start, Error> {
    let (start, target, posture, object, params) = match grasp {
        Some(g) => {
            let p = match crate::prepare(hand, g, design, opts)? {
                Ok(p) => p,
                Err(stop) => {
                    return Err(Error::input(
                        &hand.file,
                        format!("grasps.{g}"),
                        format!(
                            "a grasp the closing can start: {}",
                            stop.reason.unwrap_or_default()
                        ),
                    ));
                }
            };
            let posture = p.drive.posture.clone();
            (
                p.start,
                p.drive.target,
                posture,
                Some(p.object),
                p.gs.params.clone(),
            )
        }
        None => {
            let q: Vec<f64> = hand
                .body
                .joints
                .iter()
                .map(|j| j.limits.map_or(0.0, |(lo, hi)| 0.0_f64.clamp(lo, hi)))
                .collect();
            let params = hand
                .grasp_system(&first_grasp(hand)?, design)?
                .params
                .clone();
            let posture = hand
                .body
                .joints
                .iter()
                .zip(&q)
                .map(|(j, x)| j.mimic.map_or(*x, |(d, m, o)| m * q[d] + o))
                .collect();
            (q.clone(), q, posture, None, params)
        }
    };
    Ok(Start {
        start,
        target,
        posture,
        object,
        params,
    })
}

/// Contacts and the hold as stiff as MuJoCo allows at the time step
/// (`solref` time constant 2 dt, the `refsafe` floor; `solimp` 0.9999, the
/// largest impedance MuJoCo accepts): with MuJoCo's defaults (20 ms,
/// 0.9–0.95) the power grasp's contacts sank 0.7 mm and the weld let the
/// held cylinder move 6.3 mm in phase 1; at 0.99–0.999 the two-finger
/// ball's contacts still sank 124 µm (its fingers 3.3 mrad past the
/// statics), at 0.9999 1.3 µm (0.1 mrad), where rapier's sink < 5 µm. The
/// joint limits as stiff: at MuJoCo's defaults the Table IV design's
/// closings ended `past_limits` on all five grasps.
///
/// The contact model is the grasp's: a hard finger is `condim` 3 (no
/// moment about the normal), a soft finger `condim` 4 with its torsional
/// friction γ (MuJoCo's second friction coefficient, in m as here).
fn stiff_defaults(params: &handopt_core::MetricParams, dt: f64) -> Result<El, Error> {
    let solref = nums(&[2.0 * dt, 1.0]);
    let solimp = "0.9999 0.9999 0.001";
    let (model, gamma) = ContactModel::of(params)?;
    let condim = match model {
        ContactModel::HardFinger => "3",
        ContactModel::SoftFinger => "4",
    };
    Ok(El::new("default")
        .child(
            El::new("geom")
                .a("condim", condim)
                .a("friction", nums(&[params.mu, gamma, 0.0]))
                .a("solref", solref.clone())
                .a("solimp", solimp),
        )
        .child(
            El::new("joint")
                .a("solreflimit", solref.clone())
                .a("solimplimit", solimp),
        )
        .child(El::new("equality").a("solref", solref).a("solimp", solimp)))
}

fn first_grasp(hand: &TomlHand) -> Result<String, Error> {
    hand.grasps()
        .into_iter()
        .next()
        .ok_or_else(|| Error::input(&hand.file, "grasps", "at least one grasp (for μ)"))
}

/// The design's drive; a synergy-form hand (or one coupled by URDF mimic
/// joints) has no tendons to write: its kinematics, shapes and mimic
/// equalities only.
fn drive(hand: &TomlHand, design: &Design) -> Result<Drive, Error> {
    let nq = hand.body.joints.len();
    let preload = hand.preloads(design);
    let couplings = hand.couplings(design)?;
    let actuation = hand.actuation(design)?;
    let Actuation::Tendon { r, kt, ks } = actuation else {
        // A hand coupled by mimic joints: a servo per driver, of the drive
        // stiffness (a synergy matrix S has no MuJoCo form: none).
        let Actuation::Synergy { kz, .. } = &actuation else {
            unreachable!()
        };
        let mut z = 0;
        let drivers = couplings
            .iter()
            .map(|c| {
                let kd = (c.is_none() && hand.spec.synergies.is_none()).then(|| kz[(z, z)]);
                z += usize::from(c.is_none());
                kd
            })
            .collect();
        return Ok(Drive {
            r: nalgebra::DMatrix::zeros(nq, 0),
            kt: Vec::new(),
            ks: vec![0.0; nq],
            preload,
            servo: vec![None; nq],
            drivers,
            couplings,
        });
    };
    let nt = hand.spec.tendons.len();
    let servo = (0..r.nrows())
        .map(|k| (nt..r.ncols()).find(|&a| r[(k, a)] != 0.0))
        .collect();
    Ok(Drive {
        r,
        kt,
        ks,
        preload,
        servo,
        drivers: vec![None; nq],
        couplings,
    })
}

/// The tree joints whose parent is `link`, in tree order.
fn children(hand: &TomlHand, link: usize) -> Vec<usize> {
    let t = &hand.body.tree;
    (0..t.joints.len())
        .filter(|&j| t.joints[j].parent == link)
        .collect()
}

/// The hand's contact flags: touches the object only.
fn hand_geom(g: El) -> El {
    g.a("contype", "1")
        .a("conaffinity", "0")
        .a("density", "1000")
}

/// Names the export gives its own elements, refused on the hand's: a body
/// `world` (other than the root), `object` or `object_fixture`, a joint
/// (and so its geom) `object`, `palm` or `object_fixture`. MuJoCo refuses a repeated name of one kind.
fn reserved_names(hand: &TomlHand) -> Result<(), Error> {
    let t = &hand.body.tree;
    for (k, l) in t.links.iter().enumerate() {
        if k != t.root && (l == "world" || l == "object" || l == FIXTURE) {
            return Err(Error::input(
                &hand.file,
                format!("link {l}"),
                "a link name other than world, object and object_fixture: the MJCF export names its world, its object and the object's fixed twin so",
            ));
        }
    }
    for j in &hand.body.joints {
        if j.name == "object" || j.name == "palm" || j.name == FIXTURE {
            return Err(Error::input(
                &hand.file,
                &j.key,
                format!(
                    "a joint name other than object, palm and object_fixture: the MJCF export names the object's joint, the palm's geom and the object's fixed twin so (got {})",
                    j.name
                ),
            ));
        }
    }
    Ok(())
}

/// A link thinner than this (m; no phalanx radius given: a URDF or MJCF
/// hand's) carries, for its mass, a non-colliding capsule of
/// [`MASS_RADIUS_M`] along it. MuJoCo's constraints are stiff relative to
/// the bodies they hold: on the Inspire RH56's 1 mm wire links (0.06–0.2
/// g) the couplings slipped 26–34 mrad and the contacts sank 7–10 mm at
/// 0.2 N·m per driver; with 8 mm phalanges' mass (3.6–12 g) 0.03–0.04
/// mrad and 0.05 µm. The bundled hands' phalanges are 7–10.5 mm: unchanged.
pub const THIN_LINK_M: f64 = 0.005;
/// See [`THIN_LINK_M`] (m).
pub const MASS_RADIUS_M: f64 = 0.008;

/// A geom that gives its body mass and touches nothing (group 3: hidden).
fn mass_geom(joint: &str) -> El {
    El::new("geom")
        .a("name", format!("{joint}_mass"))
        .a("density", "1000")
        .a("contype", "0")
        .a("conaffinity", "0")
        .a("group", "3")
}

/// The body of tree joint `tj`'s child link, with its joint and capsule,
/// and its subtree; `order` collects the hand joints in MuJoCo's qpos order.
fn body(hand: &TomlHand, d: &Drive, opts: &SimOptions, tj: usize, order: &mut Vec<usize>) -> El {
    let t = &hand.body.tree;
    let j = &t.joints[tj];
    let link = j.child;
    let rot = j.origin.fixed_view::<3, 3>(0, 0).into_owned();
    let mut b = El::new("body")
        .a("name", t.links[link].clone())
        .a("pos", pos_of(&j.origin))
        .a("quat", quat_of(&rot));
    let moving = hand.body.of_tree[tj].filter(|_| j.motion != Motion::Fixed);
    if let Some(k) = moving {
        order.push(k);
        let hj = &hand.body.joints[k];
        let kind = if j.motion == Motion::Rotation {
            "hinge"
        } else {
            "slide"
        };
        let mut je = El::new("joint")
            .a("name", hj.name.clone())
            .a("type", kind)
            .a("axis", nums(j.axis.as_slice()))
            .a("damping", format!("{}", opts.damping_nms_per_rad));
        if let Some((lo, hi)) = hj.limits {
            je = je.a("range", nums(&[lo, hi]));
        }
        if d.servo[k].is_none() && d.ks[k] != 0.0 {
            je = je
                .a("stiffness", format!("{}", d.ks[k]))
                .a("springref", format!("{}", -d.preload[k]));
        }
        b = b.child(je);
        // The capsule along the link, to the next joint's origin (a link
        // of no length: a ball), and for a link under 1 cm the 10 mm ball
        // of mass `simulate` adds (not colliding).
        let end = t
            .joints
            .iter()
            .find(|c| c.parent == link)
            .map_or(Vector3::zeros(), |c| {
                c.origin.fixed_view::<3, 1>(0, 3).into_owned()
            });
        let r = hj.link_radius.max(1e-3);
        let g = El::new("geom").a("name", hj.name.clone());
        let fromto = nums(&[0.0, 0.0, 0.0, end.x, end.y, end.z]);
        b = b.child(hand_geom(if end.norm() > 1e-9 {
            g.a("type", "capsule")
                .a("fromto", fromto.clone())
                .a("size", format!("{r}"))
        } else {
            g.a("type", "sphere").a("size", format!("{r}"))
        }));
        if r < THIN_LINK_M && end.norm() >= 0.01 {
            b = b.child(
                mass_geom(&hj.name)
                    .a("type", "capsule")
                    .a("fromto", fromto)
                    .a("size", format!("{MASS_RADIUS_M}")),
            );
        }
        if end.norm() < 0.01 {
            b = b.child(mass_geom(&hj.name).a("type", "sphere").a("size", "0.01"));
        }
    }
    for c in children(hand, link) {
        b = b.child(body(hand, d, opts, c, order));
    }
    b
}

/// The object's frame: MuJoCo's cylinder axis is its z, a box's axes its own.
fn object_axes(o: &Object) -> Matrix3<f64> {
    match o {
        Object::Cylinder { axis, .. } => {
            let a = axis.normalize();
            UnitQuaternion::rotation_between(&Vector3::z(), &a)
                .unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                })
                .to_rotation_matrix()
                .into_inner()
        }
        Object::Box { axes, .. } => *axes,
        _ => Matrix3::identity(),
    }
}

/// The object's bodies: `object`, free, at its planned pose, and
/// `object_fixture`, a mocap copy of it there. Held (phase 1) the fixture
/// collides in the object's place: a mocap body is fixed, so a link's
/// contact with it is a contact with a fixed body, as rapier's held object
/// is (and, fixed like the palm, it never touches it: MuJoCo pairs no two
/// bodies welded to the world), while the free object, held by the weld
/// `hold`, touches nothing. The release swaps their collision bits.
fn object_body(o: &Object, file: &str) -> Result<[El; 2], Error> {
    let shape = |name: &'static str| -> Result<El, Error> {
        let g = El::new("geom").a("name", name);
        Ok(match o {
            Object::Sphere { radius, .. } => g.a("type", "sphere").a("size", nums(&[*radius])),
            Object::Cylinder { radius, length, .. } => g
                .a("type", "cylinder")
                .a("size", nums(&[*radius, length / 2.0])),
            Object::Box { half, .. } => g.a("type", "box").a("size", nums(half.as_slice())),
            Object::Auto { .. } => {
                return Err(Error::input(
                    file,
                    "grasps.object",
                    "an object MuJoCo can build (sphere, cylinder or box); the auto object has no shape",
                ));
            }
        }
        .a("density", "500")
        .a("contype", "0"))
    };
    let c = o.center();
    let at = |e: El| {
        e.a("pos", nums(&[c.x, c.y, c.z]))
            .a("quat", quat_of(&object_axes(o)))
    };
    let free = at(El::new("body").a("name", "object"))
        .child(El::new("freejoint").a("name", "object"))
        .child(shape("object")?.a("conaffinity", "0"));
    let fixture = at(El::new("body").a("name", FIXTURE).a("mocap", "true"))
        .child(shape(FIXTURE)?.a("conaffinity", "1"));
    Ok([free, fixture])
}

/// The name of the held object's fixed twin (body and geom).
pub const FIXTURE: &str = "object_fixture";

/// Tendons with the pulley radii as coefficients and an actuator each;
/// direct drives as position servos. Also the keyframe's controls: each
/// tendon at the closing's force, each servo at its target.
///
/// Equal force: a `motor` whose control is the tendon force (N). Equal
/// stroke M: a `position` actuator of gain k_a (the tendon's series
/// stiffness) whose target is the tendon's length at the start posture
/// plus M, its force limited to ≥ 0: f_t = k_a · max(0, M − Σ_j r_j (q_j −
/// q_j^open)), the tension `simulate` applies (`effort.rs`), since the
/// fixed tendon's length is Σ_j r_j q_j.
fn actuation(
    hand: &TomlHand,
    d: &Drive,
    start: &[f64],
    target: &[f64],
    opts: &SimOptions,
) -> (El, El, Vec<f64>) {
    let names = hand.body.names();
    let mut tendons = El::new("tendon");
    let mut actuators = El::new("actuator");
    let mut ctrl = Vec::new();
    for (ti, t) in hand.spec.tendons.iter().enumerate() {
        let mut f = El::new("fixed").a("name", t.name.clone());
        for (k, n) in names.iter().enumerate() {
            if d.r[(k, ti)] != 0.0 {
                f = f.child(
                    El::new("joint")
                        .a("joint", n.clone())
                        .a("coef", format!("{}", d.r[(k, ti)])),
                );
            }
        }
        tendons = tendons.child(f);
        let named = |e: El| e.a("name", t.name.clone()).a("tendon", t.name.clone());
        match opts.stroke_m {
            None => {
                actuators = actuators.child(
                    named(El::new("motor")).a("ctrlrange", nums(&[0.0, MAX_TENDON_FORCE_N])),
                );
                ctrl.push(opts.tendon_force_n);
            }
            Some(m) => {
                let open: f64 = (0..names.len()).map(|k| d.r[(k, ti)] * start[k]).sum();
                actuators = actuators.child(
                    named(El::new("position"))
                        .a("kp", format!("{}", d.kt[ti]))
                        .a("forcerange", nums(&[0.0, 1e9])),
                );
                ctrl.push(open + m);
            }
        }
    }
    let nt = hand.spec.tendons.len();
    for (ai, a) in hand.spec.actuators.iter().enumerate() {
        // The hand file's validation named an unknown actuator joint already.
        let k = names.iter().position(|n| *n == a.joint).expect("validated");
        actuators = actuators.child(
            El::new("position")
                .a("name", a.name.clone())
                .a("joint", a.joint.clone())
                .a("kp", format!("{}", d.kt[nt + ai])),
        );
        ctrl.push(target[k]);
    }
    // A coupled hand's drivers: position servos (named by their joints).
    for (k, kp) in d.drivers.iter().enumerate() {
        if let Some(kp) = kp {
            actuators = actuators.child(
                El::new("position")
                    .a("name", names[k].clone())
                    .a("joint", names[k].clone())
                    .a("kp", format!("{kp}")),
            );
            ctrl.push(target[k]);
        }
    }
    (tendons, actuators, ctrl)
}

/// Mimic joints as joint equalities (q_mimic = offset + multiplier
/// q_driver, the design's multiplier, the offset the one the grasp posture
/// has) and, with an object, the weld that holds it at its planned pose.
fn equalities(hand: &TomlHand, d: &Drive, posture: &[f64], object: bool) -> El {
    let mut e = El::new("equality");
    for (k, j) in hand.body.joints.iter().enumerate() {
        if let Some((driver, mult)) = d.couplings[k] {
            let offset = posture[k] - mult * posture[driver];
            e = e.child(
                El::new("joint")
                    .a("joint1", j.name.clone())
                    .a("joint2", hand.body.joints[driver].name.clone())
                    .a("polycoef", nums(&[offset, mult, 0.0, 0.0, 0.0])),
            );
        }
    }
    if object {
        e = e.child(El::new("weld").a("name", "hold").a("body1", "object"));
    }
    e
}
