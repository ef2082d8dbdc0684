//! The tendon form (docs/design.md §3.2 b) with springs on the two distal joints of each
//! finger and the article's synergy matrix S(r) (its Eq. 18, typo corrected:
//! −r3/r1) give the same K and the same E; the full fundamental grasp equation
//! agrees with the reduced formulas in both forms.

use handopt_core::linalg::subspace_distance;
use handopt_core::{Actuation, Design, GraspSystem, HandModel, fge};
use handopt_model::TomlHand;
use handopt_tests::*;
use nalgebra::{DMatrix, DVector};

const HAND: &str = r#"
schema = "handopt-hand/1"
name = "two-finger tendon test hand"
[parameters]
r_a1_m = 0.009
k_spring_nm_per_rad = 0.08
[defaults]
contact_normal_n_per_m = 2000.0
contact_tangential_n_per_m = 800.0

[[fingers]]
name = "a"
base_m = [[0.0, 0.0, -1.0, -0.02], [1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
joints = [
  { name = "a1", alpha_rad = 0.0, a_m = 0.045, lower_rad = -0.5, upper_rad = 1.8, stiffness_nm_per_rad = 20.0, link_radius_m = 0.008 },
  { name = "a2", alpha_rad = 0.0, a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8, stiffness_nm_per_rad = 20.0, spring_nm_per_rad = "k_spring_nm_per_rad", link_radius_m = 0.008 },
  { name = "a3", alpha_rad = 0.0, a_m = 0.02, lower_rad = -0.5, upper_rad = 1.8, stiffness_nm_per_rad = 20.0, spring_nm_per_rad = "k_spring_nm_per_rad", link_radius_m = 0.008 },
]
[[fingers]]
name = "b"
base_m = [[0.0, 0.0, 1.0, 0.02], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
joints = [
  { name = "b1", alpha_rad = 0.0, a_m = 0.045, lower_rad = -0.5, upper_rad = 1.8, stiffness_nm_per_rad = 20.0, link_radius_m = 0.008 },
  { name = "b2", alpha_rad = 0.0, a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8, stiffness_nm_per_rad = 20.0, spring_nm_per_rad = "k_spring_nm_per_rad", link_radius_m = 0.008 },
  { name = "b3", alpha_rad = 0.0, a_m = 0.02, lower_rad = -0.5, upper_rad = 1.8, stiffness_nm_per_rad = 20.0, spring_nm_per_rad = "k_spring_nm_per_rad", link_radius_m = 0.008 },
]
[[tendons]]
name = "flexor_a"
stiffness_n_per_m = 4000.0
radii_m = { a1 = "r_a1_m", a2 = 0.007, a3 = 0.005 }
[[tendons]]
name = "flexor_b"
stiffness_n_per_m = 3000.0
radii_m = { b1 = 0.006, b2 = 0.008, b3 = 0.007 }

[[grasps]]
name = "pinch"
posture_rad = { a1 = 0.3, a2 = 0.6, a3 = 0.5, b1 = 0.3, b2 = 0.6, b3 = 0.5 }
object = { kind = "auto" }
contacts = [
  { link = "a1", at = 0.5, offset_m = 0.0 }, { link = "a2", at = 0.5, offset_m = 0.0 }, { link = "a3", at = 1.0, offset_m = 0.0 },
  { link = "b1", at = 0.5, offset_m = 0.0 }, { link = "b2", at = 0.5, offset_m = 0.0 }, { link = "b3", at = 1.0, offset_m = 0.0 },
]
"#;

fn tendon_grasp(design: &Design) -> GraspSystem {
    let spec = handopt_model::spec::HandSpec::parse("test-hand", HAND).expect("valid");
    let hand = TomlHand::from_spec(spec, "test-hand").expect("valid");
    hand.grasp_system("pinch", design).unwrap()
}

/// The article's S(r) per finger: rows q1 = z_t/r1 − (r2/r1) z_p2 − (r3/r1) z_p3, q2 = z_p2, q3 = z_p3.
fn article_synergy(radii: [[f64; 3]; 2], ka: [f64; 2], ks: f64) -> Actuation {
    let mut s = DMatrix::zeros(6, 6);
    let mut kz = DMatrix::zeros(6, 6);
    for (f, r) in radii.iter().enumerate() {
        let o = 3 * f;
        s[(o, o)] = 1.0 / r[0];
        s[(o, o + 1)] = -r[1] / r[0];
        s[(o, o + 2)] = -r[2] / r[0];
        s[(o + 1, o + 1)] = 1.0;
        s[(o + 2, o + 2)] = 1.0;
        kz[(o, o)] = ka[f];
        kz[(o + 1, o + 1)] = ks;
        kz[(o + 2, o + 2)] = ks;
    }
    Actuation::Synergy {
        s,
        kz,
        active: vec![0, 3],
    }
}

#[test]
fn tendon_form_and_article_synergy_matrix_agree() {
    for (r1, ks) in [(0.009, 0.08), (0.005, 0.05), (0.007, 0.1)] {
        let design = Design::new()
            .with("r_a1_m", r1)
            .with("k_spring_nm_per_rad", ks);
        let tendon = tendon_grasp(&design);
        let mut synergy = tendon.clone().into_parts();
        synergy.actuation = article_synergy(
            [[r1, 0.007, 0.005], [0.006, 0.008, 0.007]],
            [4000.0, 3000.0],
            ks,
        );
        let synergy = GraspSystem::new(synergy).unwrap();
        let ct = tendon.analyse().unwrap();
        let cs = synergy.analyse().unwrap();
        assert!(
            rel_err(&ct.k, &cs.k) <= 1e-10,
            "K differs: {:e}",
            rel_err(&ct.k, &cs.k)
        );
        assert!(rel_err(&ct.p, &cs.p) <= 1e-9, "internal-force maps differ");
        assert_eq!(ct.e.ncols(), cs.e.ncols());
        let sv = handopt_core::linalg::singular_values(&ct.p);
        assert!(
            subspace_distance(&ct.e, &cs.e) <= 1e-9,
            "E {} {} differs by {:e}, sv {sv:?} {:?} {:e} r1={r1}",
            ct.e.ncols(),
            cs.e.ncols(),
            subspace_distance(&ct.e, &cs.e),
            handopt_core::linalg::singular_values(&cs.p),
            rel_err(&ct.p, &cs.p)
        );
        // Six contacts, two coplanar fingers: both tendons squeeze the same
        // internal-force mode, so E is one direction of the 12-dim N(G).
        assert_eq!((ct.dim_null_g, ct.e.ncols()), (12, 1));
    }
}

#[test]
fn the_transmission_changes_e() {
    let a = tendon_grasp(&Design::new()).analyse().unwrap();
    let b = tendon_grasp(&Design::new().with("r_a1_m", 0.005))
        .analyse()
        .unwrap();
    assert!(
        subspace_distance(&a.e, &b.e) > 1e-3,
        "E must depend on the pulley radii"
    );
}

fn check_fge(g: &GraspSystem) {
    let c = g.analyse().unwrap();
    let na = g.actuation.n_active();
    let dz: Vec<f64> = (0..na).map(|i| 1e-3 * (1.0 + i as f64)).collect();
    let dw = [0.4, -0.2, 1.0, 0.01, -0.02, 0.005];
    let r = fge::solve(g, &dz, &dw).expect("full system solves");
    let reduced = &c.p * DVector::from_column_slice(&dz) - &c.gkr * DVector::from_column_slice(&dw);
    let err = (&r.dlambda - &reduced).amax() / reduced.amax();
    assert!(
        err <= 1e-9,
        "{}: full vs reduced δλ differ by {err:e}",
        g.name
    );
    // Equilibrium of the object holds in the full solution.
    let eq = &g.g * &r.dlambda + DVector::from_column_slice(&dw);
    assert!(
        eq.amax() <= 1e-9 * reduced.amax().max(1.0),
        "{}: G δλ ≠ −δw",
        g.name
    );
}

#[test]
fn full_fundamental_grasp_equation_agrees_with_reduced_formulas() {
    let tendon = tendon_grasp(&Design::new());
    check_fge(&tendon);
    let mut synergy = tendon.clone().into_parts();
    synergy.actuation = article_synergy(
        [[0.009, 0.007, 0.005], [0.006, 0.008, 0.007]],
        [4000.0, 3000.0],
        0.08,
    );
    let synergy = GraspSystem::new(synergy).unwrap();
    check_fge(&synergy);
    for name in CASES {
        let case = load_case(name);
        let hand = TomlHand::from_spec(hand_spec(&case), "reference").unwrap();
        check_fge(&hand.grasp_system("case", &Design::new()).unwrap());
    }
}
