//! `pcr_margin` (Appendix B): the SOCP optimum against the PCR minimiser and
//! against its own certificate.

use handopt_core::{GraspSystem, MetricParams, QualityMetric};
use handopt_metrics::margin::PcrMargin;
use handopt_metrics::robustness::pcr;
use handopt_model::LinearGrasp;
use handopt_tests::*;
use nalgebra::{DVector, Vector3};

/// min over contacts and constraints of the Euclidean distance to the boundary.
fn min_distance(g: &GraspSystem, l: &DVector<f64>, p: &MetricParams) -> f64 {
    g.contacts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let li = Vector3::new(l[3 * i], l[3 * i + 1], l[3 * i + 2]);
            let ln = li.dot(&c.normal);
            let lt = (li - c.normal * ln).norm();
            let df = (p.mu * ln - lt) / (1.0 + p.mu * p.mu).sqrt();
            df.min(ln - p.fmin).min(p.fmax - li.norm())
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn margin_is_the_best_internal_force_and_agrees_with_pcr_feasibility() {
    let dir = temp_dir("margin");
    for name in CASES {
        let case = load_case(name);
        let path = dir.join(format!("{name}.json"));
        std::fs::write(&path, linear_grasp_json(&case).to_string()).unwrap();
        let g = LinearGrasp::load(&path).unwrap().grasp().clone();
        let p = g.params.clone();
        let mv = PcrMargin.evaluate(&g, &p).unwrap();
        let d = mv.details["margin_n"].as_f64().unwrap();
        let lambda: Vec<f64> = mv.details["lambda"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let lambda = DVector::from_vec(lambda);
        // Its own forces reach the margin it claims ...
        assert!(
            (min_distance(&g, &lambda, &p) - d).abs() <= 1e-6 * d.abs().max(1.0),
            "{name}: certificate"
        );
        // ... and no worse than PCR's minimiser, another internal force.
        let (min, _) = pcr(&g, &p, handopt_metrics::keys::MODE.get(&p).unwrap()).unwrap();
        let d_pcr = min_distance(&g, &min.lambda, &p);
        assert!(
            d >= d_pcr - 1e-7,
            "{name}: margin {d} < PCR forces' {d_pcr}"
        );
        // Feasible (positive margin) exactly when PCR finds every constraint kept.
        let pcr_ok = 1.0 / min.v > 1e-6;
        assert_eq!(d > 0.0, pcr_ok, "{name}: margin {d}, PCR {}", 1.0 / min.v);
        assert_eq!(
            mv.status.as_str(),
            if d > 0.0 { "ok" } else { "infeasible" }
        );
        if d > 0.0 {
            assert!(mv.value > 0.0);
        } else {
            assert_eq!(mv.value, 0.0);
        }
    }
}
