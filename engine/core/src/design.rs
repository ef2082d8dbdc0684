//! Designs, design spaces and objectives.
//!
//! A [`Design`] assigns values to named hand parameters (the `[parameters]`
//! table of a hand file). A [`DesignSpace`] is a typed list of variables whose
//! bounds it enforces itself, so no optimiser can propose a value outside them.

use crate::Error;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Values of named design variables.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Design(pub BTreeMap<String, f64>);

impl Design {
    /// An empty design (the hand file's own values).
    pub fn new() -> Self {
        Self::default()
    }

    /// Set one value.
    pub fn with(mut self, name: impl Into<String>, value: f64) -> Self {
        self.0.insert(name.into(), value);
        self
    }

    /// Value of a variable, if set.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.get(name).copied()
    }

    /// Read a design file: a TOML or JSON table of `name = value`.
    pub fn load(path: &std::path::Path) -> Result<Self, Error> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: file.clone(),
            source,
        })?;
        let map: BTreeMap<String, f64> = if path.extension().is_some_and(|e| e == "json") {
            let entries: Entries = serde_json::from_str(&text).map_err(|e| {
                Error::input(
                    &file,
                    "",
                    format!("expected a JSON object of name: number, {e}"),
                )
            })?;
            // JSON objects may repeat a key (the last one would win
            // silently); TOML refuses that itself.
            let mut map = BTreeMap::new();
            for (k, v) in entries.0 {
                if map.insert(k.clone(), v).is_some() {
                    return Err(Error::input(
                        &file,
                        &k,
                        "a parameter given once; this one is given twice",
                    ));
                }
            }
            map
        } else {
            toml::from_str(&text).map_err(|e| {
                Error::input(&file, "", format!("expected a table of name = number, {e}"))
            })?
        };
        Self::from_pairs(&file, map)
    }

    /// A design from name–value pairs read from `source` (a file, a
    /// script's map, a Python dict), every value finite: the one check
    /// however a design enters.
    pub fn from_pairs(
        source: &str,
        pairs: impl IntoIterator<Item = (String, f64)>,
    ) -> Result<Self, Error> {
        let mut map = BTreeMap::new();
        for (k, v) in pairs {
            if !v.is_finite() {
                return Err(Error::input(
                    source,
                    &k,
                    format!("a finite number, got {v}"),
                ));
            }
            map.insert(k, v);
        }
        Ok(Design(map))
    }

    /// An error about one of this design's values names the design file it
    /// was read from, not the hand file that declares the parameter: a
    /// problem whose key is a parameter this design sets moves to `file`.
    pub fn blame(&self, file: &std::path::Path, e: Error) -> Error {
        match e {
            Error::Input(mut problems) => {
                for p in &mut problems {
                    if self.0.contains_key(&p.key) {
                        p.file = file.display().to_string();
                    }
                }
                Error::Input(problems)
            }
            Error::Unknown { kind, id, known }
                if kind == "design parameter" && self.0.contains_key(&id) =>
            {
                Error::input(
                    file.display().to_string(),
                    id,
                    format!("a parameter of the hand file ({known})"),
                )
            }
            e => e,
        }
    }
}

/// A JSON object's entries in file order, repeats kept.
struct Entries(Vec<(String, f64)>);

impl<'de> Deserialize<'de> for Entries {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Entries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of name: number")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<Entries, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<String, f64>()? {
                    out.push((k, v));
                }
                Ok(Entries(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// The values a design variable may take.
#[derive(Clone, Debug, PartialEq)]
pub enum Domain {
    /// lo, lo + step, …, ≤ hi.
    Integer {
        /// lower bound
        lo: i64,
        /// upper bound
        hi: i64,
        /// step (≥ 1)
        step: i64,
    },
    /// A real in [lo, hi], optionally on a lattice of `step`.
    Float {
        /// lower bound
        lo: f64,
        /// upper bound
        hi: f64,
        /// optional lattice step
        step: Option<f64>,
    },
    /// One of the listed values.
    Choice {
        /// allowed values
        values: Vec<f64>,
    },
}

/// One design variable: a name and its domain, checked when built
/// ([`Variable::new`] and its shorthands, or read from a file): an integer
/// step ≥ 1, finite bounds lo < hi, a non-empty list of finite choices.
/// [`project`](Self::project) divides by the step and picks among the
/// choices, so no variable exists that it cannot project onto.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "VariableFile", into = "VariableFile")]
pub struct Variable {
    name: String,
    domain: Domain,
}

/// A variable as files hold it: `{"kind": "integer", "name", "lo", "hi", "step"}`.
#[derive(Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum VariableFile {
    Integer {
        name: String,
        lo: i64,
        hi: i64,
        step: i64,
    },
    Float {
        name: String,
        lo: f64,
        hi: f64,
        step: Option<f64>,
    },
    Choice {
        name: String,
        values: Vec<f64>,
    },
}

impl TryFrom<VariableFile> for Variable {
    type Error = String;
    fn try_from(f: VariableFile) -> Result<Self, String> {
        match f {
            VariableFile::Integer { name, lo, hi, step } => {
                Variable::new(name, Domain::Integer { lo, hi, step })
            }
            VariableFile::Float { name, lo, hi, step } => {
                Variable::new(name, Domain::Float { lo, hi, step })
            }
            VariableFile::Choice { name, values } => Variable::new(name, Domain::Choice { values }),
        }
    }
}

impl From<Variable> for VariableFile {
    fn from(v: Variable) -> Self {
        let name = v.name;
        match v.domain {
            Domain::Integer { lo, hi, step } => VariableFile::Integer { name, lo, hi, step },
            Domain::Float { lo, hi, step } => VariableFile::Float { name, lo, hi, step },
            Domain::Choice { values } => VariableFile::Choice { name, values },
        }
    }
}

impl Variable {
    /// A variable, or what was expected: a name; bounds lo < hi (finite;
    /// lo ≤ hi for integers) and a step ≥ 1 (integers) or > 0 (reals,
    /// finite); a non-empty list of finite choices.
    pub fn new(name: impl Into<String>, domain: Domain) -> Result<Self, String> {
        let name = name.into();
        if name.is_empty() {
            return Err("a design variable needs a name".into());
        }
        match &domain {
            Domain::Integer { lo, hi, step } if *step < 1 || hi < lo => Err(format!(
                "integer(\"{name}\"): need lo ≤ hi and step ≥ 1, got {lo}, {hi}, {step}"
            )),
            Domain::Float { lo, hi, step }
                if !(lo.is_finite() && hi.is_finite() && lo < hi)
                    || step.is_some_and(|s| !(s.is_finite() && s > 0.0)) =>
            {
                let step = step.map_or(String::new(), |s| format!(", step {s}"));
                Err(format!(
                    "float(\"{name}\"): need finite lo < hi and a finite step > 0, got {lo}, {hi}{step}"
                ))
            }
            Domain::Choice { values } if values.is_empty() => {
                Err(format!("choice(\"{name}\"): no values"))
            }
            Domain::Choice { values } if values.iter().any(|v| !v.is_finite()) => {
                Err(format!("choice(\"{name}\"): values must be finite numbers"))
            }
            _ => Ok(Variable { name, domain }),
        }
    }

    /// An integer variable: lo, lo + step, …, ≤ hi.
    pub fn integer(name: impl Into<String>, lo: i64, hi: i64, step: i64) -> Result<Self, String> {
        Self::new(name, Domain::Integer { lo, hi, step })
    }

    /// A real variable in [lo, hi], on a lattice of `step` if given.
    pub fn float(
        name: impl Into<String>,
        lo: f64,
        hi: f64,
        step: Option<f64>,
    ) -> Result<Self, String> {
        Self::new(name, Domain::Float { lo, hi, step })
    }

    /// A variable taking one of `values`.
    pub fn choice(name: impl Into<String>, values: Vec<f64>) -> Result<Self, String> {
        Self::new(name, Domain::Choice { values })
    }

    /// The variable's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// Clamp and snap a value into the variable's admissible set.
    pub fn project(&self, x: f64) -> f64 {
        match &self.domain {
            Domain::Integer { lo, hi, step } => {
                let k = ((x - *lo as f64) / *step as f64).round().max(0.0);
                let v = *lo as f64 + k * *step as f64;
                v.min(*hi as f64 - ((*hi - *lo) % *step) as f64)
                    .max(*lo as f64)
            }
            Domain::Float { lo, hi, step } => {
                let c = x.clamp(*lo, *hi);
                match step {
                    Some(s) => {
                        let k = ((c - lo) / s).round();
                        (lo + k * s).min(*hi)
                    }
                    None => c,
                }
            }
            Domain::Choice { values } => values
                .iter()
                .copied()
                .min_by(|a, b| (a - x).abs().total_cmp(&(b - x).abs()))
                .unwrap_or(x),
        }
    }

    /// The smallest and largest admissible values.
    pub fn bounds(&self) -> (f64, f64) {
        match &self.domain {
            Domain::Integer { lo, hi, .. } => (*lo as f64, *hi as f64),
            Domain::Float { lo, hi, .. } => (*lo, *hi),
            Domain::Choice { values } => (
                values.iter().copied().fold(f64::INFINITY, f64::min),
                values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }

    /// Whether `x` is exactly admissible.
    pub fn contains(&self, x: f64) -> bool {
        (self.project(x) - x).abs() <= 1e-12 * x.abs().max(1.0)
    }
}

/// A typed design space: variables (each valid by construction) with
/// unique names — enforced by [`push`](Self::push) and
/// [`with_variables`](Self::with_variables), the only ways in (a space read
/// from a file is checked the same way).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SpaceFile")]
pub struct DesignSpace {
    variables: Vec<Variable>,
}

/// A design space as stored (checked into a [`DesignSpace`]).
#[derive(Deserialize)]
struct SpaceFile {
    variables: Vec<Variable>,
}

impl TryFrom<SpaceFile> for DesignSpace {
    type Error = String;
    fn try_from(f: SpaceFile) -> Result<Self, String> {
        DesignSpace::with_variables(f.variables)
    }
}

impl DesignSpace {
    /// An empty space.
    pub fn new() -> Self {
        Self::default()
    }

    /// A space of these variables, checked.
    pub fn with_variables(vars: Vec<Variable>) -> Result<Self, String> {
        let mut s = Self::new();
        for v in vars {
            s.push(v)?;
        }
        Ok(s)
    }

    /// Add a variable: its name must be new.
    pub fn push(&mut self, v: Variable) -> Result<(), String> {
        if self.variables.iter().any(|x| x.name() == v.name()) {
            return Err(format!("design variable \"{}\" is defined twice", v.name()));
        }
        self.variables.push(v);
        Ok(())
    }

    /// The variables, in order.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// Clamp and snap every coordinate into its variable's admissible set.
    pub fn project(&self, x: &[f64]) -> Vec<f64> {
        self.variables
            .iter()
            .zip(x)
            .map(|(v, &xi)| v.project(xi))
            .collect()
    }

    /// Project a raw vector into the space and name it.
    pub fn design(&self, x: &[f64]) -> Design {
        Design(
            self.variables
                .iter()
                .zip(x)
                .map(|(v, &xi)| (v.name().to_string(), v.project(xi)))
                .collect(),
        )
    }
}

/// A successful evaluation: objective values (minimised) and the
/// objective's report (per-grasp numbers, for a run's outputs).
#[derive(Clone, Debug, PartialEq)]
pub struct Scored {
    /// Objective values (minimised).
    pub values: Vec<f64>,
    /// What the objective reported besides its values.
    pub report: Option<serde_json::Value>,
}

impl From<Vec<f64>> for Scored {
    fn from(values: Vec<f64>) -> Self {
        Self {
            values,
            report: None,
        }
    }
}

/// An evaluation budget: 1 to [`Budget::MAX`] evaluations, whatever it came
/// from (a script's `budget`, `--budget`, a stage's budget).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Budget(usize);

impl Budget {
    /// The largest budget: a million evaluations. The article runs 2000; a
    /// million designs is a trace of about 200 MB (a stage budget of 10¹²
    /// wrote 216 MB in two minutes before it was stopped).
    pub const MAX: usize = 1_000_000;

    /// `n` evaluations, or why not ("1 to 1000000 evaluations, got 0").
    pub fn new(n: i64) -> Result<Self, String> {
        if (1..=Self::MAX as i64).contains(&n) {
            Ok(Self(n as usize))
        } else {
            Err(format!("1 to {} evaluations, got {n}", Self::MAX))
        }
    }

    /// The number of evaluations.
    pub fn get(self) -> usize {
        self.0
    }
}

impl TryFrom<usize> for Budget {
    type Error = String;
    fn try_from(n: usize) -> Result<Self, String> {
        Self::new(i64::try_from(n).unwrap_or(i64::MAX))
    }
}

impl std::str::FromStr for Budget {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let n = s
            .trim()
            .parse::<i64>()
            .map_err(|_| format!("1 to {} evaluations (an integer), got {s:?}", Self::MAX))?;
        Self::new(n)
    }
}

impl std::fmt::Display for Budget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// What an optimiser minimises: one or more objective values per design
/// (a study script's objective function, or any closure). `Err` fails that
/// evaluation with its reason; the run goes on.
pub trait Objective: Sync {
    /// Evaluate a design.
    fn evaluate(&self, design: &Design) -> Result<Scored, String>;
}

impl<F: Fn(&Design) -> Result<Scored, String> + Sync> Objective for F {
    fn evaluate(&self, design: &Design) -> Result<Scored, String> {
        self(design)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn budget_is_checked_however_it_is_built() {
        assert_eq!(Budget::new(1).unwrap().get(), 1);
        assert_eq!("1000000".parse::<Budget>().unwrap().get(), Budget::MAX);
        assert_eq!(
            Budget::new(0).unwrap_err(),
            "1 to 1000000 evaluations, got 0"
        );
        assert!(Budget::new(-3).is_err());
        assert!(Budget::new(1_000_001).is_err());
        assert!("12x".parse::<Budget>().unwrap_err().contains("\"12x\""));
    }

    use super::*;

    fn int(name: &str, lo: i64, hi: i64, step: i64) -> Result<Variable, String> {
        Variable::integer(name, lo, hi, step)
    }

    fn float(lo: f64, hi: f64, step: Option<f64>) -> Result<Variable, String> {
        Variable::float("x", lo, hi, step)
    }

    /// No variable exists that `project` cannot handle (a zero step divided
    /// by, an empty choice that let any value through), however it is
    /// built: by a constructor or read from JSON.
    #[test]
    fn a_bad_variable_cannot_be_built() {
        let bad = [
            (
                int("r", 5, 9, 0),
                "step ≥ 1",
                r#"{"kind":"integer","name":"r","lo":5,"hi":9,"step":0}"#,
            ),
            (
                int("r", 9, 5, 1),
                "lo ≤ hi",
                r#"{"kind":"integer","name":"r","lo":9,"hi":5,"step":1}"#,
            ),
            (
                float(1.0, 0.0, None),
                "lo < hi",
                r#"{"kind":"float","name":"x","lo":1.0,"hi":0.0}"#,
            ),
            (float(0.0, f64::INFINITY, None), "finite", ""),
            (
                float(0.0, 1.0, Some(0.0)),
                "step > 0",
                r#"{"kind":"float","name":"x","lo":0,"hi":1,"step":0}"#,
            ),
            (float(0.0, 1.0, Some(f64::NAN)), "step > 0", ""),
            (
                Variable::choice("c", vec![]),
                "no values",
                r#"{"kind":"choice","name":"c","values":[]}"#,
            ),
            (Variable::choice("c", vec![1.0, f64::NAN]), "finite", ""),
            (
                int("", 0, 1, 1),
                "a name",
                r#"{"kind":"integer","name":"","lo":0,"hi":1,"step":1}"#,
            ),
        ];
        for (v, words, json) in bad {
            let e = v.unwrap_err();
            assert!(e.contains(words), "{e}");
            // JSON has no NaN or infinity.
            if !json.is_empty() {
                assert!(serde_json::from_str::<Variable>(json).is_err(), "{json}");
                let space = format!(r#"{{"variables":[{json}]}}"#);
                assert!(
                    serde_json::from_str::<DesignSpace>(&space).is_err(),
                    "{space}"
                );
            }
        }
        let int = |n, lo, hi, step| int(n, lo, hi, step).unwrap();
        let float = |lo, hi, step| float(lo, hi, step).unwrap();
        let mut s = DesignSpace::new();
        s.push(int("r", 5, 9, 2)).unwrap();
        s.push(float(0.0, 1.0, None)).unwrap();
        let twice = s.push(int("r", 0, 1, 1)).unwrap_err();
        assert!(twice.contains("defined twice"), "{twice}");
        assert_eq!(s.variables().len(), 2);
        // Projection within the kept invariants: 5, 7, 9 and [0, 1].
        assert_eq!(s.project(&[8.1, 3.0]), vec![9.0, 1.0]);
        let text = serde_json::to_string(&s).unwrap();
        assert!(
            text.contains(r#"{"kind":"integer","name":"r","lo":5,"hi":9,"step":2}"#),
            "{text}"
        );
        let back: DesignSpace = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
    }
}
