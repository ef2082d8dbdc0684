//! Errors: `Err` is for bad input, misuse and I/O. Singular grasps and failed
//! closures are outcomes (see [`crate::Singularity`]), not errors.

use std::fmt;

/// One problem found in an input: where (file and key path) and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// File (or pseudo-source such as `--set`).
    pub file: String,
    /// Key path inside the file, e.g. `grasps[2].contacts[0].link`.
    pub key: String,
    /// What was expected, and what was found.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}: {}: {}", self.file, self.key, self.message)
        }
    }
}

/// The place of a problem with a setting: see [`Error::setting`].
pub const OPTIONS: &str = "options";

/// handopt's error type.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Bad input: every problem found, each naming file, key and expectation.
    #[error("{}", render(.0))]
    Input(Vec<Problem>),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Something unknown was asked for by id (metric, grasp, optimiser ...).
    #[error("unknown {kind} {id:?}; known: {known}")]
    Unknown {
        /// What kind of thing.
        kind: &'static str,
        /// The id asked for.
        id: String,
        /// The ids that exist.
        known: String,
    },
    /// A computation failed in a way that is not an outcome (a bug or a numerical breakdown).
    #[error("{0}")]
    Failed(String),
    /// A study script is wrong: the message is already rendered as
    /// `path:LINE:COL: message` with the source line and a caret.
    #[error("{0}")]
    Script(String),
    /// A run stopped early (Ctrl-C) and can be continued: the directory
    /// that holds it (the caller says how to continue: the command line
    /// names its command). Exit status 130, as a shell gives an interrupted
    /// command.
    #[error("stopped early; {} holds the run so far and resumes it", .0.display())]
    Interrupted(std::path::PathBuf),
    /// A new run was asked for in a directory that holds one (bad input,
    /// exit 2; the caller says how to resume it).
    #[error("{}: already holds a run; resume it, or choose another directory", .0.display())]
    RunExists(std::path::PathBuf),
}

fn render(problems: &[Problem]) -> String {
    problems
        .iter()
        .map(|p| p.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

impl Error {
    /// One input problem.
    pub fn input(
        file: impl Into<String>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input(vec![Problem {
            file: file.into(),
            key: key.into(),
            message: message.into(),
        }])
    }

    /// A problem with a setting of a call: `key` is the field's name in its
    /// options (`tendon_force_n`, `out`, `shard`), the place [`OPTIONS`].
    /// Libraries name settings this way only; the command line shows each
    /// as its flag (`engine/cli/src/flags.rs`), a script as its map key.
    pub fn setting(key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::input(OPTIONS, key, message)
    }

    /// The `Io` error of a read or write of `path`, for `map_err`.
    pub fn io_at(path: &std::path::Path) -> impl Fn(std::io::Error) -> Error + '_ {
        move |source| Error::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// Whether this is a bad-input error (exit status 2).
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            Error::Input(_)
                | Error::Unknown { .. }
                | Error::Io { .. }
                | Error::Script(_)
                | Error::RunExists(_)
        )
    }
}

/// A number for a message: plain when short, else in scientific notation
/// (so 1e308 is not printed with 309 digits).
pub fn short(x: f64) -> String {
    let plain = format!("{x}");
    let mid = x == 0.0 || (1e-4..1e6).contains(&x.abs());
    if plain.len() <= 12 && (mid || !x.is_finite()) {
        plain
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod short_tests {
    #[test]
    fn long_numbers_are_scientific() {
        assert_eq!(super::short(0.25), "0.25");
        assert_eq!(super::short(-3.0), "-3");
        assert_eq!(super::short(1e308), "1e308");
        assert_eq!(super::short(1.5e-20), "1.5e-20");
        assert_eq!(super::short(f64::NAN), "NaN");
        assert_eq!(super::short(1e6), "1e6");
        assert_eq!(super::short(-1e6), "-1e6");
        assert_eq!(super::short(1e6), "1e6");
        assert_eq!(super::short(-1e6), "-1e6");
    }
}
