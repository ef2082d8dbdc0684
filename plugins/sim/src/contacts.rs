//! Reading the engine's contacts: the force-bearing points of each
//! link–object pair, merged per link, with their friction; the penetration.

use crate::options::MAX_UNBALANCED_N;
use crate::world::{World, n3};
use handopt_core::{Contact, ContactKind};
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
    /// The friction is at its limit (tangential ≥ 0.98 μ × normal, μ > 0):
    /// the contact slips, or is about to; its share of the grip is set by
    /// the path the closing took, not by the statics alone.
    pub at_friction_limit: bool,
    /// The force the link applies to the object (N, world; not in JSON).
    #[serde(skip)]
    pub force: Vector3<f64>,
}

impl SimContact {
    /// As a contact of the grasp model (for the wrench space and pictures).
    pub fn contact(&self) -> Contact {
        Contact {
            label: self.link.clone(),
            point: Vector3::from(self.p),
            normal: Vector3::from(self.n),
            kind: ContactKind::HardFinger,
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
}

impl ContactReading {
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
    let mut out = ContactReading {
        contacts: Vec::new(),
        per_link: BTreeMap::new(),
        max_penetration_m: 0.0,
    };
    for (name, col, _) in &w.links {
        let Some(pair) = w.world.contact_pair(*col, w.object_collider) else {
            continue;
        };
        if !pair.has_any_active_contact() {
            continue;
        }
        if let Some((mut c, points, depth)) = merge(w, pair, *col, name, dt) {
            c.at_friction_limit = mu > 0.0 && c.tangential_force >= 0.98 * mu * c.normal_force;
            out.contacts.push(c);
            out.per_link.insert(name.clone(), points);
            out.max_penetration_m = out.max_penetration_m.max(depth);
        }
    }
    out
}

/// One pair's solved points merged: the contact, its count of
/// force-bearing points and their deepest penetration.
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
    let (mut fsum, mut psum, mut fn_sum) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    let mut nsum = Vector3::zeros();
    let (mut count, mut depth) = (0, 0.0f64);
    for m in pair.solver_manifolds() {
        let n_in = if link_first {
            n3(m.data.normal)
        } else {
            -n3(m.data.normal)
        };
        let points = solved_points(m);
        for pt in &points {
            let fnorm = pt.data.impulse / dt;
            if fnorm > 0.0 {
                count += 1;
                depth = depth.max(-pt.dist);
            }
            let local = if obj_first { pt.local_p1 } else { pt.local_p2 };
            let p = n3(obj.position().transform_point(local));
            fsum += n_in * fnorm;
            psum += p * fnorm;
            fn_sum += fnorm;
            nsum += n_in * fnorm;
        }
        // The friction acts on body 1; on the object it is the opposite
        // when the link is body 1.
        let t = manifold_friction(&points) / dt;
        fsum += if link_first { -t } else { t };
    }
    if fn_sum <= 0.0 {
        return None;
    }
    let n = nsum.try_normalize(1e-15).unwrap_or(Vector3::z());
    let p = psum / fn_sum;
    let tangential = (fsum - n * fsum.dot(&n)).norm();
    let c = SimContact {
        link: name.to_string(),
        p: [p.x, p.y, p.z],
        n: [n.x, n.y, n.z],
        normal_force: fsum.dot(&n),
        tangential_force: tangential,
        at_friction_limit: false,
        force: fsum,
    };
    Some((c, count, depth))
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

/// The world friction impulse of one manifold's solved points over the
/// whole step. The engine applies friction once per manifold and reports,
/// on each of its points, the last substep's friction impulse in world
/// coordinates (the same on every point) beside each point's step total
/// and last-substep normal impulse; the step total of the friction is not
/// filled in. At rest every substep applies the same impulses, so the
/// step's friction is the last substep's scaled by the ratio of the normal
/// impulses (for the normal this ratio is the substep count).
fn manifold_friction(points: &[&TrackedContact<ContactData>]) -> Vector3<f64> {
    let (total, last) = points.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + p.data.impulse, b + p.data.warmstart_impulse)
    });
    match points.iter().find(|p| p.data.warmstart_impulse > 0.0) {
        Some(p) if last > 0.0 => n3(p.data.warmstart_tangent_world) * (total / last),
        _ => Vector3::zeros(),
    }
}
