//! A hand's joints on its kinematic tree, whether the tree comes from DH
//! fingers or from a URDF file: the joint properties the hand file adds
//! (limits, stiffnesses, springs, pre-loads), the posture of every joint
//! (mimic joints from their drivers), link frames, Jacobian columns and the
//! chains drawn in pictures.

use crate::spec::{HandSpec, Names, Num, Posture};
use crate::tree::{DhFinger, Motion, Tree};
use handopt_core::Error;
use nalgebra::{DMatrix, Matrix4, Vector3};
use std::collections::BTreeMap;
use std::path::Path;

/// One joint of the hand: one column of J.
#[derive(Clone, Debug)]
pub struct HandJoint {
    /// Its name (DH joint or URDF joint).
    pub name: String,
    /// Where the hand file describes it, for messages (`fingers[0].joints[1]`
    /// or `joints.index_proximal_joint`).
    pub key: String,
    /// Its joint in the tree.
    pub tree: usize,
    /// Limits (rad, m for prismatic); `None`: a continuous joint the file
    /// gives no limits.
    pub limits: Option<(f64, f64)>,
    /// Structural stiffness Kq (N·m/rad); absent: rigid.
    pub stiffness: Option<Num>,
    /// Torsional spring (N·m/rad).
    pub spring: Option<Num>,
    /// Spring pre-load θ0 (rad).
    pub preload: Option<Num>,
    /// Pre-load bounds (rad).
    pub preload_bounds: Option<[f64; 2]>,
    /// Link radius (m).
    pub link_radius: f64,
    /// Finger index (the branch of the tree it is on).
    pub finger: usize,
    /// (hand index of the driving joint, multiplier, offset) of a mimic joint.
    pub mimic: Option<(usize, f64, f64)>,
    /// A mimic joint's coupling entry override.
    pub coupling: Option<Num>,
}

/// The hand's joints on its tree.
#[derive(Clone, Debug)]
pub struct Body {
    /// The kinematic tree.
    pub tree: Tree,
    /// The hand joints, in column order.
    pub joints: Vec<HandJoint>,
    /// Hand joint of each tree joint (`None` for fixed ones).
    pub of_tree: Vec<Option<usize>>,
    /// From a URDF file.
    pub urdf: bool,
}

impl Body {
    /// The body of a validated DH hand.
    pub fn from_dh(spec: &HandSpec, file: &str) -> Result<Body, Error> {
        let fingers: Vec<DhFinger> = spec
            .fingers
            .iter()
            .map(|f| DhFinger {
                name: f.name.clone(),
                base: f.base(),
                joints: f
                    .joints
                    .iter()
                    .zip(f.dh_rows())
                    .map(|(j, row)| (j.name.clone(), row, (j.lower_rad, j.upper_rad)))
                    .collect(),
            })
            .collect();
        let tree = Tree::from_dh(file, &spec.name, &fingers)?;
        let mut joints = Vec::new();
        for (fi, f) in spec.fingers.iter().enumerate() {
            for (ji, j) in f.joints.iter().enumerate() {
                joints.push(HandJoint {
                    name: j.name.clone(),
                    key: format!("fingers[{fi}].joints[{ji}]"),
                    tree: tree.joint(&j.name).unwrap_or_default(),
                    limits: Some((j.lower_rad, j.upper_rad)),
                    stiffness: j.stiffness_nm_per_rad.clone(),
                    spring: j.spring_nm_per_rad.clone(),
                    preload: j.preload_rad.clone(),
                    preload_bounds: crate::spec::preload_pair(&j.preload_bounds_rad),
                    link_radius: j.link_radius_m,
                    finger: fi,
                    mimic: None,
                    coupling: None,
                });
            }
        }
        Ok(Self::assemble(tree, joints, false))
    }

    /// The URDF or MJCF a hand file names, relative to the file's directory.
    pub fn load_tree(
        name: &str,
        format: crate::spec::TreeFormat,
        file: &Path,
    ) -> Result<Tree, Error> {
        let path = file.parent().unwrap_or(Path::new(".")).join(name);
        match format {
            crate::spec::TreeFormat::Urdf => crate::urdf::load(&path),
            crate::spec::TreeFormat::Mjcf => Ok(crate::mjcf::load(&path)?.tree),
        }
    }

    /// The names a URDF hand file may use.
    pub fn urdf_names(tree: &Tree) -> Names {
        let moving = || tree.joints.iter().filter(|j| j.motion != Motion::Fixed);
        Names {
            joints: moving().map(|j| j.name.clone()).collect(),
            posture: moving()
                .filter(|j| j.mimic.is_none())
                .map(|j| j.name.clone())
                .collect(),
            links: Some(tree.links.clone()),
        }
    }

    /// The body of a validated URDF hand file: every moving joint is a hand
    /// joint, with the file's `[joints.NAME]` properties.
    pub fn from_urdf(spec: &HandSpec, tree: Tree, file: &str) -> Result<Body, Error> {
        let moving: Vec<usize> = (0..tree.joints.len())
            .filter(|&t| tree.joints[t].motion != Motion::Fixed)
            .collect();
        let hand_of = |t: usize| moving.iter().position(|&m| m == t);
        let mut branches: Vec<usize> = Vec::new();
        let mut joints = Vec::with_capacity(moving.len());
        for &t in &moving {
            let tj = &tree.joints[t];
            let props = spec.joints.get(&tj.name).cloned().unwrap_or_default();
            // The finger: the first moving joint on the path from the root.
            let first = tree
                .path(tj.child)
                .into_iter()
                .find(|&p| tree.joints[p].motion != Motion::Fixed)
                .unwrap_or(t);
            let finger = match branches.iter().position(|&b| b == first) {
                Some(f) => f,
                None => {
                    branches.push(first);
                    branches.len() - 1
                }
            };
            let mimic = match tj.mimic {
                None => None,
                Some(_) => {
                    let (root, mul, off) = tree.mimic_root(t)?;
                    let driver = hand_of(root).ok_or_else(|| {
                        Error::input(
                            file,
                            format!("joint[name={}].mimic", tj.name),
                            "a mimic chain ending at a moving joint",
                        )
                    })?;
                    Some((driver, mul, off))
                }
            };
            let limits = match (props.lower_rad, props.upper_rad, tj.limits) {
                (Some(lo), Some(hi), _) => Some((lo, hi)),
                (lo, hi, Some((ulo, uhi))) => Some((lo.unwrap_or(ulo), hi.unwrap_or(uhi))),
                _ => None,
            };
            if let Some((lo, hi)) = limits.filter(|(lo, hi)| lo > hi) {
                return Err(Error::input(
                    file,
                    format!("joints.{}.lower_rad", tj.name),
                    format!("lower ≤ upper, got {lo} > {hi}"),
                ));
            }
            joints.push(HandJoint {
                name: tj.name.clone(),
                key: format!("joints.{}", tj.name),
                tree: t,
                limits,
                stiffness: props.stiffness_nm_per_rad,
                spring: props.spring_nm_per_rad,
                preload: props.preload_rad,
                preload_bounds: crate::spec::preload_pair(&props.preload_bounds_rad),
                link_radius: props.link_radius_m,
                finger,
                mimic,
                coupling: props.coupling,
            });
        }
        Ok(Self::assemble(tree, joints, true))
    }

    fn assemble(tree: Tree, joints: Vec<HandJoint>, urdf: bool) -> Body {
        let mut of_tree = vec![None; tree.joints.len()];
        for (k, j) in joints.iter().enumerate() {
            of_tree[j.tree] = Some(k);
        }
        Body {
            tree,
            joints,
            of_tree,
            urdf,
        }
    }

    /// Joint names in column order.
    pub fn names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Every hand joint's angle for a validated posture: listed or named,
    /// mimic joints = multiplier · driver + offset.
    pub fn posture(&self, p: &Posture) -> Vec<f64> {
        let own: Vec<f64> = match p {
            Posture::List(v) => v.clone(),
            Posture::Named(m) => self.named(m),
        };
        self.joints
            .iter()
            .enumerate()
            .map(|(k, j)| match j.mimic {
                Some((d, mul, off)) => mul * own[d] + off,
                None => own[k],
            })
            .collect()
    }

    fn named(&self, m: &BTreeMap<String, f64>) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| m.get(&j.name).copied().unwrap_or(0.0))
            .collect()
    }

    /// World frames of every tree link at hand posture `q`.
    pub fn frames(&self, q: &[f64]) -> Vec<Matrix4<f64>> {
        self.tree
            .frames_with(|t| self.of_tree[t].map_or(0.0, |k| q[k]))
    }

    /// Write the point Jacobian of world point `p` on `link` into rows
    /// `row..row + 3` of `jac` (nq columns).
    pub fn jacobian_into(
        &self,
        frames: &[Matrix4<f64>],
        link: usize,
        p: &Vector3<f64>,
        row: usize,
        jac: &mut DMatrix<f64>,
    ) {
        self.tree.each_column(frames, link, p, |t, col| {
            if let Some(k) = self.of_tree[t] {
                jac.fixed_view_mut::<3, 1>(row, k).copy_from(&col);
            }
        });
    }

    /// The chains drawn in pictures, one per fingertip (leaf link): the
    /// origins of the links from the first moving joint out, and the radius
    /// of each segment (the link radius of the joint moving it).
    pub fn chains(&self, frames: &[Matrix4<f64>]) -> (Vec<Vec<Vector3<f64>>>, Vec<Vec<f64>>) {
        let mut chains = Vec::new();
        let mut radii = Vec::new();
        for leaf in self.tree.leaves() {
            let path = self.tree.path(leaf);
            let Some(start) = path
                .iter()
                .position(|&t| self.tree.joints[t].motion != Motion::Fixed)
            else {
                continue;
            };
            let path = &path[start..];
            chains.push(
                path.iter()
                    .map(|&t| {
                        frames[self.tree.joints[t].child]
                            .fixed_view::<3, 1>(0, 3)
                            .into()
                    })
                    .collect(),
            );
            radii.push(
                path.iter()
                    .map(|&t| self.of_tree[t].map_or(0.0, |k| self.joints[k].link_radius))
                    .collect(),
            );
        }
        (chains, radii)
    }
}
