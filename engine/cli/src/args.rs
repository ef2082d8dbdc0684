//! Arguments several commands share, as types: `--design FILE` (the design,
//! errors about its values blamed on the design file) and `--mode`.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use handopt_core::{Design, Error};
use handopt_metrics::keys::Mode;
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
