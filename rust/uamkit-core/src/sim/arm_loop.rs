//! The arm controller in the closed loop (SPEC §11): at every inner tick the joint
//! reference from `arm.joints`, the encoders, the model terms the controller asks for
//! (from the NOMINAL floating-base model on a fixed, unaccelerated base) and one update,
//! whose command the [`Stepper`] holds over the inner step through the drive clamp.

use nalgebra::UnitQuaternion;

use super::sample::JointSample;
use super::Stepper;
use crate::arm::MAX_JOINTS;
use crate::clock::schedule::at_time;
use crate::control::arm::{
    ArmController, JointInput, JointMeasured, JointModel, JointReference, ModelTerms,
};
use crate::math::Vec3;
use crate::plant::floating::{FloatingBase, FloatingState, FloatingSystem};
use crate::sensors::encoders::Encoders;
use crate::Result;

/// `M̂_aa`, `n̂` and `ĝ` of `model` at the measured joints `meas` and attitude `q_m`
/// with the payload held or not (SPEC §11): the base fixed and unaccelerated
/// (`V = Ω = 0`, `ν̇_base = 0`), so the joint rows of `M ν̇ + c` read
/// `M_aa θ̈ + n(θ, θ̇) + g(θ, q)`: `ĝ` the joint rows of `c` at `θ̇ = 0`, `n̂` those at
/// `θ̇_m` less `ĝ`, `M̂_aa` the joint block of `M` (armature included). Only the terms
/// `terms` asks for are filled; `sys` is scratch space.
pub fn joint_model(
    model: &FloatingBase,
    meas: &JointMeasured,
    q_m: &UnitQuaternion<f64>,
    held: bool,
    terms: ModelTerms,
    sys: &mut FloatingSystem,
) -> JointModel {
    let n = model.joint_count();
    let mut out = JointModel::zeros(n);
    if terms == ModelTerms::None {
        return out;
    }
    let g = model.joint_gravity(q_m, &meas.theta, held, &mut sys.frames);
    out.gravity[..n].copy_from_slice(&g[..n]);
    if terms == ModelTerms::Full {
        let mut s = FloatingState {
            x: Vec3::zeros(),
            v: Vec3::zeros(),
            q: *q_m,
            omega: Vec3::zeros(),
            n,
            theta: meas.theta,
            theta_dot: [0.0; MAX_JOINTS],
        };
        model.assemble(&s, held, sys);
        let m = sys.mass_matrix();
        for i in 0..n {
            out.inertia[i][..n].copy_from_slice(&m[6 + i][6..6 + n]);
        }
        s.theta_dot = meas.theta_dot;
        model.assemble(&s, held, sys);
        let c = sys.bias();
        for j in 0..n {
            out.velocity[j] = c[6 + j] - out.gravity[j];
        }
    }
    out
}

/// The joint reference `θ_r`, `θ̇_r`, `θ̈_r` of `model`'s `arm.joints` at time `t` (s).
pub fn joint_reference(model: &FloatingBase, t: f64) -> JointReference {
    let js = model.arm().joint_trajectory().eval(t);
    let n = model.joint_count();
    let mut r = JointReference::default();
    r.theta[..n].copy_from_slice(&js.q[..n]);
    r.theta_dot[..n].copy_from_slice(&js.qd[..n]);
    r.theta_ddot[..n].copy_from_slice(&js.qdd[..n]);
    r
}

/// What an arm controller reads at the tick `t` (s) (SPEC §11): the measured joints
/// `meas`, the reference of `model`'s `arm.joints` at `t` ([`joint_reference`]) and the
/// model terms `terms` at `meas` and the measured attitude `q_m`, with the payload held
/// as at `t` ([`joint_model`]); `sys` is scratch space.
pub fn joint_input(
    model: &FloatingBase,
    t: f64,
    meas: JointMeasured,
    q_m: &UnitQuaternion<f64>,
    terms: ModelTerms,
    sys: &mut FloatingSystem,
) -> JointInput {
    let held = model.payload_held(t);
    JointInput {
        meas,
        reference: joint_reference(model, t),
        model: joint_model(model, &meas, q_m, held, terms, sys),
    }
}

/// The arm controller and what it needs between updates.
pub(crate) struct ArmLoop<'a> {
    ctrl: &'a mut dyn ArmController,
    /// The nominal model the terms are computed on.
    nominal: FloatingBase,
    sys: FloatingSystem,
    terms: ModelTerms,
    n: usize,
    /// The encoders (exact without `[sensors]`).
    encoders: Encoders,
    /// The last update's measurement, reference and model terms, and its command.
    input: JointInput,
    tau_cmd: [f64; MAX_JOINTS],
}

impl<'a> ArmLoop<'a> {
    /// The loop part of the arm of `stepper` (which must be torque-actuated) run by
    /// `ctrl`, reading `encoders`; resets the controller.
    pub(crate) fn new(
        ctrl: &'a mut dyn ArmController,
        stepper: &Stepper,
        encoders: Encoders,
    ) -> Option<Self> {
        let nominal = stepper.plant().floating()?.clone();
        ctrl.reset();
        Some(ArmLoop {
            terms: ctrl.model_terms(),
            ctrl,
            n: nominal.joint_count(),
            nominal,
            sys: FloatingSystem::default(),
            encoders,
            input: JointInput::zeros(0),
            tau_cmd: [0.0; MAX_JOINTS],
        })
    }

    /// The encoders at the tick `t` (s).
    fn measure(&mut self, t: f64, stepper: &Stepper) -> JointMeasured {
        let fs = stepper
            .full_state()
            .expect("an arm loop runs on an actuated stepper");
        self.encoders.measure(t, fs)
    }

    /// Reads the encoders and the reference at the tick `t` (s) without updating the
    /// controller (the last row of a run).
    pub(crate) fn observe(&mut self, t: f64, stepper: &Stepper) {
        self.input.meas = self.measure(t, stepper);
        self.input.reference = joint_reference(&self.nominal, t);
    }

    /// One update at the inner tick `t` (s) with period `h` (s): encoders, reference, the
    /// model terms at the measured joints and the measured attitude `q_m`, the
    /// controller; its command goes to the stepper's drives (held over the step).
    pub(crate) fn update(
        &mut self,
        t: f64,
        h: f64,
        q_m: &UnitQuaternion<f64>,
        stepper: &mut Stepper,
    ) -> Result<()> {
        let meas = self.measure(t, stepper);
        self.input = joint_input(&self.nominal, t, meas, q_m, self.terms, &mut self.sys);
        let n = self.n;
        self.ctrl
            .update(&self.input, h, &mut self.tau_cmd[..n])
            .map_err(|e| at_time(e, t))?;
        stepper.set_joint_command(&self.tau_cmd[..n])
    }

    /// The joints for a log row now (after the tick's update).
    pub(crate) fn sample(&self, stepper: &Stepper) -> JointSample {
        let fs = stepper
            .full_state()
            .expect("an arm loop runs on an actuated stepper");
        let n = self.n;
        let mut j = JointSample {
            n,
            theta: fs.theta,
            theta_dot: fs.theta_dot,
            theta_ref: self.input.reference.theta,
            theta_m: self.input.meas.theta,
            theta_dot_m: self.input.meas.theta_dot,
            ..JointSample::default()
        };
        j.tau_cmd[..n].copy_from_slice(stepper.joint_command());
        j.tau[..n].copy_from_slice(stepper.joint_torque());
        for k in 0..n {
            j.saturated[k] = f64::from(u8::from(stepper.joint_saturated(k)));
            j.at_limit[k] = f64::from(u8::from(stepper.joint_at_limit(k)));
        }
        j
    }

    /// Per-step metric inputs: `(|τ| max over joints (N·m), any joint saturated)`.
    pub(crate) fn step_stats(&self, stepper: &Stepper) -> (f64, bool) {
        let peak = stepper
            .joint_torque()
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let sat = (0..self.n).any(|k| stepper.joint_saturated(k));
        (peak, sat)
    }
}
