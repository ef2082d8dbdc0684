//! The contact model in the engine and reading its contacts: the
//! force-bearing points of each link–object pair, merged per link, with
//! their friction and the moment about their normal; the penetration.
//!
//! rapier solves a manifold of two or more points (a capsule lying on a
//! box face) with a friction constraint at its centre and a twist
//! constraint that carries a moment about the normal: on the two-finger
//! box (μ 0.5) 0.033 N·m, ≈ 17 mm of lever per contact. The metrics model
//! every contact as a hard finger (a point with Coulomb friction, no moment
//! about its normal), and so does the engine here: [`HardFinger`] hands the
//! solver one point per manifold, at the centre of its deepest points
//! (docs/physics.md, "The contact model").

use crate::options::MAX_UNBALANCED_N;
use crate::world::{World, n3};
use handopt_core::Contact;
use nalgebra::Vector3;
use rapier3d_f64::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One link–object contact at rest, merged over the engine's points (in
/// JSON, also another engine's: `handopt crosscheck` reads MuJoCo's in this
/// shape).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimContact {
    /// The joint moving the link ("palm" for the palm).
    pub link: String,
    /// Force-weighted mean contact point on the object's surface (m, world).
    pub p: [f64; 3],
    /// Inward normal (into the object).
    pub n: [f64; 3],
    /// Normal force (N).
    pub normal_force: f64,
    /// Friction force magnitude (N).
    pub tangential_force: f64,
    /// The moment the link's contact applies to the object about the
    /// contact normal at `p` (N·m): 0 for a hard finger, up to the solver's
    /// round-off.
    #[serde(default)]
    pub normal_moment_nm: f64,
    /// The friction is at its limit (tangential ≥ 0.98 μ × normal, μ > 0):
    /// the contact slips, or is about to; its share of the grip is set by
    /// the path the closing took, not by the statics alone.
    pub at_friction_limit: bool,
    /// The force the link applies to the object (N, world).
    #[serde(rename = "force_n", default, with = "vec3")]
    pub force: Vector3<f64>,
}

/// A vector as a JSON array of three numbers.
mod vec3 {
    use nalgebra::Vector3;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Vector3<f64>, s: S) -> Result<S::Ok, S::Error> {
        [v.x, v.y, v.z].serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector3<f64>, D::Error> {
        <[f64; 3]>::deserialize(d).map(Vector3::from)
    }
}

impl SimContact {
    /// As a contact of the grasp model (for the wrench space and pictures).
    pub fn contact(&self) -> Contact {
        Contact {
            label: self.link.clone(),
            point: Vector3::from(self.p),
            normal: Vector3::from(self.n),
        }
    }
}

/// What the contacts of a world are at one step.
pub(crate) struct ContactReading {
    pub contacts: Vec<SimContact>,
    /// Force-bearing engine points per link.
    pub per_link: BTreeMap<String, usize>,
    /// The deepest force-bearing point inside the object (m, ≥ 0).
    pub max_penetration_m: f64,
    /// The widest gap a contact carries force across (m, ≥ 0): the
    /// engine's speculative contacts push before the surfaces touch; a
    /// contact whose nearest force-bearing point is this far out does not
    /// touch the object.
    pub max_gap_m: f64,
}

impl ContactReading {
    pub fn empty() -> Self {
        ContactReading {
            contacts: Vec::new(),
            per_link: BTreeMap::new(),
            max_penetration_m: 0.0,
            max_gap_m: 0.0,
        }
    }

    /// Add one link's merged contact of `points` force-bearing engine
    /// points, the nearest `nearest` from the object (m; negative inside),
    /// marked at its friction limit (tangential ≥ 0.98 μ × normal, μ > 0).
    pub fn push(&mut self, mut c: SimContact, points: usize, nearest: f64, mu: f64) {
        c.at_friction_limit = mu > 0.0 && c.tangential_force >= 0.98 * mu * c.normal_force;
        self.per_link.insert(c.link.clone(), points);
        self.contacts.push(c);
        self.max_penetration_m = self.max_penetration_m.max(-nearest);
        self.max_gap_m = self.max_gap_m.max(nearest);
    }

    /// Whether a net force `net` (N) on the object is out of balance: past
    /// `fraction` of the contact forces' summed magnitudes and past 1 mN
    /// ([`MAX_UNBALANCED_N`]).
    pub fn unbalanced(&self, net: f64, fraction: f64) -> bool {
        let total: f64 = self.contacts.iter().map(|c| c.force.norm()).sum();
        net > MAX_UNBALANCED_N.max(fraction * total)
    }
}

/// The link–object contacts, merged per link.
pub(crate) fn read(w: &World, dt: f64, mu: f64) -> ContactReading {
    let mut out = ContactReading::empty();
    for (name, col, _) in &w.links {
        let Some(pair) = w.world.contact_pair(*col, w.object_collider) else {
            continue;
        };
        if !pair.has_any_active_contact() {
            continue;
        }
        if let Some((c, points, nearest)) = merge(w, pair, *col, name, dt) {
            out.push(c, points, nearest, mu);
        }
    }
    out
}

/// Solver contacts within this distance (m) of a manifold's deepest are
/// one patch: the hard finger sits at their centre, each weighted by
/// 1 − (its distance − the deepest's) / PATCH_M (so the point moves
/// smoothly as a capsule tilts on a face).
const PATCH_M: f64 = 2e-4;

/// The weights of a manifold's points of separations `dist` in its patch.
fn patch_weights(dist: &[f64]) -> Vec<f64> {
    let deepest = dist.iter().copied().fold(f64::INFINITY, f64::min);
    dist.iter()
        .map(|d| (1.0 - (d - deepest) / PATCH_M).max(0.0))
        .collect()
}

/// The hard-finger contact model: every link–object manifold is solved as
/// one point at the centre of its patch (with one point, the engine's twist
/// constraint has no lever and carries nothing). The manifold's user data
/// keeps which of its points the patch merged (bit k: point k), so that
/// the reading puts the force where the solver did.
pub(crate) struct HardFinger;

impl PhysicsHooks for HardFinger {
    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        let Some(m) = ctx.rigid_mut() else {
            return;
        };
        let sc = &mut *m.solver_contacts;
        if sc.is_empty() {
            *m.user_data = 0;
            return;
        }
        let dist: Vec<f64> = sc.iter().map(|c| c.dist).collect();
        let w = patch_weights(&dist);
        let total: f64 = w.iter().sum();
        let deepest = (0..sc.len())
            .max_by(|&a, &b| w[a].total_cmp(&w[b]))
            .unwrap_or(0);
        let mut one = sc[deepest];
        let mean = |f: fn(&SolverContact) -> Vector| {
            sc.iter()
                .zip(&w)
                .fold(Vector::ZERO, |a, (c, wi)| a + f(c) * *wi)
                / total
        };
        one.anchor1 = mean(|c| c.anchor1);
        one.anchor2 = mean(|c| c.anchor2);
        one.dist = sc.iter().zip(&w).map(|(c, wi)| c.dist * wi).sum::<f64>() / total;
        *m.user_data = sc
            .iter()
            .zip(&w)
            .filter(|(_, wi)| **wi > 0.0)
            .fold(0, |bits, (c, _)| {
                let k = (c.contact_id[0] & !NEW_CONTACT_BIT) as u32;
                bits | 1u32.checked_shl(k).unwrap_or(0)
            });
        sc.clear();
        sc.push(one);
    }
}

/// Where the solver put a manifold's force (world, on the object's
/// surface): the centre of the patch [`HardFinger`] merged, or, for a
/// manifold the hook did not see, the mean of its solved points.
fn patch_point(m: &ContactManifold, obj: &Collider, obj_first: bool) -> Option<Vector3<f64>> {
    let on_object = |pt: &TrackedContact<ContactData>| {
        let local = if obj_first { pt.local_p1 } else { pt.local_p2 };
        n3(obj.position().transform_point(local))
    };
    let merged: Vec<&TrackedContact<ContactData>> = m
        .points
        .iter()
        .enumerate()
        .filter(|(k, _)| m.data.user_data & 1u32.checked_shl(*k as u32).unwrap_or(0) != 0)
        .map(|(_, p)| p)
        .collect();
    let points = if merged.is_empty() {
        solved_points(m)
    } else {
        merged
    };
    if points.is_empty() {
        return None;
    }
    let dist: Vec<f64> = points.iter().map(|p| p.dist).collect();
    let w = if m.data.user_data == 0 {
        vec![1.0; points.len()]
    } else {
        patch_weights(&dist)
    };
    let total: f64 = w.iter().sum();
    Some(
        points
            .iter()
            .zip(&w)
            .fold(Vector3::zeros(), |a, (p, wi)| a + on_object(p) * *wi)
            / total,
    )
}

/// One pair's solved points merged: the contact, its count of
/// force-bearing points and the separation of the nearest (m; negative
/// inside the object).
fn merge(
    w: &World,
    pair: &ContactPair,
    link: ColliderHandle,
    name: &str,
    dt: f64,
) -> Option<(SimContact, usize, f64)> {
    // Sign: the normal points from collider1 to collider2.
    let link_first = pair.collider1 == link;
    // The point on the object's surface: the object's side of the pair.
    let (obj, obj_first) = if link_first {
        (&w.world.colliders[pair.collider2], false)
    } else {
        (&w.world.colliders[pair.collider1], true)
    };
    // Per manifold: where its force acts, the force on the object, the
    // engine's twist about the normal on the object, its normal force.
    let mut parts: Vec<(Vector3<f64>, Vector3<f64>, f64, f64)> = Vec::new();
    let (mut fn_sum, mut nsum) = (0.0, Vector3::zeros());
    let (mut count, mut nearest) = (0, f64::INFINITY);
    for m in pair.solver_manifolds() {
        let n_in = if link_first {
            n3(m.data.normal)
        } else {
            -n3(m.data.normal)
        };
        let points = solved_points(m);
        let mut normal = 0.0;
        for pt in &points {
            let fnorm = pt.data.impulse / dt;
            if fnorm > 0.0 {
                count += 1;
                nearest = nearest.min(pt.dist);
            }
            normal += fnorm;
        }
        let Some(at) = patch_point(m, obj, obj_first) else {
            continue;
        };
        // The friction and the twist act on body 1; on the object they are
        // the opposite when the link is body 1. The twist is about the
        // normal from collider 1 to 2: on the object, −τ about n_in.
        let (t, twist) = manifold_friction(&points);
        let friction = if link_first { -t } else { t };
        parts.push((at, n_in * normal + friction / dt, -twist / dt, normal));
        fn_sum += normal;
        nsum += n_in * normal;
    }
    if fn_sum <= 0.0 {
        return None;
    }
    let n = nsum.try_normalize(1e-15).unwrap_or(Vector3::z());
    let p = parts
        .iter()
        .fold(Vector3::zeros(), |a, (at, _, _, w)| a + at * *w)
        / fn_sum;
    let fsum: Vector3<f64> = parts.iter().map(|(_, f, _, _)| f).sum();
    let moment: f64 = parts
        .iter()
        .map(|(at, f, twist, _)| (at - p).cross(f).dot(&n) + twist)
        .sum();
    let tangential = (fsum - n * fsum.dot(&n)).norm();
    let c = SimContact {
        link: name.to_string(),
        p: [p.x, p.y, p.z],
        n: [n.x, n.y, n.z],
        normal_force: fsum.dot(&n),
        tangential_force: tangential,
        normal_moment_nm: moment,
        at_friction_limit: false,
        force: fsum,
    };
    Some((c, count, nearest))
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

/// The world friction impulse and the twist impulse (about the normal
/// from collider 1 to 2) of one manifold's solved points over the whole
/// step. The engine applies friction once per manifold and reports,
/// on each of its points, the last substep's friction impulse in world
/// coordinates (the same on every point) beside each point's step total
/// and last-substep normal impulse; the step total of the friction is not
/// filled in. At rest every substep applies the same impulses, so the
/// step's friction is the last substep's scaled by the ratio of the normal
/// impulses (for the normal this ratio is the substep count).
fn manifold_friction(points: &[&TrackedContact<ContactData>]) -> (Vector3<f64>, f64) {
    let (total, last) = points.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + p.data.impulse, b + p.data.warmstart_impulse)
    });
    match points.iter().find(|p| p.data.warmstart_impulse > 0.0) {
        Some(p) if last > 0.0 => (
            n3(p.data.warmstart_tangent_world) * (total / last),
            p.data.warmstart_twist_impulse * (total / last),
        ),
        _ => (Vector3::zeros(), 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(forces: &[[f64; 3]]) -> ContactReading {
        let contacts = forces
            .iter()
            .map(|f| SimContact {
                link: "l".into(),
                p: [0.0; 3],
                n: [1.0, 0.0, 0.0],
                normal_force: f[0],
                tangential_force: 0.0,
                normal_moment_nm: 0.0,
                at_friction_limit: false,
                force: Vector3::from(*f),
            })
            .collect();
        ContactReading {
            contacts,
            per_link: BTreeMap::new(),
            max_penetration_m: 0.0,
            max_gap_m: 0.0,
        }
    }

    /// A net force past the fraction of the contact forces' summed
    /// magnitudes, and past 1 mN, is out of balance; below either, not.
    #[test]
    fn a_net_force_past_its_share_of_the_contact_forces_is_unbalanced() {
        let r = reading(&[[1.8, 0.0, 0.0], [-1.8, 0.0, 0.0]]);
        assert!(!r.unbalanced(0.17, 0.05));
        assert!(r.unbalanced(0.19, 0.05));
        let tiny = reading(&[[0.001, 0.0, 0.0]]);
        assert!(!tiny.unbalanced(0.0009, 0.05));
        assert!(tiny.unbalanced(0.0011, 0.05));
    }

    /// The patch's weights: 1 at the deepest point, falling linearly to 0
    /// at PATCH_M above it.
    #[test]
    fn the_patch_weighs_the_points_by_their_depth() {
        let w = patch_weights(&[-1e-4, -1e-4 + PATCH_M / 2.0, -1e-4 + 2.0 * PATCH_M]);
        assert_eq!(w[0], 1.0);
        assert!((w[1] - 0.5).abs() < 1e-12);
        assert_eq!(w[2], 0.0);
    }
}
