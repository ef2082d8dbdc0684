//! Statics of a simulated grasp: the wrench spaces of its contacts, the
//! joint torque balance, the wrench the fixture carries, and the forces
//! the quasi-static compliant model predicts for the same closing.

use crate::contacts::SimContact;
use crate::drive::Drive;
use handopt_core::{Error, GraspSystem};
use handopt_model::TomlHand;
use nalgebra::{DMatrix, DVector, Vector3};

/// The contact Jacobian rows (3 per contact) of the links' contacts at
/// posture q; the palm's rows are zero.
fn contact_jacobian(hand: &TomlHand, contacts: &[SimContact], q: &[f64]) -> DMatrix<f64> {
    let frames = hand.body.frames(q);
    let mut jac = DMatrix::zeros(3 * contacts.len(), q.len());
    for (i, c) in contacts.iter().enumerate() {
        let Some(k) = hand.body.joints.iter().position(|j| j.name == c.link) else {
            continue;
        };
        let link = hand.body.tree.joints[hand.body.joints[k].tree].child;
        hand.body
            .jacobian_into(&frames, link, &Vector3::from(c.p), 3 * i, &mut jac);
    }
    jac
}

/// Below this, a contact's force is locked (see [`locked`]): its lever
/// about each joint of its chain under 5 % of the contact's distance from
/// that joint's axis.
pub const LOCKED_LEVER: f64 = 0.05;

/// The links whose contacts are locked: a contact's force whose line
/// passes (within [`LOCKED_LEVER`] of the distance) through the axis of
/// every joint that moves it, so that it exerts almost no torque on any of
/// them (|J_jᵀ f| < 0.05 |f| |J_j| for every joint j of its chain). No
/// actuation sets such a force: the hinges carry it, friction holds the
/// link where it is (a side of a phalanx wedged against the object), and
/// its size is whatever the contact's compliance and the closing's
/// history left — an indeterminate force, different in each engine (seen
/// as 8030 N in MuJoCo and 1.3 N in rapier on one closing,
/// docs/physics.md). The palm (no joint) is not counted.
pub(crate) fn locked(hand: &TomlHand, contacts: &[SimContact], q: &[f64]) -> Vec<String> {
    let jac = contact_jacobian(hand, contacts, q);
    let mut out = Vec::new();
    for (i, c) in contacts.iter().enumerate() {
        let f = c.force.norm();
        let rows = jac.fixed_rows::<3>(3 * i);
        let mut moved = false;
        let mut lever = 0.0_f64;
        for j in 0..q.len() {
            let col = rows.column(j);
            let reach = col.norm();
            if reach > 1e-12 {
                moved = true;
                lever = lever.max(col.dot(&c.force).abs() / (f * reach));
            }
        }
        if moved && f > 0.0 && lever < LOCKED_LEVER {
            out.push(c.link.clone());
        }
    }
    out
}

/// The joint torque balance at rest: J_cᵀ f_c (the torques the contact
/// forces on the links exert: −force on the object) against the actuation;
/// joints at a limit are left out. Max over joints, or over the drivers of
/// a coupled hand (N·m).
pub(crate) fn torque_residual(
    hand: &TomlHand,
    contacts: &[SimContact],
    q: &[f64],
    d: &Drive,
) -> f64 {
    let jac = contact_jacobian(hand, contacts, q);
    let f = DVector::from_iterator(
        3 * contacts.len(),
        contacts
            .iter()
            .flat_map(|c| (-c.force).iter().copied().collect::<Vec<_>>()),
    );
    let net =
        DVector::from_iterator(q.len(), (0..q.len()).map(|k| d.torque(k, q))) + jac.transpose() * f;
    match &d.coupling {
        // Per joint, the joints at a limit left out.
        None => (0..q.len())
            .filter(|&k| d.free(k, q[k]))
            .map(|k| net[k].abs())
            .fold(0.0, f64::max),
        // A coupled hand: per driver, through S (the equalities' torques
        // do no work along it), the drivers with a joint at a limit left out.
        Some(c) => (0..c.s.ncols())
            .filter(|&z| (0..q.len()).all(|k| c.s[(k, z)] == 0.0 || d.free(k, q[k])))
            .map(|z| c.s.column(z).dot(&net).abs())
            .fold(0.0, f64::max),
    }
}

/// The wrench the fixture carries in phase 1: minus the contact forces'
/// resultant and moment about the object's centre (N, N·m).
pub(crate) fn fixture_wrench(contacts: &[SimContact], center: &Vector3<f64>) -> [f64; 6] {
    let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
    for c in contacts {
        f += c.force;
        m += (Vector3::from(c.p) - center).cross(&c.force);
    }
    [-f.x, -f.y, -f.z, -m.x, -m.y, -m.z]
}

/// The normal forces the compliant grasp model predicts on a fixed object
/// for the closing's contacts at its posture: with the object held (δu =
/// 0), contact springs K_c, joint compliance C_q and the joints' springs,
/// the net joint torque τ = R f_t − K(q + θ0) at that posture balances as
/// K δq_m + Jᵀ λ = τ, λ = (K_c⁻¹ + J C_q Jᵀ)⁻¹ J δq_m (the fundamental grasp
/// equation's rows with the tendon forces held). Joints at a limit are held
/// there (a stiff spring). Negative values are pulls the model allows and
/// a contact cannot give. (normal, tangential) per contact; `None` without
/// contacts, and for a coupled hand (not yet).
pub(crate) fn model_forces(
    hand: &TomlHand,
    gs: &GraspSystem,
    contacts: &[SimContact],
    q: &[f64],
    d: &Drive,
) -> Option<Vec<(f64, f64)>> {
    let jac = contact_jacobian(hand, contacts, q);
    let model: Vec<_> = contacts.iter().map(SimContact::contact).collect();
    let forces = compliant_forces(gs, &model, &jac, q, d)?;
    Some(
        forces
            .iter()
            .zip(contacts)
            .map(|(f, c)| {
                let n = Vector3::from(c.n);
                let normal = f.dot(&n);
                (normal, (f - n * normal).norm())
            })
            .collect(),
    )
}

/// The forces (N, world, on the object) of [`model_forces`] at contacts
/// with Jacobian rows `jac` (3 per contact, m): `None` without contacts,
/// for a coupled hand, or where the model's matrices are singular.
pub(crate) fn compliant_forces(
    gs: &GraspSystem,
    contacts: &[handopt_core::Contact],
    jac: &DMatrix<f64>,
    q: &[f64],
    d: &Drive,
) -> Option<Vec<Vector3<f64>>> {
    // A coupled hand's model is its synergies', not this joint-space one.
    if contacts.is_empty() || d.coupling.is_some() {
        return None;
    }
    let nq = q.len();
    let (kn, kt) = contact_stiffness(gs)?;
    let model = GraspSystem::contact_stiffness(contacts, kn, kt);
    let kc_inv = handopt_core::linalg::spd_inverse(&model)?;
    let k_eff = handopt_core::linalg::spd_inverse(&(kc_inv + jac * &gs.cq * jac.transpose()))?;
    let mut k = jac.transpose() * &k_eff * jac;
    let mut tau = DVector::zeros(nq);
    for j in 0..nq {
        if d.free(j, q[j]) {
            k[(j, j)] += d.stiffness(j);
            tau[j] = d.torque(j, q);
        } else {
            k[(j, j)] += 1e6;
        }
    }
    let dq = k.lu().solve(&tau)?;
    let lambda = k_eff * (jac * dq);
    debug_assert_eq!(lambda.len(), 3 * contacts.len());
    Some(
        (0..contacts.len())
            .map(|i| Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]))
            .collect(),
    )
}

/// The hand file's contact stiffness (normal, tangential; N/m), read off
/// the grasp's K_c at its first contact.
fn contact_stiffness(gs: &GraspSystem) -> Option<(f64, f64)> {
    let c = gs.contacts.first()?;
    let b = gs.kc.fixed_view::<3, 3>(0, 0);
    let (t, _) = c.tangents();
    Some((
        (c.normal.transpose() * b * c.normal)[0],
        (t.transpose() * b * t)[0],
    ))
}

/// The primitive wrenches of the simulated contacts (torques divided by
/// the grasp's torque scale): each cone edge scaled by its contact's normal
/// force when `weighted`, unit normal components otherwise.
pub(crate) fn wrench_points(
    gs: &GraspSystem,
    contacts: &[SimContact],
    weighted: bool,
) -> Result<Vec<[f64; 6]>, Error> {
    let simulated: Vec<_> = contacts.iter().map(SimContact::contact).collect();
    let forces: Vec<f64> = contacts.iter().map(|c| c.normal_force).collect();
    let w = handopt_metrics::wrench::contact_wrenches(
        &gs.name,
        &simulated,
        &gs.object_center,
        (gs.torque_scale, gs.length_unit),
        &gs.params,
        weighted.then_some(&forces[..]),
    )?;
    Ok((0..w.nrows())
        .map(|i| std::array::from_fn(|k| w[(i, k)]))
        .collect())
}

/// Q_eps of the force-weighted and of the unweighted wrench space of the
/// simulated contacts (the grasp's μ, cone edges and torque scale).
pub(crate) fn wrench_quality(
    gs: &GraspSystem,
    contacts: &[SimContact],
) -> Result<(f64, f64), Error> {
    if contacts.is_empty() {
        return Ok((0.0, 0.0));
    }
    let q = |weighted| -> Result<f64, Error> {
        let pts = wrench_points(gs, contacts, weighted)?;
        Ok(handopt_metrics::gws::evaluate_points(&pts, false).q_eps)
    };
    Ok((q(true)?, q(false)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(link: &str, p: [f64; 3], force: [f64; 3]) -> SimContact {
        SimContact {
            link: link.into(),
            p,
            n: [1.0, 0.0, 0.0],
            normal_force: 0.0,
            tangential_force: 0.0,
            normal_moment_nm: 0.0,
            at_friction_limit: false,
            force: Vector3::from(force),
        }
    }

    /// Finger `a` of the two-finger fixture hinges about world −z: a force
    /// along z on its link has no lever about its joint (locked), one
    /// across the link has (not locked); a 4 % lever is locked, 6 % not;
    /// the palm has no joint and is never counted.
    #[test]
    fn a_force_through_its_joints_axes_is_locked() {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/two_finger_box.toml"
        );
        let hand = TomlHand::load(std::path::Path::new(file)).unwrap();
        let q = hand.grasp_posture("pinch").unwrap();
        let p = [-0.012, 0.05, 0.0];
        let cases = [
            (contact("ja", p, [0.0, 0.0, 5.0]), true),
            (contact("ja", p, [1.0, 0.0, 0.0]), false),
            (contact("ja", p, [0.04, 0.0, 1.0]), true),
            (contact("ja", p, [0.06, 0.0, 1.0]), false),
            (contact("palm", p, [0.0, 0.0, 5.0]), false),
        ];
        for (c, want) in cases {
            let got = locked(&hand, std::slice::from_ref(&c), &q);
            assert_eq!(!got.is_empty(), want, "{} {:?}", c.link, c.force);
        }
    }
}
