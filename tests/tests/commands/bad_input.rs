//! Bad hand files and arguments: exit status 2 and a message naming the file,
//! the key and what was expected. Never a panic.

use handopt_tests::*;

const GOOD: &str = r#"
schema = "handopt-hand/1"
name = "two-finger"
[parameters]
k_nm_per_rad = 0.1
[[fingers]]
name = "a"
base_m = [[0.0, 0.0, -1.0, -0.02], [1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
joints = [
  { name = "a1", alpha_rad = 0.0, a_m = 0.045, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = "k_nm_per_rad" },
  { name = "a2", alpha_rad = 0.0, a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = 0.1 },
]
[[fingers]]
name = "b"
base_m = [[0.0, 0.0, 1.0, 0.02], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
joints = [
  { name = "b1", alpha_rad = 0.0, a_m = 0.045, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = 0.1 },
  { name = "b2", alpha_rad = 0.0, a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = 0.1 },
]
[[tendons]]
name = "ta"
stiffness_n_per_m = 4000.0
radii_m = { a1 = 0.008, a2 = 0.006 }
[[tendons]]
name = "tb"
stiffness_n_per_m = 4000.0
radii_m = { b1 = 0.008, b2 = 0.006 }
[[grasps]]
name = "pinch"
posture_rad = [0.3, 0.6, 0.3, 0.6]
object = { kind = "auto" }
contacts = [ { link = "a1", at = 0.5 }, { link = "a2", at = 1.0 }, { link = "b1", at = 0.5 }, { link = "b2", at = 1.0 } ]
"#;

fn validate(text: &str, tag: &str) -> (i32, String) {
    let dir = temp_dir(tag);
    let path = dir.join("hand.toml");
    std::fs::write(&path, text).unwrap();
    let (code, out, err) = cli(&["hand", "validate", path.to_str().unwrap()]);
    (code, format!("{out}{err}"))
}

fn expect_bad(text: &str, tag: &str, key: &str, words: &str) {
    let (code, msg) = validate(text, tag);
    assert_eq!(code, 2, "{tag}: exit status; output: {msg}");
    assert!(msg.contains("hand.toml"), "{tag}: names the file: {msg}");
    assert!(msg.contains(key), "{tag}: names the key {key:?}: {msg}");
    assert!(msg.contains(words), "{tag}: says {words:?}: {msg}");
}

#[test]
fn the_good_file_validates() {
    let (code, msg) = validate(GOOD, "good");
    assert_eq!(code, 0, "{msg}");
    assert!(
        msg.contains("ok: two-finger") && msg.contains("4 contacts"),
        "{msg}"
    );
}

#[test]
fn missing_key() {
    expect_bad(
        &GOOD.replace("name = \"two-finger\"\n", ""),
        "missing",
        "name",
        "missing field",
    );
}

#[test]
fn unknown_key() {
    expect_bad(
        &GOOD.replace("name = \"ta\"", "name = \"ta\"\ncolour = \"red\""),
        "unknown",
        "line",
        "unknown field `colour`",
    );
}

#[test]
fn wrong_shape() {
    expect_bad(
        &GOOD.replace(
            "posture_rad = [0.3, 0.6, 0.3, 0.6]",
            "posture_rad = [0.3, 0.6]",
        ),
        "shape",
        "grasps[0].posture_rad",
        "4 joint angles, got 2",
    );
    expect_bad(
        &GOOD.replace("[0.0, 0.0, 1.0, 0.02], [-1.0", "[0.0, 0.0, 1.0], [-1.0"),
        "shape-base",
        "fingers[1].base_m",
        "4 × 4",
    );
}

#[test]
fn negative_stiffness() {
    expect_bad(
        &GOOD.replace(
            "stiffness_n_per_m = 4000.0\nradii_m = { b1",
            "stiffness_n_per_m = -4000.0\nradii_m = { b1",
        ),
        "negative",
        "tendons[1].stiffness_n_per_m",
        "> 0",
    );
    expect_bad(
        &GOOD.replace("k_nm_per_rad = 0.1", "k_nm_per_rad = -0.1"),
        "negative-param",
        "parameters.k_nm_per_rad",
        "≥ 0",
    );
}

#[test]
fn not_a_number() {
    expect_bad(&GOOD.replace("a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = 0.1 },\n]\n[[fingers]]", "a_m = nan, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = 0.1 },\n]\n[[fingers]]"), "nan", "fingers[0].joints[1].a_m", "finite");
}

#[test]
fn contact_on_a_link_that_does_not_exist() {
    expect_bad(
        &GOOD.replace("{ link = \"b2\", at = 1.0 }", "{ link = \"c3\", at = 1.0 }"),
        "nolink",
        "grasps[0].contacts[3].link",
        "no joint \"c3\"",
    );
}

#[test]
fn unknown_parameter_reference_and_joint_without_drive() {
    expect_bad(
        &GOOD.replace(
            "spring_nm_per_rad = \"k_nm_per_rad\"",
            "spring_nm_per_rad = \"k_missing\"",
        ),
        "param",
        "fingers[0].joints[0].spring_nm_per_rad",
        "no parameter \"k_missing\"",
    );
    // a2 with neither a spring nor a tendon: K_hand is singular.
    let text = GOOD.replace("radii_m = { a1 = 0.008, a2 = 0.006 }", "radii_m = { a1 = 0.008 }").replace("a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8, spring_nm_per_rad = 0.1 },\n]\n[[fingers]]", "a_m = 0.03, lower_rad = -0.5, upper_rad = 1.8 },\n]\n[[fingers]]");
    expect_bad(
        &text,
        "undriven",
        "spring_nm_per_rad",
        "a2 has no spring (0) and the tendons do not hold it",
    );
}

#[test]
fn posture_outside_joint_limits_and_contact_off_the_object() {
    expect_bad(
        &GOOD.replace(
            "posture_rad = [0.3, 0.6, 0.3, 0.6]",
            "posture_rad = [0.3, 2.6, 0.3, 0.6]",
        ),
        "limits",
        "grasps[0].posture_rad.a2",
        "joint limits",
    );
    let sphere = GOOD.replace(
        "object = { kind = \"auto\" }",
        "object = { kind = \"sphere\", center_m = [0.0, 0.3, 0.0], radius_m = 0.01 }",
    );
    expect_bad(&sphere, "gap", "grasps[0].contacts[0]", "away from it");
}

#[test]
fn bad_arguments_exit_2() {
    let hand = repo().join("hands/paradigmatic20.toml");
    let h = hand.to_str().unwrap();
    let (code, _, err) = cli(&["eval", h, "--metric", "nope"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown metric \"nope\"") && err.contains("dim_e"),
        "{err}"
    );
    let (code, _, err) = cli(&["eval", h, "--grasp", "nope"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown grasp \"nope\"") && err.contains("tips3"),
        "{err}"
    );
    let (code, _, err) = cli(&["eval", h, "--metric", "dim_e", "--set", "mu=0.5"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("mu") && err.contains("none of them reads"),
        "{err}"
    );
    let (code, _, err) = cli(&["eval", "/nonexistent/hand.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/hand.toml"), "{err}");
    let (code, _, _) = cli(&["frobnicate"]);
    assert_eq!(code, 2);
}

#[test]
fn singular_grasps_are_answers_with_reasons() {
    // Two contacts cannot balance every wrench: rank G < 6.
    let two = GOOD.replace("contacts = [ { link = \"a1\", at = 0.5 }, { link = \"a2\", at = 1.0 }, { link = \"b1\", at = 0.5 }, { link = \"b2\", at = 1.0 } ]", "contacts = [ { link = \"a2\", at = 1.0 }, { link = \"b2\", at = 1.0 } ]");
    let dir = temp_dir("singular");
    let path = dir.join("hand.toml");
    std::fs::write(&path, two).unwrap();
    let (code, out, err) = cli(&[
        "eval",
        path.to_str().unwrap(),
        "--metric",
        "dim_e",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let r = &v["results"][0];
    assert_eq!(r["value"], 0.0);
    assert_eq!(r["details"]["status"], "indeterminate");
    assert!(
        r["details"]["reason"]
            .as_str()
            .unwrap()
            .contains("rank G = 5"),
        "{r}"
    );
}
