//! `handopt view`: the scene data against independent numbers — the link
//! frames `hand frames` gives, the `q_eps` metric, the simulation's own
//! JSON frame by frame — the trajectory changing nothing else, the size of
//! the bundled hand's page, and bad input refused by name. (The page in a
//! real browser: tests/view/run.sh.)

use handopt_model::TomlHand;
use handopt_tests::*;
use serde_json::Value;
use std::path::Path;

const HAND: &str = "hands/anthropomorphic16.toml";
const BOX: &str = "tests/fixtures/two_finger_box.toml";

fn path(rel: &str) -> String {
    repo().join(rel).display().to_string()
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

/// The view's data inside a page.
fn data_of(page: &Path) -> Value {
    let html = std::fs::read_to_string(page).unwrap();
    let open = r#"<script type="application/json" id="handopt-data">"#;
    let start = html.find(open).expect("the data element") + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).expect("the data is JSON")
}

/// `handopt view ARGS --out DIR/view.html`: (status, stdout, stderr, the page).
fn view(tag: &str, args: &[&str]) -> (i32, String, String, std::path::PathBuf) {
    let page = temp_dir(tag).join("view.html");
    let out = page.display().to_string();
    let mut a = vec!["view"];
    a.extend_from_slice(args);
    a.extend(["--out", out.as_str()]);
    let (code, o, e) = cli(&a);
    (code, o, e, page)
}

/// `simulate ARGS --json` written to a file: (its path, the document).
fn simulated(tag: &str, args: &[&str]) -> (String, Value) {
    let mut a = vec!["simulate"];
    a.extend_from_slice(args);
    a.push("--json");
    let (code, out, err) = cli(&a);
    assert_eq!(code, 0, "{err}");
    let p = temp_dir(tag).join("sim.json");
    std::fs::write(&p, &out).unwrap();
    (p.display().to_string(), serde_json::from_str(&out).unwrap())
}

/// The world frames (name → 4 × 4 rows) `hand frames --json` gives at a
/// posture of the hand's joints.
fn frames_at(file: &str, q: &[f64]) -> Vec<(String, Vec<f64>)> {
    let hand = TomlHand::load(Path::new(file)).unwrap();
    // Drivers only: `hand frames` moves each mimic joint with its driver.
    let posture: Vec<String> = hand
        .body
        .joints
        .iter()
        .zip(q)
        .filter(|(j, _)| j.mimic.is_none())
        .map(|(j, v)| format!("{}={v:e}", j.name))
        .collect();
    let mut args = vec!["hand", "frames", file, "--json"];
    for p in &posture {
        args.extend(["--posture", p.as_str()]);
    }
    let (code, out, err) = cli(&args);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    doc["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let m: Vec<f64> = l["frame"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| r.as_array().unwrap().iter().map(num).collect::<Vec<_>>())
                .collect();
            (l["name"].as_str().unwrap().to_string(), m)
        })
        .collect()
}

#[test]
fn every_link_is_where_hand_frames_puts_it_and_q_eps_is_the_metrics() {
    // The bundled DH hand, and the Inspire RH56 (URDF, coupled by mimic
    // joints: no model forces, its closing's drive is not the compliant
    // model's).
    for (rel, n) in [(HAND, 5), ("hands/inspire_rh56.toml", 2)] {
        let file = path(rel);
        let (code, out, err, page) = view("view-plain", &[&file]);
        assert_eq!(code, 0, "{err}");
        assert!(out.contains(&format!("{n} grasps, 0 simulated")), "{out}");
        let d = data_of(&page);
        assert_eq!(d["schema"], "handopt-view/1");
        assert_eq!(d["grasps"].as_array().unwrap().len(), n);
        check_grasps(&file, &d, rel == HAND);
    }
}

/// Each grasp of a view against `hand frames`, the `q_eps` metric and
/// (with `forces`) the compliant model's forces.
fn check_grasps(file: &str, d: &Value, forces: bool) {
    let file = file.to_string();
    let hand = TomlHand::load(Path::new(&file)).unwrap();
    for g in d["grasps"].as_array().unwrap() {
        let name = g["name"].as_str().unwrap();
        let q = hand.grasp_posture(name).unwrap();
        let want = frames_at(&file, &q);
        let got = g["frames"].as_array().unwrap();
        assert_eq!(got.len(), want.len(), "{name}: every link");
        for (f, (wn, wm)) in got.iter().zip(&want) {
            assert_eq!(f["name"].as_str().unwrap(), wn);
            for (a, b) in f["frame"].as_array().unwrap().iter().zip(wm) {
                assert!((num(a) - b).abs() < 1e-12, "{name} {wn}: {a} vs {b}");
            }
        }
        // Each capsule starts at its link's frame origin.
        let links = g["links"].as_array().unwrap();
        assert_eq!(links.len(), hand.body.joints.len());
        for (l, j) in links.iter().zip(&hand.body.joints) {
            let link = &hand.body.tree.links[hand.body.tree.joints[j.tree].child];
            let (_, m) = want.iter().find(|(n, _)| n == link).unwrap();
            for k in 0..3 {
                assert!(
                    (num(&l["a"][k]) - m[4 * k + 3]).abs() < 1e-7,
                    "{name} {link}"
                );
            }
        }
        let (code, out, err) = cli(&[
            "eval", &file, "--metric", "q_eps", "--grasp", name, "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let e: Value = serde_json::from_str(&out).unwrap();
        let want_q = num(&e["results"][0]["value"]);
        assert_eq!(num(&g["q_eps"]), want_q, "{name}: the q_eps metric's value");
        let nc = g["contacts"].as_array().unwrap().len();
        assert_eq!(
            g["gws_force"].as_array().unwrap().len(),
            nc * 8,
            "{name}: 8 edges a contact"
        );
        // The compliant model's force at each contact (its equality with
        // the closing's model: handopt-sim's shapes tests): none at the
        // palm (no joint behind it), some at every finger contact.
        for c in g["contacts"].as_array().unwrap() {
            if !forces {
                assert!(c["force"].is_null(), "{name}: {c}");
                assert!(g["model_forces"].as_str().unwrap().starts_with("none"));
                continue;
            }
            let f: f64 = (0..3)
                .map(|k| num(&c["force"][k]).powi(2))
                .sum::<f64>()
                .sqrt();
            let palm = c["label"].as_str().unwrap().starts_with("palm");
            assert_eq!(f == 0.0, palm, "{name}: {c}");
        }
    }
}

/// A simulation's phases on the page: every frame, the phase's end equal to
/// the JSON's, the links where `hand frames` puts them, the fixture in the
/// closing only, and the phase's force-weighted wrench space.
#[test]
fn a_simulation_plays_back_with_the_engines_own_numbers() {
    let file = path(BOX);
    let (sim, doc) = simulated("view-sim", &[&file, "--trajectory"]);
    let (code, out, err, page) = view("view-sim-page", &[&file, "--sim", &sim]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 simulated"), "{out}");
    let d = data_of(&page);
    let g = &d["grasps"][0];
    let r = &doc["results"][0];
    let s = &g["sim"];
    assert_eq!(s["status"], r["status"]);
    assert_eq!(s["held"], r["held"]);
    for (k, phase) in ["closing", "release"].iter().enumerate() {
        let p = &s["phases"][k];
        let traj = r[phase]["trajectory"].as_array().unwrap();
        let frames = p["frames"].as_array().unwrap();
        assert_eq!(p["name"], *phase);
        assert_eq!(frames.len(), traj.len(), "{phase}: every frame");
        assert!(frames.len() <= handopt_sim::MAX_FRAMES);
        assert_eq!(num(&frames[0]["t"]), 0.0);
        assert!((num(&frames.last().unwrap()["t"]) - num(&r[phase]["time_s"])).abs() < 1e-9);
        // The last frame is the phase's end: its contacts are the JSON's.
        let last = frames.last().unwrap();
        let contacts = r[phase]["contacts"].as_array().unwrap();
        let flat = last["contacts"].as_array().unwrap();
        assert_eq!(flat.len(), 6 * contacts.len(), "{phase}");
        for (i, c) in contacts.iter().enumerate() {
            for k in 0..3 {
                assert!((num(&flat[6 * i + k]) - num(&c["p"][k])).abs() < 1e-6);
                assert!((num(&flat[6 * i + 3 + k]) - num(&c["force_n"][k])).abs() < 1e-4);
            }
            let fnorm: f64 = (0..3)
                .map(|k| num(&c["force_n"][k]) * num(&c["n"][k]))
                .sum();
            assert!(
                (fnorm - num(&c["normal_force"])).abs() < 1e-9,
                "force_n along n is the normal force"
            );
        }
        // The links at the phase's end are where `hand frames` puts them.
        let q: Vec<f64> = r[phase]["posture_rad"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect();
        let want = frames_at(&file, &q);
        let hand = TomlHand::load(Path::new(&file)).unwrap();
        for (i, j) in hand.body.joints.iter().enumerate() {
            let link = &hand.body.tree.links[hand.body.tree.joints[j.tree].child];
            let (_, m) = want.iter().find(|(n, _)| n == link).unwrap();
            for k in 0..3 {
                let got = num(&last["links"][6 * i + k]);
                assert!((got - m[4 * k + 3]).abs() < 1e-7, "{phase} {link}");
            }
        }
        // The fixture carries the object in the closing only.
        assert_eq!(last["fixture"].is_null(), k == 1, "{phase}");
        // The phase's wrench space: each contact's cone edges scaled by its
        // normal force (every force part f_n √(1 + μ²) long), contact by
        // contact; its Q_eps is the JSON's force-weighted one.
        let gws = p["gws_force"].as_array().unwrap();
        assert_eq!(p["gws_torque"].as_array().unwrap().len(), gws.len());
        assert!(
            !contacts.is_empty() && gws.len().is_multiple_of(contacts.len()),
            "{phase}"
        );
        let edges = gws.len() / contacts.len();
        let mu = num(&r["mu"]);
        for (i, c) in contacts.iter().enumerate() {
            let want = num(&c["normal_force"]) * (1.0 + mu * mu).sqrt();
            for e in &gws[edges * i..edges * (i + 1)] {
                let len = (0..3).map(|k| num(&e[k]).powi(2)).sum::<f64>().sqrt();
                assert!((len - want).abs() < 1e-5, "{phase}: {len} against {want}");
            }
        }
        assert_eq!(num(&p["q_eps"]), num(&r[phase]["q_eps"]));
    }
}

/// A simulation's JSON without its trajectories.
fn without_trajectories(mut v: Value) -> Value {
    for r in v["results"].as_array_mut().unwrap() {
        for p in ["closing", "release"] {
            if let Some(m) = r[p].as_object_mut() {
                m.remove("trajectory");
            }
        }
    }
    v
}

#[test]
fn recording_a_trajectory_changes_nothing_it_computes() {
    let file = path(BOX);
    let (_, plain) = simulated("traj-plain", &[&file, "--resist"]);
    let (_, with) = simulated("traj-with", &[&file, "--resist", "--trajectory"]);
    assert!(plain["results"][0]["closing"].get("trajectory").is_none());
    let t = with["results"][0]["release"]["trajectory"]
        .as_array()
        .unwrap();
    assert!(t.len() > 10, "{} frames", t.len());
    assert_eq!(without_trajectories(with), plain);
}

#[test]
fn the_bundled_hands_five_grasp_simulation_fits_in_five_megabytes() {
    let file = path(HAND);
    let (sim, _) = simulated("view-five", &[&file, "--trajectory"]);
    let (code, out, err, page) = view("view-five-page", &[&file, "--sim", &sim]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("5 grasps, 5 simulated"), "{out}");
    let bytes = std::fs::metadata(&page).unwrap().len() as usize;
    assert!(bytes < handopt_view::MAX_PAGE_BYTES, "{bytes} bytes");
}

#[test]
fn a_simulation_of_another_hand_grasp_or_joints_is_refused_by_name() {
    let hand = path(HAND);
    let (sim, doc) = simulated("view-bad", &[&path(BOX)]);
    let dir = temp_dir("view-bad-edits");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let (code, _, err, _) = view("view-bad-1", &[&hand, "--sim", &sim]);
    assert_eq!(code, 2);
    assert!(
        err.contains(": hand: a simulation of hand \"anthropomorphic16\""),
        "{err}"
    );
    // Of the right hand but an edited grasp, joints, posture.
    let box_file = path(BOX);
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut d = doc.clone();
        f(&mut d);
        serde_json::to_string(&d).unwrap()
    };
    let cases: [(&str, String, &str); 3] = [
        (
            "grasp.json",
            edit(&|d| d["results"][0]["grasp"] = "power".into()),
            "results[0].grasp: a grasp of two-finger-box (pinch); \"power\" is not one",
        ),
        (
            "joints.json",
            edit(&|d| d["results"][0]["joints"][0] = "jx".into()),
            "results[0].joints: the joints of two-finger-box (ja, jb)",
        ),
        (
            "posture.json",
            edit(&|d| {
                d["results"][0]["release"]["posture_rad"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "results[0].release.posture_rad: a posture of 2 joint angles",
        ),
    ];
    for (name, text, want) in cases {
        let p = write(name, &text);
        let (code, _, err, _) = view("view-bad-2", &[&box_file, "--sim", &p]);
        assert_eq!(code, 2, "{name}");
        assert!(err.contains(want), "{name}: {err}");
    }
    // Missing, truncated, not JSON, the wrong page name, an unknown grasp.
    let full = std::fs::read_to_string(&sim).unwrap();
    let truncated = write("truncated.json", &full[..full.len() / 2]);
    let missing = dir.join("none.json").display().to_string();
    for (args, want) in [
        (
            vec![box_file.as_str(), "--sim", truncated.as_str()],
            "the JSON of `handopt simulate --json` (EOF while parsing",
        ),
        (
            vec![box_file.as_str(), "--sim", missing.as_str()],
            "a readable file",
        ),
        (vec![box_file.as_str(), "--grasp", "nope"], "nope"),
    ] {
        let (code, _, err, _) = view("view-bad-3", &args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    let nowhere = dir.join("no/such/dir/view.html").display().to_string();
    let (code, _, err) = cli(&["view", &box_file, "--out", &nowhere]);
    assert_ne!(code, 0);
    assert!(
        err.contains(&format!("{nowhere}: ")) && !err.contains(".tmp"),
        "{err}"
    );
    let (code, _, err) = cli(&["view", &box_file, "--out", "view.svg"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--out: view.svg: a path ending in .html"),
        "{err}"
    );
}

/// The same in MuJoCo (tests/mujoco/run.sh runs it, with the venv).
#[test]
#[ignore = "needs MuJoCo: tests/mujoco/run.sh"]
fn mujoco_recording_a_trajectory_changes_nothing_it_computes() {
    let file = path(BOX);
    let mj = ["--engine", "mujoco"];
    let (_, plain) = simulated("mj-traj-plain", &[&file, mj[0], mj[1]]);
    let (sim, with) = simulated("mj-traj-with", &[&file, mj[0], mj[1], "--trajectory"]);
    let t = with["results"][0]["closing"]["trajectory"]
        .as_array()
        .unwrap();
    assert!(t.len() > 10, "{} frames", t.len());
    assert_eq!(without_trajectories(with), plain);
    let (code, _, err, page) = view("mj-view", &[&file, "--sim", &sim]);
    assert_eq!(code, 0, "{err}");
    assert!(
        data_of(&page)["grasps"][0]["sim"]["engine"]
            .as_str()
            .unwrap()
            .starts_with("mujoco ")
    );
}
