//! Reading a closing simulation for a view: the JSON `handopt simulate
//! --json` prints (or `simulate --out DIR` writes as `simulate.json`),
//! checked against the hand it is shown on — its hand, its grasps, its
//! joints, every frame's posture — and refused by name where it is not.

use handopt_core::{Error, HandModel};
use handopt_model::TomlHand;
use handopt_sim::{Frame, FrameContact, SimContact};
use serde::Deserialize;
use std::path::Path;

/// The most bytes a simulation file may have (a five-grasp trajectory of
/// the bundled hand is ≈ 2 MB).
pub const MAX_SIM_BYTES: u64 = 256 << 20;

/// What a view reads of `simulate --json`.
#[derive(Clone, Debug, Deserialize)]
pub struct SimDoc {
    pub hand: String,
    pub results: Vec<SimRun>,
}

/// One grasp's result.
#[derive(Clone, Debug, Deserialize)]
pub struct SimRun {
    pub grasp: String,
    pub status: String,
    pub held: bool,
    pub joints: Vec<String>,
    pub closing: SimPhase,
    pub release: Option<SimPhase>,
    #[serde(default)]
    pub resist: Option<Option<ResistDoc>>,
    pub resist_reason: Option<String>,
    pub settings: SettingsDoc,
    pub tendon_force_n: Option<f64>,
    pub stroke_m: Option<f64>,
    pub drive_torque_nm: Option<f64>,
}

impl SimRun {
    /// Its effort, as a reader says it.
    pub fn effort(&self) -> String {
        handopt_sim::EffortUsed::phrase(self.tendon_force_n, self.stroke_m, self.drive_torque_nm)
    }
}

/// The engine a result names.
#[derive(Clone, Debug, Deserialize)]
pub struct SettingsDoc {
    pub engine: String,
}

/// A phase at its end, and its frames.
#[derive(Clone, Debug, Deserialize)]
pub struct SimPhase {
    pub status: String,
    pub time_s: f64,
    pub q_eps: f64,
    pub contacts: Vec<SimContact>,
    pub posture_rad: Vec<f64>,
    pub object_center_m: [f64; 3],
    pub object_rotation: [f64; 4],
    pub object_displacement_m: f64,
    pub object_turn_rad: f64,
    pub fixture_force_n: Option<[f64; 3]>,
    pub fixture_moment_nm: Option<[f64; 3]>,
    pub trajectory: Option<Vec<Frame>>,
}

impl SimPhase {
    /// Its end as a frame.
    pub fn end(&self) -> Frame {
        Frame {
            t_s: self.time_s,
            posture_rad: self.posture_rad.clone(),
            object_center_m: self.object_center_m,
            object_rotation: self.object_rotation,
            object_displacement_m: self.object_displacement_m,
            object_turn_rad: self.object_turn_rad,
            contacts: self.contacts.iter().map(FrameContact::from).collect(),
            fixture: self
                .fixture_force_n
                .zip(self.fixture_moment_nm)
                .map(|(f, m)| [f[0], f[1], f[2], m[0], m[1], m[2]]),
        }
    }
}

/// The resistance.
#[derive(Clone, Debug, Deserialize)]
pub struct ResistDoc {
    pub directions: Vec<ResistDirectionDoc>,
}

/// One direction.
#[derive(Clone, Debug, Deserialize)]
pub struct ResistDirectionDoc {
    pub wrench: [f64; 6],
    pub resisted: f64,
    pub limit: String,
}

/// Read a simulation file and check it is of this hand: its hand, each
/// result's grasp and joints, and every frame's posture; errors name the
/// file and what does not match.
pub fn read(path: &Path, hand: &TomlHand) -> Result<Vec<SimRun>, Error> {
    let file = path.display().to_string();
    let bad = |key: &str, what: String| Error::input(&file, key, what);
    let meta = std::fs::metadata(path).map_err(|e| bad("", format!("a readable file: {e}")))?;
    if !meta.is_file() || meta.len() > MAX_SIM_BYTES {
        return Err(bad(
            "",
            format!(
                "a regular file of at most {} MiB (the JSON of `handopt simulate --json`)",
                MAX_SIM_BYTES >> 20
            ),
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| bad("", format!("UTF-8 text: {e}")))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad("", format!("the JSON of `handopt simulate --json` ({e})")))?;
    from_value(&v, hand, &file)
}

/// [`read`] of a parsed document; errors name `file`.
pub fn from_value(
    v: &serde_json::Value,
    hand: &TomlHand,
    file: &str,
) -> Result<Vec<SimRun>, Error> {
    let bad = |key: &str, what: String| Error::input(file, key, what);
    let doc = SimDoc::deserialize(v)
        .map_err(|e| bad("", format!("the JSON of `handopt simulate --json` ({e})")))?;
    if doc.hand != hand.spec.name {
        return Err(bad(
            "hand",
            format!(
                "a simulation of hand {:?} ({}); this one is of {:?}",
                hand.spec.name, hand.file, doc.hand
            ),
        ));
    }
    let (grasps, joints) = (hand.grasps(), hand.body.names());
    for (i, r) in doc.results.iter().enumerate() {
        let key = format!("results[{i}]");
        if !grasps.contains(&r.grasp) {
            return Err(bad(
                &format!("{key}.grasp"),
                format!(
                    "a grasp of {} ({}); {:?} is not one",
                    hand.spec.name,
                    grasps.join(", "),
                    r.grasp
                ),
            ));
        }
        if r.joints != joints {
            return Err(bad(
                &format!("{key}.joints"),
                format!("the joints of {} ({})", hand.spec.name, joints.join(", ")),
            ));
        }
        check_postures(r, joints.len()).map_err(|k| {
            bad(
                &format!("{key}.{k}"),
                format!("a posture of {} joint angles", joints.len()),
            )
        })?;
    }
    Ok(doc.results)
}

/// The first phase or frame whose posture is not `n` angles long.
fn check_postures(r: &SimRun, n: usize) -> Result<(), String> {
    for (name, p) in [
        ("closing", Some(&r.closing)),
        ("release", r.release.as_ref()),
    ] {
        let Some(p) = p else { continue };
        if p.posture_rad.len() != n {
            return Err(format!("{name}.posture_rad"));
        }
        for (k, f) in p.trajectory.iter().flatten().enumerate() {
            if f.posture_rad.len() != n {
                return Err(format!("{name}.trajectory[{k}].posture_rad"));
            }
        }
    }
    Ok(())
}
