//! Metric parameters. Core knows only the shared physics of a grasp
//! (μ, f_min, f_max, ε, w); every other knob is declared once, as a
//! [`Key`], by the metric crate that reads it, with its parser. Values enter
//! from a grasp file, a design, `--set KEY=VALUE` or a script, and all of them
//! go through [`MetricParams::set`] and the declaring key's parser, so a value
//! is checked the same way however it enters.

use crate::Error;
use serde::Serialize;
use std::collections::BTreeMap;

/// The parameters handed to a metric: the shared physics, plus metric-specific
/// settings stored as checked text and read back with [`Key::get`].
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
    /// Metric-specific settings by key (already checked by their key's parser).
    pub settings: BTreeMap<String, String>,
}

impl Default for MetricParams {
    fn default() -> Self {
        Self {
            mu: 0.8,
            fmin: 1.0,
            fmax: 30.0,
            epsilon: 1e-3,
            w: [0.0; 6],
            settings: BTreeMap::new(),
        }
    }
}

/// A parameter key as metrics declare it: a name, a line of documentation
/// (grammar and default) and a check-and-store of a textual value.
pub trait ParamKey: Sync {
    /// The key (`mu`, `pgr_search`, ...).
    fn name(&self) -> &'static str;
    /// Grammar and default, one line.
    fn doc(&self) -> &'static str;
    /// Parse `value`; on success store it in `params`. `Err` says what was expected.
    fn store(&self, params: &mut MetricParams, value: &str) -> Result<(), String>;
}

/// A metric-specific key with a typed value: parsed by `parse`, stored as
/// text in [`MetricParams::settings`], read back with [`Key::get`].
pub struct Key<T: 'static> {
    /// The key.
    pub name: &'static str,
    /// Grammar and default, one line.
    pub doc: &'static str,
    /// Parser; `Err` says what was expected.
    pub parse: fn(&str) -> Result<T, String>,
    /// The value when the key is not set.
    pub default: fn() -> T,
}

impl<T> Key<T> {
    /// The value in `params`, or the default.
    pub fn get(&self, params: &MetricParams) -> Result<T, Error> {
        match params.settings.get(self.name) {
            None => Ok((self.default)()),
            Some(v) => (self.parse)(v)
                .map_err(|e| Error::input("parameters", self.name, format!("{e}, got {v:?}"))),
        }
    }
}

impl<T> ParamKey for Key<T> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn doc(&self) -> &'static str {
        self.doc
    }
    fn store(&self, params: &mut MetricParams, value: &str) -> Result<(), String> {
        (self.parse)(value)?;
        params
            .settings
            .insert(self.name.into(), value.trim().into());
        Ok(())
    }
}

/// The valid range of a number, one table for every entry point (grasp
/// files, `--set`, designs, scripts) and for the final check before a
/// metric runs ([`MetricParams::validate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// What the number is ("a friction coefficient").
    pub what: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Whether the lower bound is excluded.
    pub lo_open: bool,
    /// Upper bound (included).
    pub hi: f64,
}

impl Range {
    /// `x` if it is finite and in range, else what was expected.
    pub fn check(&self, x: f64) -> Result<f64, String> {
        let above = if self.lo_open {
            x > self.lo
        } else {
            x >= self.lo
        };
        if x.is_finite() && above && x <= self.hi {
            Ok(x)
        } else {
            Err(format!("{}, got {}", self.describe(), crate::short(x)))
        }
    }

    /// "a friction coefficient, 0 ≤ x ≤ 10".
    pub fn describe(&self) -> String {
        let op = if self.lo_open { "<" } else { "≤" };
        format!(
            "{}, {} {op} x ≤ {}",
            self.what,
            crate::short(self.lo),
            crate::short(self.hi)
        )
    }
}

/// μ: no real contact pair exceeds about 2; above 10 the friction cone is
/// numerically a half-space and the cone solvers lose accuracy (μ = 1e308
/// stopped clarabel with a numerical error).
pub const MU_RANGE: Range = Range {
    what: "a friction coefficient",
    lo: 0.0,
    lo_open: false,
    hi: 10.0,
};
/// f_min in N (a hand's contact forces are far below 10⁶ N; larger values
/// only break the barrier's scaling).
pub const FMIN_RANGE: Range = Range {
    what: "a force in N",
    lo: 0.0,
    lo_open: false,
    hi: 1e6,
};
/// f_max in N.
pub const FMAX_RANGE: Range = Range {
    what: "a force in N",
    lo: 0.0,
    lo_open: true,
    hi: 1e6,
};
/// ε, the barrier switch of the PCR/PGR cost.
pub const EPSILON_RANGE: Range = Range {
    what: "a barrier switch",
    lo: 0.0,
    lo_open: true,
    hi: 1.0,
};
/// A component of the external wrench (N or N·m).
pub const W_RANGE: Range = Range {
    what: "a wrench component in N or N·m",
    lo: -1e6,
    lo_open: false,
    hi: 1e6,
};
/// A stiffness of the contact model (N/m): far above any real contact, low
/// enough that the compliance sums cannot overflow.
pub const STIFFNESS_RANGE: Range = Range {
    what: "a stiffness",
    lo: 0.0,
    lo_open: true,
    hi: 1e12,
};

/// A key of the shared physics, stored in its field(s) of [`MetricParams`].
pub struct PhysicsKey {
    name: &'static str,
    doc: &'static str,
    /// Each stored number's range.
    pub range: Range,
    /// How many numbers (1, or 6 for `w`).
    len: usize,
    field: fn(&MetricParams) -> &[f64],
    field_mut: fn(&mut MetricParams) -> &mut [f64],
}

impl PhysicsKey {
    /// The values of this key in `params`.
    pub fn values<'a>(&self, params: &'a MetricParams) -> &'a [f64] {
        (self.field)(params)
    }

    /// Check values against the range (`Err` says what was expected).
    pub fn check(&self, values: &[f64]) -> Result<(), String> {
        if values.len() != self.len {
            return Err(format!("{} comma-separated numbers", self.len));
        }
        values
            .iter()
            .try_for_each(|&x| self.range.check(x).map(|_| ()))
    }
}

/// Largest number of edges of a linearised friction cone, wherever it is
/// given: 64 edges approximate the cone to 0.12 % (1 − cos(π/64)); more only
/// slow the wrench-space hulls down (Q_eps grows past a minute at 10⁴ edges).
pub const MAX_CONE_EDGES: usize = 64;

/// A finite number.
pub fn parse_number(v: &str) -> Result<f64, String> {
    match v.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("a finite number".into()),
        Err(_) => Err("a number".into()),
    }
}

/// A finite number `> 0`.
pub fn parse_positive(v: &str) -> Result<f64, String> {
    match parse_number(v)? {
        x if x > 0.0 => Ok(x),
        _ => Err("a number > 0".into()),
    }
}

/// μ.
pub static MU: PhysicsKey = PhysicsKey {
    name: "mu",
    doc: "friction coefficient μ, 0 ≤ μ ≤ 10 (default 0.8)",
    range: MU_RANGE,
    len: 1,
    field: |p| std::slice::from_ref(&p.mu),
    field_mut: |p| std::slice::from_mut(&mut p.mu),
};
/// f_min.
pub static FMIN: PhysicsKey = PhysicsKey {
    name: "fmin",
    doc: "minimum normal force in N, 0 ≤ fmin ≤ 1e6, fmin < fmax (default 1)",
    range: FMIN_RANGE,
    len: 1,
    field: |p| std::slice::from_ref(&p.fmin),
    field_mut: |p| std::slice::from_mut(&mut p.fmin),
};
/// f_max.
pub static FMAX: PhysicsKey = PhysicsKey {
    name: "fmax",
    doc: "maximum force magnitude in N, 0 < fmax ≤ 1e6 (default 30)",
    range: FMAX_RANGE,
    len: 1,
    field: |p| std::slice::from_ref(&p.fmax),
    field_mut: |p| std::slice::from_mut(&mut p.fmax),
};
/// ε.
pub static EPSILON: PhysicsKey = PhysicsKey {
    name: "epsilon",
    doc: "barrier switch of the PCR/PGR cost, 0 < ε ≤ 1 (default 1e-3)",
    range: EPSILON_RANGE,
    len: 1,
    field: |p| std::slice::from_ref(&p.epsilon),
    field_mut: |p| std::slice::from_mut(&mut p.epsilon),
};
/// The external wrench.
pub static W: PhysicsKey = PhysicsKey {
    name: "w",
    doc: "external wrench [f (N); m (N·m)], six comma-separated numbers, each within ±1e6 (default 0)",
    range: W_RANGE,
    len: 6,
    field: |p| &p.w[..],
    field_mut: |p| &mut p.w[..],
};

impl ParamKey for PhysicsKey {
    fn name(&self) -> &'static str {
        self.name
    }
    fn doc(&self) -> &'static str {
        self.doc
    }
    fn store(&self, params: &mut MetricParams, value: &str) -> Result<(), String> {
        let values = value
            .split(',')
            .map(parse_number)
            .collect::<Result<Vec<f64>, String>>()?;
        self.check(&values)?;
        (self.field_mut)(params).copy_from_slice(&values);
        Ok(())
    }
}

/// How a contact transmits force: one model per grasp, read by the metrics
/// and by every engine (docs/metrics.md, "The contact model").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// A point with Coulomb friction: three force components, no moment
    /// about the normal (SynGrasp's default and the article's).
    HardFinger,
    /// A hard finger that also carries a moment about its normal of up to
    /// γ f_n, γ the torsional friction (m).
    SoftFinger,
}

impl ContactModel {
    /// `hard_finger` or `soft_finger`.
    pub fn name(self) -> &'static str {
        match self {
            ContactModel::HardFinger => "hard_finger",
            ContactModel::SoftFinger => "soft_finger",
        }
    }

    /// The model of `p` and its torsional friction γ (m; 0 for a hard
    /// finger). A torsional friction given to hard fingers is refused: it
    /// would be silently ignored.
    pub fn of(p: &MetricParams) -> Result<(Self, f64), Error> {
        let model = CONTACT_MODEL.get(p)?;
        let given = p.settings.contains_key(TORSIONAL_FRICTION.name);
        match model {
            ContactModel::SoftFinger => Ok((model, TORSIONAL_FRICTION.get(p)?)),
            ContactModel::HardFinger if given => Err(Error::input(
                "parameters",
                TORSIONAL_FRICTION.name,
                "no torsional friction for hard-finger contacts (set contact_model = soft_finger, or leave it out)",
            )),
            ContactModel::HardFinger => Ok((model, 0.0)),
        }
    }

    /// Why `metric`, defined for hard-finger contacts only (PCR, PGR), does
    /// not score `p`: `Some` when `p` asks for another model (the metric is
    /// then `refused` with this reason, never scored as hard); `Err` for a
    /// contact model that does not parse.
    pub fn hard_only(p: &MetricParams, metric: &str) -> Result<Option<String>, Error> {
        Ok(match Self::of(p)?.0 {
            ContactModel::HardFinger => None,
            other => Some(format!(
                "{metric} is defined for hard-finger contacts only; this grasp's contact_model is {}",
                other.name()
            )),
        })
    }
}

/// The torsional friction γ of a soft finger (m): a contact patch wider
/// than 10 cm is not a finger's.
pub const TORSION_RANGE: Range = Range {
    what: "a torsional friction in m",
    lo: 0.0,
    lo_open: true,
    hi: 0.1,
};

/// `contact_model = hard_finger | soft_finger`.
pub static CONTACT_MODEL: Key<ContactModel> = Key {
    name: "contact_model",
    doc: "contact model: hard_finger | soft_finger (default hard_finger)",
    parse: |v| match v.trim() {
        "hard_finger" => Ok(ContactModel::HardFinger),
        "soft_finger" => Ok(ContactModel::SoftFinger),
        _ => Err("hard_finger or soft_finger".into()),
    },
    default: || ContactModel::HardFinger,
};

/// `torsional_friction`: γ of soft-finger contacts (m); MuJoCo's default.
pub static TORSIONAL_FRICTION: Key<f64> = Key {
    name: "torsional_friction",
    doc: "torsional friction γ of soft-finger contacts in m, 0 < γ ≤ 0.1 (default 0.005, MuJoCo's)",
    parse: |v| TORSION_RANGE.check(parse_number(v)?),
    default: || 0.005,
};

/// The shared physics keys, in documentation order.
pub static PHYSICS: [&dyn ParamKey; 5] = [&MU, &FMIN, &FMAX, &EPSILON, &W];
/// The same keys, typed (with their ranges).
pub static PHYSICS_KEYS: [&PhysicsKey; 5] = [&MU, &FMIN, &FMAX, &EPSILON, &W];

impl MetricParams {
    /// Set `key` from its textual value, where `known` are the keys of the
    /// metrics that will read these parameters. Errors name the key, what was
    /// expected and what was given.
    pub fn set(&mut self, key: &str, value: &str, known: &[&dyn ParamKey]) -> Result<(), Error> {
        let Some(k) = known.iter().find(|k| k.name() == key) else {
            let mut names: Vec<&str> = known.iter().map(|k| k.name()).collect();
            names.sort_unstable();
            names.dedup();
            return Err(Error::input(
                "params",
                key,
                format!(
                    "a parameter read by the requested metrics, one of: {}",
                    names.join(", ")
                ),
            ));
        };
        k.store(self, value)
            .map_err(|e| Error::input("params", key, format!("{e}, got {value:?}")))
    }

    /// The defaults with the given physics in place (a grasp file's entries).
    pub fn with_values(
        mu: Option<f64>,
        fmin: Option<f64>,
        fmax: Option<f64>,
        epsilon: Option<f64>,
        w: Option<[f64; 6]>,
    ) -> Self {
        let d = Self::default();
        Self {
            mu: mu.unwrap_or(d.mu),
            fmin: fmin.unwrap_or(d.fmin),
            fmax: fmax.unwrap_or(d.fmax),
            epsilon: epsilon.unwrap_or(d.epsilon),
            w: w.unwrap_or(d.w),
            settings: BTreeMap::new(),
        }
    }

    /// A metric-specific setting given by a file (stored as text, checked when
    /// read and by [`MetricParams::set`] when it comes from outside).
    pub fn with_setting(mut self, key: &str, value: impl ToString) -> Self {
        self.settings.insert(key.into(), value.to_string());
        self
    }

    /// Check the combination of values (f_min < f_max).
    pub fn validate(&self) -> Result<(), Error> {
        for key in PHYSICS_KEYS {
            key.check(key.values(self))
                .map_err(|e| Error::input("parameters", key.name, e))?;
        }
        if self.fmin >= self.fmax {
            return Err(Error::input(
                "parameters",
                "fmin",
                format!(
                    "fmin < fmax, got fmin = {} and fmax = {}",
                    crate::short(self.fmin),
                    crate::short(self.fmax)
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static K: Key<usize> = Key {
        name: "k",
        doc: "a count ≥ 3",
        parse: |v| match v.trim().parse::<usize>() {
            Ok(n) if n >= 3 => Ok(n),
            _ => Err("a whole number ≥ 3".into()),
        },
        default: || 8,
    };

    #[test]
    fn set_parses_checks_and_rejects() {
        let known: Vec<&dyn ParamKey> = vec![&MU, &W, &K];
        let mut p = MetricParams::default();
        p.set("mu", "0.5", &known).unwrap();
        p.set("w", "0,0,-3,0,0,0", &known).unwrap();
        assert_eq!(K.get(&p).unwrap(), 8);
        p.set("k", "12", &known).unwrap();
        assert_eq!((p.mu, p.w[2], K.get(&p).unwrap()), (0.5, -3.0, 12));
        assert!(p.set("mu", "abc", &known).is_err());
        assert!(p.set("mu", "-1", &known).is_err());
        assert!(p.set("mu", "NaN", &known).is_err());
        assert!(p.set("w", "1,2", &known).is_err());
        assert!(p.set("k", "2", &known).is_err());
        let e = p.set("fmax", "1", &known).unwrap_err().to_string();
        assert!(e.contains("fmax") && e.contains("k, mu, w"), "{e}");
    }
}
