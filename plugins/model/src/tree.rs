//! Kinematics as a tree of general joints, the one path every hand takes
//! (DH fingers and URDF files alike).
//!
//! A joint is its origin transform (parent link frame → joint frame at
//! q = 0) followed by a rotation about its unit axis ([`Motion::Rotation`])
//! or a translation along it ([`Motion::Translation`]); a fixed joint is the
//! origin alone and folds its child into the parent. `<mimic>` joints follow
//! their driver: q = multiplier · q_driver + offset (chains resolved).
//!
//! A DH row (SynGrasp's `Rz(θ + q)·Tz(d)·Tx(a)·Rx(α)`) is one case
//! ([`Tree::from_dh`]): joint k turns about z of the frame T_k, and the
//! fixed part `Rz(θ)·Tz(d)·Tx(a)·Rx(α)` is the origin of joint k + 1.

use crate::kinematics::{Dh, dh_transform};
use handopt_core::Error;
use nalgebra::{DMatrix, Matrix4, Rotation3, Unit, Vector3};
use std::collections::BTreeMap;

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
    /// Its name (URDF name, or the DH joint's name).
    pub name: String,
    /// How it moves.
    pub motion: Motion,
    /// Parent link (index into [`Tree::links`]).
    pub parent: usize,
    /// The child link.
    pub child: usize,
    /// Origin: parent link frame → joint frame at q = 0.
    pub origin: Matrix4<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// (lower, upper) for revolute and prismatic joints; `None` for
    /// continuous and fixed ones.
    pub limits: Option<(f64, f64)>,
    /// (driver joint index, multiplier, offset) of a mimic joint.
    pub mimic: Option<(usize, f64, f64)>,
}

/// A collision primitive of a link, in the link's frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A sphere about the origin.
    Sphere {
        /// radius (m)
        radius: f64,
    },
    /// A box about the origin.
    Box {
        /// half extents (m)
        half: Vector3<f64>,
    },
    /// A cylinder along z, centred on the origin.
    Cylinder {
        /// radius (m)
        radius: f64,
        /// length (m)
        length: f64,
    },
    /// A capsule along z (the segment's length, without the caps).
    Capsule {
        /// radius (m)
        radius: f64,
        /// length (m)
        length: f64,
    },
    /// A mesh, not loaded (named for the message).
    Mesh {
        /// its file name as the URDF gives it
        file: String,
    },
}

/// A collision primitive placed in its link's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    /// Link frame → shape frame.
    pub origin: Matrix4<f64>,
    /// The shape.
    pub shape: Shape,
}

/// A kinematic tree.
#[derive(Clone, Debug)]
pub struct Tree {
    /// The file it came from, for messages.
    pub file: String,
    /// The robot's name.
    pub name: String,
    /// Link names.
    pub links: Vec<String>,
    /// Joints.
    pub joints: Vec<TreeJoint>,
    /// Collision primitives per link (empty for DH hands).
    pub collisions: Vec<Vec<Collision>>,
    /// The root link.
    pub root: usize,
    /// Joint indices, parents before children.
    order: Vec<usize>,
    /// The joint whose child each link is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
}

/// One finger of a DH hand, as the tree needs it.
#[derive(Clone, Debug)]
pub struct DhFinger {
    /// Finger name (its tip link is `<name>_tip`).
    pub name: String,
    /// Base transform.
    pub base: Matrix4<f64>,
    /// (joint name, DH row, (lower, upper)) from the base out.
    pub joints: Vec<(String, Dh, (f64, f64))>,
}

impl Tree {
    /// Check a tree and put its joints in order: each link the child of at
    /// most one joint, one root, no cycle, mimic drivers that end at a
    /// driven joint.
    pub fn new(
        file: &str,
        name: &str,
        links: Vec<String>,
        joints: Vec<TreeJoint>,
        collisions: Vec<Vec<Collision>>,
    ) -> Result<Self, Error> {
        let bad = |key: String, m: String| Error::input(file, key, m);
        if links.is_empty() {
            return Err(bad(
                "robot".into(),
                "a robot with at least one link, got none".into(),
            ));
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        for (ji, j) in joints.iter().enumerate() {
            if let Some(other) = parent_joint[j.child] {
                return Err(bad(
                    format!("joint[name={}].child", j.name),
                    format!(
                        "link \"{}\" is the child of joints \"{}\" and \"{}\"; a URDF is a tree",
                        links[j.child], joints[other].name, j.name
                    ),
                ));
            }
            parent_joint[j.child] = Some(ji);
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&l| parent_joint[l].is_none())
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
        let tree = Tree {
            file: file.into(),
            name: name.into(),
            links,
            joints,
            collisions,
            root,
            order,
            parent_joint,
        };
        for i in 0..tree.joints.len() {
            let (root, _, _) = tree.mimic_root(i)?;
            // A mimic of a fixed joint follows nothing (found by the
            // hostile round: `from-urdf` wrote a file `validate` refused).
            if tree.joints[i].mimic.is_some() && tree.joints[root].motion == Motion::Fixed {
                return Err(bad(
                    format!("joint[name={}].mimic", tree.joints[i].name),
                    format!(
                        "a mimic chain ending at a moving joint, got the fixed joint \"{}\"",
                        tree.joints[root].name
                    ),
                ));
            }
        }
        Ok(tree)
    }

    /// A DH hand as a tree: a root link `palm`; joint k of a finger has the
    /// finger's base (k = 0) or the previous row's fixed part as origin, turns
    /// about z, and its child link carries the joint's name; a fixed joint
    /// to `<finger>_tip` holds the last row's fixed part.
    pub fn from_dh(file: &str, name: &str, fingers: &[DhFinger]) -> Result<Self, Error> {
        let mut links = vec!["palm".to_string()];
        let mut joints = Vec::new();
        for f in fingers {
            let mut parent = 0;
            let mut origin = f.base;
            for (jn, row, (lo, hi)) in &f.joints {
                links.push(jn.clone());
                let child = links.len() - 1;
                joints.push(TreeJoint {
                    name: jn.clone(),
                    motion: Motion::Rotation,
                    parent,
                    child,
                    origin,
                    axis: Vector3::z_axis(),
                    limits: Some((*lo, *hi)),
                    mimic: None,
                });
                parent = child;
                origin = dh_transform(row, 0.0);
            }
            links.push(format!("{}_tip", f.name));
            joints.push(TreeJoint {
                name: format!("{}_tip", f.name),
                motion: Motion::Fixed,
                parent,
                child: links.len() - 1,
                origin,
                axis: Vector3::z_axis(),
                limits: None,
                mimic: None,
            });
        }
        let n = links.len();
        Tree::new(file, name, links, joints, vec![Vec::new(); n])
    }

    /// Index of a link by name.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l == name)
    }

    /// Index of a joint by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Links no joint has as parent (fingertips, in link order).
    pub fn leaves(&self) -> Vec<usize> {
        (0..self.links.len())
            .filter(|&l| !self.joints.iter().any(|j| j.parent == l))
            .collect()
    }

    /// The joint a mimic chain ends at, with the composed (multiplier,
    /// offset) such that q_i = multiplier · q_root + offset; a cycle of
    /// mimics is an error.
    pub fn mimic_root(&self, mut i: usize) -> Result<(usize, f64, f64), Error> {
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
                    "posture",
                    name,
                    format!("a joint of {}", self.file),
                ));
            };
            if j.mimic.is_some() {
                return Err(Error::input(
                    "posture",
                    name,
                    "a driven joint: this one mimics another and follows it",
                ));
            }
            if j.motion == Motion::Fixed {
                return Err(Error::input(
                    "posture",
                    name,
                    "a moving joint, not a fixed one",
                ));
            }
            if !v.is_finite() {
                return Err(Error::input("posture", name, "a finite value"));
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
                        // Name what set the value: the posture given, or
                        // the default 0 (or a mimic's driver) when none was.
                        let given = posture.contains_key(&j.name);
                        let why = if given {
                            String::new()
                        } else if j.mimic.is_some() {
                            format!(" (it follows {})", self.joints[root].name)
                        } else {
                            " (no posture value given: 0 by default; give one inside the limits)"
                                .into()
                        };
                        return Err(Error::input(
                            "posture",
                            &j.name,
                            format!(
                                "a value within the joint limits [{}, {}], got {}{why}",
                                handopt_core::short(lo),
                                handopt_core::short(hi),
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
        self.frames_with(|ji| q[ji])
    }

    /// [`Self::frames`] with joint `ji`'s value given by `q(ji)`.
    pub fn frames_with(&self, q: impl Fn(usize) -> f64) -> Vec<Matrix4<f64>> {
        let mut f = vec![Matrix4::identity(); self.links.len()];
        for &ji in &self.order {
            let j = &self.joints[ji];
            // The root's frame is the world's: no product for its children.
            f[j.child] = if j.parent == self.root {
                j.moved(q(ji))
            } else {
                compose(&f[j.parent], &j.moved(q(ji)))
            };
        }
        f
    }
}

/// The product of two rigid transforms, using their last row [0, 0, 0, 1]:
/// 36 products instead of a 4 × 4 product's 64.
pub fn compose(a: &Matrix4<f64>, b: &Matrix4<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    for c in 0..4 {
        let (b0, b1, b2) = (b[(0, c)], b[(1, c)], b[(2, c)]);
        let t = if c == 3 { 1.0 } else { 0.0 };
        for r in 0..3 {
            m[(r, c)] = a[(r, 0)] * b0 + a[(r, 1)] * b1 + a[(r, 2)] * b2 + a[(r, 3)] * t;
        }
    }
    m
}

impl TreeJoint {
    /// Parent link frame → child link frame at value q: origin · motion(q),
    /// without forming the motion's 4 × 4 (a rotation about z, the DH case,
    /// mixes two columns of the origin).
    pub fn moved(&self, q: f64) -> Matrix4<f64> {
        let mut m = self.origin;
        match self.motion {
            Motion::Fixed => {}
            Motion::Rotation if self.axis.into_inner() == Vector3::z() => {
                let (s, c) = q.sin_cos();
                for r in 0..3 {
                    let (x, y) = (self.origin[(r, 0)], self.origin[(r, 1)]);
                    m[(r, 0)] = c * x + s * y;
                    m[(r, 1)] = c * y - s * x;
                }
            }
            Motion::Rotation => {
                let r = Rotation3::from_axis_angle(&self.axis, q);
                let rot = self.origin.fixed_view::<3, 3>(0, 0) * r.matrix();
                m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rot);
            }
            Motion::Translation => {
                let t = self.origin.fixed_view::<3, 3>(0, 0) * (self.axis.into_inner() * q);
                for r in 0..3 {
                    m[(r, 3)] += t[r];
                }
            }
        }
        m
    }
}

impl Tree {
    /// The joints from the root to `link`, root first.
    pub fn path(&self, link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut l = link;
        while let Some(ji) = self.parent_joint[l] {
            path.push(ji);
            l = self.joints[ji].parent;
        }
        path.reverse();
        path
    }

    /// The joint whose child `link` is (`None` for the root).
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        self.parent_joint[link]
    }

    /// Columns of the point Jacobian of a world point `p` carried by `link`,
    /// at link frames `frames` ([`Self::frames`]): for each moving joint on
    /// the root-to-link path, (joint index, z × (p − o) for a rotation or z
    /// for a translation), z the joint's world axis and o its origin.
    pub fn jacobian_columns(
        &self,
        frames: &[Matrix4<f64>],
        link: usize,
        p: &Vector3<f64>,
    ) -> Vec<(usize, Vector3<f64>)> {
        let mut cols = Vec::new();
        self.each_column(frames, link, p, |ji, col| cols.push((ji, col)));
        cols
    }

    /// [`Self::jacobian_columns`] without allocating: `f(joint, column)`.
    /// The joint's world axis is the child frame's rotation times the axis
    /// (the motion keeps the axis), and a rotation keeps the child's origin
    /// at the joint's.
    pub fn each_column(
        &self,
        frames: &[Matrix4<f64>],
        link: usize,
        p: &Vector3<f64>,
        mut f: impl FnMut(usize, Vector3<f64>),
    ) {
        let mut l = link;
        while let Some(ji) = self.parent_joint[l] {
            let j = &self.joints[ji];
            let child = &frames[j.child];
            l = j.parent;
            if j.motion == Motion::Fixed {
                continue;
            }
            let a = j.axis.into_inner();
            let z = if a == Vector3::z() {
                child.fixed_view::<3, 1>(0, 2).into_owned()
            } else {
                child.fixed_view::<3, 3>(0, 0) * a
            };
            let col = match j.motion {
                Motion::Rotation => z.cross(&(p - child.fixed_view::<3, 1>(0, 3))),
                _ => z,
            };
            f(ji, col);
        }
    }

    /// The 3 × n Jacobian of a point fixed in `link` (given in the link's
    /// frame) with respect to every joint's own value q_j (n = number of
    /// joints). Mimic coupling is not applied here: the joint-space map is
    /// the synergy matrix's job.
    pub fn point_jacobian(&self, q: &[f64], link: usize, point: &Vector3<f64>) -> DMatrix<f64> {
        let frames = self.frames(q);
        let p = (frames[link] * point.push(1.0)).xyz();
        let mut jac = DMatrix::zeros(3, self.joints.len());
        for (ji, col) in self.jacobian_columns(&frames, link, &p) {
            jac.fixed_view_mut::<3, 1>(0, ji).copy_from(&col);
        }
        jac
    }
}

impl Shape {
    /// `sphere`, `box`, `cylinder`, `capsule` or `mesh`.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Box { .. } => "box",
            Shape::Cylinder { .. } => "cylinder",
            Shape::Capsule { .. } => "capsule",
            Shape::Mesh { .. } => "mesh",
        }
    }

    /// The point of the solid shape (in its own frame) closest to `p`; `p`
    /// itself when inside. `None` for a mesh.
    pub fn closest(&self, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        let toward = |c: Vector3<f64>, r: f64| {
            let d = p - c;
            if d.norm() <= r {
                *p
            } else {
                c + d.normalize() * r
            }
        };
        match self {
            Shape::Sphere { radius } => Some(toward(Vector3::zeros(), *radius)),
            Shape::Box { half } => Some(Vector3::from_fn(|i, _| p[i].clamp(-half[i], half[i]))),
            Shape::Cylinder { radius, length } => {
                let z = p.z.clamp(-length / 2.0, length / 2.0);
                let radial = Vector3::new(p.x, p.y, 0.0);
                let r = radial.norm();
                let radial = if r > *radius {
                    radial * (radius / r)
                } else {
                    radial
                };
                Some(Vector3::new(radial.x, radial.y, z))
            }
            Shape::Capsule { radius, length } => {
                let c = Vector3::new(0.0, 0.0, p.z.clamp(-length / 2.0, length / 2.0));
                Some(toward(c, *radius))
            }
            Shape::Mesh { .. } => None,
        }
    }
}
