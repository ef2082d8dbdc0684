//! The C ABI, version [`ABI_VERSION`]: every type that crosses the boundary.
//!
//! A plugin library exports one symbol, [`ENTRY_SYMBOL`]
//! (`handopt_plugin_v1`: the ABI major version is in the name), a function
//! returning a pointer to a static [`Descriptor`]. Fields are only ever
//! appended; `size` says how many the library knows. Matrices cross as
//! host-owned strided views valid only during the call. Every plugin function
//! returns a [`Status`] and writes a message into the host's [`ErrorBuf`] on
//! failure; none may unwind into the host.

use std::ffi::{c_char, c_void};

/// ABI major version; part of the entry symbol's name.
pub const ABI_VERSION: u32 = 1;
/// The entry symbol (NUL-terminated).
pub const ENTRY_SYMBOL: &[u8] = b"handopt_plugin_v1\0";
/// The SDK version plugins are built against (this crate's version).
pub const SDK_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");

/// Outcome of a plugin call.
pub type Status = i32;
/// Success.
pub const STATUS_OK: Status = 0;
/// The metric reported an error (message in the buffer).
pub const STATUS_ERROR: Status = 1;
/// The metric panicked (message in the buffer); the SDK caught it.
pub const STATUS_PANIC: Status = 2;

/// A read-only, strided view of an f64 matrix owned by the host, valid only
/// during one call: element (i, j) is at `data[i * row_stride + j * col_stride]`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct MatView {
    /// First element (may dangle when the view is empty).
    pub data: *const f64,
    /// Rows.
    pub nrows: usize,
    /// Columns.
    pub ncols: usize,
    /// Step between rows, in elements.
    pub row_stride: usize,
    /// Step between columns, in elements.
    pub col_stride: usize,
}

impl MatView {
    /// Offset of element (i, j), or `None` outside the view.
    pub fn offset(&self, i: usize, j: usize) -> Option<usize> {
        (i < self.nrows && j < self.ncols).then(|| i * self.row_stride + j * self.col_stride)
    }
}

/// One grasp, as a plugin sees it. Lengths in the grasp's length unit,
/// forces in N. Views that the host could not compute (a singular grasp has
/// no K or E) are empty (0 rows).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GraspView {
    /// `size_of::<GraspView>()` of the host: fields are only appended.
    pub size: usize,
    /// Number of contacts nc.
    pub n_contacts: usize,
    /// Grasp matrix G (6 × 3nc).
    pub g: MatView,
    /// Hand Jacobian J (3nc × nq).
    pub j: MatView,
    /// Contact-point stiffness K of the compliant model (3nc × 3nc).
    pub k: MatView,
    /// Controllable internal forces E (3nc × h).
    pub e: MatView,
    /// Active input map S (nq × na): synergy columns, or the tendon form's
    /// joint-space map of the active inputs.
    pub s: MatView,
    /// Actuation stiffness Kz (na × na; diagonal for tendons).
    pub kz: MatView,
    /// Inward contact normals (nc × 3).
    pub normals: MatView,
    /// Contact points (nc × 3).
    pub points: MatView,
    /// Object centre (torque reference).
    pub object_center: [f64; 3],
    /// Torque scale ρ (the object's largest radius).
    pub torque_scale: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// Minimum normal force (N).
    pub fmin: f64,
    /// Maximum force magnitude (N).
    pub fmax: f64,
    /// External wrench [N; N·m].
    pub w: [f64; 6],
}

/// Where a plugin writes an error message (UTF-8, truncated to `cap`).
#[repr(C)]
#[derive(Debug)]
pub struct ErrorBuf {
    /// Host-owned bytes.
    pub data: *mut u8,
    /// Capacity.
    pub cap: usize,
    /// Bytes written.
    pub len: usize,
}

/// Create a metric instance from a JSON configuration (UTF-8 bytes).
pub type CreateFn = unsafe extern "C" fn(
    config: *const u8,
    len: usize,
    out: *mut *mut c_void,
    err: *mut ErrorBuf,
) -> Status;
/// Evaluate an instance on a grasp.
pub type EvaluateFn = unsafe extern "C" fn(
    handle: *mut c_void,
    grasp: *const GraspView,
    value: *mut f64,
    err: *mut ErrorBuf,
) -> Status;
/// Free an instance.
pub type DestroyFn = unsafe extern "C" fn(handle: *mut c_void);

/// One metric of a plugin.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct MetricEntry {
    /// Metric id (NUL-terminated, static).
    pub id: *const c_char,
    /// One-line description (NUL-terminated, static).
    pub description: *const c_char,
    /// 1 when an instance may be evaluated from several threads at once.
    pub thread_safe: u8,
    /// Constructor. A C descriptor may hold NULL here (an `Option` of a
    /// function pointer has the pointer's layout, NULL being `None`): the
    /// host refuses the metric by name instead of calling it.
    pub create: Option<CreateFn>,
    /// Evaluation (NULL refused alike).
    pub evaluate: Option<EvaluateFn>,
    /// Destructor (NULL refused alike).
    pub destroy: Option<DestroyFn>,
}

/// What the entry symbol returns.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Descriptor {
    /// [`ABI_VERSION`] the library was built for.
    pub abi_version: u32,
    /// `size_of::<Descriptor>()` of the library.
    pub size: usize,
    /// SDK version (NUL-terminated).
    pub sdk_version: *const c_char,
    /// Plugin name (NUL-terminated).
    pub name: *const c_char,
    /// Number of metrics.
    pub n_metrics: usize,
    /// The metrics.
    pub metrics: *const MetricEntry,
}

/// The entry function's type.
pub type EntryFn = unsafe extern "C" fn() -> *const Descriptor;
