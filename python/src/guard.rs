//! How a call reaches Python: a handopt error as `HandoptError` with the
//! command line's message, a panic as `HandoptError` naming the call (never
//! a Rust panic in Python), and a long call on a thread of its own with the
//! GIL released, the caller checking Python's signals every 0.1 s.

use crate::HandoptError;
use handopt_core::Error;
use pyo3::prelude::*;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::time::Duration;

/// A handopt error as Python sees it: the message `handopt` prints.
pub(crate) fn py_err(e: Error) -> PyErr {
    HandoptError::new_err(e.to_string())
}

/// A bad argument of a call (what the command line reports for a flag).
pub(crate) fn bad(call: &str, key: &str, message: impl Into<String>) -> PyErr {
    py_err(Error::input(format!("handopt.{call}"), key, message))
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

/// `f`, its error a `HandoptError`, a panic a `HandoptError` naming the call.
pub(crate) fn guarded<T>(call: &str, f: impl FnOnce() -> Result<T, Error>) -> PyResult<T> {
    match std::panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(py_err),
        Err(p) => Err(HandoptError::new_err(format!(
            "handopt.{call}: internal error (a bug in handopt; please report it): {}",
            panic_message(p.as_ref())
        ))),
    }
}

/// A long call: `f` on its own thread, the GIL released (other Python
/// threads run meanwhile); the caller wakes every 0.1 s to check Python's
/// signals, so Ctrl-C raises `KeyboardInterrupt` within that and sets
/// `stop` (a run stops at its next batch, resumable). An interrupted
/// call's thread is left to finish.
pub(crate) fn blocking<T: Send + 'static>(
    py: Python<'_>,
    call: &'static str,
    stop: Option<&'static AtomicBool>,
    f: impl FnOnce() -> Result<T, Error> + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name(format!("handopt.{call}"))
        .spawn(move || {
            let _ = tx.send(guarded(call, f));
        })
        .map_err(|e| {
            HandoptError::new_err(format!("handopt.{call}: no thread to run it on: {e}"))
        })?;
    let mut rx = rx;
    loop {
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(100)), rx));
        rx = back;
        match got {
            Ok(r) => return r,
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    if let Some(s) = stop {
                        s.store(true, Ordering::SeqCst);
                    }
                    return Err(e);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(HandoptError::new_err(format!(
                    "handopt.{call}: its thread ended without an answer"
                )));
            }
        }
    }
}
