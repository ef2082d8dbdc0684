//! Primitive wrenches, rank and force closure against the independent
//! implementation in `tests/reference/qeps/` (its suggested tolerances).

use handopt_core::{MetricStatus, QualityMetric};
use handopt_metrics::gws;
use handopt_metrics::wrench::{ForceClosure, primitive_wrenches};
use handopt_model::spec::ContactsSpec;
use handopt_model::{ContactSet, SingleGrasp};
use handopt_tests::*;
use serde_json::Value;

fn cases() -> Vec<Value> {
    let mut out = Vec::new();
    for f in ["structured.json", "degenerate.json"] {
        let path = reference_dir().join("qeps").join(f);
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        out.extend(v["cases"].as_array().unwrap().iter().cloned());
    }
    out
}

fn contact_set(case: &Value) -> SingleGrasp {
    let mut inputs = case["inputs"].clone();
    inputs["schema"] = Value::from("handopt-contacts/1");
    inputs.as_object_mut().unwrap().remove("torque_scale");
    let spec: ContactsSpec =
        serde_json::from_value(inputs).expect("reference inputs are a contact set");
    ContactSet::from_spec("reference", case["id"].as_str().unwrap(), &spec).unwrap()
}

#[test]
fn primitive_wrenches_follow_the_reference_conventions() {
    for case in cases() {
        let id = case["id"].as_str().unwrap();
        let cs = contact_set(&case);
        let w = primitive_wrenches(cs.grasp(), &cs.grasp().params).unwrap();
        let want = case["wrenches"].as_array().unwrap();
        assert_eq!(w.nrows(), want.len(), "{id}: number of wrenches");
        for (i, row) in want.iter().enumerate() {
            for k in 0..6 {
                let x = row[k].as_f64().unwrap();
                assert!(
                    (w[(i, k)] - x).abs() <= 1e-12 * (1.0 + x.abs()),
                    "{id}: wrench {i}[{k}] {} vs {x}",
                    w[(i, k)]
                );
            }
        }
    }
}

#[test]
fn rank_and_force_closure_match_the_reference() {
    for case in cases() {
        let id = case["id"].as_str().unwrap();
        let cs = contact_set(&case);
        let mv = ForceClosure
            .evaluate(cs.grasp(), &cs.grasp().params)
            .unwrap();
        let e = &case["expected"];
        assert_eq!(
            mv.details["rank"].as_u64().unwrap(),
            e["rank"].as_u64().unwrap(),
            "{id}: rank"
        );
        let fc = e["force_closure"].as_bool().unwrap();
        assert_eq!(
            mv.value == 1.0,
            fc,
            "{id}: force closure ({:?})",
            mv.details.get("min_weight")
        );
        if let (Some(s), Some(want)) = (
            mv.details.get("min_weight").and_then(|v| v.as_f64()),
            e["min_weight"].as_f64(),
        ) {
            assert!(
                (s - want).abs() <= 1e-7 * want.abs().max(1e-2),
                "{id}: min weight {s} vs {want}"
            );
        }
        if e["l1"]["status"] == "low_rank" {
            assert_eq!(mv.status, MetricStatus::LowRank, "{id}");
        }
    }
}

#[test]
fn eval_reads_contact_set_files() {
    let case = cases()
        .into_iter()
        .find(|c| c["id"] == "sphere_3_equator")
        .unwrap();
    let mut doc = case["inputs"].clone();
    doc["schema"] = Value::from("handopt-contacts/1");
    doc.as_object_mut().unwrap().remove("torque_scale");
    let dir = temp_dir("contacts-eval");
    let path = dir.join("sphere3.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let (code, out, err) = cli(&[
        "eval",
        path.to_str().unwrap(),
        "--metric",
        "force_closure",
        "--set",
        "mu=0.0",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    // Frictionless point contacts on an equator cannot resist torque about the axis.
    assert_eq!(v["results"][0]["value"], 0.0);
    let (code, out, _) = cli(&[
        "eval",
        path.to_str().unwrap(),
        "--metric",
        "force_closure",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["results"][0]["value"], 1.0);
    assert_eq!(v["results"][0]["details"]["rank"], 6);
}

fn close(a: f64, b: f64, abs: f64, rel: f64) -> bool {
    (a - b).abs() <= abs.max(rel * b.abs())
}

/// Q_eps, the signed margin, the volume and the statuses of the L1 wrench
/// space, against the reference hull (scipy/Qhull) at its suggested
/// tolerances.
#[test]
fn l1_q_eps_and_volume_match_the_reference() {
    for case in cases() {
        let id = case["id"].as_str().unwrap();
        let cs = contact_set(&case);
        let g = cs.grasp();
        let e = &case["expected"]["l1"];
        let q = gws::evaluate(g, &g.params, false).unwrap();
        let v = gws::evaluate(g, &g.params, true).unwrap();
        let want_status = e["status"].as_str().unwrap();
        assert_eq!(q.status.as_str(), want_status, "{id}: status");
        assert_eq!(v.status.as_str(), want_status, "{id}: status (full hull)");
        let (qe, qs, vol) = (
            e["q_eps"].as_f64().unwrap(),
            e["q_signed"].as_f64().unwrap(),
            e["volume"].as_f64().unwrap(),
        );
        for r in [&q, &v] {
            assert!(
                close(r.q_eps, qe, 1e-9, 1e-7),
                "{id}: Q_eps {} vs {qe} ({})",
                r.q_eps,
                r.method
            );
            assert!(
                close(r.q_signed, qs, 1e-9, 1e-7),
                "{id}: q_signed {} vs {qs} ({})",
                r.q_signed,
                r.method
            );
        }
        let got = v.volume.unwrap();
        assert!(close(got, vol, 0.0, 1e-6), "{id}: volume {got} vs {vol}");
        // Qhull merges coplanar facets; handopt's triangulated hull may keep a
        // point lying inside a facet as a vertex, so it can only count more.
        if let Some(nv) = e["num_vertices"].as_u64() {
            assert!(
                v.num_vertices.unwrap() >= nv as usize,
                "{id}: hull vertices {:?} < {nv}",
                v.num_vertices
            );
        }
    }
}

/// The L∞ wrench space where the reference built it.
#[test]
fn linf_q_eps_and_volume_match_the_reference() {
    let mut checked = 0;
    for case in cases() {
        let id = case["id"].as_str().unwrap();
        let e = &case["expected"]["linf"];
        let status = e["status"].as_str().unwrap();
        if status == "skipped" {
            continue;
        }
        let cs = contact_set(&case);
        let mut p = cs.grasp().params.clone();
        p.set("gws", "linf", &handopt_metrics::keys::GWS_KEYS)
            .unwrap();
        let r = gws::evaluate(cs.grasp(), &p, true).unwrap();
        let q = gws::evaluate(cs.grasp(), &p, false).unwrap();
        // The reference's `ok_Q12` is Qhull retried with option Q12: a plain `ok` here.
        let want = if status.starts_with("ok") {
            "ok"
        } else {
            status
        };
        assert_eq!(r.status.as_str(), want, "{id}");
        let qs = e["q_signed"].as_f64().unwrap();
        assert!(
            close(r.q_signed, qs, 1e-9, 1e-7),
            "{id}: L∞ q_signed {} vs {qs}",
            r.q_signed
        );
        assert!(
            close(q.q_eps, qs.max(0.0), 1e-9, 1e-7),
            "{id}: L∞ Q_eps {} vs {qs}",
            q.q_eps
        );
        let vol = e["volume"].as_f64().unwrap();
        assert!(
            close(r.volume.unwrap(), vol, 0.0, 1e-6),
            "{id}: L∞ volume {:?} vs {vol}",
            r.volume
        );
        checked += 1;
    }
    assert!(checked >= 8, "only {checked} L∞ cases");
}

fn case(id: &str) -> Value {
    cases().into_iter().find(|c| c["id"] == id).unwrap()
}

/// Translating the whole grasp, or rotating it about the x axis (which keeps
/// the reference tangent convention covariant when every |n_x| ≤ 0.9),
/// leaves Q_eps, the signed margin and the volume unchanged.
#[test]
fn q_eps_is_invariant_under_rigid_motion() {
    use nalgebra::{Rotation3, Vector3};
    let cs = contact_set(&case("sphere_4_tetra"));
    let g0 = cs.grasp().clone();
    let base = gws::evaluate(&g0, &g0.params, true).unwrap();
    let rot = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.7);
    let shift = Vector3::new(0.3, -0.1, 0.25);
    assert!(g0.contacts.iter().all(|c| c.normal.x.abs() <= 0.9));
    let g = moved(&g0, rot.matrix(), &shift);
    let moved = gws::evaluate(&g, &g.params, true).unwrap();
    assert!(
        close(moved.q_eps, base.q_eps, 1e-12, 1e-12),
        "{} vs {}",
        moved.q_eps,
        base.q_eps
    );
    assert!(close(
        moved.volume.unwrap(),
        base.volume.unwrap(),
        0.0,
        1e-10
    ));
    // L∞ on three of the contacts (four would take seconds).
    let mut p = g0.params.clone();
    p.set("gws", "linf", &handopt_metrics::keys::GWS_KEYS)
        .unwrap();
    let (g03, g3) = (first_contacts(&g0, 3), first_contacts(&g, 3));
    let a = gws::evaluate(&g03, &p, false).unwrap();
    let b = gws::evaluate(&g3, &p, false).unwrap();
    assert!(
        close(a.q_signed, b.q_signed, 1e-11, 1e-11),
        "L∞ {} vs {}",
        a.q_signed,
        b.q_signed
    );
}

/// conv(W) ⊆ conv(W ∪ W'): adding a contact never lowers Q_eps (L1 or L∞).
#[test]
fn adding_a_contact_never_lowers_q_eps() {
    let full = contact_set(&case("cylinder_power_16")).grasp().clone();
    let mut last = 0.0;
    let mut closed = 0;
    for n in 1..=full.contacts.len() {
        let g = first_contacts(&full, n);
        let r = gws::evaluate(&g, &g.params, false).unwrap();
        assert!(
            r.q_eps >= last - 1e-12,
            "{n} contacts: Q_eps {} < {last}",
            r.q_eps
        );
        if r.q_eps > 0.0 {
            closed += 1;
        }
        last = r.q_eps;
    }
    assert!(closed >= 3, "force closure reached too late ({closed})");
    let sphere = contact_set(&case("sphere_4_thumb_below")).grasp().clone();
    let mut p = sphere.params.clone();
    p.set("gws", "linf", &handopt_metrics::keys::GWS_KEYS)
        .unwrap();
    let three = first_contacts(&sphere, 3);
    let q3 = gws::evaluate(&three, &p, false).unwrap().q_signed;
    let q4 = gws::evaluate(&sphere, &p, false).unwrap().q_signed;
    assert!(q4 >= q3, "L∞: 4 contacts {q4} < 3 contacts {q3}");
}

#[test]
fn linf_refuses_large_grasps_with_a_reason() {
    let g = contact_set(&case("box_6_offset")).grasp().clone();
    let mut p = g.params.clone();
    p.set("gws", "linf", &handopt_metrics::keys::GWS_KEYS)
        .unwrap();
    let mv = gws::QEps.evaluate(&g, &p).unwrap();
    assert_eq!(mv.status, MetricStatus::Refused);
    assert_eq!(mv.value, 0.0);
    let why = mv.details["reason"].as_str().unwrap();
    assert!(
        why.contains("6 contacts") && why.contains("gws=l1"),
        "{why}"
    );
}

/// `p` with the soft-finger model of torsional friction `gamma` (m).
fn soft(p: &handopt_core::MetricParams, gamma: f64) -> handopt_core::MetricParams {
    let keys = &handopt_metrics::keys::GWS_KEYS;
    let mut p = p.clone();
    p.set("contact_model", "soft_finger", keys).unwrap();
    p.set("torsional_friction", &gamma.to_string(), keys)
        .unwrap();
    p
}

/// Soft fingers (docs/metrics.md, "The contact model"): each edge of a
/// hard finger's cone becomes two wrenches with ±γ n about the normal; two
/// antipodal soft fingers are in force closure where two hard ones cannot
/// resist a twist about their line (the classic result); the soft wrench
/// space contains the hard one, so Q_eps never falls and grows with γ.
#[test]
fn soft_fingers_add_the_moment_about_the_normal() {
    let pinch = contact_set(&case("sphere_2_pinch")).grasp().clone();
    let hard = ForceClosure.evaluate(&pinch, &pinch.params).unwrap();
    assert_eq!((hard.value, hard.status), (0.0, MetricStatus::LowRank));
    let p = soft(&pinch.params, 0.005);
    let fc = ForceClosure.evaluate(&pinch, &p).unwrap();
    assert_eq!((fc.value, fc.status), (1.0, MetricStatus::Ok), "{fc:?}");
    // The wrenches: 2m per contact, a pair differing by 2γn/ρ in torque
    // and equal in force.
    let (wh, ws) = (
        primitive_wrenches(&pinch, &pinch.params).unwrap(),
        primitive_wrenches(&pinch, &p).unwrap(),
    );
    assert_eq!(ws.nrows(), 2 * wh.nrows());
    let rho = pinch.torque_scale;
    for (i, c) in pinch.contacts.iter().enumerate() {
        for j in 0..8 {
            let (h, a, b) = (i * 8 + j, i * 16 + 2 * j, i * 16 + 2 * j + 1);
            for k in 0..3 {
                assert_eq!(ws[(a, k)], wh[(h, k)]);
                assert!(
                    (ws[(a, 3 + k)] - wh[(h, 3 + k)] - 0.005 * c.normal[k] / rho).abs() < 1e-15
                );
                assert!(
                    (ws[(b, 3 + k)] - wh[(h, 3 + k)] + 0.005 * c.normal[k] / rho).abs() < 1e-15
                );
            }
        }
    }
    let g = contact_set(&case("sphere_4_tetra")).grasp().clone();
    let q = |p: &handopt_core::MetricParams| gws::evaluate(&g, p, true).unwrap();
    let (q0, q1, q2) = (
        q(&g.params),
        q(&soft(&g.params, 0.002)),
        q(&soft(&g.params, 0.01)),
    );
    assert!(
        q0.q_eps > 0.0 && q1.q_eps >= q0.q_eps && q2.q_eps > q1.q_eps,
        "{q0:?} {q1:?} {q2:?}"
    );
    assert!(q2.volume.unwrap() > q1.volume.unwrap() && q1.volume.unwrap() > q0.volume.unwrap());
    // γ → 0: the hard finger's value.
    let q_tiny = q(&soft(&g.params, 1e-12));
    assert!((q_tiny.q_eps - q0.q_eps).abs() < 1e-9, "{q_tiny:?} {q0:?}");
}

/// PCR and PGR (and the measures of the hard-finger compliant model) are
/// defined for hard fingers only: a soft-finger grasp is `refused` with the
/// reason, never scored as hard (the other metrics of the same evaluation
/// still run); a torsional friction given to hard fingers is refused (it
/// would be ignored).
#[test]
fn hard_finger_measures_refuse_a_soft_finger_by_name() {
    use handopt_metrics::robustness::{Pcr, Pgr};
    let g = contact_set(&case("sphere_4_tetra")).grasp().clone();
    let p = soft(&g.params, 0.005);
    for m in [&Pcr::default() as &dyn QualityMetric, &Pgr] {
        let v = m.evaluate(&g, &p).unwrap();
        let why = v.reason().unwrap_or_default();
        assert_eq!((v.value, v.status), (0.0, MetricStatus::Refused), "{why}");
        assert!(
            why.contains(m.id()) && why.contains("hard-finger") && why.contains("soft_finger"),
            "{why}"
        );
    }
    let mut bad = g.params.clone();
    bad.set(
        "torsional_friction",
        "0.004",
        &handopt_metrics::keys::GWS_KEYS,
    )
    .unwrap();
    let e = gws::evaluate(&g, &bad, false).unwrap_err().to_string();
    assert!(
        e.contains("torsional_friction") && e.contains("hard"),
        "{e}"
    );
    for bad in ["0", "-1", "0.2", "nan", "soft"] {
        let mut p = g.params.clone();
        assert!(
            p.set("torsional_friction", bad, &handopt_metrics::keys::GWS_KEYS)
                .is_err(),
            "{bad}"
        );
    }
    // The same refusal from a hand file, at its key.
    let dir = temp_dir("hard-torsion");
    let hand = dir.join("box.toml");
    std::fs::write(
        &hand,
        std::fs::read_to_string(repo().join("tests/fixtures/two_finger_box.toml"))
            .unwrap()
            .replace(
                "params = { mu = 0.0 }",
                "params = { mu = 0.5, torsional_friction_m = 0.004 }",
            ),
    )
    .unwrap();
    let (code, _, err) = cli(&["eval", hand.to_str().unwrap(), "--metric", "q_eps"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(
            "pinch.params.torsional_friction_m: no torsional friction for hard-finger contacts"
        ),
        "{err}"
    );
    let mut p = g.params.clone();
    let e = p
        .set("contact_model", "soft", &handopt_metrics::keys::GWS_KEYS)
        .unwrap_err()
        .to_string();
    assert!(e.contains("hard_finger or soft_finger"), "{e}");
}

/// A soft finger's γ is in metres whatever the grasp's length unit: the
/// same grasp given in millimetres has the same Q_eps and wrench-space
/// volume (torques over the torque scale are unit-free).
#[test]
fn soft_finger_wrench_spaces_do_not_depend_on_the_length_unit() {
    let g = contact_set(&case("sphere_4_tetra")).grasp().clone();
    let p = soft(&g.params, 0.005);
    let mut parts = g.clone().into_parts();
    for c in &mut parts.contacts {
        c.point *= 1000.0;
    }
    parts.object_center *= 1000.0;
    parts.torque_scale *= 1000.0;
    parts.g.rows_mut(3, 3).scale_mut(1000.0);
    parts.length_unit = handopt_core::LengthUnit::Mm;
    let mm = handopt_core::GraspSystem::new(parts).unwrap();
    let (a, b) = (
        gws::evaluate(&g, &p, true).unwrap(),
        gws::evaluate(&mm, &p, true).unwrap(),
    );
    assert!(
        a.q_eps > 0.0 && (a.q_eps - b.q_eps).abs() < 1e-12,
        "{a:?} {b:?}"
    );
    let (va, vb) = (a.volume.unwrap(), b.volume.unwrap());
    assert!((va - vb).abs() < 1e-9 * va, "{va} {vb}");
}
