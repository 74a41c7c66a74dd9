//! The plant for user-written loops (`Plant`).

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::math::Vec3;
use uamkit_core::plant::{Plant, State, StateBounds};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{self, Clock, Stepper};

use crate::convert::{
    arr3, check_dt, floats, input_of, loads_of, override_values, real, state_array, state_of,
    vec3_arg,
};
use crate::errors::to_py;
use crate::scenario::PyScenario;

/// The UAM plant for user-written loops (SPEC §3). It steps through the core's
/// [`Stepper`], so splits at the grasp, ideal attitude and the divergence check are the
/// closed loop's own; its time comes from an integer step counter ([`Clock`]).
#[pyclass(module = "uamkit._core", name = "Plant")]
pub(crate) struct PyPlant {
    stepper: Stepper,
    clock: Clock,
}

impl PyPlant {
    fn plant(&mut self) -> &mut Plant {
        self.stepper.plant_mut()
    }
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
            let values = override_values(p.iter(), |k| k.replace("__", "."))?;
            sc = sc.with_override_values(None, &values).map_err(to_py)?;
        }
        let setup = sim::Setup::new(&sc).map_err(to_py)?;
        let stepper = Stepper::new(
            setup.plant,
            setup.initial,
            Vec::new(),
            0.0,
            f64::INFINITY,
            StateBounds::default(),
        )
        .map_err(to_py)?;
        Ok(PyPlant {
            stepper,
            clock: Clock::new(0.0),
        })
    }

    /// Sets the state `[X, V, q(w,x,y,z), Ω]` (default: at rest, level, at the origin)
    /// and the time `t` (s); forgets any held ideal attitude.
    #[pyo3(signature = (state = None, t = None))]
    fn reset(
        &mut self,
        state: Option<&Bound<'_, PyAny>>,
        t: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let t = t.map_or(Ok(0.0), |t| real("t", t))?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "t must be a finite time >= 0 s, got {t}"
            )));
        }
        let s = match state {
            Some(v) => state_of(&floats("state", v)?)?,
            None => State::default(),
        };
        self.stepper.reset(s);
        self.clock = Clock::new(t);
        Ok(())
    }

    /// Advances by `dt` s with `u = [f, τx, τy, τz]` (N, N·m, body) and external force
    /// `f_ext` (N, world) / moment `tau_ext` (N·m, body) held: one RK4 step, split at
    /// `t_grasp`. In ideal-attitude mode, `attitude` (ZYX Euler angles `Φ_r`, rad) sets
    /// the attitude with `Ω = 0` and is held until the next one, exactly as the closed
    /// loop does at each outer tick. Returns the new state.
    #[pyo3(signature = (u, dt, f_ext = None, tau_ext = None, attitude = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        tau_ext: Option<&Bound<'py, PyAny>>,
        attitude: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dt = real("dt", dt)?;
        check_dt(dt)?;
        let input = input_of(u)?;
        let mut loads = loads_of(f_ext, tau_ext)?;
        if let Some(a) = attitude {
            let a = vec3_arg("attitude", a)?;
            if !self.stepper.ideal_attitude() {
                return Err(PyValueError::new_err(format!(
                    "attitude {a:?} is the ideal-attitude reference; this plant has \
                     plant.ideal_attitude = false (expected attitude=None)"
                )));
            }
            self.stepper.hold_attitude(&a);
        }
        let (t0, t1) = (self.clock.now(), self.clock.peek(dt));
        let stepper = &mut self.stepper;
        py.detach(|| stepper.step(t0, t1, &input, &mut loads))
            .map_err(to_py)?;
        self.clock.advance(dt);
        Ok(state_array(py, self.stepper.state()))
    }

    /// The state derivative (13,) at the current time and state for held inputs.
    #[pyo3(signature = (u, f_ext = None, tau_ext = None))]
    fn derivative<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        tau_ext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let input = input_of(u)?;
        let loads = loads_of(f_ext, tau_ext)?;
        let (t, s) = (self.clock.now(), *self.stepper.state());
        let d = self
            .plant()
            .derivative(t, &s, &input, &loads.force, &loads.torque)
            .map_err(to_py)?;
        Ok(d.as_slice().to_vec().into_pyarray(py))
    }

    /// State `[X, V, q(w,x,y,z), Ω]` (13,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        state_array(py, self.stepper.state())
    }

    /// Time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.clock.now()
    }

    /// Whether the plant is in ideal-attitude mode (`plant.ideal_attitude`).
    #[getter]
    fn ideal_attitude(&self) -> bool {
        self.stepper.ideal_attitude()
    }

    /// ZYX Euler angles, rad.
    #[getter]
    fn euler<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.stepper.state().euler())
    }

    /// Total mass now, kg.
    #[getter]
    fn mass(&mut self) -> f64 {
        let t = self.clock.now();
        let held = self.plant().payload_held(t);
        self.plant().mass_properties(t, held).mass
    }

    /// CoG offset from O now, m (body frame).
    #[getter]
    fn cog<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t = self.clock.now();
        let held = self.plant().payload_held(t);
        let cog: Vec3 = self.plant().mass_properties(t, held).cog;
        arr3(py, &cog)
    }

    /// Linear momentum (N·s, W) and angular momentum about the CoG (N·m·s, W).
    fn momentum<'py>(
        &mut self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (t, s) = (self.clock.now(), *self.stepper.state());
        let (p, l) = self.plant().momentum(t, &s);
        (arr3(py, &p), arr3(py, &l))
    }
}
