//! Conversions between Python values and core types (vectors, states, inputs, loads)
//! and the TOML literal of a Python value.
//!
//! The one place where numbers coming from Python are checked: [`floats`] reads a
//! sequence of real numbers (a complex value, a string or a non-number is a `TypeError`
//! naming the argument, never a silent cast), [`vec3_of`] / [`vec3_arg`] add the length
//! and finiteness, [`finite`] checks a scalar, [`quat_of`] a non-zero finite quaternion.

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyComplex, PyFloat, PyInt, PyList, PyString, PyTuple};

use uamkit_core::math::Vec3;
use uamkit_core::plant::{HeldLoads, Input, State};

/// The real numbers of the sequence `obj` (a list, tuple or numpy array) as `f64`; the
/// error names `name`. Complex values (Python or numpy, whose complex scalars subclass
/// `complex`), strings and non-numbers are a `TypeError`.
pub(crate) fn floats(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a sequence of real numbers, got a str"
        )));
    }
    let plain = obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>();
    if !plain && kind_of(obj).as_deref() == Some("c") {
        return Err(PyTypeError::new_err(format!(
            "{name} must be real numbers, got a complex array"
        )));
    }
    let iter = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a sequence of real numbers, got {}",
            type_name(obj)
        ))
    })?;
    let mut out = Vec::new();
    for item in iter {
        out.push(real(&format!("{name}[{}]", out.len()), &item?)?);
    }
    Ok(out)
}

/// One real number `name` (an `int`, `float`, `bool` or numpy real scalar); a complex
/// value, a string or a non-number is a `TypeError` naming `name`.
pub(crate) fn real(name: &str, item: &Bound<'_, PyAny>) -> PyResult<f64> {
    if item.is_instance_of::<PyFloat>() || item.is_instance_of::<PyInt>() {
        // `float`, `int`, `bool` and `numpy.float64` (a `float` subclass): the fast path.
        return item.extract();
    }
    if item.is_instance_of::<PyComplex>() || kind_of(item).as_deref() == Some("c") {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a real number, got the complex {}",
            item.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        )));
    }
    if item.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a real number, got a str"
        )));
    }
    item.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a real number, got {}",
            type_name(item)
        ))
    })
}

/// The numpy dtype kind of `o` (`"c"` for complex), if it has one.
fn kind_of(o: &Bound<'_, PyAny>) -> Option<String> {
    let kind = o.getattr("dtype").ok()?.getattr("kind").ok()?;
    kind.extract::<String>().ok()
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".into(), |n| n.to_string())
}

/// A finite scalar argument `name` (unit in `what`, e.g. "time in s").
pub(crate) fn finite(name: &str, x: f64, what: &str) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must be a finite {what}, got {x}"
        )))
    }
}

/// A 3-vector argument: [`floats`] then [`vec3_of`].
pub(crate) fn vec3_arg(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec3> {
    vec3_of(name, &floats(name, obj)?)
}

/// A quaternion `[w, x, y, z]` argument, finite and of norm > 1e-9, normalised.
pub(crate) fn quat_of(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<uamkit_core::nalgebra::UnitQuaternion<f64>> {
    let q = floats(name, obj)?;
    if q.len() != 4 {
        return Err(PyValueError::new_err(format!(
            "{name} must have 4 entries [w, x, y, z], got {}",
            q.len()
        )));
    }
    if !q.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} must be finite, got {q:?}"
        )));
    }
    let raw = uamkit_core::nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    if raw.norm() <= 1e-9 {
        return Err(PyValueError::new_err(format!(
            "{name} must be a non-zero quaternion (norm > 1e-9), got {q:?}"
        )));
    }
    Ok(uamkit_core::nalgebra::UnitQuaternion::from_quaternion(raw))
}

pub(crate) fn vec3_of(name: &str, v: &[f64]) -> PyResult<Vec3> {
    if v.len() != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have 3 entries, got {}",
            v.len()
        )));
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} must be finite, got {v:?}"
        )));
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

pub(crate) fn state_of(v: &[f64]) -> PyResult<State> {
    if v.len() != 13 {
        return Err(PyValueError::new_err(format!(
            "state must have 13 entries [X(3), V(3), q(w,x,y,z), omega(3)], got {}",
            v.len()
        )));
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err("state must be finite"));
    }
    let qn = (v[6] * v[6] + v[7] * v[7] + v[8] * v[8] + v[9] * v[9]).sqrt();
    if qn.is_nan() || qn <= 1e-9 {
        return Err(PyValueError::new_err(
            "state quaternion q (entries 6..10) must be non-zero",
        ));
    }
    Ok(State::from_vector(
        &uamkit_core::nalgebra::SVector::<f64, 13>::from_column_slice(v),
    ))
}

pub(crate) fn state_array<'py>(py: Python<'py>, s: &State) -> Bound<'py, PyArray1<f64>> {
    s.to_vector().as_slice().to_vec().into_pyarray(py)
}

pub(crate) fn arr3<'py>(py: Python<'py>, v: &Vec3) -> Bound<'py, PyArray1<f64>> {
    v.as_slice().to_vec().into_pyarray(py)
}

pub(crate) fn check_dt(dt: f64) -> PyResult<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "dt must be a finite time > 0 s, got {dt}"
        )))
    }
}

pub(crate) fn input_of(u: &[f64]) -> PyResult<Input> {
    if u.len() != 4 {
        return Err(PyValueError::new_err(format!(
            "u must have 4 entries [f, tau_x, tau_y, tau_z], got {}",
            u.len()
        )));
    }
    if !u.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "u must be finite, got {u:?}"
        )));
    }
    Ok(Input {
        thrust: u[0],
        torque: Vec3::new(u[1], u[2], u[3]),
    })
}

pub(crate) fn loads_of(f_ext: Option<Vec<f64>>, tau_ext: Option<Vec<f64>>) -> PyResult<HeldLoads> {
    Ok(HeldLoads {
        force: f_ext
            .map(|v| vec3_of("f_ext", &v))
            .transpose()?
            .unwrap_or_else(Vec3::zeros),
        torque: tau_ext
            .map(|v| vec3_of("tau_ext", &v))
            .transpose()?
            .unwrap_or_else(Vec3::zeros),
    })
}

pub(crate) fn toml_literal(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(b) = v.extract::<bool>() {
        return Ok(b.to_string());
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(i.to_string());
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(if f.is_finite() {
            format!("{f:?}")
        } else if f.is_nan() {
            "nan".into()
        } else if f > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        });
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(toml::Value::String(s).to_string());
    }
    if let Ok(list) = v.extract::<Vec<Bound<'_, PyAny>>>() {
        let items: PyResult<Vec<String>> = list.iter().map(toml_literal).collect();
        return Ok(format!("[{}]", items?.join(", ")));
    }
    Err(PyValueError::new_err(format!(
        "cannot express {} as a scenario value",
        v.repr()?
    )))
}

/// Converts a Python value to TOML literal text (for `Scenario.with_override`).
#[pyfunction]
pub(crate) fn to_toml_literal(value: &Bound<'_, PyAny>) -> PyResult<String> {
    toml_literal(value)
}
