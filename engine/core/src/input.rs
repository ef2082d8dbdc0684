//! Input files: read once, schema found. Each hand model parses the text
//! of the schemas it registers (the spec types live with the model).

use crate::error::{Error, Problem};
use std::path::{Path, PathBuf};

/// A file read once, with the schema it declares.
#[derive(Clone, Debug)]
pub struct InputFile {
    /// Where it was read.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
    /// The `schema` key.
    pub schema: String,
    /// JSON (else TOML).
    pub json: bool,
}

impl InputFile {
    /// Read `path` and find its `schema` key (TOML or JSON).
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = read_text(path)?;
        let (schema, json) = detect(&path.display().to_string(), &text)?;
        Ok(Self {
            path: path.into(),
            text,
            schema,
            json,
        })
    }

    /// The file name for messages.
    pub fn name(&self) -> String {
        self.path.display().to_string()
    }
}

fn problem(file: &str, key: impl Into<String>, message: impl Into<String>) -> Problem {
    Problem {
        file: file.into(),
        key: key.into(),
        message: message.into(),
    }
}

/// A TOML parse error as a problem with its line.
pub fn toml_problem(file: &str, text: &str, e: &toml::de::Error) -> Problem {
    let (line, col) = e
        .span()
        .map(|s| {
            let before = &text[..s.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            (line, col)
        })
        .unwrap_or((0, 0));
    let msg = e.message().to_string();
    if line > 0 {
        problem(file, format!("line {line}, column {col}"), msg)
    } else {
        problem(file, "", msg)
    }
}

/// Read a file's text, mapping I/O errors.
pub fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Which schema a text declares (`schema` key of a TOML or JSON document),
/// and whether it is JSON.
fn detect(file: &str, text: &str) -> Result<(String, bool), Error> {
    // JSON when it looks like JSON or is named so; a JSON value that is not
    // an object ([1, 2], null) gets a JSON message, not a TOML parse error.
    let parsed = serde_json::from_str::<serde_json::Value>(text).ok();
    let is_json = parsed.is_some()
        || text.trim_start().starts_with(['{', '['])
        || file.to_ascii_lowercase().ends_with(".json");
    if parsed.as_ref().is_some_and(|v| !v.is_object()) {
        return Err(Error::input(
            file,
            "",
            "a JSON object with a schema key, got a JSON value that is not an object",
        ));
    }
    let schema = if is_json {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            Error::input(
                file,
                format!("line {}", e.line()),
                format!("not valid JSON: {e}"),
            )
        })?;
        v.get("schema").and_then(|s| s.as_str()).map(str::to_string)
    } else {
        let v: toml::Table =
            toml::from_str(text).map_err(|e| Error::Input(vec![toml_problem(file, text, &e)]))?;
        v.get("schema").and_then(|s| s.as_str()).map(str::to_string)
    };
    match schema {
        Some(s) => Ok((s, is_json)),
        None => Err(Error::input(
            file,
            "schema",
            "a schema key naming the file format (handopt metrics lists them)",
        )),
    }
}
