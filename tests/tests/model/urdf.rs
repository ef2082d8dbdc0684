//! URDF import, first part: the Inspire RH56 hand's link frames
//! against an independent 4 × 4 product written from the URDF's numbers,
//! mimic coupling, and bad URDF files refused by element.

use handopt_tests::*;
use nalgebra::Matrix4;
use serde_json::Value;

fn urdf() -> String {
    repo()
        .join("hands/urdf/inspire_hand_right.urdf")
        .display()
        .to_string()
}

/// A homogeneous transform: translation, then R = Rz(y) Ry(p) Rx(r), written
/// out element by element (not through nalgebra's Euler angles).
fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Matrix4<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    Matrix4::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        xyz[0],
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        xyz[1],
        -sp,
        cp * sr,
        cp * cr,
        xyz[2],
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// A rotation by q about z (every finger joint of this hand turns about z).
fn rot_z(q: f64) -> Matrix4<f64> {
    let (s, c) = q.sin_cos();
    Matrix4::new(
        c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}

fn frames(posture: &[&str]) -> Value {
    let u = urdf();
    let mut args = vec!["hand", "frames", u.as_str(), "--json"];
    for p in posture {
        args.extend(["--posture", p]);
    }
    let (code, out, err) = cli(&args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

fn frame(doc: &Value, link: &str) -> Matrix4<f64> {
    let l = doc["links"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"] == link)
        .unwrap_or_else(|| panic!("no link {link}"));
    let rows = &l["frame"];
    Matrix4::from_fn(|r, c| rows[r][c].as_f64().unwrap())
}

// The file's own numbers (-1.57079, 3.14159), not π/2 and π.
#[allow(clippy::approx_constant)]
#[test]
fn index_tip_frame_matches_the_independent_product() {
    for q1 in [0.0, 0.4, 1.2, 1.47] {
        let doc = frames(&[&format!("index_proximal_joint={q1}")]);
        // Mimic: index_intermediate = 1.06399 q1 − 0.04545.
        let q2 = 1.06399 * q1 - 0.04545;
        let expect = origin([0.0; 3], [-1.57079, 0.0, 3.14159])
            * origin([0.00028533, -0.13653, -0.032268], [-3.1067, 0.0, 0.0])
            * rot_z(q1)
            * origin([-0.0026138, 0.032026, -0.001], [0.0; 3])
            * rot_z(q2)
            * origin([-0.0008, 0.045, -0.005], [0.0; 3]);
        let got = frame(&doc, "index_tip");
        assert!(
            (got - expect).abs().max() < 1e-12,
            "q1 = {q1}\n{got}\n{expect}"
        );
    }
}

#[test]
fn every_link_has_a_frame_and_mimic_joints_follow() {
    let doc = frames(&[
        "thumb_proximal_pitch_joint=0.3",
        "thumb_proximal_yaw_joint=0.8",
    ]);
    let links = doc["links"].as_array().unwrap();
    assert_eq!(links.len(), 19);
    assert_eq!(doc["robot"], "inspire_hand_right");
    for tip in [
        "thumb_tip",
        "index_tip",
        "middle_tip",
        "ring_tip",
        "pinky_tip",
    ] {
        assert!(links.iter().any(|l| l["name"] == tip), "{tip}");
    }
    // Fixed-joint children share their parent's rotation.
    let (d, t) = (frame(&doc, "thumb_distal"), frame(&doc, "thumb_tip"));
    assert!(
        (d.fixed_view::<3, 3>(0, 0) - t.fixed_view::<3, 3>(0, 0))
            .abs()
            .max()
            < 1e-15
    );
    // A mimic joint cannot be set; an unknown one is named; limits hold.
    let u = urdf();
    for (p, words) in [
        ("index_intermediate_joint=0.2", "mimics another"),
        ("index_knuckle=0.2", "a joint of"),
        ("index_proximal_joint=2.0", "joint limits [0, 1.47]"),
        ("index_proximal_joint=x", "a number"),
    ] {
        let (code, _, err) = cli(&["hand", "frames", &u, "--posture", p]);
        assert_eq!(code, 2, "{p}: {err}");
        assert!(err.contains(words), "{p}: {err}");
    }
}

#[test]
fn bad_urdf_files_are_refused_naming_the_element() {
    let good = std::fs::read_to_string(urdf()).unwrap();
    let dir = temp_dir("urdf-bad");
    let cases: Vec<(&str, String, &str)> = vec![
        ("malformed", good.replace("</robot>", ""), "a valid URDF document"),
        (
            "parent",
            good.replacen("<parent link=\"hand_base_link\"/>", "<parent link=\"palm\"/>", 1),
            "a link of the URDF, got \"palm\"",
        ),
        (
            "mimic",
            good.replacen(
                "<mimic joint=\"index_proximal_joint\"",
                "<mimic joint=\"index_knuckle_joint\"",
                1,
            ),
            "mimic.joint: a joint of the URDF, got \"index_knuckle_joint\"",
        ),
        (
            // index_proximal becomes the child of its own descendant: a cycle
            // (and hand_base_link's child index_proximal has two parents).
            "cycle",
            good.replacen(
                "<joint name=\"index_tip_joint\" type=\"fixed\">\n    <origin xyz=\"-0.0008 0.045 -0.005\" rpy=\"0 0 0\"/>\n    <parent link=\"index_intermediate\"/>\n    <child link=\"index_tip\"/>",
                "<joint name=\"index_tip_joint\" type=\"fixed\">\n    <origin xyz=\"-0.0008 0.045 -0.005\" rpy=\"0 0 0\"/>\n    <parent link=\"index_intermediate\"/>\n    <child link=\"index_proximal\"/>",
                1,
            ),
            "a URDF is a tree",
        ),
    ];
    // Found by the hostile round: a mimic of a fixed joint follows nothing,
    // and `from-urdf` wrote a starter its own `validate` refused.
    let fixed_mimic = "<robot name=\"r\">\n<link name=\"base\"/><link name=\"a\"/><link name=\"b\"/>\n<joint name=\"jf\" type=\"fixed\"><parent link=\"base\"/><child link=\"a\"/></joint>\n<joint name=\"jm\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"1 0 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/><mimic joint=\"jf\"/></joint>\n</robot>\n";
    let p = dir.join("fixed_mimic.urdf");
    std::fs::write(&p, fixed_mimic).unwrap();
    let out = dir.join("fixed_mimic.toml");
    let (code, _, err) = cli(&[
        "hand",
        "from-urdf",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("joint[name=jm].mimic") && err.contains("the fixed joint \"jf\""),
        "{err}"
    );
    assert!(!out.exists(), "no starter written");
    for (tag, text, words) in cases {
        assert_ne!(text, good, "{tag}: the edit did not apply");
        let p = dir.join(format!("{tag}.urdf"));
        std::fs::write(&p, text).unwrap();
        let (code, _, err) = cli(&["hand", "frames", p.to_str().unwrap()]);
        assert_eq!(code, 2, "{tag}: {err}");
        assert!(
            err.contains(words) && err.contains(&format!("{tag}.urdf")),
            "{tag}: {err}"
        );
    }
    // A detached cycle: every link has one parent, but b and c are not
    // reached from the root.
    let cyc = r#"<robot name="c"><link name="r"/><link name="a"/><link name="b"/><link name="c"/>
<joint name="ra" type="fixed"><parent link="r"/><child link="a"/></joint>
<joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
<joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
    let p = dir.join("pure_cycle.urdf");
    std::fs::write(&p, cyc).unwrap();
    let (code, _, err) = cli(&["hand", "frames", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("link[name=b]") && err.contains("form a cycle"),
        "{err}"
    );
    let (code, _, err) = cli(&["hand", "frames", dir.join("none.urdf").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("none.urdf") && err.contains("a readable URDF file"),
        "{err}"
    );
}

/// A URDF written to a temporary file.
fn urdf_file(tag: &str, text: &str) -> String {
    let p = temp_dir(tag).join("hand.urdf");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// A one-joint URDF with the given joint attributes and children.
fn one_joint(origin: &str, axis: &str, extra: &str) -> String {
    format!(
        r#"<robot name="r"><link name="b"/><link name="t"/><link name="u"/>
<joint name="j" type="revolute"><parent link="b"/><child link="t"/>
<origin {origin}/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="k" type="revolute"><parent link="t"/><child link="u"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint></robot>"#
    )
}

/// URDF input that overflowed the stack, never
/// returned, read without bound or produced TOML its own validation refused
/// is refused by name, and axes of any scale normalise exactly.
#[test]
fn hostile_urdf_files_are_refused_by_name() {
    let frames = |f: &str| cli(&["hand", "frames", f]);
    // 50,000 nested elements (the XML parser recursed per level).
    let n = 50_000;
    let deep = format!(
        "<robot name=\"r\">{}{}</robot>",
        "<link name=\"a\">".repeat(n),
        "</link>".repeat(n)
    );
    let (code, _, err) = frames(&urdf_file("urdf-deep", &deep));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nested at most 64 deep"), "{err}");
    // Not a regular file; past the size limit (the message is short).
    let (code, _, err) = frames("/dev/zero");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("a regular URDF file"), "{err}");
    let big = format!(
        "<robot name=\"x\">{}</robot>",
        "<link name=\"a\"/>".repeat(1_200_000)
    );
    let (code, _, err) = frames(&urdf_file("urdf-big", &big));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("at most 16 MiB") && err.len() < 400, "{err}");
    // A malformed document: the parser's message is quoted, not the input.
    let junk = format!(
        "<robot name=\"x\"><link name=\"{}\"><bad></robot>",
        "y".repeat(100_000)
    );
    let (code, _, err) = frames(&urdf_file("urdf-junk", &junk));
    assert_eq!(code, 2, "{err}");
    assert!(err.len() < 2000, "{} bytes of message", err.len());
    // Origins, axes, mimic factors out of range.
    for (origin, axis, extra, what) in [
        ("xyz=\"1e154 0 0\"", "0 0 1", "", "xyz within ±100 m"),
        ("rpy=\"0 1e300 0\"", "0 0 1", "", "rpy within ±100 rad"),
        ("xyz=\"0 0 0\"", "0 0 0", "", "a non-zero axis"),
        (
            "xyz=\"0 0 0\"",
            "0 0 1",
            "<mimic joint=\"j\" multiplier=\"1e308\"/>",
            "a multiplier within ±100",
        ),
        (
            "xyz=\"0 0 0\"",
            "0 0 1",
            "<mimic joint=\"j\" offset=\"1e9\"/>",
            "an offset within ±10",
        ),
    ] {
        let (code, _, err) = frames(&urdf_file("urdf-range", &one_joint(origin, axis, extra)));
        assert_eq!(code, 2, "{what}: {err}");
        assert!(
            err.contains("joint[name=") && err.contains(what),
            "{what}: {err}"
        );
    }
    // A 1e155 axis is the unit axis: the frames are rotations.
    let f = urdf_file(
        "urdf-axis",
        &one_joint("xyz=\"0 0 0\"", "1e155 0 1e155", ""),
    );
    let (code, out, err) = cli(&["hand", "frames", &f, "--posture", "j=0.7", "--json"]);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let m = &doc["links"][1]["frame"];
    for c in 0..3 {
        let norm: f64 = (0..3)
            .map(|r| m[r][c].as_f64().unwrap().powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "column {c}: {norm}");
    }
    // Two joints of one name.
    let dup = one_joint("xyz=\"0 0 0\"", "0 0 1", "").replace("name=\"k\"", "name=\"j\"");
    let (code, _, err) = frames(&urdf_file("urdf-dup", &dup));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("joint[name=j]: a joint name used once"),
        "{err}"
    );
}

/// `hand from-urdf` quotes every joint name that is not a bare TOML key, so
/// its own validation reads back the names it wrote; it never overwrites.
#[test]
fn from_urdf_quotes_names_and_keeps_existing_files() {
    let names = [
        "a.b",
        "sp ace",
        "h#sh",
        "br]",
        "e=q",
        "quo&quot;te",
        "back\\slash",
        "ünï",
        "plain",
    ];
    let mut links = String::from("<link name=\"base\"/>");
    let mut joints = String::new();
    for (i, n) in names.iter().enumerate() {
        links += &format!("<link name=\"p{i}\"/><link name=\"t{i}\"/>");
        joints += &format!(
            "<joint name=\"{n}\" type=\"revolute\"><parent link=\"base\"/><child link=\"p{i}\"/>\
             <origin xyz=\"{} 0 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\
             <joint name=\"f{i}\" type=\"fixed\"><parent link=\"p{i}\"/><child link=\"t{i}\"/><origin xyz=\"0 0.05 {}\"/></joint>",
            0.02 * (i as f64).cos(),
            0.02 * (i as f64).sin()
        );
    }
    let f = urdf_file(
        "from-urdf-names",
        &format!("<robot name=\"n\">{links}{joints}</robot>"),
    );
    let out = std::path::Path::new(&f).with_file_name("hand.toml");
    let (code, _, err) = cli(&["hand", "from-urdf", &f, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let doc: toml::Value = toml::from_str(&text).unwrap();
    let joints = doc["joints"].as_table().unwrap();
    for n in [
        "a.b",
        "sp ace",
        "h#sh",
        "br]",
        "e=q",
        "quo\"te",
        "back\\slash",
        "ünï",
        "plain",
    ] {
        assert!(joints.contains_key(n), "{n} in {text}");
    }
    let (code, _, err) = cli(&["hand", "validate", out.to_str().unwrap()]);
    assert!(
        !err.contains("no joint") && !err.contains("expected"),
        "{code}: {err}"
    );
    // Not overwritten.
    std::fs::write(&out, "mine").unwrap();
    let (code, _, err) = cli(&["hand", "from-urdf", &f, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not overwrite"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "mine");
}

/// Found by the fuzz test: a URDF whose mimic joint lands outside its own
/// limits at the default posture (no --posture given) is the file's
/// problem — `hand frames` names the file, the joint and its driver, with
/// the limits short (a lower limit of 1e-320 printed 320 digits).
#[test]
fn a_mimic_outside_its_limits_by_default_is_blamed_on_the_file() {
    let text = std::fs::read_to_string(repo().join("hands/urdf/inspire_hand_right.urdf"))
        .unwrap()
        .replace(
            r#"<limit lower="-0.04545" upper="1.56""#,
            r#"<limit lower="1e-320" upper="1.56""#,
        );
    let dir = temp_dir("urdf-mimic-limits");
    let u = dir.join("hand.urdf");
    std::fs::write(&u, text).unwrap();
    let (code, _, err) = cli(&["hand", "frames", u.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(u.to_str().unwrap())
            && err.contains("_intermediate_joint")
            && err.contains("(it follows ")
            && err.contains("[1e-320, 1.56]"),
        "{err}"
    );
    assert!(err.len() < 400, "{err}");
}
