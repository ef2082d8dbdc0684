//! # handopt-study
//!
//! What a run is, as a library: a study script run into a run directory,
//! resumed from it, split into shards and merged, its stages run as units of
//! the same runner, and comparisons of objectives cross-scored on one panel.
//! Results come back as values ([`RunOutcome`], [`CompareOutcome`]); the
//! command line only parses arguments, draws progress and prints.
//!
//! Every file of a run directory is read and written through
//! `handopt_optim::rundir`; the comparison's own files (`shard.json`,
//! `compare.json`, tables and plots) through [`compare`].
//!
//! | module | role |
//! |---|---|
//! | [`run`] | [`StudyRun`]: a new or resumed run, executed with the trace as checkpoint; [`RunOutcome`] |
//! | [`stages`] | [`Unit`]: one run of a comparison's objective or a study's stage, kept, resumed or new |
//! | [`merge`] | the shards of a grid or sweep study merged into one run |
//! | [`compare`] | [`Comparison`]: the units of a comparison script, the panel, its tables and plots |
//! | [`panel`] | [`Panel`]: one design scored on every metric and grasp, its summaries by [`panel::Column`] |
//! | [`outputs`] | the files and scatter plots a study's `finish` asks for |
//! | [`plot`] | the SVG plots (plotters) |

#![forbid(unsafe_code)]

pub mod compare;
pub mod merge;
pub mod outputs;
pub mod panel;
pub mod plot;
pub mod run;
pub mod stages;

pub use compare::{CompareConfig, CompareOutcome, Comparison};
pub use panel::Panel;
pub use run::{Optimised, RunConfig, RunOutcome, StageResult, StudyRun};
pub use stages::Unit;

use handopt_core::{Error, Registry};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Shard K of N (0 ≤ K < N): the designs (of a grid or sweep study) or
/// units (of a comparison) numbered i with i mod N = K.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub k: usize,
    /// The number of shards.
    pub n: usize,
}

impl Shard {
    /// Whether item `i` belongs to this shard.
    pub fn holds(&self, i: usize) -> bool {
        i % self.n == self.k
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let msg = || format!("K/N with 0 ≤ K < N, got {s:?}");
        let (k, n) = s.split_once('/').ok_or_else(msg)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| msg())?,
            n.trim().parse().map_err(|_| msg())?,
        );
        if n == 0 || k >= n {
            return Err(msg());
        }
        Ok(Self { k, n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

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

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::Shard;

    #[test]
    fn a_shard_reads_k_of_n_and_refuses_the_rest() {
        assert_eq!("1/3".parse::<Shard>(), Ok(Shard { k: 1, n: 3 }));
        assert_eq!(" 0 / 1 ".parse::<Shard>(), Ok(Shard { k: 0, n: 1 }));
        for bad in ["3/3", "1/0", "1", "a/2", "-1/2", ""] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("K/N with 0 ≤ K < N"), "{bad}: {e}");
        }
        assert_eq!(Shard { k: 2, n: 5 }.to_string(), "2/5");
        assert!(Shard { k: 2, n: 5 }.holds(7) && !Shard { k: 2, n: 5 }.holds(8));
    }
}
