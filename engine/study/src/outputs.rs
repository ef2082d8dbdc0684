//! The files a study's `finish` asks the run to write beside its report:
//! `files: #{ "<name>": text }` and `scatter: [#{ file, title, x_label,
//! y_label, groups: #{ "<group>": [[x, y], …] } }]` (an SVG per plot, one
//! colour per group). Names are plain file names in the run directory and
//! may not replace the run's own files. `report.json` keeps each file's
//! name and size, not its text ([`summarised`]): the files are beside it.

use crate::plot;
use handopt_core::Error;
use handopt_optim::rundir::RunDir;
use serde_json::Value;

/// The run's own files, never written by `finish`.
const RESERVED: [&str; 10] = [
    "manifest.json",
    "trace.jsonl",
    "report.json",
    "report.md",
    "lock",
    "convergence.svg",
    "best_report.svg",
    "pareto.svg",
    "sensitivity.svg",
    "sensitivity.json",
];

fn bad(script: &str, key: &str, message: String) -> Error {
    Error::input(script, key, message)
}

/// A file name `finish` may write: letters, digits, `_`, `-`, `.`; not
/// hidden, not one of the run's own.
fn checked<'a>(script: &str, key: &str, name: &'a str) -> Result<&'a str, Error> {
    let plain = !name.is_empty()
        && !name.starts_with('.')
        && name.len() <= 100
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
    if !plain {
        return Err(bad(
            script,
            key,
            format!("a plain file name (letters, digits, _ - .), got {name:?}"),
        ));
    }
    if RESERVED.contains(&name) {
        return Err(bad(
            script,
            key,
            format!("a name other than the run's own {name}"),
        ));
    }
    Ok(name)
}

/// `finish` as `report.json` keeps it: each of its `files` as
/// `{ "bytes": n }` (the text is in the file of that name beside it).
pub fn summarised(finish: &Value) -> Value {
    let mut f = finish.clone();
    if let Some(files) = f.get_mut("files").and_then(Value::as_object_mut) {
        for text in files.values_mut() {
            if let Some(t) = text.as_str() {
                *text = serde_json::json!({ "bytes": t.len() });
            }
        }
    }
    f
}

/// Write what `finish` returned under `files` and `scatter`.
pub fn write(dir: &RunDir, script: &str, finish: &Value) -> Result<(), Error> {
    if let Some(files) = finish.get("files") {
        let Some(files) = files.as_object() else {
            return Err(bad(
                script,
                "finish: files",
                "a map of file name to text".into(),
            ));
        };
        for (name, text) in files {
            let name = checked(script, "finish: files", name)?;
            let Some(text) = text.as_str() else {
                return Err(bad(
                    script,
                    "finish: files",
                    format!("{name}: text (a string), got {text}"),
                ));
            };
            dir.write_file(name, text.as_bytes())?;
        }
    }
    if let Some(plots) = finish.get("scatter") {
        let Some(plots) = plots.as_array() else {
            return Err(bad(
                script,
                "finish: scatter",
                "an array of plot maps".into(),
            ));
        };
        for p in plots {
            let (file, svg) = scatter(script, p)?;
            dir.write_file(&file, svg.as_bytes())?;
        }
    }
    Ok(())
}

/// One scatter plot map → (file name, SVG).
fn scatter(script: &str, p: &Value) -> Result<(String, String), Error> {
    let key = "finish: scatter";
    let text = |k: &str| p.get(k).and_then(Value::as_str).unwrap_or("");
    let file = checked(script, key, text("file"))?;
    if !file.ends_with(".svg") {
        return Err(bad(
            script,
            key,
            format!("a file name ending .svg, got {file:?}"),
        ));
    }
    let Some(groups) = p.get("groups").and_then(Value::as_object) else {
        return Err(bad(
            script,
            key,
            format!("{file}: groups, a map of group name to [[x, y], …]"),
        ));
    };
    let mut out = Vec::new();
    for (name, pts) in groups {
        let points: Option<Vec<(f64, f64)>> = pts.as_array().and_then(|a| {
            a.iter()
                .map(|xy| match xy.as_array().map(Vec::as_slice) {
                    Some([x, y]) => Some((x.as_f64()?, y.as_f64()?)),
                    _ => None,
                })
                .collect()
        });
        let Some(points) = points else {
            return Err(bad(
                script,
                key,
                format!("{file}: group {name}: an array of [x, y] number pairs"),
            ));
        };
        out.push((name.clone(), points));
    }
    let svg = plot::scatter(text("title"), (text("x_label"), text("y_label")), &out);
    Ok((file.to_string(), svg))
}
