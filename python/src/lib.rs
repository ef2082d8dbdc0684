//! # handopt-py
//!
//! handopt in Python: the `handopt._handopt` extension module that
//! `python/handopt/__init__.py` re-exports (`pip install ./python`, built
//! by maturin). It is a front end like the command line: the same
//! registry, the same loaders and checks, the same metric calls, so the
//! same answers to the bit as `handopt eval --json`.
//!
//! | module | role |
//! |---|---|
//! | [`guard`] | errors as `HandoptError`, panics caught, long calls off the GIL and answering Ctrl-C |
//! | [`convert`] | JSON values and matrices to Python objects and numpy arrays; designs and options in |
//! | [`hand`] | `Hand` and `Grasp` |
//! | [`calls`] | `evaluate`, `metrics`, `load_plugin`, `preload`, `simulate`, `run` |

use pyo3::prelude::*;

mod calls;
mod convert;
mod guard;
mod hand;

pyo3::create_exception!(
    _handopt,
    HandoptError,
    pyo3::exceptions::PyValueError,
    "Bad input or a failed call: the message the command line prints (file, key or line, what was expected)."
);

/// The process's registry: the built-in metrics and every plugin loaded
/// since (`load_plugin`).
fn registry() -> &'static std::sync::RwLock<handopt_core::Registry> {
    static REGISTRY: std::sync::OnceLock<std::sync::RwLock<handopt_core::Registry>> =
        std::sync::OnceLock::new();
    REGISTRY.get_or_init(|| std::sync::RwLock::new(handopt_cli::builtin_registry()))
}

#[pymodule]
fn _handopt(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("HandoptError", m.py().get_type::<HandoptError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<hand::Hand>()?;
    m.add_class::<hand::Grasp>()?;
    m.add_class::<calls::MetricResult>()?;
    calls::register(m)
}
