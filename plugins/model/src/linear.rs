//! Linearised-grasp files (`handopt-linear-grasp/1`, docs/design.md §7.3): a grasp
//! exported from SynGrasp or another tool, as matrices. One file, one grasp.

use crate::spec::{LINEAR_SCHEMA, LinearGraspSpec};
use handopt_core::input::InputFile;
use handopt_core::linalg::{from_rows, spd_inverse};
use handopt_core::{
    Actuation, Contact, Design, Error, GraspParts, GraspSystem, HandModel, LengthUnit,
    MetricParams, Problem,
};
use nalgebra::{DMatrix, Vector3};
use std::path::Path;

/// How far (in torque scales ρ) a contact may lie from the reference point
/// (linearised grasps and contact sets alike).
pub const MAX_REACH: f64 = 1e3;

/// Loader of linearised-grasp files; they load as a [`SingleGrasp`].
#[derive(Clone, Copy, Debug)]
pub struct LinearGrasp;

/// A file that holds exactly one grasp and no design parameters (a linearised
/// grasp or a contact set), as a hand model.
#[derive(Clone, Debug)]
pub struct SingleGrasp {
    grasp: GraspSystem,
    what: &'static str,
}

impl SingleGrasp {
    /// Wrap a grasp; `what` names the kind of file in messages.
    pub fn new(grasp: GraspSystem, what: &'static str) -> Self {
        SingleGrasp { grasp, what }
    }

    /// The grasp.
    pub fn grasp(&self) -> &GraspSystem {
        &self.grasp
    }
}

impl HandModel for SingleGrasp {
    fn name(&self) -> &str {
        &self.grasp.name
    }
    fn grasps(&self) -> Vec<String> {
        vec![self.grasp.name.clone()]
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
    fn grasp_system(&self, grasp: &str, design: &Design) -> Result<GraspSystem, Error> {
        if let Some(k) = design.0.keys().next() {
            return Err(Error::Unknown {
                kind: "design parameter",
                id: k.clone(),
                known: format!("({} has none)", self.what),
            });
        }
        if grasp != self.grasp.name {
            return Err(Error::Unknown {
                kind: "grasp",
                id: grasp.into(),
                known: self.grasp.name.clone(),
            });
        }
        Ok(self.grasp.clone())
    }
}

fn shape(
    file: &str,
    key: &str,
    rows: &[Vec<f64>],
    r: usize,
    c: usize,
    p: &mut Vec<Problem>,
) -> Option<DMatrix<f64>> {
    let ragged = rows.iter().position(|row| row.len() != c);
    if rows.len() != r || ragged.is_some() {
        let message = match ragged {
            Some(i) if rows.len() == r => format!(
                "a {r} × {c} matrix (rows), but row {i} has {} entries",
                rows[i].len()
            ),
            _ => format!("a {r} × {c} matrix (rows), got {} rows", rows.len()),
        };
        p.push(Problem {
            file: file.into(),
            key: key.into(),
            message,
        });
        return None;
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        p.push(Problem {
            file: file.into(),
            key: key.into(),
            message: "finite numbers".into(),
        });
        return None;
    }
    Some(from_rows(rows, c))
}

impl LinearGrasp {
    /// Load and check a linearised-grasp file.
    pub fn load(path: &Path) -> Result<SingleGrasp, Error> {
        Self::from_input(&InputFile::read(path)?)
    }

    /// Check a linearised-grasp file already read.
    pub fn from_input(f: &InputFile) -> Result<SingleGrasp, Error> {
        let file = f.name();
        let spec: LinearGraspSpec = serde_json::from_str(&f.text).map_err(|e| {
            Error::input(
                &file,
                format!("line {}, column {}", e.line(), e.column()),
                e.to_string(),
            )
        })?;
        let name = spec.name.clone().unwrap_or_else(|| {
            f.path
                .file_stem()
                .map_or("grasp".into(), |s| s.to_string_lossy().into_owned())
        });
        Self::from_spec(&file, &name, &spec)
    }

    /// Build from a parsed spec: every problem of the file is collected
    /// (ranges, shapes, contacts, definiteness) before any is returned, so a
    /// bad file is reported whole.
    pub fn from_spec(file: &str, name: &str, s: &LinearGraspSpec) -> Result<SingleGrasp, Error> {
        let mut p = Vec::new();
        if s.schema != LINEAR_SCHEMA {
            p.push(Problem {
                file: file.into(),
                key: "schema".into(),
                message: format!("\"{LINEAR_SCHEMA}\", got {:?}", s.schema),
            });
        }
        check_ranges(file, s, &mut p);
        let nc = s.normals.len();
        let nl = 3 * nc;
        if s.contact_points.len() != nc {
            p.push(Problem {
                file: file.into(),
                key: "contact_points".into(),
                message: format!(
                    "{nc} points (one per normal), got {}",
                    s.contact_points.len()
                ),
            });
        }
        let nq = s.J.first().map_or(0, |r| r.len());
        let nz = s.S.first().map_or(0, |r| r.len());
        let g = shape(file, "G", &s.G, 6, nl, &mut p);
        let j = shape(file, "J", &s.J, nl, nq, &mut p);
        let kc = shape(file, "Kc", &s.Kc, nl, nl, &mut p);
        let kq = shape(file, "Kq", &s.Kq, nq, nq, &mut p);
        let sm = shape(file, "S", &s.S, nq, nz, &mut p);
        let kz = shape(file, "Kz", &s.Kz, nz, nz, &mut p);
        let unit = length_unit(file, s, &mut p);
        let active = s.active.clone().unwrap_or_else(|| (0..nz).collect());
        for (i, &a) in active.iter().enumerate() {
            if a >= nz {
                p.push(Problem {
                    file: file.into(),
                    key: format!("active[{i}]"),
                    message: format!("a column of S (< {nz}), got {a}"),
                });
            }
        }
        let contacts = read_contacts(file, s, &mut p);
        let mut params = MetricParams::with_values(s.mu, s.fmin, s.fmax, s.epsilon, s.w);
        if let Some(ks) = s.ks {
            params = params.with_setting("ks", ks);
        }
        let cq = kq.as_ref().and_then(|k| spd(file, "Kq", k, &mut p));
        for (key, m) in [("Kc", &kc), ("Kz", &kz)] {
            if let Some(m) = m {
                spd(file, key, m, &mut p);
            }
        }
        if !p.is_empty() {
            return Err(Error::Input(p));
        }
        let (g, j, kc, cq, sm, kz) = (
            g.unwrap(),
            j.unwrap(),
            kc.unwrap(),
            cq.unwrap(),
            sm.unwrap(),
            kz.unwrap(),
        );
        let o = Vector3::new(s.object_center[0], s.object_center[1], s.object_center[2]);
        let torque_scale = s.torque_scale.unwrap_or_else(|| {
            contacts
                .iter()
                .map(|c| (c.point - o).norm())
                .fold(0.0, f64::max)
        });
        let grasp = GraspSystem::new(GraspParts {
            name: name.into(),
            contacts,
            object_center: o,
            torque_scale,
            g,
            j,
            kc,
            cq,
            joint_names: (1..=nq).map(|i| format!("q{i}")).collect(),
            actuation: Actuation::Synergy { s: sm, kz, active },
            params,
            length_unit: unit,
            joints: None,
        })
        // Every matrix came from the file: its problem, exit 2.
        .map_err(|e| Error::input(file, "", format!("a consistent linearised grasp: {e}")))?;
        Ok(SingleGrasp::new(grasp, "a linearised grasp"))
    }
}

fn problem(file: &str, key: impl Into<String>, message: impl Into<String>) -> Problem {
    Problem {
        file: file.into(),
        key: key.into(),
        message: message.into(),
    }
}

/// The physics keys in the ranges of hand files and `--set`, f_min < f_max.
fn check_ranges(file: &str, s: &LinearGraspSpec, p: &mut Vec<Problem>) {
    let bad = |key: &str, message: String| problem(file, key, message);
    // The same ranges as hand files and `--set`.
    {
        use handopt_core::params::{
            EPSILON_RANGE, FMAX_RANGE, FMIN_RANGE, MU_RANGE, Range, STIFFNESS_RANGE,
        };
        const SCALE: Range = Range {
            what: "a length in m",
            lo: 0.0,
            lo_open: true,
            hi: 1e3,
        };
        for (k, v, range) in [
            ("mu", s.mu, MU_RANGE),
            ("fmin", s.fmin, FMIN_RANGE),
            ("fmax", s.fmax, FMAX_RANGE),
            ("epsilon", s.epsilon, EPSILON_RANGE),
            ("ks", s.ks, STIFFNESS_RANGE),
            ("torque_scale", s.torque_scale, SCALE),
        ] {
            if let Some(Err(e)) = v.map(|v| range.check(v)) {
                p.push(bad(k, e));
            }
        }
        for (i, &x) in s.w.iter().flatten().enumerate() {
            if let Err(e) = handopt_core::params::W_RANGE.check(x) {
                p.push(bad(&format!("w[{i}]"), e));
            }
        }
    }
    let (fmin, fmax) = (s.fmin.unwrap_or(1.0), s.fmax.unwrap_or(30.0));
    if fmin >= fmax {
        p.push(bad(
            "fmin",
            format!(
                "fmin < fmax, got fmin = {} and fmax = {}",
                handopt_core::short(fmin),
                handopt_core::short(fmax)
            ),
        ));
    }
}

/// `length_unit`: "m" (default) or "mm".
fn length_unit(file: &str, s: &LinearGraspSpec, p: &mut Vec<Problem>) -> LengthUnit {
    match s.length_unit.as_deref() {
        None | Some("m") => LengthUnit::M,
        Some("mm") => LengthUnit::Mm,
        Some(u) => {
            p.push(Problem {
                file: file.into(),
                key: "length_unit".into(),
                message: format!("\"m\" or \"mm\", got {u:?}"),
            });
            LengthUnit::M
        }
    }
}

/// The contacts: unit normals, finite points within reach of the object's centre.
fn read_contacts(file: &str, s: &LinearGraspSpec, p: &mut Vec<Problem>) -> Vec<Contact> {
    let mut contacts = Vec::new();
    for (i, (n, pt)) in s.normals.iter().zip(&s.contact_points).enumerate() {
        let n = Vector3::new(n[0], n[1], n[2]);
        let pt = Vector3::new(pt[0], pt[1], pt[2]);
        if !(n.norm().is_finite() && (n.norm() - 1.0).abs() < 1e-6) {
            p.push(Problem {
                file: file.into(),
                key: format!("normals[{i}]"),
                message: format!("a unit vector, got norm {}", n.norm()),
            });
        }
        if !pt.iter().all(|x| x.is_finite()) {
            p.push(Problem {
                file: file.into(),
                key: format!("contact_points[{i}]"),
                message: "finite coordinates".into(),
            });
        } else if let Some(rho) = s.torque_scale.filter(|r| *r > 0.0) {
            let o = Vector3::new(s.object_center[0], s.object_center[1], s.object_center[2]);
            let r = (pt - o).norm();
            if r.is_nan() || r > MAX_REACH * rho {
                p.push(Problem {
                    file: file.into(),
                    key: format!("contact_points[{i}]"),
                    message: format!(
                        "a point within {} × torque_scale of object_center, got {r:.3e} away",
                        MAX_REACH
                    ),
                });
            }
        }
        contacts.push(Contact {
            label: format!("c{}", i + 1),
            point: pt,
            normal: n.normalize(),
        });
    }
    contacts
}

/// The inverse of a symmetric positive-definite matrix, or a problem named `key`.
fn spd(file: &str, key: &str, m: &DMatrix<f64>, p: &mut Vec<Problem>) -> Option<DMatrix<f64>> {
    let inv = spd_inverse(m);
    if inv.is_none() {
        p.push(problem(file, key, "a symmetric positive-definite matrix"));
    }
    inv
}
