//! Arguments several commands share, as types: `--design FILE` (the design,
//! errors about its values blamed on the design file), `--mode`, `--grasp`'s
//! default, and what a closing simulation runs on.

use handopt_core::{Design, Error, HandModel};
use handopt_metrics::keys::Mode;
use handopt_metrics::preload::PreloadMethod;
use handopt_metrics::unbalanced::Aggregate;
use handopt_model::TomlHand;
use handopt_sim::SimOptions;
use std::path::{Path, PathBuf};

/// `--mode`: the PGR definition.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ModeArg {
    /// State 2 keeps the normal force component (default).
    Consistent,
    /// The published SynGrasp/Pozzi code (state 2 keeps world z).
    Syngrasp,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Consistent => Mode::Consistent,
            ModeArg::Syngrasp => Mode::Syngrasp,
        }
    }
}

/// `--method`: how the pre-loads are found.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum MethodArg {
    /// The exact convex solve, rounded to the grid and polished (default).
    Qp,
    /// The article's exhaustive search.
    Grid,
}

impl From<MethodArg> for PreloadMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Qp => PreloadMethod::Qp,
            MethodArg::Grid => PreloadMethod::Grid,
        }
    }
}

/// `--aggregate`: how the grasps' unbalanced torques combine.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum AggregateArg {
    /// ‖(q_1 … q_G)‖₂, the article's (default).
    L2,
    /// Σ q_g.
    Sum,
    /// max q_g.
    Max,
}

impl From<AggregateArg> for Aggregate {
    fn from(a: AggregateArg) -> Self {
        match a {
            AggregateArg::L2 => Aggregate::L2,
            AggregateArg::Sum => Aggregate::Sum,
            AggregateArg::Max => Aggregate::Max,
        }
    }
}

/// A design given with `--design FILE`, or none (the hand file's values).
pub struct DesignArg {
    pub design: Design,
    file: Option<PathBuf>,
}

impl DesignArg {
    pub fn load(file: Option<&Path>) -> Result<Self, Error> {
        Ok(Self {
            design: match file {
                Some(p) => Design::load(p)?,
                None => Design::new(),
            },
            file: file.map(Path::to_path_buf),
        })
    }

    /// An error whose key is one of the design file's values names that file.
    pub fn blame(&self, e: Error) -> Error {
        match &self.file {
            Some(f) => self.design.blame(f, e),
            None => e,
        }
    }
}

/// The grasps `--grasp` asked for, or (none asked) every grasp of the hand.
pub fn chosen_grasps(asked: &[String], all: impl FnOnce() -> Vec<String>) -> Vec<String> {
    if asked.is_empty() {
        all()
    } else {
        asked.to_vec()
    }
}

/// What a closing simulation runs on (`simulate`, `crosscheck`).
#[derive(clap::Args, Debug)]
pub struct ClosingArgs {
    /// A hand file (tendon form, or coupled by mimic joints with --engine mujoco).
    pub file: PathBuf,
    /// Grasp(s) (default: all).
    #[arg(long)]
    pub grasp: Vec<String>,
    /// Design file (TOML or JSON table of parameter = value).
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Force of every tendon, N (the equal effort).
    #[arg(long, default_value_t = SimOptions::default().tendon_force_n)]
    pub tendon_force: f64,
    /// A hand coupled by mimic joints (no tendons): each driver's servo
    /// torque at the grasp posture, N·m (its equal effort).
    #[arg(long, default_value_t = SimOptions::default().drive_torque_nm)]
    pub drive_torque: f64,
}

impl ClosingArgs {
    /// The hand, the design and the grasps chosen.
    pub fn load(&self) -> Result<(TomlHand, DesignArg, Vec<String>), Error> {
        let hand = TomlHand::load(&self.file)?;
        let design = DesignArg::load(self.design.as_deref())?;
        let grasps = chosen_grasps(&self.grasp, || hand.grasps());
        Ok((hand, design, grasps))
    }
}
