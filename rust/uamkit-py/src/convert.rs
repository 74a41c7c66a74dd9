//! Conversions between Python values and core types (vectors, states, inputs, loads)
//! and Python values as scenario values ([`scenario_value`], the one conversion of
//! `Scenario.from_dict` and of overrides given as Python values).
//!
//! The one place where numbers coming from Python are checked: [`floats`] reads a
//! sequence of real numbers (a complex value, a string or a non-number is a `TypeError`
//! naming the argument, never a silent cast), [`vec3_of`] / [`vec3_arg`] add the length
//! and finiteness, [`finite`] checks a scalar, [`quat_of`] a non-zero finite quaternion.

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{
    PyBool, PyBytes, PyComplex, PyDict, PyFloat, PyInt, PyList, PySequence, PyString, PyTuple,
};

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
    real_or(item).map_err(|what| PyTypeError::new_err(format!("{name} {what}")))
}

/// `item` as a real number, or what is wrong with it (`must be a real number, got …`).
fn real_or(item: &Bound<'_, PyAny>) -> Result<f64, String> {
    if item.is_instance_of::<PyFloat>() || item.is_instance_of::<PyInt>() {
        // `float`, `int`, `bool` and `numpy.float64` (a `float` subclass): the fast path.
        return item
            .extract()
            .map_err(|e: PyErr| format!("must be a real number ({e})"));
    }
    if item.is_instance_of::<PyComplex>() || kind_of(item).as_deref() == Some("c") {
        return Err(format!(
            "must be a real number, got the complex {}",
            complex_repr(item)
        ));
    }
    if item.is_instance_of::<PyString>() {
        return Err("must be a real number, got a str".into());
    }
    item.extract()
        .map_err(|_| format!("must be a real number, got {}", type_name(item)))
}

/// An optional real-number argument `name` (see [`real`]), `default` when absent.
pub(crate) fn real_or_default(
    name: &str,
    item: Option<&Bound<'_, PyAny>>,
    default: f64,
) -> PyResult<f64> {
    item.map_or(Ok(default), |item| real(name, item))
}

/// `repr(complex(o))` of a complex scalar `o` (Python or numpy): numpy's complex
/// scalars are shown as Python's (`(2+5j)`, not `np.complex128(2+5j)`).
fn complex_repr(o: &Bound<'_, PyAny>) -> String {
    o.call_method0("__complex__")
        .and_then(|c| c.repr())
        .or_else(|_| o.repr())
        .map_or_else(|_| "?".into(), |r| r.to_string())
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
    check_entries(name, &q, 4, " [w, x, y, z]")?;
    let raw = uamkit_core::nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    if raw.norm() <= 1e-9 {
        return Err(PyValueError::new_err(format!(
            "{name} must be a non-zero quaternion (norm > 1e-9), got {q:?}"
        )));
    }
    Ok(uamkit_core::nalgebra::UnitQuaternion::from_quaternion(raw))
}

/// Checks that the argument `name` has `n` entries (`layout` lists them, e.g.
/// ` [w, x, y, z]`, or is empty), all finite.
fn check_entries(name: &str, v: &[f64], n: usize, layout: &str) -> PyResult<()> {
    check_len(name, v, n, layout)?;
    if !v.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} must be finite, got {v:?}"
        )));
    }
    Ok(())
}

/// Checks that the argument `name` has `n` entries (`layout` as for [`check_entries`]).
fn check_len(name: &str, v: &[f64], n: usize, layout: &str) -> PyResult<()> {
    if v.len() != n {
        return Err(PyValueError::new_err(format!(
            "{name} must have {n} entries{layout}, got {}",
            v.len()
        )));
    }
    Ok(())
}

pub(crate) fn vec3_of(name: &str, v: &[f64]) -> PyResult<Vec3> {
    check_entries(name, v, 3, "")?;
    Ok(Vec3::new(v[0], v[1], v[2]))
}

pub(crate) fn state_of(v: &[f64]) -> PyResult<State> {
    check_len("state", v, 13, " [X(3), V(3), q(w,x,y,z), omega(3)]")?;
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

/// The input `u = [f, tau_x, tau_y, tau_z]` (N, N·m, body): 4 finite real numbers.
pub(crate) fn input_of(u: &Bound<'_, PyAny>) -> PyResult<Input> {
    let u = floats("u", u)?;
    check_entries("u", &u, 4, " [f, tau_x, tau_y, tau_z]")?;
    Ok(Input {
        thrust: u[0],
        torque: Vec3::new(u[1], u[2], u[3]),
    })
}

/// Held loads: `f_ext` (N, world) and `tau_ext` (N·m, body), each 3 finite real numbers
/// or `None` (zero).
pub(crate) fn loads_of(
    f_ext: Option<&Bound<'_, PyAny>>,
    tau_ext: Option<&Bound<'_, PyAny>>,
) -> PyResult<HeldLoads> {
    Ok(HeldLoads {
        force: f_ext
            .map(|v| vec3_arg("f_ext", v))
            .transpose()?
            .unwrap_or_else(Vec3::zeros),
        torque: tau_ext
            .map(|v| vec3_arg("tau_ext", v))
            .transpose()?
            .unwrap_or_else(Vec3::zeros),
    })
}

/// The deepest nesting of tables and arrays a scenario value may have (a scenario needs
/// well under 10; sums of disturbance profiles nest one level per sum).
pub(crate) const MAX_DEPTH: usize = 64;

/// The most characters of a value an error quotes.
const SHOWN_CHARS: usize = 60;

/// `repr(v)`, cut to [`SHOWN_CHARS`] characters (`…` marks a cut).
fn shown(v: &Bound<'_, PyAny>) -> String {
    let r = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    match r.char_indices().nth(SHOWN_CHARS) {
        Some((cut, _)) => format!("{}…", &r[..cut]),
        None => r,
    }
}

/// The one conversion of a Python value to a scenario value (the value of the dotted
/// `field`, for errors), used by `Scenario.from_dict` and by every override given as a
/// Python value: a dict is a table (string keys); a list, tuple, other sequence or
/// anything with `tolist()` (numpy arrays and scalars) an array or its scalar; `bool`,
/// `int` (64-bit), `float` and `str` the scalars, and any other object with `__index__`
/// or `__float__` an integer or a float. A complex number (Python or numpy, scalar or in
/// an array), `None`, `bytes` and anything else are a `ScenarioError` naming the field,
/// and so is nesting deeper than [`MAX_DEPTH`] (a dict or list that contains itself).
pub(crate) fn scenario_value(
    field: &str,
    v: &Bound<'_, PyAny>,
    depth: usize,
) -> PyResult<toml::Value> {
    let field = if field.is_empty() { "scenario" } else { field };
    let invalid = |expected: &str| {
        crate::errors::to_py(uamkit_core::Error::invalid(field, shown(v), expected))
    };
    let complex = || {
        crate::errors::to_py(uamkit_core::Error::invalid(
            field,
            complex_repr(v),
            "a real number (TOML has no complex numbers)",
        ))
    };
    if depth > MAX_DEPTH {
        return Err(crate::errors::to_py(uamkit_core::Error::invalid(
            field,
            "(nested too deeply)",
            format!("at most {MAX_DEPTH} levels of tables and arrays (a dict or list containing itself?)"),
        )));
    }
    if v.is_instance_of::<PyComplex>() {
        return Err(complex());
    }
    let sub = |key: &str| {
        if field == "scenario" {
            key.to_string()
        } else {
            format!("{field}.{key}")
        }
    };
    if let Ok(d) = v.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, item) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                crate::errors::to_py(uamkit_core::Error::invalid(field, shown(&k), "string keys"))
            })?;
            let value = scenario_value(&sub(&key), &item, depth + 1)?;
            table.insert(key, value);
        }
        return Ok(toml::Value::Table(table));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| invalid("an integer within the 64-bit range"));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    let array = |items: Bound<'_, pyo3::types::PyIterator>| -> PyResult<toml::Value> {
        let mut out = Vec::new();
        for (i, item) in items.enumerate() {
            out.push(scenario_value(&format!("{field}[{i}]"), &item?, depth + 1)?);
        }
        Ok(toml::Value::Array(out))
    };
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        return array(v.try_iter()?);
    }
    if v.is_none() || v.is_instance_of::<PyBytes>() {
        return Err(invalid(
            "a number, bool, string, list or dict (TOML has no None and no bytes)",
        ));
    }
    // numpy arrays and scalars (`np.float64` is a float already; `np.int64`, `np.bool_`,
    // complex ones and arrays are not): their `tolist()` is plain Python.
    if let Ok(plain) = v.call_method0("tolist") {
        if !plain.is(v) {
            return scenario_value(field, &plain, depth + 1);
        }
    }
    if v.hasattr("__index__")? {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(toml::Value::Integer(i));
        }
        return Err(invalid("an integer within the 64-bit range"));
    }
    if v.hasattr("__float__")? {
        if let Ok(f) = v.extract::<f64>() {
            return Ok(toml::Value::Float(f));
        }
    }
    if let Ok(seq) = v.cast::<PySequence>() {
        return array(seq.try_iter()?);
    }
    Err(invalid(
        "a number, bool, string, list or dict (TOML has no None and no bytes)",
    ))
}

/// `(dotted key, Python value)` pairs as override values for
/// `Scenario::with_override_values`, each converted by [`scenario_value`] with its key as
/// the field (`key_of` turns a given key into the dotted key, e.g. `__` into `.`).
pub(crate) fn override_values<'py>(
    items: impl IntoIterator<Item = (Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    key_of: impl Fn(&str) -> String,
) -> PyResult<Vec<(String, uamkit_core::scenario::OverrideValue)>> {
    items
        .into_iter()
        .map(|(k, v)| {
            let key = key_of(&k.extract::<String>()?);
            let value = scenario_value(&key, &v, 0)?;
            Ok((key, uamkit_core::scenario::OverrideValue::new(value)))
        })
        .collect()
}

/// The TOML literal text of a Python value (the core's `literal` of [`scenario_value`]).
pub(crate) fn toml_literal(v: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(uamkit_core::scenario::literal(&scenario_value(
        "value", v, 0,
    )?))
}

/// Converts a Python value to TOML literal text (for `Scenario.with_override`).
#[pyfunction]
pub(crate) fn to_toml_literal(value: &Bound<'_, PyAny>) -> PyResult<String> {
    toml_literal(value)
}
