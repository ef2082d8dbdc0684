//! The rows of a decisive-study run: `rows.csv` as the study's `finish`
//! writes it (`scripts/decisive_study.rhai`), read into typed rows, every
//! field checked and a bad one named by file, line and column; and the
//! combined CSV of both samples.

use handopt_core::Error;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Which of the two independent samples a row is from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sample {
    /// Seed 1: where a pattern may be found.
    Discovery,
    /// Seed 2: where it must hold for a verdict.
    Confirmation,
}

impl Sample {
    /// `discovery` or `confirmation`.
    pub fn name(self) -> &'static str {
        match self {
            Sample::Discovery => "discovery",
            Sample::Confirmation => "confirmation",
        }
    }
}

/// The columns before the measures, in the order `finish` writes them.
pub const FIXED: [&str; 18] = [
    "design",
    "arm",
    "engine",
    "effort",
    "condition",
    "grasp",
    "k_spring_nm_per_rad",
    "held",
    "rested",
    "status",
    "resist_min",
    "resist_mean",
    "slip_min",
    "slip_mean",
    "limit_slip",
    "limit_compliance",
    "limit_cap",
    "limit_diverged",
];

/// One (design, arm, condition, grasp): what the physics did and the
/// measures of the design's grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub sample: Sample,
    pub design: String,
    pub arm: String,
    pub engine: String,
    pub effort: String,
    pub condition: String,
    pub grasp: String,
    pub k: f64,
    pub held: bool,
    /// The release came to rest (else the grasp resists nothing: 0 N).
    pub rested: bool,
    pub status: String,
    pub resist_min: f64,
    pub resist_mean: f64,
    pub slip_min: Option<f64>,
    pub slip_mean: Option<f64>,
    /// What ended the directions' loads: slip, compliance, cap, diverged.
    pub limits: Option<[u32; 4]>,
    /// In the order of [`Rows::measures`]; None where undefined.
    pub measures: Vec<Option<f64>>,
}

/// A sample's rows and the names of its measure columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Rows {
    pub source: PathBuf,
    pub measures: Vec<String>,
    pub rows: Vec<Row>,
}

/// The file of a run directory, or the file itself.
fn csv_path(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("rows.csv")
    } else {
        path.to_path_buf()
    }
}

/// Read one sample's `rows.csv` (or a run directory holding it).
pub fn read(path: &Path, sample: Sample) -> Result<Rows, Error> {
    let file = csv_path(path);
    let text = std::fs::read_to_string(&file).map_err(Error::io_at(&file))?;
    let name = file.display().to_string();
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = match lines.next() {
        Some((_, h)) => h.split(',').collect(),
        None => {
            return Err(Error::input(
                &name,
                "line 1",
                "a header line, got an empty file",
            ));
        }
    };
    if header.len() < FIXED.len() || header[..FIXED.len()] != FIXED {
        return Err(Error::input(
            &name,
            "line 1",
            format!(
                "the header of a decisive-study rows.csv ({} …), got {:?}",
                FIXED.join(","),
                header.join(",")
            ),
        ));
    }
    let measures: Vec<String> = header[FIXED.len()..]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut rows = Vec::new();
    for (i, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let at = Cursor {
            file: &name,
            line: i + 1,
            header: &header,
        };
        rows.push(at.row(line, sample)?);
    }
    unique(&name, &rows)?;
    Ok(Rows {
        source: file,
        measures,
        rows,
    })
}

/// Each (design, arm, condition, grasp) once.
fn unique(file: &str, rows: &[Row]) -> Result<(), Error> {
    let mut seen = std::collections::BTreeSet::new();
    for r in rows {
        if !seen.insert((&r.design, &r.arm, &r.condition, &r.grasp)) {
            return Err(Error::input(
                file,
                &r.design,
                format!(
                    "one row per (design, arm, condition, grasp), got ({}, {}, {}) twice",
                    r.arm, r.condition, r.grasp
                ),
            ));
        }
    }
    Ok(())
}

/// Where a field is read from, for its error.
struct Cursor<'a> {
    file: &'a str,
    line: usize,
    header: &'a [&'a str],
}

impl Cursor<'_> {
    fn bad(&self, col: usize, message: String) -> Error {
        Error::input(
            self.file,
            format!("line {}, column {}", self.line, self.header[col]),
            message,
        )
    }

    fn number(&self, f: &[&str], col: usize) -> Result<f64, Error> {
        match f[col].parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(col, format!("a finite number, got {:?}", f[col]))),
        }
    }

    fn optional(&self, f: &[&str], col: usize) -> Result<Option<f64>, Error> {
        if f[col].is_empty() {
            Ok(None)
        } else {
            self.number(f, col).map(Some)
        }
    }

    fn resistance(&self, f: &[&str], col: usize) -> Result<f64, Error> {
        let v = self.number(f, col)?;
        if v < 0.0 {
            return Err(self.bad(col, format!("a load of at least 0 N, got {v}")));
        }
        Ok(v)
    }

    fn boolean(&self, f: &[&str], col: usize) -> Result<bool, Error> {
        match f[col] {
            "true" => Ok(true),
            "false" => Ok(false),
            s => Err(self.bad(col, format!("true or false, got {s:?}"))),
        }
    }

    fn limits(&self, f: &[&str]) -> Result<Option<[u32; 4]>, Error> {
        if f[14..18].iter().all(|s| s.is_empty()) {
            return Ok(None);
        }
        let mut out = [0; 4];
        for (k, col) in (14..18).enumerate() {
            out[k] = f[col]
                .parse()
                .map_err(|_| self.bad(col, format!("a count of directions, got {:?}", f[col])))?;
        }
        Ok(Some(out))
    }

    fn row(&self, line: &str, sample: Sample) -> Result<Row, Error> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != self.header.len() {
            return Err(Error::input(
                self.file,
                format!("line {}", self.line),
                format!(
                    "{} fields as in the header, got {}",
                    self.header.len(),
                    f.len()
                ),
            ));
        }
        let text = |col: usize| f[col].to_string();
        Ok(Row {
            sample,
            design: text(0),
            arm: text(1),
            engine: text(2),
            effort: text(3),
            condition: text(4),
            grasp: text(5),
            k: self.number(&f, 6)?,
            held: self.boolean(&f, 7)?,
            rested: self.boolean(&f, 8)?,
            status: text(9),
            resist_min: self.resistance(&f, 10)?,
            resist_mean: self.resistance(&f, 11)?,
            slip_min: self.optional(&f, 12)?,
            slip_mean: self.optional(&f, 13)?,
            limits: self.limits(&f)?,
            measures: (FIXED.len()..f.len())
                .map(|c| self.optional(&f, c))
                .collect::<Result<_, _>>()?,
        })
    }
}

/// Both samples' rows as one CSV: `sample` after `design`, then the
/// columns of `rows.csv` (numbers only; an undefined value is empty).
pub fn combined_csv(samples: &[&Rows]) -> String {
    let measures = samples.first().map_or(&[][..], |s| &s.measures[..]);
    let mut s = String::from("design,sample");
    for c in &FIXED[1..] {
        s += &format!(",{c}");
    }
    for m in measures {
        s += &format!(",{m}");
    }
    s.push('\n');
    let num = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for r in samples.iter().flat_map(|s| &s.rows) {
        let limits = r
            .limits
            .map_or(",,,".to_string(), |l| l.map(|x| x.to_string()).join(","));
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.design,
            r.sample.name(),
            r.arm,
            r.engine,
            r.effort,
            r.condition,
            r.grasp,
            r.k,
            r.held,
            r.rested,
            r.status,
            r.resist_min,
            r.resist_mean,
            num(r.slip_min),
            num(r.slip_mean),
            limits
        );
        for v in &r.measures {
            s += &format!(",{}", num(*v));
        }
        s.push('\n');
    }
    s
}
