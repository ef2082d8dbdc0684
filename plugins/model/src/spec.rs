//! The file formats of this hand model: hand files (`handopt-hand/1`, TOML),
//! linearised grasps (`handopt-linear-grasp/1`, JSON) and contact sets
//! (`handopt-contacts/1`, JSON). Core reads a file once and finds its schema
//! ([`handopt_core::input::InputFile`]); the spec is parsed from that text here.
//!
//! Spec structs are kept separate from the internal model; unknown keys are
//! rejected and [`HandSpec::validate`] reports every problem with its key path.
//! The schema and units are documented in `hands/README.md`.

use handopt_core::input::toml_problem;
use handopt_core::{Error, Problem, short};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Schema id of hand files.
pub const HAND_SCHEMA: &str = "handopt-hand/1";
/// Schema id of linearised-grasp files.
pub const LINEAR_SCHEMA: &str = "handopt-linear-grasp/1";
/// Schema id of contact-set files.
pub const CONTACTS_SCHEMA: &str = "handopt-contacts/1";

/// A number, or the name of an entry of the hand's `[parameters]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Num {
    /// A literal.
    Value(f64),
    /// A parameter name.
    Param(String),
}

/// A hand file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// Must be [`HAND_SCHEMA`].
    pub schema: String,
    /// Hand name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Where the numbers come from.
    #[serde(default)]
    pub source: String,
    /// Named design parameters (values in the unit their name states).
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// Defaults for every grasp.
    #[serde(default)]
    pub defaults: GraspParamsSpec,
    /// Fingers in joint order (DH hands; exclusive with `urdf`).
    #[serde(default)]
    pub fingers: Vec<FingerSpec>,
    /// A URDF file (relative to this file) as the source of the kinematics
    /// (exclusive with `fingers`).
    pub urdf: Option<String>,
    /// An MJCF file (relative to this file) as the source of the
    /// kinematics, read as a URDF is (exclusive with `fingers` and `urdf`).
    pub mjcf: Option<String>,
    /// Per-joint properties of a URDF (or MJCF) hand, by joint name.
    #[serde(default)]
    pub joints: BTreeMap<String, UrdfJointSpec>,
    /// Stiffness of each driver of a URDF hand's default mimic coupling
    /// (N·m/rad of the driver joint; default 1).
    pub drive_stiffness_nm_per_rad: Option<Num>,
    /// Synergy-form actuation (exclusive with tendons/actuators).
    pub synergies: Option<SynergySpec>,
    /// Tendons (form b).
    #[serde(default)]
    pub tendons: Vec<TendonSpec>,
    /// Direct joint drives (form b), e.g. a thumb-rotation motor.
    #[serde(default)]
    pub actuators: Vec<ActuatorSpec>,
    /// Palm outline for pictures (world, m), optional.
    #[serde(default)]
    pub palm_outline_m: Vec<[f64; 3]>,
    /// Grasps.
    #[serde(default)]
    pub grasps: Vec<GraspSpec>,
}

/// A finger: a base pose and a serial chain of revolute DH joints.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerSpec {
    /// Finger name.
    pub name: String,
    /// 4 × 4 homogeneous base transform, rows, translation in m.
    pub base_m: Vec<Vec<f64>>,
    /// Joints from the base out.
    pub joints: Vec<JointSpec>,
}

impl FingerSpec {
    /// The base transform (validated 4 × 4).
    pub fn base(&self) -> nalgebra::Matrix4<f64> {
        nalgebra::Matrix4::from_fn(|i, j| self.base_m[i][j])
    }

    /// The DH rows of the joints, base out.
    pub fn dh_rows(&self) -> Vec<crate::kinematics::Dh> {
        self.joints
            .iter()
            .map(|j| crate::kinematics::Dh {
                alpha: j.alpha_rad,
                a: j.a_m,
                theta: j.theta_offset_rad,
                d: j.d_m,
            })
            .collect()
    }
}

/// One revolute joint, standard DH row `[α, a, θ-offset, d]`
/// (transform Rz(θ + q)·Tz(d)·Tx(a)·Rx(α), SynGrasp's convention).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Joint name, unique in the hand.
    pub name: String,
    /// DH α (rad).
    pub alpha_rad: f64,
    /// DH a: the link length (m).
    pub a_m: f64,
    /// DH θ offset added to q (rad).
    #[serde(default)]
    pub theta_offset_rad: f64,
    /// DH d (m).
    #[serde(default)]
    pub d_m: f64,
    /// Lower joint limit (rad).
    pub lower_rad: f64,
    /// Upper joint limit (rad).
    pub upper_rad: f64,
    /// Structural joint stiffness Kq in series (N·m/rad); absent: rigid.
    pub stiffness_nm_per_rad: Option<Num>,
    /// Torsional spring (tendon form), N·m/rad, ≥ 0.
    pub spring_nm_per_rad: Option<Num>,
    /// Spring pre-load angle θ0 (rad).
    pub preload_rad: Option<Num>,
    /// Bounds [lower, upper] of the pre-load for `handopt preload` (rad;
    /// default [0, 0.8], the range of the article's tables). A list, so
    /// that a list of another length is refused by name, not truncated.
    pub preload_bounds_rad: Option<Vec<f64>>,
    /// Phalanx radius (m): contacts on this link sit this far from its axis.
    #[serde(default)]
    pub link_radius_m: f64,
}

/// What a URDF hand's TOML adds to one URDF joint.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfJointSpec {
    /// Lower limit (rad or m), replacing the URDF's (needed for a
    /// continuous joint).
    pub lower_rad: Option<f64>,
    /// Upper limit, replacing the URDF's.
    pub upper_rad: Option<f64>,
    /// Structural joint stiffness Kq in series (N·m/rad); absent: rigid.
    pub stiffness_nm_per_rad: Option<Num>,
    /// Torsional spring (tendon form), N·m/rad, ≥ 0.
    pub spring_nm_per_rad: Option<Num>,
    /// Spring pre-load angle θ0 (rad).
    pub preload_rad: Option<Num>,
    /// Bounds of the pre-load for `handopt preload` (rad; default [0, 0.8]).
    pub preload_bounds_rad: Option<Vec<f64>>,
    /// Radius of the link this joint moves, for pictures (m).
    #[serde(default)]
    pub link_radius_m: f64,
    /// A mimic joint's column entry in the default coupling S (its URDF
    /// multiplier unless given; the grasp postures keep the URDF's).
    pub coupling: Option<Num>,
}

/// The names a hand file's keys may refer to: from its fingers (DH) or its
/// URDF.
#[derive(Clone, Debug, Default)]
pub struct Names {
    /// The hand's joints, one per column of J (URDF: every moving joint).
    pub joints: Vec<String>,
    /// The joints a named posture must give (URDF: the non-mimic ones).
    pub posture: Vec<String>,
    /// URDF link names (contacts name links); `None` for a DH hand, whose
    /// contacts name the joint moving the link.
    pub links: Option<Vec<String>>,
}

impl Names {
    /// The names of a DH hand.
    pub fn of_fingers(spec: &HandSpec) -> Names {
        let joints = spec.joint_names();
        Names {
            posture: joints.clone(),
            joints,
            links: None,
        }
    }
}

/// Synergy-form actuation.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynergySpec {
    /// nq × nz matrix S (rad per synergy unit), rows.
    pub matrix: Vec<Vec<f64>>,
    /// nz × nz synergy stiffness Kz (N·m per synergy unit²), rows.
    pub stiffness: Vec<Vec<f64>>,
    /// Active columns (0-based); default all.
    pub active: Option<Vec<usize>>,
}

/// A tendon over one or more joints.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TendonSpec {
    /// Tendon name.
    pub name: String,
    /// Actuator + tendon stiffness k_a (N/m).
    pub stiffness_n_per_m: Num,
    /// Pulley radius (m) at each joint it crosses, by joint name.
    pub radii_m: BTreeMap<String, Num>,
}

/// A direct joint drive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Actuator name.
    pub name: String,
    /// Driven joint.
    pub joint: String,
    /// Servo stiffness (N·m/rad).
    pub stiffness_nm_per_rad: Num,
}

/// Grasp parameters; absent keys fall back to the hand's `[defaults]`, then
/// to SynGrasp's values.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspParamsSpec {
    /// Friction coefficient.
    pub mu: Option<f64>,
    /// Minimum normal force (N).
    pub fmin_n: Option<f64>,
    /// Maximum force magnitude (N).
    pub fmax_n: Option<f64>,
    /// Barrier switch ε.
    pub epsilon: Option<f64>,
    /// External wrench [N, N, N, N·m, N·m, N·m].
    pub w: Option<[f64; 6]>,
    /// Contact normal stiffness (N/m).
    pub contact_normal_n_per_m: Option<f64>,
    /// Contact tangential stiffness (N/m).
    pub contact_tangential_n_per_m: Option<f64>,
    /// PGR contact stiffness in syngrasp mode (N/m).
    pub pgr_ks_n_per_m: Option<f64>,
    /// How far (m) a contact may be from the object surface.
    pub contact_tolerance_m: Option<f64>,
    /// The contact model (default hard finger), read by the metrics and
    /// by every engine.
    pub contact_model: Option<handopt_core::ContactModel>,
    /// Torsional friction γ of soft-finger contacts (m).
    pub torsional_friction_m: Option<f64>,
}

/// One grasp: posture, object and contacts.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSpec {
    /// Grasp name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Joint angles: an array of nq, or a table naming every joint.
    pub posture_rad: Posture,
    /// The object.
    pub object: ObjectSpec,
    /// The contacts.
    pub contacts: Vec<ContactSpec>,
    /// Parameter overrides.
    #[serde(default)]
    pub params: GraspParamsSpec,
}

/// Joint angles.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Posture {
    /// All joints in order.
    List(Vec<f64>),
    /// By joint name (every joint must be named).
    Named(BTreeMap<String, f64>),
}

/// The grasped object.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectSpec {
    /// SynGrasp's automatic object: centre = centroid of the contact points,
    /// normals point from each contact to the centre.
    Auto,
    /// A sphere.
    Sphere {
        /// centre (m)
        center_m: [f64; 3],
        /// radius (m)
        radius_m: f64,
    },
    /// A finite cylinder.
    Cylinder {
        /// centre (m)
        center_m: [f64; 3],
        /// axis direction (normalised on load)
        axis: [f64; 3],
        /// radius (m)
        radius_m: f64,
        /// length (m)
        length_m: f64,
    },
    /// A box.
    Box {
        /// centre (m)
        center_m: [f64; 3],
        /// half extents along its axes (m)
        half_extents_m: [f64; 3],
        /// its x and y axes (z = x × y); default the world axes
        axes: Option<[[f64; 3]; 2]>,
    },
}

/// One contact: on a link (named by the joint that moves it) or on the palm.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// The joint whose link carries the contact (the link after that joint).
    pub link: Option<String>,
    /// Position along the link, 0 (joint) to 1 (next joint).
    pub at: Option<f64>,
    /// Offset from the link axis point toward the nearest object point (m); default the link radius
    /// (0 for an auto object).
    pub offset_m: Option<f64>,
    /// A palm contact at this point (m, world).
    pub palm_point_m: Option<[f64; 3]>,
    /// A URDF hand's contact at this point of the link's frame (m); without
    /// it, on the link's collision primitive nearest to the object.
    pub point_m: Option<[f64; 3]>,
    /// Explicit inward normal (normalised on load); default from the object.
    pub normal: Option<[f64; 3]>,
}

fn problem(file: &str, key: impl Into<String>, message: impl Into<String>) -> Problem {
    Problem {
        file: file.into(),
        key: key.into(),
        message: message.into(),
    }
}

impl HandSpec {
    /// Read, parse and validate a hand file.
    pub fn load(path: &std::path::Path) -> Result<Self, Error> {
        let text = handopt_core::input::read_text(path)?;
        Self::parse(&path.display().to_string(), &text)
    }

    /// Parse hand-file text without checking it.
    pub fn read(file: &str, text: &str) -> Result<Self, Error> {
        toml::from_str(text).map_err(|e| Error::Input(vec![toml_problem(file, text, &e)]))
    }

    /// Parse and validate a DH hand file's text (`file` names it in messages);
    /// a URDF hand needs its URDF: [`crate::TomlHand::load`].
    pub fn parse(file: &str, text: &str) -> Result<Self, Error> {
        let spec = Self::read(file, text)?;
        let problems = spec.validate(file, &Names::of_fingers(&spec));
        if problems.is_empty() {
            Ok(spec)
        } else {
            Err(Error::Input(problems))
        }
    }

    /// Number of DH joints.
    pub fn n_joints(&self) -> usize {
        self.fingers.iter().map(|f| f.joints.len()).sum()
    }

    /// All DH joint names in order.
    pub fn joint_names(&self) -> Vec<String> {
        self.fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.name.clone()))
            .collect()
    }

    /// Resolve a number or parameter reference.
    pub fn resolve(&self, n: &Num, overrides: &handopt_core::Design) -> Option<f64> {
        match n {
            Num::Value(v) => Some(*v),
            Num::Param(p) => overrides.get(p).or_else(|| self.parameters.get(p).copied()),
        }
    }

    /// Every problem of the file: shapes, signs, finiteness, references.
    //
    // One function per section of the file, in file order, each pushing its
    // problems with their key paths: every problem of a file comes out at once.
    pub fn validate(&self, file: &str, kin: &Names) -> Vec<Problem> {
        let mut out = Vec::new();
        let p = &mut out;
        if self.schema != HAND_SCHEMA {
            p.push(problem(
                file,
                "schema",
                format!("\"{HAND_SCHEMA}\", got {:?}", self.schema),
            ));
        }
        for (k, v) in &self.parameters {
            if !v.is_finite() {
                p.push(problem(file, format!("parameters.{k}"), "a finite number"));
            }
        }
        self.validate_layout(file, p);
        self.validate_urdf_joints(file, kin, p);
        self.validate_fingers(file, p);
        self.validate_actuation(file, kin, p);
        self.validate_grasps(file, kin, p);
        out
    }

    /// One number of the file (a value, or a [parameters] name): finite,
    /// and > 0 or ≥ 0 when asked.
    fn check_num(
        &self,
        file: &str,
        p: &mut Vec<Problem>,
        key: String,
        n: &Num,
        nonneg: bool,
        positive: bool,
    ) {
        match n {
            Num::Value(v) => {
                if !v.is_finite() {
                    p.push(problem(
                        file,
                        key,
                        format!("a finite number, got {}", short(*v)),
                    ));
                } else if positive && *v <= 0.0 {
                    p.push(problem(
                        file,
                        key,
                        format!("a number > 0, got {}", short(*v)),
                    ));
                } else if nonneg && *v < 0.0 {
                    p.push(problem(
                        file,
                        key,
                        format!("a number ≥ 0, got {}", short(*v)),
                    ));
                }
            }
            Num::Param(name) => match self.parameters.get(name) {
                None => p.push(problem(
                    file,
                    key,
                    format!("a number or the name of a [parameters] entry; no parameter {name:?}"),
                )),
                Some(v) if positive && *v <= 0.0 => p.push(problem(
                    file,
                    format!("parameters.{name}"),
                    format!("a number > 0 (used by {key}), got {}", short(*v)),
                )),
                Some(v) if nonneg && *v < 0.0 => p.push(problem(
                    file,
                    format!("parameters.{name}"),
                    format!("a number ≥ 0 (used by {key}), got {}", short(*v)),
                )),
                _ => {}
            },
        }
    }

    /// The URDF or MJCF file the kinematics come from, and which.
    pub fn tree_file(&self) -> Option<(&str, TreeFormat)> {
        match (&self.urdf, &self.mjcf) {
            (Some(u), _) => Some((u, TreeFormat::Urdf)),
            (None, Some(m)) => Some((m, TreeFormat::Mjcf)),
            (None, None) => None,
        }
    }

    /// DH fingers or a URDF, and `[joints]` only with a URDF.
    fn validate_layout(&self, file: &str, p: &mut Vec<Problem>) {
        if self.urdf.is_some() && self.mjcf.is_some() {
            p.push(problem(file, "mjcf", "either urdf or mjcf, not both"));
        }
        match (self.tree_file().is_some(), self.fingers.is_empty()) {
            (false, true) => p.push(problem(
                file,
                "fingers",
                "at least one finger (or urdf = \"hand.urdf\", or mjcf = \"hand.xml\")",
            )),
            (true, false) => p.push(problem(
                file,
                "fingers",
                "either [[fingers]] (DH) or urdf, not both",
            )),
            _ => {}
        }
        if self.tree_file().is_none() && !self.joints.is_empty() {
            p.push(problem(
                file,
                "joints",
                "only for a URDF hand; a DH hand gives these keys in fingers[].joints[]",
            ));
        }
    }

    /// A URDF hand's `[joints.NAME]` tables.
    fn validate_urdf_joints(&self, file: &str, kin: &Names, p: &mut Vec<Problem>) {
        for (jn, j) in &self.joints {
            let jk = format!("joints.{jn}");
            if !kin.joints.contains(jn) {
                p.push(problem(
                    file,
                    jk.clone(),
                    format!("a moving joint of the URDF; no joint {jn:?}"),
                ));
            }
            if let Some(n) = &j.stiffness_nm_per_rad {
                self.check_num(
                    file,
                    p,
                    format!("{jk}.stiffness_nm_per_rad"),
                    n,
                    false,
                    true,
                );
            }
            if let Some(n) = &j.spring_nm_per_rad {
                self.check_num(file, p, format!("{jk}.spring_nm_per_rad"), n, true, false);
            }
            if let Some(n) = &j.preload_rad {
                self.check_num(file, p, format!("{jk}.preload_rad"), n, false, false);
            }
            if let Some(n) = &j.coupling {
                self.check_num(file, p, format!("{jk}.coupling"), n, false, false);
            }
            if let Some(b) = &j.preload_bounds_rad {
                check_preload_bounds(p, file, format!("{jk}.preload_bounds_rad"), b);
            }
            for (k, v) in [("lower_rad", j.lower_rad), ("upper_rad", j.upper_rad)] {
                if v.is_some_and(|v| !v.is_finite()) {
                    p.push(problem(file, format!("{jk}.{k}"), "a finite number"));
                }
            }
            if !(j.link_radius_m.is_finite() && j.link_radius_m >= 0.0) {
                p.push(problem(file, format!("{jk}.link_radius_m"), "a radius ≥ 0"));
            }
        }
    }

    /// The drive stiffness and the DH fingers: bases, rows, joints.
    fn validate_fingers(&self, file: &str, p: &mut Vec<Problem>) {
        if let Some(n) = &self.drive_stiffness_nm_per_rad {
            self.check_num(file, p, "drive_stiffness_nm_per_rad".into(), n, false, true);
        }
        let mut names = std::collections::BTreeSet::new();
        for (fi, f) in self.fingers.iter().enumerate() {
            let fk = format!("fingers[{fi}]");
            if f.base_m.len() != 4 || f.base_m.iter().any(|r| r.len() != 4) {
                p.push(problem(
                    file,
                    format!("{fk}.base_m"),
                    "a 4 × 4 matrix (4 rows of 4 numbers)",
                ));
            } else if f.base_m.iter().flatten().any(|x| !x.is_finite()) {
                p.push(problem(file, format!("{fk}.base_m"), "finite numbers"));
            } else {
                let r = nalgebra::Matrix3::from_fn(|i, j| f.base_m[i][j]);
                let err = (r.transpose() * r - nalgebra::Matrix3::identity()).norm();
                if err > 1e-6
                    || (r.determinant().abs() - 1.0).abs() > 1e-6
                    || f.base_m[3] != [0.0, 0.0, 0.0, 1.0]
                {
                    p.push(problem(
                        file,
                        format!("{fk}.base_m"),
                        "a rigid transform: orthonormal 3 × 3 part, last row [0, 0, 0, 1]",
                    ));
                }
            }
            if f.joints.is_empty() {
                p.push(problem(file, format!("{fk}.joints"), "at least one joint"));
            }
            for (ji, j) in f.joints.iter().enumerate() {
                let jk = format!("{fk}.joints[{ji}]");
                if !names.insert(j.name.clone()) {
                    p.push(problem(
                        file,
                        format!("{jk}.name"),
                        format!("a unique joint name; {:?} is used twice", j.name),
                    ));
                }
                for (k, v) in [
                    ("alpha_rad", j.alpha_rad),
                    ("a_m", j.a_m),
                    ("theta_offset_rad", j.theta_offset_rad),
                    ("d_m", j.d_m),
                    ("lower_rad", j.lower_rad),
                    ("upper_rad", j.upper_rad),
                    ("link_radius_m", j.link_radius_m),
                ] {
                    if !v.is_finite() {
                        p.push(problem(
                            file,
                            format!("{jk}.{k}"),
                            format!("a finite number, got {}", short(v)),
                        ));
                    }
                }
                if j.lower_rad > j.upper_rad {
                    p.push(problem(
                        file,
                        format!("{jk}.lower_rad"),
                        format!(
                            "lower_rad ≤ upper_rad, got {} > {}",
                            j.lower_rad, j.upper_rad
                        ),
                    ));
                }
                if j.link_radius_m < 0.0 {
                    p.push(problem(file, format!("{jk}.link_radius_m"), "a radius ≥ 0"));
                }
                if let Some(n) = &j.stiffness_nm_per_rad {
                    self.check_num(
                        file,
                        p,
                        format!("{jk}.stiffness_nm_per_rad"),
                        n,
                        false,
                        true,
                    );
                }
                if let Some(n) = &j.spring_nm_per_rad {
                    self.check_num(file, p, format!("{jk}.spring_nm_per_rad"), n, true, false);
                }
                if let Some(n) = &j.preload_rad {
                    self.check_num(file, p, format!("{jk}.preload_rad"), n, false, false);
                }
                if let Some(b) = &j.preload_bounds_rad {
                    check_preload_bounds(p, file, format!("{jk}.preload_bounds_rad"), b);
                }
            }
        }
    }

    /// Synergies, or tendons and actuators, against the joints.
    fn validate_actuation(&self, file: &str, kin: &Names, p: &mut Vec<Problem>) {
        let names: std::collections::BTreeSet<String> = kin.joints.iter().cloned().collect();
        let nq = kin.joints.len();
        let tendon_form = !self.tendons.is_empty() || !self.actuators.is_empty();
        match (&self.synergies, tendon_form) {
            (Some(_), true) => p.push(problem(
                file,
                "synergies",
                "either [synergies] or tendons/actuators, not both",
            )),
            // A URDF hand's default actuation is its mimic coupling.
            (None, false) if self.tree_file().is_some() => {}
            (None, false) => p.push(problem(
                file,
                "synergies",
                "an actuation: a [synergies] table or [[tendons]]/[[actuators]]",
            )),
            _ => {}
        }
        if let Some(s) = &self.synergies {
            let nz = s.matrix.first().map_or(0, |r| r.len());
            if s.matrix.len() != nq || nz == 0 || s.matrix.iter().any(|r| r.len() != nz) {
                p.push(problem(
                    file,
                    "synergies.matrix",
                    format!("{nq} rows (one per joint) of equal length ≥ 1"),
                ));
            } else if s.matrix.iter().flatten().any(|x| !x.is_finite()) {
                p.push(problem(file, "synergies.matrix", "finite numbers"));
            }
            if s.stiffness.len() != nz || s.stiffness.iter().any(|r| r.len() != nz) {
                p.push(problem(
                    file,
                    "synergies.stiffness",
                    format!("a {nz} × {nz} matrix"),
                ));
            } else if s.stiffness.iter().flatten().any(|x| !x.is_finite()) {
                p.push(problem(file, "synergies.stiffness", "finite numbers"));
            } else {
                let kz = handopt_core::linalg::from_rows(&s.stiffness, nz);
                if handopt_core::linalg::spd_inverse(&kz).is_none() {
                    p.push(problem(
                        file,
                        "synergies.stiffness",
                        "a symmetric positive-definite matrix",
                    ));
                }
            }
            if let Some(a) = &s.active {
                for (i, &c) in a.iter().enumerate() {
                    if c >= nz {
                        p.push(problem(
                            file,
                            format!("synergies.active[{i}]"),
                            format!("a column index < {nz}, got {c}"),
                        ));
                    }
                }
            }
        }
        for (ti, t) in self.tendons.iter().enumerate() {
            let tk = format!("tendons[{ti}]");
            self.check_num(
                file,
                p,
                format!("{tk}.stiffness_n_per_m"),
                &t.stiffness_n_per_m,
                false,
                true,
            );
            if t.radii_m.is_empty() {
                p.push(problem(file, format!("{tk}.radii_m"), "at least one joint"));
            }
            for (jn, r) in &t.radii_m {
                if !names.contains(jn) {
                    p.push(problem(
                        file,
                        format!("{tk}.radii_m.{jn}"),
                        format!("a joint name; no joint {jn:?}"),
                    ));
                }
                self.check_num(file, p, format!("{tk}.radii_m.{jn}"), r, false, true);
            }
        }
        for (ai, a) in self.actuators.iter().enumerate() {
            let ak = format!("actuators[{ai}]");
            if !names.contains(&a.joint) {
                p.push(problem(
                    file,
                    format!("{ak}.joint"),
                    format!("a joint name; no joint {:?}", a.joint),
                ));
            }
            self.check_num(
                file,
                p,
                format!("{ak}.stiffness_nm_per_rad"),
                &a.stiffness_nm_per_rad,
                false,
                true,
            );
        }
    }

    /// The default parameters and the grasps: postures, objects, contacts.
    fn validate_grasps(&self, file: &str, kin: &Names, p: &mut Vec<Problem>) {
        let names: std::collections::BTreeSet<String> = kin.joints.iter().cloned().collect();
        let nq = kin.joints.len();
        validate_params(file, "defaults", &self.defaults, p);
        let mut gnames = std::collections::BTreeSet::new();
        for (gi, g) in self.grasps.iter().enumerate() {
            let gk = format!("grasps[{gi}]");
            if !gnames.insert(g.name.clone()) {
                p.push(problem(
                    file,
                    format!("{gk}.name"),
                    format!("a unique grasp name; {:?} is used twice", g.name),
                ));
            }
            match &g.posture_rad {
                Posture::List(_) if kin.links.is_some() => p.push(problem(
                    file,
                    format!("{gk}.posture_rad"),
                    "a table naming each driven joint of the URDF (mimic joints follow)",
                )),
                Posture::List(v) => {
                    if v.len() != nq {
                        p.push(problem(
                            file,
                            format!("{gk}.posture_rad"),
                            format!("{nq} joint angles, got {}", v.len()),
                        ));
                    }
                    if v.iter().any(|x| !x.is_finite()) {
                        p.push(problem(file, format!("{gk}.posture_rad"), "finite angles"));
                    }
                }
                Posture::Named(m) => {
                    for k in m.keys() {
                        if !names.contains(k) {
                            p.push(problem(
                                file,
                                format!("{gk}.posture_rad.{k}"),
                                format!("a joint name; no joint {k:?}"),
                            ));
                        } else if !kin.posture.contains(k) {
                            p.push(problem(
                                file,
                                format!("{gk}.posture_rad.{k}"),
                                "a driven joint: this one mimics another and follows it (leave it out)",
                            ));
                        }
                    }
                    let missing: Vec<&String> =
                        kin.posture.iter().filter(|n| !m.contains_key(*n)).collect();
                    if !missing.is_empty() {
                        p.push(problem(
                            file,
                            format!("{gk}.posture_rad"),
                            format!(
                                "an angle for every joint; missing {}",
                                missing
                                    .iter()
                                    .map(|s| s.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        ));
                    }
                    for (k, v) in m {
                        if !v.is_finite() {
                            p.push(problem(
                                file,
                                format!("{gk}.posture_rad.{k}"),
                                "a finite angle",
                            ));
                        }
                    }
                }
            }
            validate_object(file, &format!("{gk}.object"), &g.object, p);
            if g.contacts.is_empty() {
                p.push(problem(
                    file,
                    format!("{gk}.contacts"),
                    "at least one contact",
                ));
            }
            for (ci, c) in g.contacts.iter().enumerate() {
                self.validate_contact(file, kin, &names, &format!("{gk}.contacts[{ci}]"), c, p);
            }
            validate_params(file, &format!("{gk}.params"), &g.params, p);
        }
    }

    /// One contact of a grasp: its link or palm point, position and normal.
    fn validate_contact(
        &self,
        file: &str,
        kin: &Names,
        names: &std::collections::BTreeSet<String>,
        ck: &str,
        c: &ContactSpec,
        p: &mut Vec<Problem>,
    ) {
        let ck = ck.to_string();
        match (&c.link, &c.palm_point_m) {
            (Some(l), None) if kin.links.is_some() => {
                let links = kin.links.as_deref().unwrap_or_default();
                if !links.contains(l) {
                    p.push(problem(
                        file,
                        format!("{ck}.link"),
                        format!("a link of the URDF; no link {l:?}"),
                    ));
                }
                if c.at.is_some() {
                    p.push(problem(
                        file,
                        format!("{ck}.at"),
                        "point_m (a point in the link frame) on a URDF link, not at",
                    ));
                }
                if c.point_m
                    .is_some_and(|pt| pt.iter().any(|x| !x.is_finite()))
                {
                    p.push(problem(file, format!("{ck}.point_m"), "finite coordinates"));
                }
            }
            (Some(l), None) => {
                if c.point_m.is_some() {
                    p.push(problem(
                        file,
                        format!("{ck}.point_m"),
                        "at (a position along the DH link); point_m is for URDF links",
                    ));
                }
                if !names.contains(l) {
                    p.push(problem(
                        file,
                        format!("{ck}.link"),
                        format!(
                            "the name of a joint (its link carries the contact); no joint {l:?}"
                        ),
                    ));
                }
                match c.at {
                    Some(a) if (0.0..=1.0).contains(&a) => {}
                    Some(a) => p.push(problem(
                        file,
                        format!("{ck}.at"),
                        format!("a position along the link in [0, 1], got {a}"),
                    )),
                    None => p.push(problem(
                        file,
                        format!("{ck}.at"),
                        "a position along the link in [0, 1]",
                    )),
                }
            }
            (None, Some(pt)) => {
                if pt.iter().any(|x| !x.is_finite()) {
                    p.push(problem(
                        file,
                        format!("{ck}.palm_point_m"),
                        "finite coordinates",
                    ));
                }
                if c.at.is_some() {
                    p.push(problem(
                        file,
                        format!("{ck}.at"),
                        "no `at` on a palm contact",
                    ));
                }
            }
            _ => p.push(problem(
                file,
                ck.clone(),
                "exactly one of `link` (with `at`) or `palm_point_m`",
            )),
        }
        if let Some(o) = c.offset_m {
            if !o.is_finite() || o < 0.0 {
                p.push(problem(
                    file,
                    format!("{ck}.offset_m"),
                    format!("an offset ≥ 0, got {o}"),
                ));
            }
        }
        if let Some(n) = c.normal {
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if !norm.is_finite() || norm < 1e-9 {
                p.push(problem(
                    file,
                    format!("{ck}.normal"),
                    "a non-zero finite direction",
                ));
            }
        }
    }
}

fn validate_object(file: &str, key: &str, o: &ObjectSpec, p: &mut Vec<Problem>) {
    let finite3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
    match o {
        ObjectSpec::Auto => {}
        ObjectSpec::Sphere { center_m, radius_m } => {
            if !finite3(center_m) {
                p.push(problem(
                    file,
                    format!("{key}.center_m"),
                    "finite coordinates",
                ));
            }
            if !(radius_m.is_finite() && *radius_m > 0.0) {
                p.push(problem(
                    file,
                    format!("{key}.radius_m"),
                    format!("a radius > 0, got {radius_m}"),
                ));
            }
        }
        ObjectSpec::Cylinder {
            center_m,
            axis,
            radius_m,
            length_m,
        } => {
            if !finite3(center_m) {
                p.push(problem(
                    file,
                    format!("{key}.center_m"),
                    "finite coordinates",
                ));
            }
            let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
            if !n.is_finite() || n < 1e-9 {
                p.push(problem(
                    file,
                    format!("{key}.axis"),
                    "a non-zero finite direction",
                ));
            }
            if !(radius_m.is_finite() && *radius_m > 0.0) {
                p.push(problem(
                    file,
                    format!("{key}.radius_m"),
                    format!("a radius > 0, got {radius_m}"),
                ));
            }
            if !(length_m.is_finite() && *length_m > 0.0) {
                p.push(problem(
                    file,
                    format!("{key}.length_m"),
                    format!("a length > 0, got {length_m}"),
                ));
            }
        }
        ObjectSpec::Box {
            center_m,
            half_extents_m,
            axes,
        } => {
            if !finite3(center_m) {
                p.push(problem(
                    file,
                    format!("{key}.center_m"),
                    "finite coordinates",
                ));
            }
            if !half_extents_m.iter().all(|h| h.is_finite() && *h > 0.0) {
                p.push(problem(
                    file,
                    format!("{key}.half_extents_m"),
                    "three half extents > 0",
                ));
            }
            if let Some([x, y]) = axes {
                let dot = x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
                let nx = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                let ny = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
                if !(nx > 1e-9 && ny > 1e-9) || (dot / (nx * ny)).abs() > 1e-6 {
                    p.push(problem(
                        file,
                        format!("{key}.axes"),
                        "two orthogonal non-zero directions",
                    ));
                }
            }
        }
    }
}

fn validate_params(file: &str, key: &str, s: &GraspParamsSpec, p: &mut Vec<Problem>) {
    use handopt_core::params::{
        EPSILON_RANGE, FMAX_RANGE, FMIN_RANGE, MU_RANGE, Range, STIFFNESS_RANGE, TORSION_RANGE,
        W_RANGE,
    };
    // The same ranges as `--set`, scripts and the check before a metric runs.
    const TOLERANCE: Range = Range {
        what: "a distance in m",
        lo: 0.0,
        lo_open: true,
        hi: 1.0,
    };
    let w = s.w.unwrap_or_default();
    let checks = [
        ("mu", s.mu, MU_RANGE),
        ("fmin_n", s.fmin_n, FMIN_RANGE),
        ("fmax_n", s.fmax_n, FMAX_RANGE),
        ("epsilon", s.epsilon, EPSILON_RANGE),
        (
            "contact_normal_n_per_m",
            s.contact_normal_n_per_m,
            STIFFNESS_RANGE,
        ),
        (
            "contact_tangential_n_per_m",
            s.contact_tangential_n_per_m,
            STIFFNESS_RANGE,
        ),
        ("pgr_ks_n_per_m", s.pgr_ks_n_per_m, STIFFNESS_RANGE),
        ("contact_tolerance_m", s.contact_tolerance_m, TOLERANCE),
        (
            "torsional_friction_m",
            s.torsional_friction_m,
            TORSION_RANGE,
        ),
    ]
    .into_iter()
    .map(|(k, v, r)| (k.to_string(), v, r))
    .chain((0..6).map(|i| (format!("w[{i}]"), s.w.map(|_| w[i]), W_RANGE)));
    for (k, v, range) in checks {
        if let Some(Err(e)) = v.map(|v| range.check(v)) {
            p.push(problem(file, format!("{key}.{k}"), e));
        }
    }
}

/// A linearised grasp (docs/design.md §7.3).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct LinearGraspSpec {
    /// Must be [`LINEAR_SCHEMA`].
    pub schema: String,
    /// Optional name.
    #[serde(default)]
    pub name: Option<String>,
    /// 6 × 3nc.
    pub G: Vec<Vec<f64>>,
    /// 3nc × nq.
    pub J: Vec<Vec<f64>>,
    /// 3nc × 3nc.
    pub Kc: Vec<Vec<f64>>,
    /// nq × nq.
    pub Kq: Vec<Vec<f64>>,
    /// nq × nz.
    pub S: Vec<Vec<f64>>,
    /// nz × nz.
    pub Kz: Vec<Vec<f64>>,
    /// Active columns of S (default all).
    #[serde(default)]
    pub active: Option<Vec<usize>>,
    /// nc × 3 inward normals.
    pub normals: Vec<[f64; 3]>,
    /// nc × 3 contact points.
    pub contact_points: Vec<[f64; 3]>,
    /// Object reference point.
    pub object_center: [f64; 3],
    /// Friction coefficient.
    pub mu: Option<f64>,
    /// Minimum normal force (N).
    pub fmin: Option<f64>,
    /// Maximum force (N).
    pub fmax: Option<f64>,
    /// Barrier ε.
    pub epsilon: Option<f64>,
    /// External wrench.
    pub w: Option<[f64; 6]>,
    /// PGR contact stiffness (syngrasp mode).
    pub ks: Option<f64>,
    /// Torque scale ρ (default: largest contact distance from the centre).
    pub torque_scale: Option<f64>,
    /// "m" (default) or "mm".
    #[serde(default)]
    pub length_unit: Option<String>,
}

/// A contact set for the wrench-space metrics (docs/design.md §7.3).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactsSpec {
    /// Must be [`CONTACTS_SCHEMA`].
    pub schema: String,
    /// Contacts.
    pub contacts: Vec<ContactPoint>,
    /// Friction-cone edges.
    pub num_edges: Option<usize>,
    /// "normal" (unit normal component, default) or "unit" (unit-length edges).
    pub edge_norm: Option<String>,
    /// Torque reference point.
    pub torque_ref: [f64; 3],
    /// Torque scale ρ.
    pub char_length: f64,
}

/// One contact of a contact set.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPoint {
    /// Point.
    pub p: [f64; 3],
    /// Inward unit normal.
    pub n: [f64; 3],
    /// Friction coefficient.
    pub mu: f64,
}

/// The largest magnitude of a pre-load bound (rad): a spring's pre-load is
/// an angle within one turn; past it the pre-load grid and solve have no
/// meaning (1e308 made `preload` abort).
pub const MAX_PRELOAD_BOUND_RAD: f64 = 2.0 * std::f64::consts::PI;

/// `preload_bounds_rad`: two finite angles, lower ≤ upper, within one turn.
fn check_preload_bounds(p: &mut Vec<Problem>, file: &str, key: String, b: &[f64]) {
    let ok = match b {
        [lo, hi] => {
            lo.is_finite()
                && hi.is_finite()
                && lo <= hi
                && lo.abs() <= MAX_PRELOAD_BOUND_RAD
                && hi.abs() <= MAX_PRELOAD_BOUND_RAD
        }
        _ => false,
    };
    if !ok {
        let got: Vec<String> = b.iter().map(|x| short(*x)).collect();
        p.push(problem(
            file,
            key,
            format!(
                "[lower, upper]: two finite angles with lower ≤ upper, each within ±2π rad, got [{}]",
                got.join(", ")
            ),
        ));
    }
}

/// Validated pre-load bounds as a pair.
pub fn preload_pair(b: &Option<Vec<f64>>) -> Option<[f64; 2]> {
    match b.as_deref() {
        Some([lo, hi]) => Some([*lo, *hi]),
        _ => None,
    }
}

/// Where a hand's kinematic tree is described.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TreeFormat {
    /// A URDF file.
    Urdf,
    /// An MJCF (MuJoCo) file.
    Mjcf,
}

impl TreeFormat {
    /// The hand file's key naming it.
    pub fn key(self) -> &'static str {
        match self {
            TreeFormat::Urdf => "urdf",
            TreeFormat::Mjcf => "mjcf",
        }
    }
}
