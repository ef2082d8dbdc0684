//! The general kinematic tree against the DH chain product, and the cost of
//! a 20-joint URDF hand. Run: `cargo bench -p handopt-model --bench kinematics`.
//!
//! - `gj/dh_product`: frames by the DH chain product (kinematics.rs) and J
//!   of every contact of paradigmatic20's grasps, column by column;
//!   `gj/tree`: the same through the tree (`Body::frames`, `jacobian_into`),
//!   the path every hand takes. Both then form G the same way.
//! - `urdf20/tree_from_parsed`: the tree of paradigmatic20 exported to URDF,
//!   checked from the parsed document (`urdf::from_robot`);
//!   `urdf20/grasp_systems`: every grasp system of that URDF hand (4 grasps);
//!   `urdf20/load_file`: the whole load, reading and parsing the XML included.
//! - `mjcf20/load_file`: paradigmatic20 as MJCF (`tests/fixtures/mjcf/`,
//!   written by `handopt hand export --mjcf`), read, parsed and built into
//!   its tree (`mjcf::load`; the target ≤ 5 ms, so that an MJCF hand loads as fast as a TOML one).

use criterion::{Criterion, criterion_group, criterion_main};
use handopt_core::{Design, GraspSystem, HandModel};
use handopt_model::TomlHand;
use handopt_model::kinematics::Dh;
use handopt_model::kinematics::{chain_frames, point_jacobian};
use nalgebra::{DMatrix, Matrix4};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dh = TomlHand::load(&root.join("hands/paradigmatic20.toml")).expect("hand");
    let grasps = dh.grasps();
    let design = Design::new();
    let systems: Vec<GraspSystem> = grasps
        .iter()
        .map(|g| dh.grasp_system(g, &design).expect("grasp"))
        .collect();
    let postures: Vec<Vec<f64>> = dh
        .spec
        .grasps
        .iter()
        .map(|g| dh.body.posture(&g.posture_rad))
        .collect();
    // Each contact: (finger, link in finger, offset of the finger's joints).
    let mut off = 0;
    let mut where_: std::collections::BTreeMap<String, (usize, usize, usize)> = Default::default();
    for (fi, f) in dh.spec.fingers.iter().enumerate() {
        for (k, j) in f.joints.iter().enumerate() {
            where_.insert(j.name.clone(), (fi, k, off));
        }
        off += f.joints.len();
    }
    let fingers: Vec<(Matrix4<f64>, Vec<Dh>)> = dh
        .spec
        .fingers
        .iter()
        .map(|f| (f.base(), f.dh_rows()))
        .collect();
    let nq = dh.body.joints.len();
    let mut g = c.benchmark_group("gj");
    g.bench_function("dh_product", |b| {
        b.iter(|| {
            for ((gs, q), spec) in systems.iter().zip(&postures).zip(&dh.spec.grasps) {
                let mut off = 0;
                let frames: Vec<_> = fingers
                    .iter()
                    .map(|(base, rows)| {
                        let f = chain_frames(base, rows, &q[off..off + rows.len()]);
                        off += rows.len();
                        f
                    })
                    .collect();
                let mut jac = DMatrix::zeros(3 * gs.contacts.len(), nq);
                for (ci, (c, cs)) in gs.contacts.iter().zip(&spec.contacts).enumerate() {
                    let Some(&(fi, k, o)) = cs.link.as_ref().and_then(|l| where_.get(l)) else {
                        continue;
                    };
                    for (col, v) in point_jacobian(&frames[fi], k, &c.point).iter().enumerate() {
                        jac.fixed_view_mut::<3, 1>(3 * ci, o + col).copy_from(v);
                    }
                }
                black_box(GraspSystem::grasp_matrix(&gs.contacts, &gs.object_center));
                black_box(jac);
            }
        })
    });
    // Each contact's link in the tree, looked up once like the DH side's.
    let links: std::collections::BTreeMap<String, usize> = dh
        .body
        .tree
        .joints
        .iter()
        .map(|j| (j.name.clone(), j.child))
        .collect();
    g.bench_function("tree", |b| {
        b.iter(|| {
            for ((gs, q), spec) in systems.iter().zip(&postures).zip(&dh.spec.grasps) {
                let frames = dh.body.frames(q);
                let mut jac = DMatrix::zeros(3 * gs.contacts.len(), nq);
                for (ci, (c, cs)) in gs.contacts.iter().zip(&spec.contacts).enumerate() {
                    let Some(&link) = cs.link.as_ref().and_then(|l| links.get(l)) else {
                        continue;
                    };
                    dh.body
                        .jacobian_into(&frames, link, &c.point, 3 * ci, &mut jac);
                }
                black_box(GraspSystem::grasp_matrix(&gs.contacts, &gs.object_center));
                black_box(jac);
            }
        })
    });
    g.bench_function("frames_dh", |b| {
        b.iter(|| {
            for q in &postures {
                let mut off = 0;
                for (base, rows) in &fingers {
                    black_box(chain_frames(base, rows, &q[off..off + rows.len()]));
                    off += rows.len();
                }
            }
        })
    });
    g.bench_function("frames_tree", |b| {
        b.iter(|| {
            for q in &postures {
                black_box(dh.body.frames(q));
            }
        })
    });
    g.finish();

    let dir = std::env::temp_dir().join(format!("handopt-bench-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (urdf, spec) = dh.to_urdf("hand.urdf");
    std::fs::write(dir.join("hand.urdf"), &urdf).expect("write");
    let file = dir.join("hand.toml");
    std::fs::write(&file, toml::to_string(&spec).expect("toml")).expect("write");
    let hand = TomlHand::load(&file).expect("URDF hand");
    let robot = handopt_model::urdf::parse(&urdf).expect("parse");
    let mut g = c.benchmark_group("urdf20");
    g.bench_function("tree_from_parsed", |b| {
        b.iter(|| black_box(handopt_model::urdf::from_robot("hand.urdf", &robot).expect("tree")))
    });
    g.bench_function("grasp_systems", |b| {
        b.iter(|| {
            for gr in &grasps {
                black_box(hand.grasp_system(gr, &design).expect("grasp"));
            }
        })
    });
    g.bench_function("load_file", |b| {
        b.iter(|| black_box(TomlHand::load(&file).expect("load")))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
    let mjcf = root.join("tests/fixtures/mjcf/paradigmatic20.xml");
    let mut g = c.benchmark_group("mjcf20");
    g.bench_function("load_file", |b| {
        b.iter(|| black_box(handopt_model::mjcf::load(&mjcf).expect("mjcf")))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
