//! The resolved sensor parameters (SPEC §10): what a [`Profile`](super::Profile) and the
//! scenario's overrides ([`SensorsConfig`](super::SensorsConfig)) resolve into, and what
//! the sensor models ([`Sensors`](super::Sensors)) run on. Plain data: no validation, no
//! serde beyond [`AttitudeMode`]'s name.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

pub use super::encoders::EncoderSpec;

/// How the controllers' attitude is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum AttitudeMode {
    /// The attitude source: the true attitude turned by a small random rotation
    /// `exp([n_R]×)`, `n_R ~ N(0, σ_R² I)` (rad, B), at the source's rate.
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "truth+noise"))]
    TruthNoise,
    /// The [`Mahony`](super::Mahony) filter on the gyro and accelerometer, with yaw from
    /// the attitude source; initialised at the true attitude.
    #[cfg_attr(feature = "serde", serde(rename = "estimated"))]
    Estimated,
}

/// Resolved parameters of a three-axis inertial sensor (gyro: rad/s; accelerometer:
/// m/s²), sampled at the inner rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialSpec {
    /// White-noise density `σ`, unit/√Hz (per-sample standard deviation `σ/√Δt`).
    pub noise_density: f64,
    /// Bias random-walk density `σ_b`, unit/√s (`b ← b + N(0, σ_b² Δt)`).
    pub bias_walk: f64,
    /// Initial bias `b₀`, unit (B).
    pub bias0: [f64; 3],
    /// Quantisation step, unit; 0 = none.
    pub quantization: f64,
    /// Saturation `|y_i| ≤ s`, unit; 0 = none.
    pub saturation: f64,
    /// Latency `d`, s (a multiple of the inner step).
    pub latency: f64,
    /// Extra latency, uniform in `0..=jitter` inner steps per sample.
    pub jitter: u32,
}

/// Resolved parameters of the position/velocity source (motion capture, GNSS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionSpec {
    /// Sample rate, Hz; 0 = every inner step.
    pub rate: f64,
    /// Position noise `σ_p`, m per axis (W).
    pub sigma_position: f64,
    /// Velocity noise `σ_v`, m/s per axis (W).
    pub sigma_velocity: f64,
    /// Probability that a sample is lost (the last one is held), in [0, 1).
    pub dropout: f64,
    /// Latency `d`, s.
    pub latency: f64,
    /// Extra latency, uniform in `0..=jitter` inner steps per sample.
    pub jitter: u32,
}

/// Resolved parameters of the attitude source and estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSpec {
    /// `truth+noise` or `estimated`.
    pub mode: AttitudeMode,
    /// Rate of the attitude source, Hz; 0 = every inner step.
    pub rate: f64,
    /// Attitude-source noise `σ_R`, rad per axis (B).
    pub sigma: f64,
    /// Mahony proportional gain `k_p`, 1/s.
    pub k_p: f64,
    /// Mahony integral gain `k_i`, 1/s².
    pub k_i: f64,
    /// Latency of the attitude source `d`, s.
    pub latency: f64,
    /// Extra latency, uniform in `0..=jitter` inner steps per sample.
    pub jitter: u32,
}

/// Every sensor parameter, resolved from a profile and the scenario's overrides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSpec {
    /// Seed of the sensor streams.
    pub seed: u64,
    /// Gyro, rad/s.
    pub gyro: InertialSpec,
    /// Accelerometer (specific force), m/s².
    pub accel: InertialSpec,
    /// Position/velocity source.
    pub position: PositionSpec,
    /// Attitude source and estimator.
    pub attitude: AttitudeSpec,
    /// Joint encoders of a torque-actuated arm (SPEC §11).
    pub encoders: EncoderSpec,
}
