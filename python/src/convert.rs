//! Values across the boundary: JSON values (what the command line's
//! `--json` prints) to Python objects and back, matrices to numpy arrays,
//! designs and option maps in, each checked as the command line checks it.

use crate::guard::{bad, py_err};
use handopt_core::Design;
use nalgebra::{DMatrix, Vector3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::IntoPyObjectExt;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;
use std::path::PathBuf;

/// A JSON value as Python objects (None, bool, int, float, str, list, dict).
pub(crate) fn to_py(py: Python<'_>, v: &Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_py_any(py)?,
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_py_any(py)?,
            (None, Some(u)) => u.into_py_any(py)?,
            _ => n.as_f64().unwrap_or(f64::NAN).into_py_any(py)?,
        },
        Value::String(s) => s.into_py_any(py)?,
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any().unbind()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// A Python value as JSON: numbers, strings, booleans, None, lists, tuples,
/// dicts with string keys, and anything with `tolist()` (numpy arrays).
/// A non-finite number is refused at its key (JSON has none, and no
/// handopt input takes one).
pub(crate) fn to_json(call: &str, key: &str, o: &Bound<'_, PyAny>) -> PyResult<Value> {
    if o.is_none() {
        return Ok(Value::Null);
    }
    if o.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(o.extract()?));
    }
    if o.is_instance_of::<PyInt>() {
        return Ok(Value::from(
            o.extract::<i64>()
                .map_err(|_| bad(call, key, "an integer within ±2^63"))?,
        ));
    }
    if o.is_instance_of::<PyFloat>() {
        let x: f64 = o.extract()?;
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| bad(call, key, format!("a finite number, got {x}")));
    }
    if o.is_instance_of::<PyString>() {
        return Ok(Value::String(o.extract()?));
    }
    if let Ok(d) = o.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| bad(call, key, "a dict with string keys"))?;
            let at = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            m.insert(k, to_json(call, &at, &v)?);
        }
        return Ok(Value::Object(m));
    }
    if o.is_instance_of::<PyList>() || o.is_instance_of::<PyTuple>() {
        let items = o
            .try_iter()?
            .enumerate()
            .map(|(i, x)| to_json(call, &format!("{key}[{i}]"), &x?));
        return Ok(Value::Array(items.collect::<PyResult<_>>()?));
    }
    if o.hasattr("tolist")? {
        return to_json(call, key, &o.call_method0("tolist")?);
    }
    if o.hasattr("__float__")? {
        return to_json(
            call,
            key,
            &PyFloat::new(o.py(), o.extract::<f64>()?).into_any(),
        );
    }
    Err(bad(
        call,
        key,
        format!(
            "a number, string, list, dict or array, got {}",
            o.get_type().name()?
        ),
    ))
}

/// A matrix as a 2-D float64 numpy array (row-major, a copy).
pub(crate) fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Bound<'py, PyAny>> {
    let rows: Vec<f64> = (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect();
    Ok(PyArray1::from_vec(py, rows)
        .reshape([m.nrows(), m.ncols()])?
        .into_any())
}

/// Points or vectors as an n × 3 numpy array.
pub(crate) fn vectors<'py>(py: Python<'py>, v: &[Vector3<f64>]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = v.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([v.len(), 3])?
        .into_any())
}

/// A path argument: a str or an `os.PathLike`.
pub(crate) fn path(call: &str, key: &str, o: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    o.extract::<PathBuf>().map_err(|_| {
        bad(
            call,
            key,
            format!(
                "a path (str or os.PathLike), got {}",
                o.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ),
        )
    })
}

/// A design argument: None (the file's own values), a dict of name →
/// number, or the path of a design file (TOML or JSON), checked as
/// `--design` is. With the file's path, to blame it for its values.
pub(crate) fn design(
    call: &str,
    o: Option<&Bound<'_, PyAny>>,
) -> PyResult<(Design, Option<PathBuf>)> {
    let Some(o) = o.filter(|o| !o.is_none()) else {
        return Ok((Design::new(), None));
    };
    if let Ok(d) = o.cast::<PyDict>() {
        let mut pairs = Vec::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| bad(call, "design", "a dict with string keys"))?;
            let x: f64 = v
                .extract()
                .map_err(|_| bad(call, &format!("design.{k}"), "a number"))?;
            pairs.push((k, x));
        }
        return Ok((Design::from_pairs("design", pairs).map_err(py_err)?, None));
    }
    let p = path(call, "design", o)?;
    Ok((Design::load(&p).map_err(py_err)?, Some(p)))
}

/// Keyword options as a JSON object (each value as [`to_json`] reads it).
pub(crate) fn options(call: &str, kw: Option<&Bound<'_, PyDict>>) -> PyResult<Value> {
    let mut m = serde_json::Map::new();
    for (k, v) in kw.into_iter().flat_map(|d| d.iter()) {
        let k: String = k.extract()?;
        m.insert(k.clone(), to_json(call, &k, &v)?);
    }
    Ok(Value::Object(m))
}
