//! Q_eps (L1, expanding polytope), the full L1 hull (volume) and the L∞
//! wrench space, on contact sets like the reference's: 3 fingertips on a
//! sphere (24 wrenches), power grasps of 16 and 50 contacts on a cylinder
//! (128 and 400 wrenches).
//! Run: `cargo bench -p handopt-metrics --bench gws`.

use criterion::{Criterion, criterion_group, criterion_main};
use handopt_core::GraspSystem;
use handopt_metrics::gws;
use handopt_metrics::hull::Point;
use handopt_metrics::wrench::primitive_wrenches;
use handopt_model::ContactSet;
use handopt_model::spec::ContactsSpec;
use serde_json::json;

fn contacts(name: &str, cs: Vec<([f64; 3], [f64; 3])>, char_length: f64) -> GraspSystem {
    let doc = json!({
        "schema": "handopt-contacts/1",
        "contacts": cs.iter().map(|(p, n)| json!({"p": p, "n": n, "mu": 0.5})).collect::<Vec<_>>(),
        "num_edges": 8,
        "torque_ref": [0.0, 0.0, 0.0],
        "char_length": char_length,
    });
    let spec: ContactsSpec = serde_json::from_value(doc).expect("contact set");
    ContactSet::from_spec("bench", name, &spec)
        .expect("valid contact set")
        .grasp()
        .clone()
}

/// Three contacts 120° apart on the equator of a 4 cm sphere.
fn sphere3() -> GraspSystem {
    let cs = (0..3)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 3.0;
            let (c, s) = (a.cos(), a.sin());
            ([0.04 * c, 0.04 * s, 0.0], [-c, -s, 0.0])
        })
        .collect();
    contacts("sphere3", cs, 0.04)
}

/// n contacts wrapped around a 3 cm cylinder (axis z, 12 cm long): rings of
/// contacts at several heights plus a thumb row opposite.
fn cylinder(n: usize) -> GraspSystem {
    let cs = (0..n)
        .map(|i| {
            let a = 0.35 + 4.6 * (i % 7) as f64 / 6.0 + 0.05 * (i / 7) as f64;
            let z = -0.05 + 0.1 * ((i * 37) % n) as f64 / n as f64;
            let (c, s) = (a.cos(), a.sin());
            ([0.03 * c, 0.03 * s, z], [-c, -s, 0.0])
        })
        .collect();
    contacts(&format!("cylinder{n}"), cs, 0.067)
}

fn points(g: &GraspSystem) -> Vec<Point> {
    let w = primitive_wrenches(g, &g.params).expect("valid parameters");
    (0..w.nrows())
        .map(|i| std::array::from_fn(|k| w[(i, k)]))
        .collect()
}

fn bench(c: &mut Criterion) {
    let sets = [(24, sphere3()), (128, cylinder(16)), (400, cylinder(50))];
    let mut q = c.benchmark_group("q_eps_l1");
    for (n, cs) in &sets {
        let pts = points(cs);
        assert_eq!(pts.len(), *n);
        let r = gws::evaluate_points(&pts, false);
        assert!(r.q_eps > 0.0, "{n}: not force closure");
        q.bench_function(format!("{n}"), |b| {
            b.iter(|| gws::evaluate_points(&pts, false))
        });
    }
    q.finish();
    let mut v = c.benchmark_group("gws_volume_l1");
    v.sample_size(10);
    for (n, cs) in &sets {
        let pts = points(cs);
        v.bench_function(format!("{n}"), |b| {
            b.iter(|| gws::evaluate_points(&pts, true))
        });
    }
    v.finish();
    let mut l = c.benchmark_group("q_eps_linf");
    l.sample_size(10);
    for k in [2usize, 3, 4] {
        let g = cylinder(k);
        let w = primitive_wrenches(&g, &g.params).expect("valid parameters");
        l.bench_function(format!("{k}_contacts"), |b| {
            b.iter(|| gws::evaluate_points(&gws::linf_points(&w, k).unwrap(), false))
        });
    }
    l.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
