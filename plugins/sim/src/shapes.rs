//! What the engine collides — the links' capsules, the palm's slab — at
//! any posture, and the forces the compliant model predicts at a grasp's
//! planned contacts: the scene of a 3-D view (`handopt view`), built from
//! the same definitions the engines are.

use crate::options::SimOptions;
use crate::world::{n3, palm_slab, segments};
use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use nalgebra::Vector3;

/// A link's collision capsule.
#[derive(Clone, Debug, PartialEq)]
pub struct Capsule {
    /// The joint moving the link.
    pub link: String,
    /// The segment's ends (m, world).
    pub a: Vector3<f64>,
    /// See `a`.
    pub b: Vector3<f64>,
    /// Its radius (m).
    pub radius_m: f64,
}

/// The link capsules of the hand at posture `q` (the hand's joint order).
pub fn capsules(hand: &TomlHand, q: &[f64]) -> Vec<Capsule> {
    segments(hand, q)
        .into_iter()
        .map(|(link, a, b, radius_m)| Capsule {
            link,
            a,
            b,
            radius_m,
        })
        .collect()
}

/// The palm's collision slab (the outline and its copy 4 mm behind, on the
/// side away from `object`), none without an outline.
pub fn palm(hand: &TomlHand, object: &Vector3<f64>) -> Option<Vec<Vector3<f64>>> {
    palm_slab(&hand.spec.palm_outline_m, Some(object)).map(|s| s.into_iter().map(n3).collect())
}

/// The forces (N, world, on the object) the quasi-static compliant model
/// predicts at a grasp's planned contacts for the closing's actuation (the
/// tendons at `opts`' effort, the design's springs and pre-loads) with the
/// object held at the grasp posture: what the closing phase reports as
/// `model_normal_forces` at its own contacts. None for a hand the closing
/// cannot drive (a coupled hand, a hand without tendons) or where the
/// model's matrices are singular.
pub fn planned_forces(
    hand: &TomlHand,
    grasp: &str,
    design: &Design,
    opts: &SimOptions,
) -> Result<Option<Vec<Vector3<f64>>>, Error> {
    let gs = hand.grasp_system(grasp, design)?;
    let Ok(drive) = crate::drive::of(hand, &gs, design, opts) else {
        return Ok(None);
    };
    let scene = hand.scene(grasp)?;
    let jac = &gs.j * gs.length_unit.metres();
    Ok(crate::statics::compliant_forces(
        &gs,
        &scene.contacts,
        &jac,
        &drive.posture,
        &drive,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contacts::SimContact;

    /// The planned contacts' forces through the grasp's own Jacobian are
    /// the closing's model forces through the engine-side Jacobian (the
    /// link's joint from the DH contact's label `joint@position`).
    #[test]
    fn planned_forces_are_the_closings_model_at_the_planned_contacts() {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../hands/anthropomorphic16.toml"
        );
        let hand = TomlHand::load(std::path::Path::new(file)).unwrap();
        let opts = SimOptions::default();
        for grasp in hand.grasps() {
            let design = Design::new();
            let got = planned_forces(&hand, &grasp, &design, &opts)
                .unwrap()
                .unwrap();
            let gs = hand.grasp_system(&grasp, &design).unwrap();
            let drive = crate::drive::of(&hand, &gs, &design, &opts).unwrap();
            let scene = hand.scene(&grasp).unwrap();
            let fingers: Vec<(usize, SimContact)> = scene
                .contacts
                .iter()
                .enumerate()
                .filter(|(_, c)| !c.label.starts_with("palm"))
                .map(|(i, c)| {
                    let link = c.label.split('@').next().unwrap().to_string();
                    let sc = SimContact {
                        link,
                        p: c.point.into(),
                        n: c.normal.into(),
                        normal_force: 0.0,
                        tangential_force: 0.0,
                        normal_moment_nm: 0.0,
                        at_friction_limit: false,
                        force: Vector3::zeros(),
                    };
                    (i, sc)
                })
                .collect();
            let sims: Vec<SimContact> = fingers.iter().map(|(_, c)| c.clone()).collect();
            // Without the palm's (zero) rows the model is the same.
            if fingers.len() != scene.contacts.len() {
                continue;
            }
            let want =
                crate::statics::model_forces(&hand, &gs, &sims, &drive.posture, &drive).unwrap();
            for ((i, c), (n, t)) in fingers.iter().zip(&want) {
                let f = got[*i];
                let fn_ = f.dot(&Vector3::from(c.n));
                let ft = (f - Vector3::from(c.n) * fn_).norm();
                assert!(
                    (fn_ - n).abs() < 1e-9 && (ft - t).abs() < 1e-9,
                    "{grasp} {i}: {fn_} {ft} vs {n} {t}"
                );
            }
        }
    }
}
