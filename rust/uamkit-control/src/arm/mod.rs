//! Arm controllers (SPEC §11): discrete joint-torque laws for the actuated arm, updated at
//! the inner rate (1 kHz in uamkit's scenarios), no allocation.
//!
//! An [`ArmController`] turns its [`JointInput`] — the measured joints ([`JointMeasured`],
//! the encoders: `θ_m`, `θ̇_m`), the joint reference ([`JointReference`]: `θ_r`, `θ̇_r`,
//! `θ̈_r`, from the scenario's `arm.joints`) and the joint-space model terms the caller
//! evaluated on its nominal model ([`JointModel`]: `M̂_aa`, `n̂`, `ĝ`) — into commanded
//! joint torques `τ_cmd` (N·m, about each joint axis `z_j`, positive in the sense of
//! increasing `θ_j`).
//! Each controller says which model terms it reads ([`ArmController::model_terms`]) so the
//! caller computes no more.
//!
//! Units: angles rad, rates rad/s, accelerations rad/s², torques N·m, inertias kg·m².
//! Joint `j` is the `j`-th DH row with `joint = true` (SPEC §2), index `0..n`.
//!
//! The controllers are entries of the controller catalogue: their gains are declared
//! once with [`gains!`](crate::gains) (units, defaults, rules, tuning ranges), and the
//! registry [`for_each_arm_controller!`](crate::for_each_arm_controller) / [`KINDS`] lists
//! them like [`crate::registry`] lists the flight controllers.
//!
//! ```
//! use uamkit_control::arm::{
//!     ArmController, JointInput, JointPd, JointPdGains,
//! };
//!
//! let mut c = JointPd::new(JointPdGains::default());
//! let mut input = JointInput::zeros(2); // 2 joints, on the reference, at rest
//! input.model.gravity[..2].copy_from_slice(&[0.3, -0.1]);
//! let mut tau = [0.0; 2];
//! c.update(&input, 0.001, &mut tau).unwrap();
//! assert_eq!(tau, [0.3, -0.1]); // on the reference: gravity compensation only
//! ```

mod computed_torque;
mod joint_pd;

pub use computed_torque::{ComputedTorque, ComputedTorqueGains};
pub use joint_pd::{JointPd, JointPdGains, PAPER_JOINT_INERTIA, PD_BANDWIDTH, PD_DAMPING};

use crate::registry::{kinds_array, ControllerKind};
use crate::{Error, Result};

/// Most actuated joints an arm controller handles (= uamkit-core's `MAX_JOINTS`, 8).
pub const MAX_ARM_JOINTS: usize = 8;

/// The dotted prefix of arm-controller gain names in a scenario (`arm.controller.k_p`):
/// the `field` a caller passes when it words an [`Error::InvalidGain`] of an arm gain
/// (this crate's own `Display` uses [`crate::FIELD_PREFIX`]).
pub const FIELD_PREFIX: &str = "arm.controller";

/// Joint-space model terms of the arm, evaluated by the caller on its NOMINAL model at the
/// measured state before each update (SPEC §11): only the ones the controller asks for
/// ([`ArmController::model_terms`]) need to be filled; the others may be left zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointModel {
    /// Number of actuated joints `n` (1..=[`MAX_ARM_JOINTS`]).
    pub n: usize,
    /// `M̂_aa(θ_m)`: the arm's joint-space inertia on a fixed base, armature included,
    /// kg·m² (first n×n block used; row `i`, column `j`).
    pub inertia: [[f64; MAX_ARM_JOINTS]; MAX_ARM_JOINTS],
    /// `n̂(θ_m, θ̇_m)`: joint torques of the velocity (Coriolis/centrifugal) terms on a
    /// fixed base, N·m.
    pub velocity: [f64; MAX_ARM_JOINTS],
    /// `ĝ(θ_m, q_m)`: static joint torques holding the arm and the nominal payload against
    /// gravity seen in the measured body frame (`g Rᵀ e3`), base unaccelerated, N·m.
    pub gravity: [f64; MAX_ARM_JOINTS],
}

impl JointModel {
    /// `n` joints, every term zero.
    pub const fn zeros(n: usize) -> Self {
        JointModel {
            n,
            inertia: [[0.0; MAX_ARM_JOINTS]; MAX_ARM_JOINTS],
            velocity: [0.0; MAX_ARM_JOINTS],
            gravity: [0.0; MAX_ARM_JOINTS],
        }
    }
}

/// Which model terms an arm controller reads (so the caller computes no more).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelTerms {
    /// None: [`JointModel::n`] only.
    None,
    /// `ĝ` ([`JointModel::gravity`]).
    Gravity,
    /// `M̂_aa`, `n̂` and `ĝ`.
    Full,
}

/// The joint reference at the update time: `θ_r`, `θ̇_r`, `θ̈_r` (rad, rad/s, rad/s²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointReference {
    /// `θ_r`, rad.
    pub theta: [f64; MAX_ARM_JOINTS],
    /// `θ̇_r`, rad/s.
    pub theta_dot: [f64; MAX_ARM_JOINTS],
    /// `θ̈_r`, rad/s².
    pub theta_ddot: [f64; MAX_ARM_JOINTS],
}

/// The measured joints (encoders): `θ_m` (rad), `θ̇_m` (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointMeasured {
    /// `θ_m`, rad.
    pub theta: [f64; MAX_ARM_JOINTS],
    /// `θ̇_m`, rad/s.
    pub theta_dot: [f64; MAX_ARM_JOINTS],
}

/// What an arm controller reads at one update: the encoders, the joint reference at the
/// update time and the nominal model terms at the measured state ([`JointModel::n`] is
/// the joint count of all three).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointInput {
    /// The measured joints `θ_m`, `θ̇_m`.
    pub meas: JointMeasured,
    /// The reference `θ_r`, `θ̇_r`, `θ̈_r`.
    pub reference: JointReference,
    /// The model terms ([`ArmController::model_terms`] says which are filled).
    pub model: JointModel,
}

impl JointInput {
    /// The input of `meas`, `reference` and `model`.
    pub const fn new(meas: JointMeasured, reference: JointReference, model: JointModel) -> Self {
        JointInput {
            meas,
            reference,
            model,
        }
    }

    /// `n` joints: measured and reference zero, every model term zero.
    pub const fn zeros(n: usize) -> Self {
        JointInput {
            meas: JointMeasured {
                theta: [0.0; MAX_ARM_JOINTS],
                theta_dot: [0.0; MAX_ARM_JOINTS],
            },
            reference: JointReference {
                theta: [0.0; MAX_ARM_JOINTS],
                theta_dot: [0.0; MAX_ARM_JOINTS],
                theta_ddot: [0.0; MAX_ARM_JOINTS],
            },
            model: JointModel::zeros(n),
        }
    }
}

/// A discrete-time arm controller, updated at the inner rate.
pub trait ArmController: Send {
    /// Back to the initial internal state.
    fn reset(&mut self);
    /// The model terms `update` reads.
    fn model_terms(&self) -> ModelTerms;
    /// One update: the commanded joint torques `τ_cmd` (N·m) into
    /// `tau_cmd[..input.model.n]`. `dt` is the update period, s. Errors (never panics) on a
    /// joint count outside `1..=MAX_ARM_JOINTS` or above `tau_cmd.len()`
    /// ([`Error::JointCount`]) and on a non-finite output ([`Error::NonFinite`]).
    fn update(&mut self, input: &JointInput, dt: f64, tau_cmd: &mut [f64]) -> Result<()>;
    /// Length of the internal state vector (0 for a stateless law, the default).
    fn state_len(&self) -> usize {
        0
    }
    /// Writes the internal state into `out[..state_len()]` (nothing by default).
    fn save_state(&self, out: &mut [f64]) {
        let _ = out;
    }
    /// Restores a state written by `save_state`; errors on a wrong length
    /// ([`Error::StateLength`]) or a non-finite value ([`Error::NonFinite`]) (by default:
    /// checks them, for an empty state).
    fn restore_state(&mut self, state: &[f64]) -> Result<()> {
        crate::check_state(state, self.state_len())
    }
}

impl<C: ArmController + ?Sized> ArmController for &mut C {
    fn reset(&mut self) {
        (**self).reset()
    }
    fn model_terms(&self) -> ModelTerms {
        (**self).model_terms()
    }
    fn update(&mut self, input: &JointInput, dt: f64, tau_cmd: &mut [f64]) -> Result<()> {
        (**self).update(input, dt, tau_cmd)
    }
    fn state_len(&self) -> usize {
        (**self).state_len()
    }
    fn save_state(&self, out: &mut [f64]) {
        (**self).save_state(out)
    }
    fn restore_state(&mut self, state: &[f64]) -> Result<()> {
        (**self).restore_state(state)
    }
}

/// The frame of every [`ArmController::update`]: checks the joint count `model.n` (in
/// `1..=MAX_ARM_JOINTS`, fitting `tau_cmd`: [`Error::JointCount`]), lets `law` write the
/// torques `tau_cmd[..n]`, then checks they are finite (the first bad one is an
/// [`Error::NonFinite`]).
pub(crate) fn command(
    model: &JointModel,
    tau_cmd: &mut [f64],
    law: impl FnOnce(usize, &mut [f64]),
) -> Result<()> {
    let max = MAX_ARM_JOINTS.min(tau_cmd.len());
    let n = model.n;
    if n == 0 || n > max {
        return Err(Error::JointCount { n, max });
    }
    let tau = &mut tau_cmd[..n];
    law(n, tau);
    match tau.iter().position(|v| !v.is_finite()) {
        Some(j) => Err(Error::NonFinite {
            what: "arm joint torque command",
            index: Some(j),
            value: tau[j],
        }),
        None => Ok(()),
    }
}

/// Calls the macro `$callback` with the list of arm-controller kinds, one entry each, in
/// the format of [`for_each_controller!`](crate::for_each_controller):
///
/// ```text
/// /// doc (the variant's doc comment)
/// Variant { name: "scenario-name", code: 1, label: "Label",
///           gains: path::ToGains, controller: path::ToController },
/// ```
///
/// `name` is the scenario's `arm.controller.type`; `code` numbers the kinds 1, 2, ... in
/// list order (the FMU's `arm_controller` parameter); the controller is built by
/// `Controller::new(gains)`.
#[macro_export]
macro_rules! for_each_arm_controller {
    ($callback:ident) => {
        $callback! {
            /// Joint PD with gravity compensation (SPEC §11, the default).
            JointPd { name: "joint-pd", code: 1, label: "joint PD",
                      gains: $crate::arm::JointPdGains, controller: $crate::arm::JointPd },
            /// Computed torque on the nominal joint-space model (SPEC §11).
            ComputedTorque { name: "computed-torque", code: 2, label: "computed torque",
                             gains: $crate::arm::ComputedTorqueGains,
                             controller: $crate::arm::ComputedTorque },
        }
    };
}

/// Every arm-controller kind, in registry order.
pub const KINDS: &[ControllerKind] = for_each_arm_controller!(kinds_array);

/// The arm-controller kind called `name` (`arm.controller.type`), if any.
pub fn kind(name: &str) -> Option<&'static ControllerKind> {
    crate::registry::find(KINDS, name)
}

/// The arm-controller kind with the code `code`, if any.
pub fn by_code(code: u8) -> Option<&'static ControllerKind> {
    crate::registry::find_code(KINDS, code)
}

#[cfg(test)]
mod tests;
