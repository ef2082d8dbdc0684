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
//! | [`compare`] | [`compare::run`], [`compare::merge`]: the units of a comparison script, the panel, its tables and plots |
//! | [`physics_stats`] | the decisive study's analysis: correlations given k, cluster intervals, Holm, the verdicts, its report |
//! | [`panel`] | [`Panel`]: one design scored on every metric and grasp, its summaries by [`panel::Column`] |
//! | [`outputs`] | the files and scatter plots a study's `finish` asks for |
//! | [`plot`] | the SVG plots (plotters) |
//! | [`plugins`] | plugin libraries loaded into (a copy of) the registry |

#![forbid(unsafe_code)]

pub mod compare;
pub mod merge;
pub mod outputs;
pub mod panel;
pub mod physics_stats;
pub mod plot;
pub mod plugins;
pub mod run;
pub mod stages;

pub use compare::{CompareConfig, CompareOutcome};
pub use handopt_optim::Shard;
pub use panel::Panel;
pub use plugins::load_plugins;
pub use run::{Optimised, RunConfig, RunOutcome, Settings, StageResult, StudyRun};
pub use stages::Unit;
