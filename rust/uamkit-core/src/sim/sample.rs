//! One logged instant of a run ([`Sample`]): everything the loop knows at a log tick.
//! The [`Log`](super::Log) records samples through its column table
//! ([`COLUMNS`](super::COLUMNS)); a sample knows nothing of the log.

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
}
