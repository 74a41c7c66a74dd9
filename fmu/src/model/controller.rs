//! The controller FMU (`uamkit_controller`, SPEC §5, §11): the core's controllers, their
//! outer and inner updates ([`sim::outer_update`], [`sim::inner_update`]) run on the
//! core's tick grid ([`Ticks`]) with the core's period ratio rule; with `arm_actuation =
//! torque` the arm controller of the arm registry after every inner update, on the model
//! terms of the core's [`sim::joint_model`] (the native arm loop's order and terms).

use nalgebra::{Quaternion, UnitQuaternion};
use uamkit_core::control::catalogue::{GainKind, Gains, Value};
use uamkit_core::control::registry;
use uamkit_core::control::{Controller, Measured, Nominal};
use uamkit_core::math::{euler_from_quat, Vec3};
use uamkit_core::sim::{self, Ticks};
use uamkit_core::trajectory::RefPoint;

use super::{a3, positive, v3, Stop};
use crate::vars::ModelKind;
use uamkit_core::arm::actuation::Actuation;
use uamkit_core::arm::DriveConfig;
use uamkit_core::control::arm::{
    ArmController, JointMeasured, ModelTerms, FIELD_PREFIX as ARM_FIELD_PREFIX,
};
use uamkit_core::control::from_control;
use uamkit_core::plant::floating::{FloatingBase, FloatingSystem};
use uamkit_core::plant::{ActuatorConfig, Payload, PlantConfig, ThrustLine};

/// Value layout of the controller model: the inputs, outputs and shared parameters
/// (the gains are read by name from the catalogue, [`read_gains`]).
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
    theta: usize,
    theta_dot: usize,
    tau_joint: usize,
    arm_actuation: usize,
    arm_controller: usize,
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
            theta: t.vr("theta"),
            theta_dot: t.vr("theta_dot"),
            tau_joint: t.vr("tau_joint"),
            arm_actuation: t.vr("arm_actuation"),
            arm_controller: t.vr("arm_controller"),
        }
    }
}

/// The gains `G` from the FMU parameters in `values` (each catalogue entry from the
/// variable of its name), checked with the catalogue's rules and magnitude cap.
pub fn read_gains<G: Gains>(values: &[f64]) -> Result<G, String> {
    read_gains_as(values, "").map_err(|e| e.to_string())
}

/// [`read_gains`] of the gains whose variables are `<prefix><name>` (the arm
/// controller's `arm_k_p`); the control crate's error.
fn read_gains_as<G: Gains>(values: &[f64], prefix: &str) -> Result<G, uamkit_core::control::Error> {
    let t = ModelKind::Controller.table();
    let mut g = G::default();
    for (i, spec) in G::GAINS.iter().enumerate() {
        let at = t.vr(&format!("{prefix}{}", spec.name));
        let value = match spec.kind {
            GainKind::Float => Value::Float(values[at]),
            GainKind::Vector3 => Value::Vector3(a3(values, at)),
            GainKind::Switch => Value::Switch(values[at] != 0.0),
            // The enumeration's items are 1-based (checked at the set).
            GainKind::Choice => Value::Choice((values[at] as usize).saturating_sub(1)),
        };
        g.set(i, value)?;
    }
    g.check()?;
    Ok(g)
}

/// [`read_gains`] of the arm controller's gains (the `arm_<gain>` parameters), the
/// messages under the scenario's `arm.controller`.
fn read_arm_gains<G: Gains>(values: &[f64]) -> Result<G, String> {
    read_gains_as(values, "arm_").map_err(|e| from_control(e, ARM_FIELD_PREFIX).to_string())
}

/// [`kind_enum!`] for the arm registry.
macro_rules! arm_ctrl_enum {
    ($($entries:tt)*) => {
        kind_enum! {
            /// One of the arm controllers of the arm registry (concrete, so that it can be
            /// cloned); the `arm_controller` parameter is its registry code.
            enum ArmCtrl {
                kind: "arm controller",
                trait: ArmController,
                param: "arm_controller",
                kinds: uamkit_core::control::arm::KINDS,
                read: read_arm_gains,
                build() => new(),
            }
            $($entries)*
        }
    };
}

uamkit_core::control::for_each_arm_controller!(arm_ctrl_enum);

/// The arm controller of the controller model (SPEC §11) and the nominal arm its model
/// terms are evaluated on (the core's [`sim::joint_model`], as the native loop does).
#[derive(Debug, Clone)]
pub struct ArmPart {
    /// The nominal floating-base model (the arm parameters of this model).
    nominal: FloatingBase,
    /// The terms the controller reads.
    terms: ModelTerms,
}

impl ArmPart {
    /// The nominal arm from the parameters in `values` (with the nominal body `mass`,
    /// `J` and `gravity`, which the joint-space terms do not depend on).
    fn new(values: &[f64], nominal: &Nominal, ctrl: &ArmCtrl) -> Result<ArmPart, String> {
        let t = ModelKind::Controller.table();
        let arm = super::arm::arm_config(t, values, Actuation::Torque, DriveConfig::default());
        // The core's messages with the FMU's variable names (the plant's rule).
        let message = |e: uamkit_core::Error| super::plant::fmu_message(&e.to_string());
        let drives = arm
            .drive
            .drives("arm.drive", super::arm::JOINTS)
            .map_err(message)?;
        let plant = PlantConfig {
            body_mass: nominal.mass,
            body_inertia: nominal.inertia.into(),
            gravity: nominal.gravity,
            thrust_line: ThrustLine::AtBodyOrigin,
            ideal_attitude: false,
            actuators: ActuatorConfig::Ideal,
        };
        let payload = Payload {
            mass: values[t.vr("payload_mass")],
            t_grasp: values[t.vr("t_grasp")],
        };
        let fb = FloatingBase::new(&plant, &arm, &arm.link_inertias, &drives, &payload)
            .map_err(message)?;
        Ok(ArmPart {
            nominal: fb,
            terms: ctrl.as_dyn().model_terms(),
        })
    }

    /// The arm controller's update at the tick `(t, h)` (time and period, s), the measured
    /// joints `meas` and attitude `q`: the joint reference at `t`, the model terms, the
    /// law; the command into `tau` (N·m).
    fn update(
        &self,
        ctrl: &mut ArmCtrl,
        (t, h): (f64, f64),
        meas: &JointMeasured,
        q: &UnitQuaternion<f64>,
        sys: &mut FloatingSystem,
        tau: &mut [f64; 3],
    ) -> Result<(), String> {
        let n = self.nominal.joint_count();
        let input = sim::joint_input(&self.nominal, t, *meas, q, self.terms, sys);
        ctrl.as_dyn_mut()
            .update(&input, h, &mut tau[..n])
            .map_err(|e| {
                uamkit_core::Error::Controller {
                    t,
                    message: format!("arm controller: {e}"),
                }
                .to_string()
            })
    }
}

impl Default for CtrlLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// [`kind_enum!`] for the flight registry.
macro_rules! ctrl_enum {
    ($($entries:tt)*) => {
        kind_enum! {
            /// One of the controllers of the registry (concrete, so that it can be cloned
            /// and snapshotted); the `controller` parameter is its registry code.
            // One per instance (inside a boxed run): the variants' size difference does not
            // matter.
            #[allow(clippy::large_enum_variant)]
            enum Ctrl {
                kind: "controller",
                trait: Controller,
                param: "controller",
                kinds: registry::KINDS,
                read: read_gains,
                build(nominal: Nominal) => new(nominal),
            }
            $($entries)*
        }
    };
}

uamkit_core::control::for_each_controller!(ctrl_enum);

/// Number of output values of the controller model.
pub const CTRL_OUTPUTS: usize = 19;

/// The controller, its tick cursor and its last outputs.
#[derive(Debug, Clone)]
pub struct CtrlCore {
    /// The controller.
    pub ctrl: Ctrl,
    /// Index of the next inner tick to run (tick n is at time n·inner_period).
    pub next_tick: u64,
    /// Last outputs `[f, τ(3), Φ_r(3), Φ̇_r(3), f̂(3), Δ̂(3), τ_joint(3)]`.
    pub out: [f64; CTRL_OUTPUTS],
    /// The arm controller (`arm_actuation = torque`), None with a prescribed arm.
    pub arm: Option<ArmCtrl>,
}

impl CtrlCore {
    /// The arm controller's internal state (empty without one).
    pub fn arm_state(&self) -> Vec<f64> {
        self.arm
            .as_ref()
            .map_or_else(Vec::new, ArmCtrl::internal_state)
    }

    /// Restores [`CtrlCore::arm_state`] (exact length, finite values).
    pub fn set_arm_state(&mut self, s: &[f64]) -> Result<(), String> {
        match &mut self.arm {
            Some(a) => a.set_internal_state(s),
            None if s.is_empty() => Ok(()),
            None => Err(format!("{} values for no arm controller", s.len())),
        }
    }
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
    /// The arm controller's nominal arm (`arm_actuation = torque`).
    arm: Option<Box<ArmPart>>,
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
        let ctrl = Ctrl::build(val(l.controller), values, nominal)?;
        let (arm_ctrl, arm) = if val(l.arm_actuation) == 2.0 {
            let mut a = ArmCtrl::build(val(l.arm_controller), values)?;
            a.as_dyn_mut().reset();
            let part = ArmPart::new(values, &nominal, &a)?;
            (Some(a), Some(Box::new(part)))
        } else {
            (None, None)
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
                arm: arm_ctrl,
            },
            pending: None,
            arm,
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
            ("theta", l.theta, if self.arm.is_some() { 3 } else { 0 }),
            (
                "theta_dot",
                l.theta_dot,
                if self.arm.is_some() { 3 } else { 0 },
            ),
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
        // The internal state after each tick: it must stay finite, or a saved FMU state
        // could not be restored (the core's `restore_state` accepts finite values only).
        let mut internal = vec![0.0; core.ctrl.as_dyn().state_len()];
        let mut joints = JointMeasured::default();
        joints.theta[..3].copy_from_slice(&values[l.theta..l.theta + 3]);
        joints.theta_dot[..3].copy_from_slice(&values[l.theta_dot..l.theta_dot + 3]);
        let mut sys = self.arm.as_ref().map(|_| FloatingSystem::default());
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
            // The arm controller after the flight controller's inner update, with the
            // same measured attitude (the native loop's order).
            if let (Some(part), Some(a), Some(sys)) =
                (self.arm.as_deref(), core.arm.as_mut(), sys.as_mut())
            {
                let mut tau = [0.0; 3];
                // The native loop's inner grid, anchored on the outer ticks: its joint
                // reference is evaluated at `t_k + j h`.
                let t_arm = (n / per_outer) as f64 * outer_dt + (n % per_outer) as f64 * inner_dt;
                part.update(a, (t_arm, inner_dt), &joints, &q, sys, &mut tau)?;
                core.out[16..19].copy_from_slice(&tau);
            }
            c.save_state(&mut internal);
            if let Some(i) = internal.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "the controller's internal state is not finite after the update at t = {} s (state[{i}] = {}); the parameters or inputs are out of its working range",
                    meas_t(n),
                    internal[i]
                ));
            }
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
        values[l.tau_joint..l.tau_joint + 3].copy_from_slice(&out[16..19]);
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
