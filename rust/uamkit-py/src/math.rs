//! Euler-angle / quaternion helpers.

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use uamkit_core::math::quat_from_euler;

use crate::convert::{arr3, vec3_of};

/// ZYX Euler angles `[φ, θ, ψ]` (rad) of a quaternion `[w, x, y, z]`.
#[pyfunction]
pub(crate) fn euler_from_quat<'py>(
    py: Python<'py>,
    q: Vec<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if q.len() != 4 {
        return Err(PyValueError::new_err(format!(
            "q must have 4 entries [w, x, y, z], got {}",
            q.len()
        )));
    }
    let e = uamkit_core::math::euler_from_quat(
        &uamkit_core::nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]).normalize(),
    );
    Ok(arr3(py, &e))
}

/// Quaternion `[w, x, y, z]` of ZYX Euler angles `[φ, θ, ψ]` (rad).
#[pyfunction(name = "quat_from_euler")]
pub(crate) fn quat_from_euler_py<'py>(
    py: Python<'py>,
    euler: Vec<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = quat_from_euler(&vec3_of("euler", &euler)?);
    let c = q.quaternion();
    Ok(vec![c.w, c.i, c.j, c.k].into_pyarray(py))
}
