//! G, J, K, G_K^R and E rebuilt from the hand data of every SynGrasp reference
//! case, compared with the matrices SynGrasp stored (mm units: lengths ×1000).

use handopt_core::linalg::subspace_distance;
use handopt_core::{Design, GraspSystem, HandModel};
use handopt_model::{LinearGrasp, TomlHand};
use handopt_tests::*;
use nalgebra::DMatrix;

const TOL: f64 = 1e-9;

/// SynGrasp's G and J in mm from ours in m: torque rows of G and all of J scale by 1000.
fn to_mm(g: &GraspSystem) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut gm = g.g.clone();
    for r in 3..6 {
        gm.row_mut(r).scale_mut(1e3);
    }
    (gm, &g.j * 1e3)
}

fn build(case: &serde_json::Value) -> GraspSystem {
    let hand = TomlHand::from_spec(hand_spec(case), "reference").expect("reference hand is valid");
    hand.grasp_system("case", &Design::new())
        .expect("grasp system")
}

#[test]
fn g_and_j_match_syngrasp_on_every_case() {
    for name in CASES {
        let case = load_case(name);
        let g = build(&case);
        let (gm, jm) = to_mm(&g);
        let eg = rel_err(&gm, &mat(&case["matrices"]["G"]));
        let ej = rel_err(&jm, &mat(&case["matrices"]["J"]));
        assert!(eg <= TOL, "{name}: G differs by {eg:e}");
        assert!(ej <= TOL, "{name}: J differs by {ej:e}");
        // Contact points and normals of the auto object.
        let pts = mat(&case["contacts"]["points"]);
        let nrm = mat(&case["contacts"]["normals"]);
        for (i, c) in g.contacts.iter().enumerate() {
            for k in 0..3 {
                assert!(
                    (c.point[k] * 1e3 - pts[(i, k)]).abs() <= 1e-9 * pts.amax(),
                    "{name}: point {i}"
                );
                assert!(
                    (c.normal[k] - nrm[(i, k)]).abs() <= 1e-9,
                    "{name}: normal {i}"
                );
            }
        }
    }
}

#[test]
fn k_gkr_and_e_match_syngrasp_on_every_case() {
    for name in CASES {
        let case = load_case(name);
        let g = build(&case);
        let d = &case["derived"];
        // SynGrasp's K_equiv leaves the synergy compliance out; in N/mm.
        let k_rigid = g.stiffness_rigid_synergies().expect("K") * 1e-3;
        let ek = rel_err(&k_rigid, &mat(&d["K_equiv"]));
        assert!(ek <= TOL, "{name}: K differs by {ek:e}");
        // G_K^R from that K: torque columns (N·mm vs N·m) scale by 1e-3.
        let comp = handopt_core::analyse_with(
            &g.g,
            &g.j,
            &(k_rigid.clone() * 1e3),
            &g.actuation.active_map().unwrap(),
        )
        .unwrap();
        let mut gkr = comp.gkr.clone();
        for c in 3..6 {
            gkr.column_mut(c).scale_mut(1e-3);
        }
        let eg = rel_err(&gkr, &mat(&d["GKR"]));
        assert!(eg <= TOL, "{name}: G_K^R differs by {eg:e}");
        // E with the full compliance (synergies included) spans SynGrasp's subspace.
        let full = g.analyse().expect("analysis");
        let e_ref = mat(&d["E"]);
        let dim_ref = d["checks"]["dim_E"].as_u64().unwrap() as usize;
        assert_eq!(full.e.ncols(), dim_ref, "{name}: dim E");
        assert_eq!(e_ref.ncols(), dim_ref);
        let dist = subspace_distance(&full.e, &e_ref);
        assert!(dist <= 1e-9, "{name}: E subspace differs by {dist:e}");
        // E ⊂ N(G).
        assert!(
            (&g.g * &full.e).amax() <= 1e-9 * g.g.amax(),
            "{name}: G E ≠ 0"
        );
    }
}

#[test]
fn linear_grasp_import_reproduces_the_analysis() {
    let dir = temp_dir("linear-import");
    for name in CASES {
        let case = load_case(name);
        let path = dir.join(format!("{name}.json"));
        std::fs::write(
            &path,
            serde_json::to_string(&linear_grasp_json(&case)).unwrap(),
        )
        .unwrap();
        let lg = LinearGrasp::load(&path).expect("linear grasp loads");
        let g = lg.grasp_system(name, &Design::new()).unwrap();
        let k = g.stiffness_rigid_synergies().unwrap();
        assert!(
            rel_err(&k, &mat(&case["derived"]["K_equiv"])) <= TOL,
            "{name}: K"
        );
        let e = g.analyse().unwrap().e;
        assert!(
            subspace_distance(&e, &mat(&case["derived"]["E"])) <= 1e-9,
            "{name}: E"
        );
    }
}

#[test]
fn bundled_paradigmatic_hand_matches_the_reference_grasps() {
    let hand =
        TomlHand::load(&repo().join("hands/paradigmatic20.toml")).expect("bundled hand is valid");
    for (grasp, name, same_synergies) in [
        ("tips3", "paradigmatic_3tips_syn3", true),
        ("tips4_load", "paradigmatic_4tips_syn4_load", false),
        ("tips5", "paradigmatic_5tips_syn3", true),
    ] {
        let case = load_case(name);
        let g = hand.grasp_system(grasp, &Design::new()).unwrap();
        let (gm, jm) = to_mm(&g);
        assert!(
            rel_err(&gm, &mat(&case["matrices"]["G"])) <= TOL,
            "{grasp}: G"
        );
        assert!(
            rel_err(&jm, &mat(&case["matrices"]["J"])) <= TOL,
            "{grasp}: J"
        );
        let k = g.stiffness_rigid_synergies().unwrap() * 1e-3;
        assert!(
            rel_err(&k, &mat(&case["derived"]["K_equiv"])) <= TOL,
            "{grasp}: K"
        );
        if same_synergies {
            let e = g.analyse().unwrap().e;
            assert!(
                subspace_distance(&e, &mat(&case["derived"]["E"])) <= 1e-9,
                "{grasp}: E"
            );
        }
    }
    // The load of tips4_load: 3 N along −z.
    assert_eq!(
        hand.grasp_system("tips4_load", &Design::new())
            .unwrap()
            .params
            .w,
        [0.0, 0.0, -3.0, 0.0, 0.0, 0.0]
    );
}

#[test]
fn many_contacts_few_synergies_make_e_a_proper_subspace_of_null_g() {
    // The README of the reference data: with 6 contacts and 3 tendons,
    // dim N(G) = 12 > dim E = 3, so E depends on the transmission.
    let case = load_case("underactuated1_6c_S3_springs");
    let c = build(&case).analyse().unwrap();
    assert_eq!((c.dim_null_g, c.e.ncols()), (12, 3));
}
