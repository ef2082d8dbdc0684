//! Metric parameters: one typed set with documented defaults (SynGrasp's),
//! overridable by a grasp file, a design file or `--set KEY=VALUE`.

use crate::Error;
use serde::Serialize;

/// Which PGR definition to use (DESIGN 4.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// State 2 keeps the normal force component; particular solution −G_K^R w.
    Consistent,
    /// Reproduces the published SynGrasp/Pozzi code (state 2 keeps world z).
    Syngrasp,
}

/// Parameters that metrics read. Every field has a default; every key is listed
/// in [`MetricParams::KEYS`] with its meaning.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricParams {
    /// Coulomb friction coefficient μ.
    pub mu: f64,
    /// Minimum normal force f_min (N).
    pub fmin: f64,
    /// Maximum force magnitude f_max (N).
    pub fmax: f64,
    /// Barrier switch ε of the PCR/PGR cost.
    pub epsilon: f64,
    /// External wrench on the object [f (N); m (N·m)] in world coordinates.
    pub w: [f64; 6],
    /// Friction-cone edges for the wrench-space metrics.
    pub num_edges: usize,
    /// Grasp wrench space norm: "l1" or "linf".
    pub gws: String,
    /// PGR search: "exact", "h1", "h2:K", "h3:K", "h4".
    pub pgr_search: String,
    /// PGR definition.
    pub mode: Mode,
    /// Contact stiffness used by PGR in `syngrasp` mode (N per length unit).
    pub ks: Option<f64>,
    /// Friction-cone edges of unit length (true) or of unit normal component
    /// (false, the default).
    pub edge_unit: bool,
}

impl Default for MetricParams {
    fn default() -> Self {
        Self {
            mu: 0.8,
            fmin: 1.0,
            fmax: 30.0,
            epsilon: 1e-3,
            w: [0.0; 6],
            num_edges: 8,
            gws: "l1".into(),
            pgr_search: "exact".into(),
            mode: Mode::Consistent,
            ks: None,
            edge_unit: false,
        }
    }
}

impl MetricParams {
    /// Every key `set` accepts, with a one-line description.
    pub const KEYS: &'static [(&'static str, &'static str)] = &[
        ("mu", "friction coefficient (default 0.8)"),
        ("fmin", "minimum normal force in N (default 1)"),
        ("fmax", "maximum force magnitude in N (default 30)"),
        (
            "epsilon",
            "barrier switch of the PCR/PGR cost (default 1e-3)",
        ),
        (
            "w",
            "external wrench, six comma-separated numbers (default 0)",
        ),
        ("num_edges", "friction-cone edges (default 8)"),
        ("gws", "grasp wrench space: l1 | linf (default l1)"),
        (
            "pgr_search",
            "exact | h1 | h2:K | h3:K | h4 (default exact)",
        ),
        ("mode", "consistent | syngrasp (default consistent)"),
        ("ks", "PGR contact stiffness in syngrasp mode"),
    ];

    /// Set one key from its textual value. Errors name the key and what was expected.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), Error> {
        let bad = |expected: &str| Error::input("--set", key, format!("{expected}, got {value:?}"));
        let num = |v: &str| -> Result<f64, Error> {
            let x: f64 = v.trim().parse().map_err(|_| bad("a number"))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(bad("a finite number"))
            }
        };
        match key {
            "mu" => {
                let x = num(value)?;
                if x < 0.0 {
                    return Err(bad("a friction coefficient ≥ 0"));
                }
                self.mu = x;
            }
            "fmin" => self.fmin = num(value)?,
            "fmax" => {
                let x = num(value)?;
                if x <= 0.0 {
                    return Err(bad("a force > 0"));
                }
                self.fmax = x;
            }
            "epsilon" => {
                let x = num(value)?;
                if x <= 0.0 {
                    return Err(bad("a number > 0"));
                }
                self.epsilon = x;
            }
            "w" => {
                let parts: Vec<&str> = value.split(',').collect();
                if parts.len() != 6 {
                    return Err(bad("six comma-separated numbers"));
                }
                for (i, p) in parts.iter().enumerate() {
                    self.w[i] = num(p)?;
                }
            }
            "num_edges" => {
                let n: usize = value
                    .trim()
                    .parse()
                    .map_err(|_| bad("a whole number ≥ 3"))?;
                if n < 3 {
                    return Err(bad("a whole number ≥ 3"));
                }
                self.num_edges = n;
            }
            "gws" => match value {
                "l1" | "linf" => self.gws = value.into(),
                _ => return Err(bad("l1 or linf")),
            },
            "pgr_search" => {
                let ok = matches!(value, "exact" | "h1" | "h4")
                    || value
                        .strip_prefix("h2:")
                        .or_else(|| value.strip_prefix("h3:"))
                        .is_some_and(|k| k.parse::<usize>().is_ok());
                if !ok {
                    return Err(bad("exact, h1, h2:K, h3:K or h4"));
                }
                self.pgr_search = value.into();
            }
            "mode" => {
                self.mode = match value {
                    "consistent" => Mode::Consistent,
                    "syngrasp" => Mode::Syngrasp,
                    _ => return Err(bad("consistent or syngrasp")),
                }
            }
            "ks" => {
                let x = num(value)?;
                if x <= 0.0 {
                    return Err(bad("a stiffness > 0"));
                }
                self.ks = Some(x);
            }
            _ => {
                let known: Vec<&str> = Self::KEYS.iter().map(|(k, _)| *k).collect();
                return Err(Error::input(
                    "--set",
                    key,
                    format!("one of {}", known.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// The defaults with the given values in place (a grasp file's entries).
    pub fn with_values(
        mu: Option<f64>,
        fmin: Option<f64>,
        fmax: Option<f64>,
        epsilon: Option<f64>,
        w: Option<[f64; 6]>,
        ks: Option<f64>,
    ) -> Self {
        let d = Self::default();
        Self {
            mu: mu.unwrap_or(d.mu),
            fmin: fmin.unwrap_or(d.fmin),
            fmax: fmax.unwrap_or(d.fmax),
            epsilon: epsilon.unwrap_or(d.epsilon),
            w: w.unwrap_or(d.w),
            ks: ks.or(d.ks),
            ..d
        }
    }

    /// Check the combination of values (f_min < f_max).
    pub fn validate(&self) -> Result<(), Error> {
        if self.fmin >= self.fmax {
            return Err(Error::input(
                "parameters",
                "fmin",
                format!(
                    "fmin < fmax, got fmin = {} and fmax = {}",
                    self.fmin, self.fmax
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_parses_and_rejects() {
        let mut p = MetricParams::default();
        p.set("mu", "0.5").unwrap();
        p.set("w", "0,0,-3,0,0,0").unwrap();
        p.set("pgr_search", "h3:3").unwrap();
        assert_eq!(p.mu, 0.5);
        assert_eq!(p.w[2], -3.0);
        assert!(p.set("mu", "abc").is_err());
        assert!(p.set("w", "1,2").is_err());
        assert!(p.set("nope", "1").unwrap_err().to_string().contains("nope"));
        assert!(p.set("mu", "NaN").is_err());
    }
}
