//! Thin pyo3 bindings of `uamkit-core` (module `uamkit._core`).
//!
//! Everything here converts between Python and Rust and maps errors; the physics,
//! control and bookkeeping live in the core crate. Long runs release the GIL; log
//! columns are handed to numpy without copying (`PyArray::from_vec` takes the buffer).

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use uamkit_core::control::{
    Controller, ControllerConfig, Estimates, Measured, Nominal, OuterCommand,
};
use uamkit_core::math::{quat_from_euler, Vec3};
use uamkit_core::metrics::Summary;
use uamkit_core::plant::{HeldLoads, Input, Plant, State};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{self, Log, SimOptions};
use uamkit_core::trajectory::RefPoint;
use uamkit_core::Error;

pyo3::create_exception!(
    _core,
    UamkitError,
    PyException,
    "Base class of every uamkit error."
);
pyo3::create_exception!(
    _core,
    ScenarioError,
    UamkitError,
    "An invalid, unknown or unparsable scenario field or name."
);
pyo3::create_exception!(
    _core,
    DivergenceError,
    UamkitError,
    "The simulation diverged (non-finite or out-of-bound state)."
);
pyo3::create_exception!(
    _core,
    ControllerError,
    UamkitError,
    "A controller failed or returned a bad command."
);
pyo3::create_exception!(
    _core,
    NumericalError,
    UamkitError,
    "A numerical failure (singular matrix, step underflow)."
);

/// Maps a core error to its Python exception.
fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Invalid { .. } | Error::Parse(_) | Error::Unknown { .. } | Error::Io { .. } => {
            ScenarioError::new_err(msg)
        }
        Error::Divergence { .. } => DivergenceError::new_err(msg),
        Error::Controller { .. } => ControllerError::new_err(msg),
        Error::Numerical(_) => NumericalError::new_err(msg),
    }
}

fn vec3_of(name: &str, v: &[f64]) -> PyResult<Vec3> {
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

fn state_of(v: &[f64]) -> PyResult<State> {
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

fn state_array<'py>(py: Python<'py>, s: &State) -> Bound<'py, PyArray1<f64>> {
    s.to_vector().as_slice().to_vec().into_pyarray(py)
}

fn arr3<'py>(py: Python<'py>, v: &Vec3) -> Bound<'py, PyArray1<f64>> {
    v.as_slice().to_vec().into_pyarray(py)
}

// ---------------------------------------------------------------- Scenario

/// A validated simulation scenario (see `uamkit.load_scenario`).
#[pyclass(module = "uamkit._core", name = "Scenario", frozen, from_py_object)]
#[derive(Clone)]
struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Parses and validates a scenario from TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: Scenario::from_toml(text).map_err(to_py)?,
        })
    }

    /// Reads and validates a scenario file.
    #[staticmethod]
    fn from_path(path: std::path::PathBuf) -> PyResult<Self> {
        Ok(PyScenario {
            inner: Scenario::from_path(&path).map_err(to_py)?,
        })
    }

    /// A shipped scenario by name.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: Scenario::builtin(name).map_err(to_py)?,
        })
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// One-line description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// The controller type name (`proposed`, `baseline`, ...).
    #[getter]
    fn controller(&self) -> &'static str {
        self.inner.controller.name()
    }

    /// The scenario as TOML text (round-trips through `from_toml`).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// A copy with one dotted key set to a TOML value (`"1.5"`, `"[1, 2, 3]"`, `"true"`).
    fn with_override(&self, key: &str, value: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: self.inner.with_override(key, value).map_err(to_py)?,
        })
    }

    /// A copy with the controller replaced by the named controller's defaults.
    fn with_controller(&self, name: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: self.inner.with_controller(name).map_err(to_py)?,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, duration={}, controller={:?})",
            self.inner.name,
            self.inner.duration,
            self.inner.controller.name()
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

/// Names of the shipped scenarios.
#[pyfunction]
fn builtin_scenarios() -> Vec<&'static str> {
    Scenario::builtin_names()
}

/// Known controller type names.
#[pyfunction]
fn controller_names() -> Vec<&'static str> {
    ControllerConfig::NAMES.to_vec()
}

// ---------------------------------------------------------------- references

/// One reference sample handed to Python controllers: `pos`, `vel`, `acc` (m, m/s, m/s²,
/// world frame) and `yaw` (rad).
#[pyclass(module = "uamkit._core", name = "RefPoint", frozen)]
struct PyRefPoint {
    inner: RefPoint,
}

#[pymethods]
impl PyRefPoint {
    #[new]
    #[pyo3(signature = (pos, vel = None, acc = None, yaw = 0.0))]
    fn new(
        pos: Vec<f64>,
        vel: Option<Vec<f64>>,
        acc: Option<Vec<f64>>,
        yaw: f64,
    ) -> PyResult<Self> {
        let z = vec![0.0; 3];
        Ok(PyRefPoint {
            inner: RefPoint {
                pos: vec3_of("pos", &pos)?,
                vel: vec3_of("vel", vel.as_deref().unwrap_or(&z))?,
                acc: vec3_of("acc", acc.as_deref().unwrap_or(&z))?,
                yaw,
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

/// The scenario's reference at time `t` (s).
#[pyfunction]
fn reference(scenario: &PyScenario, t: f64) -> PyResult<PyRefPoint> {
    let tr = scenario.inner.trajectory.build().map_err(to_py)?;
    Ok(PyRefPoint { inner: tr.eval(t) })
}

/// Body-frame positions (m) of the arm's mount point and frame origins at time `t` (s).
#[pyfunction]
fn arm_points<'py>(py: Python<'py>, scenario: &PyScenario, t: f64) -> PyResult<Bound<'py, PyAny>> {
    let arm = uamkit_core::arm::ArmModel::new(&scenario.inner.arm).map_err(to_py)?;
    let k = arm.kinematics(t);
    let mut flat = arm.mount_point().as_slice().to_vec();
    for o in &k.origins[..k.frames] {
        flat.extend_from_slice(o.as_slice());
    }
    let n = flat.len() / 3;
    Ok(flat.into_pyarray(py).reshape([n, 3])?.into_any())
}

// ---------------------------------------------------------------- controllers

/// A controller written in Python, driven from the Rust loop.
struct PyController {
    obj: Py<PyAny>,
    name: String,
    error: Option<PyErr>,
}

impl PyController {
    fn fail(&mut self, t: f64, e: PyErr) -> Error {
        let message = e.to_string().replace('\n', " ");
        self.error = Some(e);
        Error::Controller { t, message }
    }
}

fn measured_args<'py>(py: Python<'py>, m: &Measured) -> Bound<'py, PyArray1<f64>> {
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

    fn outer(&mut self, m: &Measured, r: &RefPoint, dt: f64) -> uamkit_core::Result<OuterCommand> {
        if let Some(e) = self.error.take() {
            return Err(self.fail(m.t, e));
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
        out.map_err(|e| self.fail(m.t, e))
    }

    fn inner(&mut self, m: &Measured, dt: f64) -> uamkit_core::Result<Vec3> {
        let out = Python::attach(|py| -> PyResult<Vec3> {
            let res = self
                .obj
                .bind(py)
                .call_method1("inner", (m.t, measured_args(py, m), dt))?;
            vec3_of("inner() torque", &res.extract::<Vec<f64>>()?)
        });
        out.map_err(|e| self.fail(m.t, e))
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
struct PyNativeController {
    config: ControllerConfig,
    nominal: Nominal,
    // A Mutex only to make the class `Sync`; `&mut self` methods never contend.
    ctrl: std::sync::Mutex<Box<dyn Controller>>,
}

impl PyNativeController {
    fn ctrl(&mut self) -> &mut Box<dyn Controller> {
        self.ctrl.get_mut().unwrap_or_else(|p| p.into_inner())
    }
}

fn toml_literal(v: &Bound<'_, PyAny>) -> PyResult<String> {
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
fn to_toml_literal(value: &Bound<'_, PyAny>) -> PyResult<String> {
    toml_literal(value)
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
        let out = self.ctrl().outer(&m, &reference.inner, dt).map_err(to_py)?;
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
        Ok(arr3(py, &self.ctrl().inner(&m, dt).map_err(to_py)?))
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
type OuterOut<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn check_dt(dt: f64) -> PyResult<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "dt must be a finite time > 0 s, got {dt}"
        )))
    }
}

// ---------------------------------------------------------------- plant

/// The UAM plant for user-written loops (SPEC §3).
#[pyclass(module = "uamkit._core", name = "Plant")]
struct PyPlant {
    plant: Plant,
    state: State,
    t: f64,
}

#[pymethods]
impl PyPlant {
    /// A plant with the scenario's plant, arm and payload (default: `paper-attitude-s1`),
    /// with parameters overridden by keyword (`__` for `.`), e.g.
    /// `Plant(plant__body_mass=2.0, payload__mass=0.5, plant__thrust_line="at-body-origin")`.
    #[new]
    #[pyo3(signature = (scenario = None, **params))]
    fn new(scenario: Option<&PyScenario>, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut sc = match scenario {
            Some(s) => s.inner.clone(),
            None => Scenario::builtin("paper-attitude-s1").map_err(to_py)?,
        };
        if let Some(p) = params {
            for (k, v) in p.iter() {
                let key = k.extract::<String>()?.replace("__", ".");
                sc = sc.with_override(&key, &toml_literal(&v)?).map_err(to_py)?;
            }
        }
        let setup = sim::Setup::new(&sc).map_err(to_py)?;
        Ok(PyPlant {
            plant: setup.plant,
            state: setup.initial,
            t: 0.0,
        })
    }

    /// Sets the state `[X, V, q(w,x,y,z), Ω]` (default: at rest, level, at the origin)
    /// and the time `t` (s).
    #[pyo3(signature = (state = None, t = 0.0))]
    fn reset(&mut self, state: Option<Vec<f64>>, t: f64) -> PyResult<()> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "t must be a finite time >= 0 s, got {t}"
            )));
        }
        self.state = match state {
            Some(v) => state_of(&v)?,
            None => State::default(),
        };
        self.t = t;
        Ok(())
    }

    /// Advances by `dt` s with `u = [f, τx, τy, τz]` (N, N·m, body) and external force
    /// `f_ext` (N, world) / moment `tau_ext` (N·m, body) held (one RK4 step; split at
    /// `t_grasp`). Returns the new state.
    #[pyo3(signature = (u, dt, f_ext = None, tau_ext = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: Vec<f64>,
        dt: f64,
        f_ext: Option<Vec<f64>>,
        tau_ext: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        check_dt(dt)?;
        let input = input_of(&u)?;
        let mut loads = loads_of(f_ext, tau_ext)?;
        let tg = self.plant.payload().t_grasp;
        let mut s = self.state;
        let (t0, t1) = (self.t, self.t + dt);
        let result = py.detach(|| -> uamkit_core::Result<State> {
            if self.plant.payload().mass > 0.0 && tg > t0 && tg < t1 {
                s = self.plant.step(t0, &s, &input, &mut loads, tg - t0)?;
                self.plant.step(tg, &s, &input, &mut loads, t1 - tg)
            } else {
                self.plant.step(t0, &s, &input, &mut loads, dt)
            }
        });
        let s = result.map_err(to_py)?;
        if let Some((name, value, bound)) = s.check(&Default::default()) {
            return Err(DivergenceError::new_err(format!(
                "simulation diverged at t = {t1:.4} s: {name} = {value:e} (bound {bound:e})"
            )));
        }
        self.state = s;
        self.t = t1;
        Ok(state_array(py, &self.state))
    }

    /// The state derivative (13,) at the current time and state for held inputs.
    #[pyo3(signature = (u, f_ext = None, tau_ext = None))]
    fn derivative<'py>(
        &mut self,
        py: Python<'py>,
        u: Vec<f64>,
        f_ext: Option<Vec<f64>>,
        tau_ext: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let input = input_of(&u)?;
        let loads = loads_of(f_ext, tau_ext)?;
        let d = self
            .plant
            .derivative(self.t, &self.state, &input, &loads.force, &loads.torque)
            .map_err(to_py)?;
        Ok(d.as_slice().to_vec().into_pyarray(py))
    }

    /// State `[X, V, q(w,x,y,z), Ω]` (13,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        state_array(py, &self.state)
    }

    /// Time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.t
    }

    /// ZYX Euler angles, rad.
    #[getter]
    fn euler<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.state.euler())
    }

    /// Total mass now, kg.
    #[getter]
    fn mass(&mut self) -> f64 {
        let held = self.plant.payload_held(self.t);
        self.plant.mass_properties(self.t, held).mass
    }

    /// CoG offset from O now, m (body frame).
    #[getter]
    fn cog<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let held = self.plant.payload_held(self.t);
        arr3(py, &self.plant.mass_properties(self.t, held).cog)
    }

    /// Linear momentum (N·s, W) and angular momentum about the CoG (N·m·s, W).
    fn momentum<'py>(
        &mut self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (p, l) = self.plant.momentum(self.t, &self.state);
        (arr3(py, &p), arr3(py, &l))
    }
}

fn input_of(u: &[f64]) -> PyResult<Input> {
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

fn loads_of(f_ext: Option<Vec<f64>>, tau_ext: Option<Vec<f64>>) -> PyResult<HeldLoads> {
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

// ---------------------------------------------------------------- simulate

fn log_to_dict<'py>(py: Python<'py>, log: Log) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = log.len();
    let summary = Summary::of(&log);
    let Log {
        t,
        x,
        x_ref,
        v,
        v_ref,
        q,
        euler,
        euler_ref,
        omega,
        thrust,
        torque,
        f_ext,
        tau_ext,
        f_hat,
        delta_hat,
        cog,
        mass,
        inner_t,
        inner_input,
        inner_saturated,
    } = log;
    let put = |name: &str, data: Vec<f64>, width: usize| -> PyResult<()> {
        let rows = data.len() / width;
        let arr = data.into_pyarray(py);
        if width == 1 {
            d.set_item(name, arr)
        } else {
            d.set_item(name, arr.reshape([rows, width])?)
        }
    };
    put("t", t, 1)?;
    put("x", x, 3)?;
    put("x_ref", x_ref, 3)?;
    put("v", v, 3)?;
    put("v_ref", v_ref, 3)?;
    put("q", q, 4)?;
    put("euler", euler, 3)?;
    put("euler_ref", euler_ref, 3)?;
    put("omega", omega, 3)?;
    put("thrust", thrust, 1)?;
    put("torque", torque, 3)?;
    put("f_ext", f_ext, 3)?;
    put("tau_ext", tau_ext, 3)?;
    put("f_hat", f_hat, 3)?;
    put("delta_hat", delta_hat, 3)?;
    put("cog", cog, 3)?;
    put("mass", mass, 1)?;
    put("inner_t", inner_t, 1)?;
    put("inner_input", inner_input, 4)?;
    put("inner_saturated", inner_saturated, 1)?;
    d.set_item("summary", summary_dict(py, &summary)?)?;
    d.set_item("rows", n)?;
    Ok(d)
}

fn summary_dict<'py>(py: Python<'py>, summary: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let s = PyDict::new(py);
    s.set_item("position_rmse", summary.position_rmse.to_vec())?;
    s.set_item("position_max", summary.position_max.to_vec())?;
    s.set_item("attitude_rmse", summary.attitude_rmse.to_vec())?;
    s.set_item("attitude_max", summary.attitude_max.to_vec())?;
    s.set_item("position_settling", summary.position_settling)?;
    s.set_item("thrust_rms", summary.thrust_rms)?;
    s.set_item("torque_rms", summary.torque_rms.to_vec())?;
    s.set_item("estimate_rmse", summary.estimate_rmse.to_vec())?;
    s.set_item("estimate_settling", summary.estimate_settling)?;
    Ok(s)
}

/// Runs a scenario. `controller`: None (the scenario's own), a `NativeController`
/// (its configuration runs natively), or any object with `outer`/`inner` methods.
/// Returns a dict of numpy columns plus `summary`.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, record_inputs = false))]
fn simulate<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    controller: Option<&Bound<'py, PyAny>>,
    record_inputs: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = SimOptions {
        record_inputs,
        ..Default::default()
    };
    let mut sc = scenario.inner.clone();
    let log = match controller {
        None => py
            .detach(|| sim::simulate_opts(&sc, &opts))
            .map_err(to_py)?,
        Some(obj) => {
            if let Ok(native) = obj.cast::<PyNativeController>() {
                sc.controller = native.borrow().config.clone();
                py.detach(|| sim::simulate_opts(&sc, &opts))
                    .map_err(to_py)?
            } else {
                for m in ["outer", "inner"] {
                    if !obj.hasattr(m)? {
                        return Err(ControllerError::new_err(format!(
                            "controller object {} has no `{m}` method (needs outer(t, state, ref, dt) and inner(t, state, dt))",
                            obj.repr()?
                        )));
                    }
                }
                let name = obj.get_type().name()?.to_string();
                let mut pc = PyController {
                    obj: obj.clone().unbind(),
                    name,
                    error: None,
                };
                let r = py.detach(|| sim::simulate_with(&sc, &mut pc, &opts));
                match r {
                    Ok(log) => log,
                    Err(e) => {
                        let err = to_py(e);
                        if let Some(cause) = pc.error.take() {
                            err.set_cause(py, Some(cause));
                        }
                        return Err(err);
                    }
                }
            }
        }
    };
    log_to_dict(py, log)
}

/// Runs scenarios in parallel in Rust (rayon, GIL released); `workers` threads
/// (default: all cores). Returns a list of dicts as `simulate` does; raises the first
/// error (naming the scenario index), or with `return_errors` puts the exception object
/// in that item's place. With `summary_only` each dict holds only `summary` and `rows`.
#[pyfunction]
#[pyo3(signature = (scenarios, workers = None, return_errors = false, summary_only = false))]
fn run_batch<'py>(
    py: Python<'py>,
    scenarios: Vec<PyScenario>,
    workers: Option<usize>,
    return_errors: bool,
    summary_only: bool,
) -> PyResult<Bound<'py, PyList>> {
    if workers == Some(0) {
        return Err(PyValueError::new_err(
            "workers must be >= 1 (or None for all cores)",
        ));
    }
    let scs: Vec<Scenario> = scenarios.into_iter().map(|s| s.inner).collect();
    let results = py.detach(|| -> Result<Vec<uamkit_core::Result<Log>>, String> {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(w) = workers {
            b = b.num_threads(w);
        }
        let pool = b.build().map_err(|e| e.to_string())?;
        Ok(pool.install(|| sim::run_batch(&scs)))
    });
    let results = results.map_err(PyException::new_err)?;
    let out = PyList::empty(py);
    for (i, r) in results.into_iter().enumerate() {
        match r {
            Ok(log) if summary_only => {
                let d = PyDict::new(py);
                d.set_item("summary", summary_dict(py, &Summary::of(&log))?)?;
                d.set_item("rows", log.len())?;
                out.append(d)?;
            }
            Ok(log) => out.append(log_to_dict(py, log)?)?,
            Err(e) => {
                let err = to_py(e);
                let msg = format!("scenario #{i}: {}", err.value(py));
                let err = PyErr::from_type(err.get_type(py), msg);
                if return_errors {
                    out.append(err.value(py))?;
                } else {
                    return Err(err);
                }
            }
        }
    }
    Ok(out)
}

/// ZYX Euler angles `[φ, θ, ψ]` (rad) of a quaternion `[w, x, y, z]`.
#[pyfunction]
fn euler_from_quat<'py>(py: Python<'py>, q: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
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
#[pyfunction]
fn quat_from_euler_py<'py>(
    py: Python<'py>,
    euler: Vec<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = quat_from_euler(&vec3_of("euler", &euler)?);
    let c = q.quaternion();
    Ok(vec![c.w, c.i, c.j, c.k].into_pyarray(py))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("UamkitError", py.get_type::<UamkitError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("DivergenceError", py.get_type::<DivergenceError>())?;
    m.add("ControllerError", py.get_type::<ControllerError>())?;
    m.add("NumericalError", py.get_type::<NumericalError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRefPoint>()?;
    m.add_class::<PyNativeController>()?;
    m.add_class::<PyPlant>()?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(controller_names, m)?)?;
    m.add_function(wrap_pyfunction!(reference, m)?)?;
    m.add_function(wrap_pyfunction!(arm_points, m)?)?;
    m.add_function(wrap_pyfunction!(to_toml_literal, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(euler_from_quat, m)?)?;
    m.add("quat_from_euler", wrap_pyfunction!(quat_from_euler_py, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
