//! The run directory (`handopt-run/1`), read and written here only:
//!
//! | file | type | written |
//! |---|---|---|
//! | `manifest.json` | [`Manifest`] | once, atomically, before the first evaluation |
//! | `trace.jsonl` | one [`TraceRecord`] a line | appended and flushed per evaluation: the checkpoint |
//! | `report.json` | [`Report`] | atomically at the end (also after Ctrl-C) |
//! | `lock` | the holder's pid | while a process runs in the directory |
//!
//! A trace whose last line a crash cut short is repaired on open (the partial
//! line is dropped, so the next record starts on a line of its own). A second
//! process is refused while the lock's holder is alive. Manifests written
//! before the schema key existed read as `handopt-run/1` (same fields).

use crate::runner::{Recorded, Scored, Termination};
use handopt_core::{DesignSpace, Error};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The schema of run directories.
pub const RUN_SCHEMA: &str = "handopt-run/1";

fn run_schema() -> String {
    RUN_SCHEMA.into()
}

/// A file the run depends on, with its content hash.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileHash {
    /// Path as given (absolute for inputs).
    pub path: String,
    /// FNV-1a 64 of the content, hex.
    pub hash: String,
}

impl FileHash {
    /// Hash the file at `path` now.
    pub fn of(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(Error::io_at(path))?;
        Ok(Self {
            path: path.display().to_string(),
            hash: fnv1a(&bytes),
        })
    }

    /// How the file differs from when it was hashed (None: unchanged).
    pub fn change(&self) -> Option<String> {
        match std::fs::read(&self.path).map(|b| fnv1a(&b)) {
            Ok(h) if h == self.hash => None,
            Ok(h) => Some(format!("{} (hash {} then, {h} now)", self.path, self.hash)),
            Err(e) => Some(format!("{} cannot be read any more: {e}", self.path)),
        }
    }

    /// `Err` naming the file when its content changed (or it is gone).
    pub fn check_unchanged(&self, what: &str) -> Result<(), Error> {
        let now = std::fs::read(&self.path).map(|b| fnv1a(&b));
        match now {
            Ok(h) if h == self.hash => Ok(()),
            Ok(h) => Err(Error::input(
                &self.path,
                "",
                format!(
                    "{what} changed since the run started (hash {h} now, {} then); a resumed run must see the same inputs: restore the file, or start a new run",
                    self.hash
                ),
            )),
            Err(e) => Err(Error::input(
                &self.path,
                "",
                format!("{what} of the run cannot be read any more: {e}"),
            )),
        }
    }
}

/// The optimiser of a run, as configured (the seed included).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimiserRecord {
    /// Registry name.
    pub name: String,
    /// Its configuration.
    pub config: Value,
}

/// `manifest.json`: everything needed to rebuild the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`RUN_SCHEMA`].
    #[serde(default = "run_schema")]
    pub schema: String,
    /// handopt's version.
    pub handopt_version: String,
    /// The study script.
    pub script: String,
    /// Its hash.
    pub script_hash: String,
    /// Seed of the optimiser.
    pub seed: u64,
    /// Distinct evaluations.
    pub budget: usize,
    /// The optimiser.
    pub optimiser: OptimiserRecord,
    /// The design space.
    pub space: DesignSpace,
    /// Names of the objectives.
    pub objectives: Vec<String>,
    /// Metric plugins loaded.
    #[serde(default)]
    pub plugins: Vec<FileHash>,
    /// Files the script read (hands).
    #[serde(default)]
    pub inputs: Vec<FileHash>,
    /// For a comparison script: the objective this run optimises (its label).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
}

/// One line of `trace.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceRecord {
    /// 1-based count of distinct evaluations.
    pub i: usize,
    /// The point.
    pub x: Vec<f64>,
    /// The named design.
    pub design: BTreeMap<String, f64>,
    /// Objective values, or `null` when it failed.
    pub values: Option<Vec<f64>>,
    /// Why it failed.
    #[serde(default)]
    pub error: Option<String>,
    /// The objective's report (per-grasp values).
    #[serde(default)]
    pub report: Option<Value>,
    /// Wall time (s).
    pub seconds: f64,
    /// Best first objective so far.
    pub best: Option<f64>,
}

impl TraceRecord {
    /// What the runner replays.
    pub fn recorded(&self) -> Recorded {
        Recorded {
            x: self.x.clone(),
            result: match &self.values {
                Some(v) => Ok(Scored {
                    values: v.clone(),
                    report: self.report.clone(),
                }),
                None => Err(self.error.clone().unwrap_or_else(|| "failed".into())),
            },
        }
    }
}

/// A design with its objective values (and report).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScoredDesign {
    /// The named design.
    pub design: BTreeMap<String, f64>,
    /// Objective values.
    pub values: Vec<f64>,
    /// The objective's report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<Value>,
}

/// `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Always [`RUN_SCHEMA`].
    #[serde(default = "run_schema")]
    pub schema: String,
    /// The study script.
    pub script: String,
    /// Seed.
    pub seed: u64,
    /// Why the run ended.
    pub termination: Termination,
    /// The best design, if any evaluation succeeded.
    pub best: Option<ScoredDesign>,
    /// The non-dominated designs (multi-objective optimisers).
    pub pareto_front: Vec<ScoredDesign>,
    /// Names of the objectives.
    pub objectives: Vec<String>,
    /// Distinct evaluations.
    pub evaluations: usize,
    /// Of which taken from the trace.
    pub replayed: usize,
    /// Proposals told.
    pub proposals: usize,
    /// Proposals answered from the cache.
    pub cache_hits: usize,
    /// Failed evaluations.
    pub failures: usize,
    /// Wall time of this process's part (s).
    pub seconds: f64,
    /// Worker threads.
    pub threads: usize,
    /// What the study's `finish` function returned for the best design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finish: Option<Value>,
}

/// FNV-1a, 64 bits: a content hash for manifests.
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Write a file atomically: a temporary sibling, flushed to disk, then renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let tmp = path.with_extension(format!(
        "{}.tmp{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    // Errors name the file asked for, not its temporary twin (a missing
    // directory read "view.html.tmp27287: No such file or directory").
    let mut f = File::create(&tmp).map_err(Error::io_at(path))?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .map_err(Error::io_at(path))?;
    std::fs::rename(&tmp, path).map_err(Error::io_at(path))
}

/// An open run directory: locked for this process until dropped.
#[derive(Debug)]
pub struct RunDir {
    dir: PathBuf,
    trace: File,
    lock: PathBuf,
}

impl RunDir {
    /// Start a new run in `dir` (created if needed); refused when it holds one.
    pub fn create(dir: &Path, manifest: &Manifest) -> Result<Self, Error> {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::setting(
                "out",
                format!(
                    "{}: a directory for the run (this path is a file)",
                    dir.display()
                ),
            ));
        }
        std::fs::create_dir_all(dir).map_err(Error::io_at(dir))?;
        let lock = take_lock(dir)?;
        let guard = LockGuard(lock.clone());
        if dir.join("trace.jsonl").exists() || dir.join("manifest.json").exists() {
            return Err(Error::RunExists(dir.to_path_buf()));
        }
        let text = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
        write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
        let trace = open_trace(&dir.join("trace.jsonl"))?;
        std::mem::forget(guard);
        Ok(Self {
            dir: dir.into(),
            trace,
            lock,
        })
    }

    /// Open a run to resume: lock it, read its manifest, repair and read its trace.
    pub fn resume(dir: &Path) -> Result<(Self, Manifest, Vec<TraceRecord>), Error> {
        let manifest = read_manifest(dir)?;
        let lock = take_lock(dir)?;
        let guard = LockGuard(lock.clone());
        let path = dir.join("trace.jsonl");
        let records = read_trace(&path)?;
        let trace = open_trace(&path)?;
        std::mem::forget(guard);
        Ok((
            Self {
                dir: dir.into(),
                trace,
                lock,
            },
            manifest,
            records,
        ))
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Append one record and flush it to disk.
    pub fn append(&mut self, r: &TraceRecord) -> Result<(), Error> {
        let line = serde_json::to_string(r).expect("a trace record serialises");
        let path = self.dir.join("trace.jsonl");
        writeln!(self.trace, "{line}")
            .and_then(|_| self.trace.flush())
            .map_err(Error::io_at(&path))
    }

    /// Write `report.json` atomically.
    pub fn write_report(&self, r: &Report) -> Result<(), Error> {
        let text = serde_json::to_string_pretty(r).expect("a report serialises");
        write_atomic(&self.dir.join("report.json"), text.as_bytes())
    }

    /// Write another output file of the run atomically.
    pub fn write_file(&self, name: &str, bytes: &[u8]) -> Result<(), Error> {
        write_atomic(&self.dir.join(name), bytes)
    }

    /// Remove a run that never got going (a script bug on its first
    /// evaluations): the directory is left as it was before.
    pub fn discard(self) {
        let dir = self.dir.clone();
        drop(self);
        for f in ["trace.jsonl", "manifest.json"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let _ = std::fs::remove_dir(&dir);
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.lock);
    }
}

struct LockGuard(PathBuf);

impl Drop for LockGuard {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Read `manifest.json` of a run directory.
pub fn read_manifest(dir: &Path) -> Result<Manifest, Error> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(Error::io_at(&path))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| {
        Error::input(
            path.display().to_string(),
            "",
            format!("not a handopt run manifest ({RUN_SCHEMA}): {e}"),
        )
    })?;
    if m.schema != RUN_SCHEMA {
        return Err(Error::input(
            path.display().to_string(),
            "schema",
            format!(
                "{RUN_SCHEMA} (this handopt reads only that), got {:?}",
                m.schema
            ),
        ));
    }
    Ok(m)
}

/// Whether `dir` holds a run (its manifest).
pub fn holds_run(dir: &Path) -> bool {
    dir.join("manifest.json").exists()
}

/// A run directory's `report.json`, if it has one (a run that stopped
/// before its first report has none).
pub fn read_report(dir: &Path) -> Result<Option<Report>, Error> {
    let path = dir.join("report.json");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(Error::io_at(&path))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| Error::input(path.display().to_string(), "", format!("a run report: {e}")))
}

/// Take `dir/lock`, or say who holds it. A lock whose process is gone
/// (a crash) is taken over.
fn take_lock(dir: &Path) -> Result<PathBuf, Error> {
    let path = dir.join("lock");
    for _ in 0..2 {
        match OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(mut f) => {
                let _ = write!(f, "{}", std::process::id());
                return Ok(path);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                let pid: Option<u32> = holder.trim().parse().ok();
                if pid.is_some_and(alive) {
                    return Err(Error::input(
                        dir.display().to_string(),
                        "",
                        format!(
                            "is in use by another handopt process (pid {}); wait for it to finish, or stop it first",
                            holder.trim()
                        ),
                    ));
                }
                // A stale lock (its process is gone): take it over.
                let _ = std::fs::remove_file(&path);
            }
            Err(e) => return Err(Error::io_at(&path)(e)),
        }
    }
    Err(Error::input(
        dir.display().to_string(),
        "",
        "its lock cannot be taken (another process keeps recreating it)",
    ))
}

/// Whether process `pid` exists (Linux: /proc; elsewhere assume it does,
/// which refuses a stale lock instead of sharing a live one).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    if proc.is_dir() {
        proc.join(pid.to_string()).exists()
    } else {
        true
    }
}

fn open_trace(path: &Path) -> Result<File, Error> {
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(Error::io_at(path))
}

/// The records of a trace. A last line without its newline is what a crash
/// mid-write leaves: it is cut off the file so that appending starts on a
/// fresh line, and it is not replayed. Any other bad line is an error naming it.
pub fn read_trace(path: &Path) -> Result<Vec<TraceRecord>, Error> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .map_err(Error::io_at(path))?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes).map_err(Error::io_at(path))?;
    let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    if complete < bytes.len() {
        f.set_len(complete as u64).map_err(Error::io_at(path))?;
        f.seek(SeekFrom::End(0)).map_err(Error::io_at(path))?;
    }
    let text = String::from_utf8_lossy(&bytes[..complete]);
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let r: TraceRecord = serde_json::from_str(line).map_err(|e| {
            Error::input(
                path.display().to_string(),
                format!("line {}", i + 1),
                format!("not a trace record: {e}"),
            )
        })?;
        out.push(r);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("handopt-rundir-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn manifest() -> Manifest {
        Manifest {
            schema: RUN_SCHEMA.into(),
            handopt_version: "0".into(),
            script: "s.rhai".into(),
            script_hash: "0".into(),
            seed: 1,
            budget: 3,
            optimiser: OptimiserRecord {
                name: "grid".into(),
                config: Value::Null,
            },
            space: DesignSpace::default(),
            objectives: vec!["f".into()],
            plugins: vec![],
            inputs: vec![],
            unit: None,
        }
    }

    fn record(i: usize) -> TraceRecord {
        TraceRecord {
            i,
            x: vec![i as f64],
            design: BTreeMap::from([("a".to_string(), i as f64)]),
            values: Some(vec![0.5 * i as f64]),
            error: None,
            report: None,
            seconds: 0.0,
            best: Some(0.5),
        }
    }

    #[test]
    fn a_trace_cut_mid_line_resumes_and_keeps_appending_on_fresh_lines() {
        let d = tmp("cut");
        let mut r = RunDir::create(&d, &manifest()).unwrap();
        r.append(&record(1)).unwrap();
        r.append(&record(2)).unwrap();
        drop(r);
        // A crash in the middle of the third record.
        let mut f = OpenOptions::new()
            .append(true)
            .open(d.join("trace.jsonl"))
            .unwrap();
        write!(f, "{{\"i\":3,\"x\":[3.0],\"desi").unwrap();
        drop(f);
        let (mut r, m, recs) = RunDir::resume(&d).unwrap();
        assert_eq!(m, manifest());
        assert_eq!(recs, vec![record(1), record(2)]);
        r.append(&record(3)).unwrap();
        drop(r);
        let (_, _, recs) = RunDir::resume(&d).unwrap();
        assert_eq!(recs, vec![record(1), record(2), record(3)]);
    }

    #[test]
    fn a_directory_in_use_is_refused_naming_its_holder_and_a_stale_lock_is_taken_over() {
        let d = tmp("lock");
        let r = RunDir::create(&d, &manifest()).unwrap();
        let e = RunDir::resume(&d).unwrap_err().to_string();
        assert!(
            e.contains("in use") && e.contains(&std::process::id().to_string()),
            "{e}"
        );
        drop(r);
        assert!(!d.join("lock").exists());
        // A lock left by a process that no longer exists.
        std::fs::write(d.join("lock"), "4294967").unwrap();
        assert!(RunDir::resume(&d).is_ok());
        let e = RunDir::create(&d, &manifest()).unwrap_err().to_string();
        assert!(e.contains("already holds a run"), "{e}");
    }

    #[test]
    fn a_manifest_without_a_schema_reads_and_another_schema_is_refused() {
        let d = tmp("schema");
        std::fs::create_dir_all(&d).unwrap();
        let mut v = serde_json::to_value(manifest()).unwrap();
        v.as_object_mut().unwrap().remove("schema");
        std::fs::write(d.join("manifest.json"), v.to_string()).unwrap();
        assert_eq!(read_manifest(&d).unwrap(), manifest());
        v["schema"] = "handopt-run/9".into();
        std::fs::write(d.join("manifest.json"), v.to_string()).unwrap();
        let e = read_manifest(&d).unwrap_err().to_string();
        assert!(
            e.contains("handopt-run/1") && e.contains("handopt-run/9"),
            "{e}"
        );
    }
}
