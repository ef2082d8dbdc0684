//! # handopt-plugin
//!
//! The C ABI through which third-party metrics cross into handopt (docs/design.md
//! §7.4). This crate owns both sides of the boundary and is the only one with
//! `unsafe`:
//!
//! | file | side | what |
//! |---|---|---|
//! | `abi.rs` | both | `#[repr(C)]` types, status codes, the entry symbol |
//! | `sdk.rs` | plugin | `PluginMetric`, the safe `Grasp` view, `export_metric!` |
//! | `host.rs` | host (feature `host`) | the loader (libloading), `LoadedMetric: QualityMetric`, conformance checks |
//!
//! The plugin side has no dependencies, so a plugin builds in seconds.
//! `plugins/stiffness-volume` is a complete example; its README is the guide.

pub mod abi;
#[cfg(feature = "host")]
pub mod host;
pub mod sdk;

pub use abi::{ABI_VERSION, MatView};
pub use sdk::{Grasp, Matrix, PluginMetric};
