//! Primitive wrenches, rank and force closure against the independent
//! implementation in `../shared/reference/qeps/` (its suggested tolerances).

use handopt_core::QualityMetric;
use handopt_core::schema::ContactsSpec;
use handopt_metrics::wrench::{ForceClosure, primitive_wrenches};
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
        let w = primitive_wrenches(cs.grasp(), &cs.grasp().params);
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
            assert_eq!(mv.status, "low_rank", "{id}");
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
