//! The sensors for user-written loops (`Sensors`): a thin binding over the core's
//! [`Sensors`], the same streams the closed loop feeds its controllers with.

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::math::Vec3;
use uamkit_core::sim::{Reading, Sensors};

use crate::convert::{arr3, state_array, state_of, vec3_of};
use crate::errors::to_py;
use crate::scenario::PyScenario;

/// SPEC §10 sensing for a user-written loop: built from a scenario's `[sensors]` table
/// (absent: the `ideal` profile), its inner step and gravity. Call `measure` once per
/// inner step, at `t = n·inner_dt` in order.
#[pyclass(module = "uamkit._core", name = "Sensors")]
pub(crate) struct PySensors {
    inner: Sensors,
}

/// A reading as a dict of numpy arrays.
fn reading_dict<'py>(py: Python<'py>, r: &Reading) -> PyResult<Bound<'py, PyDict>> {
    let m = &r.measured;
    let d = PyDict::new(py);
    d.set_item("t", m.t)?;
    d.set_item("x", arr3(py, &m.x))?;
    d.set_item("v", arr3(py, &m.v))?;
    let q = m.q.quaternion();
    d.set_item("q", vec![q.w, q.i, q.j, q.k].into_pyarray(py))?;
    d.set_item("euler", arr3(py, &m.euler))?;
    d.set_item("omega", arr3(py, &m.omega))?;
    d.set_item("gyro", arr3(py, &r.gyro))?;
    d.set_item("acc", arr3(py, &r.accel))?;
    let s = uamkit_core::plant::State {
        x: m.x,
        v: m.v,
        q: m.q,
        omega: m.omega,
    };
    d.set_item("state", state_array(py, &s))?;
    Ok(d)
}

#[pymethods]
impl PySensors {
    /// The sensors of `scenario` (its `[sensors]` table; absent: profile `ideal`).
    #[new]
    fn new(scenario: &PyScenario) -> PyResult<Self> {
        let sc = &scenario.inner;
        let cfg = sc.sensors.unwrap_or_default();
        let spec = cfg.validate("sensors", sc.rates.inner_dt).map_err(to_py)?;
        let inner = Sensors::new(&spec, sc.rates.inner_dt, 0.0, sc.plant.gravity).map_err(to_py)?;
        Ok(PySensors { inner })
    }

    /// The inner step the sensors are sampled at, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.step()
    }

    /// The current `(gyro bias in rad/s, accelerometer bias in m/s²)`, body frame.
    fn biases<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (g, a) = self.inner.biases();
        (arr3(py, &g), arr3(py, &a))
    }

    /// The reading at time `t` (s) of the true `state` `[X, V, q(w,x,y,z), Ω]` with true
    /// acceleration `acceleration` (`Ẍ` of O, m/s², world frame): a dict with `t`, `x`,
    /// `v` (world), `q`, `euler`, `omega` (what a controller sees), `gyro`, `acc` (the
    /// delivered gyro and accelerometer samples, body frame) and `state` (the measured
    /// 13-vector).
    fn measure_state<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: Vec<f64>,
        acceleration: Vec<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = state_of(&state)?;
        let a = vec3_of("acceleration", &acceleration)?;
        let r = self.inner.measure(t, &s, &a).map_err(to_py)?;
        reading_dict(py, &r)
    }

    /// The reading of `plant` (a `uamkit.Plant`) at its current time and state; `u`
    /// (`[f, τx, τy, τz]`, N, N·m) and the loads `f_ext` (N, world) / `tau_ext` (N·m,
    /// body) are the ones held over the step that just ended (for the accelerometer).
    #[pyo3(signature = (plant, u, f_ext = None, tau_ext = None))]
    fn measure<'py>(
        &mut self,
        py: Python<'py>,
        plant: &Bound<'py, PyAny>,
        u: Vec<f64>,
        f_ext: Option<Vec<f64>>,
        tau_ext: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t: f64 = plant.getattr("t")?.extract()?;
        let state: Vec<f64> = plant.getattr("state")?.extract()?;
        let d = plant.call_method1("derivative", (u, f_ext, tau_ext))?;
        let d = d.cast_into::<PyArray1<f64>>()?.to_vec()?;
        let xdd = Vec3::new(d[3], d[4], d[5]);
        self.measure_state(py, t, state, xdd.as_slice().to_vec())
    }
}
