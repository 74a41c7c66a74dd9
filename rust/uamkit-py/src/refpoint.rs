//! `RefPoint`: one reference sample handed to Python controllers and returned by
//! `uamkit.reference`.

use numpy::PyArray1;
use pyo3::prelude::*;

use uamkit_core::trajectory::RefPoint;

use crate::convert::{arr3, finite, real_or_default, vec3_arg};

/// One reference sample handed to Python controllers: `pos`, `vel`, `acc` (m, m/s, m/s²,
/// world frame) and `yaw` (rad).
#[pyclass(module = "uamkit._core", name = "RefPoint", frozen)]
pub(crate) struct PyRefPoint {
    pub(crate) inner: RefPoint,
}

#[pymethods]
impl PyRefPoint {
    #[new]
    #[pyo3(
        signature = (pos, vel = None, acc = None, yaw = None),
        text_signature = "(pos, vel=None, acc=None, yaw=0.0)"
    )]
    fn new(
        pos: &Bound<'_, PyAny>,
        vel: Option<&Bound<'_, PyAny>>,
        acc: Option<&Bound<'_, PyAny>>,
        yaw: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let opt = |name: &str, v: Option<&Bound<'_, PyAny>>| {
            v.map_or(Ok(uamkit_core::math::Vec3::zeros()), |v| vec3_arg(name, v))
        };
        Ok(PyRefPoint {
            inner: RefPoint {
                pos: vec3_arg("pos", pos)?,
                vel: opt("vel", vel)?,
                acc: opt("acc", acc)?,
                yaw: finite("yaw", real_or_default("yaw", yaw, 0.0)?, "angle in rad")?,
            },
        })
    }
    /// Reference position `X_d`, m (W).
    #[getter]
    fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.inner.pos)
    }
    /// Reference velocity, m/s (W).
    #[getter]
    fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.inner.vel)
    }
    /// Reference acceleration, m/s² (W).
    #[getter]
    fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.inner.acc)
    }
    /// Reference yaw `ψ_d`, rad.
    #[getter]
    fn yaw(&self) -> f64 {
        self.inner.yaw
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "RefPoint(pos={:?}, vel={:?}, acc={:?}, yaw={})",
            r.pos.as_slice(),
            r.vel.as_slice(),
            r.acc.as_slice(),
            r.yaw
        )
    }
}
