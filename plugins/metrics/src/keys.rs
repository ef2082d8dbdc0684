//! The parameter keys of the built-in metrics, each declared once with its
//! parser: `mode`, `ks`, `pgr_search`, `num_edges`, `edge_norm`, `gws`. The
//! shared physics keys (`mu`, `fmin`, `fmax`, `epsilon`, `w`) and the contact
//! model's (`contact_model`, `torsional_friction`) are core's. PCR and PGR
//! read the contact model only to refuse a soft finger by name.

use handopt_core::params::{
    CONTACT_MODEL, EPSILON, FMAX, FMIN, Key, MU, PHYSICS, ParamKey, TORSIONAL_FRICTION, W,
    parse_positive,
};

/// Which PGR definition to use (docs/design.md §4.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// State 2 keeps the normal force component; particular solution −G_K^R w.
    Consistent,
    /// Reproduces the published SynGrasp/Pozzi code (state 2 keeps world z).
    Syngrasp,
}

impl Mode {
    /// The name used in files and details.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Consistent => "consistent",
            Mode::Syngrasp => "syngrasp",
        }
    }
}

/// `mode = consistent | syngrasp`.
pub static MODE: Key<Mode> = Key {
    name: "mode",
    doc: "PCR/PGR definition: consistent | syngrasp (default consistent)",
    parse: |v| match v.trim() {
        "consistent" => Ok(Mode::Consistent),
        "syngrasp" => Ok(Mode::Syngrasp),
        _ => Err("consistent or syngrasp".into()),
    },
    default: || Mode::Consistent,
};

/// `ks`: the isotropic contact stiffness of `syngrasp` mode (default Kc₁₁).
pub static KS: Key<Option<f64>> = Key {
    name: "ks",
    doc: "contact stiffness of syngrasp mode, > 0 (default: the grasp's first Kc entry)",
    parse: |v| {
        parse_positive(v)
            .map(Some)
            .map_err(|_| "a stiffness > 0".into())
    },
    default: || None,
};

/// Which combinations a PGR search visits.
#[derive(Clone, Debug, PartialEq)]
pub enum Search {
    /// every combination
    Exact,
    /// H1(k_g): contacts whose PCR friction σ_f > −k_g fixed to state 2, others free
    H1(f64),
    /// H2(k): exactly k contacts in state 1, the others detached
    H2(usize),
    /// H3(k): exactly k contacts in state 1, the others in {2, 3}
    H3(usize),
    /// H4(k): exactly k in state 1, k or k + 1 in state 2, the others detached
    H4(usize),
}

const SEARCH_GRAMMAR: &str =
    "exact, h1, h1:K_G (a number ≥ 0), h2:K, h3:K, h4 or h4:K (K a whole number)";

impl Search {
    /// The canonical text of this search (`h1:0.1`, `h4:2`, ...).
    pub fn name(&self) -> String {
        match self {
            Search::Exact => "exact".into(),
            Search::H1(k) => format!("h1:{k}"),
            Search::H2(k) => format!("h2:{k}"),
            Search::H3(k) => format!("h3:{k}"),
            Search::H4(k) => format!("h4:{k}"),
        }
    }

    /// Parse `exact`, `h1` (= `h1:0`), `h1:K_G`, `h2:K`, `h3:K`, `h4` (= `h4:2`), `h4:K`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let s = s.trim();
        let bad = || SEARCH_GRAMMAR.to_string();
        let k = |t: &str| t.trim().parse::<usize>().map_err(|_| bad());
        Ok(match s {
            "exact" => Search::Exact,
            "h1" => Search::H1(0.0),
            "h4" => Search::H4(2),
            _ => match s.split_once(':') {
                Some(("h1", v)) => match v.trim().parse::<f64>() {
                    Ok(x) if x.is_finite() && x >= 0.0 => Search::H1(x),
                    _ => return Err(bad()),
                },
                Some(("h2", v)) => Search::H2(k(v)?),
                Some(("h3", v)) => Search::H3(k(v)?),
                Some(("h4", v)) => Search::H4(k(v)?),
                _ => return Err(bad()),
            },
        })
    }
}

/// `pgr_search`.
pub static PGR_SEARCH: Key<Search> = Key {
    name: "pgr_search",
    doc: "PGR search: exact | h1[:K_G] | h2:K | h3:K | h4[:K] (default exact)",
    parse: Search::parse,
    default: || Search::Exact,
};

/// Default of `max_combinations`: 3^12 = 531 441, the exact search of 12
/// contacts, about 10 s for `pgr` and 90 s for `pgr_margin` on 2 cores.
pub const DEFAULT_MAX_COMBINATIONS: u64 = 531_441;

/// `max_combinations`: the most contact-state combinations a PGR search may
/// visit before it is refused with an estimate of its time.
pub static MAX_COMBINATIONS: Key<u64> = Key {
    name: "max_combinations",
    doc: "most contact-state combinations a PGR search visits, ≥ 1 (default 531441 = 3^12); larger searches are refused with a time estimate",
    parse: |v| match v.trim().parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err("a whole number ≥ 1".into()),
    },
    default: || DEFAULT_MAX_COMBINATIONS,
};

use handopt_core::params::MAX_CONE_EDGES as MAX_EDGES;

/// `num_edges`: friction-cone edges of the wrench-space metrics.
pub static NUM_EDGES: Key<usize> = Key {
    name: "num_edges",
    doc: "friction-cone edges, 3..=64 (default 8)",
    parse: |v| match v.trim().parse::<usize>() {
        Ok(n) if (3..=MAX_EDGES).contains(&n) => Ok(n),
        _ => Err(format!("a whole number from 3 to {MAX_EDGES}")),
    },
    default: || 8,
};

/// `edge_norm = normal | unit`: edges of unit normal component, or unit length.
pub static EDGE_UNIT: Key<bool> = Key {
    name: "edge_norm",
    doc: "friction-cone edge length: normal (unit normal component, default) | unit",
    parse: |v| match v.trim() {
        "normal" => Ok(false),
        "unit" => Ok(true),
        _ => Err("normal or unit".into()),
    },
    default: || false,
};

/// The grasp wrench space's norm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GwsNorm {
    /// Ferrari–Canny L1: hull of the primitive wrenches.
    L1,
    /// L∞: Minkowski sum of the contacts' wrench sets.
    Linf,
}

impl GwsNorm {
    /// `l1` or `linf`.
    pub fn name(self) -> &'static str {
        match self {
            GwsNorm::L1 => "l1",
            GwsNorm::Linf => "linf",
        }
    }
}

/// `gws = l1 | linf`.
pub static GWS: Key<GwsNorm> = Key {
    name: "gws",
    doc: "grasp wrench space: l1 | linf (default l1)",
    parse: |v| match v.trim() {
        "l1" => Ok(GwsNorm::L1),
        "linf" => Ok(GwsNorm::Linf),
        _ => Err("l1 or linf".into()),
    },
    default: || GwsNorm::L1,
};

/// Keys of PCR.
pub static PCR_KEYS: [&dyn ParamKey; 8] = [
    &MU,
    &FMIN,
    &FMAX,
    &EPSILON,
    &W,
    &MODE,
    &CONTACT_MODEL,
    &TORSIONAL_FRICTION,
];
/// Keys of PGR.
pub static PGR_KEYS: [&dyn ParamKey; 11] = [
    &MU,
    &FMIN,
    &FMAX,
    &EPSILON,
    &W,
    &MODE,
    &KS,
    &PGR_SEARCH,
    &MAX_COMBINATIONS,
    &CONTACT_MODEL,
    &TORSIONAL_FRICTION,
];
/// Keys of the PCR margin.
pub static PCR_MARGIN_KEYS: [&dyn ParamKey; 7] = [
    &MU,
    &FMIN,
    &FMAX,
    &W,
    &MODE,
    &CONTACT_MODEL,
    &TORSIONAL_FRICTION,
];
/// Keys of the PGR margin.
pub static PGR_MARGIN_KEYS: [&dyn ParamKey; 10] = [
    &MU,
    &FMIN,
    &FMAX,
    &W,
    &MODE,
    &KS,
    &PGR_SEARCH,
    &MAX_COMBINATIONS,
    &CONTACT_MODEL,
    &TORSIONAL_FRICTION,
];
/// Keys of force closure.
pub static CONE_KEYS: [&dyn ParamKey; 5] = [
    &MU,
    &NUM_EDGES,
    &EDGE_UNIT,
    &CONTACT_MODEL,
    &TORSIONAL_FRICTION,
];
/// Keys of Q_eps and the wrench-space volume.
pub static GWS_KEYS: [&dyn ParamKey; 6] = [
    &MU,
    &NUM_EDGES,
    &EDGE_UNIT,
    &GWS,
    &CONTACT_MODEL,
    &TORSIONAL_FRICTION,
];

/// Every key of the built-in metrics, each once, physics first.
pub fn all() -> Vec<&'static dyn ParamKey> {
    let mut v: Vec<&'static dyn ParamKey> = PHYSICS.to_vec();
    v.extend([
        &MODE as &dyn ParamKey,
        &KS,
        &PGR_SEARCH,
        &MAX_COMBINATIONS,
        &NUM_EDGES,
        &EDGE_UNIT,
        &GWS,
        &CONTACT_MODEL,
        &TORSIONAL_FRICTION,
    ]);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_search_grammar_parses() {
        assert_eq!(Search::parse("exact"), Ok(Search::Exact));
        assert_eq!(Search::parse("h1"), Ok(Search::H1(0.0)));
        assert_eq!(Search::parse("h1:0.1"), Ok(Search::H1(0.1)));
        assert_eq!(Search::parse("h2:3"), Ok(Search::H2(3)));
        assert_eq!(Search::parse("h3:2"), Ok(Search::H3(2)));
        assert_eq!(Search::parse("h4"), Ok(Search::H4(2)));
        assert_eq!(Search::parse("h4:3"), Ok(Search::H4(3)));
        for bad in ["h2", "h5:1", "h1:-1", "h1:nan", "h3:x", ""] {
            assert!(Search::parse(bad).is_err(), "{bad}");
        }
    }
}
