//! `gain_metadata`: the tuning tables of `uamkit_control::tuning` as Python dicts.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use uamkit_core::control::catalogue::Value;
use uamkit_core::control::tuning::{gain_table, GainKind};

/// The tuning metadata of a native controller's gains, in the gains struct's field
/// order: one dict per gain with `name`, `unit`, `kind` (`"float"`, `"vector3"`,
/// `"switch"`, `"choice"`), `low`, `high` (the default search range, per axis for a
/// vector), `scale` (`"log"` or `"linear"`), `tuned` (searched by default) and
/// `choices` (the options of a choice, else empty) and `default` (the gains struct's
/// default: a float, a list of three, a bool or the choice's name). An unknown
/// controller raises `ValueError` naming the known ones.
#[pyfunction]
pub fn gain_metadata<'py>(py: Python<'py>, controller: &str) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let table = gain_table(controller).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown controller '{controller}' (known: proposed, baseline, se3, pid)"
        ))
    })?;
    table
        .iter()
        .map(|s| {
            let d = PyDict::new(py);
            d.set_item("name", s.name)?;
            d.set_item("unit", s.unit)?;
            d.set_item("kind", GainKind::name(s.kind))?;
            d.set_item("low", s.low)?;
            d.set_item("high", s.high)?;
            d.set_item("scale", s.scale.name())?;
            d.set_item("tuned", s.tuned)?;
            d.set_item("choices", s.choices.to_vec())?;
            match s.default {
                Value::Float(v) => d.set_item("default", v)?,
                Value::Vector3(v) => d.set_item("default", v.to_vec())?,
                Value::Switch(v) => d.set_item("default", v)?,
                Value::Choice(i) => d.set_item("default", s.choices[i])?,
            }
            Ok(d)
        })
        .collect()
}
