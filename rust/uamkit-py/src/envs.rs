//! The batch of vehicles behind `uamkit.envs` (`Fleet`): the core's
//! [`uamkit_core::sim::fleet::Fleet`], stepped in one call with the GIL released, the
//! results written into the caller's numpy arrays.

use numpy::{
    PyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use uamkit_core::control::Measured;
use uamkit_core::math::Vec3;
use uamkit_core::nalgebra::{Quaternion, UnitQuaternion};
use uamkit_core::plant::StateBounds;
use uamkit_core::sim::fleet::{ActionKind, Command, Fleet, FleetSpec, Weights, ACTION_DIM};

use crate::convert::{state_array, state_of, vec3_arg};
use crate::errors::to_py;
use crate::scenario::PyScenario;

/// `N` vehicles of one scenario with one task (docs/envs.md). `step` advances every
/// running vehicle by one control step in one call into Rust (GIL released, vehicles
/// spread over threads) and writes observations, rewards and flags into the given
/// arrays; `reset` starts one vehicle's episode.
#[pyclass(module = "uamkit._core", name = "Fleet")]
pub(crate) struct PyFleet {
    fleet: Fleet,
}

/// A contiguous writable slice of `a`, or an error naming `name`.
fn slice_mut<'a, T: numpy::Element>(
    name: &str,
    a: &'a mut PyReadwriteArray1<'_, T>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a C-contiguous numpy array")))
}

/// The measurement at time `t` (s) of the closed loop's 13-vector `[X, V, q(w,x,y,z), Ω]`
/// as the controllers see it (`q` taken as it is, not normalised again: the loop's own
/// unit quaternion), or an error naming `state`.
fn measured_of(t: f64, v: &[f64]) -> PyResult<Measured> {
    state_of(v)?;
    let q = UnitQuaternion::new_unchecked(Quaternion::new(v[6], v[7], v[8], v[9]));
    Ok(Measured::new(
        t,
        Vec3::new(v[0], v[1], v[2]),
        Vec3::new(v[3], v[4], v[5]),
        q,
        Vec3::new(v[10], v[11], v[12]),
    ))
}

#[pymethods]
impl PyFleet {
    /// `num_envs` vehicles of `scenario` for the task given by the keywords (validated:
    /// errors name `task.<field>`, the value and the accepted range).
    #[new]
    #[pyo3(signature = (
        scenario, num_envs, *, action, control_dt, duration, target, target_yaw,
        torque_max, rate_max, bounds, max_distance, max_tilt, weights
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &PyScenario,
        num_envs: usize,
        action: &str,
        control_dt: f64,
        duration: f64,
        target: Option<[f64; 3]>,
        target_yaw: f64,
        torque_max: [f64; 3],
        rate_max: [f64; 3],
        bounds: [f64; 3],
        max_distance: f64,
        max_tilt: f64,
        weights: [f64; 6],
    ) -> PyResult<Self> {
        let spec = FleetSpec {
            action: ActionKind::from_name("task.action", action).map_err(to_py)?,
            control_dt,
            duration,
            target: target.map(|p| (p, target_yaw)),
            torque_max,
            rate_max,
            bounds: StateBounds {
                position: bounds[0],
                velocity: bounds[1],
                rate: bounds[2],
            },
            max_distance,
            max_tilt,
            weights: Weights {
                alive: weights[0],
                position: weights[1],
                velocity: weights[2],
                tilt: weights[3],
                rate: weights[4],
                action: weights[5],
            },
        };
        let fleet = Fleet::new(&scenario.inner, spec, num_envs).map_err(to_py)?;
        Ok(PyFleet { fleet })
    }

    /// Number of vehicles.
    #[getter]
    fn num_envs(&self) -> usize {
        self.fleet.len()
    }

    /// Values per observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.fleet.obs_dim()
    }

    /// Control steps per episode.
    #[getter]
    fn max_steps(&self) -> u64 {
        self.fleet.spec().steps()
    }

    /// The scenario's initial state `[X, V, q(w,x,y,z), Ω]` (13,).
    #[getter]
    fn initial_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        state_array(py, &self.fleet.initial())
    }

    /// The true state of vehicle `i` (13,).
    fn state<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(state_array(py, &self.fleet.state(i).map_err(to_py)?))
    }

    /// The time of vehicle `i`, s.
    fn time(&self, i: usize) -> PyResult<f64> {
        self.fleet.time(i).map_err(to_py)
    }

    /// Whether vehicle `i` ended its episode (or never started one).
    fn done(&self, i: usize) -> PyResult<bool> {
        self.fleet.done(i).map_err(to_py)
    }

    /// `m g` of vehicle `i`'s nominal total mass, N (the thrust of `a₀ = 0`).
    fn hover_thrust(&self, i: usize) -> PyResult<f64> {
        self.fleet.hover_thrust(i).map_err(to_py)
    }

    /// Starts vehicle `i`'s episode and writes its observation into `obs` (obs_dim,):
    /// `scenario` of the same structure (default: the fleet's), initial `state` (13,;
    /// default: the scenario's), `seed` of the sensors and turbulence (default: the
    /// scenario's).
    #[pyo3(signature = (i, obs, scenario = None, state = None, seed = None))]
    fn reset(
        &mut self,
        i: usize,
        mut obs: PyReadwriteArray1<'_, f64>,
        scenario: Option<&PyScenario>,
        state: Option<Vec<f64>>,
        seed: Option<u64>,
    ) -> PyResult<()> {
        let initial = state.as_deref().map(state_of).transpose()?;
        let out = slice_mut("obs", &mut obs)?;
        self.fleet
            .reset(i, scenario.map(|s| &s.inner), initial, seed, out)
            .map_err(to_py)
    }

    /// Writes the observation of vehicle `i` for the measured state `state` (13,) at
    /// time `t` (s) into `obs` (obs_dim,): the rule of `step`, for a policy run as a
    /// controller.
    fn observe(
        &self,
        i: usize,
        t: f64,
        state: Vec<f64>,
        mut obs: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t must be finite, got {t}")));
        }
        let m = measured_of(t, &state)?;
        let out = slice_mut("obs", &mut obs)?;
        self.fleet.observe(i, &m, out).map_err(to_py)
    }

    /// What `action` (4 finite values, clipped to [-1, 1]) commands vehicle `i`:
    /// `("input", thrust N, torque (3,) N·m B)` or `("rates", thrust N, set points (3,)
    /// rad/s B)` (the rule of `step`).
    fn command(&self, i: usize, action: Vec<f64>) -> PyResult<(&'static str, f64, [f64; 3])> {
        Ok(match self.fleet.command(i, &action).map_err(to_py)? {
            Command::Input(u) => ("input", u.thrust, u.torque.into()),
            Command::Rates { thrust, rates } => ("rates", thrust, rates.into()),
        })
    }

    /// One inner step of vehicle `i`'s rate loop (the `rates` action's): the torque
    /// (3,) N·m, B, for the set points `rates` and the measured body rates `omega`
    /// (rad/s, B).
    fn rate_torque(
        &mut self,
        i: usize,
        rates: &Bound<'_, PyAny>,
        omega: &Bound<'_, PyAny>,
    ) -> PyResult<[f64; 3]> {
        let sp = vec3_arg("rates", rates)?;
        let w = vec3_arg("omega", omega)?;
        Ok(self.fleet.rate_torque(i, &sp, &w).map_err(to_py)?.into())
    }

    /// One control step of every running vehicle: `actions` (num_envs, 4) float64; the
    /// results go into `obs` (num_envs, obs_dim) float64, `reward` (num_envs,) float64,
    /// `terminated` and `truncated` (num_envs,) bool, all C-contiguous. Vehicles that
    /// ended are skipped (their slots are left as they were).
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f64>,
        mut obs: PyReadwriteArray2<'_, f64>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<()> {
        let n = self.fleet.len();
        if actions.shape() != [n, ACTION_DIM] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {ACTION_DIM}), got {:?}",
                actions.shape()
            )));
        }
        let a = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("actions must be a C-contiguous numpy array"))?;
        let o = obs
            .as_slice_mut()
            .map_err(|_| PyValueError::new_err("obs must be a C-contiguous numpy array"))?;
        let r = slice_mut("reward", &mut reward)?;
        let te = slice_mut("terminated", &mut terminated)?;
        let tr = slice_mut("truncated", &mut truncated)?;
        let fleet = &mut self.fleet;
        py.detach(|| fleet.step(a, o, r, te, tr)).map_err(to_py)
    }
}
