//! The plant for user-written loops (`Plant`).

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::plant::{Plant, State};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim;
use uamkit_core::Error;

use crate::convert::{arr3, check_dt, input_of, loads_of, state_array, state_of, toml_literal};
use crate::errors::to_py;
use crate::scenario::PyScenario;

/// The UAM plant for user-written loops (SPEC §3).
#[pyclass(module = "uamkit._core", name = "Plant")]
pub(crate) struct PyPlant {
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
            return Err(to_py(Error::divergence(
                t1,
                name,
                value,
                bound,
                s.to_vector().into(),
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
