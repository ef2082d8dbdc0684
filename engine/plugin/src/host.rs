//! The host side (feature `host`): load a plugin library, check it, and
//! wrap each of its metrics as a `QualityMetric` for the one registry.
//! Libraries are never unloaded (their code may be running on any thread).

use crate::abi::{
    ABI_VERSION, Descriptor, DestroyFn, ENTRY_SYMBOL, EntryFn, ErrorBuf, EvaluateFn, GraspView,
    MatView, MetricEntry, STATUS_OK, STATUS_PANIC,
};
use handopt_core::nalgebra::DMatrix;
use handopt_core::{
    Actuation, Error, GraspSystem, MetricParams, MetricValue, ParamKey, Provenance, QualityMetric,
    Registry,
};
use std::ffi::{CStr, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Why a library could not be used (each names the library and what to do).
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    /// The dynamic loader refused the file.
    Open {
        /// library
        path: String,
        /// the loader's message
        reason: String,
    },
    /// No `handopt_plugin_v1` symbol.
    NoEntry {
        /// library
        path: String,
        /// other ABI versions whose entry symbol the library has
        other_versions: Vec<u32>,
    },
    /// The descriptor declares another ABI version, or is malformed.
    WrongAbi {
        /// library
        path: String,
        /// what the library says
        found: u32,
    },
    /// The descriptor is unusable.
    BadDescriptor {
        /// library
        path: String,
        /// what is wrong
        reason: String,
    },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Open { path, reason } => write!(
                f,
                "{path}: cannot be opened as a dynamic library ({reason}); give the path of a plugin's .so/.dylib/.dll"
            ),
            LoadError::NoEntry {
                path,
                other_versions,
            } if other_versions.is_empty() => write!(
                f,
                "{path}: not a handopt plugin (no `handopt_plugin_v{ABI_VERSION}` symbol); a plugin calls handopt_plugin::export_metric! and is built as a cdylib"
            ),
            LoadError::NoEntry {
                path,
                other_versions,
            } => write!(
                f,
                "{path}: built for handopt plugin ABI {other_versions:?}, this handopt speaks ABI {ABI_VERSION}; rebuild the plugin against handopt-plugin {}",
                env!("CARGO_PKG_VERSION")
            ),
            LoadError::WrongAbi { path, found } => write!(
                f,
                "{path}: declares plugin ABI {found}, this handopt speaks ABI {ABI_VERSION}; rebuild the plugin against handopt-plugin {}",
                env!("CARGO_PKG_VERSION")
            ),
            LoadError::BadDescriptor { path, reason } => {
                write!(f, "{path}: bad plugin descriptor: {reason}")
            }
        }
    }
}

impl From<LoadError> for Error {
    fn from(e: LoadError) -> Self {
        Error::setting("plugins", e.to_string())
    }
}

/// A loaded library.
#[derive(Debug)]
pub struct Plugin {
    /// The path given.
    pub path: String,
    /// Name in the descriptor.
    pub name: String,
    /// SDK version it was built with.
    pub sdk_version: String,
    /// ABI version it declares.
    pub abi_version: u32,
    /// Its metrics, or why one could not be created.
    pub metrics: Vec<Result<Arc<LoadedMetric>, String>>,
}

/// A plugin metric behind the `QualityMetric` trait.
pub struct LoadedMetric {
    id: String,
    description: String,
    path: String,
    evaluate: EvaluateFn,
    destroy: DestroyFn,
    handle: *mut c_void,
    /// Serialises calls of metrics that are not thread-safe.
    lock: Option<Mutex<()>>,
    /// Whether the plugin says one instance may run on several threads.
    pub thread_safe: bool,
}

impl std::fmt::Debug for LoadedMetric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LoadedMetric({} from {})", self.id, self.path)
    }
}

// SAFETY: the handle is only used through the plugin's functions; metrics
// that do not declare themselves thread-safe are serialised by `lock`.
unsafe impl Send for LoadedMetric {}
// SAFETY: as above.
unsafe impl Sync for LoadedMetric {}

impl Drop for LoadedMetric {
    fn drop(&mut self) {
        // SAFETY: the handle came from this entry's `create`.
        unsafe { (self.destroy)(self.handle) };
    }
}

fn cstr(p: *const std::ffi::c_char, what: &str, path: &str) -> Result<String, LoadError> {
    if p.is_null() {
        return Err(LoadError::BadDescriptor {
            path: path.into(),
            reason: format!("{what} is null"),
        });
    }
    // SAFETY: the descriptor's strings are NUL-terminated statics.
    let bytes = unsafe { CStr::from_ptr(p) }.to_bytes();
    Ok(printable(bytes))
}

/// A plugin's text as it may reach a terminal: invalid UTF-8 replaced,
/// control characters (newlines, ANSI colour codes) escaped, never passed
/// on raw (found by the descriptor fuzz: a description's colour codes
/// reached `plugins check`'s output).
fn printable(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .chars()
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}

/// A plugin's error text (the first `len` bytes of its buffer, to a NUL:
/// a length claimed past what it wrote is not 4 KB of zeros), printable.
fn call_error(buf: &[u8], len: usize) -> String {
    let text = &buf[..len.min(buf.len())];
    printable(text.split(|b| *b == 0).next().unwrap_or_default())
}

/// The most metrics a descriptor may declare: a count past it is a
/// corrupt descriptor (read as such, its entries would be read past their
/// array).
pub const MAX_METRICS: usize = 1024;

/// A metric id is a `--metric` argument and a key of every report: letters,
/// digits, `_`, `-`, `.`, at most 100 of them.
fn plain_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 100
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
}

/// Load a plugin library and create each of its metrics with `config`
/// (JSON, usually `{}`). The library stays loaded for the process's life.
pub fn load(path: &Path, config: &str) -> Result<Plugin, LoadError> {
    let shown = path.display().to_string();
    // dlopen reads a name without `/` as a library to search for, not a
    // file: a file of that name here is what the user means.
    let local;
    let path = if !shown.contains('/') && path.is_file() {
        local = Path::new(".").join(path);
        local.as_path()
    } else {
        path
    };
    // SAFETY: loading a library runs its initialisers; that is what the user
    // asked for by naming it. It is never unloaded.
    let lib = unsafe { libloading::Library::new(path) }.map_err(|e| LoadError::Open {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let lib: &'static libloading::Library = Box::leak(Box::new(lib));
    // SAFETY: the symbol's type is the ABI's entry type.
    let entry = match unsafe { lib.get::<EntryFn>(ENTRY_SYMBOL) } {
        Ok(f) => *f,
        Err(_) => {
            let other_versions = (0..=16u32)
                .filter(|v| *v != ABI_VERSION)
                .filter(|v| {
                    let name = format!("handopt_plugin_v{v}\0");
                    // SAFETY: only probing for the symbol's presence.
                    unsafe { lib.get::<EntryFn>(name.as_bytes()) }.is_ok()
                })
                .collect();
            return Err(LoadError::NoEntry {
                path: shown,
                other_versions,
            });
        }
    };
    from_entry(entry, &shown, config)
}

/// Read the descriptor an entry function returns (a library's, or a
/// statically linked plugin's) and create its metrics.
pub fn from_entry(entry: EntryFn, shown: &str, config: &str) -> Result<Plugin, LoadError> {
    let shown = shown.to_string();
    // SAFETY: the entry returns a pointer to a static descriptor.
    let d = unsafe { entry() };
    if d.is_null() {
        return Err(LoadError::BadDescriptor {
            path: shown,
            reason: "the entry returned null".into(),
        });
    }
    // SAFETY: non-null and static; the first fields are read before `size`
    // is trusted.
    let d: Descriptor = unsafe { *d };
    if d.abi_version != ABI_VERSION {
        return Err(LoadError::WrongAbi {
            path: shown,
            found: d.abi_version,
        });
    }
    if d.size < std::mem::size_of::<Descriptor>() {
        return Err(LoadError::BadDescriptor {
            path: shown,
            reason: format!(
                "descriptor of {} bytes, expected at least {}",
                d.size,
                std::mem::size_of::<Descriptor>()
            ),
        });
    }
    let name = cstr(d.name, "the plugin name", &shown)?;
    let sdk_version = cstr(d.sdk_version, "the SDK version", &shown)?;
    if d.n_metrics > MAX_METRICS {
        return Err(LoadError::BadDescriptor {
            path: shown,
            reason: format!("{} metrics declared, at most {MAX_METRICS}", d.n_metrics),
        });
    }
    if d.n_metrics > 0 && d.metrics.is_null() {
        return Err(LoadError::BadDescriptor {
            path: shown,
            reason: "metrics pointer is null".into(),
        });
    }
    let mut metrics = Vec::new();
    for k in 0..d.n_metrics {
        // SAFETY: `metrics` points at `n_metrics` static entries.
        let e: MetricEntry = unsafe { *d.metrics.add(k) };
        let id = cstr(e.id, "a metric id", &shown)?;
        let description = cstr(e.description, "a metric description", &shown)?;
        if !plain_id(&id) {
            metrics.push(Err(format!(
                "{shown}: metric {id:?}: an id of letters, digits, _ - . (1 to 100; it is a --metric argument)"
            )));
            continue;
        }
        // A NULL function would be called (SIGSEGV, or at exit for
        // `destroy`): refused here, by name, the plugin's other metrics kept.
        let (Some(create), Some(evaluate), Some(destroy)) = (e.create, e.evaluate, e.destroy)
        else {
            let null = [
                ("create", e.create.is_none()),
                ("evaluate", e.evaluate.is_none()),
                ("destroy", e.destroy.is_none()),
            ]
            .iter()
            .filter(|(_, n)| *n)
            .map(|(f, _)| *f)
            .collect::<Vec<_>>()
            .join(", ");
            metrics.push(Err(format!("{shown}: metric {id}: {null} is null")));
            continue;
        };
        let mut buf = vec![0u8; 4096];
        let mut err = ErrorBuf {
            data: buf.as_mut_ptr(),
            cap: buf.len(),
            len: 0,
        };
        let mut handle: *mut c_void = std::ptr::null_mut();
        // SAFETY: valid config bytes, output pointer and error buffer.
        let status = unsafe { create(config.as_ptr(), config.len(), &mut handle, &mut err) };
        if status != STATUS_OK || handle.is_null() {
            let why = match status {
                STATUS_OK => "returned OK without an instance (a null handle: store a non-null pointer in *out, even for a metric without state)".to_string(),
                STATUS_PANIC => format!("panicked: {}", call_error(&buf, err.len)),
                _ => format!("failed: {}", call_error(&buf, err.len)),
            };
            metrics.push(Err(format!("{shown}: metric {id}: its constructor {why}")));
            continue;
        }
        metrics.push(Ok(Arc::new(LoadedMetric {
            id,
            description,
            path: shown.clone(),
            evaluate,
            destroy,
            handle,
            lock: (e.thread_safe == 0).then(|| Mutex::new(())),
            thread_safe: e.thread_safe != 0,
        })));
    }
    Ok(Plugin {
        path: shown,
        name,
        sdk_version,
        abi_version: d.abi_version,
        metrics,
    })
}

/// Load a plugin and register its metrics (provenance: the library). A
/// metric whose constructor failed is reported, the others are registered.
pub fn register(registry: &mut Registry, path: &Path) -> Result<Plugin, Error> {
    let plugin = load(path, "{}")?;
    for m in plugin.metrics.iter().flatten() {
        registry.add_metric(
            m.clone(),
            Provenance::Library {
                path: plugin.path.clone(),
                sdk: plugin.sdk_version.clone(),
            },
        )?;
    }
    Ok(plugin)
}

fn view(m: &DMatrix<f64>) -> MatView {
    MatView {
        data: m.as_ptr(),
        nrows: m.nrows(),
        ncols: m.ncols(),
        row_stride: 1,
        col_stride: m.nrows(),
    }
}

impl QualityMetric for LoadedMetric {
    fn id(&self) -> &str {
        &self.id
    }
    fn description(&self) -> &str {
        &self.description
    }
    fn keys(&self) -> &[&'static dyn ParamKey] {
        use handopt_core::params::{FMAX, FMIN, MU, W};
        static KEYS: [&dyn ParamKey; 4] = [&MU, &FMIN, &FMAX, &W];
        &KEYS
    }
    fn evaluate(&self, g: &GraspSystem, p: &MetricParams) -> Result<MetricValue, Error> {
        let nc = g.n_contacts();
        let (k, e) = match g.analyse() {
            Ok(c) => (c.k, c.e),
            Err(_) => (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)),
        };
        let s = g
            .actuation
            .active_map()
            .unwrap_or_else(|_| DMatrix::zeros(0, 0));
        let kz = match &g.actuation {
            Actuation::Synergy { kz, .. } => kz.clone(),
            Actuation::Tendon { kt, .. } => {
                DMatrix::from_diagonal(&handopt_core::nalgebra::DVector::from_column_slice(kt))
            }
        };
        let normals = DMatrix::from_fn(nc, 3, |i, j| g.contacts[i].normal[j]);
        let points = DMatrix::from_fn(nc, 3, |i, j| g.contacts[i].point[j]);
        let gv = GraspView {
            size: std::mem::size_of::<GraspView>(),
            n_contacts: nc,
            g: view(&g.g),
            j: view(&g.j),
            k: view(&k),
            e: view(&e),
            s: view(&s),
            kz: view(&kz),
            normals: view(&normals),
            points: view(&points),
            object_center: [g.object_center.x, g.object_center.y, g.object_center.z],
            torque_scale: g.torque_scale,
            mu: p.mu,
            fmin: p.fmin,
            fmax: p.fmax,
            w: p.w,
        };
        let mut buf = vec![0u8; 4096];
        let mut err = ErrorBuf {
            data: buf.as_mut_ptr(),
            cap: buf.len(),
            len: 0,
        };
        let mut value = f64::NAN;
        let _guard = self
            .lock
            .as_ref()
            .map(|l| l.lock().unwrap_or_else(|e| e.into_inner()));
        // SAFETY: the views borrow matrices that live until the call returns;
        // the handle came from this entry's `create`.
        let status = unsafe { (self.evaluate)(self.handle, &gv, &mut value, &mut err) };
        drop(_guard);
        match status {
            STATUS_OK if value.is_finite() => {
                Ok(MetricValue::ok(value).detail("plugin", self.path.clone()))
            }
            STATUS_OK => Err(Error::Failed(format!(
                "plugin metric {} ({}) returned {value} for grasp {}; a metric must return a finite number or an error",
                self.id, self.path, g.name
            ))),
            STATUS_PANIC => Err(Error::Failed(format!(
                "plugin metric {} ({}) panicked on grasp {}: {}; this is a bug in the plugin, report it to its author",
                self.id,
                self.path,
                g.name,
                call_error(&buf, err.len)
            ))),
            _ => {
                let text = call_error(&buf, err.len);
                let why = if text.is_empty() {
                    format!("failed with status {status} and no message")
                } else {
                    text
                };
                Err(Error::Failed(format!(
                    "plugin metric {} ({}) on grasp {}: {why}",
                    self.id, self.path, g.name
                )))
            }
        }
    }
}

/// Conformance checks of `handopt plugins check`: (name, passed, detail).
pub fn conformance(
    m: &LoadedMetric,
    grasps: &[(String, GraspSystem)],
    degenerate: &GraspSystem,
) -> Vec<(String, bool, String)> {
    let mut out = Vec::new();
    let mut first = Vec::new();
    for (name, g) in grasps {
        let a = m.evaluate(g, &g.params);
        let b = m.evaluate(g, &g.params);
        let same = match (&a, &b) {
            (Ok(x), Ok(y)) => x.value.to_bits() == y.value.to_bits(),
            (Err(x), Err(y)) => x.to_string() == y.to_string(),
            _ => false,
        };
        out.push((
            format!("deterministic on {name}"),
            same,
            match &a {
                Ok(v) => format!("{}", v.value),
                Err(e) => e.to_string(),
            },
        ));
        first.push(a.ok().map(|v| v.value.to_bits()));
    }
    // A metric that fails on every grasp of the test set measures nothing
    // (it passed every other check: "all checks passed" for status 42).
    out.push((
        "a value on at least one test grasp".into(),
        first.iter().any(Option::is_some),
        format!(
            "{} of {} grasps",
            first.iter().filter(|v| v.is_some()).count(),
            first.len()
        ),
    ));
    let d = m.evaluate(degenerate, &degenerate.params);
    let panicked = matches!(&d, Err(e) if e.to_string().contains("panicked"));
    out.push((
        "no panic on a degenerate grasp (one contact)".into(),
        !panicked,
        match &d {
            Ok(v) => format!("value {}", v.value),
            Err(e) => e.to_string(),
        },
    ));
    if m.thread_safe {
        let results: Vec<Vec<Option<u64>>> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..4)
                .map(|_| {
                    s.spawn(|| {
                        grasps
                            .iter()
                            .map(|(_, g)| m.evaluate(g, &g.params).ok().map(|v| v.value.to_bits()))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            hs.into_iter()
                .map(|h| h.join().unwrap_or_default())
                .collect()
        });
        let ok = results.iter().all(|r| *r == first);
        out.push((
            "same values from 4 threads at once".into(),
            ok,
            String::new(),
        ));
    }
    out
}
