//! The cost of scripting and the gain of parallel batches, on the article's
//! step 1 (`scripts/article_step1.rhai`).
//! Run: `cargo bench -p handopt-cli --bench study`.
//!
//! - `objective/native` computes the five grasps' `pgr_margin` and their CV
//!   in Rust; `objective/scripted` calls the script's objective for the same
//!   design. The difference is the Rhai overhead per evaluation.
//! - `batch/threads_1` and `batch/threads_2` evaluate the same 16 designs
//!   through the runner on one and two threads.

use criterion::{Criterion, criterion_group, criterion_main};
use handopt_cli::builtin_registry;
use handopt_core::{Design, DesignSpace, Optimiser, Point, Told};
use handopt_optim::runner::{RunOptions, run};
use handopt_script::Script;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const GRASPS: [&str; 5] = ["power", "cylindrical", "precision", "pinch", "oblique"];

/// Replays a fixed list of designs, one batch.
struct Fixed(Vec<Vec<f64>>, bool);
impl Optimiser for Fixed {
    fn name(&self) -> &str {
        "fixed"
    }
    fn ask(&mut self, _: &DesignSpace) -> Vec<Vec<f64>> {
        if self.1 {
            return Vec::new();
        }
        self.1 = true;
        self.0.clone()
    }
    fn tell(&mut self, _: &[Told]) {}
    fn best(&self) -> Option<Point> {
        None
    }
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let registry = Arc::new(builtin_registry());
    let (script, study) =
        Script::load(&root.join("scripts/article_step1.rhai"), registry.clone()).expect("script");
    let hand = registry
        .load_hand(&root.join("hands/anthropomorphic16.toml"))
        .expect("hand");
    let metric = registry
        .metric("pgr_margin")
        .expect("metric")
        .metric
        .clone();
    let mut base = vec![7.0; 16];
    base[15] = 0.075;
    let x: Vec<f64> = study.space.project(&base);
    let design = study.space.design(&x);
    let hand_design = |d: &Design| {
        let mut h = Design::new();
        for (k, v) in &d.0 {
            match k.strip_suffix("_mm") {
                Some(base) => h = h.with(format!("{base}_m"), v / 1000.0),
                None => h = h.with(k.clone(), *v),
            }
        }
        h
    };
    let native = |d: &Design| -> f64 {
        let hd = hand_design(d);
        let v: Vec<f64> = GRASPS
            .iter()
            .map(|g| {
                let gs = hand.grasp_system(g, &hd).unwrap();
                metric.evaluate(&gs, &gs.params).unwrap().value
            })
            .collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt() / m
    };
    // Warm the per-geometry bounds and check both paths agree.
    let scripted = script.score(&study, &design).expect("score").values[0];
    assert!((native(&design) - scripted).abs() < 1e-12);
    let mut g = c.benchmark_group("objective");
    g.sample_size(30);
    g.bench_function("scripted", |b| {
        b.iter(|| script.score(&study, &design).unwrap())
    });
    g.bench_function("native", |b| b.iter(|| native(&design)));
    g.finish();
    // The same comparison on a cheap objective (PCR of one grasp, tens of µs),
    // where the script's own work is visible.
    let (quick, qstudy) = Script::load(
        &root.join("tests/fixtures/quick_study.rhai"),
        registry.clone(),
    )
    .expect("quick study");
    let pcr = registry.metric("pcr").expect("pcr").metric.clone();
    let qx = qstudy.space.project(&[7.0, 7.0, 7.0, 0.075]);
    let qd = qstudy.space.design(&qx);
    let qnative = |d: &Design| -> f64 {
        let gs = hand.grasp_system("precision", &hand_design(d)).unwrap();
        -pcr.evaluate(&gs, &gs.params).unwrap().value
    };
    assert!((quick.score(&qstudy, &qd).unwrap().values[0] - qnative(&qd)).abs() < 1e-12);
    let mut g = c.benchmark_group("cheap_objective");
    g.bench_function("scripted", |b| {
        b.iter(|| quick.score(&qstudy, &qd).unwrap())
    });
    g.bench_function("native", |b| b.iter(|| qnative(&qd)));
    g.finish();
    // 16 distinct designs around the base.
    let designs: Vec<Vec<f64>> = (0..16)
        .map(|k| {
            let mut y = x.clone();
            y[k % 15] = 5.0 + (k % 5) as f64;
            y[15] = 0.05 + 0.003 * k as f64;
            y
        })
        .collect();
    let objective = |d: &Design| {
        script
            .score(&study, d)
            .map(|s| handopt_optim::runner::Scored::from(s.values))
            .map_err(|e| e.message)
    };
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    for threads in [1, 2] {
        g.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| {
                let mut opt = Fixed(designs.clone(), false);
                let opts = RunOptions {
                    budget: 16,
                    threads,
                    max_idle_batches: 1,
                };
                run(
                    &mut opt,
                    &study.space,
                    &objective,
                    &opts,
                    &[],
                    &AtomicBool::new(false),
                    &mut |_| {},
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
