//! One logged instant of a run ([`Sample`]): everything the loop knows at a log tick.
//! The [`Log`](super::Log) records samples through its column table
//! ([`COLUMNS`](super::COLUMNS)); a sample knows nothing of the log.

use crate::arm::MAX_JOINTS;
use crate::control::Estimates;
use crate::math::Vec3;
use crate::plant::{Input, MassProperties, State};
use crate::trajectory::RefPoint;

use super::sensors::Reading;

/// Everything known at one tick of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Plant state (true).
    pub state: State,
    /// ZYX Euler angles of `state.q`, rad.
    pub euler: Vec3,
    /// Position reference.
    pub reference: RefPoint,
    /// The controller's attitude reference `Φ_r`, rad.
    pub attitude_ref: Vec3,
    /// Input applied over the next inner step (after the actuators).
    pub input: Input,
    /// External force on O, N (W).
    pub f_ext: Vec3,
    /// External pure moment, N·m (B).
    pub tau_ext: Vec3,
    /// The controller's estimates.
    pub estimates: Estimates,
    /// Mass properties of the vehicle now.
    pub mass: MassProperties,
    /// What the controllers were given at this tick (the sensors' reading, delivered
    /// after its latency; without sensors, the true state and specific force).
    pub sensed: Reading,
    /// The joints of a torque-actuated arm (`None` with a prescribed arm).
    pub joints: Option<JointSample>,
}

/// The actuated arm's joints at one tick (SPEC §11), per joint `0..n`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointSample {
    /// Number of joints `n`.
    pub n: usize,
    /// Joint angles `θ`, rad (true).
    pub theta: [f64; MAX_JOINTS],
    /// Joint rates `θ̇`, rad/s (true).
    pub theta_dot: [f64; MAX_JOINTS],
    /// The joint reference `θ_r`, rad.
    pub theta_ref: [f64; MAX_JOINTS],
    /// Encoder angles `θ_m` the arm controller saw, rad.
    pub theta_m: [f64; MAX_JOINTS],
    /// Joint rates `θ̇_m` the arm controller saw, rad/s.
    pub theta_dot_m: [f64; MAX_JOINTS],
    /// Commanded joint torques `τ_cmd`, N·m, held over the next inner step.
    pub tau_cmd: [f64; MAX_JOINTS],
    /// Applied joint torques `clamp(τ_cmd, ±τ_max)`, N·m.
    pub tau: [f64; MAX_JOINTS],
    /// 1.0 where the drive saturates (`|τ_cmd| > τ_max`), else 0.0.
    pub saturated: [f64; MAX_JOINTS],
    /// 1.0 where the joint is beyond a soft limit, else 0.0.
    pub at_limit: [f64; MAX_JOINTS],
}
