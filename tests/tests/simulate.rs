//! Closing simulations in rapier3d (issue 12, first part): the contact
//! forces of a case solved by hand, determinism, the JSON contract, bad
//! input.

use handopt_tests::*;
use serde_json::Value;

fn sim(args: &[&str]) -> (i32, Value, String) {
    let mut a = vec!["simulate"];
    a.extend_from_slice(args);
    a.push("--json");
    let (code, out, err) = cli(&a);
    let doc = serde_json::from_str(&out).unwrap_or(Value::Null);
    (code, doc, err)
}

/// A repository file's path as a command-line argument.
fn path(rel: &str) -> String {
    repo().join(rel).display().to_string()
}

/// The summed normal force of a result's contacts (N).
fn normal_sum(contacts: &[Value]) -> f64 {
    contacts
        .iter()
        .map(|c| c["normal_force"].as_f64().unwrap())
        .sum()
}

fn fixture() -> String {
    path("tests/fixtures/two_finger_pinch.toml")
}

/// Two one-link fingers (joint at (∓0.02, 0, 0), pulley 10 mm, spring
/// 0.01 N·m/rad, no friction) press a ball held fixed. At rest each joint
/// balances: r f_t − k q = F · arm, arm the distance from the joint axis to
/// the contact's line of action.
#[test]
fn simulated_forces_match_the_static_solution() {
    check_static_forces(&[]);
    // The engine's multibody joints give the same statics.
    check_static_forces(&["--multibody"]);
}

fn check_static_forces(extra: &[&str]) {
    let f_t = 2.0;
    let f = fixture();
    let mut args = vec![f.as_str(), "--tendon-force", "2", "--fixed-object"];
    args.extend_from_slice(extra);
    let (code, doc, err) = sim(&args);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["status"], "settled", "{r}");
    let contacts = r["contacts"].as_array().unwrap();
    assert_eq!(contacts.len(), 2);
    let q = r["posture_rad"].as_array().unwrap();
    for (c, (x0, qk)) in contacts.iter().zip([(-0.02, &q[0]), (0.02, &q[1])]) {
        let p: Vec<f64> = (0..3).map(|i| c["p"][i].as_f64().unwrap()).collect();
        let n: Vec<f64> = (0..3).map(|i| c["n"][i].as_f64().unwrap()).collect();
        let arm = ((p[0] - x0) * n[1] - p[1] * n[0]).abs();
        let tau = 0.01 * f_t - 0.01 * qk.as_f64().unwrap();
        let expect = tau / arm;
        let got = c["normal_force"].as_f64().unwrap();
        // The engine's reported impulses fall 2.5 % short at 16 iterations.
        assert!(
            (got - expect).abs() < 0.05 * expect,
            "{}: {got} N against {expect} N",
            c["link"]
        );
        assert!(c["tangential_force"].as_f64().unwrap() < 1e-9);
        assert!(got > 0.4 && got < 0.6);
    }
    // Symmetric hand, symmetric forces.
    let (a, b) = (
        contacts[0]["normal_force"].as_f64().unwrap(),
        contacts[1]["normal_force"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 1e-9 * a);
    // The physics check: J_cᵀ f_c against R f_t − K q, within 5 % of R f_t.
    assert!(
        r["torque_balance_residual"].as_f64().unwrap() < 0.05 * 0.01 * f_t,
        "{r}"
    );
}

#[test]
fn simulations_are_deterministic_and_follow_the_contract() {
    let hand = path("hands/anthropomorphic16.toml");
    let (c1, a, e1) = sim(&[&hand]);
    let (c2, b, _) = sim(&[&hand]);
    assert_eq!((c1, c2), (0, 0), "{e1}");
    assert_eq!(a.to_string(), b.to_string(), "bit-identical reruns");
    let results = a["results"].as_array().unwrap();
    let names: Vec<&str> = results
        .iter()
        .map(|r| r["grasp"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["power", "cylindrical", "precision", "pinch", "oblique"]
    );
    for r in results {
        for k in [
            "grasp",
            "settled",
            "held",
            "time_s",
            "object_displacement_m",
            "contacts",
            "q_eps",
            "q_eps_unweighted",
            "torque_balance_residual",
            "posture_rad",
            "status",
        ] {
            assert!(!r[k].is_null(), "{k} in {r}");
        }
        for c in r["contacts"].as_array().unwrap() {
            for k in ["link", "p", "n", "normal_force", "tangential_force"] {
                assert!(!c[k].is_null(), "{k}");
            }
            assert!(c["normal_force"].as_f64().unwrap() > 0.0);
        }
        let q = r["q_eps"].as_f64().unwrap();
        assert!(q.is_finite() && q >= 0.0);
        assert_eq!(r["posture_rad"].as_array().unwrap().len(), 16);
    }
    // Every closing of the hand file's own design comes to rest within the
    // 10 s limit (issue 12); the power grasp holds its cylinder in place.
    for r in results {
        assert_eq!(r["status"], "settled", "{r}");
        assert!(r["time_s"].as_f64().unwrap() < 10.0, "{r}");
    }
    assert_eq!(results[0]["held"], true, "{}", results[0]);
    // A link inside the object at the start (not opened, --open 0): no
    // simulation, a status and the link named. (Opened by 0.3 rad the same
    // fingers start clear and squeeze the ball out: `lost`.)
    let dir = temp_dir("sim-inside");
    let text = std::fs::read_to_string(fixture())
        .unwrap()
        .replace("radius_m = 0.007296", "radius_m = 0.012")
        .replace("mu = 0.0 }", "mu = 0.0, contact_tolerance_m = 0.01 }");
    let p = dir.join("inside.toml");
    std::fs::write(&p, text).unwrap();
    let (code, doc, err) = sim(&[p.to_str().unwrap(), "--open", "0"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["status"], "start_penetration", "{r}");
    assert!(r["reason"].as_str().unwrap().contains("link j"), "{r}");
    assert_eq!(
        (r["held"].as_bool(), r["q_eps"].as_f64()),
        (Some(false), Some(0.0))
    );
}

#[test]
fn bad_simulation_input_is_refused_by_name() {
    let f = fixture();
    for force in ["0", "-1", "nan", "inf", "1e9"] {
        let arg = format!("--tendon-force={force}");
        let (code, _, err) = sim(&[&f, &arg]);
        assert_eq!(code, 2, "{force}: {err}");
        assert!(
            err.contains("--tendon-force") && err.contains("a tendon force in N"),
            "{err}"
        );
    }
    let (code, _, err) = sim(&[repo().join("hands/paradigmatic20.toml").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("a tendon-form hand"), "{err}");
    // An object the engine cannot build.
    let dir = temp_dir("sim-bad");
    let text = std::fs::read_to_string(&f).unwrap().replace(
        r#"object = { kind = "sphere", center_m = [0.0, 0.036757, 0.0], radius_m = 0.007296 }"#,
        r#"object = { kind = "auto" }"#,
    );
    let p = dir.join("auto.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = sim(&[p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("an object the physics engine can build"),
        "{err}"
    );
}

#[test]
fn the_design_files_evaluate_and_the_article_table3_hand_opens_at_10_n() {
    let hand = path("hands/anthropomorphic16.toml");
    for d in [
        "article_table3",
        "article_table4",
        "handopt_pgr",
        "handopt_torque",
    ] {
        let f = path(&format!("hands/designs/{d}.toml"));
        let (code, _, err) = cli(&["eval", &hand, "--design", &f, "--metric", "pgr_margin"]);
        assert_eq!(code, 0, "{d}: {err}");
    }
    // 10 N on 5 mm pulleys against 0.10 N·m/rad springs: the power grasp's
    // fingers do not hold the cylinder (README, "Closing simulations").
    let f = path("hands/designs/article_table3.toml");
    let (code, doc, err) = sim(&[
        &hand, "--design", &f, "--grasp", "power", "--grasp", "oblique",
    ]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["held"], false);
    assert_eq!(r["q_eps"].as_f64().unwrap(), 0.0);
    // The oblique cylinder stays within 10 mm, at rest, touched by two
    // links that cannot resist every wrench: not held (force closure is
    // part of `held`).
    let r = &doc["results"][1];
    assert_eq!(r["status"], "settled", "{r}");
    assert!(r["object_displacement_m"].as_f64().unwrap() < 0.01, "{r}");
    assert_eq!(
        (r["held"].as_bool(), r["q_eps_unweighted"].as_f64()),
        (Some(false), Some(0.0)),
        "{r}"
    );
}

/// With friction, the contact forces on a free object that has come to rest
/// balance (Σ f = 0, friction included), and on the fixed ball the joints
/// balance with the friction in the torque (J_cᵀ f_c).
#[test]
fn friction_forces_balance_the_object_and_the_joints() {
    let hand = path("hands/anthropomorphic16.toml");
    let d = path("hands/designs/article_table4.toml");
    // The pinch: its ball rolls 40 mm before it settles (not held), then
    // rests in the three fingertips.
    let (code, doc, err) = sim(&[&hand, "--design", &d, "--grasp", "pinch"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(
        (r["status"].as_str(), r["held"].as_bool()),
        (Some("settled"), Some(false)),
        "{r}"
    );
    let contacts = r["contacts"].as_array().unwrap();
    let total = normal_sum(contacts);
    assert!(total > 1.0);
    // --out: the JSON, the final pose and the wrench space of each grasp.
    let dir = temp_dir("sim-out");
    let (code, _, err) = cli(&[
        "simulate",
        &hand,
        "--design",
        &d,
        "--grasp",
        "pinch",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let gws = std::fs::read_to_string(dir.join("pinch_gws.svg")).unwrap();
    assert!(
        gws.contains("force subspace")
            && gws.contains("moment subspace")
            && gws.contains(&format!("Q_eps = {:.4}", r["q_eps"].as_f64().unwrap())),
        "gws picture"
    );
    assert!(
        std::fs::read_to_string(dir.join("pinch.svg"))
            .unwrap()
            .contains("settled")
    );
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("simulate.json")).unwrap()).unwrap();
    assert_eq!(json["results"][0]["q_eps"], r["q_eps"]);
    assert!(
        r["object_force_residual"].as_f64().unwrap() < 0.01 * total,
        "{r}"
    );
    // Friction within the cone everywhere (μ = 0.8), at its edge somewhere.
    let ratios: Vec<f64> = contacts
        .iter()
        .map(|c| c["tangential_force"].as_f64().unwrap() / c["normal_force"].as_f64().unwrap())
        .collect();
    assert!(ratios.iter().all(|x| *x <= 0.8 + 1e-6), "{ratios:?}");
    assert!(ratios.iter().any(|x| *x > 0.5), "{ratios:?}");
    // The cylinders held against the palm: the palm slab's five-point
    // manifold has four solved points, the fifth a stale impulse (reading
    // it had left 13 % of the power grasp's normal forces unbalanced).
    let (code, doc, err) = sim(&[
        &hand, "--design", &d, "--grasp", "power", "--grasp", "oblique",
    ]);
    assert_eq!(code, 0, "{err}");
    for r in doc["results"].as_array().unwrap() {
        assert_eq!(
            (r["status"].as_str(), r["held"].as_bool()),
            (Some("settled"), Some(true)),
            "{r}"
        );
        let cs = r["contacts"].as_array().unwrap();
        assert!(cs.iter().any(|c| c["link"] == "palm"), "{r}");
        let total = normal_sum(cs);
        assert!(
            r["object_force_residual"].as_f64().unwrap() < 0.01 * total,
            "{r}"
        );
        for c in cs {
            let ratio =
                c["tangential_force"].as_f64().unwrap() / c["normal_force"].as_f64().unwrap();
            assert!(ratio <= 0.8 + 1e-6, "{c}");
        }
    }
    // The two-finger case with μ = 0.5 on a fixed ball.
    let dir = temp_dir("sim-friction");
    let text = std::fs::read_to_string(fixture())
        .unwrap()
        .replace("params = { mu = 0.0 }", "params = { mu = 0.5 }");
    let p = dir.join("mu.toml");
    std::fs::write(&p, text).unwrap();
    let (code, doc, err) = sim(&[p.to_str().unwrap(), "--tendon-force", "2", "--fixed-object"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["status"], "settled");
    assert!(
        r["contacts"][0]["tangential_force"].as_f64().unwrap() > 0.1,
        "{r}"
    );
    assert!(
        r["torque_balance_residual"].as_f64().unwrap() < 0.05 * 0.02,
        "{r}"
    );
}

/// With gravity (−z, away from the palm: the hand palm-down) the Table IV
/// hand still holds the power grasp's cylinder, and its contact forces
/// carry the weight (Σ f + m g ≈ 0); the fingertip grasps drop their balls.
#[test]
fn gravity_is_carried_by_the_contacts_or_the_object_falls() {
    let hand = path("hands/anthropomorphic16.toml");
    let d = path("hands/designs/article_table4.toml");
    let (code, doc, err) = sim(&[
        &hand,
        "--design",
        &d,
        "--gravity",
        "--grasp",
        "power",
        "--grasp",
        "pinch",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(doc["gravity"], true);
    let power = &doc["results"][0];
    assert_eq!(power["held"], true, "{power}");
    let total = normal_sum(power["contacts"].as_array().unwrap());
    assert!(
        power["object_force_residual"].as_f64().unwrap() < 0.01 * total,
        "{power}"
    );
    assert_eq!(doc["results"][1]["status"], "lost", "{}", doc["results"][1]);
}
