//! Plugin libraries loaded into the registry, or into a copy of it for one
//! run (a run's plugins never leak into the caller's registry).

use handopt_core::{Error, Registry};
use std::io::Write;
use std::path::PathBuf;

/// Load plugin libraries into the registry; a metric whose constructor
/// failed is reported on `log` and left out.
pub fn load_plugins(
    registry: &mut Registry,
    libs: &[PathBuf],
    log: &mut dyn Write,
) -> Result<(), Error> {
    for lib in libs {
        let p = handopt_plugin::host::register(registry, lib)?;
        for m in p.metrics.iter().filter_map(|m| m.as_ref().err()) {
            let _ = writeln!(log, "warning: {m}; the plugin's other metrics are loaded");
        }
    }
    Ok(())
}

/// A copy of the registry with these plugins loaded.
pub(crate) fn with_plugins(
    registry: &Registry,
    plugins: &[PathBuf],
    log: &mut dyn Write,
) -> Result<std::sync::Arc<Registry>, Error> {
    let mut registry = registry.clone();
    load_plugins(&mut registry, plugins, log)?;
    Ok(std::sync::Arc::new(registry))
}
