//! The models behind the FMI functions: the plant (RK4 sub-steps of a communication
//! step), the controllers (outer/inner updates at their own rates) and the trivial
//! model (exact first-order lags, the per-step cost floor), all reading their
//! parameters and inputs from, and writing their outputs to, the instance's value
//! array laid out by [`crate::vars`].

use nalgebra::{Quaternion, UnitQuaternion};
use uamkit_core::arm::{ArmConfig, DhRow, JointTrajectoryConfig, Mount};
use uamkit_core::control::{
    Baseline, BaselineGains, Controller, Measured, Nominal, Pid, PidGains, Proposed, ProposedGains,
    Se3, Se3Gains,
};
use uamkit_core::math::{euler_from_quat, quat_from_euler, Vec3};
use uamkit_core::plant::{
    ActuatorConfig, Actuators, HeldLoads, Input, Payload, Plant, PlantConfig, RotorConfig, State,
    StateBounds, ThrustLine,
};
use uamkit_core::sim::{self, Stepper, SubSteps, Ticks};
use uamkit_core::trajectory::RefPoint;
use uamkit_core::Error;

use crate::vars::ModelKind;

/// Why a step stopped early: the last good time and the reason (logged).
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Time up to which the step succeeded, s.
    pub t_ok: f64,
    /// Human-readable reason.
    pub reason: String,
}

fn v3(values: &[f64], at: usize) -> Vec3 {
    Vec3::new(values[at], values[at + 1], values[at + 2])
}

fn a3(values: &[f64], at: usize) -> [f64; 3] {
    [values[at], values[at + 1], values[at + 2]]
}

fn put3(values: &mut [f64], at: usize, v: &Vec3) {
    values[at..at + 3].copy_from_slice(v.as_slice());
}

fn positive(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "invalid value for `{name}`: {v} (expected a finite number > 0)"
        ))
    }
}

fn finite(name: &str, v: &[f64]) -> Result<(), String> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(format!(
                "invalid value for `{name}[{}]`: {x} (expected a finite number)",
                i + 1
            ));
        }
    }
    Ok(())
}

/// The FMU variable name of a state component as the core names it (`omega[0]` is
/// `omega[1]`; the core names quaternion parts `q[w|x|y|z]`, the FMU `q[1..4]`).
pub fn fmu_state_name(core: &str) -> String {
    let Some((base, rest)) = core.split_once('[') else {
        return core.to_string();
    };
    let idx = rest.trim_end_matches(']');
    let n = match (base, idx) {
        ("q", "w") => 1,
        ("q", "x") => 2,
        ("q", "y") => 3,
        ("q", "z") => 4,
        (_, i) => match i.parse::<usize>() {
            Ok(i) => i + 1,
            Err(_) => return core.to_string(),
        },
    };
    format!("{base}[{n}]")
}

/// Value layout of the plant model (first value reference of each group).
#[derive(Debug, Clone, Copy)]
pub struct PlantLayout {
    f: usize,
    tau: usize,
    rotor: usize,
    f_ext: usize,
    tau_ext: usize,
    x: usize,
    v: usize,
    q: usize,
    euler: usize,
    omega: usize,
    cog: usize,
    mass: usize,
    body_mass: usize,
    j_b: usize,
    gravity: usize,
    link_mass: usize,
    dh_alpha: usize,
    dh_a: usize,
    dh_d: usize,
    dh_theta: usize,
    mount_translation: usize,
    mount_rpy: usize,
    joint_trajectory: usize,
    joint_angle: usize,
    payload_mass: usize,
    t_grasp: usize,
    thrust_line: usize,
    actuators: usize,
    rotor_arm_length: usize,
    rotor_yaw_coefficient: usize,
    rotor_thrust_min: usize,
    rotor_thrust_max: usize,
    internal_step: usize,
    x0: usize,
    v0: usize,
    euler0: usize,
    omega0: usize,
    bound_position: usize,
    bound_velocity: usize,
    bound_rate: usize,
}

impl PlantLayout {
    /// The layout from the plant table.
    pub fn new() -> Self {
        let t = ModelKind::Plant.table();
        PlantLayout {
            f: t.vr("f"),
            tau: t.vr("tau"),
            rotor: t.vr("rotor"),
            f_ext: t.vr("F_ext"),
            tau_ext: t.vr("tau_ext"),
            x: t.vr("X"),
            v: t.vr("V"),
            q: t.vr("q"),
            euler: t.vr("euler"),
            omega: t.vr("omega"),
            cog: t.vr("cog"),
            mass: t.vr("mass"),
            body_mass: t.vr("body_mass"),
            j_b: t.vr("J_b"),
            gravity: t.vr("gravity"),
            link_mass: t.vr("link_mass"),
            dh_alpha: t.vr("dh_alpha"),
            dh_a: t.vr("dh_a"),
            dh_d: t.vr("dh_d"),
            dh_theta: t.vr("dh_theta"),
            mount_translation: t.vr("mount_translation"),
            mount_rpy: t.vr("mount_rpy"),
            joint_trajectory: t.vr("joint_trajectory"),
            joint_angle: t.vr("joint_angle"),
            payload_mass: t.vr("payload_mass"),
            t_grasp: t.vr("t_grasp"),
            thrust_line: t.vr("thrust_line"),
            actuators: t.vr("actuators"),
            rotor_arm_length: t.vr("rotor_arm_length"),
            rotor_yaw_coefficient: t.vr("rotor_yaw_coefficient"),
            rotor_thrust_min: t.vr("rotor_thrust_min"),
            rotor_thrust_max: t.vr("rotor_thrust_max"),
            internal_step: t.vr("internal_step"),
            x0: t.vr("X0"),
            v0: t.vr("V0"),
            euler0: t.vr("euler0"),
            omega0: t.vr("omega0"),
            bound_position: t.vr("bound_position"),
            bound_velocity: t.vr("bound_velocity"),
            bound_rate: t.vr("bound_rate"),
        }
    }
}

impl Default for PlantLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// The plant while stepping.
#[derive(Debug, Clone)]
pub struct PlantRun {
    lay: PlantLayout,
    /// The plant, its state and the core's stepping rules (event splits, divergence).
    stepper: Stepper,
    /// Rotor mode: the mixer and the thrust limits.
    rotors: Option<(Actuators, f64, f64)>,
    h: f64,
}

impl PlantRun {
    /// Builds the plant from the parameters in `values` (validating them).
    pub fn new(values: &[f64]) -> Result<PlantRun, String> {
        let l = PlantLayout::new();
        let val = |i: usize| values[i];
        let rotor_mode = val(l.actuators) == 2.0;
        let actuators = if rotor_mode {
            ActuatorConfig::Rotors(RotorConfig {
                arm_length: val(l.rotor_arm_length),
                thrust_min: val(l.rotor_thrust_min),
                thrust_max: val(l.rotor_thrust_max),
                yaw_coefficient: val(l.rotor_yaw_coefficient),
                time_constant: 0.0,
            })
        } else {
            ActuatorConfig::Ideal
        };
        let config = PlantConfig {
            body_mass: val(l.body_mass),
            body_inertia: a3(values, l.j_b),
            gravity: val(l.gravity),
            thrust_line: if val(l.thrust_line) == 2.0 {
                ThrustLine::AtBodyOrigin
            } else {
                ThrustLine::ThroughCog
            },
            ideal_attitude: false,
            actuators,
        };
        let dh = (0..4)
            .map(|j| DhRow {
                alpha: val(l.dh_alpha + j),
                a: val(l.dh_a + j),
                d: val(l.dh_d + j),
                theta: val(l.dh_theta + j),
                joint: j < 3,
            })
            .collect();
        let joints = if val(l.joint_trajectory) == 2.0 {
            JointTrajectoryConfig::Fixed {
                angles: a3(values, l.joint_angle).to_vec(),
            }
        } else {
            JointTrajectoryConfig::Paper
        };
        let arm = ArmConfig {
            dh,
            mount: Mount {
                translation: a3(values, l.mount_translation),
                rpy: a3(values, l.mount_rpy),
            },
            link_masses: a3(values, l.link_mass).to_vec(),
            joints,
        };
        let payload = Payload {
            mass: val(l.payload_mass),
            t_grasp: val(l.t_grasp),
        };
        let plant = Plant::new(&config, &arm, &payload).map_err(|e| e.to_string())?;
        let rotors = if rotor_mode {
            let a = Actuators::new(&actuators).map_err(|e| e.to_string())?;
            Some((a, val(l.rotor_thrust_min), val(l.rotor_thrust_max)))
        } else {
            None
        };
        let h = positive("internal_step", val(l.internal_step))?;
        if h > 0.1 {
            return Err(format!(
                "invalid value for `internal_step`: {h} (expected a step in (0, 0.1] s)"
            ));
        }
        let bounds = StateBounds {
            position: positive("bound_position", val(l.bound_position))?,
            velocity: positive("bound_velocity", val(l.bound_velocity))?,
            rate: positive("bound_rate", val(l.bound_rate))?,
        };
        for (name, at) in [
            ("X0", l.x0),
            ("V0", l.v0),
            ("euler0", l.euler0),
            ("omega0", l.omega0),
        ] {
            finite(name, &values[at..at + 3])?;
        }
        let state = State {
            x: v3(values, l.x0),
            v: v3(values, l.v0),
            q: quat_from_euler(&v3(values, l.euler0)),
            omega: v3(values, l.omega0),
        };
        let stepper = match Stepper::new(plant, state, Vec::new(), 0.0, f64::INFINITY, bounds) {
            Ok(s) => s,
            Err(Error::Divergence {
                variable,
                value,
                bound,
                ..
            }) => {
                let name = fmu_state_name(&variable);
                return Err(format!(
                    "the initial state is outside the divergence bounds: {name} = {value:e} (bound {bound:e})"
                ));
            }
            Err(e) => return Err(e.to_string()),
        };
        Ok(PlantRun {
            lay: l,
            stepper,
            rotors,
            h,
        })
    }

    /// The current state.
    pub fn state(&self) -> &State {
        self.stepper.state()
    }

    /// The internal RK4 step, s.
    pub fn internal_step(&self) -> f64 {
        self.h
    }

    /// Writes the outputs for time `t` into `values`.
    pub fn write_outputs(&mut self, t: f64, values: &mut [f64]) {
        let l = self.lay;
        let s = *self.stepper.state();
        put3(values, l.x, &s.x);
        put3(values, l.v, &s.v);
        let q = s.q.quaternion();
        values[l.q..l.q + 4].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        put3(values, l.euler, &s.euler());
        put3(values, l.omega, &s.omega);
        let plant = self.stepper.plant_mut();
        let held = plant.payload_held(t);
        let mp = plant.mass_properties(t, held);
        put3(values, l.cog, &mp.cog);
        values[l.mass] = mp.mass;
    }

    /// The input held over the step, from the input values.
    fn input(&self, values: &[f64]) -> Result<(Input, HeldLoads), String> {
        let l = self.lay;
        let check = |name: &str, at: usize, n: usize| -> Result<(), String> {
            for i in 0..n {
                let x = values[at + i];
                if !x.is_finite() {
                    let full = if n == 1 {
                        name.to_string()
                    } else {
                        format!("{name}[{}]", i + 1)
                    };
                    return Err(format!("input `{full}` is not finite ({x})"));
                }
            }
            Ok(())
        };
        check("F_ext", l.f_ext, 3)?;
        check("tau_ext", l.tau_ext, 3)?;
        let u = match &self.rotors {
            Some((mixer, lo, hi)) => {
                check("rotor", l.rotor, 4)?;
                let mut t = [0.0; 4];
                for i in 0..4 {
                    t[i] = values[l.rotor + i].clamp(*lo, *hi);
                }
                mixer.wrench_of(&t)
            }
            None => {
                check("f", l.f, 1)?;
                check("tau", l.tau, 3)?;
                Input {
                    thrust: values[l.f],
                    torque: v3(values, l.tau),
                }
            }
        };
        let loads = HeldLoads {
            force: v3(values, l.f_ext),
            torque: v3(values, l.tau_ext),
        };
        Ok((u, loads))
    }

    /// Integrates from `t0` over `step` s with the inputs in `values` held: RK4
    /// sub-steps of the internal step on the grid `t0 + k h`, the last one ending at
    /// `t0 + step` exactly (the core's [`SubSteps`]), each split at `t_grasp` by the
    /// core's [`Stepper`]. On failure the state is the last good one and `Stop::t_ok` its
    /// time.
    pub fn do_step(&mut self, t0: f64, step: f64, values: &[f64]) -> Result<(), Stop> {
        let (u, mut loads) = self
            .input(values)
            .map_err(|reason| Stop { t_ok: t0, reason })?;
        let grid = SubSteps::new(t0, t0 + step, self.h);
        for j in 0..grid.count() {
            let (t, next) = self.stepper.substep(&grid, j);
            match self.stepper.step(t, next, &u, &mut loads) {
                Ok(()) => {}
                Err(Error::Divergence {
                    variable,
                    value,
                    bound,
                    ..
                }) => {
                    let name = fmu_state_name(&variable);
                    return Err(Stop {
                        t_ok: t,
                        reason: format!(
                            "the state diverged in the sub-step from t = {t} s to {next} s: \
                             {name} = {value:e} (bound {bound:e}); stopped at t = {t} s"
                        ),
                    });
                }
                Err(e) => {
                    return Err(Stop {
                        t_ok: t,
                        reason: format!("the plant step from t = {t} s failed: {e}"),
                    })
                }
            }
        }
        Ok(())
    }

    /// The plant state as 13 numbers (for snapshots).
    pub fn state_vector(&self) -> [f64; 13] {
        let y = self.stepper.state().to_vector();
        let mut out = [0.0; 13];
        out.copy_from_slice(y.as_slice());
        out
    }

    /// Restores a state from [`PlantRun::state_vector`] (bit-exact: the quaternion is
    /// not renormalised).
    pub fn set_state_vector(&mut self, y: &[f64; 13]) {
        self.stepper.set_state(State {
            x: Vec3::new(y[0], y[1], y[2]),
            v: Vec3::new(y[3], y[4], y[5]),
            q: UnitQuaternion::new_unchecked(Quaternion::new(y[6], y[7], y[8], y[9])),
            omega: Vec3::new(y[10], y[11], y[12]),
        });
    }
}

/// Value layout of the controller model.
#[derive(Debug, Clone, Copy)]
pub struct CtrlLayout {
    x: usize,
    v: usize,
    q: usize,
    omega: usize,
    x_d: usize,
    v_d: usize,
    a_d: usize,
    yaw_d: usize,
    f: usize,
    tau: usize,
    att_ref: usize,
    att_ref_rate: usize,
    f_hat: usize,
    delta_hat: usize,
    controller: usize,
    mass: usize,
    j: usize,
    gravity: usize,
    outer_period: usize,
    inner_period: usize,
    lambda: usize,
    beta: usize,
    rho1: usize,
    epsilon: usize,
    k_angle: usize,
    k_rate: usize,
    xi: usize,
    nu: usize,
    rho_l: usize,
    rho_a: usize,
    alpha: usize,
    tau_d: usize,
    filter: usize,
    dob: usize,
    adaptive: usize,
    lambda_att: usize,
    k_att: usize,
    k_x: usize,
    k_v: usize,
    k_r: usize,
    k_omega: usize,
    rate_feedforward: usize,
    pos_p: usize,
    vel_p: usize,
    vel_i: usize,
    vel_d: usize,
    vel_i_max: usize,
    vel_d_tau: usize,
    vel_max_xy: usize,
    vel_max_z: usize,
    tilt_max: usize,
    thrust_min: usize,
    thrust_max: usize,
    att_p: usize,
    rate_max: usize,
    rate_p: usize,
    rate_i: usize,
    rate_d: usize,
    rate_i_max: usize,
    rate_d_tau: usize,
}

impl CtrlLayout {
    /// The layout from the controller table.
    pub fn new() -> Self {
        let t = ModelKind::Controller.table();
        CtrlLayout {
            x: t.vr("X"),
            v: t.vr("V"),
            q: t.vr("q"),
            omega: t.vr("omega"),
            x_d: t.vr("X_d"),
            v_d: t.vr("V_d"),
            a_d: t.vr("A_d"),
            yaw_d: t.vr("yaw_d"),
            f: t.vr("f"),
            tau: t.vr("tau"),
            att_ref: t.vr("att_ref"),
            att_ref_rate: t.vr("att_ref_rate"),
            f_hat: t.vr("f_hat"),
            delta_hat: t.vr("delta_hat"),
            controller: t.vr("controller"),
            mass: t.vr("mass"),
            j: t.vr("J"),
            gravity: t.vr("gravity"),
            outer_period: t.vr("outer_period"),
            inner_period: t.vr("inner_period"),
            lambda: t.vr("lambda"),
            beta: t.vr("beta"),
            rho1: t.vr("rho1"),
            epsilon: t.vr("epsilon"),
            k_angle: t.vr("k_angle"),
            k_rate: t.vr("k_rate"),
            xi: t.vr("xi"),
            nu: t.vr("nu"),
            rho_l: t.vr("rho_l"),
            rho_a: t.vr("rho_a"),
            alpha: t.vr("alpha"),
            tau_d: t.vr("tau_d"),
            filter: t.vr("filter"),
            dob: t.vr("dob"),
            adaptive: t.vr("adaptive"),
            lambda_att: t.vr("lambda_att"),
            k_att: t.vr("k_att"),
            k_x: t.vr("k_x"),
            k_v: t.vr("k_v"),
            k_r: t.vr("k_r"),
            k_omega: t.vr("k_omega"),
            rate_feedforward: t.vr("rate_feedforward"),
            pos_p: t.vr("pos_p"),
            vel_p: t.vr("vel_p"),
            vel_i: t.vr("vel_i"),
            vel_d: t.vr("vel_d"),
            vel_i_max: t.vr("vel_i_max"),
            vel_d_tau: t.vr("vel_d_tau"),
            vel_max_xy: t.vr("vel_max_xy"),
            vel_max_z: t.vr("vel_max_z"),
            tilt_max: t.vr("tilt_max"),
            thrust_min: t.vr("thrust_min"),
            thrust_max: t.vr("thrust_max"),
            att_p: t.vr("att_p"),
            rate_max: t.vr("rate_max"),
            rate_p: t.vr("rate_p"),
            rate_i: t.vr("rate_i"),
            rate_d: t.vr("rate_d"),
            rate_i_max: t.vr("rate_i_max"),
            rate_d_tau: t.vr("rate_d_tau"),
        }
    }
}

impl Default for CtrlLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// One of the controllers (concrete, so that it can be cloned and snapshotted).
// One per instance (inside a boxed run): the variants' size difference does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Ctrl {
    /// SPEC §5a (`controller` = 1).
    Proposed(Proposed),
    /// SPEC §5b (`controller` = 2).
    Baseline(Baseline),
    /// Geometric SE(3), SPEC §5c (`controller` = 3).
    Se3(Se3),
    /// PX4-style cascaded PID, SPEC §5c (`controller` = 4).
    Pid(Pid),
}

impl Ctrl {
    /// The controller through its interface.
    pub fn as_dyn(&self) -> &dyn Controller {
        match self {
            Ctrl::Proposed(c) => c,
            Ctrl::Baseline(c) => c,
            Ctrl::Se3(c) => c,
            Ctrl::Pid(c) => c,
        }
    }

    /// The controller through its interface, mutably.
    pub fn as_dyn_mut(&mut self) -> &mut dyn Controller {
        match self {
            Ctrl::Proposed(c) => c,
            Ctrl::Baseline(c) => c,
            Ctrl::Se3(c) => c,
            Ctrl::Pid(c) => c,
        }
    }

    /// The value of the `controller` parameter that selects this controller (1–4).
    pub fn code(&self) -> u8 {
        match self {
            Ctrl::Proposed(_) => 1,
            Ctrl::Baseline(_) => 2,
            Ctrl::Se3(_) => 3,
            Ctrl::Pid(_) => 4,
        }
    }

    /// The internal state ([`Controller::save_state`]).
    pub fn internal_state(&self) -> Vec<f64> {
        let c = self.as_dyn();
        let mut s = vec![0.0; c.state_len()];
        c.save_state(&mut s);
        s
    }

    /// Restores [`Ctrl::internal_state`] ([`Controller::restore_state`]: exact length,
    /// finite values).
    pub fn set_internal_state(&mut self, s: &[f64]) -> Result<(), String> {
        self.as_dyn_mut()
            .restore_state(s)
            .map_err(|e| e.to_string())
    }
}

/// Number of output values of the controller model.
pub const CTRL_OUTPUTS: usize = 16;

/// The controller, its tick cursor and its last outputs.
#[derive(Debug, Clone)]
pub struct CtrlCore {
    /// The controller.
    pub ctrl: Ctrl,
    /// Index of the next inner tick to run (tick n is at time n·inner_period).
    pub next_tick: u64,
    /// Last outputs `[f, τ(3), Φ_r(3), Φ̇_r(3), f̂(3), Δ̂(3)]`.
    pub out: [f64; CTRL_OUTPUTS],
}

/// The controller model while stepping.
#[derive(Debug, Clone)]
pub struct CtrlRun {
    lay: CtrlLayout,
    inner_dt: f64,
    outer_dt: f64,
    per_outer: u64,
    /// State committed at the current time (ticks strictly before it have run).
    pub core: CtrlCore,
    /// The evaluation at the current time with the current inputs (lazily computed).
    pending: Option<CtrlCore>,
}

impl CtrlRun {
    /// Builds the controller from the parameters in `values` at start time `t0`.
    pub fn new(values: &[f64], t0: f64) -> Result<CtrlRun, String> {
        let l = CtrlLayout::new();
        let val = |i: usize| values[i];
        let inner_dt = positive("inner_period", val(l.inner_period))?;
        let outer_dt = positive("outer_period", val(l.outer_period))?;
        let Some(n) = sim::schedule::ratio(outer_dt, inner_dt).filter(|n| *n < 1_000_000_000)
        else {
            return Err(format!(
                "invalid value for `outer_period`: {outer_dt} (expected a positive integer multiple of inner_period = {inner_dt})"
            ));
        };
        let nominal = Nominal {
            mass: positive("mass", val(l.mass))?,
            inertia: Vec3::new(
                positive("J[1]", val(l.j))?,
                positive("J[2]", val(l.j + 1))?,
                positive("J[3]", val(l.j + 2))?,
            ),
            gravity: positive("gravity", val(l.gravity))?,
        };
        let flag = |i: usize| val(i) != 0.0;
        let ctrl = match val(l.controller) {
            1.0 => {
                let g = ProposedGains {
                    lambda: a3(values, l.lambda),
                    beta: val(l.beta),
                    rho1: val(l.rho1),
                    epsilon: val(l.epsilon),
                    k_angle: a3(values, l.k_angle),
                    k_rate: a3(values, l.k_rate),
                    xi: val(l.xi),
                    nu: val(l.nu),
                    rho_l: val(l.rho_l),
                    rho_a: val(l.rho_a),
                    alpha: val(l.alpha),
                    tau_d: val(l.tau_d),
                    derivative_form: Default::default(),
                    filter: flag(l.filter),
                    dob: flag(l.dob),
                    adaptive: flag(l.adaptive),
                };
                g.validate().map_err(|e| e.to_string())?;
                Ctrl::Proposed(Proposed::new(g, nominal))
            }
            2.0 => {
                let g = BaselineGains {
                    lambda: a3(values, l.lambda),
                    rho1: val(l.rho1),
                    epsilon: val(l.epsilon),
                    lambda_att: a3(values, l.lambda_att),
                    k_att: a3(values, l.k_att),
                    xi: val(l.xi),
                    tau_d: val(l.tau_d),
                    derivative_form: Default::default(),
                };
                g.validate().map_err(|e| e.to_string())?;
                Ctrl::Baseline(Baseline::new(g, nominal))
            }
            3.0 => {
                let g = Se3Gains {
                    k_x: val(l.k_x),
                    k_v: val(l.k_v),
                    k_r: a3(values, l.k_r),
                    k_omega: a3(values, l.k_omega),
                    tau_d: val(l.tau_d),
                    derivative_form: Default::default(),
                    rate_feedforward: flag(l.rate_feedforward),
                };
                g.validate().map_err(|e| e.to_string())?;
                Ctrl::Se3(Se3::new(g, nominal))
            }
            4.0 => {
                let g = PidGains {
                    pos_p: a3(values, l.pos_p),
                    vel_p: a3(values, l.vel_p),
                    vel_i: a3(values, l.vel_i),
                    vel_d: a3(values, l.vel_d),
                    vel_i_max: a3(values, l.vel_i_max),
                    vel_d_tau: val(l.vel_d_tau),
                    vel_max_xy: val(l.vel_max_xy),
                    vel_max_z: val(l.vel_max_z),
                    tilt_max: val(l.tilt_max),
                    thrust_min: val(l.thrust_min),
                    thrust_max: val(l.thrust_max),
                    att_p: a3(values, l.att_p),
                    rate_max: a3(values, l.rate_max),
                    rate_p: a3(values, l.rate_p),
                    rate_i: a3(values, l.rate_i),
                    rate_d: a3(values, l.rate_d),
                    rate_i_max: a3(values, l.rate_i_max),
                    rate_d_tau: val(l.rate_d_tau),
                    tau_d: val(l.tau_d),
                    derivative_form: Default::default(),
                };
                g.validate().map_err(|e| e.to_string())?;
                Ctrl::Pid(Pid::new(g, nominal))
            }
            other => {
                return Err(format!(
                    "invalid value for `controller`: {other} (expected 1 = proposed, 2 = baseline, 3 = se3 or 4 = pid)"
                ))
            }
        };
        let first = Ticks { h: inner_dt }.first_at_or_after(t0);
        let mut run = CtrlRun {
            lay: l,
            inner_dt,
            outer_dt,
            per_outer: n as u64,
            core: CtrlCore {
                ctrl,
                next_tick: first,
                out: [0.0; CTRL_OUTPUTS],
            },
            pending: None,
        };
        run.core.ctrl.as_dyn_mut().reset();
        Ok(run)
    }

    /// The inner period, s.
    pub fn inner_period(&self) -> f64 {
        self.inner_dt
    }

    /// Forgets the lazily computed evaluation (after an input changed).
    pub fn invalidate(&mut self) {
        self.pending = None;
    }

    /// Index of the last tick at or before `t` (within the grid tolerance), or None.
    fn last_tick_at_or_before(&self, t: f64) -> Option<u64> {
        Ticks { h: self.inner_dt }.last_at_or_before(t)
    }

    /// Runs the ticks `core.next_tick ..= last` with the inputs in `values`.
    fn run_ticks(
        &self,
        core: &mut CtrlCore,
        last: Option<u64>,
        values: &[f64],
    ) -> Result<(), String> {
        let Some(last) = last else { return Ok(()) };
        if core.next_tick > last {
            return Ok(());
        }
        let l = self.lay;
        let meas_t = |n: u64| n as f64 * self.inner_dt;
        let (x, v, w) = (v3(values, l.x), v3(values, l.v), v3(values, l.omega));
        let qv = &values[l.q..l.q + 4];
        for (name, at, n) in [
            ("X", l.x, 3),
            ("V", l.v, 3),
            ("q", l.q, 4),
            ("omega", l.omega, 3),
            ("X_d", l.x_d, 3),
            ("V_d", l.v_d, 3),
            ("A_d", l.a_d, 3),
            ("yaw_d", l.yaw_d, 1),
        ] {
            for i in 0..n {
                let val = values[at + i];
                if !val.is_finite() {
                    return Err(format!(
                        "input `{name}` (element {}) is not finite ({val})",
                        i + 1
                    ));
                }
            }
        }
        let quat = Quaternion::new(qv[0], qv[1], qv[2], qv[3]);
        let norm = quat.norm();
        if norm < 1e-6 {
            return Err(format!(
                "input quaternion q has norm {norm:e}; expected a unit quaternion"
            ));
        }
        // A unit quaternion (as the plant outputs it) is used bit for bit.
        let q = if (norm - 1.0).abs() < 1e-12 {
            UnitQuaternion::new_unchecked(quat)
        } else {
            UnitQuaternion::from_quaternion(quat)
        };
        let euler = euler_from_quat(q.quaternion());
        let reference = RefPoint {
            pos: v3(values, l.x_d),
            vel: v3(values, l.v_d),
            acc: v3(values, l.a_d),
            yaw: values[l.yaw_d],
        };
        let (outer_dt, inner_dt, per_outer) = (self.outer_dt, self.inner_dt, self.per_outer);
        for n in core.next_tick..=last {
            let meas = Measured {
                t: meas_t(n),
                x,
                v,
                q,
                euler,
                omega: w,
            };
            let c = core.ctrl.as_dyn_mut();
            // The core's controller updates: the same output checks as the closed loop.
            if n % per_outer == 0 {
                let cmd =
                    sim::outer_update(c, &meas, &reference, outer_dt).map_err(|e| e.to_string())?;
                core.out[0] = cmd.thrust;
                core.out[4..7].copy_from_slice(cmd.attitude.as_slice());
                core.out[7..10].copy_from_slice(cmd.attitude_rate.as_slice());
            }
            let tau = sim::inner_update(c, &meas, inner_dt).map_err(|e| e.to_string())?;
            core.out[1..4].copy_from_slice(tau.as_slice());
            let est = c.estimates();
            core.out[10..13].copy_from_slice(est.moment.as_slice());
            core.out[13..16].copy_from_slice(est.internal.as_slice());
            core.next_tick = n + 1;
        }
        Ok(())
    }

    /// Evaluates the updates due at time `t` with the current inputs (without
    /// committing them) and writes the outputs.
    pub fn evaluate(&mut self, t: f64, values: &mut [f64]) -> Result<(), String> {
        if self.pending.is_none() {
            let mut core = self.core.clone();
            self.run_ticks(&mut core, self.last_tick_at_or_before(t), values)?;
            self.pending = Some(core);
        }
        let out = self.pending.as_ref().map(|c| c.out).unwrap_or_default();
        self.write(&out, values);
        Ok(())
    }

    fn write(&self, out: &[f64; CTRL_OUTPUTS], values: &mut [f64]) {
        let l = self.lay;
        values[l.f] = out[0];
        values[l.tau..l.tau + 3].copy_from_slice(&out[1..4]);
        values[l.att_ref..l.att_ref + 3].copy_from_slice(&out[4..7]);
        values[l.att_ref_rate..l.att_ref_rate + 3].copy_from_slice(&out[7..10]);
        values[l.f_hat..l.f_hat + 3].copy_from_slice(&out[10..13]);
        values[l.delta_hat..l.delta_hat + 3].copy_from_slice(&out[13..16]);
    }

    /// One communication step from `t0` over `step` s: commits the evaluation at `t0`,
    /// then runs the ticks inside `(t0, t0 + step)` with the inputs held, and writes
    /// the outputs for `t0 + step`.
    pub fn do_step(&mut self, t0: f64, step: f64, values: &mut [f64]) -> Result<(), Stop> {
        let t_end = t0 + step;
        let stop = |reason: String| Stop { t_ok: t0, reason };
        if self.pending.is_none() {
            let mut core = self.core.clone();
            self.run_ticks(&mut core, self.last_tick_at_or_before(t0), values)
                .map_err(stop)?;
            self.pending = Some(core);
        }
        let mut core = self.pending.take().unwrap_or_else(|| self.core.clone());
        // Ticks strictly before t_end.
        let last = Ticks { h: self.inner_dt }.last_before(t_end);
        self.run_ticks(&mut core, last, values).map_err(stop)?;
        self.core = core;
        let out = self.core.out;
        self.write(&out, values);
        Ok(())
    }
}

/// Number of inputs of the trivial model.
pub const TRIVIAL_INPUTS: usize = 4;
/// Number of outputs (= states) of the trivial model.
pub const TRIVIAL_OUTPUTS: usize = 12;

/// Value layout of the trivial model.
#[derive(Debug, Clone, Copy)]
pub struct TrivialLayout {
    u: usize,
    y: usize,
    tau: usize,
}

impl TrivialLayout {
    /// The layout from the trivial table.
    pub fn new() -> Self {
        let t = ModelKind::Trivial.table();
        TrivialLayout {
            u: t.vr("u"),
            y: t.vr("y"),
            tau: t.vr("tau"),
        }
    }
}

impl Default for TrivialLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// The trivial model while stepping: `y[i]` is a first-order lag of
/// `u[(i mod 4)]` (0-based), `dy/dt = (u - y)/tau`, advanced over a step `h` with the
/// inputs held by the exact zero-order-hold solution `y += (u - y)·(1 - e^(-h/tau))`.
/// `1 - e^(-h/tau)` is computed as `-expm1(-h/tau)` (accurate for `h ≪ tau`) and kept
/// for the next step while the step size does not change, so a step costs one
/// comparison and 12 multiply-adds.
#[derive(Debug, Clone)]
pub struct TrivialRun {
    lay: TrivialLayout,
    tau: f64,
    /// The state (= the outputs).
    pub y: [f64; TRIVIAL_OUTPUTS],
    /// The step size of the cached gain (NaN: none yet).
    gain_step: f64,
    /// `1 - exp(-gain_step / tau)`.
    gain: f64,
}

impl TrivialRun {
    /// Builds the model from the parameters in `values` (validating them); `y = 0`.
    pub fn new(values: &[f64]) -> Result<TrivialRun, String> {
        let lay = TrivialLayout::new();
        let tau = positive("tau", values[lay.tau])?;
        Ok(TrivialRun {
            lay,
            tau,
            y: [0.0; TRIVIAL_OUTPUTS],
            gain_step: f64::NAN,
            gain: 0.0,
        })
    }

    /// Writes the outputs into `values`.
    pub fn write_outputs(&self, values: &mut [f64]) {
        let y = self.lay.y;
        values[y..y + TRIVIAL_OUTPUTS].copy_from_slice(&self.y);
    }

    /// One communication step over `step` s with the inputs in `values` held; writes
    /// the outputs. A non-finite input or result leaves the state unchanged (at `t0`).
    pub fn do_step(&mut self, t0: f64, step: f64, values: &mut [f64]) -> Result<(), Stop> {
        let lay = self.lay;
        let mut u = [0.0; TRIVIAL_INPUTS];
        u.copy_from_slice(&values[lay.u..lay.u + TRIVIAL_INPUTS]);
        if let Some(i) = u.iter().position(|x| !x.is_finite()) {
            return Err(Stop {
                t_ok: t0,
                reason: format!("input `u[{}]` is not finite ({})", i + 1, u[i]),
            });
        }
        if step != self.gain_step {
            self.gain = -(-step / self.tau).exp_m1();
            self.gain_step = step;
        }
        let g = self.gain;
        let mut y = self.y;
        for (i, yi) in y.iter_mut().enumerate() {
            let ui = u[i % TRIVIAL_INPUTS];
            *yi += (ui - *yi) * g;
        }
        if let Some(i) = y.iter().position(|x| !x.is_finite()) {
            return Err(Stop {
                t_ok: t0,
                reason: format!(
                    "output `y[{}]` overflowed ({}) in the step from t = {t0} s",
                    i + 1,
                    y[i]
                ),
            });
        }
        self.y = y;
        self.write_outputs(values);
        Ok(())
    }
}
