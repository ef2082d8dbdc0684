//! URDF hands: DH hands through the general tree give the DH
//! product's J; a DH hand exported to URDF gives the same G, J and metrics;
//! the Inspire RH56 hand file evaluates, its mimic joints are synergy
//! columns; a mirrored hand scores the same; contacts on collision
//! primitives; `hand from-urdf`; bad URDF hand files refused by element.

use handopt_core::{Actuation, Design, HandModel};
use handopt_model::TomlHand;
use handopt_model::kinematics::{chain_frames, origin, point_jacobian};
use handopt_model::spec::HandSpec;
use handopt_tests::*;
use nalgebra::{DMatrix, Matrix4, Vector3};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

fn dh_hands() -> [&'static str; 2] {
    ["hands/anthropomorphic16.toml", "hands/paradigmatic20.toml"]
}

/// J by the DH chain product (kinematics.rs), column by column, at the
/// contact points the hand placed.
fn dh_jacobian(
    spec: &HandSpec,
    q: &[f64],
    links: &[Option<String>],
    points: &[Vector3<f64>],
) -> DMatrix<f64> {
    let nq = spec.n_joints();
    let mut jac = DMatrix::zeros(3 * points.len(), nq);
    let mut off = 0;
    for f in &spec.fingers {
        let (base, rows) = (f.base(), f.dh_rows());
        let fr = chain_frames(&base, &rows, &q[off..off + rows.len()]);
        for (ci, (l, p)) in links.iter().zip(points).enumerate() {
            let Some(k) = l
                .as_ref()
                .and_then(|l| f.joints.iter().position(|j| &j.name == l))
            else {
                continue;
            };
            // The contact is on link k, between the origins of T_k and T_k+1.
            let (o0, o1) = (origin(&fr[k]), origin(&fr[k + 1]));
            let along = (p - o0).dot(&(o1 - o0).normalize());
            assert!(
                along > -1e-9 && along < (o1 - o0).norm() + 0.02,
                "contact {ci} off its link"
            );
            for (c, col) in point_jacobian(&fr, k, p).iter().enumerate() {
                jac.fixed_view_mut::<3, 1>(3 * ci, off + c).copy_from(col);
            }
        }
        off += rows.len();
    }
    jac
}

#[test]
fn dh_hands_through_the_general_tree_match_the_dh_product() {
    for file in dh_hands() {
        let hand = TomlHand::load(&repo().join(file)).unwrap();
        for (gi, g) in hand.spec.grasps.iter().enumerate() {
            let gs = hand.grasp_system(&g.name, &Design::new()).unwrap();
            let q = hand.body.posture(&hand.spec.grasps[gi].posture_rad);
            let links: Vec<Option<String>> = g.contacts.iter().map(|c| c.link.clone()).collect();
            let points: Vec<Vector3<f64>> = gs.contacts.iter().map(|c| c.point).collect();
            let jac = dh_jacobian(&hand.spec, &q, &links, &points);
            let err = (&gs.j - &jac).abs().max();
            assert!(err < 1e-14, "{file} {}: |ΔJ| = {err:e}", g.name);
            // And the contact points sit where the DH frames put the link axis
            // plus the offset toward the object.
            let scene = hand.scene(&g.name).unwrap();
            assert!(
                scene.gaps.iter().all(|d| d.abs() < 1e-3),
                "{file} {}",
                g.name
            );
        }
    }
}

/// The same hand as a URDF: the tree exported, contacts at the same link
/// points, joint properties in `[joints.NAME]`.
fn as_urdf_hand(file: &str, dir: &Path) -> std::path::PathBuf {
    let hand = TomlHand::load(&repo().join(file)).unwrap();
    let (urdf, spec) = hand.to_urdf("hand.urdf");
    std::fs::write(dir.join("hand.urdf"), urdf).unwrap();
    let out = dir.join("hand.toml");
    std::fs::write(&out, toml::to_string(&spec).unwrap()).unwrap();
    out
}

fn eval_json(file: &str, metrics: &[&str]) -> BTreeMap<(String, String), (f64, String)> {
    let mut args = vec!["eval", file, "--json"];
    for m in metrics {
        args.extend(["--metric", m]);
    }
    let (code, out, err) = cli(&args);
    assert_eq!(code, 0, "{file}: {err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    doc["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let key = (
                r["grasp"].as_str().unwrap().to_string(),
                r["metric"].as_str().unwrap().to_string(),
            );
            let status = r["details"]["status"].as_str().unwrap_or("ok").to_string();
            (key, (r["value"].as_f64().unwrap(), status))
        })
        .collect()
}

#[test]
fn a_dh_hand_exported_to_urdf_gives_the_same_g_j_and_metrics() {
    for file in dh_hands() {
        let dir = temp_dir("dh-urdf");
        let toml = as_urdf_hand(file, &dir);
        let dh = TomlHand::load(&repo().join(file)).unwrap();
        let urdf = TomlHand::load(&toml).unwrap();
        assert!(urdf.body.urdf && !dh.body.urdf);
        for g in dh.grasps() {
            let (a, b) = (
                dh.grasp_system(&g, &Design::new()).unwrap(),
                urdf.grasp_system(&g, &Design::new()).unwrap(),
            );
            let dg = (&a.g - &b.g).abs().max();
            let dj = (&a.j - &b.j).abs().max();
            // The URDF text carries the numbers in %e (shortest round trip)
            // and the origin's rotation through roll-pitch-yaw.
            assert!(
                dg < 1e-12 && dj < 1e-12,
                "{file} {g}: |ΔG| = {dg:e}, |ΔJ| = {dj:e}"
            );
        }
        let metrics = ["pcr", "pgr_margin", "q_eps"];
        let (a, b) = (
            eval_json(&repo().join(file).display().to_string(), &metrics),
            eval_json(&toml.display().to_string(), &metrics),
        );
        assert_eq!(a.len(), b.len());
        for (k, (va, sa)) in &a {
            let (vb, sb) = &b[k];
            assert_eq!(sa, sb, "{file} {k:?}");
            assert!(
                (va - vb).abs() <= 1e-9 * va.abs().max(1.0),
                "{file} {k:?}: {va} vs {vb}"
            );
        }
    }
}

fn inspire() -> String {
    repo().join("hands/inspire_rh56.toml").display().to_string()
}

#[test]
fn the_inspire_hand_evaluates_every_metric() {
    let (code, out, err) = cli(&["eval", &inspire(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let results = doc["results"].as_array().unwrap();
    let (_, list, _) = cli(&["metrics"]);
    let value = |g: &str, m: &str| {
        let r = results
            .iter()
            .find(|r| r["grasp"] == g && r["metric"] == m)
            .unwrap_or_else(|| panic!("{g} {m}"));
        assert!(
            ["ok", "force_closure"].contains(&r["details"]["status"].as_str().unwrap_or("ok")),
            "{g} {m}: {r}"
        );
        r["value"].as_f64().unwrap()
    };
    for g in ["precision", "pinch"] {
        for m in [
            "pcr",
            "pgr",
            "pcr_margin",
            "pgr_margin",
            "q_eps",
            "force_closure",
        ] {
            assert!(list.contains(m));
            value(g, m);
        }
        assert!(value(g, "pcr") <= value(g, "pgr") + 1e-12);
        assert_eq!(value(g, "force_closure"), 1.0);
    }
    // The numbers of the README (hands/README.md, "A URDF hand").
    for (g, m, v) in [
        ("precision", "pgr_margin", 0.3003577),
        ("pinch", "pgr_margin", 0.8870912),
        ("precision", "q_eps", 0.02687476),
        ("pinch", "q_eps", 0.09583179),
    ] {
        assert!((value(g, m) - v).abs() < 1e-6, "{g} {m}: {}", value(g, m));
    }
    let (code, out, err) = cli(&["hand", "validate", &inspire()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("12 joints, mimic coupling as synergies"),
        "{out}"
    );
}

#[test]
fn mimic_joints_are_synergy_columns_and_follow_in_the_posture() {
    let hand = TomlHand::load(Path::new(&inspire())).unwrap();
    let names = hand.body.names();
    let k = |n: &str| names.iter().position(|x| x == n).unwrap();
    let gs = hand.grasp_system("precision", &Design::new()).unwrap();
    let Actuation::Synergy { s, kz, active } = &gs.actuation else {
        panic!("synergy form")
    };
    assert_eq!((s.nrows(), s.ncols(), active.len()), (12, 6, 6));
    assert_eq!(kz[(0, 0)], 2.0);
    // The index driver's column: 1 at the driver, the coupling at the mimic.
    let col = (0..6)
        .find(|&c| s[(k("index_proximal_joint"), c)] == 1.0)
        .unwrap();
    assert_eq!(s[(k("index_intermediate_joint"), col)], 1.06399);
    assert_eq!(s.column(col).iter().filter(|x| **x != 0.0).count(), 2);
    // The design's coupling replaces the URDF multiplier in S.
    let d = Design(BTreeMap::from([("c_index".to_string(), 1.5)]));
    let gs2 = hand.grasp_system("precision", &d).unwrap();
    let Actuation::Synergy { s: s2, .. } = &gs2.actuation else {
        panic!()
    };
    assert_eq!(s2[(k("index_intermediate_joint"), col)], 1.5);
    // The posture: a mimic joint = multiplier · driver + offset.
    let q = gs.joints.as_ref().unwrap().posture.clone();
    assert!((q[k("index_intermediate_joint")] - (1.06399 * 0.65 - 0.04545)).abs() < 1e-15);
    assert!((q[k("thumb_distal_joint")] - 0.667 * 0.15).abs() < 1e-15);
}

/// M = diag(1, −1, 1): every frame F ↦ M F M; a joint's origin likewise, its
/// axis a ↦ −M a (a reflection reverses the sense of rotation).
fn mirrored_urdf(text: &str) -> String {
    let robot = handopt_model::urdf::from_robot("in", &urdf_rs_read(text)).unwrap();
    let m = Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, -1.0, 1.0, 1.0));
    let mut t = robot.clone();
    for j in &mut t.joints {
        j.origin = m * j.origin * m;
        let a = j.axis.into_inner();
        j.axis = nalgebra::Unit::new_normalize(-Vector3::new(a.x, -a.y, a.z));
    }
    t.name = "inspire_hand_left".into();
    handopt_model::urdf::to_xml(&t)
}

fn urdf_rs_read(text: &str) -> handopt_model::urdf::Robot {
    handopt_model::urdf::parse(text).unwrap()
}

#[test]
fn a_mirrored_hand_and_grasp_score_the_same() {
    let dir = temp_dir("mirror");
    let right = std::fs::read_to_string(repo().join("hands/urdf/inspire_hand_right.urdf")).unwrap();
    std::fs::write(dir.join("left.urdf"), mirrored_urdf(&right)).unwrap();
    let mut spec = TomlHand::load(Path::new(&inspire())).unwrap().spec;
    spec.urdf = Some("left.urdf".into());
    let flip = |v: &mut [f64; 3]| v[1] = -v[1];
    for g in &mut spec.grasps {
        match &mut g.object {
            handopt_model::spec::ObjectSpec::Sphere { center_m, .. } => flip(center_m),
            handopt_model::spec::ObjectSpec::Box { center_m, axes, .. } => {
                flip(center_m);
                let [x, y] = axes.as_mut().unwrap();
                flip(x);
                flip(y);
            }
            o => panic!("{o:?}"),
        }
    }
    let left = dir.join("left.toml");
    std::fs::write(&left, toml::to_string(&spec).unwrap()).unwrap();
    let metrics = ["pcr", "pgr", "pgr_margin", "q_eps"];
    let (a, b) = (
        eval_json(&inspire(), &metrics),
        eval_json(&left.display().to_string(), &metrics),
    );
    assert_eq!(a.len(), 8);
    for (k, (va, sa)) in &a {
        let (vb, sb) = &b[k];
        assert_eq!(sa, sb);
        assert!(
            (va - vb).abs() <= 1e-9 * va.abs().max(1e-3),
            "{k:?}: right {va}, left {vb}"
        );
    }
    // The hands really are mirror images: tips at (x, −y, z).
    let (r, l) = (
        TomlHand::load(Path::new(&inspire())).unwrap(),
        TomlHand::load(&left).unwrap(),
    );
    let (sr, sl) = (r.scene("pinch").unwrap(), l.scene("pinch").unwrap());
    for (cr, cl) in sr.contacts.iter().zip(&sl.contacts) {
        let p = Vector3::new(cr.point.x, -cr.point.y, cr.point.z);
        assert!((p - cl.point).norm() < 1e-12 && cr.point.y.abs() > 1e-3);
    }
}

const PRIMITIVES: &str = r#"<robot name="prim">
  <link name="palm"/>
  <link name="a"><collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><capsule radius="0.008" length="0.03"/></geometry></collision></link>
  <link name="b"><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.01"/></geometry></collision></link>
  <link name="c"><collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
  <link name="d"><collision><geometry><mesh filename="d.obj"/></geometry></collision></link>
  <joint name="ja" type="revolute"><parent link="palm"/><child link="a"/><origin xyz="-0.03 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="palm"/><child link="b"/><origin xyz="0.03 0 0.02" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jc" type="continuous"><parent link="palm"/><child link="c"/><origin xyz="0 0.03 0.02" rpy="0 0 0"/><axis xyz="1 0 0"/></joint>
  <joint name="jd" type="revolute"><parent link="palm"/><child link="d"/><origin xyz="0 -0.03 0.02" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn primitive_hand(dir: &Path, joints: &str, contacts: &str) -> String {
    std::fs::write(dir.join("prim.urdf"), PRIMITIVES).unwrap();
    let toml = format!(
        r#"schema = "handopt-hand/1"
name = "prim"
urdf = "prim.urdf"
{joints}
[[grasps]]
name = "g"
posture_rad = {{ ja = 0.0, jb = 0.0, jc = 0.0, jd = 0.0 }}
object = {{ kind = "sphere", center_m = [0.0, 0.0, 0.02], radius_m = 0.02 }}
contacts = [{contacts}]
"#
    );
    let p = dir.join("prim.toml");
    std::fs::write(&p, toml).unwrap();
    p.display().to_string()
}

#[test]
fn contacts_on_collision_primitives_touch_the_object() {
    let dir = temp_dir("prim");
    let joints = "[joints.jc]\nlower_rad = -1.0\nupper_rad = 1.0\n";
    let file = primitive_hand(&dir, joints, r#"{ link = "b" }, { link = "c" }"#);
    let hand = TomlHand::load(Path::new(&file)).unwrap();
    let scene = hand.scene("g").unwrap();
    // The sphere's and the box's surface points nearest the 20 mm ball.
    let expect = [
        Vector3::new(0.01 + 0.01, 0.0, 0.02),
        Vector3::new(0.0, 0.02, 0.02),
    ];
    for (c, e) in scene.contacts.iter().zip(expect) {
        assert!(
            (c.point - e).norm() < 1e-9,
            "{} at {}, expected {e}",
            c.label,
            c.point
        );
    }
    assert!(scene.gaps.iter().all(|g| g.abs() < 1e-9));
    // The capsule's axis is at x = −0.03: its surface point nearest the ball
    // is (−0.022, 0, 0.02), 2 mm from the ball; gaps are checked as for any
    // contact.
    let file = primitive_hand(
        &dir,
        joints,
        r#"{ link = "a" }, { link = "b" }, { link = "c" }"#,
    );
    let (code, _, err) = cli(&["hand", "validate", &file]);
    assert_eq!(code, 2);
    assert!(
        err.contains("grasps[0].contacts[0]") && err.contains("2.00 mm away"),
        "{err}"
    );
    assert!(
        !err.contains("contacts[1]") && !err.contains("contacts[2]"),
        "{err}"
    );
}

#[test]
fn bad_urdf_hand_files_are_refused_naming_the_element() {
    let dir = temp_dir("urdf-hand-bad");
    let cases = [
        // A continuous joint without limits in a grasp.
        (
            "",
            r#"{ link = "b" }"#,
            "grasps[0].posture_rad.jc",
            "continuous in the URDF; give joints.jc.lower_rad",
        ),
        // A mesh-only link without point_m.
        (
            "[joints.jc]\nlower_rad = -1.0\nupper_rad = 1.0\n",
            r#"{ link = "d" }"#,
            "contacts[0].point_m",
            "mesh (d.obj)",
        ),
        (
            "[joints.jc]\nlower_rad = -1.0\nupper_rad = 1.0\n",
            r#"{ link = "e", point_m = [0.0, 0.0, 0.0] }"#,
            "contacts[0].link",
            "no link \"e\"",
        ),
        (
            "[joints.jx]\nstiffness_nm_per_rad = 1.0\n",
            r#"{ link = "b" }"#,
            "joints.jx",
            "a moving joint of the URDF",
        ),
        (
            "[joints.jc]\nlower_rad = -1.0\nupper_rad = 1.0\n",
            r#"{ link = "b", at = 0.5 }"#,
            "contacts[0].at",
            "point_m",
        ),
    ];
    for (joints, contacts, key, words) in cases {
        let file = primitive_hand(&dir, joints, contacts);
        let (code, _, err) = cli(&["hand", "validate", &file]);
        assert_eq!(code, 2, "{key}: {err}");
        assert!(
            err.contains(key) && err.contains(words) && err.contains("prim.toml"),
            "{key}: {err}"
        );
    }
    // A missing URDF is named with the hand file that names it.
    let toml = std::fs::read_to_string(inspire())
        .unwrap()
        .replace("urdf/inspire_hand_right.urdf", "urdf/none.urdf");
    let p = dir.join("missing.toml");
    std::fs::write(&p, toml).unwrap();
    let (code, _, err) = cli(&["eval", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("none.urdf")
            && err.contains("a readable URDF file")
            && err.contains("missing.toml"),
        "{err}"
    );
    // A mimic joint named in a posture, a posture outside a mimic's limits.
    let text = std::fs::read_to_string(inspire()).unwrap();
    for (edit, words) in [
        (
            text.replacen(
                "index_proximal_joint = 0.6500,",
                "index_proximal_joint = 0.6500, index_intermediate_joint = 0.1,",
                1,
            ),
            "mimics another and follows it",
        ),
        (
            text.replacen(
                "thumb_proximal_pitch_joint = 0.1500",
                "thumb_proximal_pitch_joint = 0.7",
                1,
            ),
            "joint limits [0, 0.6]",
        ),
    ] {
        let p = dir.join("edited.toml");
        std::fs::write(&p, &edit).unwrap();
        std::fs::copy(
            repo().join("hands/urdf/inspire_hand_right.urdf"),
            dir.join("inspire_hand_right.urdf"),
        )
        .unwrap();
        let edit = edit.replace("urdf/inspire_hand_right.urdf", "inspire_hand_right.urdf");
        std::fs::write(&p, edit).unwrap();
        let (code, _, err) = cli(&["hand", "validate", p.to_str().unwrap()]);
        assert_eq!(code, 2, "{words}: {err}");
        assert!(err.contains(words), "{words}: {err}");
    }
}

#[test]
fn from_urdf_writes_a_hand_file_that_validates_and_evaluates() {
    let dir = temp_dir("from-urdf");
    let out = dir.join("sub").join("hand.toml");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let urdf = repo().join("hands/urdf/inspire_hand_right.urdf");
    let (code, msg, err) = cli(&[
        "hand",
        "from-urdf",
        urdf.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        msg.contains("urdf = \"../../../../hands/urdf/inspire_hand_right.urdf\""),
        "{msg}"
    );
    let text = std::fs::read_to_string(&out).unwrap();
    for tip in [
        "thumb_tip",
        "index_tip",
        "middle_tip",
        "ring_tip",
        "pinky_tip",
    ] {
        assert!(text.contains(&format!("link = \"{tip}\"")), "{tip}");
    }
    assert!(
        !text.contains("index_intermediate_joint = "),
        "mimic joints are not in the posture"
    );
    let (code, _, err) = cli(&["hand", "validate", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let r = eval_json(&out.display().to_string(), &["pcr", "pgr", "q_eps"]);
    for m in ["pcr", "pgr", "q_eps"] {
        let (v, s) = &r[&("fingertips".to_string(), m.to_string())];
        assert!(s == "ok" && *v > 0.0, "{m}: {v} {s}");
    }
    // Printed (no --out): the URDF path is absolute.
    let (code, text, _) = cli(&["hand", "from-urdf", urdf.to_str().unwrap()]);
    assert_eq!(code, 0);
    let abs = std::fs::canonicalize(&urdf).unwrap();
    assert!(text.contains(&format!("urdf = {:?}", abs.display().to_string())));
}

/// Export → import: the bundled hand written as MJCF (`hand export
/// --mjcf`) and read back through `mjcf = "hand.xml"` in a hand file with
/// the same grasps (contacts at the same link points) gives the same G and
/// J; MuJoCo itself checks the exported frames (tests/mujoco/).
#[test]
fn a_hand_exported_to_mjcf_and_imported_gives_the_same_g_and_j() {
    let dir = temp_dir("mjcf-round-trip");
    let file = repo().join("hands/anthropomorphic16.toml");
    let xml = dir.join("hand.xml");
    let (code, _, err) = cli(&[
        "hand",
        "export",
        file.to_str().unwrap(),
        "--mjcf",
        xml.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let dh = TomlHand::load(&file).unwrap();
    let (_, mut spec) = dh.to_urdf("hand.xml");
    spec.urdf = None;
    spec.mjcf = Some("hand.xml".into());
    let toml_file = dir.join("hand.toml");
    std::fs::write(&toml_file, toml::to_string(&spec).unwrap()).unwrap();
    let back = TomlHand::load(&toml_file).unwrap();
    assert!(back.body.urdf);
    // Exporting this hand onto its own MJCF is refused, even with --force
    // (found by the hostile round: it overwrote the source, and the hand no
    // longer loaded).
    let before = std::fs::read(&xml).unwrap();
    let (code, _, err) = cli(&[
        "hand",
        "export",
        toml_file.to_str().unwrap(),
        "--mjcf",
        xml.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("a file other than the hand's own sources"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&xml).unwrap(),
        before,
        "the source is untouched"
    );
    // Its own export has no body named world (found by the hostile round:
    // every MJCF hand exported a model MuJoCo refuses, "repeated name
    // 'world' in body"): the imported root is the world itself.
    let again = dir.join("again.xml");
    let (code, _, err) = cli(&[
        "hand",
        "export",
        toml_file.to_str().unwrap(),
        "--mjcf",
        again.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&again).unwrap();
    assert!(!text.contains("<body name=\"world\""), "{text}");
    assert_eq!(text.matches("<worldbody>").count(), 1);
    for g in dh.grasps() {
        let (a, b) = (
            dh.grasp_system(&g, &Design::new()).unwrap(),
            back.grasp_system(&g, &Design::new()).unwrap(),
        );
        let dg = (&a.g - &b.g).abs().max();
        let dj = (&a.j - &b.j).abs().max();
        assert!(dg < 1e-9 && dj < 1e-9, "{g}: |ΔG| = {dg:e}, |ΔJ| = {dj:e}");
    }
    // And it evaluates as the original does.
    let metrics = ["q_eps", "pcr"];
    let (a, b) = (
        eval_json(file.to_str().unwrap(), &metrics),
        eval_json(toml_file.to_str().unwrap(), &metrics),
    );
    assert_eq!(a.len(), 10);
    for (k, (va, sa)) in &a {
        let (vb, sb) = &b[k];
        assert!(
            (va - vb).abs() <= 1e-9 * va.abs().max(1.0) && sa == sb,
            "{k:?}: {va} {sa} against {vb} {sb}"
        );
    }
}

/// Bad MJCF is refused naming the file and the element (with its line).
#[test]
fn bad_mjcf_is_refused_naming_the_element() {
    let dir = temp_dir("mjcf-bad");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let body = |inner: &str| {
        format!(
            "<mujoco model=\"m\">\n<worldbody>\n<body name=\"b\">\n{inner}\n<geom size=\"0.01\"/>\n</body>\n</worldbody>\n</mujoco>\n"
        )
    };
    let cases = [
        (
            write("ball.xml", &body("<joint name=\"j\" type=\"ball\"/>")),
            "line 4, <joint name=\"j\">",
            "hinge or slide",
        ),
        // A free joint inside the hand (a free body at the top is an
        // object, skipped: an_exported_grasp_reads_back_as_its_hand_with_a_note).
        (
            write(
                "free.xml",
                "<mujoco model=\"m\">\n<worldbody>\n<body name=\"a\">\n<body name=\"b\">\n<freejoint name=\"f\"/>\n<geom size=\"0.01\"/>\n</body>\n</body>\n</worldbody>\n</mujoco>\n",
            ),
            "line 5, <freejoint name=\"f\">",
            "hinge or slide",
        ),
        (
            write("class.xml", &body("<joint name=\"j\" class=\"nope\"/>")),
            "line 4, <joint name=\"j\">",
            "default class",
        ),
        (
            write("quat.xml", &body("<joint name=\"j\" axis=\"0 0\"/>")),
            "line 4",
            "axis: 3 finite numbers",
        ),
        (
            write("bad.xml", "<mujoco><worldbody><body></worldbody></mujoco>"),
            "line 1",
            "well-formed XML",
        ),
        (
            write("far.xml", &body("<joint name=\"j\" pos=\"1e300 0 0\"/>")),
            "line 4, <joint name=\"j\">",
            "pos: lengths within ±100 m",
        ),
        // Found by the hostile round: misspelt names were ignored — `<bdoy>`
        // dropped a whole finger, `stiffnes=` fell back to the class's
        // spring, `axsi=` to the default axis. MuJoCo refuses both files.
        (
            write(
                "bdoy.xml",
                &body("<bdoy name=\"f\"><geom size=\"0.01\"/></bdoy>"),
            ),
            "line 4, <bdoy name=\"f\">",
            "an element MuJoCo knows in a body",
        ),
        (
            write(
                "stiffnes.xml",
                &body("<joint name=\"j\" stiffnes=\"0.1\"/>"),
            ),
            "line 4, <joint name=\"j\">",
            "an attribute MuJoCo knows for <joint>, got \"stiffnes\"",
        ),
        (
            write("axsi.xml", &body("<joint name=\"j\" axsi=\"0 1 0\"/>")),
            "line 4, <joint name=\"j\">",
            "an attribute MuJoCo knows for <joint>, got \"axsi\"",
        ),
        (
            write(
                "section.xml",
                "<mujoco model=\"m\">\n<wrldbody/>\n</mujoco>\n",
            ),
            "line 2, <wrldbody>",
            "an element MuJoCo knows in <mujoco>",
        ),
        // Found by the hostile round: a slide's `ref` moved links to
        // −1e154 m unchecked.
        (
            write(
                "slide_ref.xml",
                &body("<joint name=\"j\" type=\"slide\" ref=\"1e154\"/>"),
            ),
            "line 4, <joint name=\"j\">",
            "ref: lengths within ±100 m",
        ),
        (
            write("hinge_ref.xml", &body("<joint name=\"j\" ref=\"1e6\"/>")),
            "line 4, <joint name=\"j\">",
            "ref: an angle within ±100 rad",
        ),
        (
            write("root.xml", "<robot name=\"r\"/>"),
            "line 1",
            "an MJCF model",
        ),
        (
            write(
                "cycle.xml",
                "<mujoco>\n<include file=\"cycle.xml\"/>\n</mujoco>",
            ),
            "line 2, <include",
            "cycle",
        ),
        // Found by the hostile round: an include of /dev/zero read until
        // memory ran out (a FIFO blocked for ever: not a regular file
        // either); a missing include named neither file nor line.
        (
            write(
                "zero.xml",
                "<mujoco>\n<include file=\"/dev/zero\"/>\n</mujoco>",
            ),
            "line 2, <include file=\"/dev/zero\">",
            "a regular MJCF file (/dev/zero is a directory, device or pipe)",
        ),
        (
            write(
                "absent.xml",
                "<mujoco>\n\n<include file=\"nowhere.xml\"/>\n</mujoco>",
            ),
            "line 3, <include file=\"nowhere.xml\">",
            "a readable MJCF file",
        ),
    ];
    // An include bomb: each file includes the next ten times, eight deep
    // (no cycle, within the depth limit): 10⁸ elements once expanded.
    for k in 0..8 {
        let inc = format!("<include file=\"bomb{}.xml\"/>", k + 1).repeat(10);
        write(&format!("bomb{k}.xml"), &format!("<mujoco>{inc}</mujoco>"));
    }
    write(
        "bomb8.xml",
        "<mujoco><worldbody><body/></worldbody></mujoco>",
    );
    let bomb = dir.join("bomb0.xml").display().to_string();
    let (code, _, err) = cli(&["hand", "frames", &bomb]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&bomb) && err.contains("at most 1e6 elements once its includes are expanded"),
        "{err}"
    );
    for (f, key, message) in &cases {
        let (code, _, err) = cli(&["hand", "frames", f]);
        assert_eq!(code, 2, "{f}: {err}");
        assert!(
            err.contains(f.as_str()) && err.contains(key) && err.contains(message),
            "{f}: {err}"
        );
    }
    // A link whose only collision geom is a mesh, used by a grasp's contact.
    write(
        "mesh.xml",
        "<mujoco model=\"m\">\n<asset><mesh name=\"blob\" vertex=\"0 0 0 0.01 0 0 0 0.01 0 0 0 0.01\"/></asset>\n<worldbody>\n<body name=\"a\"><joint name=\"ja\" range=\"-1 1\"/><geom type=\"mesh\" mesh=\"blob\"/></body>\n<body name=\"b\" pos=\"0.04 0 0\"><joint name=\"jb\" range=\"-1 1\"/><geom type=\"capsule\" fromto=\"0 0 0 0.05 0 0\" size=\"0.005\"/></body>\n</worldbody>\n</mujoco>\n",
    );
    let hand = write(
        "mesh.toml",
        "schema = \"handopt-hand/1\"\nname = \"m\"\nmjcf = \"mesh.xml\"\ndrive_stiffness_nm_per_rad = 1.0\n[joints.ja]\nstiffness_nm_per_rad = 1.0\n[joints.jb]\nstiffness_nm_per_rad = 1.0\n[[grasps]]\nname = \"g\"\nposture_rad = { ja = 0.0, jb = 0.0 }\nobject = { kind = \"sphere\", center_m = [0.02, 0.03, 0.0], radius_m = 0.01 }\ncontacts = [{ link = \"a\" }, { link = \"b\" }]\n",
    );
    let (code, _, err) = cli(&["eval", &hand, "--metric", "q_eps"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("grasps[0].contacts[0]") && err.contains("a mesh (blob)"),
        "{err}"
    );
    // Nesting deep enough to overflow a recursive walk.
    let deep = write(
        "deep.xml",
        &format!(
            "<mujoco><worldbody>{}{}</worldbody></mujoco>",
            "<body>".repeat(100_000),
            "</body>".repeat(100_000)
        ),
    );
    let (code, _, err) = cli(&["hand", "frames", &deep]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("deep.xml") && err.contains("an MJCF model"),
        "{err}"
    );
    let missing = dir.join("none.xml").display().to_string();
    let (code, _, err) = cli(&["hand", "frames", &missing]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("none.xml"), "{err}");
}

/// Found by the hostile round: quaternions and axes of 1e155–1e200 (and
/// 1e-200) gave link frames that were not rotations (det 0, 0.87, 0.68).
/// Scaled by their largest component first, they normalise exactly, as
/// MuJoCo normalises them.
#[test]
fn huge_mjcf_quaternions_and_axes_give_rotations() {
    let dir = temp_dir("mjcf-huge");
    let f = dir.join("q.xml");
    std::fs::write(
        &f,
        "<mujoco model=\"m\">\n<worldbody>\n<body name=\"b\" quat=\"1e155 1e155 0 0\">\n<joint name=\"j\" axis=\"1e200 0 0\"/>\n<geom size=\"0.01\"/>\n<body name=\"c\" xyaxes=\"1e200 0 0 0 1e200 0\" pos=\"0.01 0 0\">\n<joint name=\"k\" axis=\"0 1e-200 0\"/>\n<geom size=\"0.01\"/>\n</body>\n<body name=\"d\" axisangle=\"0 0 1e200 90\" pos=\"0 0.01 0\">\n<joint name=\"l\" axis=\"0 0 1\"/>\n<geom size=\"0.01\"/>\n</body>\n</body>\n</worldbody>\n</mujoco>\n",
    )
    .unwrap();
    let (code, out, err) = cli(&["hand", "frames", f.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let frame = |name: &str| -> nalgebra::Matrix3<f64> {
        let l = doc["links"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["name"] == name)
            .unwrap();
        nalgebra::Matrix3::from_fn(|r, c| l["frame"][r][c].as_f64().unwrap())
    };
    for name in ["b", "c", "d"] {
        let r = frame(name);
        assert!((r.determinant() - 1.0).abs() < 1e-12, "{name}: {r}");
        assert!(
            (r.transpose() * r - nalgebra::Matrix3::identity()).amax() < 1e-12,
            "{name}"
        );
    }
    // b: (1, 1, 0, 0)/√2, a quarter turn about x.
    let want = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    assert!((frame("b") - want).amax() < 1e-12, "{}", frame("b"));
}

/// Found by the hostile round: `hand frames` refused handopt's own MJCF
/// export of a grasp (its object's free joint). A free body at the top is
/// an object: skipped with a note, and the hand's frames are the hand
/// file's.
#[test]
fn an_exported_grasp_reads_back_as_its_hand_with_a_note() {
    let dir = temp_dir("mjcf-grasp-frames");
    let xml = dir.join("box.xml");
    let src = repo().join("tests/fixtures/two_finger_box.toml");
    let (code, _, err) = cli(&[
        "hand",
        "export",
        src.to_str().unwrap(),
        "--mjcf",
        xml.to_str().unwrap(),
        "--grasp",
        "pinch",
    ]);
    assert_eq!(code, 0, "{err}");
    let frames = |f: &std::path::Path| -> serde_json::Value {
        let (code, out, err) = cli(&["hand", "frames", f.to_str().unwrap(), "--json"]);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    let (mjcf, toml) = (frames(&xml), frames(&src));
    let notes = mjcf["notes"].as_array().unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.as_str().unwrap().contains(
                "<body name=\"object\">: a free body (an object, not the hand), skipped"
            )),
        "{notes:?}"
    );
    let of = |doc: &serde_json::Value, name: &str| {
        doc["links"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["name"] == name)
            .map(|l| l["frame"].clone())
    };
    let mut compared = 0;
    for l in toml["links"].as_array().unwrap() {
        let name = l["name"].as_str().unwrap();
        if let Some(f) = of(&mjcf, name) {
            for r in 0..4 {
                for c in 0..4 {
                    let (a, b) = (
                        f[r][c].as_f64().unwrap(),
                        l["frame"][r][c].as_f64().unwrap(),
                    );
                    assert!((a - b).abs() < 1e-9, "{name}[{r}][{c}]: {a} against {b}");
                }
            }
            compared += 1;
        }
    }
    assert!(compared >= 3, "{compared} links compared");
    assert!(of(&mjcf, "object").is_none());
    assert!(of(&mjcf, "object_fixture").is_none());
    assert!(
        notes.iter().any(|n| n
            .as_str()
            .unwrap()
            .contains("<body name=\"object_fixture\">: a mocap body (moved by its user, not the hand), skipped")),
        "{notes:?}"
    );
}

/// Found by the hostile round: `from-mjcf` wrote starters its own
/// `validate` refused — the bundled hand's own export (its thumb servo, a
/// `<position>` actuator, was not read: "thumb_rot has no spring") and a
/// tendon with a negative coefficient (usual in MuJoCo) — and accepted two
/// tendons of one name. Now the servo is an `[[actuators]]` entry, a
/// negative coefficient is left out with a note, and a repeated tendon
/// name is refused by line.
#[test]
fn from_mjcf_writes_starters_that_validate() {
    let dir = temp_dir("mjcf-starters");
    let xml = dir.join("a16.xml");
    let (code, _, err) = cli(&[
        "hand",
        "export",
        repo()
            .join("hands/anthropomorphic16.toml")
            .to_str()
            .unwrap(),
        "--mjcf",
        xml.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let starter = |xml: &std::path::Path, name: &str| -> (i32, String, String) {
        let out = dir.join(name);
        let (code, _, err) = cli(&[
            "hand",
            "from-mjcf",
            xml.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let text = std::fs::read_to_string(&out).unwrap_or_default();
        (code, text, err)
    };
    let (code, text, err) = starter(&xml, "a16.toml");
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("[[actuators]]\nname = \"thumb_rotation\"\njoint = \"thumb_rot\"\nstiffness_nm_per_rad = 2"),
        "{text}"
    );
    let validate = |f: &str| cli(&["hand", "validate", dir.join(f).to_str().unwrap()]);
    let (code, out, err) = validate("a16.toml");
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("16 joints, tendon form"), "{out}");
    let finger = "<mujoco model=\"f\">\n<worldbody>\n<body name=\"p1\"><joint name=\"j1\" axis=\"1 0 0\" range=\"-1 1\" stiffness=\"0.1\"/><geom type=\"capsule\" fromto=\"0 0 0 0 0.03 0\" size=\"0.005\"/>\n<body name=\"p2\" pos=\"0 0.03 0\"><joint name=\"j2\" axis=\"1 0 0\" range=\"-1 1\" stiffness=\"0.1\"/><geom type=\"capsule\" fromto=\"0 0 0 0 0.03 0\" size=\"0.005\"/></body>\n</body>\n</worldbody>\n<tendon><fixed name=\"t\"><joint joint=\"j1\" coef=\"0.01\"/><joint joint=\"j2\" coef=\"-0.008\"/></fixed>EXTRA</tendon>\n</mujoco>\n";
    let neg = dir.join("neg.xml");
    std::fs::write(&neg, finger.replace("EXTRA", "")).unwrap();
    let (code, text, err) = starter(&neg, "neg.toml");
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains(
            "# note: tendon t: joint j2 coefficient -0.008 (not a flexing pulley radius), left out"
        ) && text.contains("radii_m = { j1 = 0.01 }"),
        "{text}"
    );
    let (code, out, err) = validate("neg.toml");
    assert_eq!(code, 0, "{out}{err}");
    let dup = dir.join("dup.xml");
    std::fs::write(
        &dup,
        finger.replace(
            "EXTRA",
            "<fixed name=\"t\"><joint joint=\"j1\" coef=\"0.01\"/></fixed>",
        ),
    )
    .unwrap();
    let (code, _, err) = starter(&dup, "dup.toml");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("dup.xml: line 7, <fixed name=\"t\">: a tendon name used once"),
        "{err}"
    );
}

/// Found by the hostile round: the names handopt makes for unnamed bodies
/// and joints collided with the model's own ("a body name used once" for a
/// body used once; two unnamed joints in one body, "a joint name used
/// once"). A made name now avoids every name the model gives.
#[test]
fn names_made_for_unnamed_bodies_and_joints_avoid_the_models_own() {
    let dir = temp_dir("mjcf-names");
    let f = dir.join("names.xml");
    std::fs::write(
        &f,
        "<mujoco model=\"n\">\n<worldbody>\n<body><geom size=\"0.01\"/>\n<body name=\"body1\" pos=\"0 0.02 0\"><joint axis=\"1 0 0\"/><joint axis=\"0 1 0\" range=\"-60 60\"/><geom size=\"0.01\"/></body>\n</body>\n</worldbody>\n</mujoco>\n",
    )
    .unwrap();
    let path = f.to_str().unwrap();
    let (code, out, err) = cli(&["hand", "frames", path, "--json"]);
    assert_eq!(code, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let names: Vec<&str> = doc["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["world", "body1_2", "body1:body1_joint", "body1"]);
    // Both unnamed joints can be set by the names made for them.
    let (code, _, err) = cli(&[
        "hand",
        "frames",
        path,
        "--posture",
        "body1_joint=0.1",
        "--posture",
        "body1_joint_2=0.2",
    ]);
    assert_eq!(code, 0, "{err}");
    // A name the model repeats is still refused, by line.
    std::fs::write(
        &f,
        "<mujoco model=\"n\">\n<worldbody>\n<body name=\"a\"><geom size=\"0.01\"/></body>\n<body name=\"a\"><geom size=\"0.01\"/></body>\n</worldbody>\n</mujoco>\n",
    )
    .unwrap();
    let (code, _, err) = cli(&["hand", "frames", path]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("line 4, <body name=\"a\">: a body name used once"),
        "{err}"
    );
}

/// Found by the hostile round: a contact given as `{ link = … }` (the
/// nearest point of the link's collision primitives) stopped after 200
/// alternating projections, which converge sublinearly where link and
/// object touch (a tripod's contacts landed 1.02 mm from the touching
/// point). For sphere and capsule primitives the nearest point is now
/// found on the core segment exactly: two capsules tangent to a ball touch
/// it where the geometry says, to 1e-9 m.
#[test]
fn a_link_contact_lands_on_the_touching_point() {
    let dir = temp_dir("link-contact");
    std::fs::write(
        dir.join("f.xml"),
        "<mujoco model=\"f\">\n<worldbody>\n<body name=\"a\"><joint name=\"ja\" axis=\"0 0 1\" range=\"-30 30\"/><geom type=\"capsule\" fromto=\"0 0 0 0 0.05 0\" size=\"0.005\"/></body>\n<body name=\"b\" pos=\"0.03 0 0\"><joint name=\"jb\" axis=\"0 0 1\" range=\"-30 30\"/><geom type=\"capsule\" fromto=\"0 0 0 0 0.05 0\" size=\"0.005\"/></body>\n</worldbody>\n</mujoco>\n",
    )
    .unwrap();
    let hand = dir.join("f.toml");
    std::fs::write(
        &hand,
        "schema = \"handopt-hand/1\"\nname = \"f\"\nmjcf = \"f.xml\"\ndrive_stiffness_nm_per_rad = 1.0\n[joints.ja]\nstiffness_nm_per_rad = 1.0\n[joints.jb]\nstiffness_nm_per_rad = 1.0\n[[grasps]]\nname = \"g\"\nposture_rad = { ja = 0.0, jb = 0.0 }\nobject = { kind = \"sphere\", center_m = [0.015, 0.03, 0.0], radius_m = 0.01 }\ncontacts = [{ link = \"a\" }, { link = \"b\" }]\n",
    )
    .unwrap();
    let hand = TomlHand::load(&hand).unwrap();
    let gs = hand.grasp_system("g", &Design::new()).unwrap();
    let want = [
        Vector3::new(0.005, 0.03, 0.0),
        Vector3::new(0.025, 0.03, 0.0),
    ];
    for (c, w) in gs.contacts.iter().zip(want) {
        assert!(
            (c.point - w).norm() < 1e-9,
            "{}: {} against {w}",
            c.label,
            c.point
        );
    }
}
