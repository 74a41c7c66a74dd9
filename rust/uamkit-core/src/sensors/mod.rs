//! Sensing, estimation and delay in the loop (SPEC §10).
//!
//! With a `[sensors]` table in the scenario the controllers see a [`Measured`] built by
//! [`Sensors`] instead of the true state:
//!
//! - gyro `ω_m = Ω + b_g + n_g` and accelerometer `a_m = Rᵀ(Ẍ + g e3) + b_a + n_a` at the
//!   inner rate, white noise of density σ (`N(0, σ²/Δt)` per sample), bias random walks
//!   (`b ← b + N(0, σ_b² Δt)`), quantisation and saturation ([`InertialSpec`]);
//! - a position/velocity source at its own rate with dropouts ([`PositionSpec`]);
//! - attitude `truth+noise` or `estimated` by an [`AttitudeEstimator`] ([`Mahony`] by
//!   default) with yaw from the attitude source ([`AttitudeSpec`]);
//! - a latency of whole inner steps per stream, with optional jitter that never
//!   reorders samples.
//!
//! Every stream has its own seeded generator (SplitMix64, the Dryden turbulence's),
//! derived from `sensors.seed`. With every σ, bias and latency zero (profile `ideal`)
//! the measurement equals the true state bit for bit.
//!
//! ```
//! use uamkit_core::math::Vec3;
//! use uamkit_core::plant::State;
//! use uamkit_core::sim::sensors::{Profile, Sensors};
//!
//! let spec = Profile::MocapLab.spec();
//! let mut sensors = Sensors::new(&spec, 0.001, 0.0, 9.81).unwrap();
//! let hover = State::default();
//! // At rest: Ẍ = 0, so the accelerometer reads about +g along z_B.
//! let r = sensors.measure(0.0, &hover, &Vec3::zeros()).unwrap();
//! assert!((r.accel.z - 9.81).abs() < 0.1);
//! assert!((r.measured.x - hover.x).norm() < 0.01);
//! ```
//!
//! [`Measured`]: crate::control::Measured

mod config;
mod delay;
pub mod encoders;
mod estimator;
mod noise;
mod profiles;
mod set;
mod spec;

pub use config::{
    latency_steps, period_steps, AttitudeConfig, EncoderConfig, InertialConfig, PositionConfig,
    SensorsConfig, MAX_JITTER, MAX_LATENCY,
};
pub use estimator::{AttitudeEstimate, AttitudeEstimator, EstimatorInput, Mahony};
pub use profiles::Profile;
pub use set::{Reading, Sensors};
pub use spec::{AttitudeMode, AttitudeSpec, EncoderSpec, InertialSpec, PositionSpec, SensorSpec};

#[cfg(all(test, feature = "scenario"))]
mod tests;
