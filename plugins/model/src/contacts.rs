//! Contact-set files (`handopt-contacts/1`, docs/design.md §7.3) for the wrench-space
//! metrics: points, inward normals and friction, no hand. They load as a
//! [`SingleGrasp`] with no joints, so every metric sees the same `GraspSystem`; the
//! compliant measures report it as having no controllable internal force.

use crate::linear::{MAX_REACH, SingleGrasp};
use crate::spec::{CONTACTS_SCHEMA, ContactsSpec};
use handopt_core::input::InputFile;
use handopt_core::params::MAX_CONE_EDGES;
use handopt_core::{
    Actuation, Contact, Error, GraspParts, GraspSystem, LengthUnit, MetricParams, Problem,
};
use nalgebra::{DMatrix, Vector3};
use std::path::Path;

/// Loader of contact-set files; they load as a [`SingleGrasp`].
#[derive(Clone, Copy, Debug)]
pub struct ContactSet;

impl ContactSet {
    /// Load and check a contact-set file.
    pub fn load(path: &Path) -> Result<SingleGrasp, Error> {
        Self::from_input(&InputFile::read(path)?)
    }

    /// Check a contact-set file already read.
    pub fn from_input(f: &InputFile) -> Result<SingleGrasp, Error> {
        let file = f.name();
        let spec: ContactsSpec = serde_json::from_str(&f.text).map_err(|e| {
            Error::input(
                &file,
                format!("line {}, column {}", e.line(), e.column()),
                e.to_string(),
            )
        })?;
        let name = f
            .path
            .file_stem()
            .map_or("contacts".into(), |s| s.to_string_lossy().into_owned());
        Self::from_spec(&file, &name, &spec)
    }

    /// Build from a parsed spec.
    pub fn from_spec(file: &str, name: &str, s: &ContactsSpec) -> Result<SingleGrasp, Error> {
        let mut p = Vec::new();
        let bad = |p: &mut Vec<Problem>, key: String, msg: String| {
            p.push(Problem {
                file: file.into(),
                key,
                message: msg,
            })
        };
        if s.schema != CONTACTS_SCHEMA {
            bad(
                &mut p,
                "schema".into(),
                format!("\"{CONTACTS_SCHEMA}\", got {:?}", s.schema),
            );
        }
        if !(s.char_length.is_finite() && s.char_length > 0.0) {
            bad(
                &mut p,
                "char_length".into(),
                format!("a length > 0, got {}", handopt_core::short(s.char_length)),
            );
        }
        let edge_unit = match s.edge_norm.as_deref() {
            None | Some("normal") => false,
            Some("unit") => true,
            Some(e) => {
                bad(
                    &mut p,
                    "edge_norm".into(),
                    format!("\"normal\" or \"unit\", got {e:?}"),
                );
                false
            }
        };
        let mu = s.contacts.first().map_or(0.0, |c| c.mu);
        let mut contacts = Vec::new();
        for (i, c) in s.contacts.iter().enumerate() {
            let n = Vector3::new(c.n[0], c.n[1], c.n[2]);
            if !(n.norm().is_finite() && (n.norm() - 1.0).abs() < 1e-6) {
                bad(
                    &mut p,
                    format!("contacts[{i}].n"),
                    format!("a unit inward normal, got norm {}", n.norm()),
                );
            }
            let o = Vector3::new(s.torque_ref[0], s.torque_ref[1], s.torque_ref[2]);
            let r = (Vector3::new(c.p[0], c.p[1], c.p[2]) - o).norm();
            if !c.p.iter().all(|x| x.is_finite()) {
                bad(
                    &mut p,
                    format!("contacts[{i}].p"),
                    "finite coordinates".into(),
                );
            } else if r.is_nan() || r > MAX_REACH * s.char_length {
                // A contact this far from the torque reference, measured in
                // torque scales, is a typo or a unit mix-up; its torques
                // would swamp (or overflow) every other wrench.
                bad(
                    &mut p,
                    format!("contacts[{i}].p"),
                    format!(
                        "a point within {MAX_REACH} × char_length ({}) of torque_ref, got {r:.3e} away",
                        MAX_REACH * s.char_length
                    ),
                );
            }
            if let Err(e) = handopt_core::params::MU_RANGE.check(c.mu) {
                bad(&mut p, format!("contacts[{i}].mu"), e);
            } else if c.mu != mu {
                bad(
                    &mut p,
                    format!("contacts[{i}].mu"),
                    format!(
                        "the same μ as contact 0 ({mu}); per-contact friction is not supported yet"
                    ),
                );
            }
            contacts.push(Contact {
                label: format!("c{}", i + 1),
                point: Vector3::new(c.p[0], c.p[1], c.p[2]),
                normal: n.normalize(),
            });
        }
        if let Some(m) = s.num_edges {
            if !(3..=MAX_CONE_EDGES).contains(&m) {
                bad(
                    &mut p,
                    "num_edges".into(),
                    format!("from 3 to {MAX_CONE_EDGES} edges, got {m}"),
                );
            }
        }
        if !p.is_empty() {
            return Err(Error::Input(p));
        }
        let o = Vector3::new(s.torque_ref[0], s.torque_ref[1], s.torque_ref[2]);
        let nl = 3 * contacts.len();
        let mut params = MetricParams {
            mu,
            ..MetricParams::default()
        };
        if let Some(m) = s.num_edges {
            params = params.with_setting("num_edges", m);
        }
        params = params.with_setting("edge_norm", if edge_unit { "unit" } else { "normal" });
        let grasp = GraspSystem::new(GraspParts {
            name: name.into(),
            g: GraspSystem::grasp_matrix(&contacts, &o),
            kc: DMatrix::identity(nl, nl),
            j: DMatrix::zeros(nl, 0),
            cq: DMatrix::zeros(0, 0),
            contacts,
            object_center: o,
            torque_scale: s.char_length,
            joint_names: Vec::new(),
            actuation: Actuation::Synergy {
                s: DMatrix::zeros(0, 0),
                kz: DMatrix::zeros(0, 0),
                active: Vec::new(),
            },
            params,
            length_unit: LengthUnit::M,
            joints: None,
        })
        // Every contact came from the file: its problem, exit 2.
        .map_err(|e| Error::input(file, "", format!("a consistent contact set: {e}")))?;
        Ok(SingleGrasp::new(grasp, "a contact set"))
    }
}
