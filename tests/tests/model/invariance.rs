//! Properties under random rigid motions and contact orders (proptest): PCR,
//! PGR and Q_eps of a grasp do not depend on where the grasp sits in the
//! world or on the order its contacts are listed in.
//!
//! One exception, measured here: Q_eps of the *linearised* cones turns the
//! cone's m edges about each normal with the tangent basis of the reference
//! convention (built from the world x axis), so a general rotation changes
//! it — by less than the pyramid's own approximation error 1 − cos(π/m)
//! (7.6 % at m = 8; 0.2 % seen). Rotations that keep the edges with the grasp
//! keep Q_eps to round-off (`q_eps_is_invariant_under_rigid_motion` in
//! `wrench_space.rs`).

use handopt_core::{GraspSystem, QualityMetric};
use handopt_metrics::gws::QEps;
use handopt_metrics::robustness::{Pcr, Pgr};
use handopt_model::LinearGrasp;
use handopt_tests::*;
use nalgebra::{Matrix3, UnitQuaternion, Vector3, Vector4};
use proptest::prelude::*;
use std::sync::OnceLock;

/// Two reference grasps: four fingertips under a load, and six contacts on
/// an underactuated tendon hand with springs.
fn grasps() -> &'static [GraspSystem] {
    static G: OnceLock<Vec<GraspSystem>> = OnceLock::new();
    G.get_or_init(|| {
        [
            "paradigmatic_4tips_syn4_load",
            "underactuated1_6c_S3_springs",
        ]
        .iter()
        .map(|name| {
            let dir = temp_dir(&format!("inv-{name}"));
            let path = dir.join("g.json");
            std::fs::write(&path, linear_grasp_json(&load_case(name)).to_string()).unwrap();
            LinearGrasp::load(&path).unwrap().grasp().clone()
        })
        .collect()
    })
}

fn values(g: &GraspSystem) -> [f64; 3] {
    let p = &g.params;
    [
        Pcr::default().evaluate(g, p).unwrap().value,
        Pgr.evaluate(g, p).unwrap().value,
        QEps.evaluate(g, p).unwrap().value,
    ]
}

fn close(x: f64, y: f64, rel: f64) -> bool {
    (x - y).abs() <= rel * y.abs().max(1e-9)
}

fn same(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| close(*x, *y, 1e-7))
}

fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    // A uniformly random rotation from a normalised 4-vector.
    prop::array::uniform4(-1.0f64..1.0)
        .prop_filter("not near zero", |q| {
            q.iter().map(|x| x * x).sum::<f64>() > 1e-2
        })
        .prop_map(|q| {
            UnitQuaternion::from_quaternion(Vector4::new(q[0], q[1], q[2], q[3]).into())
                .to_rotation_matrix()
                .into_inner()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn pcr_pgr_and_q_eps_are_invariant_under_rigid_motion(
        k in 0usize..2,
        r in rotation(),
        t in prop::array::uniform3(-500.0f64..500.0),
    ) {
        let g = &grasps()[k];
        let m = moved(g, &r, &Vector3::new(t[0], t[1], t[2]));
        let (a, b) = (values(g), values(&m));
        prop_assert!(close(b[0], a[0], 1e-7) && close(b[1], a[1], 1e-7), "PCR, PGR moved {b:?} vs {a:?}");
        let pyramid = 1.0 - (std::f64::consts::PI / 8.0).cos();
        prop_assert!(close(b[2], a[2], pyramid), "Q_eps moved {} vs {}", b[2], a[2]);
    }

    #[test]
    fn pcr_pgr_and_q_eps_do_not_depend_on_the_contact_order(
        k in 0usize..2,
        perm in Just(()).prop_flat_map(|_| Just((0..6usize).collect::<Vec<_>>()).prop_shuffle()),
    ) {
        let g = &grasps()[k];
        let perm: Vec<usize> = perm.into_iter().filter(|&i| i < g.n_contacts()).collect();
        let m = permuted(g, &perm);
        let (a, b) = (values(g), values(&m));
        prop_assert!(same(b, a), "permuted {perm:?}: {b:?} vs {a:?}");
    }
}
