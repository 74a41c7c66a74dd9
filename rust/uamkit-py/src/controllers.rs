//! Controllers: Python objects driven from the Rust loop (`PyController`) and the
//! native controllers (`NativeController`).

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::control::{
    Controller, ControllerConfig, Estimates, Measured, Nominal, OuterCommand,
};
use uamkit_core::math::Vec3;
use uamkit_core::plant::State;
use uamkit_core::scenario::Scenario;
use uamkit_core::sim;
use uamkit_core::trajectory::RefPoint;
use uamkit_core::Error;

use crate::convert::{arr3, check_dt, state_array, state_of, toml_literal, vec3_of};
use crate::errors::to_py;
use crate::scenario::{PyRefPoint, PyScenario};

/// A controller written in Python, driven from the Rust loop.
pub(crate) struct PyController {
    pub(crate) obj: Py<PyAny>,
    pub(crate) name: String,
    pub(crate) error: Option<PyErr>,
}

impl PyController {
    /// Keeps the Python exception (the caller reports it, with its message, as the
    /// cause) and tells the loop that the controller failed.
    fn fail(&mut self, e: PyErr) -> uamkit_core::control::Error {
        self.error = Some(e);
        uamkit_core::control::Error::External
    }
}

/// The loop's error for a failed Python controller whose exception is `cause`: the
/// controller error at its time, with the exception's message (on one line).
pub(crate) fn python_failure(e: Error, cause: &PyErr) -> Error {
    match e {
        Error::Controller { t, .. } => Error::Controller {
            t,
            message: cause.to_string().replace('\n', " "),
        },
        other => other,
    }
}

/// A native controller's error at time `t` (s), as the Python exception.
fn native_failure(e: uamkit_core::control::Error, t: f64) -> PyErr {
    to_py(match Error::from(e) {
        Error::Controller { message, .. } => Error::Controller { t, message },
        other => other,
    })
}

pub(crate) fn measured_args<'py>(py: Python<'py>, m: &Measured) -> Bound<'py, PyArray1<f64>> {
    let s = State {
        x: m.x,
        v: m.v,
        q: m.q,
        omega: m.omega,
    };
    state_array(py, &s)
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        let r = Python::attach(|py| -> PyResult<()> {
            let o = self.obj.bind(py);
            if o.hasattr("reset")? {
                o.call_method0("reset")?;
            }
            Ok(())
        });
        if let Err(e) = r {
            self.error = Some(e);
        }
    }

    fn outer(
        &mut self,
        m: &Measured,
        r: &RefPoint,
        dt: f64,
    ) -> uamkit_core::control::Result<OuterCommand> {
        if let Some(e) = self.error.take() {
            return Err(self.fail(e));
        }
        let out = Python::attach(|py| -> PyResult<OuterCommand> {
            let rp = Py::new(py, PyRefPoint { inner: *r })?;
            let res = self
                .obj
                .bind(py)
                .call_method1("outer", (m.t, measured_args(py, m), rp, dt))?;
            let items: Vec<Bound<'_, PyAny>> = res.extract().map_err(|_| {
                PyValueError::new_err("outer() must return (thrust, attitude[3]) or (thrust, attitude[3], attitude_rate[3])")
            })?;
            if !(items.len() == 2 || items.len() == 3) {
                return Err(PyValueError::new_err(format!(
                    "outer() must return 2 or 3 items (thrust, attitude[, attitude_rate]), got {}",
                    items.len()
                )));
            }
            let thrust: f64 = items[0].extract()?;
            let att = vec3_of("outer() attitude", &items[1].extract::<Vec<f64>>()?)?;
            let rate = if items.len() == 3 {
                vec3_of("outer() attitude_rate", &items[2].extract::<Vec<f64>>()?)?
            } else {
                Vec3::zeros()
            };
            if !thrust.is_finite() {
                return Err(PyValueError::new_err(format!(
                    "outer() thrust must be finite, got {thrust}"
                )));
            }
            Ok(OuterCommand {
                thrust,
                attitude: att,
                attitude_rate: rate,
            })
        });
        out.map_err(|e| self.fail(e))
    }

    fn inner(&mut self, m: &Measured, dt: f64) -> uamkit_core::control::Result<Vec3> {
        let out = Python::attach(|py| -> PyResult<Vec3> {
            let res = self
                .obj
                .bind(py)
                .call_method1("inner", (m.t, measured_args(py, m), dt))?;
            vec3_of("inner() torque", &res.extract::<Vec<f64>>()?)
        });
        out.map_err(|e| self.fail(e))
    }

    fn estimates(&self) -> Estimates {
        Python::attach(|py| -> PyResult<Estimates> {
            let o = self.obj.bind(py);
            if !o.hasattr("estimates")? {
                return Ok(Estimates::default());
            }
            let (a, b): (Vec<f64>, Vec<f64>) = o.call_method0("estimates")?.extract()?;
            Ok(Estimates {
                moment: vec3_of("estimates()[0]", &a)?,
                internal: vec3_of("estimates()[1]", &b)?,
            })
        })
        .unwrap_or_default()
    }
}

/// A native (Rust) controller: `Proposed`, `Baseline`, ... (subclassed in Python).
#[pyclass(module = "uamkit._core", name = "NativeController", subclass)]
pub(crate) struct PyNativeController {
    pub(crate) config: ControllerConfig,
    nominal: Nominal,
    // A Mutex only to make the class `Sync`; `&mut self` methods never contend.
    ctrl: std::sync::Mutex<Box<dyn Controller>>,
}

impl PyNativeController {
    fn ctrl(&mut self) -> &mut Box<dyn Controller> {
        self.ctrl.get_mut().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl PyNativeController {
    #[new]
    #[pyo3(signature = (kind, scenario = None, **gains))]
    fn new(
        kind: &str,
        scenario: Option<&PyScenario>,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let base = match scenario {
            Some(s) => s.inner.clone(),
            None => Scenario::builtin("paper-attitude-s1").map_err(to_py)?,
        };
        let mut sc = base.with_controller(kind).map_err(to_py)?;
        if let Some(g) = gains {
            for (k, v) in g.iter() {
                let key: String = k.extract()?;
                sc = sc
                    .with_override(&format!("controller.{key}"), &toml_literal(&v)?)
                    .map_err(to_py)?;
            }
        }
        let setup = sim::Setup::new(&sc).map_err(to_py)?;
        let ctrl = sc.controller.build(&setup.nominal).map_err(to_py)?;
        Ok(PyNativeController {
            config: sc.controller,
            nominal: setup.nominal,
            ctrl: std::sync::Mutex::new(ctrl),
        })
    }

    /// Controller type name.
    #[getter]
    fn name(&self) -> &'static str {
        self.config.name()
    }

    /// Nominal total mass used by the controller, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.nominal.mass
    }

    /// Back to the initial internal state.
    fn reset(&mut self) {
        self.ctrl().reset();
    }

    /// Outer (position) update: state `[X, V, q(w,x,y,z), Ω]` (13,), reference, period
    /// `dt` (s). Returns `(thrust N, attitude reference Φ_r rad (3,), Φ̇_r rad/s (3,))`.
    #[pyo3(signature = (t, state, reference, dt = 0.01))]
    fn outer<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: Vec<f64>,
        reference: &PyRefPoint,
        dt: f64,
    ) -> PyResult<OuterOut<'py>> {
        check_dt(dt)?;
        let m = state_of(&state)?.measured(t);
        let out = self
            .ctrl()
            .outer(&m, &reference.inner, dt)
            .map_err(|e| native_failure(e, t))?;
        Ok((
            out.thrust,
            arr3(py, &out.attitude),
            arr3(py, &out.attitude_rate),
        ))
    }

    /// Inner (attitude) update: state (13,), period `dt` (s). Returns torques τ, N·m (B).
    #[pyo3(signature = (t, state, dt = 0.001))]
    fn inner<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: Vec<f64>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        check_dt(dt)?;
        let m = state_of(&state)?.measured(t);
        let tau = self
            .ctrl()
            .inner(&m, dt)
            .map_err(|e| native_failure(e, t))?;
        Ok(arr3(py, &tau))
    }

    /// `(moment estimate N·m (3,), internal estimate (3,))`.
    fn estimates<'py>(
        &mut self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let e = self.ctrl().estimates();
        (arr3(py, &e.moment), arr3(py, &e.internal))
    }

    /// The controller configuration as TOML text.
    fn config_toml(&self) -> String {
        let mut t = toml::Table::new();
        t.insert(
            "controller".into(),
            toml::Value::try_from(&self.config).expect("serialisable"),
        );
        toml::to_string(&t).expect("serialisable")
    }
}

/// `(thrust, attitude reference, its rate)` as returned to Python.
pub(crate) type OuterOut<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
