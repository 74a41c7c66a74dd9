//! # uamkit-control
//!
//! The controllers of uamkit as a small `#![no_std]` crate without `alloc`, for embedded
//! targets and flight stacks: the paper's proposed controller ([`Proposed`], SPEC §5a),
//! its reconstructed baseline ([`Baseline`], §5b), geometric tracking control on SE(3)
//! ([`Se3`], §5c) and a PX4-style cascaded P/PID ([`Pid`], §5c); and the arm controllers of
//! the actuated arm ([`arm`], SPEC §11: joint PD with gravity compensation and computed
//! torque, joint torques from joint references and encoders). Dependencies: `nalgebra`
//! (no default features, `libm`) and `libm`; the optional `serde` feature derives
//! `Serialize`/`Deserialize` on the gains.
//!
//! Every controller implements [`Controller`]: an **outer** (position) update at the
//! outer rate (100 Hz in uamkit's scenarios) returns the total thrust and an attitude
//! reference ([`OuterCommand`]); an **inner** (attitude) update at the inner rate (1 kHz)
//! returns body torques. Updates never allocate. The internal state can be saved into and
//! restored from a `&[f64]` ([`Controller::save_state`], [`Controller::restore_state`]),
//! e.g. for FMU state serialisation or rollback.
//!
//! Conventions (SPEC §1): SI units; world frame W is ENU with z up and gravity `-g e3`;
//! body frame B is x forward, y left, z up; the thrust acts along `+z_B`. Attitude is a
//! unit quaternion mapping B to W; Euler angles are ZYX `[φ, θ, ψ]`.
//!
//! ```
//! use uamkit_control::math::Vec3;
//! use uamkit_control::{Controller, Measured, Nominal, Proposed, ProposedGains, RefPoint};
//!
//! let nominal = Nominal { mass: 2.9, inertia: Vec3::new(0.0211, 0.0219, 0.0366), gravity: 9.81 };
//! let gains = ProposedGains::default();
//! gains.validate().unwrap();
//! let mut c = Proposed::new(gains, nominal);
//! // At rest, level, 0.2 m below the reference.
//! let meas = Measured::new(0.0, Vec3::new(0.0, 0.0, 0.8), Vec3::zeros(),
//!                          nalgebra::UnitQuaternion::identity(), Vec3::zeros());
//! let cmd = c.outer(&meas, &RefPoint::fixed(Vec3::new(0.0, 0.0, 1.0), 0.0), 0.01).unwrap();
//! assert!(cmd.thrust > 2.9 * 9.81); // climb
//! let torque = c.inner(&meas, 0.001).unwrap();
//! assert!(torque.norm() < 1e-12); // level attitude reference, nothing to correct
//!
//! // Snapshot and restore.
//! let mut buf = [0.0; 32];
//! let n = c.state_len();
//! c.save_state(&mut buf[..n]);
//! c.reset();
//! c.restore_state(&buf[..n]).unwrap();
//! assert!(c.restore_state(&buf[..n - 1]).is_err());
//! ```

#![cfg_attr(not(any(test, feature = "std")), no_std)]

pub mod math;

#[macro_use]
pub mod catalogue;
pub mod registry;

pub mod arm;
pub mod markdown;

mod baseline;
mod error;
mod filter;
mod pid;
mod proposed;
mod se3;
pub mod tuning;

pub use baseline::{Baseline, BaselineGains};
pub use catalogue::{GainSpec, Gains, MAX_GAIN};
pub use error::{Error, FIELD_PREFIX};
pub use filter::{DerivativeForm, DirtyDerivative};
pub use pid::{Pid, PidGains};
pub use proposed::{Proposed, ProposedGains};
pub use se3::{
    se3_errors, Se3, Se3Gains, RULE_ATT_FACTOR, RULE_INERTIA, RULE_MASS, RULE_OMEGA_X, RULE_ZETA_R,
    RULE_ZETA_X,
};

/// The linear-algebra crate of the public API (re-exported so users match versions).
pub use nalgebra;

use math::Vec3;
use nalgebra::UnitQuaternion;

/// Shorthand for `core::result::Result<T, Error>`.
pub type Result<T> = core::result::Result<T, Error>;

/// One sample of a position reference: position, velocity, acceleration (W) and yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefPoint {
    /// `X_d`, m (W).
    pub pos: Vec3,
    /// `Ẋ_d`, m/s (W).
    pub vel: Vec3,
    /// `Ẍ_d`, m/s² (W).
    pub acc: Vec3,
    /// `ψ_d`, rad.
    pub yaw: f64,
}

impl RefPoint {
    /// A motionless reference at `pos` (m, W) with yaw `yaw` (rad).
    pub fn fixed(pos: Vec3, yaw: f64) -> Self {
        RefPoint {
            pos,
            vel: Vec3::zeros(),
            acc: Vec3::zeros(),
            yaw,
        }
    }
}

/// What a controller measures: the plant state at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Time, s.
    pub t: f64,
    /// Position of the body origin O, m (W).
    pub x: Vec3,
    /// Velocity of O, m/s (W).
    pub v: Vec3,
    /// Attitude, body to world.
    pub q: UnitQuaternion<f64>,
    /// ZYX Euler angles `[φ, θ, ψ]`, rad, derived from `q` (SPEC §1); [`Measured::new`]
    /// fills it in.
    pub euler: Vec3,
    /// Body rates `[p, q, r]`, rad/s (B).
    pub omega: Vec3,
}

impl Measured {
    /// The measurement at time `t` (s) of position `x` (m, W), velocity `v` (m/s, W),
    /// attitude `q` (B to W) and body rates `omega` (rad/s, B); the Euler angles are
    /// derived from `q` ([`math::euler_from_quat`]).
    pub fn new(t: f64, x: Vec3, v: Vec3, q: UnitQuaternion<f64>, omega: Vec3) -> Self {
        Measured {
            t,
            x,
            v,
            q,
            euler: math::euler_from_quat(q.quaternion()),
            omega,
        }
    }
}

/// Output of an outer (position) update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterCommand {
    /// Total thrust `f`, N, along `+z_B`.
    pub thrust: f64,
    /// Attitude reference `Φ_r = [φ_r, θ_r, ψ_r]`, rad (ZYX).
    pub attitude: Vec3,
    /// Its rate `Φ̇_r`, rad/s (dirty derivative for the paper controllers).
    pub attitude_rate: Vec3,
}

/// Disturbance estimates a controller exposes for logging (zero where not estimated).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimates {
    /// Estimate of the external attitude disturbance `f_da`, N·m (B): the DOB output
    /// `f̂` of [`Proposed`], the lumped moment estimate `τ̂` of [`Baseline`], minus the
    /// rate integrator of [`Pid`] ([`Se3`] estimates nothing).
    pub moment: Vec3,
    /// The internal-disturbance estimate: `Δ̂_c` of [`Proposed`] (m/s² per unit mass, as in
    /// paper Eq. 32), the lumped position-disturbance estimate `d̂` (m/s², W) of [`Baseline`],
    /// minus the velocity integrator of [`Pid`] (m/s², W).
    pub internal: Vec3,
}

/// Nominal model data a controller is built with (SPEC §5: `m = M`, `J = J_b`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nominal {
    /// Total mass including arm and payload, kg.
    pub mass: f64,
    /// Diagonal of the body inertia `J_b`, kg·m² (B).
    pub inertia: Vec3,
    /// Gravity, m/s².
    pub gravity: f64,
}

/// The controller interface of the multi-rate loop (SPEC §6).
pub trait Controller: Send {
    /// Short name, e.g. `proposed`.
    fn name(&self) -> &str;
    /// Back to the initial internal state.
    fn reset(&mut self);
    /// Outer update with the measured state and the reference; `dt` is the outer period, s.
    fn outer(&mut self, meas: &Measured, reference: &RefPoint, dt: f64) -> Result<OuterCommand>;
    /// Inner update with the measured state; returns body torques `τ`, N·m (B).
    /// `dt` is the inner period, s. Uses the attitude reference of the last outer update.
    fn inner(&mut self, meas: &Measured, dt: f64) -> Result<Vec3>;
    /// Current disturbance estimates (for logging).
    fn estimates(&self) -> Estimates {
        Estimates::default()
    }
    /// Number of `f64` values of the internal state ([`Controller::save_state`]); 0 for a
    /// stateless controller (the default).
    fn state_len(&self) -> usize {
        0
    }
    /// Writes the whole internal state into `out[..state_len()]`, so that
    /// [`Controller::restore_state`] continues bit for bit from here.
    ///
    /// # Panics
    /// If `out` is shorter than [`Controller::state_len`].
    fn save_state(&self, out: &mut [f64]) {
        let _ = out;
    }
    /// Restores a state written by [`Controller::save_state`] of a controller of the same
    /// type and gains; `s` must have exactly [`Controller::state_len`] values
    /// ([`Error::StateLength`] otherwise) and be finite ([`Error::NonFinite`]).
    fn restore_state(&mut self, s: &[f64]) -> Result<()> {
        check_state(s, self.state_len())
    }
}

impl<C: Controller + ?Sized> Controller for &mut C {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn outer(&mut self, meas: &Measured, reference: &RefPoint, dt: f64) -> Result<OuterCommand> {
        (**self).outer(meas, reference, dt)
    }
    fn inner(&mut self, meas: &Measured, dt: f64) -> Result<Vec3> {
        (**self).inner(meas, dt)
    }
    fn estimates(&self) -> Estimates {
        (**self).estimates()
    }
    fn state_len(&self) -> usize {
        (**self).state_len()
    }
    fn save_state(&self, out: &mut [f64]) {
        (**self).save_state(out)
    }
    fn restore_state(&mut self, s: &[f64]) -> Result<()> {
        (**self).restore_state(s)
    }
}

/// Checks a state slice: exactly `len` values, all finite.
pub(crate) fn check_state(s: &[f64], len: usize) -> Result<()> {
    if s.len() != len {
        return Err(Error::StateLength {
            expected: len,
            got: s.len(),
        });
    }
    match s.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Error::NonFinite {
            what: "controller state",
            index: Some(i),
            value: s[i],
        }),
        None => Ok(()),
    }
}

/// Writes an optional 3-vector as `[flag, x, y, z]` (flag 1.0 when present).
pub(crate) fn put_option(out: &mut [f64], v: Option<Vec3>) {
    match v {
        Some(v) => {
            out[0] = 1.0;
            out[1..4].copy_from_slice(v.as_slice());
        }
        None => out[..4].fill(0.0),
    }
}

/// Reads an optional 3-vector written by [`put_option`].
pub(crate) fn get_option(s: &[f64]) -> Option<Vec3> {
    (s[0] != 0.0).then(|| Vec3::new(s[1], s[2], s[3]))
}

/// Writes a 3-vector into `out[..3]`.
pub(crate) fn put3(out: &mut [f64], v: &Vec3) {
    out[..3].copy_from_slice(v.as_slice());
}

/// Reads a 3-vector from `s[..3]`.
pub(crate) fn get3(s: &[f64]) -> Vec3 {
    Vec3::new(s[0], s[1], s[2])
}

/// A cursor writing a controller's internal state in order ([`Controller::save_state`]):
/// each value goes to the next free slots, so no offset is written by hand.
pub(crate) struct StateOut<'a> {
    out: &'a mut [f64],
    at: usize,
}

impl<'a> StateOut<'a> {
    /// A cursor at the start of `out`.
    pub(crate) fn new(out: &'a mut [f64]) -> Self {
        StateOut { out, at: 0 }
    }

    /// Writes the values of `v`.
    pub(crate) fn slice(&mut self, v: &[f64]) -> &mut Self {
        self.out[self.at..self.at + v.len()].copy_from_slice(v);
        self.at += v.len();
        self
    }

    /// Writes a 3-vector.
    pub(crate) fn vec3(&mut self, v: &Vec3) -> &mut Self {
        put3(&mut self.out[self.at..self.at + 3], v);
        self.at += 3;
        self
    }

    /// Writes an optional 3-vector as `[flag, x, y, z]` (flag 1.0 when present, all
    /// zero when absent).
    pub(crate) fn option(&mut self, v: Option<Vec3>) -> &mut Self {
        put_option(&mut self.out[self.at..self.at + 4], v);
        self.at += 4;
        self
    }

    /// The number of values written.
    pub(crate) fn len(&self) -> usize {
        self.at
    }
}

/// A cursor reading a state written by [`StateOut`], value by value in the same order.
pub(crate) struct StateIn<'a> {
    s: &'a [f64],
    at: usize,
}

impl<'a> StateIn<'a> {
    /// A cursor at the start of `s`.
    pub(crate) fn new(s: &'a [f64]) -> Self {
        StateIn { s, at: 0 }
    }

    /// The next `n` values.
    pub(crate) fn slice(&mut self, n: usize) -> &'a [f64] {
        let v = &self.s[self.at..self.at + n];
        self.at += n;
        v
    }

    /// The next 3-vector.
    pub(crate) fn vec3(&mut self) -> Vec3 {
        get3(self.slice(3))
    }

    /// The next optional 3-vector (`[flag, x, y, z]`).
    pub(crate) fn option(&mut self) -> Option<Vec3> {
        get_option(self.slice(4))
    }

    /// The number of values read.
    pub(crate) fn len(&self) -> usize {
        self.at
    }
}

/// `sgn` with `sgn(0) = 0`.
#[inline]
pub(crate) fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod reference_tests;
#[cfg(test)]
mod tests;
