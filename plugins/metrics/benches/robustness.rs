//! PCR and exact PGR on SynGrasp's paradigmatic hand at the reference posture
//! (3 synergies), with 3 to 12 contacts built from the hand file.
//! Run: `cargo bench -p handopt-metrics --bench robustness`.

use criterion::{Criterion, criterion_group, criterion_main};
use handopt_core::{Design, GraspSystem, HandModel, QualityMetric};
use handopt_metrics::robustness::{Mode, Pgr, pcr};
use handopt_model::TomlHand;
use handopt_model::spec::{ContactSpec, HandSpec};
use std::path::Path;

/// Contacts added in this order: five fingertips, then middle and proximal phalanges.
const LINKS: &[(&str, f64)] = &[
    ("thumb_4", 0.5),
    ("index_4", 0.5),
    ("middle_4", 0.5),
    ("ring_4", 0.5),
    ("little_4", 0.5),
    ("index_3", 0.5),
    ("middle_3", 0.5),
    ("ring_3", 0.5),
    ("little_3", 0.5),
    ("thumb_3", 0.5),
    ("index_2", 0.5),
    ("middle_2", 0.5),
];

/// The paradigmatic hand's `tips5` grasp with its first `n` contacts from [`LINKS`].
pub fn grasp(n: usize) -> GraspSystem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../hands/paradigmatic20.toml");
    let mut spec = HandSpec::load(&path).expect("bundled hand");
    let mut g = spec
        .grasps
        .iter()
        .find(|g| g.name == "tips5")
        .expect("tips5")
        .clone();
    g.name = format!("c{n}");
    g.contacts = LINKS[..n]
        .iter()
        .map(|(l, at)| ContactSpec {
            link: Some(l.to_string()),
            at: Some(*at),
            offset_m: None,
            palm_point_m: None,
            point_m: None,
            normal: None,
        })
        .collect();
    spec.grasps = vec![g];
    let hand = TomlHand::from_spec(spec, "bench").expect("valid");
    hand.grasp_system(&format!("c{n}"), &Design::new())
        .expect("grasp")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("robustness");
    group.sample_size(10);
    for n in [3, 5, 6, 8, 10, 12] {
        let g = grasp(n);
        let p = g.params.clone();
        group.bench_function(format!("pcr/{n}"), |b| {
            b.iter(|| pcr(&g, &p, Mode::Consistent).unwrap())
        });
        group.bench_function(format!("analyse/{n}"), |b| b.iter(|| g.analyse().unwrap()));
        if n <= 10 {
            group.bench_function(format!("pgr_exact/{n}"), |b| {
                b.iter(|| Pgr.evaluate(&g, &p).unwrap())
            });
        }
    }
    group.finish();
    // 12 contacts (531,441 combinations): a few samples only.
    let mut slow = c.benchmark_group("robustness_slow");
    slow.sample_size(10)
        .measurement_time(std::time::Duration::from_secs(1));
    let g = grasp(12);
    let p = g.params.clone();
    slow.bench_function("pgr_exact/12", |b| b.iter(|| Pgr.evaluate(&g, &p).unwrap()));
    slow.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
