//! The one table from the libraries' settings to this program's flags.
//!
//! A library names a setting by its field (`Error::setting("dt_s", …)` is
//! `options: dt_s: …`), never by a flag: the same check serves the command
//! line, a script's options map and any other caller. The command line shows
//! each such problem under its flag (`--dt: …`) here, once, for every
//! command; renaming a flag is one line of this table.

use handopt_core::{Error, OPTIONS, Problem};

/// A library's place for settings.
const PRELOAD: &str = "preload";
/// Keys that pass through under the flag (`--set mu=…`, `--posture joint=…`).
const ANY: &str = "*";

/// (place, key, flag): a problem at `place`/`key` is shown as the flag's.
const FLAGS: &[(&str, &str, &str)] = &[
    // handopt simulate, crosscheck (handopt_sim::SimOptions).
    (OPTIONS, "tendon_force_n", "--tendon-force"),
    (OPTIONS, "stroke_m", "--stroke"),
    (OPTIONS, "drive_torque_nm", "--drive-torque"),
    (OPTIONS, "open_rad", "--open"),
    (OPTIONS, "max_time_s", "--max-time"),
    (OPTIONS, "dt_s", "--dt"),
    (OPTIONS, "contact_hz", "--contact-hz"),
    (OPTIONS, "damping_nms_per_rad", "--damping"),
    (OPTIONS, "iterations", "--iterations"),
    (OPTIONS, "protocol", "--protocol"),
    (OPTIONS, "gravity", "--gravity"),
    (OPTIONS, "shake", "--shake"),
    (OPTIONS, "multibody", "--multibody"),
    (OPTIONS, "resist", "--resist"),
    (OPTIONS, "trajectory", "--trajectory"),
    (OPTIONS, "resist_directions", "--directions"),
    (OPTIONS, "resist_seed", "--resist-seed"),
    (OPTIONS, "resist_rate_n_per_s", "--resist-rate"),
    (OPTIONS, "resist_cap_n", "--resist-cap"),
    (OPTIONS, "engine", "--engine"),
    (OPTIONS, "mujoco_iterations", "--mujoco-iterations"),
    (OPTIONS, "mujoco_noslip_iterations", "--mujoco-noslip"),
    (OPTIONS, "python", "--python"),
    // handopt run, compare (handopt_study, handopt_optim::rundir).
    (OPTIONS, "out", "--out"),
    (OPTIONS, "shard", "--shard"),
    (OPTIONS, "unit", "--unit"),
    (OPTIONS, "merge", "--merge"),
    (OPTIONS, "budget", "--budget"),
    // handopt physics-stats (handopt_study::physics_stats::Settings).
    (OPTIONS, "primary", "--primary"),
    (OPTIONS, "resamples", "--resamples"),
    (OPTIONS, "permutations", "--permutations"),
    (OPTIONS, "judged", "--judge"),
    // Every command that loads plugins.
    (OPTIONS, "plugins", "--plugin"),
    // handopt preload (handopt_metrics::preload::PreloadOptions).
    (PRELOAD, "method", "--method"),
    (PRELOAD, "aggregate", "--aggregate"),
    (PRELOAD, "step", "--step"),
    // Metric parameters (MetricParams::set) and postures by joint.
    ("params", ANY, "--set"),
    ("posture", ANY, "--posture"),
];

/// The flag of the setting `key` at `place`, if it has one.
pub fn flag(place: &str, key: &str) -> Option<&'static str> {
    entry(place, key).map(|f| f.2)
}

fn entry(place: &str, key: &str) -> Option<&'static (&'static str, &'static str, &'static str)> {
    FLAGS
        .iter()
        .find(|&&(p, k, _)| p == place && (k == ANY || k == key))
}

/// The problem shown under its flag, if a setting's.
fn flag_of(p: &Problem) -> Option<Problem> {
    entry(&p.file, &p.key).map(|&(_, key, flag)| Problem {
        file: flag.to_string(),
        key: if key == ANY {
            p.key.clone()
        } else {
            String::new()
        },
        message: p.message.clone(),
    })
}

/// `e` with every setting's problem shown under its flag.
pub fn named(e: Error) -> Error {
    match e {
        Error::Input(ps) => {
            Error::Input(ps.into_iter().map(|p| flag_of(&p).unwrap_or(p)).collect())
        }
        e => e,
    }
}
