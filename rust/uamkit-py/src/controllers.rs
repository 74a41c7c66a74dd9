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

use crate::convert::{
    arr3, check_dt, finite, floats, override_values, real, real_or_default, state_array, state_of,
    vec3_arg,
};
use crate::errors::to_py;
use crate::interrupt::Signals;
use crate::scenario::{PyRefPoint, PyScenario};

/// A controller written in Python, driven from the Rust loop.
pub(crate) struct PyController {
    pub(crate) obj: Py<PyAny>,
    pub(crate) name: String,
    pub(crate) error: Option<PyErr>,
    /// The failure of `estimates()` (called through `&self`): raised by the next update,
    /// or by the caller after the run (the last row's estimates).
    pub(crate) estimates_error: std::sync::Mutex<Option<PyErr>>,
    /// The run's signal state: every update first runs the pending handlers.
    pub(crate) signals: Signals,
}

impl PyController {
    /// A Python controller object `obj` (with `outer`/`inner` methods) in a run whose
    /// signal state is `signals`.
    pub(crate) fn new(obj: &Bound<'_, PyAny>, signals: Signals) -> PyResult<Self> {
        Ok(PyController {
            obj: obj.clone().unbind(),
            name: obj.get_type().name()?.to_string(),
            error: None,
            estimates_error: std::sync::Mutex::new(None),
            signals,
        })
    }

    /// The first failure of the controller (an update, `reset()` or `estimates()`).
    pub(crate) fn take_error(&mut self) -> Option<PyErr> {
        self.error
            .take()
            .or_else(|| self.estimates_error.get_mut().map_or(None, |e| e.take()))
    }

    /// `estimates()` of the Python object, checked: two sequences of 3 finite reals.
    fn call_estimates(&self, py: Python<'_>) -> PyResult<Estimates> {
        let o = self.obj.bind(py);
        if !o.hasattr("estimates")? {
            return Ok(Estimates::default());
        }
        let res = o.call_method0("estimates").map_err(|e| {
            if crate::interrupt::is_control_flow(py, &e) {
                return e; // KeyboardInterrupt, SystemExit: as themselves
            }
            let named = pyo3::exceptions::PyRuntimeError::new_err(format!(
                "estimates() raised {}",
                e.to_string().replace('\n', " ")
            ));
            named.set_cause(py, Some(e));
            named
        })?;
        let shape_error = || {
            PyValueError::new_err(
                "estimates() must return (moment[3], internal[3]) of finite numbers",
            )
        };
        let items: Vec<Bound<'_, PyAny>> = if res.is_instance_of::<pyo3::types::PyString>() {
            return Err(shape_error());
        } else {
            res.try_iter()
                .map_err(|_| shape_error())?
                .collect::<PyResult<_>>()?
        };
        if items.len() != 2 {
            return Err(PyValueError::new_err(format!(
                "estimates() must return 2 items (moment[3], internal[3]), got {}",
                items.len()
            )));
        }
        Ok(Estimates {
            moment: vec3_arg("estimates()[0] (moment)", &items[0])?,
            internal: vec3_arg("estimates()[1] (internal)", &items[1])?,
        })
    }

    /// `outer()` of the Python object, its result checked: thrust and attitude (and
    /// rate) real, finite, of 3 entries.
    fn call_outer(
        &self,
        py: Python<'_>,
        m: &Measured,
        r: &RefPoint,
        dt: f64,
    ) -> PyResult<OuterCommand> {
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
        let thrust = real("outer() thrust", &items[0])?;
        let att = vec3_arg("outer() attitude", &items[1])?;
        let rate = if items.len() == 3 {
            vec3_arg("outer() attitude_rate", &items[2])?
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
    }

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
        if let Some(e) = self.take_error() {
            return Err(self.fail(e));
        }
        let out = Python::attach(|py| -> Option<PyResult<OuterCommand>> {
            if !self.signals.check(py) {
                return None;
            }
            Some(self.call_outer(py, m, r, dt))
        });
        match out {
            Some(out) => out.map_err(|e| self.fail(e)),
            None => Err(uamkit_core::control::Error::External),
        }
    }

    fn inner(&mut self, m: &Measured, dt: f64) -> uamkit_core::control::Result<Vec3> {
        if let Some(e) = self.take_error() {
            return Err(self.fail(e));
        }
        let out = Python::attach(|py| -> Option<PyResult<Vec3>> {
            if !self.signals.check(py) {
                return None;
            }
            let res = self
                .obj
                .bind(py)
                .call_method1("inner", (m.t, measured_args(py, m), dt));
            Some(res.and_then(|res| vec3_arg("inner() torque", &res)))
        });
        match out {
            Some(out) => out.map_err(|e| self.fail(e)),
            None => Err(uamkit_core::control::Error::External),
        }
    }

    fn estimates(&self) -> Estimates {
        // A failure is kept (the first one) and logged as NaN, never as zeros; the next
        // update (or the caller, after the last row) raises it.
        let mut slot = self
            .estimates_error
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        if slot.is_some() {
            return Estimates {
                moment: Vec3::repeat(f64::NAN),
                internal: Vec3::repeat(f64::NAN),
            };
        }
        Python::attach(|py| self.call_estimates(py)).unwrap_or_else(|e| {
            *slot = Some(e);
            Estimates {
                moment: Vec3::repeat(f64::NAN),
                internal: Vec3::repeat(f64::NAN),
            }
        })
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
        // The keywords are the catalogue's gain names of this controller.
        if let Some(g) = gains {
            let known = base
                .with_controller(kind)
                .map_err(to_py)?
                .controller
                .gains();
            for (k, _) in g.iter() {
                let key: String = k.extract()?;
                if !known.iter().any(|s| s.name == key) {
                    let names: Vec<&str> = known.iter().map(|s| s.name).collect();
                    return Err(to_py(Error::Unknown {
                        kind: format!("{kind} gain"),
                        name: key,
                        known: names.join(", "),
                    }));
                }
            }
        }
        // The controller type, then every gain, then one validation (the override rule).
        let values = match gains {
            Some(g) => override_values(g.iter(), |k| format!("controller.{k}"))?,
            None => Vec::new(),
        };
        let sc = base
            .with_override_values(Some(kind), &values)
            .map_err(to_py)?;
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
    #[pyo3(
        signature = (t, state, reference, dt = None),
        text_signature = "($self, t, state, reference, dt=0.01)"
    )]
    fn outer<'py>(
        &mut self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
        reference: &PyRefPoint,
        dt: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<OuterOut<'py>> {
        let (t, dt) = (real("t", t)?, real_or_default("dt", dt, 0.01)?);
        check_dt(dt)?;
        let t = finite("t", t, "time in s")?;
        let m = state_of(&floats("state", state)?)?.measured(t);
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
    #[pyo3(
        signature = (t, state, dt = None),
        text_signature = "($self, t, state, dt=0.001)"
    )]
    fn inner<'py>(
        &mut self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
        dt: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (t, dt) = (real("t", t)?, real_or_default("dt", dt, 0.001)?);
        check_dt(dt)?;
        let t = finite("t", t, "time in s")?;
        let m = state_of(&floats("state", state)?)?.measured(t);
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
