//! Closing simulations in rapier3d: statics computed from
//! the *planned* geometry (first touch) that the engine must reproduce,
//! the two-phase protocol, penetration, tunnelling, rotated hands, the
//! compliant model's forces, determinism, the JSON contract, bad input.

use handopt_tests::*;
use serde_json::Value;

fn sim(args: &[&str]) -> (i32, Value, String) {
    sim_in("rapier", args)
}

/// `simulate … --json` in an engine (`rapier`, `mujoco`).
fn sim_in(engine: &str, args: &[&str]) -> (i32, Value, String) {
    let mut a = vec!["simulate", "--engine", engine];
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

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

/// The summed normal force of a phase's contacts (N).
fn normal_sum(phase: &Value) -> f64 {
    phase["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| num(&c["normal_force"]))
        .sum()
}

/// A fixture copied with text replaced, in a temporary directory.
fn edited(fixture: &str, tag: &str, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(repo().join(fixture)).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{a} in {fixture}");
        text = text.replace(a, b);
    }
    let p = temp_dir(tag).join("hand.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

const PULLEY_M: f64 = 0.01;
const SPRING: f64 = 0.01;

/// The planned first touch of a one-link finger on its fixture's object,
/// and the statics there: q, the normal force, the friction, and the
/// friction's lever about the joint beside the normal's.
struct Statics {
    q: f64,
    normal: f64,
    friction: f64,
    /// τ, the normal's arm and the friction's arm (for the interval a held
    /// object with friction leaves open).
    tau: f64,
    arm: f64,
    lever: f64,
}

/// Tip (capsule radius r) on a flat face: joint at distance `gap` from the
/// face plane, link length a. First touch: a sin q + r = gap; the face
/// pushes along its normal at the tip's height a cos q, its friction acts
/// along the face at the lever a sin q + r = gap. A released box is pushed
/// equally from both sides: its friction vanishes by symmetry.
fn box_statics(f_t: f64) -> Statics {
    let (a, r, gap): (f64, f64, f64) = (0.05, 0.005, 0.008);
    let q = ((gap - r) / a).asin();
    let tau = PULLEY_M * f_t - SPRING * q;
    let arm = a * q.cos();
    Statics {
        q,
        normal: tau / arm,
        friction: 0.0,
        tau,
        arm,
        lever: gap,
    }
}

/// A link's side (capsule radius r; joint o, link along d = (sin q,
/// cos q) in its plane) on a ball (centre c at (0.02, 0.036757) from o,
/// radius R): first touch where the link's axis is R + r from c,
/// 0.02 cos q − 0.036757 sin q = R + r; the normal acts at s = (c − o)·d
/// along the link, the friction along the link at the lever r. Released
/// with friction, the ball balances the two normals' components along the
/// fingers with friction: t = F u_y / d_y (u from c toward the link), so
/// τ = F s − t r gives F = τ / (s − r u_y / d_y).
fn ball_statics(f_t: f64, pulley: f64, released: bool) -> Statics {
    let (dx, dy, big_r, r): (f64, f64, f64, f64) = (0.02, 0.036757, 0.007296, 0.005);
    let g = |q: f64| dx * q.cos() - dy * q.sin() - (big_r + r);
    // Bisection on [0, 0.5]: g decreases through the root.
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let q: f64 = 0.5 * (lo + hi);
    let s = dx * q.sin() + dy * q.cos();
    let tau = pulley * f_t - SPRING * q;
    // The link's axis point nearest the centre, and u toward it.
    let (fx, fy) = (-dx + s * q.sin(), s * q.cos());
    let uy = (fy - dy) / (fx * fx + (fy - dy).powi(2)).sqrt();
    let k = if released { uy / q.cos() } else { 0.0 };
    let normal = tau / (s - r * k);
    Statics {
        q,
        normal,
        friction: k * normal,
        tau,
        arm: s,
        lever: r,
    }
}

/// Each contact's normal force (and friction) within 2 % of the planned
/// statics, each joint within 1 mrad of its first-touch angle, no more
/// than 0.1 mm of penetration.
fn assert_statics(phase: &Value, expect: &[&Statics], case: &str) {
    assert_eq!(phase["status"], "settled", "{case}: {phase}");
    let contacts = phase["contacts"].as_array().unwrap();
    assert_eq!(contacts.len(), expect.len(), "{case}: {phase}");
    for (k, (c, e)) in contacts.iter().zip(expect).enumerate() {
        let got = num(&c["normal_force"]);
        assert!(
            (got - e.normal).abs() < 0.02 * e.normal,
            "{case}: {got} N against {} N",
            e.normal
        );
        let t = num(&c["tangential_force"]);
        assert!(
            (t - e.friction).abs() < 0.02 * e.normal,
            "{case}: friction {t} N against {} N",
            e.friction
        );
        let qk = num(&phase["posture_rad"][k]);
        assert!((qk - e.q).abs() < 1e-3, "{case}: q {qk} against {}", e.q);
    }
    assert!(num(&phase["max_penetration_m"]) < 1e-4, "{case}: {phase}");
}

fn with_mu(fixture: &str, tag: &str) -> String {
    edited(
        fixture,
        tag,
        &[("params = { mu = 0.0 }", "params = { mu = 0.5 }")],
    )
}

/// Two one-link fingers close on a box face and on a ball: frictionless on
/// the held objects; with friction (μ 0.5) after the release, where the
/// free object's balance fixes the friction. Three fingers of different
/// pulleys on a held frictionless ball (each finger's force the unique
/// solution of its own joint balance).
#[test]
fn closings_reproduce_the_statics_of_the_planned_geometry() {
    statics_in("rapier");
}

#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh runs it (CI)"]
fn mujoco_closings_reproduce_the_statics_of_the_planned_geometry() {
    statics_in("mujoco");
}

fn statics_in(engine: &str) {
    let sim = |args: &[&str]| sim_in(engine, args);
    let box_file = path("tests/fixtures/two_finger_box.toml");
    let ball_file = path("tests/fixtures/two_finger_pinch.toml");
    let box_mu = with_mu("tests/fixtures/two_finger_box.toml", "sim-box-mu");
    let ball_mu = with_mu("tests/fixtures/two_finger_pinch.toml", "sim-ball-mu");
    for f_t in [10.0, 20.0] {
        let force = format!("{f_t}");
        let run = |file: &str, protocol: &str| {
            let (code, doc, err) = sim(&[file, "--protocol", protocol, "--tendon-force", &force]);
            assert_eq!(code, 0, "{err}");
            doc["results"][0].clone()
        };
        let b = box_statics(f_t);
        let s = ball_statics(f_t, PULLEY_M, false);
        let r = run(&box_file, "fixed");
        assert_statics(&r["closing"], &[&b, &b], &format!("box at {f_t} N"));
        let r = run(&ball_file, "fixed");
        assert_statics(&r["closing"], &[&s, &s], &format!("ball at {f_t} N"));
        // (Two point contacts cannot resist a turn about their line: in
        // place, but not in force closure.)
        let r = run(&box_mu, "two-phase");
        assert!(num(&r["release"]["object_displacement_m"]) < 1e-5, "{r}");
        assert_eq!(r["release"]["force_closure"], false, "{r}");
        assert_statics(
            &r["release"],
            &[&b, &b],
            &format!("released box, μ 0.5, at {f_t} N"),
        );
        let s_free = ball_statics(f_t, PULLEY_M, true);
        let r = run(&ball_mu, "two-phase");
        assert!(num(&r["release"]["object_displacement_m"]) < 1e-4, "{r}");
        assert_statics(
            &r["release"],
            &[&s_free, &s_free],
            &format!("released ball, μ 0.5, at {f_t} N"),
        );
        // Held with friction, one joint balances a normal force and a
        // friction: any split inside the cone balances, F between
        // τ / (arm + μ lever) and τ / (arm − μ lever).
        for (e, file) in [(&b, &box_mu), (&s, &ball_mu)] {
            let ph = run(file, "fixed")["closing"].clone();
            for c in ph["contacts"].as_array().unwrap() {
                let f = num(&c["normal_force"]);
                let (lo, hi) = (
                    e.tau / (e.arm + 0.5 * e.lever),
                    e.tau / (e.arm - 0.5 * e.lever),
                );
                // (A contact at its friction limit sits on a bound, to
                // the solver's round-off.)
                let slack = 1e-4;
                assert!(
                    f > lo * (1.0 - slack) && f < hi * (1.0 + slack),
                    "{file}: {f} N outside [{lo}, {hi}]"
                );
            }
        }
    }
    let (code, doc, err) = sim(&[
        &path("tests/fixtures/three_finger_ball.toml"),
        "--protocol",
        "fixed",
    ]);
    assert_eq!(code, 0, "{err}");
    let expect: Vec<Statics> = [0.008, 0.010, 0.012]
        .iter()
        .map(|&r| ball_statics(10.0, r, false))
        .collect();
    let refs: Vec<&Statics> = expect.iter().collect();
    assert_statics(&doc["results"][0]["closing"], &refs, "three fingers");
}

/// The hard finger in the engine (docs/physics.md, "The contact model"):
/// on the two-finger box (μ 0.5), whose capsules lie on its faces, rapier's
/// own two-point manifolds and twist friction resisted a twist about the
/// pinch line of 0.7125 (× ρ 0.0463 m = 0.033 N·m) and a pull along z of
/// 1.983 N (measured at 14d5b28), where hard-finger statics gives 0 for
/// both: now each contact carries no moment about its normal and both
/// resist ≤ 5 % of that. Along ±y the box slips at the statics of the
/// contacts the engine reports: each finger's joint keeps its moment, so
/// N = N₀ A/(A + sμB), A and B the moments about the joint of −n and of
/// the friction's direction at the contact, and F = Σ μN, within 5 %. The
/// ball pinch (one-point manifolds) resists as before, to the bit.
#[test]
fn a_hard_finger_carries_no_moment_about_its_normal() {
    use nalgebra::Vector3;
    let file = with_mu("tests/fixtures/two_finger_box.toml", "sim-box-hard");
    let (code, doc, err) = sim(&[&file, "--resist"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["settings"]["contact_model"], "hard_finger", "{r}");
    for phase in ["closing", "release"] {
        for c in r[phase]["contacts"].as_array().unwrap() {
            assert!(num(&c["normal_moment_nm"]).abs() < 1e-9, "{phase}: {c}");
        }
        let per_link = r[phase]["contacts_per_link"].as_object().unwrap();
        assert!(per_link.values().all(|n| n == 1), "{phase}: {per_link:?}");
    }
    let dirs = r["resist"]["directions"].as_array().unwrap();
    let resisted = |k: usize| num(&dirs[k]["resisted"]);
    for (k, before) in [(4, 1.983), (5, 1.983), (6, 0.7125), (7, 0.7125)] {
        assert!(resisted(k) <= 0.05 * before, "direction {k}: {}", dirs[k]);
    }
    // ±y: the statics at the engine's contacts, the joints at (∓0.02, 0, 0)
    // turning about ∓z (the fixture's bases).
    let contacts = r["release"]["contacts"].as_array().unwrap();
    for (k, s) in [(2, 1.0), (3, -1.0)] {
        let expect: f64 = contacts
            .iter()
            .map(|c| {
                let v = |x: &Value| Vector3::new(num(&x[0]), num(&x[1]), num(&x[2]));
                let (p, n) = (v(&c["p"]), v(&c["n"]));
                let (joint, axis) = if p.x < 0.0 {
                    (Vector3::new(-0.02, 0.0, 0.0), -Vector3::z())
                } else {
                    (Vector3::new(0.02, 0.0, 0.0), Vector3::z())
                };
                let moment = |f: Vector3<f64>| (p - joint).cross(&f).dot(&axis);
                let (a, b) = (moment(-n), moment(Vector3::y()));
                0.5 * num(&c["normal_force"]) * a / (a + s * 0.5 * b)
            })
            .sum();
        let got = resisted(k);
        assert_eq!(dirs[k]["limit"], "slip", "{}", dirs[k]);
        assert!(
            (got / expect - 1.0).abs() < 0.01,
            "direction {k}: {got} N against {expect} N"
        );
    }
    // The ball pinch: one point per contact before and now, the same numbers.
    let ball = with_mu("tests/fixtures/two_finger_pinch.toml", "sim-ball-hard");
    let (code, doc, err) = sim(&[&ball, "--resist"]);
    assert_eq!(code, 0, "{err}");
    let got: Vec<f64> = doc["results"][0]["resist"]["directions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| (num(&d["resisted"]) * 1e4).round() / 1e4)
        .collect();
    assert_eq!(
        got,
        [
            0.0575, 0.0575, 1.1473, 1.5155, 0.0, 0.0, 0.0, 0.0, 0.7481, 0.7481, 0.1805, 0.1805
        ]
    );
    // A soft finger is MuJoCo's (condim 4): simulate refuses it by name.
    let soft = edited(
        "tests/fixtures/two_finger_box.toml",
        "sim-box-soft",
        &[(
            "params = { mu = 0.0 }",
            "params = { mu = 0.5, contact_model = \"soft_finger\" }",
        )],
    );
    let (code, _, err) = sim(&[&soft]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("pinch.params.contact_model") && err.contains("condim 4"),
        "{err}"
    );
}

/// The frictionless two-finger box is a symmetric pinch in neutral
/// equilibrium: released, it stays where it was planned, as in MuJoCo.
/// Under rapier's own two-point manifolds it turned 0.19 rad and was lost
/// (found by the hostile round); one point per contact keeps it within
/// 0.1 mm and 0.01°. Not held: two frictionless contacts are not in force
/// closure.
#[test]
fn the_frictionless_box_stays_in_place_on_release() {
    let (code, doc, err) = sim(&[&path("tests/fixtures/two_finger_box.toml")]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    let rel = &r["release"];
    assert_eq!(rel["status"], "settled", "{r}");
    assert!(num(&rel["object_displacement_m"]) < 1e-4, "{rel}");
    assert!(num(&rel["object_turn_rad"]) < 0.01f64.to_radians(), "{rel}");
    assert_eq!(rel["force_closure"], false, "{rel}");
    assert_eq!(r["held"], false, "{r}");
}

/// Found by the hostile round: 1 m pulleys (in range; 10 N·m per joint at
/// 10 N) drove the Table IV thumb 1.3 rad past its joint limit and the
/// phase read as a closing. A phase whose joints end more than 0.01 rad
/// past their limits is `past_limits`, its violation in the JSON; the
/// bundled closings keep their limits to 1e-4 rad.
#[test]
fn a_joint_past_its_limit_flags_the_phase() {
    let t4 = std::fs::read_to_string(path("hands/designs/article_table4.toml")).unwrap();
    let big: String = t4
        .lines()
        .map(|l| match l.split_once(" = ") {
            Some((k, _)) if k.starts_with("r_") => format!("{k} = 1.0\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    let dir = temp_dir("sim-past-limits");
    let design = dir.join("big_radii.toml");
    std::fs::write(&design, big).unwrap();
    let hand = path("hands/anthropomorphic16.toml");
    let (code, doc, err) = sim(&[
        &hand,
        "--design",
        design.to_str().unwrap(),
        "--grasp",
        "power",
    ]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["release"]["status"], "past_limits", "{r}");
    assert!(num(&r["release"]["max_limit_violation"]) > 1.0, "{r}");
    assert_eq!(r["held"], false);
    let (code, doc, err) = sim(&[&hand, "--grasp", "power", "--grasp", "pinch"]);
    assert_eq!(code, 0, "{err}");
    for r in doc["results"].as_array().unwrap() {
        for ph in ["closing", "release"] {
            assert!(num(&r[ph]["max_limit_violation"]) < 1e-4, "{ph}: {r}");
        }
    }
}

/// Found by the hostile round: settings each in range (100 kHz contacts,
/// 10 ms steps, 8 iterations, 200 N) settled the held box with the
/// fingertips 1.19 mm short of its faces, pushing across the gap, and read
/// as a closing. Under the hard finger the fingers now reach the faces and
/// go on, past their joint limits: the phase says so. Every phase reports
/// the widest gap a contact pushes across (`max_gap_m`), 0 here.
#[test]
fn a_closing_the_engine_cannot_resolve_is_flagged_not_settled() {
    let (code, doc, err) = sim(&[
        &path("tests/fixtures/two_finger_box.toml"),
        "--protocol",
        "fixed",
        "--contact-hz",
        "1e5",
        "--dt",
        "0.01",
        "--iterations",
        "8",
        "--tendon-force",
        "200",
    ]);
    assert_eq!(code, 0, "{err}");
    let c = &doc["results"][0]["closing"];
    assert!(
        c["status"] == "past_limits" || c["status"] == "penetrating",
        "{c}"
    );
    assert!(num(&c["max_gap_m"]) <= 1e-4, "{c}");
    assert_eq!(doc["results"][0]["held"], false);
}

/// Equal stroke, the article's effort: each actuator pulls its tendon by M
/// through its series stiffness k_a (10⁴ N/m here), so the tension is what
/// the fingers' run leaves, f_t = k_a (M − r (q − q_open)), q_open the start
/// posture (the grasp's minus `open_rad`). On the held box at its first
/// touch q* the tension from that formula, and the planned statics with it,
/// f_n = (r f_t − k q*)/(a cos q*), within 1 %. Bad strokes exit 2 by name;
/// a stroke and a tendon force together are refused.
#[test]
fn a_stroke_closes_with_the_tension_its_run_leaves() {
    stroke_in("rapier");
}

#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh runs it (CI)"]
fn mujoco_a_stroke_closes_with_the_tension_its_run_leaves() {
    stroke_in("mujoco");
}

fn stroke_in(engine: &str) {
    let sim = |args: &[&str]| sim_in(engine, args);
    let f = path("tests/fixtures/two_finger_box.toml");
    let stroke = 0.004;
    let (code, doc, err) = sim(&[&f, "--protocol", "fixed", "--stroke", "0.004"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["effort"], "stroke", "{r}");
    assert_eq!(num(&r["stroke_m"]), stroke);
    assert!(r.get("tendon_force_n").is_none(), "{r}");
    let touch = box_statics(1.0).q;
    let q_open = 0.0600360 - num(&r["open_rad"]);
    let f_t = 1e4 * (stroke - PULLEY_M * (touch - q_open));
    assert!(
        f_t > 5.0 && f_t < 15.0,
        "{f_t} N: the test's stroke gives about 10 N"
    );
    let b = box_statics(f_t);
    let ph = &r["closing"];
    for t in ph["tendon_tension_n"].as_array().unwrap() {
        assert!(
            (num(t) - f_t).abs() < 0.01 * f_t,
            "tension {t} against {f_t} N"
        );
    }
    let contacts = ph["contacts"].as_array().unwrap();
    assert_eq!(contacts.len(), 2, "{ph}");
    for c in contacts {
        let got = num(&c["normal_force"]);
        assert!(
            (got - b.normal).abs() < 0.01 * b.normal,
            "{got} N against {} N",
            b.normal
        );
    }
    // Under equal force the tension is the force, whatever the run.
    let (_, doc, _) = sim(&[&f, "--protocol", "fixed", "--tendon-force", "7"]);
    let r = &doc["results"][0];
    assert_eq!(r["effort"], "tendon_force");
    assert!(r.get("stroke_m").is_none(), "{r}");
    for t in r["closing"]["tendon_tension_n"].as_array().unwrap() {
        assert_eq!(num(t), 7.0);
    }
    for v in ["0", "-0.001", "0.2", "nan", "inf"] {
        let arg = format!("--stroke={v}");
        let (code, _, err) = sim(&[&f, &arg]);
        assert_eq!(code, 2, "{arg}: {err}");
        assert!(
            err.contains("--stroke") && err.contains("a tendon stroke in m"),
            "{arg}: {err}"
        );
    }
    let (code, _, err) = sim(&[&f, "--stroke", "0.004", "--tendon-force", "5"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--stroke") && err.contains("--tendon-force"),
        "{err}"
    );
}

/// The compliant model's forces for the same closing: with the object held
/// the net joint torque τ = r f_t − k q balances as (k + Jᵀ K_c J) δq = τ,
/// λ = K_c J δq. On the box the link's Jacobian has the arm a cos q along
/// the face normal and a sin q + r along the face: the model's sticking
/// contact (tangential stiffness = normal, the hand file's default) takes
/// a share the frictionless engine contact cannot.
#[test]
fn the_compliant_model_predicts_the_held_closing_forces() {
    let (code, doc, err) = sim(&[
        &path("tests/fixtures/two_finger_box.toml"),
        "--protocol",
        "fixed",
    ]);
    assert_eq!(code, 0, "{err}");
    let phase = &doc["results"][0]["closing"];
    let q = num(&phase["posture_rad"][0]);
    let p = &phase["contacts"][0]["p"];
    let (arm, along) = (num(&p[1]), num(&p[0]) + 0.02);
    let kc = 1000.0; // handopt's default contact stiffness (N/m)
    let tau = PULLEY_M * 10.0 - SPRING * q;
    let dq = tau / (SPRING + kc * (arm * arm + along * along));
    let model = kc * arm * dq;
    for k in 0..2 {
        let got = num(&phase["model_normal_forces"][k]);
        assert!((got - model).abs() < 1e-3 * model, "{got} against {model}");
    }
    // 2.5 % below the engine's frictionless statics (τ / arm).
    let engine = num(&phase["contacts"][0]["normal_force"]);
    assert!(
        model < 0.98 * engine && model > 0.96 * engine,
        "{model} {engine}"
    );
}

#[test]
fn two_phase_closings_of_the_bundled_hand_hold_their_contacts_on_the_surface() {
    let hand = path("hands/anthropomorphic16.toml");
    let (c1, a, e1) = sim(&[&hand]);
    let (c2, b, _) = sim(&[&hand]);
    assert_eq!((c1, c2), (0, 0), "{e1}");
    assert_eq!(a.to_string(), b.to_string(), "bit-identical reruns");
    assert_eq!(a["protocol"], "two_phase");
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
        for k in ["grasp", "status", "held", "q_eps", "closing", "settings"] {
            assert!(!r[k].is_null(), "{k} in {r}");
        }
        // The closing always comes to rest on the held object; each phase
        // that ends at rest has its contacts within 0.1 mm of the surface.
        let closing = &r["closing"];
        assert_eq!(closing["status"], "settled", "{r}");
        assert_eq!(num(&closing["object_displacement_m"]), 0.0);
        for ph in [closing, &r["release"]] {
            if ph["status"] == "settled" {
                assert!(num(&ph["max_penetration_m"]) <= 1e-4, "{ph}");
            }
            for c in ph["contacts"].as_array().into_iter().flatten() {
                for k in [
                    "link",
                    "p",
                    "n",
                    "normal_force",
                    "tangential_force",
                    "at_friction_limit",
                ] {
                    assert!(!c[k].is_null(), "{k}");
                }
                assert!(num(&c["normal_force"]) > 0.0);
            }
        }
        // The fixture carries what the grip does not balance.
        let f = &closing["fixture_force_n"];
        let fixture: f64 = (0..3).map(|i| num(&f[i]).powi(2)).sum::<f64>().sqrt();
        assert!((fixture - num(&closing["object_force_residual"])).abs() < 1e-9);
        assert_eq!(
            closing["model_normal_forces"].as_array().unwrap().len(),
            closing["contacts"].as_array().unwrap().len()
        );
        // The release starts from the closing's rest; held is its verdict.
        let release = &r["release"];
        assert!(!release.is_null(), "{r}");
        assert_eq!(r["status"], release["status"]);
        let held = release["status"] == "settled"
            && num(&release["object_displacement_m"]) <= 2e-3
            && num(&release["object_turn_rad"]) <= 2f64.to_radians()
            && release["force_closure"] == true;
        assert_eq!(r["held"].as_bool(), Some(held), "{r}");
        assert_eq!(r["q_eps"], release["q_eps"]);
        assert_eq!(release["posture_rad"].as_array().unwrap().len(), 16);
    }
}

/// The object resting on the palm touches the palm's surface (the slab is
/// behind it); an object placed into the palm, or a link inside the object
/// at the grasp posture, is a start penetration naming what is inside.
#[test]
fn start_penetrations_name_the_link_or_the_palm() {
    let hand = path("hands/anthropomorphic16.toml");
    let d = path("hands/designs/article_table4.toml");
    let (code, doc, err) = sim(&[&hand, "--design", &d, "--grasp", "power"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["status"], "settled", "{r}");
    assert!(
        r["release"]["contacts"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["link"] == "palm"),
        "{r}"
    );
    // A palm 5 mm below the ball's centre: the ball 2.30 mm into it.
    let sunk = edited(
        "tests/fixtures/two_finger_pinch.toml",
        "sim-palm",
        &[(
            "[parameters]",
            "palm_outline_m = [[-0.01, 0.031757, -0.01], [0.01, 0.031757, -0.01], [0.01, 0.031757, 0.01], [-0.01, 0.031757, 0.01]]\n\n[parameters]",
        )],
    );
    let (code, doc, err) = sim(&[&sunk]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["status"], "start_penetration", "{r}");
    assert!(
        r["reason"]
            .as_str()
            .unwrap()
            .contains("the palm is 2.30 mm inside"),
        "{r}"
    );
    // A link inside the object at the grasp posture (not opened, --open 0).
    let inside = edited(
        "tests/fixtures/two_finger_pinch.toml",
        "sim-inside",
        &[
            ("radius_m = 0.007296", "radius_m = 0.012"),
            ("mu = 0.0 }", "mu = 0.0, contact_tolerance_m = 0.01 }"),
        ],
    );
    let (code, doc, err) = sim(&[&inside, "--open", "0"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["status"], "start_penetration", "{r}");
    assert!(r["reason"].as_str().unwrap().contains("link j"), "{r}");
    assert_eq!(
        (r["held"].as_bool(), r["q_eps"].as_f64()),
        (Some(false), Some(0.0))
    );
}

/// Up to the largest tendon force the fingers stop on the object: contacts
/// on its surface, penetration under 1 mm, forces that still follow the
/// statics (the engine's contacts stiffen with the load: 0.5 mm at 200 N).
#[test]
fn no_tunnelling_up_to_the_largest_tendon_force() {
    let ball = path("tests/fixtures/two_finger_pinch.toml");
    for f_t in ["50", "200"] {
        let (code, doc, err) = sim(&[&ball, "--protocol", "fixed", "--tendon-force", f_t]);
        assert_eq!(code, 0, "{err}");
        let ph = &doc["results"][0]["closing"];
        assert_eq!(ph["status"], "settled", "{ph}");
        let contacts = ph["contacts"].as_array().unwrap();
        assert_eq!(contacts.len(), 2, "{ph}");
        for c in contacts {
            let p: Vec<f64> = (0..3).map(|i| num(&c["p"][i])).collect();
            let r = (p[0].powi(2) + (p[1] - 0.036757).powi(2) + p[2].powi(2)).sqrt();
            assert!((r - 0.007296).abs() < 1e-6, "on the ball's surface: {r}");
        }
        let depth = num(&ph["max_penetration_m"]);
        assert!(depth < 1e-3, "{depth}");
        let f = ball_statics(f_t.parse().unwrap(), PULLEY_M, false).normal;
        assert!((normal_sum(ph) - 2.0 * f).abs() < 0.03 * 2.0 * f, "{ph}");
    }
    // The engine's default contact softness (30 Hz) lets the fingers
    // through: reported as such, never as a grasp.
    let (code, doc, err) = sim(&[
        &path("tests/fixtures/two_finger_box.toml"),
        "--protocol",
        "fixed",
        "--contact-hz",
        "30",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(doc["results"][0]["status"], "penetrating", "{doc}");
}

/// The same hand as a URDF whose fixed root joint is rotated, its object
/// rotated with it, closes to the same joint angles and forces.
#[test]
fn a_rotated_urdf_hand_closes_like_the_original() {
    use handopt_model::TomlHand;
    let dir = temp_dir("sim-rotated");
    let hand = TomlHand::load(&repo().join("tests/fixtures/two_finger_pinch.toml")).unwrap();
    let (urdf, mut spec) = hand.to_urdf("hand.urdf");
    let root = &hand.body.tree.links[hand.body.tree.root];
    let (roll, yaw) = (0.5, 2.0);
    let mount = format!(
        "  <link name=\"mount\"/>\n  <joint name=\"mount_joint\" type=\"fixed\">\n    <parent link=\"mount\"/><child link={root:?}/>\n    <origin xyz=\"0.01 -0.02 0.03\" rpy=\"{roll} 0 {yaw}\"/>\n  </joint>\n</robot>\n"
    );
    std::fs::write(dir.join("hand.urdf"), urdf.replace("</robot>\n", &mount)).unwrap();
    let rot = nalgebra::Rotation3::from_euler_angles(roll, 0.0, yaw);
    let shift = nalgebra::Vector3::new(0.01, -0.02, 0.03);
    if let handopt_model::spec::ObjectSpec::Sphere { center_m, .. } = &mut spec.grasps[0].object {
        let c = rot * nalgebra::Vector3::from(*center_m) + shift;
        *center_m = [c.x, c.y, c.z];
    } else {
        panic!("the fixture's object is a ball");
    }
    let file = dir.join("hand.toml");
    std::fs::write(&file, toml::to_string(&spec).unwrap()).unwrap();
    let run = |f: &str| {
        let (code, doc, err) = sim(&[f, "--protocol", "fixed"]);
        assert_eq!(code, 0, "{err}");
        doc["results"][0]["closing"].clone()
    };
    let a = run(&path("tests/fixtures/two_finger_pinch.toml"));
    let b = run(file.to_str().unwrap());
    for k in 0..2 {
        let (qa, qb) = (num(&a["posture_rad"][k]), num(&b["posture_rad"][k]));
        assert!((qa - qb).abs() < 1e-6, "{qa} {qb}");
        let (fa, fb) = (
            num(&a["contacts"][k]["normal_force"]),
            num(&b["contacts"][k]["normal_force"]),
        );
        assert!((fa - fb).abs() < 1e-4 * fa, "{fa} {fb}");
    }
}

#[test]
fn bad_simulation_input_is_refused_by_name() {
    let f = path("tests/fixtures/two_finger_pinch.toml");
    for (flag, values, what) in [
        (
            "--tendon-force",
            &["0", "-1", "nan", "inf", "1e9", "201"][..],
            "a tendon force in N",
        ),
        (
            "--contact-hz",
            &["0", "-5", "nan", "1e6"][..],
            "a contact natural frequency",
        ),
        (
            "--dt",
            &["0", "-1e-3", "0.02", "nan"][..],
            "a time step in s",
        ),
        ("--iterations", &["0", "1001"][..], "solver iterations"),
        ("--max-time", &["0", "61"][..], "a time limit"),
        ("--damping", &["0", "nan"][..], "a joint damping"),
        (
            "--resist-rate",
            &["0", "-1", "nan", "1e5"][..],
            "a load ramp rate in N/s",
        ),
        ("--resist-cap", &["0", "-1", "inf"][..], "a load cap in N"),
    ] {
        for v in values {
            let arg = format!("{flag}={v}");
            let (code, _, err) = sim(&[&f, &arg]);
            assert_eq!(code, 2, "{arg}: {err}");
            assert!(err.contains(flag) && err.contains(what), "{arg}: {err}");
        }
    }
    // MuJoCo's solver settings: refused in rapier (never ignored), in range in MuJoCo.
    let (code, _, err) = sim(&[&f, "--mujoco-noslip", "20"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--mujoco-noslip: 10 with engine rapier"),
        "{err}"
    );
    let (code, _, err) = cli(&[
        "simulate",
        &f,
        "--engine",
        "mujoco",
        "--mujoco-iterations",
        "0",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--mujoco-iterations: MuJoCo solver iterations, 1 to 1000, got 0"),
        "{err}"
    );
    let (code, _, err) = sim(&[&f, "--protocol", "wobbly"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--protocol") && err.contains("two-phase"),
        "{err}"
    );
    let (code, _, err) = sim(&[&f, "--protocol", "fixed", "--shake"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--shake") && err.contains("two-phase"),
        "{err}"
    );
    for (args, flag, what) in [
        (
            &["--resist", "--directions", "0"][..],
            "--directions",
            "1 or more extra directions",
        ),
        (
            &["--resist", "--directions", "10001"][..],
            "--directions",
            "1 to 10000 extra directions",
        ),
        (
            &["--directions", "3"][..],
            "--directions",
            "resist (the extra directions",
        ),
        // Found by the hostile round: a phase of 10⁷ steps (dt 1e-6 took
        // 111 s, 1e-9 never answered), gravity that never acts, an opening
        // below zero.
        (&["--dt", "1e-6"][..], "--dt", "at most 1e5 steps per phase"),
        (
            &["--dt", "5e-324"][..],
            "--dt",
            "at most 1e5 steps per phase",
        ),
        (
            &["--protocol", "fixed", "--gravity"][..],
            "--gravity",
            "a protocol that frees the object",
        ),
        (&["--open=-5e-13"][..], "--open", "an opening angle in rad"),
        (
            &["--resist", "--protocol", "fixed"][..],
            "--resist",
            "the two-phase protocol",
        ),
        (
            &["--resist", "--directions=-1"][..],
            "--directions",
            "invalid value",
        ),
    ] {
        let mut a = vec![f.as_str()];
        a.extend_from_slice(args);
        let (code, _, err) = sim(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(flag) && err.contains(what), "{args:?}: {err}");
    }
    let (code, _, err) = sim(&[&path("hands/paradigmatic20.toml")]);
    assert_eq!(code, 2);
    assert!(err.contains("a tendon-form hand"), "{err}");
    // An object the engine cannot build.
    let auto = edited(
        "tests/fixtures/two_finger_pinch.toml",
        "sim-bad",
        &[(
            r#"object = { kind = "sphere", center_m = [0.0, 0.036757, 0.0], radius_m = 0.007296 }"#,
            r#"object = { kind = "auto" }"#,
        )],
    );
    let (code, _, err) = sim(&[&auto]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("an object the physics engine can build"),
        "{err}"
    );
    // A script's options map: unknown keys, values of the wrong type and
    // out-of-range values refused, each naming its key in the map (not a
    // command-line flag the script never used).
    for (opts, key, what) in [
        (
            "#{ tendon_forc: 10.0 }",
            "tendon_forc",
            "unknown field `tendon_forc`",
        ),
        (
            "#{ contact_hz: -1.0 }",
            "contact_hz",
            "a contact natural frequency",
        ),
        (
            "#{ protocol: \"wobbly\" }",
            "protocol",
            "unknown variant `wobbly`",
        ),
        (
            "#{ gravity: true, iterations: \"many\" }",
            "iterations",
            "invalid type",
        ),
        (
            "#{ resist_rate_n_per_s: 0.0 }",
            "resist_rate_n_per_s",
            "a load ramp rate",
        ),
        (
            "#{ resist: true, protocol: \"fixed\" }",
            "resist",
            "the two-phase protocol (the load follows the release), got protocol fixed",
        ),
        (
            "#{ stroke_m: 0.5 }",
            "stroke_m",
            "a tendon stroke in m, > 0 and ≤ 0.1, got 0.5",
        ),
        // The same refusals as the command line's, whatever the entry.
        (
            "#{ resist_directions: 3 }",
            "resist_directions",
            "resist (the extra directions",
        ),
        (
            "#{ tendon_force_n: 0.0 / 0.0 }",
            "tendon_force_n",
            "a finite number, got NaN",
        ),
        (
            "#{ stroke_m: 0.004, tendon_force_n: 10.0 }",
            "stroke_m",
            "a stroke or a tendon force (tendon_force_n), not both",
        ),
    ] {
        let (code, err) = run_script(
            "sim-script",
            &format!("let h = load_hand({f:?});\nsimulate(h, \"pinch\", #{{}}, {opts});\n"),
        );
        assert_eq!(code, 2, "{opts}: {err}");
        assert!(
            err.contains(&format!("options: {key}: {what}")),
            "{opts}: {err}"
        );
        assert!(!err.contains("--"), "{opts} named a flag: {err}");
    }
    // --out on a file: refused before the simulation.
    let file = temp_dir("sim-out-file").join("taken");
    std::fs::write(&file, "x").unwrap();
    let (code, _, err) = cli(&["simulate", &f, "--out", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("a directory to write into"), "{err}");
}

/// With friction, the contact forces on a released object at rest balance
/// (Σ f = 0, friction included) and stay inside their cones; `--out` writes
/// the JSON and the pictures.
#[test]
fn released_objects_balance_and_the_pictures_are_written() {
    let hand = path("hands/anthropomorphic16.toml");
    let d = path("hands/designs/article_table4.toml");
    let dir = temp_dir("sim-out");
    let (code, _, err) = cli(&[
        "simulate",
        &hand,
        "--design",
        &d,
        "--grasp",
        "power",
        "--grasp",
        "oblique",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("simulate.json")).unwrap()).unwrap();
    for r in doc["results"].as_array().unwrap() {
        let g = r["grasp"].as_str().unwrap();
        let release = &r["release"];
        assert_eq!(release["status"], "settled", "{r}");
        let total = normal_sum(release);
        assert!(total > 1.0, "{r}");
        assert!(num(&release["object_force_residual"]) < 0.01 * total, "{r}");
        for c in release["contacts"].as_array().unwrap() {
            let ratio = num(&c["tangential_force"]) / num(&c["normal_force"]);
            assert!(ratio <= 0.8 + 1e-6, "{c}");
        }
        let gws = std::fs::read_to_string(dir.join(format!("{g}_gws.svg"))).unwrap();
        assert!(
            gws.contains("force subspace")
                && gws.contains(&format!("Q_eps = {:.4}", num(&r["q_eps"]))),
            "gws picture"
        );
        assert!(
            std::fs::read_to_string(dir.join(format!("{g}.svg")))
                .unwrap()
                .contains("settled")
        );
    }
    // The 3-D view of the same two grasps, each closing at its end.
    let page = std::fs::read_to_string(dir.join("view.html")).unwrap();
    assert!(page.contains(r#""schema":"handopt-view/1""#));
    assert_eq!(page.matches(r#"{"name":"closing""#).count(), 2);
}

/// A pose can stay put over a rest window while the object accelerates:
/// the Table III design's released power cylinder passed the pose test at
/// 0.4 s with 3.6 % of its contact forces unbalanced (0.44 m/s², out of the
/// hand). Rest also asks the forces to balance: it rests later (0.8 s),
/// balanced to well under 1 %.
#[test]
fn a_release_rests_only_when_its_forces_balance() {
    let (code, doc, err) = sim(&[
        &path("hands/anthropomorphic16.toml"),
        "--design",
        &path("hands/designs/article_table3.toml"),
        "--grasp",
        "power",
    ]);
    assert_eq!(code, 0, "{err}");
    let release = &doc["results"][0]["release"];
    assert_eq!(release["status"], "settled", "{release}");
    assert!(num(&release["time_s"]) > 0.5, "{release}");
    let total: f64 = release["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| num(&c["normal_force"]).hypot(num(&c["tangential_force"])))
        .sum();
    assert!(total > 1.0, "{release}");
    assert!(
        num(&release["object_force_residual"]) < 0.005 * total,
        "{release}"
    );
}

/// With the engine's multibody joints and its own multi-point manifolds
/// the power cylinder's release came to rest while the contact forces read
/// from the engine left 0.83 N of their 3.6 N unbalanced (23 %; the check
/// that marks such a reading `unbalanced` is tested in the sim crate). With
/// the hard finger, one solver point per contact, the reading is the
/// forces holding it: the release balances to 10⁻⁴ N.
#[test]
fn hard_finger_contact_forces_balance_a_resting_multibody_release() {
    let (code, doc, err) = sim(&[
        &path("hands/anthropomorphic16.toml"),
        "--grasp",
        "power",
        "--multibody",
    ]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["release"]["status"], "settled", "{r}");
    assert!(num(&r["release"]["object_force_residual"]) < 1e-4, "{r}");
}

/// With gravity (−z, away from the palm: the hand palm-down) the Table IV
/// hand still holds the power cylinder after its release, its contacts
/// carrying the weight (Σ f + m g ≈ 0); the precision ball falls. The
/// shake turns gravity along each axis in turn: held only if the object
/// stays in place through all six.
#[test]
fn gravity_and_the_shake() {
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
        "precision",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(doc["gravity"], true);
    let power = &doc["results"][0];
    assert_eq!(power["held"], true, "{power}");
    let release = &power["release"];
    assert!(
        num(&release["object_force_residual"]) < 0.01 * normal_sum(release),
        "{power}"
    );
    assert_eq!(doc["results"][1]["status"], "lost", "{}", doc["results"][1]);
    let (code, doc, err) = sim(&[&hand, "--design", &d, "--shake", "--grasp", "power"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    let shake = r["shake"].as_array().unwrap();
    let dirs: Vec<&str> = shake
        .iter()
        .map(|s| s["direction"].as_str().unwrap())
        .collect();
    assert_eq!(dirs, ["+x", "-x", "+y", "-y", "+z", "-z"], "{r}");
    for s in shake {
        let in_place = s["status"] == "settled"
            && num(&s["object_displacement_m"]) <= 2e-3
            && num(&s["object_turn_rad"]) <= 2f64.to_radians();
        assert_eq!(s["held"].as_bool(), Some(in_place), "{s}");
    }
    let all = shake.iter().all(|s| s["held"] == true);
    assert_eq!(r["held"].as_bool(), Some(all), "{r}");
}

#[test]
fn the_design_files_evaluate() {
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
}

/// Three straight fingers at 120° press a ball on its equator (μ 0.5,
/// joint torque τ = 0.1 N·m at the lever a = 30 mm, capsule radius r =
/// 5 mm). A load along the fingers is carried by friction alone; it drags
/// each link along its axis, and the friction's lever r about the joint
/// changes the normal force: N = (τ ∓ r f)/a. Upward (+z), sliding lowers
/// N further, so the slip at f = μN runs away: F = 3μτ/(a + μr) = 4.615 N.
/// Downward (−z), sliding moves the contacts toward the joints and raises
/// N: the ball slides and sticks again, and leaves its 2 mm only when
/// f = μ(τ + r f)/(a − 2 mm): F = 3μτ/(a − 2 mm − μr) = 5.882 N. Both from
/// the planned geometry. A lost release gets `resist` null with the reason.
#[test]
fn the_resistance_equals_the_slip_force_of_the_statics() {
    resistance_in("rapier");
}

#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh runs it (CI)"]
fn mujoco_the_resistance_equals_the_slip_force_of_the_statics() {
    resistance_in("mujoco");
}

fn resistance_in(engine: &str) {
    let sim = |args: &[&str]| sim_in(engine, args);
    let f = path("tests/fixtures/three_finger_resist.toml");
    let (code, doc, err) = sim(&[&f, "--resist"]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert_eq!(r["held"], true, "{r}");
    let res = &r["resist"];
    let dirs = res["directions"].as_array().unwrap();
    assert_eq!(dirs.len(), 12);
    let (mu, tau, a, lever): (f64, f64, f64, f64) = (0.5, 0.1, 0.03, 0.005);
    let up = 3.0 * mu * tau / (a + mu * lever);
    let down = 3.0 * mu * tau / (a - 2e-3 - mu * lever);
    for (k, expect) in [(4, up), (5, down)] {
        let d = &dirs[k];
        let got = num(&d["resisted"]);
        assert!(
            (got - expect).abs() < 0.05 * expect,
            "direction {k}: {got} N against {expect} N: {d}"
        );
        assert_eq!(d["capped"], false);
        assert_eq!(d["end"], "bracketed");
        assert!(
            num(&d["failed_at"]) > got && num(&d["failed_at"]) < 1.011 * got,
            "{d}"
        );
        // All three contacts at their friction limit when it goes: a slip.
        assert_eq!(d["first_slip"].as_array().unwrap().len(), 3, "{d}");
        assert_eq!(d["limit"], "slip", "{d}");
        assert!(num(&d["max_penetration_m"]) < 1e-4, "{d}");
    }
    // What ended each direction: a slip exactly when a contact was at its
    // limit, the cap exactly when capped; counted, and the slip-limited
    // directions summarised apart.
    let (mut slips, mut counts) = (Vec::new(), [0usize; 3]);
    for d in dirs {
        let limit = d["limit"].as_str().unwrap();
        match limit {
            "slip" => {
                slips.push(num(&d["resisted"]));
                counts[0] += 1;
            }
            "compliance" => counts[1] += 1,
            "cap" => counts[2] += 1,
            other => panic!("limit {other}: {d}"),
        }
        assert_eq!(d["capped"] == true, limit == "cap", "{d}");
        if d["end"] == "bracketed" {
            assert_eq!(
                d["first_slip"].as_array().unwrap().is_empty(),
                limit == "compliance",
                "{d}"
            );
        }
    }
    let l = &res["limits"];
    assert_eq!(
        [
            l["slip"].as_u64(),
            l["compliance"].as_u64(),
            l["cap"].as_u64(),
            l["diverged"].as_u64()
        ],
        [
            Some(counts[0] as u64),
            Some(counts[1] as u64),
            Some(counts[2] as u64),
            Some(0)
        ],
        "{l}"
    );
    assert!(counts[0] >= 2, "{l}");
    let slip_min = slips.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(num(&res["slip_min"]), slip_min);
    let slip_mean = slips.iter().sum::<f64>() / slips.len() as f64;
    assert!((num(&res["slip_mean"]) - slip_mean).abs() < 1e-12, "{res}");
    let wz = dirs[4]["wrench"].as_array().unwrap();
    assert_eq!(
        wz.iter().map(num).collect::<Vec<_>>(),
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    );
    let min = dirs
        .iter()
        .map(|d| num(&d["resisted"]))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(num(&res["min"]), min);
    assert!(min > 1.0, "{res}");
    // Resolved to 1 %, or to 10⁻⁴ of the 20 N cap where that is coarser.
    assert_eq!(num(&res["tolerance"]), 0.01);
    assert!((num(&res["floor_n"]) - 2e-3).abs() < 1e-15, "{res}");
    // Same inputs, same numbers, whatever the threads.
    let (_, again, _) = sim(&[&f, "--resist"]);
    assert_eq!(again["results"][0]["resist"], *res);
    // Extra directions: unit 6-vectors after the 12 axis ones.
    let (code, doc, err) = sim(&[&f, "--resist", "--directions", "2", "--resist-seed", "7"]);
    assert_eq!(code, 0, "{err}");
    let extra = doc["results"][0]["resist"]["directions"]
        .as_array()
        .unwrap();
    assert_eq!(extra.len(), 14);
    for d in &extra[12..] {
        let w: Vec<f64> = d["wrench"].as_array().unwrap().iter().map(num).collect();
        assert!(
            (w.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12,
            "{w:?}"
        );
        assert!(w.iter().filter(|x| x.abs() > 1e-6).count() > 1, "{w:?}");
    }
    // The bundled hand's precision grasp is lost in its release: no rested
    // grasp, so `resist` is null with the reason, never zeros.
    let (code, doc, err) = sim(&[
        &path("hands/anthropomorphic16.toml"),
        "--grasp",
        "precision",
        "--resist",
    ]);
    assert_eq!(code, 0, "{err}");
    let r = &doc["results"][0];
    assert!(
        r["resist"].is_null() && r.as_object().unwrap().contains_key("resist"),
        "{r}"
    );
    assert!(
        r["resist_reason"]
            .as_str()
            .unwrap()
            .contains("no rested grasp to load"),
        "{r}"
    );
}

/// The machinery of `scripts/metrics_vs_physics.rhai` on the three-finger
/// fixture (`tests/fixtures/physics_study.rhai`): random designs, a design
/// file, the resistance in a script, `finish` with every evaluation, the
/// rank statistics, and the files and scatter plot `finish` asks for.
#[test]
fn a_study_scores_measures_against_the_simulated_resistance() {
    let out = temp_dir("physics-study").join("run");
    let script = path("tests/fixtures/physics_study.rhai");
    let (code, _, err) = cli(&["run", &script, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let f = &report["finish"];
    assert_eq!(f["evaluations"], 3, "{f}");
    assert_eq!(f["n"], 4, "{f}");
    assert_eq!(f["pooled_same"], true, "{f}");
    let rho = num(&f["rho"]);
    assert!((-1.0..=1.0).contains(&rho), "{f}");
    let ci = f["ci"].as_array().unwrap();
    assert!(num(&ci[0]) <= num(&ci[1]), "{f}");
    let rows: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("rows.json")).unwrap()).unwrap();
    let rows = rows["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    // The fixture's own design resists as the statics test measured.
    assert!(
        (num(&rows[0]["resist_min"]) - 2.31).abs() < 0.05,
        "{}",
        rows[0]
    );
    let svg = std::fs::read_to_string(out.join("scatter.svg")).unwrap();
    assert!(svg.contains("pgr_margin against resistance") && svg.contains("tripod"));
    assert!(
        std::fs::read_to_string(out.join("report.md"))
            .unwrap()
            .contains("ρ =")
    );
    // finish may not write outside the run directory or over its files.
    for (files, what) in [
        ("#{ \"../x.json\": \"1\" }", "a plain file name"),
        ("#{ \"trace.jsonl\": \"1\" }", "the run's own trace.jsonl"),
        ("#{ \"a.json\": 1 }", "text (a string)"),
    ] {
        let (code, err) = run_script(
            "physics-files",
            &format!(
                "let s = design_space();\ns.float(\"x\", 0.0, 1.0);\nfn o(d, c) {{ d.x }}\nfn finish(b, c) {{ #{{ files: {files} }} }}\nstudy(#{{ space: s, objective: \"o\", optimiser: random_sample(), budget: 2, finish: \"finish\" }});\n"
            ),
        );
        assert_eq!(code, 2, "{files}: {err}");
        assert!(err.contains(what), "{files}: {err}");
    }
}

/// `hand export --mjcf`: the model `simulate` closes, in MJCF (MuJoCo
/// itself checks it in tests/mujoco/): one fixed tendon per tendon whose
/// coefficients are the design's pulley radii, a motor on each, the held
/// object and the opened keyframe; bad requests name what is wrong.
#[test]
fn hand_export_writes_the_closing_as_mjcf() {
    let dir = temp_dir("mjcf-export");
    let xml = dir.join("a16.xml");
    let hand = path("hands/anthropomorphic16.toml");
    let design = path("hands/designs/article_table4.toml");
    let (code, _, err) = cli(&[
        "hand",
        "export",
        &hand,
        "--mjcf",
        xml.to_str().unwrap(),
        "--design",
        &design,
        "--grasp",
        "power",
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&xml).unwrap();
    let count = |s: &str| text.matches(s).count();
    assert_eq!(count("<fixed "), 5, "{text}");
    assert_eq!(count("<motor "), 5);
    assert_eq!(count("<position "), 1, "the thumb's rotation servo");
    assert_eq!(count("type=\"hinge\""), 16);
    assert_eq!(count("<freejoint name=\"object\"/>"), 1);
    assert_eq!(count("<weld name=\"hold\" body1=\"object\"/>"), 1);
    // Held, the links touch the object's fixed (mocap) twin; the free
    // object collides once released (its bits then the twin's).
    assert_eq!(count("<body name=\"object_fixture\""), 1);
    assert_eq!(count("mocap=\"true\""), 1);
    assert_eq!(count("name=\"object_fixture\" type=\"cylinder\""), 1);
    assert!(text.contains("name=\"object\" type=\"cylinder\""), "{text}");
    assert_eq!(
        count("contype=\"0\" conaffinity=\"1\""),
        1,
        "only the twin is touched"
    );
    assert_eq!(count("<key name=\"open\""), 1);
    // Table IV's index MCP pulley is 9 mm, its spring 0.05 N·m/rad.
    assert!(
        text.contains("<joint joint=\"index_mcp\" coef=\"0.009\"/>"),
        "{text}"
    );
    assert!(text.contains("stiffness=\"0.05\""), "{text}");
    let bad = |args: &[&str], needle: &str| {
        let (code, _, err) = cli(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let out = xml.to_str().unwrap();
    bad(&["hand", "export", &hand, "--mjcf", "a16.txt"], "--mjcf");
    bad(
        &["hand", "export", &hand, "--mjcf", out, "--grasp", "nope"],
        "nope",
    );
    bad(
        &[
            "hand",
            "export",
            &path("hands/paradigmatic20.toml"),
            "--mjcf",
            out,
            "--grasp",
            "tips3",
        ],
        "tendon",
    );
    bad(
        &["hand", "export", &hand, "--mjcf", out, "--tendon-force=-1"],
        "tendon",
    );
    // A link (a TOML hand names it by its joint) named like the object's twin would clash with its body.
    let clash = dir.join("clash.toml");
    let box_hand = std::fs::read_to_string(path("tests/fixtures/two_finger_box.toml")).unwrap();
    std::fs::write(
        &clash,
        box_hand
            .replace("\"ja\"", "\"object_fixture\"")
            .replace("ja =", "object_fixture ="),
    )
    .unwrap();
    let clash_out = dir.join("clash.xml");
    bad(
        &[
            "hand",
            "export",
            clash.to_str().unwrap(),
            "--mjcf",
            clash_out.to_str().unwrap(),
            "--grasp",
            "pinch",
        ],
        "link object_fixture: a link name other than world, object and object_fixture",
    );
    // An existing file is replaced only with --force (found by the hostile
    // round: an export onto the hand's own MJCF overwrote it), and never
    // one of the hand's sources.
    bad(
        &["hand", "export", &hand, "--mjcf", out],
        "this one exists (replace it with --force)",
    );
    let (code, _, err) = cli(&["hand", "export", &hand, "--mjcf", out, "--force"]);
    assert_eq!(code, 0, "{err}");
}

/// `crosscheck` (and `simulate --engine mujoco`) tell a MuJoCo that refused
/// the exported model from a Python that cannot run MuJoCo (found by the
/// hostile round: it blamed `--python` with an empty reason). Two stand-ins
/// for the Python: one that answers the worker's `load` as MuJoCo's refusal
/// does, one that exits printing nothing.
#[test]
fn crosscheck_names_a_refused_model_apart_from_a_broken_python() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("crosscheck-refused");
    let fake = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        p.display().to_string()
    };
    let refused = fake(
        "refusing",
        "read line\necho '{\"error\": \"ValueError: XML Error: repeated name world in body\"}'",
    );
    let silent = fake("silent", "exit 1");
    let f = path("tests/fixtures/two_finger_box.toml");
    let (code, _, err) = cli(&["crosscheck", &f, "--python", &refused]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("MuJoCo refused the exported model") && err.contains("repeated name world"),
        "{err}"
    );
    assert!(!err.contains("--python"), "{err}");
    let (code, _, err) = cli(&["crosscheck", &f, "--python", &silent]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--python") && err.contains("exited with exit status: 1 and printed nothing"),
        "{err}"
    );
}

/// rapier has no joint coupling: a hand with mimic joints (the Inspire
/// RH56) is refused at its first mimic joint, naming the engine that keeps
/// the coupling.
#[test]
fn rapier_refuses_a_coupled_hand_naming_the_engine_that_keeps_it() {
    let (code, _, err) = sim_in(
        "rapier",
        &[&path("hands/inspire_rh56.toml"), "--grasp", "pinch"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("joints.thumb_intermediate_joint: a joint rapier can move on its own; thumb_intermediate_joint mimics thumb_proximal_pitch_joint")
            && err.contains("--engine mujoco"),
        "{err}"
    );
    // A synergy matrix of the file's own couples joints no engine can.
    for engine in ["rapier", "mujoco"] {
        let (code, _, err) = sim_in(
            engine,
            &[&path("hands/paradigmatic20.toml"), "--grasp", "tips3"],
        );
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("paradigmatic20.toml: synergies: a tendon-form hand ([[tendons]]) or one coupled by mimic joints"), "{engine}: {err}");
    }
}

/// The mimic joints of `hands/inspire_rh56.toml` (the URDF's multipliers
/// and offsets): (joint, driver, multiplier, offset).
const INSPIRE_MIMIC: [(&str, &str, f64, f64); 6] = [
    (
        "thumb_intermediate_joint",
        "thumb_proximal_pitch_joint",
        1.334,
        0.0,
    ),
    (
        "thumb_distal_joint",
        "thumb_proximal_pitch_joint",
        0.667,
        0.0,
    ),
    (
        "index_intermediate_joint",
        "index_proximal_joint",
        1.06399,
        -0.04545,
    ),
    (
        "middle_intermediate_joint",
        "middle_proximal_joint",
        1.06399,
        -0.04545,
    ),
    (
        "ring_intermediate_joint",
        "ring_proximal_joint",
        1.06399,
        -0.04545,
    ),
    (
        "pinky_intermediate_joint",
        "pinky_proximal_joint",
        1.06399,
        -0.04545,
    ),
];

/// The Inspire RH56 (coupled by mimic joints, driven by a servo per driver
/// of the file's drive stiffness) closes in MuJoCo on both its grasps with
/// every mimic joint within 1 mrad of its coupling in every phase, its
/// torque balance read through the coupling, its effort the drive torque;
/// a stroke is refused by name (it has no tendons). A tendon-form variant
/// keeps its couplings too.
#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh runs it (CI)"]
fn mujoco_the_inspire_closes_with_its_couplings_kept() {
    let file = path("hands/inspire_rh56.toml");
    let (code, doc, err) = sim_in("mujoco", &[&file, "--drive-torque", "0.2"]);
    assert_eq!(code, 0, "{err}");
    for r in doc["results"].as_array().unwrap() {
        let g = r["grasp"].as_str().unwrap();
        assert_eq!(r["effort"], "drive_torque", "{g}");
        assert_eq!(num(&r["drive_torque_nm"]), 0.2);
        assert!(r.get("tendon_force_n").is_none());
        assert_eq!(r["closing"]["status"], "settled", "{g}: {r}");
        // At rest on the held object the drivers' torques balance the
        // contacts' through the coupling (5 % of the drive torque).
        let residual = num(&r["closing"]["torque_balance_residual"]);
        assert!(residual < 0.01, "{g}: {residual}");
        assert_couplings_kept(r);
    }
    let (code, _, err) = sim_in("mujoco", &[&file, "--grasp", "pinch", "--stroke", "0.005"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--stroke: a tendon-form hand") && err.contains("drive_torque_nm"),
        "{err}"
    );
    // The same hand driven by tendons on its drivers (a spring on every
    // joint): the mimic joints follow through the equalities as well.
    let tendons = path("tests/fixtures/inspire_tendons.toml");
    let (code, doc, err) = sim_in("mujoco", &[&tendons, "--tendon-force", "20"]);
    assert_eq!(code, 0, "{err}");
    for r in doc["results"].as_array().unwrap() {
        assert_eq!(r["effort"], "tendon_force");
        assert_eq!(r["closing"]["status"], "settled", "{r}");
        assert!(
            normal_sum(&r["closing"]) > 1.0,
            "the fingers reach the object: {r}"
        );
        assert_couplings_kept(r);
    }
    let (code, _, err) = sim_in("rapier", &[&tendons, "--grasp", "pinch"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("mimics") && err.contains("--engine mujoco"),
        "{err}"
    );
}

/// Every mimic joint of an Inspire result within 1 mrad of its coupling
/// at the end of every phase; the joints named, twelve.
fn assert_couplings_kept(r: &Value) {
    let g = r["grasp"].as_str().unwrap();
    let names: Vec<&str> = r["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 12);
    for phase in ["closing", "release"] {
        let q: Vec<f64> = r[phase]["posture_rad"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect();
        let at = |n: &str| q[names.iter().position(|x| *x == n).unwrap()];
        for (m, d, mul, off) in INSPIRE_MIMIC {
            let dev = (at(m) - (mul * at(d) + off)).abs();
            assert!(
                dev < 1e-3,
                "{g} {phase}: {m} {:.3} mrad off its coupling",
                dev * 1e3
            );
        }
    }
}

/// A MuJoCo worker serves one model after another (its Python's start is
/// paid once per thread of a run): a reused worker steps as a new one, to
/// the byte. The Python is spelled uniquely (`bin/../bin/python`), so the
/// first run starts a worker of its own, which the next two reuse; killed
/// while idle, it is replaced.
#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh runs it (CI)"]
fn mujoco_a_reused_worker_steps_as_a_new_one() {
    let py = std::env::var("HANDOPT_MUJOCO_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| repo().join("target/mujoco-venv/bin/python"));
    let bin = py.parent().unwrap();
    let unique = bin
        .join("..")
        .join(bin.file_name().unwrap())
        .join(py.file_name().unwrap());
    let unique = unique.to_str().unwrap();
    let hand = path("hands/anthropomorphic16.toml");
    let design = path("hands/designs/article_table4.toml");
    let run = |grasp: &str| {
        let args = [
            &hand[..],
            "--design",
            &design,
            "--grasp",
            grasp,
            "--python",
            unique,
            "--resist",
        ];
        let (code, doc, err) = sim_in("mujoco", &args);
        assert_eq!(code, 0, "{err}");
        doc
    };
    let first = run("oblique");
    let other = run("pinch");
    let again = run("oblique");
    assert_eq!(first, again);
    assert_ne!(first["results"], other["results"]);
    // An idle worker killed while it waits is replaced by a new one (found
    // by its command line in /proc; killed by the shell's builtin `kill`).
    let idle: Vec<String> = std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| {
            let pid = e.ok()?.file_name().into_string().ok()?;
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
            cmd.starts_with(format!("{unique}\0").as_bytes())
                .then_some(pid)
        })
        .collect();
    assert_eq!(idle.len(), 1, "one idle worker of {unique}: {idle:?}");
    let killed = std::process::Command::new("sh")
        .args(["-c", &format!("kill {}", idle[0])])
        .status()
        .unwrap();
    assert!(killed.success());
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert_eq!(run("oblique"), first);
}

/// The Table III design's pinch closing in MuJoCo wedges the side of the
/// ring finger's middle phalanx against the held sphere: a contact force
/// of thousands of newtons whose line passes through the ring joints' axes
/// (no tendon sets it), reported as locked; rapier's closing of the same
/// grasp has no locked contact, and no other closing of either design in
/// either engine has one; no held object touches the palm.
#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh runs it (CI)"]
fn mujoco_a_phalanx_wedged_against_the_held_object_is_reported_locked() {
    let hand = path("hands/anthropomorphic16.toml");
    for (engine, table) in [("rapier", 3), ("mujoco", 3), ("rapier", 4), ("mujoco", 4)] {
        let d = path(&format!("hands/designs/article_table{table}.toml"));
        let (code, doc, err) = sim_in(engine, &[&hand, "--design", &d]);
        assert_eq!(code, 0, "{err}");
        for r in doc["results"].as_array().unwrap() {
            let g = r["grasp"].as_str().unwrap();
            let locked = r["closing"]["locked_links"].as_array().unwrap();
            if (engine, table, g) == ("mujoco", 3, "pinch") {
                assert_eq!(locked, &vec![Value::from("ring_pip")], "{g}");
                let ring = r["closing"]["contacts"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|c| c["link"] == "ring_pip")
                    .unwrap();
                assert!(num(&ring["normal_force"]) > 100.0, "{ring}");
            } else {
                assert!(locked.is_empty(), "{engine} {g}: {locked:?}");
            }
            // Held, the object is fixed, as the palm is: no engine pairs
            // them (MuJoCo's twin is a mocap body, rapier's a fixed one).
            let palm = r["closing"]["contacts"]
                .as_array()
                .unwrap()
                .iter()
                .any(|c| c["link"] == "palm");
            assert!(!palm, "{engine} {g}: a held object touches the palm");
        }
    }
}
