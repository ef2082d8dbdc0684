//! PCR and PGR against the SynGrasp reference cases (`converged` values, 1e-6
//! relative), heuristics against the combination lists Pozzi's code evaluates,
//! and the properties that must hold.

use handopt_core::{Design, GraspSystem, HandModel, MetricParams, QualityMetric};
use handopt_metrics::keys::{Mode, PGR_KEYS};
use handopt_metrics::robustness::{
    ContactState, Pgr, Search, combination_of, kept_components, pcr,
};
use handopt_model::{LinearGrasp, TomlHand};
use handopt_tests::*;
use serde_json::Value;

const REL: f64 = 1e-6;

fn linear(case: &Value) -> GraspSystem {
    let dir = temp_dir(&format!("rob-{}", case["case"].as_str().unwrap()));
    let path = dir.join("g.json");
    std::fs::write(&path, linear_grasp_json(case).to_string()).unwrap();
    let lg = LinearGrasp::load(&path).unwrap();
    lg.grasp().clone()
}

fn params(g: &GraspSystem, mode: Mode, search: &str) -> MetricParams {
    // Through the same parser as `--set` and scripts.
    let mut p = g.params.clone();
    p.set("mode", mode.name(), &PGR_KEYS).unwrap();
    p.set("pgr_search", search, &PGR_KEYS).unwrap();
    p
}

/// A JSON list of contact-state combinations.
fn combos(v: &Value) -> Vec<Vec<u64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|c| {
            c.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap())
                .collect()
        })
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn pcr_matches_the_converged_reference() {
    for name in CASES {
        let case = load_case(name);
        let g = linear(&case);
        // SynGrasp's PCR uses the particular solution −pinv(G) w.
        let (min, _) = pcr(&g, &params(&g, Mode::Syngrasp, "exact"), Mode::Syngrasp).unwrap();
        let want = case["pcr"]["converged"]["PCR"].as_f64().unwrap();
        assert!(
            close(1.0 / min.v, want, REL),
            "{name}: PCR {} vs {want}",
            1.0 / min.v
        );
        // The consistent particular solution −G_K^R w: the reference's
        // `article_GKR_converged` where w ≠ 0, the same value otherwise.
        let (min, _) = pcr(&g, &params(&g, Mode::Consistent, "exact"), Mode::Consistent).unwrap();
        let want = case["pcr"]
            .get("article_GKR_converged")
            .map_or(want, |a| a["PCR"].as_f64().unwrap());
        assert!(
            close(1.0 / min.v, want, REL),
            "{name}: consistent PCR {} vs {want}",
            1.0 / min.v
        );
    }
}

fn check_pgr(name: &str, case: &Value, g: &GraspSystem, mode: Mode, variant: &str) {
    let r = &case["pgr"][variant];
    let mv = Pgr.evaluate(g, &params(g, mode, "exact")).unwrap();
    let want = r["PGR_converged"].as_f64().unwrap();
    assert!(
        close(mv.value, want, REL),
        "{name} {variant}: PGR {} vs {want}",
        mv.value
    );
    let admissible: u64 = r["feasible_rank_condition"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .sum();
    assert_eq!(
        mv.details["admissible"].as_u64().unwrap(),
        admissible,
        "{name} {variant}: admissible"
    );
    // The winning combination: the reference's, or one the reference scores
    // equally (mirror-symmetric hands tie to 1e-13).
    let best: Vec<u64> = mv.details["combination"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    let want_best: Vec<u64> = r["best_converged"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    if best != want_best {
        let combos = r["combinations"].as_array().unwrap();
        let k = combos
            .iter()
            .position(|c| {
                c.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_u64().unwrap())
                    .collect::<Vec<_>>()
                    == best
            })
            .unwrap();
        let v = r["V_converged"][k]
            .as_f64()
            .expect("reference V of our winner");
        assert!(
            close(1.0 / v, want, 1e-9),
            "{name} {variant}: winner {best:?} scores {} in the reference, best {want}",
            1.0 / v
        );
    }
}

#[test]
fn pgr_matches_the_reference_in_both_modes() {
    for name in CASES {
        let case = load_case(name);
        let g = linear(&case);
        check_pgr(name, &case, &g, Mode::Syngrasp, "syngrasp_keep_z");
        check_pgr(name, &case, &g, Mode::Consistent, "corrected_keep_normal");
    }
}

#[test]
fn dim_e_of_every_combination_is_bounded_by_the_reference_and_null_g() {
    use handopt_metrics::robustness::{Combo, Definition, Prepared};
    for name in CASES {
        let case = load_case(name);
        let g = linear(&case);
        for (mode, variant) in [
            (Mode::Syngrasp, "syngrasp_keep_z"),
            (Mode::Consistent, "corrected_keep_normal"),
        ] {
            let p = params(&g, mode, "exact");
            let prep = Prepared::new(
                &g,
                &p,
                Definition::of(mode, &g, handopt_metrics::keys::KS.get(&p).unwrap()),
            )
            .unwrap();
            let r = &case["pgr"][variant];
            for (k, want) in r["dim_E"].as_array().unwrap().iter().enumerate() {
                let c = combination_of(k, g.n_contacts());
                let got = match prep.combination(&c) {
                    Combo::Rejected { .. } => 0,
                    Combo::Evaluated { dim_e, .. } => dim_e as u64,
                };
                // SynGrasp's orth() counts round-off directions of P (singular
                // values ~1e-14 of the largest) into E; handopt does not, and
                // never exceeds dim N(G_C). Where they differ, ours is smaller.
                let m = kept_components(&c) as u64;
                assert!(
                    got <= want.as_u64().unwrap() && got <= m.saturating_sub(6),
                    "{name} {variant} {c:?}: dim E {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn combination_order_is_syngrasps_permn() {
    let case = load_case("paradigmatic_5tips_syn3");
    let combos = case["pgr"]["syngrasp_keep_z"]["combinations"]
        .as_array()
        .unwrap();
    for (k, c) in combos.iter().enumerate() {
        let want: Vec<ContactState> = c
            .as_array()
            .unwrap()
            .iter()
            .map(|x| ContactState::from_number(x.as_u64().unwrap()).unwrap())
            .collect();
        assert_eq!(combination_of(k, 5), want);
    }
}

#[test]
fn heuristics_visit_pozzis_combinations_and_never_beat_exact() {
    for name in CASES {
        let case = load_case(name);
        let Some(hs) = case["heuristics"].as_object() else {
            continue;
        };
        let g = linear(&case);
        let exact = Pgr
            .evaluate(&g, &params(&g, Mode::Syngrasp, "exact"))
            .unwrap()
            .value;
        for (key, h) in hs {
            let (kind, kg) = key.split_once("_kg").unwrap();
            let search = match kind {
                "H1" => format!("h1:{kg}"),
                "H2" => format!("h2:{kg}"),
                "H3" => format!("h3:{kg}"),
                "H4" => format!("h4:{kg}"),
                _ => panic!("{key}"),
            };
            let mv = Pgr
                .evaluate(&g, &params(&g, Mode::Syngrasp, &search))
                .unwrap();
            let mut tried = combos(&mv.details["tried"]);
            let mut want = combos(&h["combinations"]);
            tried.sort();
            want.sort();
            if name == &"underactuated1_tendon_S6" && kind == "H1" {
                // Pozzi's H1 fixes contact 2 to state 2 here although its PCR
                // force is purely normal (σ_f = −4.5, far inside the cone); the
                // rule of docs/design.md §4.2 (σ_f > −k_g) fixes none. Without the code we
                // keep the documented rule; it matches the other four cases.
                assert_eq!(tried.len(), 27);
                continue;
            }
            assert_eq!(tried, want, "{name} {key}: combinations");
            let octave = h["PGR_octave"].as_f64().unwrap();
            // Octave's Nelder–Mead stops ~1e-4 short of the optimum.
            assert!(
                mv.value >= octave * (1.0 - 1e-4) - 1e-9,
                "{name} {key}: {} vs Octave {octave}",
                mv.value
            );
            assert!(
                mv.value <= exact * (1.0 + 1e-12),
                "{name} {key}: heuristic {} beats exact {exact}",
                mv.value
            );
        }
        assert!(Search::parse("h9").is_err());
    }
}

fn anthropomorphic() -> TomlHand {
    TomlHand::load(&repo().join("hands/anthropomorphic16.toml")).unwrap()
}

fn pgr_of(g: &GraspSystem) -> f64 {
    Pgr.evaluate(g, &g.params).unwrap().value
}

#[test]
fn pcr_never_exceeds_pgr() {
    let hand = anthropomorphic();
    for grasp in hand.grasps() {
        let g = hand.grasp_system(&grasp, &Design::new()).unwrap();
        let (min, _) = pcr(&g, &g.params, Mode::Consistent).unwrap();
        let pgr = pgr_of(&g);
        assert!(
            1.0 / min.v <= pgr * (1.0 + 1e-9),
            "{grasp}: PCR {} > PGR {pgr}",
            1.0 / min.v
        );
        assert!(pgr > 0.0, "{grasp}: PGR is 0");
    }
    for name in CASES {
        let g = linear(&load_case(name));
        for mode in [Mode::Consistent, Mode::Syngrasp] {
            let p = params(&g, mode, "exact");
            let (min, _) = pcr(&g, &p, mode).unwrap();
            assert!(
                1.0 / min.v <= Pgr.evaluate(&g, &p).unwrap().value * (1.0 + 1e-9),
                "{name}"
            );
        }
    }
}

#[test]
fn pcr_and_pgr_are_invariant_under_rigid_motion() {
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
    let t = nalgebra::Vector3::new(0.5, -0.2, 0.9);
    for name in [
        "paradigmatic_4tips_syn4_load",
        "underactuated1_6c_S3_springs",
    ] {
        let g = linear(&load_case(name));
        let m = moved(&g, &r, &t);
        for mode in [Mode::Consistent, Mode::Syngrasp] {
            let (a, _) = pcr(&g, &params(&g, mode, "exact"), mode).unwrap();
            let (b, _) = pcr(&m, &params(&m, mode, "exact"), mode).unwrap();
            assert!(
                close(1.0 / b.v, 1.0 / a.v, 1e-8),
                "{name} {mode:?}: PCR {} vs {}",
                1.0 / b.v,
                1.0 / a.v
            );
        }
        let pa = Pgr
            .evaluate(&g, &params(&g, Mode::Consistent, "exact"))
            .unwrap()
            .value;
        let pb = Pgr
            .evaluate(&m, &params(&m, Mode::Consistent, "exact"))
            .unwrap()
            .value;
        assert!(close(pb, pa, 1e-8), "{name}: PGR {pb} vs {pa}");
    }
    // SynGrasp's state 2 keeps the world-z force component, so its PGR changes
    // when the same grasp is turned: the bug the consistent mode removes.
    let g = linear(&load_case("underactuated1_6c_S3_springs"));
    let m = moved(&g, &r, &t);
    let pa = Pgr
        .evaluate(&g, &params(&g, Mode::Syngrasp, "exact"))
        .unwrap()
        .value;
    let pb = Pgr
        .evaluate(&m, &params(&m, Mode::Syngrasp, "exact"))
        .unwrap()
        .value;
    assert!((pa - pb).abs() > 1e-3 * pa, "syngrasp mode: {pa} vs {pb}");
}

#[test]
fn pgr_is_invariant_under_contact_permutation() {
    let g = linear(&load_case("paradigmatic_5tips_syn3"));
    let perm = [3usize, 0, 4, 1, 2];
    let mut m = g.clone().into_parts();
    m.contacts = perm.iter().map(|&i| g.contacts[i].clone()).collect();
    let rows: Vec<usize> = perm
        .iter()
        .flat_map(|&i| (0..3).map(move |k| 3 * i + k))
        .collect();
    m.g = nalgebra::DMatrix::from_fn(6, rows.len(), |i, j| g.g[(i, rows[j])]);
    m.j = nalgebra::DMatrix::from_fn(rows.len(), g.j.ncols(), |i, j| g.j[(rows[i], j)]);
    m.kc = nalgebra::DMatrix::from_fn(rows.len(), rows.len(), |i, j| g.kc[(rows[i], rows[j])]);
    let m = GraspSystem::new(m).unwrap();
    for mode in [Mode::Consistent, Mode::Syngrasp] {
        let a = Pgr.evaluate(&g, &params(&g, mode, "exact")).unwrap().value;
        let b = Pgr.evaluate(&m, &params(&m, mode, "exact")).unwrap().value;
        assert!(close(b, a, 1e-9), "{mode:?}: {b} vs {a}");
    }
}

#[test]
fn pgr_does_not_depend_on_the_length_unit() {
    // The same grasp in m (the hand file) and in mm (scaled matrices).
    let hand = anthropomorphic();
    let g = hand.grasp_system("precision", &Design::new()).unwrap();
    let mut mm = g.clone().into_parts();
    let s = 1e3;
    for c in &mut mm.contacts {
        c.point *= s;
    }
    mm.object_center *= s;
    mm.g = GraspSystem::grasp_matrix(&mm.contacts, &mm.object_center);
    mm.j = &g.j * s;
    mm.kc = &g.kc / s; // N/m → N/mm
    mm.cq = &g.cq / (s * s); // rad/(N·m) → rad/(N·mm)
    if let handopt_core::Actuation::Tendon { r, kt, ks } = &g.actuation {
        // Moment arms in mm, tendon stiffness in N/mm, springs in N·mm/rad.
        mm.actuation = handopt_core::Actuation::Tendon {
            r: r.map(|x| x * s),
            kt: kt.iter().map(|k| k / s).collect(),
            ks: ks.iter().map(|k| k * s).collect(),
        };
        // The thumb-rotation servo column is dimensionless: its stiffness is in N·m/rad → N·mm/rad.
        if let handopt_core::Actuation::Tendon { r: rm, kt: ktm, .. } = &mut mm.actuation {
            for c in 0..rm.ncols() {
                if (r.column(c).amax() - 1.0).abs() < 1e-12 {
                    rm.column_mut(c).scale_mut(1.0 / s);
                    ktm[c] = kt[c] * s;
                }
            }
        }
    }
    mm.length_unit = handopt_core::LengthUnit::Mm;
    let mm = GraspSystem::new(mm).unwrap();
    let a = pgr_of(&g);
    let b = pgr_of(&mm);
    assert!(close(b, a, 1e-8), "PGR {b} (mm) vs {a} (m)");
}

fn pcr_of(g: &GraspSystem) -> f64 {
    1.0 / pcr(g, &g.params, Mode::Consistent).unwrap().0.v
}

fn designs() -> Vec<Design> {
    vec![
        Design::new(),
        Design::new()
            .with("r_imcp_m", 0.009)
            .with("r_ipip_m", 0.005)
            .with("r_mmcp_m", 0.005)
            .with("r_tmcp_m", 0.009),
        Design::new().with("k_spring_nm_per_rad", 0.05),
        Design::new().with("k_spring_nm_per_rad", 0.10),
    ]
}

#[test]
fn pcr_depends_on_pulley_radii_and_spring_stiffness_on_the_larger_grasps() {
    let hand = anthropomorphic();
    for grasp in ["power", "cylindrical", "oblique"] {
        let v: Vec<f64> = designs()
            .iter()
            .map(|d| pcr_of(&hand.grasp_system(grasp, d).unwrap()))
            .collect();
        for (k, x) in v.iter().enumerate().skip(1) {
            assert!(
                (x - v[0]).abs() > 1e-3 * v[0],
                "{grasp}: PCR {} unchanged by design {k} ({x})",
                v[0]
            );
        }
    }
}

/// A finding, not a wish: on the bundled grasps every PGR winner keeps so few
/// force components that dim N(G_C) ≤ dim E_C, so E_C = N(G_C) and PGR does
/// not depend on the transmission at all (to 1e-9) — the article's step 1 is
/// flat on these grasps. SynGrasp's PGR hides this: its E counts round-off
/// directions. When the grasps are redesigned so that a winner has
/// dim N(G_C) > dim E_C, this test must be replaced by a sensitivity test.
#[test]
fn pgr_winners_on_the_bundled_grasps_control_every_internal_force() {
    use handopt_metrics::robustness::{Combo, Definition, Prepared};
    let hand = anthropomorphic();
    for grasp in hand.grasps() {
        let vals: Vec<f64> = designs()
            .iter()
            .map(|d| pgr_of(&hand.grasp_system(&grasp, d).unwrap()))
            .collect();
        let g = hand.grasp_system(&grasp, &Design::new()).unwrap();
        let mv = Pgr.evaluate(&g, &g.params).unwrap();
        let best: Vec<ContactState> = mv.details["combination"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| ContactState::from_number(x.as_u64().unwrap()).unwrap())
            .collect();
        let prep =
            Prepared::new(&g, &g.params, Definition::of(Mode::Consistent, &g, None)).unwrap();
        let Combo::Evaluated { dim_e, .. } = prep.combination(&best) else {
            panic!("{grasp}: winner rejected")
        };
        let m = kept_components(&best);
        assert_eq!(
            dim_e,
            m - 6,
            "{grasp}: winner {best:?} has dim E {dim_e} < dim N(G_C) {}",
            m - 6
        );
        for v in &vals {
            assert!(close(*v, vals[0], 1e-9), "{grasp}: PGR {v} vs {}", vals[0]);
        }
    }
}

/// The margin form of PGR (article Appendix B, Eq. 27) is where the
/// transmission shows: σ_max(G_K^R) of the winning combination depends on the
/// hand's compliance even when its internal forces are all controllable.
/// This test fails if the model makes pulley radii or springs irrelevant.
#[test]
fn pgr_margin_depends_on_pulley_radii_and_spring_stiffness_on_the_larger_grasps() {
    use handopt_metrics::margin::PgrMargin;
    let pgr_margin = PgrMargin::default();
    let hand = anthropomorphic();
    let ds = designs();
    for grasp in ["power", "cylindrical"] {
        let v: Vec<f64> = [&ds[0], &ds[1], &ds[2]]
            .iter()
            .map(|d| {
                let g = hand.grasp_system(grasp, d).unwrap();
                pgr_margin.evaluate(&g, &g.params).unwrap().value
            })
            .collect();
        assert!(v[0] > 0.0, "{grasp}: PGR margin {}", v[0]);
        for (k, x) in v.iter().enumerate().skip(1) {
            assert!(
                (x - v[0]).abs() > 1e-3 * v[0],
                "{grasp}: PGR margin {} unchanged by design {k} ({x})",
                v[0]
            );
        }
    }
}

/// The all-full combination is one of PGR's, so the margin form of PGR is at
/// least the PCR margin; a heuristic search never beats the exact one.
#[test]
fn pgr_margin_bounds() {
    use handopt_metrics::margin::{PcrMargin, PgrMargin};
    let pgr_margin = PgrMargin::default();
    let hand = anthropomorphic();
    for grasp in ["precision", "pinch"] {
        let g = hand.grasp_system(grasp, &Design::new()).unwrap();
        let pcr = PcrMargin.evaluate(&g, &g.params).unwrap().value;
        let exact = pgr_margin.evaluate(&g, &g.params).unwrap();
        assert!(pcr > 0.0);
        assert!(
            exact.value >= pcr * (1.0 - 1e-9),
            "{grasp}: {} < {pcr}",
            exact.value
        );
        let mut p = g.params.clone();
        p.set("pgr_search", "h3:2", &PGR_KEYS).unwrap();
        let h3 = pgr_margin.evaluate(&g, &p).unwrap().value;
        assert!(
            h3 <= exact.value * (1.0 + 1e-9),
            "{grasp}: h3 {h3} > exact {}",
            exact.value
        );
    }
}

/// PGR in the margin form by brute force: every admissible combination's
/// SOCP, d*(C)/σ_max(Ĝ_K^R(C)), no bounds, no skips (0 when none is > 0).
fn brute_margin(
    prep: &handopt_metrics::robustness::Prepared,
    g: &GraspSystem,
    p: &MetricParams,
) -> f64 {
    use handopt_metrics::margin::margin_of;
    let nc = g.n_contacts();
    let mut brute: f64 = 0.0;
    for i in 0..3usize.pow(nc as u32) {
        let Ok(r) = prep.reduce(&combination_of(i, nc)) else {
            continue;
        };
        let mut gkr = r.gkr.clone();
        for col in 3..6 {
            gkr.column_mut(col).scale_mut(g.torque_scale);
        }
        let smax = gkr.singular_values().max();
        let (d, _) = margin_of(&r.kept, &r.lambda0, &r.e, p.mu, p.fmin, p.fmax).unwrap();
        if d > 0.0 && smax > 0.0 {
            brute = brute.max(d / smax);
        }
    }
    brute
}

/// The bound-and-skip search of `pgr_margin` is exact: on the 7-contact
/// cylindrical grasp (3^7 combinations) and three designs it equals the
/// brute force — every admissible combination's SOCP, d*(C)/σ_max(Ĝ_K^R(C)),
/// no bounds, no skips.
#[test]
fn pgr_margin_equals_the_brute_force_over_every_combination() {
    use handopt_metrics::margin::PgrMargin;
    let pgr_margin = PgrMargin::default();
    use handopt_metrics::robustness::{Definition, Prepared};
    let hand = anthropomorphic();
    for d in designs().iter().take(3) {
        let g = hand.grasp_system("cylindrical", d).unwrap();
        let p = &g.params;
        let prep = Prepared::new(&g, p, Definition::of(Mode::Consistent, &g, None)).unwrap();
        let brute = brute_margin(&prep, &g, p);
        let fast = pgr_margin.evaluate(&g, p).unwrap();
        assert!(brute > 0.0);
        assert!(
            (fast.value - brute).abs() <= 1e-9 * brute,
            "pgr_margin {} against the brute force {brute}",
            fast.value
        );
    }
}

/// `count` random grasps of the paradigmatic hand (random links, positions
/// along them), with their contact counts; `nc_of(case)` picks the count of
/// each draw. A draw whose contacts admit no auto object is drawn again.
fn random_grasps(
    count: usize,
    seed: u64,
    nc_of: impl Fn(usize) -> usize,
) -> Vec<(usize, usize, GraspSystem)> {
    use handopt_model::spec::{ContactSpec, HandSpec};
    let spec = HandSpec::load(&repo().join("hands/paradigmatic20.toml")).unwrap();
    let links: Vec<String> = ["thumb", "index", "middle", "ring", "little"]
        .iter()
        .flat_map(|f| (1..=4).map(move |k| format!("{f}_{k}")))
        .collect();
    let mut rng = Lcg(seed);
    let mut out = Vec::new();
    for case in 0..2 * count {
        if out.len() == count {
            break;
        }
        let nc = nc_of(case);
        let mut pool = links.clone();
        let mut s = spec.clone();
        let mut g = s.grasps.iter().find(|g| g.name == "tips5").unwrap().clone();
        g.name = "random".into();
        g.contacts = (0..nc)
            .map(|_| ContactSpec {
                link: Some(pool.remove(rng.below(pool.len()))),
                at: Some(rng.range(0.2, 0.8)),
                offset_m: None,
                palm_point_m: None,
                point_m: None,
                normal: None,
            })
            .collect();
        s.grasps = vec![g];
        let Ok(hand) = TomlHand::from_spec(s, "random") else {
            continue;
        };
        let Ok(grasp) = hand.grasp_system("random", &Design::new()) else {
            continue;
        };
        out.push((case, nc, grasp));
    }
    assert_eq!(out.len(), count);
    out
}

/// Random μ, f_min, f_max (f_max 5–40 N) set through the parameter parser.
fn random_limits(
    p: &mut MetricParams,
    rng: &mut Lcg,
    keys: &[&'static dyn handopt_core::ParamKey],
) {
    let fmax = rng.range(5.0, 40.0);
    for (k, v) in [
        ("mu", rng.range(0.2, 1.2)),
        ("fmin", rng.range(0.0, 1.5)),
        ("fmax", fmax),
    ] {
        p.set(k, &v.to_string(), keys).unwrap();
    }
}

/// The bounded search (groups of equal contact-state
/// counts in bound order, groups below the best skipped) gives what plain
/// enumeration gives — the same value to the bit, the same winning
/// combination, the same admissible count — on 200 random grasps of 3–9
/// contacts of the paradigmatic hand (random links, positions, μ, f_min,
/// f_max), each in both modes.
#[test]
fn the_bounded_pgr_search_equals_plain_enumeration() {
    use handopt_metrics::robustness::{Definition, Prepared, pgr, pgr_enumerated};
    // Mostly 3–7 contacts; every 20th grasp 8, every 40th 9 (3^9 = 19,683
    // combinations each, enumerated twice).
    let nc_of = |case: usize| match case % 40 {
        0 => 9,
        20 => 8,
        k => 3 + k % 5,
    };
    let mut rng = Lcg(24);
    let (mut skipped, mut total) = (0usize, 0usize);
    let mut grasps = 0;
    for (case, nc, grasp) in random_grasps(200, 24, nc_of) {
        grasps += 1;
        for mode in [Mode::Consistent, Mode::Syngrasp] {
            let mut p = params(&grasp, mode, "exact");
            random_limits(&mut p, &mut rng, &PGR_KEYS);
            let def = Definition::of(mode, &grasp, None);
            let Ok(prep) = Prepared::new(&grasp, &p, def) else {
                continue;
            };
            let a = pgr(&prep, &Search::Exact, None);
            let b = pgr_enumerated(&prep, &Search::Exact, None);
            let what = format!("case {case} ({nc} contacts, {})", mode.name());
            assert_eq!(
                a.value.to_bits(),
                b.value.to_bits(),
                "{what}: {} vs {}",
                a.value,
                b.value
            );
            assert_eq!(a.best, b.best, "{what}");
            assert_eq!(a.admissible, b.admissible, "{what}");
            assert_eq!(a.visited, b.visited, "{what}");
            skipped += a.admissible - a.evaluated;
            total += a.admissible;
        }
    }
    assert_eq!(grasps, 200);
    // The bound does prune (on these grasps about half the admissible
    // combinations are never minimised).
    assert!(skipped * 5 > total, "{skipped} of {total} skipped");
}

/// Exactness of `pgr_margin`'s search (geometry bounds, best
/// first, the LP relaxation of d* pruning SOCPs), with and without the
/// refined geometry bounds: on 200 random grasps of
/// 3–6 contacts, each in both modes with random μ, f_min and f_max, its
/// value equals the brute force — every admissible combination's SOCP,
/// d*(C)/σ_max(Ĝ_K^R(C)), no bounds — to 1e-9 (the brute force solves E_C
/// where the search reuses d̄ for E_C = N(G_C): the same number by another
/// basis), and an infeasible grasp is infeasible in both.
#[test]
fn the_pgr_margin_search_equals_the_brute_force_on_random_grasps() {
    use handopt_metrics::keys::PGR_MARGIN_KEYS;
    use handopt_metrics::margin::PgrMargin;
    use handopt_metrics::robustness::{Definition, Prepared};
    let mut rng = Lcg(2024);
    let (mut infeasible, mut pruned) = (0, 0usize);
    for (case, nc, g) in random_grasps(200, 25, |case| 3 + case % 4) {
        for mode in [Mode::Consistent, Mode::Syngrasp] {
            let mut p = params(&g, mode, "exact");
            random_limits(&mut p, &mut rng, &PGR_MARGIN_KEYS);
            let Ok(prep) = Prepared::new(&g, &p, Definition::of(mode, &g, None)) else {
                continue;
            };
            let brute = brute_margin(&prep, &g, &p);
            let fast = PgrMargin::default().evaluate(&g, &p).unwrap();
            let what = format!("case {case} ({nc} contacts, {})", mode.name());
            // The geometry not refined (as for grasps of 10+ contacts): the
            // same value to the bit, by other work.
            let plain = PgrMargin::with_refine_limit(0).evaluate(&g, &p).unwrap();
            assert_eq!(plain.value.to_bits(), fast.value.to_bits(), "{what}");
            assert!(
                (fast.value - brute).abs() <= 1e-9 * brute.max(1e-9),
                "{what}: pgr_margin {} against the brute force {brute}",
                fast.value
            );
            let infeasible_here = fast.status == handopt_core::MetricStatus::Infeasible;
            assert_eq!(brute == 0.0, infeasible_here, "{what}");
            infeasible += (brute == 0.0) as usize;
            pruned += fast.details["lp_pruned"].as_u64().unwrap() as usize;
        }
    }
    // Both outcomes and the LP pruning occur in the sample.
    assert!(
        infeasible > 0 && infeasible < 300,
        "{infeasible} infeasible"
    );
    assert!(pruned > 100, "{pruned} SOCPs pruned by the LP");
}
