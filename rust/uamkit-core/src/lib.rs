//! # uamkit-core
//!
//! Simulation and control of an unmanned aerial manipulator (UAM): a quadrotor
//! carrying a serial robot arm (Craig/modified Denavit–Hartenberg chain) and a
//! grasped payload, as specified in `SPEC.md` (reconstruction of *Robust Control for
//! Unmanned Aerial Manipulator Under Disturbances*).
//!
//! Conventions (SPEC §1): SI units; world frame W is ENU with z up and gravity
//! `-g e3`; body frame B is x forward, y left, z up, origin O at the rotor-plane centre.
//! Attitude is a unit quaternion `[w, x, y, z]` mapping B to W; Euler angles are ZYX.
//!
//! Module map, one concept each:
//! - [`arm`]: DH chain, mount, point masses, forward kinematics, joint trajectories.
//! - [`plant`]: the 13-state rigid-body plant with both thrust-line models, actuators.
//! - [`disturbance`]: external force/torque profiles, Dryden turbulence, gusts.
//! - [`integrate`]: fixed-step RK4 and adaptive Dormand–Prince 5(4).
//! - [`control`]: the controller interface and the paper's / standard controllers (the
//!   `no_std` crate [`uamkit_control`], re-exported, plus [`control::ControllerConfig`]).
//! - [`trajectory`]: position references with analytic derivatives.
//! - `scenario`: scenarios as validated data (TOML; feature `scenario`).
//! - `sim`: the multi-rate closed loop and its columnar log (feature `scenario`).
//! - `metrics`: RMSE, max error, settling time, effort, of a `sim::Log` (feature `scenario`).
//!
//! Cargo features (both default): `scenario` (the `scenario` and `sim` modules, TOML via
//! `toml`/`serde`, `Serialize`/`Deserialize` on the configuration types) and `parallel`
//! (`sim::run_batch` on rayon). Without them the crate is the plant, arm, disturbance,
//! integrator, trajectory and controller library (what the FMU uses).
//!
//! ```
//! # #[cfg(feature = "scenario")] {
//! use uamkit_core::scenario::Scenario;
//! let mut sc = Scenario::builtin("paper-attitude-s1").unwrap();
//! sc.duration = 0.5; // a short run
//! let log = uamkit_core::sim::simulate(&sc).unwrap();
//! assert_eq!(log.len(), 51);
//! # }
//! ```

#[macro_use]
mod tagged;

pub mod arm;
mod checks;
pub mod clock;
pub mod control;
pub mod disturbance;
pub mod error;
pub mod integrate;
pub mod lanes;
pub mod math;
pub mod metrics;
pub mod plant;
#[cfg(feature = "scenario")]
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod trajectory;

pub use error::{Error, Result};
/// The linear-algebra crate of the public API (re-exported so users match versions).
pub use nalgebra;
/// The `no_std` controller crate (also available as [`control`]).
pub use uamkit_control;

/// Standard gravity used throughout (SPEC §1), m/s².
pub const G: f64 = 9.81;
