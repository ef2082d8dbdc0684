//! The MJCF export (target ≤ 10 ms, negligible beside a closing): the bundled hand with the
//! power grasp's object and keyframe, and without a grasp. Run: `cargo
//! bench -p handopt-sim --bench mjcf`.

use criterion::{Criterion, criterion_group, criterion_main};
use handopt_core::Design;
use handopt_model::TomlHand;
use handopt_sim::SimOptions;
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let hand = TomlHand::load(&root.join("hands/anthropomorphic16.toml")).expect("hand");
    let (design, opts) = (Design::new(), SimOptions::default());
    let mut g = c.benchmark_group("mjcf_export");
    g.bench_function("a16_power", |b| {
        b.iter(|| {
            black_box(handopt_sim::mjcf::export(&hand, &design, Some("power"), &opts).expect("xml"))
        })
    });
    g.bench_function("a16_no_grasp", |b| {
        b.iter(|| black_box(handopt_sim::mjcf::export(&hand, &design, None, &opts).expect("xml")))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
