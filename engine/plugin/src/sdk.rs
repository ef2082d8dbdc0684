//! The plugin author's side: implement [`PluginMetric`], call
//! [`export_metric!`](crate::export_metric) once, build a `cdylib`. The SDK
//! turns the C calls into safe Rust: it reads the host's views, catches
//! every panic, and maps errors to status codes and messages.

use crate::abi::{
    Descriptor, ErrorBuf, GraspView, MatView, MetricEntry, STATUS_ERROR, STATUS_OK, STATUS_PANIC,
    Status,
};
use std::ffi::{CStr, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// A metric a plugin provides.
pub trait PluginMetric: Sized + Send + Sync + 'static {
    /// Metric id, as users name it (`--metric ID`), e.g. `c"stiffness_volume"`.
    const ID: &'static CStr;
    /// One line for `handopt metrics`.
    const DESCRIPTION: &'static CStr;
    /// Whether one instance may be evaluated from several threads at once
    /// (otherwise the host serialises the calls).
    const THREAD_SAFE: bool = true;
    /// Build an instance from its JSON configuration (`{}` by default).
    fn create(config: &str) -> Result<Self, String>;
    /// The metric's value for a grasp; errors are reported to the user.
    fn evaluate(&self, grasp: &Grasp<'_>) -> Result<f64, String>;
}

/// A borrowed matrix of the grasp.
#[derive(Clone, Copy, Debug)]
pub struct Matrix<'a> {
    view: MatView,
    _life: std::marker::PhantomData<&'a f64>,
}

impl Matrix<'_> {
    /// Rows.
    pub fn nrows(&self) -> usize {
        self.view.nrows
    }
    /// Columns.
    pub fn ncols(&self) -> usize {
        self.view.ncols
    }
    /// Element (i, j); panics outside the matrix (the SDK reports the panic).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let off = self.view.offset(i, j).unwrap_or_else(|| {
            panic!(
                "index ({i}, {j}) outside a {}×{} matrix",
                self.view.nrows, self.view.ncols
            )
        });
        // SAFETY: the host guarantees `data` covers every in-range offset of
        // the view for the duration of the call, which outlives `self`.
        unsafe { *self.view.data.add(off) }
    }
    /// The elements, row by row.
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        (0..self.nrows())
            .map(|i| (0..self.ncols()).map(|j| self.get(i, j)).collect())
            .collect()
    }
}

/// One grasp, borrowed from the host for the duration of a call.
#[derive(Clone, Copy, Debug)]
pub struct Grasp<'a> {
    v: &'a GraspView,
}

impl<'a> Grasp<'a> {
    fn m(&self, view: MatView) -> Matrix<'a> {
        Matrix {
            view,
            _life: std::marker::PhantomData,
        }
    }
    /// Number of contacts.
    pub fn n_contacts(&self) -> usize {
        self.v.n_contacts
    }
    /// Grasp matrix G (6 × 3nc).
    pub fn g(&self) -> Matrix<'a> {
        self.m(self.v.g)
    }
    /// Hand Jacobian J (3nc × nq).
    pub fn j(&self) -> Matrix<'a> {
        self.m(self.v.j)
    }
    /// Contact stiffness K of the compliant model (empty for a singular grasp).
    pub fn k(&self) -> Matrix<'a> {
        self.m(self.v.k)
    }
    /// Controllable internal forces E (empty for a singular grasp).
    pub fn e(&self) -> Matrix<'a> {
        self.m(self.v.e)
    }
    /// Active input map S.
    pub fn s(&self) -> Matrix<'a> {
        self.m(self.v.s)
    }
    /// Actuation stiffness Kz.
    pub fn kz(&self) -> Matrix<'a> {
        self.m(self.v.kz)
    }
    /// Inward normals (nc × 3).
    pub fn normals(&self) -> Matrix<'a> {
        self.m(self.v.normals)
    }
    /// Contact points (nc × 3).
    pub fn points(&self) -> Matrix<'a> {
        self.m(self.v.points)
    }
    /// Object centre.
    pub fn object_center(&self) -> [f64; 3] {
        self.v.object_center
    }
    /// Torque scale ρ.
    pub fn torque_scale(&self) -> f64 {
        self.v.torque_scale
    }
    /// Friction coefficient.
    pub fn mu(&self) -> f64 {
        self.v.mu
    }
    /// (f_min, f_max) in N.
    pub fn force_limits(&self) -> (f64, f64) {
        (self.v.fmin, self.v.fmax)
    }
    /// External wrench.
    pub fn w(&self) -> [f64; 6] {
        self.v.w
    }
}

fn write_err(err: *mut ErrorBuf, msg: &str) {
    if err.is_null() {
        return;
    }
    // SAFETY: the host passes a valid buffer of `cap` writable bytes.
    unsafe {
        let e = &mut *err;
        let n = msg.len().min(e.cap);
        std::ptr::copy_nonoverlapping(msg.as_ptr(), e.data, n);
        e.len = n;
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".into()
    }
}

/// `create` for `M` (used by [`entry`]).
///
/// # Safety
/// Called by the host with a valid config buffer, output pointer and error buffer.
pub unsafe extern "C" fn create<M: PluginMetric>(
    config: *const u8,
    len: usize,
    out: *mut *mut c_void,
    err: *mut ErrorBuf,
) -> Status {
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `config` points at `len` bytes for the call.
        let bytes = unsafe { std::slice::from_raw_parts(config, len) };
        let text =
            std::str::from_utf8(bytes).map_err(|e| format!("configuration is not UTF-8: {e}"))?;
        M::create(text)
    }));
    match r {
        Ok(Ok(m)) => {
            // SAFETY: `out` is a valid pointer supplied by the host.
            unsafe { *out = Box::into_raw(Box::new(m)).cast::<c_void>() };
            STATUS_OK
        }
        Ok(Err(e)) => {
            write_err(err, &e);
            STATUS_ERROR
        }
        Err(p) => {
            write_err(err, &panic_message(p));
            STATUS_PANIC
        }
    }
}

/// `evaluate` for `M`.
///
/// # Safety
/// `handle` came from [`create::<M>`]; `grasp`, `value` and `err` are valid for the call.
pub unsafe extern "C" fn evaluate<M: PluginMetric>(
    handle: *mut c_void,
    grasp: *const GraspView,
    value: *mut f64,
    err: *mut ErrorBuf,
) -> Status {
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: see the function's contract.
        let (m, g) = unsafe { (&*handle.cast::<M>(), &*grasp) };
        if g.size < std::mem::size_of::<GraspView>() {
            return Err(format!(
                "the host's grasp view has {} bytes, this SDK needs {}: the host is older than the plugin",
                g.size,
                std::mem::size_of::<GraspView>()
            ));
        }
        m.evaluate(&Grasp { v: g })
    }));
    match r {
        Ok(Ok(v)) => {
            // SAFETY: `value` is valid for the call.
            unsafe { *value = v };
            STATUS_OK
        }
        Ok(Err(e)) => {
            write_err(err, &e);
            STATUS_ERROR
        }
        Err(p) => {
            write_err(err, &panic_message(p));
            STATUS_PANIC
        }
    }
}

/// `destroy` for `M`.
///
/// # Safety
/// `handle` came from [`create::<M>`] and is not used again.
pub unsafe extern "C" fn destroy<M: PluginMetric>(handle: *mut c_void) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: see the function's contract.
        drop(unsafe { Box::from_raw(handle.cast::<M>()) });
    }));
}

/// The C entry of metric `M`.
pub const fn entry<M: PluginMetric>() -> MetricEntry {
    MetricEntry {
        id: M::ID.as_ptr(),
        description: M::DESCRIPTION.as_ptr(),
        thread_safe: M::THREAD_SAFE as u8,
        create: Some(create::<M>),
        evaluate: Some(evaluate::<M>),
        destroy: Some(destroy::<M>),
    }
}

/// Static storage for a plugin's entries (raw pointers are not `Sync`;
/// these point at static data only).
#[doc(hidden)]
pub struct Entries<const N: usize>(pub [MetricEntry; N]);
// SAFETY: the pointers inside refer to static, immutable data.
unsafe impl<const N: usize> Sync for Entries<N> {}

/// Static storage for a plugin's descriptor.
#[doc(hidden)]
pub struct StaticDescriptor(pub Descriptor);
// SAFETY: as for `Entries`.
unsafe impl Sync for StaticDescriptor {}

/// Export a plugin: its name and its metric types (each implementing
/// [`PluginMetric`]). Call once, at the crate root of a `cdylib`.
///
/// ```ignore
/// handopt_plugin::export_metric!("my-plugin", MyMetric, MyOtherMetric);
/// ```
///
/// It emits the entry symbol `handopt_plugin_v1` (the only `unsafe`-adjacent
/// item in a plugin: a `#[no_mangle]` function, so the crate's lints must not
/// `forbid(unsafe_code)`; `deny` is fine).
#[macro_export]
macro_rules! export_metric {
    ($name:literal, $($m:ty),+ $(,)?) => {
        $crate::export_metric!(@abi $crate::abi::ABI_VERSION, handopt_plugin_v1, $name, $($m),+);
    };
    (@abi $abi:expr, $sym:ident, $name:literal, $($m:ty),+) => {
        #[doc(hidden)]
        pub mod __handopt_plugin_export {
            #[allow(unused_imports)]
            use super::*;
            static ENTRIES: $crate::sdk::Entries<{ [$(stringify!($m)),+].len() }> =
                $crate::sdk::Entries([$($crate::sdk::entry::<$m>()),+]);
            static DESCRIPTOR: $crate::sdk::StaticDescriptor = $crate::sdk::StaticDescriptor($crate::abi::Descriptor {
                abi_version: $abi,
                size: ::core::mem::size_of::<$crate::abi::Descriptor>(),
                sdk_version: $crate::abi::SDK_VERSION.as_ptr().cast(),
                name: concat!($name, "\0").as_ptr().cast(),
                n_metrics: ENTRIES.0.len(),
                metrics: ENTRIES.0.as_ptr(),
            });
            /// The plugin's entry symbol.
            #[allow(unsafe_code)]
            #[unsafe(no_mangle)]
            pub extern "C" fn $sym() -> *const $crate::abi::Descriptor {
                &DESCRIPTOR.0
            }
        }
    };
}
