//! Arguments several commands share, as types: `--design FILE` (the design,
//! errors about its values blamed on the design file), `--mode`, `--grasp`'s
//! default, and what a closing simulation runs on.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use handopt_core::{Design, Error, HandModel};
use handopt_metrics::keys::Mode;
use handopt_model::TomlHand;
use handopt_sim::SimOptions;
use std::path::{Path, PathBuf};

/// `--mode consistent|syngrasp`, parsed into the PGR definition.
pub fn mode_parser() -> impl TypedValueParser<Value = Mode> {
    PossibleValuesParser::new(["consistent", "syngrasp"]).map(|s| {
        if s == "syngrasp" {
            Mode::Syngrasp
        } else {
            Mode::Consistent
        }
    })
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
    /// A tendon-form hand file.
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
