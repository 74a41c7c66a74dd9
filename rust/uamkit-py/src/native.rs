//! `NativeController`: a native (Rust) controller driven from Python, one update at a
//! time (`Proposed`, `Baseline`, `Se3`, `Pid` subclass it in Python).

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::control::{Controller, ControllerConfig, Measured, Nominal};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim;
use uamkit_core::Error;

use crate::controllers::{native_failure, OuterOut};
use crate::convert::{
    arr3, check_dt, finite, floats, override_values, real, real_or_default, state_of,
};
use crate::errors::to_py;
use crate::refpoint::PyRefPoint;
use crate::scenario::PyScenario;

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
        let (t, dt, m) = update_args(t, state, dt, 0.01)?;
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
        let (t, dt, m) = update_args(t, state, dt, 0.001)?;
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

/// The arguments of an update, checked in order: the time `t` (s, finite), the period
/// `dt` (s, `default` when omitted) and the state `[X, V, q(w,x,y,z), Ω]` (13,), which
/// becomes the measurement at `t`. Returns `(t, dt, measurement)`.
fn update_args(
    t: &Bound<'_, PyAny>,
    state: &Bound<'_, PyAny>,
    dt: Option<&Bound<'_, PyAny>>,
    default: f64,
) -> PyResult<(f64, f64, Measured)> {
    let (t, dt) = (real("t", t)?, real_or_default("dt", dt, default)?);
    check_dt(dt)?;
    let t = finite("t", t, "time in s")?;
    let m = state_of(&floats("state", state)?)?.measured(t);
    Ok((t, dt, m))
}
