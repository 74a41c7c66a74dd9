//! The sensors for user-written loops (`Sensors`): a thin binding over the core's
//! [`Sensors`], the same streams the closed loop feeds its controllers with.

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::math::Vec3;
use uamkit_core::nalgebra::{Quaternion, UnitQuaternion};
use uamkit_core::sim::sensors::{
    AttitudeEstimate, AttitudeEstimator, AttitudeMode, EstimatorInput,
};
use uamkit_core::sim::{Reading, Sensors};

use crate::convert::{arr3, floats, real, state_array, state_of, vec3_arg, vec3_of};
use crate::errors::to_py;
use crate::interrupt::{take, ErrorSlot};
use crate::scenario::PyScenario;

fn quat_list(q: &UnitQuaternion<f64>) -> Vec<f64> {
    let q = q.quaternion();
    vec![q.w, q.i, q.j, q.k]
}

/// A Python attitude estimator: an object with `reset(q0)` and
/// `update(dt, gyro, accel, reference) -> (q[4], omega[3])` (quaternions `[w, x, y, z]`,
/// body to world; `reference` is `None` between attitude-source samples). An exception
/// is kept and raised by `measure`; the estimate then holds.
#[derive(Debug)]
struct PyEstimator {
    obj: Py<PyAny>,
    error: ErrorSlot,
    last: AttitudeEstimate,
}

impl PyEstimator {
    fn keep(&self, e: PyErr) {
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert(e);
        }
    }

    fn call(&self, dt: f64, input: &EstimatorInput) -> PyResult<AttitudeEstimate> {
        Python::attach(|py| {
            let out = self.obj.bind(py).call_method1(
                "update",
                (
                    dt,
                    input.gyro.as_slice().to_vec(),
                    input.accel.as_slice().to_vec(),
                    input.attitude.as_ref().map(quat_list),
                ),
            )?;
            let (q, w): (Vec<f64>, Vec<f64>) = out.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "estimator.update must return (q[4] as [w, x, y, z], omega[3])",
                )
            })?;
            let omega = vec3_of("estimator omega", &w)?;
            if q.len() != 4 || !q.iter().all(|x| x.is_finite()) || q.iter().all(|x| *x == 0.0) {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "estimator q must be 4 finite entries [w, x, y, z], not all zero, got {q:?}"
                )));
            }
            let q = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
            Ok(AttitudeEstimate { q, omega })
        })
    }
}

impl AttitudeEstimator for PyEstimator {
    fn reset(&mut self, q0: UnitQuaternion<f64>) {
        self.last = AttitudeEstimate {
            q: q0,
            omega: Vec3::zeros(),
        };
        let r = Python::attach(|py| {
            self.obj
                .bind(py)
                .call_method1("reset", (quat_list(&q0),))
                .map(|_| ())
        });
        if let Err(e) = r {
            self.keep(e);
        }
    }

    fn update(&mut self, dt: f64, input: &EstimatorInput) -> AttitudeEstimate {
        match self.call(dt, input) {
            Ok(e) => self.last = e,
            Err(e) => self.keep(e),
        }
        self.last
    }
}

/// SPEC §10 sensing for a user-written loop: built from a scenario's `[sensors]` table
/// (absent: the `ideal` profile), its inner step and gravity. Call `measure` once per
/// inner step, at `t = n·inner_dt` in order.
#[pyclass(module = "uamkit._core", name = "Sensors")]
pub(crate) struct PySensors {
    inner: Sensors,
    error: ErrorSlot,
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
    /// The sensors of `scenario` (its `[sensors]` table; absent: profile `ideal`). In
    /// `estimated` attitude mode, `estimator` (an object with `reset(q0)` and
    /// `update(dt, gyro, accel, reference) -> (q, omega)`) replaces the Mahony filter.
    #[new]
    #[pyo3(signature = (scenario, estimator = None))]
    fn new(scenario: &PyScenario, estimator: Option<Py<PyAny>>) -> PyResult<Self> {
        let sc = &scenario.inner;
        let cfg = sc.sensors.unwrap_or_default();
        let spec = cfg.validate("sensors", sc.rates.inner_dt).map_err(to_py)?;
        let mut inner =
            Sensors::new(&spec, sc.rates.inner_dt, 0.0, sc.plant.gravity).map_err(to_py)?;
        let error = ErrorSlot::default();
        if let Some(obj) = estimator {
            if spec.attitude.mode != AttitudeMode::Estimated {
                return Err(pyo3::exceptions::PyValueError::new_err(
                    "estimator is for sensors.attitude.mode = \"estimated\"; this \
                     scenario's is \"truth+noise\" (expected estimator=None)",
                ));
            }
            inner = inner.with_estimator(Box::new(PyEstimator {
                obj,
                error: error.clone(),
                last: AttitudeEstimate {
                    q: UnitQuaternion::identity(),
                    omega: Vec3::zeros(),
                },
            }));
        }
        Ok(PySensors { inner, error })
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
        t: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
        acceleration: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t = real("t", t)?;
        let s = state_of(&floats("state", state)?)?;
        let a = vec3_arg("acceleration", acceleration)?;
        let r = self.inner.measure(t, &s, &a).map_err(to_py)?;
        if let Some(e) = take(&self.error) {
            return Err(e);
        }
        reading_dict(py, &r)
    }

    /// The reading of `plant` (a `uamkit.Plant`) at its current time and state; `u`
    /// (`[f, τx, τy, τz]`, N, N·m) and the loads `f_ext` (N, world) / `tau_ext` (N·m,
    /// body) are the ones held over the step that just ended (for the accelerometer; the
    /// joint torques of an actuated plant are its held command).
    #[pyo3(signature = (plant, u, f_ext = None, tau_ext = None))]
    fn measure<'py>(
        &mut self,
        py: Python<'py>,
        plant: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        tau_ext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t = plant.getattr("t")?;
        // The base state `[X, V, q, Ω]` (an actuated plant's state goes on with the joints).
        let state = plant
            .getattr("state")?
            .get_item(pyo3::types::PySlice::new(py, 0, 13, 1))?;
        let d = plant.call_method1("derivative", (u, f_ext, tau_ext))?;
        let d = d.cast_into::<PyArray1<f64>>()?.to_vec()?;
        let xdd = Vec3::new(d[3], d[4], d[5]);
        let xdd = numpy::IntoPyArray::into_pyarray(xdd.as_slice().to_vec(), py);
        self.measure_state(py, &t, &state, xdd.as_any())
    }
}
