//! MuJoCo as an [`Engine`]: the model `hand export --mjcf --grasp G`
//! writes, stepped by `scripts/mujoco/worker.py` in a long-lived Python
//! worker over a pipe (one JSON line each way per run of steps).
//!
//! Why a worker and not the C library: the PyPI wheel is the one MuJoCo
//! build the registries carry, its Python API is stable across releases
//! where the C structs' layout is not, and a run of steps per request keeps
//! the pipe off the per-step path. The worker only steps; every threshold
//! of the protocol arrives with the request ([`crate::engine`]).

use crate::contacts::{ContactReading, SimContact};
use crate::engine::{Advanced, Ended, Engine, LoadRamp, ObjectState, Watch};
use crate::options::SimOptions;
use handopt_core::Error;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

/// The worker, carried in the binary.
const WORKER_PY: &str = include_str!("../../../scripts/mujoco/worker.py");

/// The worker's exit status when its Python has no MuJoCo.
const NO_MUJOCO: i32 = 4;

/// How to get a Python with MuJoCo, for the messages.
pub const INSTALL: &str = "`bash scripts/mujoco/setup.sh` makes target/mujoco-venv with the mujoco and numpy packages from PyPI; or give --python PY (a Python with `pip install mujoco numpy`)";

/// The Python that runs MuJoCo: the option's, else `$HANDOPT_MUJOCO_PYTHON`,
/// else the venv `scripts/mujoco/setup.sh` makes (in the `target/` the
/// binary is in, or the working directory's), else `python3`.
pub fn python(opts: &SimOptions) -> PathBuf {
    if let Some(p) = &opts.python {
        return p.clone();
    }
    if let Some(p) = std::env::var_os("HANDOPT_MUJOCO_PYTHON").filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    let venv = |target: &std::path::Path| target.join("mujoco-venv/bin/python");
    // target/release/handopt, target/debug/deps/<test>: up to `target/`.
    let exe = std::env::current_exe().unwrap_or_default();
    let beside_binary = exe.ancestors().skip(1).take(3).map(venv);
    let under_cwd = std::iter::once(venv(std::path::Path::new("target")));
    beside_binary
        .chain(under_cwd)
        .find(|p| p.is_file())
        .unwrap_or_else(|| PathBuf::from("python3"))
}

/// A worker process.
struct Worker {
    child: Child,
    to: ChildStdin,
    from: BufReader<ChildStdout>,
    /// The last of what it printed to stderr.
    said: Arc<Mutex<String>>,
    python: PathBuf,
    /// It has replied once: a death from now on is MuJoCo's, not the Python's.
    answered: bool,
    /// Every request so far had its reply (so it may serve another model).
    healthy: bool,
}

impl Worker {
    fn start(python: PathBuf) -> Result<Worker, Error> {
        let mut child = Command::new(&python)
            .arg("-u")
            .arg("-c")
            .arg(WORKER_PY)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| missing(&python, &e.to_string()))?;
        let said = Arc::new(Mutex::new(String::new()));
        if let Some(mut err) = child.stderr.take() {
            let said = said.clone();
            // Drained as it comes, so a chatty MuJoCo never blocks the worker.
            std::thread::spawn(move || {
                let mut buf = [0u8; 4096];
                while let Ok(n) = err.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    let mut s = said.lock().unwrap_or_else(|e| e.into_inner());
                    s.push_str(&String::from_utf8_lossy(&buf[..n]));
                    if s.len() > 16_384 {
                        let cut = s.len() - 8192;
                        let cut = (cut..s.len()).find(|&i| s.is_char_boundary(i)).unwrap_or(0);
                        s.drain(..cut);
                    }
                }
            });
        }
        let (Some(to), Some(from)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(Error::Failed("the MuJoCo worker has no pipes".into()));
        };
        Ok(Worker {
            child,
            to,
            from: BufReader::new(from),
            said,
            python,
            answered: false,
            healthy: true,
        })
    }

    /// One request and its reply; a reply with `error` is the worker's
    /// refusal, a closed pipe its death (with what it printed).
    fn call(&mut self, req: &Value) -> Result<Value, Error> {
        let mut line = serde_json::to_string(req).map_err(|e| Error::Failed(e.to_string()))?;
        line.push('\n');
        let mut reply = String::new();
        let sent = self
            .to
            .write_all(line.as_bytes())
            .and_then(|_| self.to.flush());
        let got = sent.and_then(|_| self.from.read_line(&mut reply));
        if !matches!(got, Ok(n) if n > 0) {
            self.healthy = false;
            return Err(self.died());
        }
        self.answered = true;
        let v: Value = serde_json::from_str(&reply).map_err(|e| {
            self.healthy = false;
            Error::Failed(format!(
                "the MuJoCo worker replied what handopt cannot read: {e}"
            ))
        })?;
        if let Some(why) = v.get("error").and_then(Value::as_str) {
            return Err(Error::Failed(format!("MuJoCo: {why}")));
        }
        Ok(v)
    }

    fn died(&mut self) -> Error {
        let status = self.child.wait().ok();
        // The stderr thread drains what is left.
        std::thread::sleep(std::time::Duration::from_millis(50));
        let said = self.said.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let last = said
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| !l.is_empty())
            .unwrap_or("")
            .to_string();
        if !self.answered || status.and_then(|s| s.code()) == Some(NO_MUJOCO) {
            let why = match (last.is_empty(), status) {
                (false, _) => last,
                (true, Some(s)) => format!("it exited with {s} and printed nothing"),
                (true, None) => "it printed nothing".into(),
            };
            return missing(&self.python, &why);
        }
        Error::Failed(format!(
            "the MuJoCo worker ({}) stopped: {last}",
            self.python.display()
        ))
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Idle healthy workers: a worker's start (the Python, MuJoCo's import:
/// ≈ 0.25 s of CPU) is paid once per thread of a run, not once per grasp.
/// A worker loads each model afresh (its `load` replaces the last model
/// and all its data), so a reused one steps as a new one does.
static IDLE: Mutex<Vec<Worker>> = Mutex::new(Vec::new());

/// At most this many idle workers are kept (the others stop).
const MAX_IDLE: usize = 16;

/// A worker of `python`: an idle one, else a new one.
fn take(python: PathBuf) -> Result<Worker, Error> {
    let mut idle = IDLE.lock().unwrap_or_else(|e| e.into_inner());
    match idle.iter().position(|w| w.python == python) {
        Some(i) => Ok(idle.swap_remove(i)),
        None => {
            drop(idle);
            Worker::start(python)
        }
    }
}

/// Stop every idle worker (each killed and waited for): the binary calls
/// it before it exits, so that no worker outlives its command.
pub fn stop_idle_workers() {
    let idle = std::mem::take(&mut *IDLE.lock().unwrap_or_else(|e| e.into_inner()));
    drop(idle);
}

/// A worker lent to one model's worlds (the root and its forks), idle
/// again when the last of them is dropped, unless a request failed.
struct Lease(Option<Worker>);

impl Lease {
    fn worker(&mut self) -> &mut Worker {
        // Some until the lease is dropped.
        self.0
            .as_mut()
            .expect("a lease holds its worker until dropped")
    }
}

impl Drop for Lease {
    fn drop(&mut self) {
        if let Some(w) = self.0.take().filter(|w| w.healthy) {
            let mut idle = IDLE.lock().unwrap_or_else(|e| e.into_inner());
            if idle.len() < MAX_IDLE {
                idle.push(w);
            }
        }
    }
}

/// No Python, or no MuJoCo in it: exit 2, saying how to install it.
fn missing(python: &std::path::Path, why: &str) -> Error {
    Error::input(
        "--python",
        python.display().to_string(),
        format!("a Python with MuJoCo for --engine mujoco ({INSTALL}): {why}"),
    )
}

/// What the model says of its own settings (for the JSON's `settings`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MujocoSettings {
    /// `mujoco.__version__`.
    pub version: String,
    /// Solver iterations and the no-slip pass's (`opt.iterations`,
    /// `opt.noslip_iterations`).
    pub iterations: usize,
    pub noslip_iterations: usize,
    /// The object geom's `solref` and `solimp` (its contacts').
    pub solref: Vec<f64>,
    pub solimp: Vec<f64>,
    /// `opt.cone`: `elliptic` or `pyramidal`.
    pub cone: String,
}

/// One MuJoCo data (a world) in a worker; forks share the worker.
pub(crate) struct MjWorld {
    worker: Arc<Mutex<Lease>>,
    data: u64,
    state: State,
    gravity: Vector3<f64>,
    mass: f64,
    /// The links in reading order: the palm, then the hand's joints.
    links: Arc<Vec<String>>,
    pub settings: MujocoSettings,
}

#[derive(Clone, Debug, Deserialize)]
struct State {
    q: Vec<f64>,
    x: [f64; 3],
    r: [f64; 4],
    v: [f64; 3],
    w: [f64; 3],
}

#[derive(Deserialize)]
struct Loaded {
    timestep: f64,
    mass: f64,
    state: State,
    settings: MujocoSettings,
}

#[derive(Deserialize)]
struct Ran {
    steps: usize,
    ended: String,
    load: f64,
    v_before: [f64; 3],
    state: State,
}

/// One force-bearing MuJoCo contact of the object (world; on the object).
#[derive(Deserialize)]
struct RawContact {
    link: String,
    p: [f64; 3],
    n: [f64; 3],
    f: [f64; 3],
    m: [f64; 3],
    dist: f64,
}

fn parse<T: for<'de> Deserialize<'de>>(v: Value, what: &str) -> Result<T, Error> {
    serde_json::from_value(v)
        .map_err(|e| Error::Failed(format!("the MuJoCo worker's {what} reply: {e}")))
}

impl MjWorld {
    /// Load the exported model `xml` in a worker (an idle one of the same
    /// Python, else a new one), at its keyframe
    /// `open` (the object held), with the hand's joints `joints` read in
    /// this order.
    pub fn load(xml: &str, joints: &[String], opts: &SimOptions) -> Result<MjWorld, Error> {
        let request = json!({"op": "load", "xml": xml, "joints": joints});
        let mut worker = take(python(opts))?;
        let reused = worker.answered;
        let mut got = worker.call(&request);
        if got.is_err() && reused && !worker.healthy {
            // An idle worker that died while it waited (killed from
            // outside): a new one, as if none had been idle.
            worker = Worker::start(python(opts))?;
            got = worker.call(&request);
        }
        let reply = got.map_err(|e| match e {
            // The worker replied (it runs, with MuJoCo): the exported model
            // is what MuJoCo would not compile.
            Error::Failed(why) if worker.answered && worker.healthy => Error::Failed(format!(
                "MuJoCo refused the exported model (a defect of the export; {why})"
            )),
            e => e,
        })?;
        let l: Loaded = parse(reply, "load")?;
        if l.timestep != opts.dt_s {
            return Err(Error::Failed(format!(
                "the exported model's time step is {} s, not the {} s asked",
                l.timestep, opts.dt_s
            )));
        }
        let links = std::iter::once("palm".to_string())
            .chain(joints.iter().cloned())
            .collect();
        Ok(MjWorld {
            worker: Arc::new(Mutex::new(Lease(Some(worker)))),
            data: 0,
            state: l.state,
            gravity: Vector3::zeros(),
            mass: l.mass,
            links: Arc::new(links),
            settings: l.settings,
        })
    }

    fn call(&self, mut req: Value) -> Result<Value, Error> {
        req["data"] = json!(self.data);
        self.worker
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .worker()
            .call(&req)
    }
}

impl Drop for MjWorld {
    fn drop(&mut self) {
        if self.data != 0 {
            let _ = self.call(json!({"op": "free"}));
        }
    }
}

impl Engine for MjWorld {
    fn advance(
        &mut self,
        steps: usize,
        ramp: Option<&LoadRamp>,
        watch: &Watch,
    ) -> Result<Advanced, Error> {
        let ramp = ramp.map(|r| {
            json!({"force": r.force.as_slice(), "torque": r.torque.as_slice(),
                   "k0": r.k0, "per_step": r.per_step, "until": r.until})
        });
        let leave = watch.leave.map(
            |l| json!({"x0": l.x0.as_slice(), "r0": l.r0, "distance": l.distance, "turn": l.turn}),
        );
        let req = json!({"op": "advance", "steps": steps, "ramp": ramp,
            "watch": {"origin": watch.origin.as_slice(), "lost_m": watch.lost_m, "leave": leave}});
        let r: Ran = parse(self.call(req)?, "advance")?;
        self.state = r.state;
        let ended = match r.ended.as_str() {
            "ran" => Ended::Ran,
            "diverged" => Ended::Diverged,
            "lost" => Ended::Lost,
            "left" => Ended::Left,
            other => {
                return Err(Error::Failed(format!(
                    "the MuJoCo worker ended a run '{other}'"
                )));
            }
        };
        Ok(Advanced {
            steps: r.steps,
            ended,
            load: r.load,
            v_before: Vector3::from(r.v_before),
        })
    }

    fn object(&self) -> ObjectState {
        let s = &self.state;
        ObjectState {
            x: Vector3::from(s.x),
            r: s.r,
            v: Vector3::from(s.v),
            w: Vector3::from(s.w),
        }
    }

    fn mass(&self) -> f64 {
        self.mass
    }

    fn angles(&self) -> Vec<f64> {
        self.state.q.clone()
    }

    fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    fn set_gravity(&mut self, dir: Option<Vector3<f64>>) -> Result<(), Error> {
        self.gravity = dir.map_or(Vector3::zeros(), |d| d * 9.81);
        self.call(json!({"op": "gravity", "g": self.gravity.as_slice()}))?;
        Ok(())
    }

    fn release(&mut self) -> Result<(), Error> {
        #[derive(Deserialize)]
        struct Released {
            state: State,
        }
        let r: Released = parse(self.call(json!({"op": "release"}))?, "release")?;
        self.state = r.state;
        Ok(())
    }

    fn read(&self, mu: f64) -> Result<ContactReading, Error> {
        #[derive(Deserialize)]
        struct Contacts {
            contacts: Vec<RawContact>,
        }
        let c: Contacts = parse(self.call(json!({"op": "contacts"}))?, "contacts")?;
        Ok(merge(&self.links, &c.contacts, mu))
    }

    fn fork(&self) -> Result<Self, Error> {
        #[derive(Deserialize)]
        struct Forked {
            data: u64,
        }
        let f: Forked = parse(self.call(json!({"op": "fork"}))?, "fork")?;
        Ok(MjWorld {
            worker: self.worker.clone(),
            data: f.data,
            state: self.state.clone(),
            gravity: self.gravity,
            mass: self.mass,
            links: self.links.clone(),
            settings: self.settings.clone(),
        })
    }
}

/// MuJoCo's contacts merged per link as rapier's are: the force-weighted
/// point and normal, the summed force, the moment about the normal at the
/// point; in `links` order.
fn merge(links: &[String], raw: &[RawContact], mu: f64) -> ContactReading {
    let mut out = ContactReading::empty();
    for link in links {
        let mine: Vec<&RawContact> = raw.iter().filter(|c| &c.link == link).collect();
        let n_in = |c: &RawContact| Vector3::from(c.n);
        let weight = |c: &RawContact| Vector3::from(c.f).dot(&n_in(c)).max(0.0);
        let fn_sum: f64 = mine.iter().map(|c| weight(c)).sum();
        if fn_sum <= 0.0 {
            continue;
        }
        let p = mine
            .iter()
            .fold(Vector3::zeros(), |a, c| a + Vector3::from(c.p) * weight(c))
            / fn_sum;
        let nsum = mine
            .iter()
            .fold(Vector3::zeros(), |a, c| a + n_in(c) * weight(c));
        let n = nsum.try_normalize(1e-15).unwrap_or(Vector3::z());
        let f: Vector3<f64> = mine.iter().map(|c| Vector3::from(c.f)).sum();
        let moment: f64 = mine
            .iter()
            .map(|c| {
                let fc = Vector3::from(c.f);
                (Vector3::from(c.p) - p).cross(&fc).dot(&n) + Vector3::from(c.m).dot(&n)
            })
            .sum();
        let nearest = mine.iter().map(|c| c.dist).fold(f64::INFINITY, f64::min);
        let c = SimContact {
            link: link.clone(),
            p: [p.x, p.y, p.z],
            n: [n.x, n.y, n.z],
            normal_force: f.dot(&n),
            tangential_force: (f - n * f.dot(&n)).norm(),
            normal_moment_nm: moment,
            at_friction_limit: false,
            force: f,
        };
        out.push(c, mine.len(), nearest, mu);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(link: &str, p: [f64; 3], f: [f64; 3], dist: f64) -> RawContact {
        RawContact {
            link: link.into(),
            p,
            n: [0.0, 0.0, 1.0],
            f,
            m: [0.0; 3],
            dist,
        }
    }

    /// Two MuJoCo points of one link merge as rapier's do: the
    /// force-weighted point, the summed force, the moment of their
    /// tangential forces about the normal at that point; links in the
    /// hand's order, a link with no force left out.
    #[test]
    fn mujoco_points_merge_per_link() {
        let links = ["palm".to_string(), "a".into(), "b".into()];
        let points = [
            raw("b", [0.0, 0.0, 0.0], [0.0, 0.0, 3.0], -1e-4),
            raw("a", [-0.01, 0.0, 0.0], [0.0, -0.1, 1.0], -2e-5),
            raw("a", [0.01, 0.0, 0.0], [0.0, 0.1, 3.0], -6e-5),
        ];
        let r = merge(&links, &points, 0.5);
        let names: Vec<&str> = r.contacts.iter().map(|c| c.link.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        let a = &r.contacts[0];
        assert!((a.p[0] - 0.005).abs() < 1e-15, "{:?}", a.p);
        assert_eq!(a.normal_force, 4.0);
        assert!(a.tangential_force.abs() < 1e-15);
        // (−0.015)·(−0.1) + 0.005·0.1 about +z at x = 0.005.
        assert!(
            (a.normal_moment_nm - 0.002).abs() < 1e-15,
            "{}",
            a.normal_moment_nm
        );
        assert_eq!(r.per_link["a"], 2);
        assert!((r.max_penetration_m - 1e-4).abs() < 1e-18);
        assert!(!a.at_friction_limit);
    }

    /// The rapier version the results name is the one Cargo.lock builds.
    #[test]
    fn the_rapier_version_named_is_the_one_built() {
        let lock =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../Cargo.lock"))
                .expect("Cargo.lock");
        let entry = lock
            .split("[[package]]")
            .find(|p| p.contains("name = \"rapier3d-f64\""))
            .expect("rapier3d-f64 in Cargo.lock");
        assert!(
            entry.contains(&format!("version = \"{}\"", crate::RAPIER_VERSION)),
            "{entry}"
        );
    }
}
