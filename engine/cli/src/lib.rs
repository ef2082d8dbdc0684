//! # handopt-cli
//!
//! The `handopt` command line (docs/design.md §7.1). [`run`] takes the arguments and two
//! writers and returns the exit status (0 success, 2 bad input, 1 failed run,
//! 130 interrupted and resumable),
//! so tests drive it in-process exactly as a user would.
//!
//! | file | role |
//! |---|---|
//! | `lib.rs` | argument parsing, dispatch, exit codes, `handopt metrics`, `script-functions` |
//! | `main.rs` | the binary |
//! | `args.rs` | arguments shared by commands: `--design FILE` (errors blamed on it), `--mode`, `--method`, `--aggregate` (clap `ValueEnum`s), `--grasp`'s default |
//! | `flags.rs` | the one table from the libraries' settings (`options: dt_s`) to flags (`--dt`) |
//! | `eval.rs` | `handopt eval` |
//! | `bench.rs` | `handopt bench` |
//! | `hand.rs` | `handopt hand validate`, `hand show`, `hand export --mjcf` |
//! | `picture.rs` | SVG drawing of a grasp (orthographic views) |
//! | `preload.rs` | `handopt preload` (grid progress) |
//! | `simulate.rs` | `handopt simulate` |
//! | `view.rs` | `handopt view` (a 3-D view in one HTML file) |
//! | `crosscheck.rs` | `handopt crosscheck` (rapier against MuJoCo) |
//! | `run.rs` | `handopt run` (new, resumed, sharded, merged; Ctrl-C) |
//! | `compare.rs` | `handopt compare` |
//! | `physics_stats.rs` | `handopt physics-stats` |
//! | `progress.rs` | a run's progress bar or lines |
//! | `plugins.rs` | `handopt plugins check` (the conformance checks) |

#![forbid(unsafe_code)]

mod args;
mod bench;
mod compare;
mod crosscheck;
mod eval;
pub mod flags;
mod hand;
mod physics_stats;
mod picture;
mod plugins;
mod preload;
mod progress;
mod run;
mod simulate;
mod view;

use clap::{Parser, Subcommand};
use handopt_core::{Error, Registry};
use std::io::Write;
use std::path::PathBuf;

/// Every built-in plugin, registered in order.
pub fn builtin_registry() -> Registry {
    let mut r = Registry::new();
    handopt_model::register(&mut r);
    handopt_metrics::register(&mut r);
    handopt_optim::register(&mut r);
    handopt_sim::register(&mut r);
    handopt_view::register(&mut r);
    r
}

/// Whether `err` is the process's own stderr (set by the binary's entry
/// [`main_with_args`]; in-process callers such as the tests pass buffers).
static ERR_IS_STDERR: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The binary's entry: [`run`] with the process's stdout and stderr, where
/// progress bars may draw when stderr is a terminal.
pub fn main_with_args(args: &[String]) -> i32 {
    ERR_IS_STDERR.store(true, std::sync::atomic::Ordering::SeqCst);
    let code = run(args, &mut std::io::stdout(), &mut std::io::stderr());
    // The MuJoCo workers kept for reuse stop with the command, waited for,
    // so that their CPU is the command's (`time`, a cluster's accounting).
    handopt_sim::mujoco::stop_idle_workers();
    code
}

/// Draw a progress bar: `err` is the process's stderr and a terminal.
/// Otherwise progress goes to `err` as plain lines (a log, a test's buffer).
pub(crate) fn bar_on_stderr() -> bool {
    use std::io::IsTerminal;
    ERR_IS_STDERR.load(std::sync::atomic::Ordering::SeqCst) && std::io::stderr().is_terminal()
}

/// The process's built-in registry, made once: every command of one process
/// (a test binary runs many in-process) shares its metric objects, and with
/// them the caches they own (`pgr_margin`'s per-geometry bounds). Plugins
/// are loaded into a clone, so they never leak into another command.
fn shared_builtin_registry() -> Registry {
    static BUILTIN: std::sync::OnceLock<Registry> = std::sync::OnceLock::new();
    BUILTIN.get_or_init(builtin_registry).clone()
}

#[derive(Parser, Debug)]
#[command(
    name = "handopt",
    version,
    about = "Design underactuated tendon-driven hands by grasp quality"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate grasp-quality metrics of a hand file or a linearised grasp.
    Eval(eval::EvalArgs),
    /// The spring pre-loads that minimise the unbalanced joint torque (step 2).
    Preload(preload::PreloadArgs),
    /// Close the hand on each grasp's object in a physics engine (rapier3d,
    /// or MuJoCo with --engine mujoco): contact forces, held or not, the
    /// force-weighted Q_eps, the resistance.
    Simulate(simulate::SimulateArgs),
    /// A 3-D view of a hand's grasps (and a simulation of them, played
    /// back) in one self-contained HTML file.
    View(view::ViewArgs),
    /// Simulate each grasp in rapier and in MuJoCo (one protocol, one
    /// scoring) and tabulate both; --resist compares the resistance.
    Crosscheck(crosscheck::CrosscheckArgs),
    /// Check or draw hand files.
    Hand {
        #[command(subcommand)]
        command: HandCommand,
    },
    /// List the registered metrics and file schemas.
    Metrics,
    /// Run a study script (.rhai): optimise, trace, report, plot.
    Run(run::RunArgs),
    /// Compare objectives of a comparison script: same optimiser, budget and
    /// seeds for each, best designs cross-scored on one panel (shardable).
    Compare(compare::CompareArgs),
    /// The decisive study's analysis: each measure against the resistance
    /// given the spring stiffness, on discovery and confirmation samples,
    /// with the verdicts of the rule written before the run.
    PhysicsStats(physics_stats::PhysicsStatsArgs),
    /// Time metrics on a hand's grasps (built-in and plugin metrics alike).
    Bench(bench::BenchArgs),
    /// List the functions study scripts can call (signatures).
    ScriptFunctions,
    /// Metric plugins: list what is registered, check a library.
    Plugins {
        #[command(subcommand)]
        command: PluginCommand,
    },
}

#[derive(Subcommand, Debug)]
enum PluginCommand {
    /// Every metric with its provenance (built-in, or library and SDK version).
    List {
        /// Load these plugin libraries first (repeatable).
        #[arg(long = "plugin", value_name = "LIB")]
        plugins: Vec<PathBuf>,
    },
    /// Load a library, show host and plugin versions and its metrics, and run
    /// the conformance checks (exit 1 if one fails, 2 if it does not load).
    Check {
        /// The plugin library (.so, .dylib, .dll).
        lib: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum HandCommand {
    /// Report every problem of a hand file (exit 2 if any).
    Validate {
        /// The hand file.
        file: PathBuf,
    },
    /// Every link's world frame of a URDF, MJCF (.xml) or hand file at a posture (4 × 4 rows).
    Frames {
        /// The URDF, MJCF (.xml) or hand (.toml) file.
        file: PathBuf,
        /// A joint value, JOINT=RAD (repeatable; unnamed joints 0, mimic joints follow).
        #[arg(long = "posture", value_name = "JOINT=RAD")]
        posture: Vec<String>,
        /// Print JSON: {"robot", "links": [{"name", "frame"}]}.
        #[arg(long)]
        json: bool,
    },
    /// Write a starting hand file for an MJCF (MuJoCo) hand: its joints,
    /// springs, link radii and fixed tendons.
    FromMjcf {
        /// The MJCF file (.xml).
        file: PathBuf,
        /// Write here (default: print); the mjcf path is made relative to it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write a starting hand file for a URDF hand (validates and evaluates).
    FromUrdf {
        /// The URDF file.
        file: PathBuf,
        /// Write here (default: print); the urdf path is made relative to it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write the hand (and a grasp's object) as an MJCF model for MuJoCo:
    /// the bodies, joints, springs, capsules, tendons and motors `handopt
    /// simulate` uses, for a design.
    Export {
        /// A tendon-form hand file.
        file: PathBuf,
        /// The MJCF file to write (.xml).
        #[arg(long)]
        mjcf: PathBuf,
        /// Design file (TOML or JSON table of parameter = value).
        #[arg(long)]
        design: Option<PathBuf>,
        /// Add this grasp's object (a free body kept by the weld `hold`, and
        /// its fixed twin `object_fixture`, which the links touch while it is
        /// held: docs/physics.md, "The model") and the keyframe `open` (the
        /// closing's start posture and tendon forces).
        #[arg(long)]
        grasp: Option<String>,
        /// Each tendon's force in the keyframe, N.
        #[arg(long, default_value_t = handopt_sim::SimOptions::default().tendon_force_n)]
        tendon_force: f64,
        /// Replace an existing file (never the hand file or the URDF/MJCF
        /// its kinematics come from).
        #[arg(long)]
        force: bool,
    },
    /// Draw a grasp: hand, object, contacts and normals in three orthogonal views (SVG).
    Show {
        /// The hand file.
        file: PathBuf,
        /// The grasp to draw.
        #[arg(long)]
        grasp: String,
        /// Output picture (.svg).
        #[arg(long)]
        out: PathBuf,
    },
}

/// Run the command line; returns the exit status.
pub fn run(args: &[String], out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let text = e.render().to_string();
            if code == 0 {
                let _ = write!(out, "{text}");
            } else {
                let _ = write!(err, "{text}");
            }
            return code;
        }
    };
    let mut registry = shared_builtin_registry();
    // How an interrupted run continues depends on the command.
    let comparing = matches!(cli.command, Command::Compare(_));
    let result = match cli.command {
        Command::Eval(a) => {
            load_plugins(&mut registry, &a.plugins, err).and_then(|_| eval::run(&registry, &a, out))
        }
        Command::Preload(a) => preload::run(&registry, &a, out, err),
        Command::Bench(a) => load_plugins(&mut registry, &a.plugins, err)
            .and_then(|_| bench::run(&registry, &a, out)),
        Command::Plugins {
            command: PluginCommand::List { plugins },
        } => load_plugins(&mut registry, &plugins, err).and_then(|_| list_metrics(&registry, out)),
        Command::Plugins {
            command: PluginCommand::Check { lib },
        } => plugins::check(&lib, out),
        Command::Hand {
            command: HandCommand::Validate { file },
        } => hand::validate(&file, out),
        Command::Hand {
            command:
                HandCommand::Export {
                    file,
                    mjcf,
                    design,
                    grasp,
                    tendon_force,
                    force,
                },
        } => hand::export(
            &hand::ExportArgs {
                file: &file,
                mjcf: &mjcf,
                design: design.as_deref(),
                grasp: grasp.as_deref(),
                tendon_force,
                force,
            },
            out,
        ),
        Command::Hand {
            command:
                HandCommand::Show {
                    file,
                    grasp,
                    out: pic,
                },
        } => hand::show(&file, &grasp, &pic, out),
        Command::Hand {
            command:
                HandCommand::Frames {
                    file,
                    posture,
                    json,
                },
        } => hand::frames(&file, &posture, json, out),
        Command::Hand {
            command: HandCommand::FromUrdf { file, out: to },
        } => hand::from_urdf(&file, to.as_deref(), out),
        Command::Hand {
            command: HandCommand::FromMjcf { file, out: to },
        } => hand::from_mjcf(&file, to.as_deref(), out),
        Command::Simulate(a) => simulate::run(&a, out),
        Command::Crosscheck(a) => crosscheck::run(&a, out),
        Command::View(a) => view::run(&a, out),
        Command::Metrics => list_metrics(&registry, out),
        Command::Run(a) => run::run(&registry, &a, out, err),
        Command::Compare(a) => compare::run(&registry, &a, out, err),
        Command::PhysicsStats(a) => physics_stats::run(&a, out),
        Command::ScriptFunctions => {
            let mut sigs = handopt_script::signatures(std::sync::Arc::new(registry.clone()));
            sigs.sort();
            writeln!(out, "{}", sigs.join("\n")).map_err(|e| Error::Io {
                path: "stdout".into(),
                source: e,
            })
        }
    };
    match result {
        Ok(()) => 0,
        Err(Error::Interrupted(dir)) => {
            let how = if comparing {
                format!(
                    "in {}; run the same command again to continue",
                    dir.display()
                )
            } else {
                format!("continue with handopt run --resume {}", dir.display())
            };
            let _ = writeln!(err, "interrupted: {how}");
            130
        }
        Err(Error::RunExists(dir)) => {
            let d = dir.display();
            let how = if comparing {
                "run the same command again to continue it".to_string()
            } else {
                format!("continue it with handopt run --resume {d}")
            };
            let _ = writeln!(
                err,
                "error: {d}: already holds a run; {how}, or choose another --out"
            );
            2
        }
        Err(e) => {
            let e = flags::named(e);
            let _ = writeln!(err, "error: {e}");
            if e.is_input() { 2 } else { 1 }
        }
    }
}

pub use handopt_study::load_plugins;

fn list_metrics(registry: &Registry, out: &mut dyn Write) -> Result<(), Error> {
    for (id, entry) in registry.metrics() {
        let _ = writeln!(
            out,
            "{id:<16} {}  [{}]",
            entry.metric.description(),
            entry.provenance
        );
    }
    // Every --set key once, with the metrics that read it.
    let mut keys: Vec<(&str, &str, Vec<&str>)> = Vec::new();
    for (id, entry) in registry.metrics() {
        for k in entry.metric.keys() {
            match keys.iter_mut().find(|x| x.0 == k.name()) {
                Some(x) => x.2.push(id),
                None => keys.push((k.name(), k.doc(), vec![id])),
            }
        }
    }
    let _ = writeln!(
        out,
        "\nparameters (--set KEY=VALUE, or a script's params map):"
    );
    for (name, doc, ids) in keys {
        let _ = writeln!(out, "{name:<12} {doc}  [{}]", ids.join(", "));
    }
    let _ = writeln!(out, "\nfile schemas: {}", registry.schemas().join(", "));
    Ok(())
}

pub use handopt_optim::rundir::write_atomic;
