//! The plant for user-written loops (`Plant`), prescribed or torque-actuated arm.

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::math::Vec3;
use uamkit_core::plant::floating::FloatingState;
use uamkit_core::plant::{Plant, State, StateBounds};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{self, Clock, Stepper};

use crate::convert::{
    arr3, check_dt, floats, input_of, loads_of, override_values, real, state_array, state_of,
    vec3_arg,
};
use crate::errors::to_py;
use crate::scenario::PyScenario;

/// The UAM plant for user-written loops (SPEC §3, and §11 with `arm.actuation =
/// "torque"`: the `13 + 2n` state, joint torques as inputs). It steps through the core's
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

    /// The state as a Python array: `13` entries, or `13 + 2n` with an actuated arm.
    fn state_out<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match self.stepper.full_state() {
            Some(fs) => fs.to_vector().as_slice()[..fs.dimension()]
                .to_vec()
                .into_pyarray(py),
            None => state_array(py, self.stepper.state()),
        }
    }

    /// Sets the held joint torque command to `tau_joint` (N·m, one per joint), if given.
    /// With a prescribed arm only `None` is accepted.
    fn hold_joint_torques(&mut self, tau_joint: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let Some(v) = tau_joint else {
            return Ok(());
        };
        if !self.stepper.actuated() {
            return Err(PyValueError::new_err(
                "tau_joint is the joint torque input of a torque-actuated arm; this plant \
                 has arm.actuation = \"prescribed\" (expected tau_joint=None)",
            ));
        }
        let tau = floats("tau_joint", v)?;
        self.stepper.set_joint_command(&tau).map_err(to_py)
    }
}

/// Two arrays for Python (a pair of vectors).
type Arrays<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The base state of `v` (`13` entries) and, for a plant with `n > 0` actuated joints,
/// its joints: `13 + 2n` entries `[X, V, q, Ω, θ (n), θ̇ (n)]`.
fn state_with_joints(
    v: &[f64],
    n: usize,
    actuated: bool,
) -> PyResult<(State, Option<FloatingState>)> {
    if !actuated || v.len() == 13 {
        return Ok((state_of(v)?, None));
    }
    let want = 13 + 2 * n;
    if v.len() != want {
        return Err(PyValueError::new_err(format!(
            "state must have {want} entries [X(3), V(3), q(w,x,y,z), omega(3), theta({n}), \
             theta_dot({n})] (or 13 for the base alone), got {}",
            v.len()
        )));
    }
    let base = state_of(&v[..13])?;
    if let Some(k) = v[13..].iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "state must be finite, got {} at entry {}",
            v[13 + k],
            13 + k
        )));
    }
    let fs = FloatingState::new(&base, &v[13..13 + n], &v[13 + n..]).map_err(to_py)?;
    Ok((base, Some(fs)))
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
    /// and the time `t` (s); forgets any held ideal attitude. With a torque-actuated arm
    /// the state may have `13 + 2n` entries `[…, θ (n), θ̇ (n)]` (rad, rad/s); with 13 the
    /// joints restart from the reference at the scenario's start. The joint torque
    /// command is zero.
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
        let (n, actuated) = (self.stepper.joint_count(), self.stepper.actuated());
        let (s, joints) = match state {
            Some(v) => state_with_joints(&floats("state", v)?, n, actuated)?,
            None => (State::default(), None),
        };
        self.stepper.reset(s);
        if let Some(fs) = joints {
            self.stepper.set_full_state(fs, t).map_err(to_py)?;
        }
        self.clock = Clock::new(t);
        Ok(())
    }

    /// Advances by `dt` s with `u = [f, τx, τy, τz]` (N, N·m, body) and external force
    /// `f_ext` (N, world) / moment `tau_ext` (N·m, body) held: one RK4 step, split at
    /// `t_grasp`. In ideal-attitude mode, `attitude` (ZYX Euler angles `Φ_r`, rad) sets
    /// the attitude with `Ω = 0` and is held until the next one, exactly as the closed
    /// loop does at each outer tick. With a torque-actuated arm, `tau_joint` is the joint
    /// torque command `τ_cmd` (N·m, one per joint), held from this step until the next one
    /// given (zero after `reset`) and limited by the drives (`clamp(τ_cmd, ±τ_max)`).
    /// Returns the new state (13, or `13 + 2n` with an actuated arm).
    #[pyo3(signature = (u, dt, f_ext = None, tau_ext = None, attitude = None, tau_joint = None))]
    #[allow(clippy::too_many_arguments)] // the Python signature: every input a keyword
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        tau_ext: Option<&Bound<'py, PyAny>>,
        attitude: Option<&Bound<'py, PyAny>>,
        tau_joint: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dt = real("dt", dt)?;
        check_dt(dt)?;
        let input = input_of(u)?;
        let mut loads = loads_of(f_ext, tau_ext)?;
        self.hold_joint_torques(tau_joint)?;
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
        Ok(self.state_out(py))
    }

    /// The state derivative at the current time and state for the inputs `u`, `f_ext`,
    /// `tau_ext` (as in [`PyPlant::step`]): (13,), or with a torque-actuated arm
    /// `[V, V̇, q̇, Ω̇, θ̇, θ̈]` (`13 + 2n`,) for the joint torque command `tau_joint`
    /// (N·m, one per joint; default: the held command). The held command is unchanged.
    #[pyo3(signature = (u, f_ext = None, tau_ext = None, tau_joint = None))]
    fn derivative<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        tau_ext: Option<&Bound<'py, PyAny>>,
        tau_joint: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let input = input_of(u)?;
        let mut loads = loads_of(f_ext, tau_ext)?;
        let held = self.stepper.joint_command().to_vec();
        self.hold_joint_torques(tau_joint)?;
        let (t, s) = (self.clock.now(), *self.stepper.state());
        if self.stepper.actuated() {
            let dim = 13 + 2 * self.stepper.joint_count();
            let d = self.stepper.full_derivative(t, &input, &mut loads);
            self.stepper.set_joint_command(&held).map_err(to_py)?;
            return Ok(d.map_err(to_py)?.as_slice()[..dim]
                .to_vec()
                .into_pyarray(py));
        }
        let d = self
            .plant()
            .derivative(t, &s, &input, &loads.force, &loads.torque)
            .map_err(to_py)?;
        Ok(d.as_slice().to_vec().into_pyarray(py))
    }

    /// State `[X, V, q(w,x,y,z), Ω]` (13,), or `[…, θ (n), θ̇ (n)]` (`13 + 2n`,) with a
    /// torque-actuated arm.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.state_out(py)
    }

    /// Number of torque-actuated joints `n` (0 with a prescribed arm).
    #[getter]
    fn joints(&self) -> usize {
        self.stepper.joint_count()
    }

    /// The held joint torque command `τ_cmd` and the applied torques
    /// `clamp(τ_cmd, ±τ_max)`, N·m, `(n,)` each (empty with a prescribed arm).
    fn joint_torques<'py>(&self, py: Python<'py>) -> Arrays<'py> {
        (
            self.stepper.joint_command().to_vec().into_pyarray(py),
            self.stepper.joint_torque().to_vec().into_pyarray(py),
        )
    }

    /// The mass matrix `M` (`(6+n, 6+n)`, kg, kg·m, kg·m² by block) of the actuated
    /// plant at the current state, for the velocities `ν = (V (W), Ω (B), θ̇)`, armature
    /// included (SPEC §11). Errors with a prescribed arm.
    fn mass_matrix<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = self.clock.now();
        let m = self.stepper.mass_matrix(t).map_err(to_py)?;
        let dof = 6 + self.stepper.joint_count();
        let rows: Vec<Vec<f64>> = m[..dof].iter().map(|r| r[..dof].to_vec()).collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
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

    /// CoG offset from O now, m (body frame; with a torque-actuated arm at the joint
    /// angles of the state).
    #[getter]
    fn cog<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self.clock.now();
        if self.stepper.actuated() {
            let m = self.stepper.full_momentum(t).map_err(to_py)?;
            let s = self.stepper.state();
            return Ok(arr3(py, &(s.q.inverse() * (m.cog - s.x))));
        }
        let held = self.plant().payload_held(t);
        let cog: Vec3 = self.plant().mass_properties(t, held).cog;
        Ok(arr3(py, &cog))
    }

    /// Linear momentum (N·s, W) and angular momentum about the CoG (N·m·s, W); with a
    /// torque-actuated arm those of the bodies at the `13 + 2n` state.
    fn momentum<'py>(&mut self, py: Python<'py>) -> PyResult<Arrays<'py>> {
        let (t, s) = (self.clock.now(), *self.stepper.state());
        if self.stepper.actuated() {
            let m = self.stepper.full_momentum(t).map_err(to_py)?;
            return Ok((arr3(py, &m.linear), arr3(py, &m.about(&m.cog))));
        }
        let (p, l) = self.plant().momentum(t, &s);
        Ok((arr3(py, &p), arr3(py, &l)))
    }
}
