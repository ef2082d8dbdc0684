//! Helpers shared by the integration tests: the reference cases vendored in
//! `tests/reference/` (SynGrasp in Octave, mm units; a copy of the project's
//! shared reference data, so a fresh clone tests on its own), converters from them
//! to handopt's hand spec and linearised-grasp format, and comparisons.

#![forbid(unsafe_code)]

use handopt_model::spec::{
    ContactSpec, FingerSpec, GraspParamsSpec, GraspSpec, HandSpec, JointSpec, Num, ObjectSpec,
    Posture, SynergySpec,
};
use nalgebra::DMatrix;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// The reference data: `$HANDOPT_REFERENCE` when set (to test against another
/// copy), else the copy vendored in `tests/reference/`.
pub fn reference_dir() -> PathBuf {
    let p = match std::env::var_os("HANDOPT_REFERENCE") {
        Some(p) => PathBuf::from(p),
        None => repo().join("tests/reference"),
    };
    assert!(
        p.join("README.md").is_file(),
        "reference data not found at {} (HANDOPT_REFERENCE must name a folder like tests/reference)",
        p.display()
    );
    p
}

/// The SynGrasp reference cases with a hand and contacts.
pub const CASES: &[&str] = &[
    "paradigmatic_3tips_syn3",
    "paradigmatic_4tips_syn4_load",
    "paradigmatic_5tips_syn3",
    "threefingered_tips_full",
    "underactuated1_tendon_S6",
    "underactuated1_6c_S3_springs",
];

/// Load a reference case.
pub fn load_case(name: &str) -> Value {
    let path = reference_dir().join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON")
}

/// A matrix stored as rows.
pub fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .expect("rows")
        .iter()
        .map(|r| match r {
            Value::Array(a) => a.iter().map(|x| x.as_f64().expect("number")).collect(),
            x => vec![x.as_f64().expect("number")],
        })
        .collect();
    let nc = rows.first().map_or(0, |r| r.len());
    DMatrix::from_fn(rows.len(), nc, |i, j| rows[i][j])
}

/// Numbers of a flat array.
pub fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// max |a − b| / max |b|.
pub fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape(), "shapes differ");
    let scale = b.amax().max(1e-300);
    (a - b).amax() / scale
}

fn diag(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows()).map(|i| m[(i, i)]).collect()
}

/// The reference case as a handopt hand spec (SI units): fingers, DH, posture,
/// contacts on link axes with SynGrasp's auto object, Kq, S, Kz and Kc.
pub fn hand_spec(case: &Value) -> HandSpec {
    let hand = &case["hand"];
    let m = &case["matrices"];
    let kq = diag(&mat(&m["Kq"]));
    let kc = mat(&m["Kc"])[(0, 0)];
    let mut fingers = Vec::new();
    let mut k = 0;
    for (fi, f) in hand["fingers"]
        .as_array()
        .expect("fingers")
        .iter()
        .enumerate()
    {
        let base = mat(&f["base"]);
        let base_m: Vec<Vec<f64>> = (0..4)
            .map(|i| {
                (0..4)
                    .map(|j| {
                        if j == 3 && i < 3 {
                            base[(i, j)] * 1e-3
                        } else {
                            base[(i, j)]
                        }
                    })
                    .collect()
            })
            .collect();
        let dh = mat(&f["DH_alpha_a_theta_d"]);
        let joints = (0..dh.nrows())
            .map(|ji| {
                let j = JointSpec {
                    name: format!("f{}_{}", fi + 1, ji + 1),
                    alpha_rad: dh[(ji, 0)],
                    a_m: dh[(ji, 1)] * 1e-3,
                    theta_offset_rad: 0.0,
                    d_m: dh[(ji, 3)] * 1e-3,
                    lower_rad: -7.0,
                    upper_rad: 7.0,
                    stiffness_nm_per_rad: Some(Num::Value(kq[k] * 1e-3)),
                    spring_nm_per_rad: None,
                    preload_rad: None,
                    preload_bounds_rad: None,
                    link_radius_m: 0.0,
                };
                k += 1;
                j
            })
            .collect();
        fingers.push(FingerSpec {
            name: format!("f{}", fi + 1),
            base_m,
            joints,
        });
    }
    let s = mat(&m["S"]);
    let kz = mat(&m["Kz"]) * 1e-3;
    let rows = |a: &DMatrix<f64>| handopt_core::linalg::to_rows(a);
    let c = &case["contacts"];
    let fing = vec_of(&c["finger"]);
    let link = vec_of(&c["link"]);
    let alpha = vec_of(&c["alpha_on_link"]);
    let contacts = (0..fing.len())
        .map(|i| ContactSpec {
            link: Some(format!("f{}_{}", fing[i] as usize, link[i] as usize)),
            at: Some(alpha[i]),
            offset_m: None,
            palm_point_m: None,
            point_m: None,
            normal: None,
        })
        .collect();
    let p = &case["params"];
    let w = vec_of(&p["w"]);
    let params = GraspParamsSpec {
        mu: p["mu"].as_f64(),
        fmin_n: p["fmin"].as_f64(),
        fmax_n: p["fmax"].as_f64(),
        epsilon: p["k_epsilon"].as_f64(),
        // Torque components N·mm → N·m.
        w: Some([w[0], w[1], w[2], w[3] * 1e-3, w[4] * 1e-3, w[5] * 1e-3]),
        contact_normal_n_per_m: Some(kc * 1e3),
        contact_tangential_n_per_m: Some(kc * 1e3),
        pgr_ks_n_per_m: p["pgr_contact_stiffness_ks"].as_f64().map(|x| x * 1e3),
        contact_tolerance_m: None,
        ..Default::default()
    };
    HandSpec {
        schema: handopt_model::spec::HAND_SCHEMA.into(),
        name: case["case"].as_str().unwrap_or("case").into(),
        description: String::new(),
        source: "reference case".into(),
        parameters: Default::default(),
        defaults: GraspParamsSpec::default(),
        fingers,
        urdf: None,
        mjcf: None,
        joints: Default::default(),
        drive_stiffness_nm_per_rad: None,
        synergies: Some(SynergySpec {
            matrix: rows(&s),
            stiffness: rows(&kz),
            active: None,
        }),
        tendons: vec![],
        actuators: vec![],
        palm_outline_m: vec![],
        grasps: vec![GraspSpec {
            name: "case".into(),
            description: String::new(),
            posture_rad: Posture::List(vec_of(&hand["q"])),
            object: ObjectSpec::Auto,
            contacts,
            params,
        }],
    }
}

/// The reference case as a `handopt-linear-grasp/1` document (in mm, as stored).
pub fn linear_grasp_json(case: &Value) -> Value {
    let m = &case["matrices"];
    let c = &case["contacts"];
    let p = &case["params"];
    json!({
        "schema": "handopt-linear-grasp/1",
        "name": case["case"],
        "G": m["G"], "J": m["J"], "Kc": m["Kc"], "Kq": m["Kq"], "S": m["S"], "Kz": m["Kz"],
        "normals": c["normals"],
        "contact_points": c["points"],
        "object_center": c["object_center"],
        "mu": p["mu"], "fmin": p["fmin"], "fmax": p["fmax"], "epsilon": p["k_epsilon"],
        "w": p["w"], "ks": p["pgr_contact_stiffness_ks"],
        "length_unit": "mm",
    })
}

/// Run the CLI in-process: (exit status, stdout, stderr).
pub fn cli(args: &[&str]) -> (i32, String, String) {
    let mut argv = vec!["handopt".to_string()];
    argv.extend(args.iter().map(|s| s.to_string()));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = handopt_cli::run(&argv, &mut out, &mut err);
    (
        code,
        String::from_utf8_lossy(&out).into_owned(),
        String::from_utf8_lossy(&err).into_owned(),
    )
}

/// A fresh temporary directory under the target dir, unique per call (tests
/// run in parallel threads of one process).
pub fn temp_dir(tag: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = repo()
        .join("target")
        .join("test-tmp")
        .join(format!("{tag}-{}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Move the whole grasp rigidly (rotation R, translation t) in the world frame.
pub fn moved(
    g: &handopt_core::GraspSystem,
    r: &nalgebra::Matrix3<f64>,
    t: &nalgebra::Vector3<f64>,
) -> handopt_core::GraspSystem {
    let mut m = g.clone().into_parts();
    for c in &mut m.contacts {
        c.point = r * c.point + t;
        c.normal = r * c.normal;
    }
    m.object_center = r * g.object_center + t;
    m.g = handopt_core::GraspSystem::grasp_matrix(&m.contacts, &m.object_center);
    let nc = g.n_contacts();
    let big = handopt_core::linalg::block_diag(&vec![
        nalgebra::DMatrix::from_fn(3, 3, |i, j| r
            [(i, j)]);
        nc
    ]);
    m.j = &big * &g.j;
    m.kc = &big * &g.kc * big.transpose();
    // The wrench turns with the grasp.
    let f = r * nalgebra::Vector3::new(g.params.w[0], g.params.w[1], g.params.w[2]);
    let tq = r * nalgebra::Vector3::new(g.params.w[3], g.params.w[4], g.params.w[5]);
    m.params.w = [f.x, f.y, f.z, tq.x, tq.y, tq.z];
    handopt_core::GraspSystem::new(m).expect("a moved grasp is consistent")
}

/// The same grasp with its contacts listed in another order: contact k of
/// the result is contact `perm[k]` of `g` (G columns, J rows, Kc blocks
/// follow). A `perm` of fewer contacts keeps only those.
pub fn permuted(g: &handopt_core::GraspSystem, perm: &[usize]) -> handopt_core::GraspSystem {
    let mut m = g.clone().into_parts();
    m.contacts = perm.iter().map(|&i| g.contacts[i].clone()).collect();
    m.g = handopt_core::GraspSystem::grasp_matrix(&m.contacts, &m.object_center);
    let n = 3 * perm.len();
    let p = nalgebra::DMatrix::from_fn(n, 3 * g.n_contacts(), |r, c| {
        if c == 3 * perm[r / 3] + r % 3 {
            1.0
        } else {
            0.0
        }
    });
    m.j = &p * &g.j;
    m.kc = &p * &g.kc * p.transpose();
    handopt_core::GraspSystem::new(m).expect("a permuted grasp is consistent")
}

/// The grasp with only its first `n` contacts.
pub fn first_contacts(g: &handopt_core::GraspSystem, n: usize) -> handopt_core::GraspSystem {
    permuted(g, &(0..n).collect::<Vec<_>>())
}

/// `handopt run` of a script written from `body` into a fresh temporary
/// directory: (exit code, stderr).
pub fn run_script(tag: &str, body: &str) -> (i32, String) {
    let dir = temp_dir(tag);
    let script = dir.join("script.rhai");
    std::fs::write(&script, body).unwrap();
    let out = dir.join("run");
    let (code, _, err) = cli(&[
        "run",
        script.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    (code, err)
}

/// The tests' deterministic generator (a 64-bit LCG, top 53 bits): the
/// same stream on every machine, so a failing case can be replayed.
#[derive(Clone, Debug)]
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n.saturating_sub(1))
    }
}
