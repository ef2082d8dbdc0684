//! A hand file (`handopt-hand/1`) as a [`HandModel`]: kinematics at each grasp's
//! posture, contacts on link surfaces or the palm, normals from the object,
//! and the synergy or tendon actuation, with design values substituted.

use crate::body::Body;
use crate::object::Object;
use crate::spec::{ContactSpec, GraspParamsSpec, HandSpec, Names, Num, ObjectSpec};
use handopt_core::input::InputFile;
use handopt_core::params::{CONTACT_MODEL, TORSIONAL_FRICTION};
use handopt_core::{
    Actuation, Contact, ContactModel, Design, Error, GraspParts, GraspSystem, HandModel,
    JointState, LengthUnit, MetricParams, PRELOAD_BOUNDS, Problem, short,
};
use nalgebra::{DMatrix, Matrix3, Matrix4, Vector3};
use std::path::Path;

/// Largest pulley radius accepted (m): a hand's pulleys are millimetres;
/// beyond this a value is a unit mistake, and 1e308 would overflow K_hand.
pub const MAX_PULLEY_RADIUS_M: f64 = 1.0;

/// Largest stiffness accepted (tendon N/m, spring N·m/rad): far above any
/// real tendon or spring, low enough that R K_t Rᵀ cannot overflow.
pub const MAX_STIFFNESS: f64 = 1e12;

/// Smallest non-zero stiffness accepted (tendon N/m, spring and joint
/// N·m/rad): a watch's hairspring is ~10⁻⁴ N·m/rad; 10⁻²⁰ left K_hand
/// numerically singular while PGR and the manipulability volume (2.6e78)
/// reported `ok`. Zero stays allowed where it means "no spring".
pub const MIN_STIFFNESS: f64 = 1e-6;

/// Largest mimic coupling factor accepted (a URDF linkage's multiplier is
/// of order one; 1e308 gave a manipulability volume of 3.1e306 `ok`).
pub const MAX_COUPLING: f64 = 100.0;

/// Default contact stiffness (N/m): SynGrasp's Kc = I in N/mm.
pub const DEFAULT_CONTACT_STIFFNESS: f64 = 1000.0;
/// Default distance a contact may be from the object surface (m).
pub const DEFAULT_CONTACT_TOLERANCE: f64 = 1e-3;

/// A hand loaded from a hand file.
#[derive(Clone, Debug)]
pub struct TomlHand {
    /// The validated spec.
    pub spec: HandSpec,
    /// File it came from (for messages).
    pub file: String,
    /// Its joints on its kinematic tree (DH fingers or URDF).
    pub body: Body,
}

/// Geometry of one grasp, for pictures and checks.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Per finger, the joint origins from the base to the tip.
    pub chains: Vec<Vec<Vector3<f64>>>,
    /// Per finger, the link radii (one per link).
    pub radii: Vec<Vec<f64>>,
    /// The object.
    pub object: Object,
    /// Contacts.
    pub contacts: Vec<Contact>,
    /// Distance of each contact from the object surface (0 for the auto object).
    pub gaps: Vec<f64>,
    /// Palm outline.
    pub palm: Vec<Vector3<f64>>,
}

/// Contacts, the object, the Jacobian rows and the contact gaps of one grasp.
type Placed = (Vec<Contact>, Object, DMatrix<f64>, Vec<f64>);

impl TomlHand {
    /// A DH hand as a URDF hand: the tree as URDF text and the hand file that
    /// names it (`urdf = urdf_name`), with each DH joint's properties in
    /// `[joints.NAME]`, postures by name and each contact at the same point of
    /// its link (`point_m`, with the DH default offset made explicit). The two
    /// give the same G, J and metrics (tests/tests/model/urdf_hands.rs).
    pub fn to_urdf(&self, urdf_name: &str) -> (String, HandSpec) {
        use crate::spec::{JointSpec, Posture, UrdfJointSpec};
        let tree = &self.body.tree;
        let mut spec = self.spec.clone();
        let fingers = std::mem::take(&mut spec.fingers);
        spec.urdf = Some(urdf_name.into());
        let dh: Vec<&JointSpec> = fingers.iter().flat_map(|f| &f.joints).collect();
        for j in &dh {
            let props = UrdfJointSpec {
                stiffness_nm_per_rad: j.stiffness_nm_per_rad.clone(),
                spring_nm_per_rad: j.spring_nm_per_rad.clone(),
                preload_rad: j.preload_rad.clone(),
                preload_bounds_rad: j.preload_bounds_rad.clone(),
                link_radius_m: j.link_radius_m,
                ..Default::default()
            };
            spec.joints.insert(j.name.clone(), props);
        }
        let names = self.body.names();
        for g in &mut spec.grasps {
            if let Posture::List(v) = &g.posture_rad {
                g.posture_rad =
                    Posture::Named(names.iter().cloned().zip(v.iter().copied()).collect());
            }
            let auto = matches!(g.object, ObjectSpec::Auto);
            for c in &mut g.contacts {
                let (Some(l), Some(at)) = (&c.link, c.at) else {
                    continue;
                };
                let (Some(link), Some(j)) = (tree.link(l), dh.iter().find(|j| &j.name == l)) else {
                    continue;
                };
                let Some(next) = tree.joints.iter().find(|j| j.parent == link) else {
                    continue;
                };
                let end = next.origin.fixed_view::<3, 1>(0, 3) * at;
                c.point_m = Some([end[0], end[1], end[2]]);
                c.at = None;
                c.offset_m = Some(
                    c.offset_m
                        .unwrap_or(if auto { 0.0 } else { j.link_radius_m }),
                );
            }
        }
        (crate::urdf::to_xml(tree), spec)
    }

    /// Load and validate a hand file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        Self::from_input(&InputFile::read(path)?)
    }

    /// Validate a hand file already read.
    pub fn from_input(f: &InputFile) -> Result<Self, Error> {
        let file = f.name();
        let spec = HandSpec::read(&file, &f.text)?;
        Self::build(spec, &file, &f.path)
    }

    /// From an already parsed spec (a URDF it names is found relative to
    /// the directory of `file`).
    pub fn from_spec(spec: HandSpec, file: &str) -> Result<Self, Error> {
        Self::build(spec, file, Path::new(file))
    }

    fn build(spec: HandSpec, file: &str, path: &Path) -> Result<Self, Error> {
        let tree = match spec.tree_file() {
            Some((u, format)) => Some(Body::load_tree(u, format, path).map_err(|e| {
                match e {
                    Error::Input(p) => Error::Input(
                        p.into_iter()
                            .map(|mut p| {
                                p.message =
                                    format!("{} (the {} of {file})", p.message, format.key());
                                p
                            })
                            .collect(),
                    ),
                    e => e,
                }
            })?),
            None => None,
        };
        let names = match &tree {
            Some(t) => Body::urdf_names(t),
            None => Names::of_fingers(&spec),
        };
        let problems = spec.validate(file, &names);
        if !problems.is_empty() {
            return Err(Error::Input(problems));
        }
        let body = match tree {
            Some(t) => Body::from_urdf(&spec, t, file)?,
            None => Body::from_dh(&spec, file)?,
        };
        let hand = TomlHand {
            spec,
            file: file.into(),
            body,
        };
        // Build every grasp once so that geometric problems surface at load time.
        let problems = hand.check();
        if problems.is_empty() {
            Ok(hand)
        } else {
            Err(Error::Input(problems))
        }
    }

    /// Geometric checks of every grasp: contacts on the object surface, joint limits,
    /// the actuation formable.
    pub fn check(&self) -> Vec<Problem> {
        let mut out = Vec::new();
        let design = Design::new();
        let mut defaults_reported = false;
        for (gi, g) in self.spec.grasps.iter().enumerate() {
            // f_min < f_max where the grasp's values and the defaults combine;
            // a conflict of the defaults alone is named once, at [defaults].
            let ps = self.params_spec(gi);
            let (fmin, fmax) = (ps.fmin_n.unwrap_or(1.0), ps.fmax_n.unwrap_or(30.0));
            let own = g.params.fmin_n.is_some() || g.params.fmax_n.is_some();
            if fmin >= fmax && (own || !defaults_reported) {
                defaults_reported |= !own;
                out.push(Problem {
                    file: self.file.clone(),
                    key: if own {
                        format!("grasps[{gi}].params.fmin_n")
                    } else {
                        "defaults.fmin_n".into()
                    },
                    message: if own {
                        format!("fmin_n < fmax_n (with [defaults]), got {fmin} and {fmax}")
                    } else {
                        format!("fmin_n < fmax_n, got {fmin} and {fmax} (every grasp that sets neither takes these)")
                    },
                });
            }
            let q = self.posture(gi);
            for (j, &qk) in self.body.joints.iter().zip(&q) {
                let key = format!("grasps[{gi}].posture_rad.{}", j.name);
                let follows = match j.mimic {
                    Some((d, ..)) => format!(" (it mimics {})", self.body.joints[d].name),
                    None => String::new(),
                };
                let message = match j.limits {
                    None => format!(
                        "a joint with limits: {} is continuous in the URDF; give {}.lower_rad and upper_rad",
                        j.name, j.key
                    ),
                    Some((lo, hi)) if qk < lo - 1e-9 || qk > hi + 1e-9 => format!(
                        "an angle within the joint limits [{lo}, {hi}]{follows}, got {}",
                        short(qk)
                    ),
                    Some(_) => continue,
                };
                out.push(Problem {
                    file: self.file.clone(),
                    key,
                    message,
                });
            }
            match self.scene(&g.name) {
                Ok(scene) => {
                    let tol = self
                        .params_spec(gi)
                        .contact_tolerance_m
                        .unwrap_or(DEFAULT_CONTACT_TOLERANCE);
                    for (ci, gap) in scene.gaps.iter().enumerate() {
                        if gap.abs() > tol {
                            out.push(Problem {
                                file: self.file.clone(),
                                key: format!("grasps[{gi}].contacts[{ci}]"),
                                message: format!(
                                    "a contact on the object surface (within {:.2} mm), but it is {:.2} mm {}",
                                    tol * 1e3,
                                    gap.abs() * 1e3,
                                    if *gap > 0.0 { "away from it" } else { "inside it" }
                                ),
                            });
                        }
                    }
                }
                Err(Error::Input(mut p)) => out.append(&mut p),
                Err(e) => out.push(Problem {
                    file: self.file.clone(),
                    key: format!("grasps[{gi}]"),
                    message: e.to_string(),
                }),
            }
            match self.actuation(&design) {
                Ok(_) => {}
                Err(Error::Input(mut p)) => {
                    out.append(&mut p);
                    break;
                }
                Err(e) => {
                    out.push(Problem {
                        file: self.file.clone(),
                        key: "actuation".into(),
                        message: e.to_string(),
                    });
                    break;
                }
            }
        }
        out
    }

    fn grasp_index(&self, name: &str) -> Result<usize, Error> {
        self.spec
            .grasps
            .iter()
            .position(|g| g.name == name)
            .ok_or_else(|| Error::Unknown {
                kind: "grasp",
                id: name.into(),
                known: self
                    .spec
                    .grasps
                    .iter()
                    .map(|g| g.name.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// A grasp's posture (rad, the hand's joint order), by its name.
    pub fn grasp_posture(&self, grasp: &str) -> Result<Vec<f64>, Error> {
        Ok(self.posture(self.grasp_index(grasp)?))
    }

    fn posture(&self, gi: usize) -> Vec<f64> {
        self.body.posture(&self.spec.grasps[gi].posture_rad)
    }

    fn params_spec(&self, gi: usize) -> GraspParamsSpec {
        let d = &self.spec.defaults;
        let g = &self.spec.grasps[gi].params;
        GraspParamsSpec {
            mu: g.mu.or(d.mu),
            fmin_n: g.fmin_n.or(d.fmin_n),
            fmax_n: g.fmax_n.or(d.fmax_n),
            epsilon: g.epsilon.or(d.epsilon),
            w: g.w.or(d.w),
            contact_normal_n_per_m: g.contact_normal_n_per_m.or(d.contact_normal_n_per_m),
            contact_tangential_n_per_m: g
                .contact_tangential_n_per_m
                .or(d.contact_tangential_n_per_m),
            pgr_ks_n_per_m: g.pgr_ks_n_per_m.or(d.pgr_ks_n_per_m),
            contact_tolerance_m: g.contact_tolerance_m.or(d.contact_tolerance_m),
            contact_model: g.contact_model.or(d.contact_model),
            torsional_friction_m: g.torsional_friction_m.or(d.torsional_friction_m),
        }
    }

    fn object(&self, spec: &ObjectSpec) -> Object {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        match spec {
            ObjectSpec::Auto => Object::Auto {
                center: Vector3::zeros(),
            },
            ObjectSpec::Sphere { center_m, radius_m } => Object::Sphere {
                center: v(center_m),
                radius: *radius_m,
            },
            ObjectSpec::Cylinder {
                center_m,
                axis,
                radius_m,
                length_m,
            } => Object::Cylinder {
                center: v(center_m),
                axis: v(axis).normalize(),
                radius: *radius_m,
                length: *length_m,
            },
            ObjectSpec::Box {
                center_m,
                half_extents_m,
                axes,
            } => {
                let (x, y) = match axes {
                    Some([x, y]) => (v(x).normalize(), v(y).normalize()),
                    None => (Vector3::x(), Vector3::y()),
                };
                let z = x.cross(&y);
                Object::Box {
                    center: v(center_m),
                    half: v(half_extents_m),
                    axes: Matrix3::from_columns(&[x, y, z]),
                }
            }
        }
    }

    /// Contact points, normals, Jacobian rows and gaps of one grasp at posture q.
    fn contacts(&self, gi: usize, frames: &[Matrix4<f64>]) -> Result<Placed, Error> {
        let g = &self.spec.grasps[gi];
        let nq = self.body.joints.len();
        let mut object = self.object(&g.object);
        let auto = matches!(object, Object::Auto { .. });
        let mut points = Vec::new();
        let mut labels = Vec::new();
        let mut jac = DMatrix::zeros(3 * g.contacts.len(), nq);
        for (ci, c) in g.contacts.iter().enumerate() {
            let (p, label) = self.contact_point(gi, ci, c, frames, &object, auto, &mut jac)?;
            points.push(p);
            labels.push(label);
        }
        if auto {
            let centroid = points.iter().fold(Vector3::zeros(), |a, p| a + p) / points.len() as f64;
            object = Object::Auto { center: centroid };
        }
        let mut contacts = Vec::new();
        let mut gaps = Vec::new();
        for (ci, (p, label)) in points.iter().zip(labels).enumerate() {
            let (normal, gap) = match (&g.contacts[ci].normal, object.closest(p)) {
                (Some(n), closest) => (
                    Vector3::new(n[0], n[1], n[2]).normalize(),
                    closest.map_or(0.0, |(_, _, d)| d),
                ),
                (None, Some((_, n_out, d))) => (-n_out, d),
                (None, None) => {
                    let d = object.center() - p;
                    if d.norm() < 1e-12 {
                        return Err(Error::input(
                            &self.file,
                            format!("grasps[{gi}].contacts[{ci}]"),
                            "a contact away from the centroid of the contacts (an auto object needs it to point a normal)",
                        ));
                    }
                    (d.normalize(), 0.0)
                }
            };
            contacts.push(Contact {
                label,
                point: *p,
                normal,
            });
            gaps.push(gap);
        }
        Ok((contacts, object, jac, gaps))
    }

    fn contact_point(
        &self,
        gi: usize,
        ci: usize,
        c: &ContactSpec,
        frames: &[Matrix4<f64>],
        object: &Object,
        auto: bool,
        jac: &mut DMatrix<f64>,
    ) -> Result<(Vector3<f64>, String), Error> {
        if let Some(pp) = c.palm_point_m {
            return Ok((Vector3::new(pp[0], pp[1], pp[2]), format!("palm{ci}")));
        }
        let key = format!("grasps[{gi}].contacts[{ci}]");
        let name = c.link.as_deref().unwrap_or_default();
        let (link, axis_pt, radius, label) = if self.body.urdf {
            let link = self.body.tree.link(name).ok_or_else(|| {
                Error::input(
                    &self.file,
                    format!("{key}.link"),
                    format!("a link of the URDF; no link {name:?}"),
                )
            })?;
            let (p, label) = match c.point_m {
                Some(pt) => (
                    (frames[link] * Vector3::from(pt).push(1.0)).xyz(),
                    format!("{name}@{:?}", pt),
                ),
                None => (
                    self.on_collision(&key, link, &frames[link], object, auto)?,
                    name.to_string(),
                ),
            };
            (link, p, 0.0, label)
        } else {
            // A DH contact names the joint moving its link: `at` runs from
            // that joint's origin (0) to the next one's (1).
            // Among the hand's joints only: the tree also holds each finger's
            // fixed tip joint, whose generated name a DH joint may share.
            let hand_joint = self.body.joints.iter().find(|j| j.name == name);
            let jt = hand_joint.map(|j| j.tree).ok_or_else(|| {
                Error::input(
                    &self.file,
                    format!("{key}.link"),
                    format!("a joint name; no joint {name:?}"),
                )
            })?;
            let link = self.body.tree.joints[jt].child;
            let next = self.body.tree.joints.iter().find(|j| j.parent == link);
            let end = next.map_or(Vector3::zeros(), |j| {
                j.origin.fixed_view::<3, 1>(0, 3).into()
            });
            let at = c.at.unwrap_or(0.0);
            let radius = self.body.of_tree[jt].map_or(0.0, |k| self.body.joints[k].link_radius);
            let p = (frames[link] * (end * at).push(1.0)).xyz();
            (link, p, radius, format!("{name}@{at}"))
        };
        let offset = c.offset_m.unwrap_or(if auto { 0.0 } else { radius });
        let mut p = axis_pt;
        if offset > 0.0 {
            let toward = match object.closest(&axis_pt) {
                Some((q, n_out, d)) => {
                    if d > 0.0 {
                        q - axis_pt
                    } else {
                        -n_out
                    }
                }
                None => object.center() - axis_pt,
            };
            // Straight toward the nearest object point: for a convex object the
            // contact's gap is then exactly (distance of the axis point) − offset.
            p += toward.normalize() * offset;
        }
        self.body.jacobian_into(frames, link, &p, 3 * ci, jac);
        Ok((p, label))
    }

    /// The point of a URDF link's collision primitives nearest to the object
    /// (alternating projections between the primitive and the object's
    /// surface, which converge for convex shapes).
    fn on_collision(
        &self,
        key: &str,
        link: usize,
        frame: &Matrix4<f64>,
        object: &Object,
        auto: bool,
    ) -> Result<Vector3<f64>, Error> {
        let lname = &self.body.tree.links[link];
        if auto {
            return Err(Error::input(
                &self.file,
                format!("{key}.point_m"),
                format!(
                    "a point on link {lname}: an auto object has no surface to find the nearest collision primitive from"
                ),
            ));
        }
        let mut best: Option<(f64, Vector3<f64>)> = None;
        let mut meshes = Vec::new();
        for col in &self.body.tree.collisions[link] {
            if let crate::tree::Shape::Mesh { file } = &col.shape {
                meshes.push(file.clone());
                continue;
            }
            let to_world = frame * col.origin;
            let Some(inv) = to_world.try_inverse() else {
                continue;
            };
            let x = match &col.shape {
                crate::tree::Shape::Sphere { radius } => round_nearest(&to_world, 0.0, *radius, object),
                crate::tree::Shape::Capsule { radius, length } => {
                    round_nearest(&to_world, *length, *radius, object)
                }
                _ => projected_nearest(&to_world, &inv, &col.shape, object).ok_or_else(|| {
                    Error::input(
                        &self.file,
                        format!("{key}.point_m"),
                        format!(
                            "a point on link {lname}: the nearest point of its {} primitive to the object did not converge to 1e-9 m (they touch along a face or edge); give point_m",
                            col.shape.kind()
                        ),
                    )
                })?,
            };
            let d = object.closest(&x).map_or(f64::INFINITY, |(.., d)| d.abs());
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, x));
            }
        }
        best.map(|(_, x)| x).ok_or_else(|| {
            let why = if meshes.is_empty() {
                "it has no collision geometry".to_string()
            } else {
                format!(
                    "its collision geometry is a mesh ({}), and meshes are not loaded",
                    meshes.join(", ")
                )
            };
            Error::input(
                &self.file,
                format!("{key}.point_m"),
                format!("a point on link {lname} (point_m, in the link frame): {why}"),
            )
        })
    }

    /// The actuation for a design.
    pub fn actuation(&self, design: &Design) -> Result<Actuation, Error> {
        let spec = &self.spec;
        let names = self.body.names();
        let nq = names.len();
        let value = |n: &crate::spec::Num, key: &str| -> Result<f64, Error> {
            spec.resolve(n, design)
                .ok_or_else(|| Error::input(&self.file, key, "a number or a known parameter"))
        };
        // A stiffness, named by its parameter when a design sets it.
        let stiffness = |n: &crate::spec::Num, key: &str| -> Result<f64, Error> {
            let v = value(n, key)?;
            if v == 0.0 || (v.is_finite() && (MIN_STIFFNESS..=MAX_STIFFNESS).contains(&v)) {
                return Ok(v);
            }
            let key = match n {
                crate::spec::Num::Param(p) => p.clone(),
                crate::spec::Num::Value(_) => key.to_string(),
            };
            Err(Error::input(
                &self.file,
                key,
                format!(
                    "a stiffness, 0 (none) or {MIN_STIFFNESS:e} ≤ k ≤ {MAX_STIFFNESS:e}, got {}",
                    short(v)
                ),
            ))
        };
        if let Some(s) = &spec.synergies {
            let nz = s.matrix[0].len();
            let sm = handopt_core::linalg::from_rows(&s.matrix, nz);
            let kz = handopt_core::linalg::from_rows(&s.stiffness, nz);
            let active = s.active.clone().unwrap_or_else(|| (0..nz).collect());
            return Ok(Actuation::Synergy { s: sm, kz, active });
        }
        if spec.tendons.is_empty() && spec.actuators.is_empty() {
            return self.mimic_coupling(design);
        }
        let na = spec.tendons.len() + spec.actuators.len();
        let mut r = DMatrix::zeros(nq, na);
        let mut kt = Vec::with_capacity(na);
        for (ti, t) in spec.tendons.iter().enumerate() {
            kt.push(stiffness(
                &t.stiffness_n_per_m,
                &format!("tendons[{ti}].stiffness_n_per_m"),
            )?);
            for (jn, rad) in &t.radii_m {
                let k = names
                    .iter()
                    .position(|n| n == jn)
                    .expect("validated joint name");
                let key = format!("tendons[{ti}].radii_m.{jn}");
                let v = value(rad, &key)?;
                // A pulley radius ≤ 0 is no pulley, whether it comes from the
                // file, a design file, `--design` or a script's design map.
                if !(v.is_finite() && v > 0.0 && v <= MAX_PULLEY_RADIUS_M) {
                    // Named by its parameter when one sets it (so a design
                    // file's value is blamed on the design file).
                    let (key, by) = match rad {
                        crate::spec::Num::Param(n) => (n.clone(), format!(" (for {key})")),
                        crate::spec::Num::Value(_) => (key, String::new()),
                    };
                    return Err(Error::input(
                        &self.file,
                        key,
                        format!(
                            "a pulley radius in metres, > 0 and ≤ {MAX_PULLEY_RADIUS_M} (a hand's pulleys are millimetres){by}, got {}",
                            short(v)
                        ),
                    ));
                }
                r[(k, ti)] = v;
            }
        }
        for (ai, a) in spec.actuators.iter().enumerate() {
            kt.push(stiffness(
                &a.stiffness_nm_per_rad,
                &format!("actuators[{ai}].stiffness_nm_per_rad"),
            )?);
            let k = names
                .iter()
                .position(|n| *n == a.joint)
                .expect("validated joint name");
            r[(k, spec.tendons.len() + ai)] = 1.0;
        }
        let mut ks = Vec::with_capacity(nq);
        for j in &self.body.joints {
            ks.push(match &j.spring {
                Some(n) => stiffness(n, &format!("{}.spring_nm_per_rad", j.key))?,
                None => 0.0,
            });
        }
        self.springs_or_tendons_hold(&names, &r, &ks)?;
        let act = Actuation::Tendon { r, kt, ks };
        act.compliance()
            .map_err(|s| Error::input(&self.file, "tendons", s.reason()))?;
        Ok(act)
    }

    /// Each joint's coupling for a design: None for a joint that moves on
    /// its own (a driver), (driver, multiplier) for a mimic joint — the
    /// file's `coupling` where it sets one, else the URDF's multiplier.
    pub fn couplings(&self, design: &Design) -> Result<Vec<Option<(usize, f64)>>, Error> {
        let mut out = Vec::with_capacity(self.body.joints.len());
        for j in &self.body.joints {
            let Some((d, mul, _)) = j.mimic else {
                out.push(None);
                continue;
            };
            let Some(n) = &j.coupling else {
                out.push(Some((d, mul)));
                continue;
            };
            let key = format!("{}.coupling", j.key);
            let v = self.finite(n, &key, design)?;
            if v.abs() > MAX_COUPLING {
                let key = match n {
                    Num::Param(p) => p.clone(),
                    Num::Value(_) => key,
                };
                return Err(Error::input(
                    &self.file,
                    key,
                    format!("a coupling factor within ±{MAX_COUPLING}, got {}", short(v)),
                ));
            }
            out.push(Some((d, v)));
        }
        Ok(out)
    }

    /// A number of the file for a design, finite.
    fn finite(&self, n: &Num, key: &str, design: &Design) -> Result<f64, Error> {
        self.spec
            .resolve(n, design)
            .filter(|v| v.is_finite())
            .ok_or_else(|| Error::input(&self.file, key, "a finite number or a known parameter"))
    }

    /// A URDF hand's default actuation: its mimic structure as rigid
    /// synergies. One column per driven (non-mimic) joint: 1 at the joint,
    /// the composed multiplier (or the file's `coupling`) at each joint that
    /// mimics it; Kz diagonal, `drive_stiffness_nm_per_rad` (default 1).
    fn mimic_coupling(&self, design: &Design) -> Result<Actuation, Error> {
        let joints = &self.body.joints;
        let drivers: Vec<usize> = (0..joints.len())
            .filter(|&k| joints[k].mimic.is_none())
            .collect();
        let mut s = DMatrix::zeros(joints.len(), drivers.len());
        for (k, c) in self.couplings(design)?.into_iter().enumerate() {
            let (d, mul) = c.unwrap_or((k, 1.0));
            let col = drivers.iter().position(|&x| x == d).unwrap_or_default();
            s[(k, col)] = mul;
        }
        let kd = match &self.spec.drive_stiffness_nm_per_rad {
            Some(n) => self.finite(n, "drive_stiffness_nm_per_rad", design)?,
            None => 1.0,
        };
        if !(MIN_STIFFNESS..=MAX_STIFFNESS).contains(&kd) {
            return Err(Error::input(
                &self.file,
                "drive_stiffness_nm_per_rad",
                format!(
                    "a stiffness, {MIN_STIFFNESS:e} ≤ k ≤ {MAX_STIFFNESS:e}, got {}",
                    short(kd)
                ),
            ));
        }
        let nz = drivers.len();
        Ok(Actuation::Synergy {
            s,
            kz: DMatrix::from_diagonal_element(nz, nz, kd),
            active: (0..nz).collect(),
        })
    }

    /// K_hand = K_s + R K_t Rᵀ is positive definite exactly when the joints
    /// without a spring are held by independent tendon directions: the rows
    /// of R for those joints have full rank. Otherwise name them.
    fn springs_or_tendons_hold(
        &self,
        names: &[String],
        r: &DMatrix<f64>,
        ks: &[f64],
    ) -> Result<(), Error> {
        let free: Vec<usize> = (0..ks.len()).filter(|&j| ks[j] == 0.0).collect();
        if free.is_empty() {
            return Ok(());
        }
        let rz = DMatrix::from_fn(free.len(), r.ncols(), |a, c| r[(free[a], c)]);
        // Motions x of the spring-free joints no tendon resists: Rᵀ x = 0.
        let loose = handopt_core::linalg::null_basis(&rz.transpose());
        if loose.ncols() == 0 {
            return Ok(());
        }
        let list: Vec<&str> = (0..free.len())
            .filter(|&a| loose.row(a).iter().any(|x| x.abs() > 1e-9))
            .map(|a| names[free[a]].as_str())
            .collect();
        // Named by the parameter when one sets every spring listed (so a
        // design file that sets it to 0 is blamed for it).
        let mut params: Vec<&str> = free
            .iter()
            .filter_map(|&j| match &self.body.joints[j].spring {
                Some(Num::Param(p)) => Some(p.as_str()),
                _ => None,
            })
            .collect();
        params.sort_unstable();
        params.dedup();
        let key = match params.as_slice() {
            [p] => p.to_string(),
            _ => "fingers.joints.spring_nm_per_rad".to_string(),
        };
        Err(Error::input(
            &self.file,
            key,
            format!(
                "a spring > 0 on enough joints: {} {} no spring (0) and the tendons do not hold {} independently (K_hand = K_s + R K_t Rᵀ is singular)",
                list.join(", "),
                if list.len() == 1 { "has" } else { "have" },
                if list.len() == 1 { "it" } else { "them" }
            ),
        ))
    }

    /// The joint-level state of grasp `gi` for a design.
    fn joint_state(&self, gi: usize, design: &Design) -> Result<JointState, Error> {
        let joints = || self.body.joints.iter();
        let preload = self.preloads(design);
        let preload_bounds: Vec<(f64, f64)> = joints()
            .map(|j| j.preload_bounds.map_or(PRELOAD_BOUNDS, |b| (b[0], b[1])))
            .collect();
        // A pre-load outside its bounds is refused however it enters (file,
        // design file, `--design`, a script's design map).
        for ((j, &v), &(lo, hi)) in joints().zip(&preload).zip(&preload_bounds) {
            if !(v.is_finite() && v >= lo - 1e-12 && v <= hi + 1e-12) {
                let key = match &j.preload {
                    Some(Num::Param(n)) => n.clone(),
                    _ => format!("{}.preload_rad", j.name),
                };
                return Err(Error::input(
                    &self.file,
                    key,
                    format!(
                        "a pre-load angle within preload_bounds_rad [{lo}, {hi}] of joint {}, got {}",
                        j.name,
                        short(v)
                    ),
                ));
            }
        }
        Ok(JointState {
            posture: self.posture(gi),
            preload,
            preload_bounds,
            preload_names: joints()
                .map(|j| match &j.preload {
                    Some(Num::Param(n)) => Some(n.clone()),
                    _ => None,
                })
                .collect(),
            finger: joints().map(|j| j.finger).collect(),
            n_tendons: self.spec.tendons.len(),
        })
    }

    /// Spring pre-load angles θ0 (rad) for a design (0 where none is given).
    pub fn preloads(&self, design: &Design) -> Vec<f64> {
        self.body
            .joints
            .iter()
            .map(|j| {
                j.preload
                    .as_ref()
                    .and_then(|n| self.spec.resolve(n, design))
                    .unwrap_or(0.0)
            })
            .collect()
    }

    /// Geometry of one grasp (for pictures and checks); postures are fixed by
    /// the file, so no design changes it.
    pub fn scene(&self, grasp: &str) -> Result<Scene, Error> {
        let gi = self.grasp_index(grasp)?;
        let q = self.posture(gi);
        let frames = self.body.frames(&q);
        let (contacts, object, _, gaps) = self.contacts(gi, &frames)?;
        let (chains, radii) = self.body.chains(&frames);
        let palm = self
            .spec
            .palm_outline_m
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect();
        Ok(Scene {
            chains,
            radii,
            object,
            contacts,
            gaps,
            palm,
        })
    }

    fn check_design(&self, design: &Design) -> Result<(), Error> {
        for k in design.0.keys() {
            if !self.spec.parameters.contains_key(k) {
                return Err(Error::Unknown {
                    kind: "design parameter",
                    id: k.clone(),
                    known: self
                        .spec
                        .parameters
                        .keys()
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        Ok(())
    }
}

impl HandModel for TomlHand {
    fn name(&self) -> &str {
        &self.spec.name
    }

    fn grasps(&self) -> Vec<String> {
        self.spec.grasps.iter().map(|g| g.name.clone()).collect()
    }

    fn parameters(&self) -> Vec<(String, f64)> {
        self.spec
            .parameters
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect()
    }

    fn grasp_system(&self, grasp: &str, design: &Design) -> Result<GraspSystem, Error> {
        self.check_design(design)?;
        let gi = self.grasp_index(grasp)?;
        let q = self.posture(gi);
        let frames = self.body.frames(&q);
        let (contacts, object, j, _) = self.contacts(gi, &frames)?;
        let o = object.center();
        let g = GraspSystem::grasp_matrix(&contacts, &o);
        let ps = self.params_spec(gi);
        let kn = ps
            .contact_normal_n_per_m
            .unwrap_or(DEFAULT_CONTACT_STIFFNESS);
        let kt = ps.contact_tangential_n_per_m.unwrap_or(kn);
        let kc = GraspSystem::contact_stiffness(&contacts, kn, kt);
        let mut cq = DMatrix::zeros(q.len(), q.len());
        for (k, jt) in self.body.joints.iter().enumerate() {
            if let Some(n) = &jt.stiffness {
                let v = self.spec.resolve(n, design).unwrap_or(f64::INFINITY);
                if !(v.is_finite() && (MIN_STIFFNESS..=MAX_STIFFNESS).contains(&v)) {
                    return Err(Error::input(
                        &self.file,
                        format!("{}.stiffness_nm_per_rad", jt.name),
                        format!(
                            "a stiffness, {MIN_STIFFNESS:e} ≤ k ≤ {MAX_STIFFNESS:e}, got {}",
                            short(v)
                        ),
                    ));
                }
                cq[(k, k)] = 1.0 / v;
            }
        }
        let mut params = MetricParams::with_values(ps.mu, ps.fmin_n, ps.fmax_n, ps.epsilon, ps.w)
            .with_setting("ks", ps.pgr_ks_n_per_m.unwrap_or(kn));
        if let Some(m) = ps.contact_model {
            params = params.with_setting(CONTACT_MODEL.name, m.name());
        }
        if let Some(t) = ps.torsional_friction_m {
            params = params.with_setting(TORSIONAL_FRICTION.name, t);
        }
        // The one check of the pair (core's), named at the file's key.
        if let Err(Error::Input(ps)) = ContactModel::of(&params) {
            let why = ps
                .into_iter()
                .map(|p| p.message)
                .collect::<Vec<_>>()
                .join("; ");
            return Err(Error::input(
                &self.file,
                format!("{grasp}.params.torsional_friction_m"),
                why,
            ));
        }
        let torque_scale = object.max_radius().unwrap_or_else(|| {
            contacts
                .iter()
                .map(|c| (c.point - o).norm())
                .fold(0.0, f64::max)
        });
        GraspSystem::new(GraspParts {
            name: grasp.to_string(),
            contacts,
            object_center: o,
            torque_scale,
            g,
            j,
            kc,
            cq,
            joint_names: self.body.names(),
            actuation: self.actuation(design)?,
            params,
            length_unit: LengthUnit::M,
            joints: Some(self.joint_state(gi, design)?),
        })
        // Every input of the grasp came from the file (an object of 1e308 m
        // gives a torque scale of inf): the file's problem, exit 2.
        .map_err(|e| Error::input(&self.file, format!("grasps.{grasp}"), e))
    }
}
/// The point of a sphere (`length` 0) or capsule primitive nearest to a
/// convex object, exactly: the object's signed distance is convex along the
/// primitive's core segment, so a golden-section search finds its nearest
/// core point (to 1e-15 of the segment), and the surface point lies one
/// radius from it toward the object. (Alternating projections, used before,
/// converge sublinearly where link and object touch: a tripod's contacts
/// landed 1.02 mm from the touching point.)
fn round_nearest(
    to_world: &Matrix4<f64>,
    length: f64,
    radius: f64,
    object: &Object,
) -> Vector3<f64> {
    let end = |z: f64| (to_world * nalgebra::Vector4::new(0.0, 0.0, z, 1.0)).xyz();
    let (a, b) = (end(-length / 2.0), end(length / 2.0));
    let at = |t: f64| a + (b - a) * t;
    let dist = |t: f64| object.closest(&at(t)).map_or(f64::INFINITY, |(.., d)| d);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let (l, r) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if dist(l) <= dist(r) {
            hi = r;
        } else {
            lo = l;
        }
    }
    let c = at(0.5 * (lo + hi));
    match object.closest(&c) {
        Some((_, n, _)) => c - n * radius,
        None => c,
    }
}

/// The point of a box or cylinder primitive nearest to the object, by
/// alternating projections to 1e-9 m (None when they do not get there in
/// 10⁵ steps: the shapes touch along a face or an edge).
fn projected_nearest(
    to_world: &Matrix4<f64>,
    inv: &Matrix4<f64>,
    shape: &crate::tree::Shape,
    object: &Object,
) -> Option<Vector3<f64>> {
    let mut x = to_world.fixed_view::<3, 1>(0, 3).into_owned();
    for _ in 0..100_000 {
        let (y, ..) = object.closest(&x)?;
        let on = shape.closest(&(inv * y.push(1.0)).xyz())?;
        let next = (to_world * on.push(1.0)).xyz();
        let moved = (next - x).norm();
        x = next;
        if moved < 1e-12 {
            return Some(x);
        }
    }
    None
}
