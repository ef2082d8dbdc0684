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
        for (k, v) in &map {
            if !v.is_finite() {
                return Err(Error::input(&file, k, "a finite number"));
            }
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

/// One design variable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Variable {
    /// lo, lo + step, …, ≤ hi.
    Integer {
        /// name
        name: String,
        /// lower bound
        lo: i64,
        /// upper bound
        hi: i64,
        /// step (≥ 1)
        step: i64,
    },
    /// A real in [lo, hi], optionally on a lattice of `step`.
    Float {
        /// name
        name: String,
        /// lower bound
        lo: f64,
        /// upper bound
        hi: f64,
        /// optional lattice step
        step: Option<f64>,
    },
    /// One of the listed values.
    Choice {
        /// name
        name: String,
        /// allowed values
        values: Vec<f64>,
    },
}

impl Variable {
    /// The variable's name.
    pub fn name(&self) -> &str {
        match self {
            Variable::Integer { name, .. }
            | Variable::Float { name, .. }
            | Variable::Choice { name, .. } => name,
        }
    }

    /// Clamp and snap a value into the variable's admissible set.
    pub fn project(&self, x: f64) -> f64 {
        match self {
            Variable::Integer { lo, hi, step, .. } => {
                let k = ((x - *lo as f64) / *step as f64).round().max(0.0);
                let v = *lo as f64 + k * *step as f64;
                v.min(*hi as f64 - ((*hi - *lo) % *step) as f64)
                    .max(*lo as f64)
            }
            Variable::Float { lo, hi, step, .. } => {
                let c = x.clamp(*lo, *hi);
                match step {
                    Some(s) if *s > 0.0 => {
                        let k = ((c - lo) / s).round();
                        (lo + k * s).min(*hi)
                    }
                    _ => c,
                }
            }
            Variable::Choice { values, .. } => values
                .iter()
                .copied()
                .min_by(|a, b| (a - x).abs().total_cmp(&(b - x).abs()))
                .unwrap_or(x),
        }
    }

    /// The smallest and largest admissible values.
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Variable::Integer { lo, hi, .. } => (*lo as f64, *hi as f64),
            Variable::Float { lo, hi, .. } => (*lo, *hi),
            Variable::Choice { values, .. } => (
                values.iter().copied().fold(f64::INFINITY, f64::min),
                values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }

    /// Whether `x` is exactly admissible.
    pub fn contains(&self, x: f64) -> bool {
        (self.project(x) - x).abs() <= 1e-12 * x.abs().max(1.0)
    }

    /// The variable's invariants, with what was expected when one fails: a
    /// name; bounds lo < hi (finite; lo ≤ hi for integers) and a step ≥ 1
    /// (integers) or > 0 (reals, finite); a non-empty list of finite choices.
    /// [`project`](Self::project) divides by the step and picks among the
    /// choices, so a space holds only variables that pass.
    pub fn check(&self) -> Result<(), String> {
        let name = self.name();
        if name.is_empty() {
            return Err("a design variable needs a name".into());
        }
        match self {
            Variable::Integer { lo, hi, step, .. } if *step < 1 || hi < lo => Err(format!(
                "integer(\"{name}\"): need lo ≤ hi and step ≥ 1, got {lo}, {hi}, {step}"
            )),
            Variable::Float { lo, hi, step, .. }
                if !(lo.is_finite() && hi.is_finite() && lo < hi)
                    || step.is_some_and(|s| !(s.is_finite() && s > 0.0)) =>
            {
                let step = step.map_or(String::new(), |s| format!(", step {s}"));
                Err(format!(
                    "float(\"{name}\"): need finite lo < hi and a finite step > 0, got {lo}, {hi}{step}"
                ))
            }
            Variable::Choice { values, .. } if values.is_empty() => {
                Err(format!("choice(\"{name}\"): no values"))
            }
            Variable::Choice { values, .. } if values.iter().any(|v| !v.is_finite()) => {
                Err(format!("choice(\"{name}\"): values must be finite numbers"))
            }
            _ => Ok(()),
        }
    }
}

/// A typed design space: variables with unique names, each passing
/// [`Variable::check`] — enforced by [`push`](Self::push) and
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

    /// Add a variable: it must pass [`Variable::check`] and its name be new.
    pub fn push(&mut self, v: Variable) -> Result<(), String> {
        v.check()?;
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
    use super::*;

    fn int(name: &str, lo: i64, hi: i64, step: i64) -> Variable {
        Variable::Integer {
            name: name.into(),
            lo,
            hi,
            step,
        }
    }

    fn float(lo: f64, hi: f64, step: Option<f64>) -> Variable {
        Variable::Float {
            name: "x".into(),
            lo,
            hi,
            step,
        }
    }

    /// A space refuses what `project` cannot handle (a zero step divided
    /// by, an empty choice that let any value through), however the space
    /// is built: pushed, listed or read from JSON.
    #[test]
    fn a_space_keeps_its_variables_invariants() {
        let bad = [
            (int("r", 5, 9, 0), "step ≥ 1"),
            (int("r", 9, 5, 1), "lo ≤ hi"),
            (float(1.0, 0.0, None), "lo < hi"),
            (float(0.0, f64::INFINITY, None), "finite"),
            (float(0.0, 1.0, Some(0.0)), "step > 0"),
            (float(0.0, 1.0, Some(f64::NAN)), "step > 0"),
            (
                Variable::Choice {
                    name: "c".into(),
                    values: vec![],
                },
                "no values",
            ),
            (
                Variable::Choice {
                    name: "c".into(),
                    values: vec![1.0, f64::NAN],
                },
                "finite",
            ),
            (int("", 0, 1, 1), "a name"),
        ];
        for (v, words) in bad {
            let e = DesignSpace::new().push(v.clone()).unwrap_err();
            assert!(e.contains(words), "{v:?}: {e}");
            assert!(DesignSpace::with_variables(vec![v.clone()]).is_err());
            let json = serde_json::json!({ "variables": [v] }).to_string();
            // JSON has no NaN or infinity (they are written as null).
            if !json.contains("null") {
                assert!(
                    serde_json::from_str::<DesignSpace>(&json).is_err(),
                    "{json}"
                );
            }
        }
        let mut s = DesignSpace::new();
        s.push(int("r", 5, 9, 2)).unwrap();
        s.push(float(0.0, 1.0, None)).unwrap();
        let twice = s.push(int("r", 0, 1, 1)).unwrap_err();
        assert!(twice.contains("defined twice"), "{twice}");
        assert_eq!(s.variables().len(), 2);
        // Projection within the kept invariants: 5, 7, 9 and [0, 1].
        assert_eq!(s.project(&[8.1, 3.0]), vec![9.0, 1.0]);
        let back: DesignSpace = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }
}
