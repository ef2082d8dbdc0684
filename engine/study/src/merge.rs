//! The shards of a grid or sweep study (`handopt run --shard K/N`) merged
//! into one run directory, which is then resumed: every design replayed,
//! the report and plots written exactly as an unsharded run writes them.

use crate::run::{RunConfig, RunOutcome, Settings, StudyRun};
use handopt_core::{Error, Registry};
use handopt_optim::Shard;
use handopt_optim::rundir::{self, Manifest, RunDir, TraceRecord};
use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `--merge DIR…`: the shards' traces in the unsharded order (shard K's
/// j-th design is design K + N j) into a new run directory, then a resume of
/// it, which replays every design and writes the report and plots exactly as
/// an unsharded run would.
///
/// `threads` are the replay's (which stays quiet); a failure removes `target`,
/// so the same merge can be run again once its cause is fixed.
pub fn merge(
    registry: &Registry,
    shard_dirs: &[PathBuf],
    target: &Path,
    threads: Option<usize>,
    log: &mut dyn Write,
) -> Result<RunOutcome, Error> {
    let bad = |m: String| Error::setting("merge", m);
    let mut shards = Vec::new();
    for d in shard_dirs {
        let m = rundir::read_manifest(d)?;
        let shard = m
            .optimiser
            .config
            .get("shard")
            .and_then(|v| serde_json::from_value::<Shard>(v.clone()).ok());
        let Some(shard) = shard else {
            return Err(bad(format!(
                "{} is not a shard (a run of one shard K/N)",
                d.display()
            )));
        };
        let records = rundir::read_trace(&d.join("trace.jsonl"))?;
        // Each shard's designs are numbered 1, 2, … in its trace: a gap is
        // a deleted or damaged line, named here (the replay could only say
        // that the designs differ).
        if let Some((j, r)) = records.iter().enumerate().find(|(j, r)| r.i != j + 1) {
            return Err(Error::input(
                d.join("trace.jsonl").display().to_string(),
                format!("line {}", j + 1),
                format!(
                    "design {} of shard {shard} in order, got design {}: a line of this trace is missing, repeated or out of order; rerun this shard",
                    j + 1,
                    r.i
                ),
            ));
        }
        shards.push((d.clone(), m, shard, records));
    }
    let unsharded = |m: &Manifest| {
        let mut m = m.clone();
        if let Value::Object(o) = &mut m.optimiser.config {
            o.remove("shard");
        }
        m
    };
    let manifest = unsharded(&shards[0].1);
    let n = shards[0].2.n();
    let mut seen: Vec<Option<&PathBuf>> = vec![None; n];
    for (d, m, shard, _) in &shards {
        if unsharded(m) != manifest || shard.n() != n {
            return Err(bad(format!(
                "{} and {} are shards of different runs (script, seed, budget, space or shard count differ)",
                shards[0].0.display(),
                d.display()
            )));
        }
        if let Some(prev) = seen[shard.k()] {
            return Err(bad(format!(
                "shard {shard} twice: {} and {}",
                prev.display(),
                d.display()
            )));
        }
        seen[shard.k()] = Some(d);
    }
    let missing: Vec<String> = (0..n)
        .filter(|k| seen[*k].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(bad(format!("missing shards {}", missing.join(", "))));
    }
    // Global order: shard K's j-th record is design K + N j.
    let mut all: Vec<(usize, TraceRecord)> = shards
        .iter()
        .flat_map(|(_, _, shard, recs)| {
            recs.iter()
                .enumerate()
                .map(move |(j, r)| (shard.item(j), r.clone()))
        })
        .collect();
    all.sort_by_key(|(g, _)| *g);
    let mut dir = RunDir::create(target, &manifest)?;
    // From here the merged directory is ours: a failure removes it, so the
    // same merge can be run again once its cause is fixed.
    let written = dir_records(&mut dir, all);
    // The lock is released before the replay takes it again.
    drop(dir);
    let config = RunConfig {
        seed: manifest.seed,
        settings: Settings {
            threads,
            ..Settings::default()
        },
        ..RunConfig::default()
    };
    let result = written
        .and_then(|()| StudyRun::resume(registry, target, config, log))
        .and_then(|run| run.execute(&mut crate::stages::Quiet, log));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(target);
    }
    result
}

/// The merged trace appended to the new run directory, renumbered.
fn dir_records(dir: &mut RunDir, all: Vec<(usize, TraceRecord)>) -> Result<(), Error> {
    let mut best: Option<f64> = None;
    for (i, (_, mut r)) in all.into_iter().enumerate() {
        r.i = i + 1;
        if let Some(v) = r.values.as_ref().and_then(|v| v.first()) {
            best = Some(best.map_or(*v, |b| b.min(*v)));
        }
        r.best = best;
        dir.append(&r)?;
    }
    Ok(())
}
