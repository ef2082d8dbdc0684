//! `Hand` (a hand file, a linearised grasp or a contact set, loaded as the
//! command line loads it) and `Grasp` (one linearised grasp, its matrices
//! as numpy arrays).

use crate::convert::{self, matrix, vectors};
use crate::guard::{bad, guarded};
use crate::registry;
use handopt_core::{Actuation, Design, Error, GraspSystem, HandModel};
use handopt_model::TomlHand;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A hand: a hand file (TOML; its URDF or MJCF kinematics included), a raw
/// URDF (.urdf) or MJCF (.xml) model as `handopt hand from-urdf` /
/// `from-mjcf` starts it, a linearised grasp or a contact set (JSON).
#[pyclass(module = "handopt", frozen)]
pub struct Hand {
    pub(crate) path: PathBuf,
    pub(crate) model: Arc<dyn HandModel>,
    /// The hand file, where it is one: what simulate, preload and the
    /// MJCF export need.
    pub(crate) file: Option<Arc<TomlHand>>,
}

/// A raw URDF or MJCF model as the hand file its starter would be.
fn starter(p: &Path, ext: &str) -> Result<TomlHand, Error> {
    let abs = std::fs::canonicalize(p).map_err(Error::io_at(p))?;
    let at = abs.display().to_string();
    let text = if ext == "urdf" {
        handopt_model::urdf::starter(&handopt_model::urdf::load(p)?, &at)
    } else {
        handopt_model::mjcf::starter(&handopt_model::mjcf::load(p)?, &at)
    };
    let file = p.display().to_string();
    TomlHand::from_spec(handopt_model::spec::HandSpec::read(&file, &text)?, &file)
}

impl Hand {
    fn open(p: &Path) -> Result<Hand, Error> {
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let file = match ext.as_str() {
            "toml" => Some(TomlHand::load(p)?),
            "urdf" | "xml" => Some(starter(p, &ext)?),
            _ => None,
        };
        let (model, file): (Arc<dyn HandModel>, _) = match file {
            Some(t) => {
                let t = Arc::new(t);
                (t.clone(), Some(t))
            }
            None => {
                let reg = registry().read().unwrap_or_else(|e| e.into_inner());
                (Arc::from(reg.load_hand(p)?), None)
            }
        };
        Ok(Hand {
            path: p.to_path_buf(),
            model,
            file,
        })
    }

    /// The hand file, or an error naming what needs one.
    pub(crate) fn file(&self, what: &str) -> PyResult<Arc<TomlHand>> {
        self.file.clone().ok_or_else(|| {
            bad(
                what,
                "hand",
                format!(
                    "a hand file (TOML, URDF or MJCF); {} is a linearised grasp or contact set",
                    self.path.display()
                ),
            )
        })
    }
}

#[pymethods]
impl Hand {
    /// Load a hand file (TOML, URDF, MJCF), a linearised grasp or a contact
    /// set (JSON), checked as `handopt hand validate` checks it: a bad file
    /// raises HandoptError naming every problem (file, key, expectation).
    #[staticmethod]
    fn load(path: &Bound<'_, PyAny>) -> PyResult<Hand> {
        let p = convert::path("Hand.load", "path", path)?;
        guarded("Hand.load", || Hand::open(&p))
    }

    /// The hand's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// The file it was loaded from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Its grasps' names, in file order.
    #[getter]
    fn grasps(&self) -> Vec<String> {
        self.model.grasps()
    }

    /// Its joints' names, in the order of every posture (a hand file's;
    /// for a linearised grasp, the order of its J's columns).
    #[getter]
    fn joints(&self) -> PyResult<Vec<String>> {
        match &self.file {
            Some(t) => Ok(t.body.names()),
            None => guarded("Hand.joints", || {
                let g = self.model.grasps();
                Ok(match g.first() {
                    Some(g) => self
                        .model
                        .grasp_system(g, &Design::new())?
                        .joint_names
                        .clone(),
                    None => Vec::new(),
                })
            }),
        }
    }

    /// The design space's variables: each parameter and its value in the file.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.model.parameters() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The problems of its grasps, one string each (file, key, what):
    /// a grasp that does not build, or whose compliant analysis is singular.
    /// An empty list when there is none (a bad file does not load at all).
    fn validate(&self) -> Vec<String> {
        let mut out = Vec::new();
        for g in self.model.grasps() {
            match self.model.grasp_system(&g, &Design::new()) {
                Err(e) => out.extend(e.to_string().lines().map(String::from)),
                Ok(gs) => {
                    if let Err(s) = gs.analyse() {
                        out.push(format!(
                            "{}: grasps.{g}: {}",
                            self.path.display(),
                            s.reason()
                        ));
                    }
                }
            }
        }
        out
    }

    /// One grasp with a design applied (a dict of parameter → value, or a
    /// design file's path; None: the file's own values).
    #[pyo3(signature = (name, design=None))]
    fn grasp(&self, name: &str, design: Option<&Bound<'_, PyAny>>) -> PyResult<Grasp> {
        let (d, from) = convert::design("Hand.grasp", design)?;
        guarded("Hand.grasp", || {
            let gs = self
                .model
                .grasp_system(name, &d)
                .map_err(|e| blame(&d, from.as_deref(), e))?;
            Ok(Grasp { gs: Arc::new(gs) })
        })
    }

    /// The MuJoCo model (MJCF) of the hand with a design, and with a grasp's
    /// object and start posture when `grasp` is given (`handopt hand export --mjcf`).
    #[pyo3(signature = (design=None, grasp=None))]
    fn export_mjcf(
        &self,
        design: Option<&Bound<'_, PyAny>>,
        grasp: Option<&str>,
    ) -> PyResult<String> {
        let (d, from) = convert::design("Hand.export_mjcf", design)?;
        let t = self.file("Hand.export_mjcf")?;
        guarded("Hand.export_mjcf", || {
            handopt_sim::mjcf::export(&t, &d, grasp, &Default::default())
                .map_err(|e| blame(&d, from.as_deref(), e))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "<handopt.Hand {:?} from {}: {} grasps>",
            self.model.name(),
            self.path.display(),
            self.model.grasps().len()
        )
    }
}

/// An error about a design file's value names that file.
pub(crate) fn blame(d: &Design, from: Option<&Path>, e: Error) -> Error {
    match from {
        Some(f) => d.blame(f, e),
        None => e,
    }
}

/// One linearised grasp: the matrices every metric reads, as numpy arrays
/// (float64, copies), in the grasp's length unit.
#[pyclass(module = "handopt", frozen)]
pub struct Grasp {
    pub(crate) gs: Arc<GraspSystem>,
}

#[pymethods]
impl Grasp {
    /// A grasp from its matrices: the keywords are the keys of the
    /// `handopt-linear-grasp/1` JSON (G, J, Kc, Kq, S, Kz, active, normals,
    /// contact_points, object_center, mu, fmin, fmax, epsilon, w, ks,
    /// torque_scale, length_unit, name), arrays or nested lists; checked as
    /// the file is, every problem named.
    #[staticmethod]
    #[pyo3(signature = (**fields))]
    fn from_arrays(fields: Option<&Bound<'_, PyDict>>) -> PyResult<Grasp> {
        let call = "Grasp.from_arrays";
        let mut v = convert::options(call, fields)?;
        if let Some(m) = v.as_object_mut() {
            m.entry("schema")
                .or_insert_with(|| handopt_model::spec::LINEAR_SCHEMA.into());
        }
        guarded(call, || {
            let spec: handopt_model::spec::LinearGraspSpec = serde_json::from_value(v)
                .map_err(|e| Error::input(format!("handopt.{call}"), "", e.to_string()))?;
            let name = spec.name.clone().unwrap_or_else(|| "grasp".into());
            let g = handopt_model::linear::LinearGrasp::from_spec(
                &format!("handopt.{call}"),
                &name,
                &spec,
            )?;
            Ok(Grasp {
                gs: Arc::new(g.grasp().clone()),
            })
        })
    }

    /// The grasp's name.
    #[getter]
    fn name(&self) -> String {
        self.gs.name.clone()
    }

    /// The 6 × 3nc grasp matrix G.
    #[getter(G)]
    fn g<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.gs.g)
    }

    /// The 3nc × nq hand Jacobian J.
    #[getter(J)]
    fn j<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.gs.j)
    }

    /// The 3nc × 3nc contact stiffness K_c.
    #[getter(Kc)]
    fn kc<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.gs.kc)
    }

    /// The nq × nq structural joint compliance C_q = K_q⁻¹ (zero: rigid).
    #[getter(Cq)]
    fn cq<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.gs.cq)
    }

    /// The grasp's stiffness K = C⁻¹ (3nc × 3nc), the actuation's compliance
    /// included (the compliant analysis; HandoptError where it is singular).
    #[getter(K)]
    fn k<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.analysed()?.k)
    }

    /// G_K^R = K Gᵀ (G K Gᵀ)⁻¹ (3nc × 6).
    #[getter(GKR)]
    fn gkr<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.analysed()?.gkr)
    }

    /// An orthonormal basis E of the controllable internal forces (3nc × h).
    #[getter(E)]
    fn e<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.analysed()?.e)
    }

    /// The actuation's matrices: {"S", "Kz"} (synergy form) or {"R", "Kt",
    /// "Ks"} (tendon form), as numpy arrays.
    #[getter]
    fn actuation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        match &self.gs.actuation {
            Actuation::Synergy { s, kz, active } => {
                d.set_item("S", matrix(py, s)?)?;
                d.set_item("Kz", matrix(py, kz)?)?;
                d.set_item("active", active.clone())?;
            }
            Actuation::Tendon { r, kt, ks } => {
                d.set_item("R", matrix(py, r)?)?;
                d.set_item("Kt", kt.clone())?;
                d.set_item("Ks", ks.clone())?;
            }
        }
        Ok(d)
    }

    /// The contact points (nc × 3).
    #[getter]
    fn contact_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        vectors(
            py,
            &self.gs.contacts.iter().map(|c| c.point).collect::<Vec<_>>(),
        )
    }

    /// The inward unit normals (into the object; nc × 3).
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        vectors(
            py,
            &self
                .gs
                .contacts
                .iter()
                .map(|c| c.normal)
                .collect::<Vec<_>>(),
        )
    }

    /// The contact frames: per contact the rows t1, t2, n (nc × 3 × 3), the
    /// tangents as the metrics choose them.
    #[getter]
    fn contact_frames<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut rows = Vec::new();
        for c in &self.gs.contacts {
            let (t1, t2) = c.tangents();
            rows.extend([t1, t2, c.normal]);
        }
        vectors(py, &rows)?.call_method1("reshape", ((self.gs.contacts.len(), 3, 3),))
    }

    /// The object's reference point.
    #[getter]
    fn object_center<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        vectors(py, &[self.gs.object_center])?.call_method1("reshape", (3,))
    }

    /// The joints' names (J's columns).
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.gs.joint_names.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "<handopt.Grasp {:?}: {} contacts, {} joints>",
            self.gs.name,
            self.gs.n_contacts(),
            self.gs.n_joints()
        )
    }
}

impl Grasp {
    fn analysed(&self) -> PyResult<handopt_core::Compliance> {
        self.gs
            .analyse()
            .map_err(|s| bad("Grasp", &self.gs.name, s.reason()))
    }
}
