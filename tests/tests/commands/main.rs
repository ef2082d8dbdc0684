//! The commands end to end, in-process: the CLI, study runs and comparisons,
//! bad and hostile input, fuzzing, metric plugins and closing simulations.
//! One test binary (see `tests/tests/model/main.rs` for why); the test that
//! changes the current directory keeps a binary of its own
//! (`plugin_bare_name.rs`).

mod bad_input;
mod cli;
mod compare;
mod fuzz;
mod hostile;
mod physics_stats;
mod plugins;
mod run;
mod simulate;
mod view;
