//! URDF hands: the kinematic tree of a URDF file (parsed by `urdf-rs`),
//! checked, and its forward kinematics.
//!
//! A joint is its origin transform (xyz, then fixed-axis roll–pitch–yaw:
//! R = Rz(yaw) Ry(pitch) Rx(roll), URDF's convention) followed by a rotation
//! about its axis (revolute, continuous) or a translation along it
//! (prismatic); fixed joints are the origin alone. `<mimic>` joints follow
//! their driver: q = multiplier · q_driver + offset (chains resolved). This
//! is the first part of the URDF import: the tree, its checks and its link
//! frames (`handopt hand frames`); grasps on URDF hands come next.

use handopt_core::Error;
use nalgebra::{Matrix3, Matrix4, Rotation3, Unit, Vector3};
use std::collections::BTreeMap;
use std::path::Path;

/// How a joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Rotation about the axis (revolute, continuous).
    Rotation,
    /// Translation along the axis (prismatic).
    Translation,
    /// None (fixed): the child is rigidly attached.
    Fixed,
}

/// One joint of the tree.
#[derive(Clone, Debug)]
pub struct TreeJoint {
    /// Its URDF name.
    pub name: String,
    /// How it moves.
    pub motion: Motion,
    /// Parent and child link (indices into [`UrdfTree::links`]).
    pub parent: usize,
    /// The child link.
    pub child: usize,
    /// Origin: parent link frame → joint frame at q = 0.
    pub origin: Matrix4<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// (lower, upper) for revolute and prismatic joints.
    pub limits: Option<(f64, f64)>,
    /// (driver joint index, multiplier, offset) of a mimic joint.
    pub mimic: Option<(usize, f64, f64)>,
}

/// A URDF file's kinematic tree.
#[derive(Clone, Debug)]
pub struct UrdfTree {
    /// The file, for messages.
    pub file: String,
    /// The robot's name.
    pub name: String,
    /// Link names, in file order.
    pub links: Vec<String>,
    /// Joints, in file order.
    pub joints: Vec<TreeJoint>,
    /// The root link.
    pub root: usize,
    /// Joint indices, parents before children.
    order: Vec<usize>,
}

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

impl UrdfTree {
    /// Read and check a URDF file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::input(&file, "", format!("a readable URDF file: {e}")))?;
        let robot = urdf_rs::read_from_string(&text)
            .map_err(|e| Error::input(&file, "", format!("a valid URDF document: {e}")))?;
        Self::from_robot(&file, &robot)
    }

    /// Check a parsed robot: links named once, every joint's parent and child
    /// a link, each link the child of at most one joint, one root, no cycle,
    /// mimic drivers that exist (and no mimic cycle).
    pub fn from_robot(file: &str, robot: &urdf_rs::Robot) -> Result<Self, Error> {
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
        let jnames: BTreeMap<&str, usize> = robot
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.as_str(), i))
            .collect();
        let mut joints = Vec::with_capacity(robot.joints.len());
        let mut parent_of: Vec<Option<usize>> = vec![None; links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            let key = |k: &str| format!("joint[name={}].{k}", j.name);
            let link = |k: &str, name: &str| {
                index
                    .get(name)
                    .copied()
                    .ok_or_else(|| bad(key(k), format!("a link of the URDF, got \"{name}\"")))
            };
            let parent = link("parent", &j.parent.link)?;
            let child = link("child", &j.child.link)?;
            if let Some(other) = parent_of[child] {
                return Err(bad(
                    key("child"),
                    format!(
                        "link \"{}\" is the child of joints \"{}\" and \"{}\"; a URDF is a tree",
                        links[child], robot.joints[other].name, j.name
                    ),
                ));
            }
            parent_of[child] = Some(ji);
            use urdf_rs::JointType as T;
            let motion = match j.joint_type {
                T::Revolute | T::Continuous => Motion::Rotation,
                T::Prismatic => Motion::Translation,
                T::Fixed => Motion::Fixed,
                ref t => {
                    return Err(bad(
                        key("type"),
                        format!("revolute, continuous, prismatic or fixed, got {t:?}"),
                    ));
                }
            };
            let a = Vector3::from(j.axis.xyz.0);
            let axis = Unit::try_new(a, 1e-12)
                .ok_or_else(|| bad(key("axis"), "a non-zero axis".into()))?;
            let limits = matches!(j.joint_type, T::Revolute | T::Prismatic)
                .then_some((j.limit.lower, j.limit.upper));
            if let Some((lo, hi)) = limits {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(bad(
                        key("limit"),
                        format!("finite lower ≤ upper, got [{lo}, {hi}]"),
                    ));
                }
            }
            let mimic = match &j.mimic {
                None => None,
                Some(m) => {
                    let d = jnames.get(m.joint.as_str()).copied().ok_or_else(|| {
                        bad(
                            key("mimic.joint"),
                            format!("a joint of the URDF, got \"{}\"", m.joint),
                        )
                    })?;
                    Some((d, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0)))
                }
            };
            let o = &j.origin;
            let origin = transform(o.xyz.0, o.rpy.0);
            if origin.iter().any(|x| !x.is_finite()) {
                return Err(bad(key("origin"), "finite xyz and rpy".into()));
            }
            joints.push(TreeJoint {
                name: j.name.clone(),
                motion,
                parent,
                child,
                origin,
                axis,
                limits,
                mimic,
            });
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&l| parent_of[l].is_none())
            .collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots.iter().map(|&r| links[r].as_str()).collect();
            return Err(bad(
                "robot".into(),
                if names.is_empty() {
                    "one root link (a link no joint has as child); every link is a child: the joints form a cycle".into()
                } else {
                    format!("one root link, got {}: {}", names.len(), names.join(", "))
                },
            ));
        }
        let root = roots[0];
        // Parents before children, from the root; a link not reached is on a cycle.
        let mut order = Vec::with_capacity(joints.len());
        let mut reached = vec![false; links.len()];
        reached[root] = true;
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            for (ji, j) in joints.iter().enumerate().filter(|(_, j)| j.parent == l) {
                order.push(ji);
                reached[j.child] = true;
                stack.push(j.child);
            }
        }
        if let Some(l) = (0..links.len()).find(|&l| !reached[l]) {
            return Err(bad(
                format!("link[name={}]", links[l]),
                "a link reached from the root; its joints form a cycle".into(),
            ));
        }
        let tree = UrdfTree {
            file: file.into(),
            name: robot.name.clone(),
            links,
            joints,
            root,
            order,
        };
        for (i, _) in tree.joints.iter().enumerate() {
            tree.mimic_root(i)?;
        }
        Ok(tree)
    }

    /// The joint a mimic chain ends at, with the composed (multiplier,
    /// offset); a cycle of mimics is an error.
    fn mimic_root(&self, mut i: usize) -> Result<(usize, f64, f64), Error> {
        let (mut mul, mut off) = (1.0, 0.0);
        for _ in 0..=self.joints.len() {
            match self.joints[i].mimic {
                None => return Ok((i, mul, off)),
                Some((d, m, o)) => {
                    // q_i = m q_d + o, and q_start = mul q_i + off.
                    off += mul * o;
                    mul *= m;
                    i = d;
                }
            }
        }
        Err(Error::input(
            &self.file,
            format!("joint[name={}].mimic", self.joints[i].name),
            "a mimic chain that ends at a driven joint; these mimics form a cycle",
        ))
    }

    /// Joint values for a posture given by joint name (unnamed joints 0;
    /// mimic joints follow their drivers and may not be named).
    pub fn joint_values(&self, posture: &BTreeMap<String, f64>) -> Result<Vec<f64>, Error> {
        for (name, &v) in posture {
            let Some(j) = self.joints.iter().find(|j| &j.name == name) else {
                return Err(Error::input(
                    "--posture",
                    name,
                    format!("a joint of {}", self.file),
                ));
            };
            if j.mimic.is_some() {
                return Err(Error::input(
                    "--posture",
                    name,
                    "a driven joint: this one mimics another and follows it",
                ));
            }
            if j.motion == Motion::Fixed {
                return Err(Error::input(
                    "--posture",
                    name,
                    "a moving joint, not a fixed one",
                ));
            }
            if !v.is_finite() {
                return Err(Error::input("--posture", name, "a finite value"));
            }
        }
        let own = |j: &TreeJoint| posture.get(&j.name).copied().unwrap_or(0.0);
        self.joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let (root, mul, off) = self.mimic_root(i)?;
                let q = if j.mimic.is_some() {
                    mul * own(&self.joints[root]) + off
                } else {
                    own(j)
                };
                if let Some((lo, hi)) = j.limits {
                    if q < lo - 1e-9 || q > hi + 1e-9 {
                        return Err(Error::input(
                            "--posture",
                            &j.name,
                            format!(
                                "a value within the joint limits [{lo}, {hi}], got {}",
                                handopt_core::short(q)
                            ),
                        ));
                    }
                }
                Ok(q)
            })
            .collect()
    }

    /// World frame (root frame) of every link, in link order, for joint
    /// values `q` (one per joint, as [`Self::joint_values`] gives).
    pub fn frames(&self, q: &[f64]) -> Vec<Matrix4<f64>> {
        let mut f = vec![Matrix4::identity(); self.links.len()];
        for &ji in &self.order {
            let j = &self.joints[ji];
            let motion = match j.motion {
                Motion::Fixed => Matrix4::identity(),
                Motion::Rotation => {
                    let r = Rotation3::from_axis_angle(&j.axis, q[ji]);
                    r.to_homogeneous()
                }
                Motion::Translation => {
                    let mut m = Matrix4::identity();
                    let t = j.axis.into_inner() * q[ji];
                    m[(0, 3)] = t.x;
                    m[(1, 3)] = t.y;
                    m[(2, 3)] = t.z;
                    m
                }
            };
            f[j.child] = f[j.parent] * j.origin * motion;
        }
        f
    }
}

impl UrdfTree {
    /// The joints from the root to `link`, root first.
    pub fn path(&self, link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut l = link;
        while let Some(ji) = self.joints.iter().position(|j| j.child == l) {
            path.push(ji);
            l = self.joints[ji].parent;
        }
        path.reverse();
        path
    }

    /// The 3 × n Jacobian of a point fixed in `link` (given in the link's
    /// frame) with respect to every joint's own value q_j (n = number of
    /// joints), by the geometric formula: a revolute joint on the path adds
    /// z × (p − o), a prismatic one z, others nothing. Mimic coupling is
    /// not applied here: the joint-space map is the synergy matrix's job.
    pub fn point_jacobian(
        &self,
        q: &[f64],
        link: usize,
        point: &Vector3<f64>,
    ) -> nalgebra::DMatrix<f64> {
        let frames = self.frames(q);
        let f = &frames[link];
        let p = (f * point.push(1.0)).xyz();
        let mut jac = nalgebra::DMatrix::zeros(3, self.joints.len());
        for ji in self.path(link) {
            let j = &self.joints[ji];
            // The joint frame: the parent's frame times the origin.
            let jf = frames[j.parent] * j.origin;
            let z = jf.fixed_view::<3, 3>(0, 0) * j.axis.into_inner();
            let o = jf.fixed_view::<3, 1>(0, 3).into_owned();
            let col = match j.motion {
                Motion::Rotation => z.cross(&(p - o)),
                Motion::Translation => z,
                Motion::Fixed => Vector3::zeros(),
            };
            jac.fixed_view_mut::<3, 1>(0, ji).copy_from(&col);
        }
        jac
    }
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

    fn tree() -> UrdfTree {
        UrdfTree::from_robot("t.urdf", &urdf_rs::read_from_string(TWO_LINK).unwrap()).unwrap()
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
