//! Euler-angle / quaternion helpers.

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

use uamkit_core::math::quat_from_euler;

use crate::convert::{arr3, quat_of, vec3_arg};

/// ZYX Euler angles `[φ, θ, ψ]` (rad) of a quaternion `[w, x, y, z]`.
#[pyfunction]
pub(crate) fn euler_from_quat<'py>(
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = quat_of("q", q)?;
    let e = uamkit_core::math::euler_from_quat(q.quaternion());
    Ok(arr3(py, &e))
}

/// Quaternion `[w, x, y, z]` of ZYX Euler angles `[φ, θ, ψ]` (rad).
#[pyfunction(name = "quat_from_euler")]
pub(crate) fn quat_from_euler_py<'py>(
    py: Python<'py>,
    euler: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = quat_from_euler(&vec3_arg("euler", euler)?);
    let c = q.quaternion();
    Ok(vec![c.w, c.i, c.j, c.k].into_pyarray(py))
}
