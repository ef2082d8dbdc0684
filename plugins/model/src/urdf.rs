//! URDF hands: a URDF file (parsed by `urdf-rs`, a maintained parser) as a
//! checked kinematic [`Tree`] with its collision primitives.
//!
//! URDF's conventions: a joint's origin is xyz, then fixed-axis
//! roll–pitch–yaw (R = Rz(yaw) Ry(pitch) Rx(roll)); revolute and continuous
//! joints turn about their axis, prismatic ones slide along it, fixed ones
//! fold their child into the parent. Collision `<sphere>`, `<box>`,
//! `<cylinder>` and `<capsule>` are kept; `<mesh>` is recorded by file name
//! (meshes are not loaded) so that a contact asking for it can say so.

use crate::tree::{Collision, Motion, Shape, Tree, TreeJoint};
use handopt_core::Error;
use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};
use std::collections::BTreeMap;
use std::path::Path;

/// Fixed-axis roll–pitch–yaw: Rz(yaw) · Ry(pitch) · Rx(roll).
pub fn rpy(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(r, p, y).matrix()
}

fn transform(xyz: [f64; 3], rpy_: [f64; 3]) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&rpy(rpy_[0], rpy_[1], rpy_[2]));
    m[(0, 3)] = xyz[0];
    m[(1, 3)] = xyz[1];
    m[(2, 3)] = xyz[2];
    m
}

pub use urdf_rs::Robot;

/// The largest URDF file read (bytes): real hand URDFs are tens to
/// hundreds of kilobytes; a bound keeps `urdf = "/dev/zero"` or a runaway
/// generator from filling memory.
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// The deepest XML element nesting accepted: a URDF nests three or four
/// levels; the XML parser recurses per level (50,000 levels overflowed the
/// stack).
pub const MAX_XML_DEPTH: usize = 64;
/// How much of a parser's message is quoted (characters).
const MAX_QUOTE: usize = 400;

/// Parse URDF text (no checks beyond the nesting, the XML and the URDF
/// schema).
pub fn parse(text: &str) -> Result<Robot, String> {
    xml_depth_within(text, MAX_XML_DEPTH)?;
    match root_element(text) {
        Some("robot") | None => {}
        Some("mujoco") => {
            return Err(
                "a URDF document (<robot>), got an MJCF (MuJoCo) document (<mujoco>): handopt reads hands from URDF here".into(),
            );
        }
        Some(other) => return Err(format!("a URDF document (<robot>), got <{other}>")),
    }
    urdf_rs::read_from_string(text).map_err(|e| clip(&e.to_string()))
}

/// The name of the first element of XML text (after the declaration and
/// comments), if any.
fn root_element(text: &str) -> Option<&str> {
    let mut rest = text;
    loop {
        let i = rest.find('<')?;
        rest = &rest[i + 1..];
        if rest.starts_with('?') || rest.starts_with('!') {
            let end = if rest.starts_with("!--") {
                rest.find("-->")? + 3
            } else {
                rest.find('>')? + 1
            };
            rest = &rest[end..];
            continue;
        }
        let end = rest
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .unwrap_or(rest.len());
        return Some(&rest[..end]);
    }
}

/// A message cut to [`MAX_QUOTE`] characters (a parser may quote its input).
fn clip(m: &str) -> String {
    match m.char_indices().nth(MAX_QUOTE) {
        Some((i, _)) => format!("{}… ({} more bytes)", &m[..i], m.len() - i),
        None => m.to_string(),
    }
}

/// The element nesting of XML text within `max` levels, scanned without
/// recursion (tags, end tags, self-closing tags; comments, CDATA,
/// declarations and quoted attribute values skipped).
pub fn xml_depth_within(text: &str, max: usize) -> Result<(), String> {
    let b = text.as_bytes();
    let (mut i, mut depth) = (0, 0usize);
    let find = |from: usize, pat: &[u8]| {
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|p| from + p + pat.len())
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        let end = if rest.starts_with(b"<!--") {
            find(i, b"-->")
        } else if rest.starts_with(b"<![CDATA[") {
            find(i, b"]]>")
        } else if rest.starts_with(b"<?") || rest.starts_with(b"<!") {
            find(i, b">")
        } else {
            // A tag: its end is the first '>' outside quotes.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, b'"' | b'\'') => quote = Some(b[j]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if j >= b.len() {
                return Err(format!("an XML document; a tag at byte {i} is not closed"));
            }
            if b[i + 1] == b'/' {
                depth = depth.saturating_sub(1);
            } else if b[j - 1] != b'/' {
                depth += 1;
                if depth > max {
                    return Err(format!(
                        "XML elements nested at most {max} deep (a URDF nests 3 or 4), got more at byte {i}"
                    ));
                }
            }
            Some(j + 1)
        };
        i = end.unwrap_or(b.len());
    }
    Ok(())
}

/// Read a URDF file: a regular file of at most [`MAX_URDF_BYTES`].
fn read_text(path: &Path, file: &str) -> Result<String, Error> {
    read_model_text(path, file, "", "URDF")
}

/// Read a model file (`kind`: "URDF", "MJCF"): a regular file — not a
/// directory, device or pipe (`/dev/zero` read until memory ran out, a
/// FIFO blocked for ever) — of at most [`MAX_URDF_BYTES`], valid UTF-8.
/// Problems are blamed on `file` at `key` (an include's file and line).
pub(crate) fn read_model_text(
    path: &Path,
    file: &str,
    key: &str,
    kind: &str,
) -> Result<String, Error> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| {
        Error::input(
            file,
            key,
            format!("a readable {kind} file {}: {e}", path.display()),
        )
    })?;
    if !meta.is_file() {
        return Err(Error::input(
            file,
            key,
            format!(
                "a regular {kind} file ({} is a directory, device or pipe)",
                path.display()
            ),
        ));
    }
    let too_big = || {
        format!(
            "a {kind} file of at most {} MiB, got {:.1} MiB",
            MAX_URDF_BYTES >> 20,
            meta.len() as f64 / (1u64 << 20) as f64
        )
    };
    if meta.len() > MAX_URDF_BYTES {
        return Err(Error::input(file, key, too_big()));
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_URDF_BYTES + 1).read_to_string(&mut text))
        .map_err(|e| Error::input(file, key, format!("a readable UTF-8 {kind} file: {e}")))?;
    if text.len() as u64 > MAX_URDF_BYTES {
        return Err(Error::input(file, key, too_big()));
    }
    Ok(text)
}

/// Read and check a URDF file.
pub fn load(path: &Path) -> Result<Tree, Error> {
    let file = path.display().to_string();
    let text = read_text(path, &file)?;
    let robot =
        parse(&text).map_err(|e| Error::input(&file, "", format!("a valid URDF document: {e}")))?;
    from_robot(&file, &robot)
}

/// Check a parsed robot: links named once, every joint's parent and child a
/// link, supported joint types, non-zero axes, finite limits and origins,
/// mimic drivers that exist; then [`Tree::new`] checks the tree itself.
pub fn from_robot(file: &str, robot: &urdf_rs::Robot) -> Result<Tree, Error> {
    let bad = |key: String, m: String| Error::input(file, key, m);
    let links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
    let mut index = BTreeMap::new();
    for (i, l) in links.iter().enumerate() {
        if index.insert(l.clone(), i).is_some() {
            return Err(bad(
                format!("link[name={l}]"),
                "a link name used once".into(),
            ));
        }
    }
    let mut jnames: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, j) in robot.joints.iter().enumerate() {
        if jnames.insert(j.name.as_str(), i).is_some() {
            return Err(bad(
                format!("joint[name={}]", j.name),
                "a joint name used once (postures and hand files name joints)".into(),
            ));
        }
    }
    let mut joints = Vec::with_capacity(robot.joints.len());
    for j in &robot.joints {
        joints.push(joint(file, j, &index, &jnames)?);
    }
    let mut collisions = Vec::with_capacity(robot.links.len());
    for l in &robot.links {
        let shapes = l
            .collision
            .iter()
            .map(collision)
            .collect::<Result<Vec<_>, _>>();
        collisions.push(shapes.map_err(|m| bad(format!("link[name={}].collision", l.name), m))?);
    }
    Tree::new(file, &robot.name, links, joints, collisions)
}

/// The largest joint origin offset accepted (m): a hand is under a metre;
/// 1e154 m made the manipulability volume run for ever.
pub const MAX_ORIGIN_M: f64 = 100.0;
/// The largest roll, pitch or yaw accepted (rad).
pub const MAX_RPY_RAD: f64 = 100.0;

fn joint(
    file: &str,
    j: &urdf_rs::Joint,
    links: &BTreeMap<String, usize>,
    joints: &BTreeMap<&str, usize>,
) -> Result<TreeJoint, Error> {
    let bad = |k: &str, m: String| Error::input(file, format!("joint[name={}].{k}", j.name), m);
    let link = |k: &str, name: &str| {
        links
            .get(name)
            .copied()
            .ok_or_else(|| bad(k, format!("a link of the URDF, got \"{name}\"")))
    };
    let parent = link("parent", &j.parent.link)?;
    let child = link("child", &j.child.link)?;
    use urdf_rs::JointType as T;
    let motion = match j.joint_type {
        T::Revolute | T::Continuous => Motion::Rotation,
        T::Prismatic => Motion::Translation,
        T::Fixed => Motion::Fixed,
        ref t => {
            return Err(bad(
                "type",
                format!("revolute, continuous, prismatic or fixed, got {t:?}"),
            ));
        }
    };
    let axis = crate::kinematics::unit_axis(j.axis.xyz.0).ok_or_else(|| {
        bad(
            "axis",
            format!(
                "a non-zero axis of finite components, got {:?}",
                j.axis.xyz.0
            ),
        )
    })?;
    let limits = matches!(j.joint_type, T::Revolute | T::Prismatic)
        .then_some((j.limit.lower, j.limit.upper));
    if let Some((lo, hi)) = limits {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(bad(
                "limit",
                format!("finite lower ≤ upper, got [{lo}, {hi}]"),
            ));
        }
    }
    let mimic = match &j.mimic {
        None => None,
        Some(m) => {
            let d = joints.get(m.joint.as_str()).copied().ok_or_else(|| {
                bad(
                    "mimic.joint",
                    format!("a joint of the URDF, got \"{}\"", m.joint),
                )
            })?;
            let (mul, off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            if !(mul.is_finite() && off.is_finite() && mul.abs() <= 100.0 && off.abs() <= 10.0) {
                return Err(bad(
                    "mimic",
                    format!(
                        "a multiplier within ±100 and an offset within ±10 (rad or m), got {} and {}",
                        handopt_core::short(mul),
                        handopt_core::short(off)
                    ),
                ));
            }
            Some((d, mul, off))
        }
    };
    let (xyz, rpy_) = (j.origin.xyz.0, j.origin.rpy.0);
    let within = |v: &[f64; 3], m: f64| v.iter().all(|x| x.is_finite() && x.abs() <= m);
    if !(within(&xyz, MAX_ORIGIN_M) && within(&rpy_, MAX_RPY_RAD)) {
        return Err(bad(
            "origin",
            format!(
                "xyz within ±{MAX_ORIGIN_M} m and rpy within ±{MAX_RPY_RAD} rad, got xyz {xyz:?} rpy {rpy_:?}"
            ),
        ));
    }
    let origin = transform(xyz, rpy_);
    Ok(TreeJoint {
        name: j.name.clone(),
        motion,
        parent,
        child,
        origin,
        axis,
        limits,
        mimic,
    })
}

fn collision(c: &urdf_rs::Collision) -> Result<Collision, String> {
    use urdf_rs::Geometry as G;
    let positive = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(format!("a collision {what} > 0, got {v}"))
        }
    };
    let shape = match &c.geometry {
        G::Sphere { radius } => Shape::Sphere {
            radius: positive("sphere radius", *radius)?,
        },
        G::Box { size } => Shape::Box {
            half: Vector3::new(
                positive("box size", size.0[0])? / 2.0,
                positive("box size", size.0[1])? / 2.0,
                positive("box size", size.0[2])? / 2.0,
            ),
        },
        G::Cylinder { radius, length } => Shape::Cylinder {
            radius: positive("cylinder radius", *radius)?,
            length: positive("cylinder length", *length)?,
        },
        G::Capsule { radius, length } => Shape::Capsule {
            radius: positive("capsule radius", *radius)?,
            length: positive("capsule length", *length)?,
        },
        G::Mesh { filename, .. } => Shape::Mesh {
            file: filename.clone(),
        },
    };
    let origin = transform(c.origin.xyz.0, c.origin.rpy.0);
    if origin.iter().any(|x| !x.is_finite()) {
        return Err("a collision origin with finite xyz and rpy".into());
    }
    Ok(Collision { origin, shape })
}

/// A tree as URDF text (links, joints with origin, axis, limits and
/// mimic; no collision geometry): a DH hand exported for simulators, and
/// the round trip the tests and benchmarks use.
pub fn to_xml(tree: &Tree) -> String {
    use std::fmt::Write;
    let mut x = format!("<robot name={:?}>\n", tree.name);
    for l in &tree.links {
        let _ = writeln!(x, "  <link name={l:?}/>");
    }
    for j in &tree.joints {
        let kind = match (j.motion, j.limits) {
            (Motion::Fixed, _) => "fixed",
            (Motion::Translation, _) => "prismatic",
            (Motion::Rotation, Some(_)) => "revolute",
            (Motion::Rotation, None) => "continuous",
        };
        let r = Rotation3::from_matrix_unchecked(j.origin.fixed_view::<3, 3>(0, 0).into_owned());
        let (roll, pitch, yaw) = r.euler_angles();
        let t = j.origin.fixed_view::<3, 1>(0, 3);
        let _ = writeln!(x, "  <joint name={:?} type=\"{kind}\">", j.name);
        let _ = writeln!(
            x,
            "    <parent link={:?}/><child link={:?}/>",
            tree.links[j.parent], tree.links[j.child]
        );
        let _ = writeln!(
            x,
            "    <origin xyz=\"{:e} {:e} {:e}\" rpy=\"{roll:e} {pitch:e} {yaw:e}\"/>",
            t[0], t[1], t[2]
        );
        let a = j.axis.into_inner();
        let _ = writeln!(x, "    <axis xyz=\"{:e} {:e} {:e}\"/>", a.x, a.y, a.z);
        if let Some((lo, hi)) = j.limits {
            let _ = writeln!(
                x,
                "    <limit lower=\"{lo:e}\" upper=\"{hi:e}\" effort=\"1\" velocity=\"1\"/>"
            );
        }
        if let Some((d, m, o)) = j.mimic {
            let _ = writeln!(
                x,
                "    <mimic joint={:?} multiplier=\"{m:e}\" offset=\"{o:e}\"/>",
                tree.joints[d].name
            );
        }
        let _ = writeln!(x, "  </joint>");
    }
    x + "</robot>\n"
}

/// A starting hand file for a URDF (`handopt hand from-urdf`): the `urdf`
/// line, the mimic structure as the actuation (the default), a compliance
/// for every moving joint, limits for continuous joints, and one example
/// grasp: every fingertip (leaf link below a moving joint) at its frame
/// origin on an auto object, the drivers at 40 % of their range.
pub fn starter(tree: &Tree, urdf: &str) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let q = toml_string;
    let key = toml_key;
    let _ = writeln!(
        t,
        "# Generated by `handopt hand from-urdf`: a starting point to edit."
    );
    let _ = writeln!(t, "schema = \"handopt-hand/1\"");
    let _ = writeln!(t, "name = {}", q(&tree.name));
    let _ = writeln!(
        t,
        "description = {}",
        q(&format!("{} from its URDF", tree.name))
    );
    let _ = writeln!(t, "source = {}", q(urdf));
    let _ = writeln!(t, "urdf = {}", q(urdf));
    let _ = writeln!(
        t,
        "# Mimic joints are rigid synergies (one per driver) of this stiffness."
    );
    let _ = writeln!(t, "drive_stiffness_nm_per_rad = 1.0\n");
    let _ = writeln!(t, "[defaults]\nmu = 0.5\nfmin_n = 0.5\nfmax_n = 10.0\n");
    let _ = writeln!(
        t,
        "# Joint compliance in series (N·m/rad); remove a line for a rigid joint."
    );
    let mut drivers = Vec::new();
    for j in tree.joints.iter().filter(|j| j.motion != Motion::Fixed) {
        let _ = writeln!(t, "[joints.{}]\nstiffness_nm_per_rad = 1.0", key(&j.name));
        let (lo, hi) = match j.limits {
            Some(l) => l,
            None => {
                let _ = writeln!(t, "# continuous in the URDF: limits for the grasps");
                let _ = writeln!(t, "lower_rad = -3.141593\nupper_rad = 3.141593");
                (-std::f64::consts::PI, std::f64::consts::PI)
            }
        };
        if j.mimic.is_none() {
            drivers.push(format!("{} = {:.4}", key(&j.name), lo + 0.4 * (hi - lo)));
        }
    }
    let tips: Vec<&str> = tree
        .leaves()
        .into_iter()
        .filter(|&l| {
            tree.path(l)
                .iter()
                .any(|&j| tree.joints[j].motion != Motion::Fixed)
        })
        .map(|l| tree.links[l].as_str())
        .collect();
    if tips.len() < 2 {
        let _ = writeln!(t, "\n# No grasp: fewer than two fingertip links found.");
        return t;
    }
    let _ = writeln!(t, "\n[[grasps]]\nname = \"fingertips\"");
    let _ = writeln!(
        t,
        "description = \"every fingertip link's origin on an auto object (normals toward the centroid), drivers at 40 % of their range\""
    );
    let _ = writeln!(t, "posture_rad = {{ {} }}", drivers.join(", "));
    let _ = writeln!(t, "object = {{ kind = \"auto\" }}\ncontacts = [");
    for tip in tips {
        let _ = writeln!(t, "  {{ link = {}, point_m = [0.0, 0.0, 0.0] }},", q(tip));
    }
    let _ = writeln!(t, "]");
    t
}

/// A TOML basic string of `s` (quotes, backslashes, control characters
/// escaped; other characters as they are).
pub fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// `s` as a TOML key: bare when it is only ASCII letters, digits, `_` and
/// `-`, else quoted (a `.` in a bare key would nest a table).
pub fn toml_key(s: &str) -> String {
    let bare = !s.is_empty()
        && s.bytes()
            .all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'-');
    if bare { s.to_string() } else { toml_string(s) }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="t">
  <link name="base"/><link name="a"/><link name="b"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.01 0.02 0.03" rpy="0.3 -0.2 0.5"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.04 0 0" rpy="0 0.4 0"/><axis xyz="0 1 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="0.5" offset="0.1"/></joint>
  <joint name="s" type="prismatic"><parent link="b"/><child link="tip"/>
    <origin xyz="0.03 0.01 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.02" effort="1" velocity="1"/></joint>
</robot>"#;

    fn tree() -> Tree {
        from_robot("t.urdf", &urdf_rs::read_from_string(TWO_LINK).unwrap()).unwrap()
    }

    #[test]
    fn the_geometric_jacobian_matches_finite_differences() {
        let t = tree();
        let q = [0.7, -0.3, 0.01];
        let p = Vector3::new(0.005, -0.002, 0.003);
        let tip = t.links.iter().position(|l| l == "tip").unwrap();
        let jac = t.point_jacobian(&q, tip, &p);
        let at = |q: &[f64]| (t.frames(q)[tip] * p.push(1.0)).xyz();
        for k in 0..3 {
            let h = 1e-6;
            let (mut a, mut b) = (q, q);
            a[k] += h;
            b[k] -= h;
            let fd = (at(&a) - at(&b)) / (2.0 * h);
            let col = Vector3::new(jac[(0, k)], jac[(1, k)], jac[(2, k)]);
            assert!((fd - col).norm() < 1e-8, "joint {k}: {fd} vs {col}");
        }
    }

    #[test]
    fn mimic_joints_follow_their_driver() {
        let t = tree();
        let q = t
            .joint_values(&BTreeMap::from([("j1".to_string(), 0.8)]))
            .unwrap();
        assert_eq!(q, vec![0.8, 0.5 * 0.8 + 0.1, 0.0]);
    }
}
