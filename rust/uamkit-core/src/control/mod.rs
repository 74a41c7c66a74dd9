//! Controllers (SPEC §5): one interface, an outer (position) update at the outer rate
//! (100 Hz by default) that returns the total thrust and an attitude reference, and an
//! inner (attitude) update at the inner rate (1 kHz) that returns body torques.
//!
//! Every controller is discrete-time with explicit internal state and [`Controller::reset`];
//! no update allocates.

use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::trajectory::RefPoint;
use crate::Result;

mod baseline;
mod filter;
mod pid;
mod proposed;
mod se3;

pub use baseline::{Baseline, BaselineGains};
pub use filter::DirtyDerivative;
pub use pid::{Pid, PidGains};
pub use proposed::{Proposed, ProposedGains};
pub use se3::{se3_errors, Se3, Se3Gains};

/// What a controller measures: the plant state at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Time, s.
    pub t: f64,
    /// Position of O, m (W).
    pub x: Vec3,
    /// Velocity of O, m/s (W).
    pub v: Vec3,
    /// Attitude, body to world.
    pub q: UnitQuaternion<f64>,
    /// ZYX Euler angles `[φ, θ, ψ]`, rad, derived from `q` (SPEC §1).
    pub euler: Vec3,
    /// Body rates `[p, q, r]`, rad/s (B).
    pub omega: Vec3,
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
}

impl<C: Controller + ?Sized> Controller for Box<C> {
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
}

/// A controller and its gains, as data (TOML `[controller] type = "..."`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum ControllerConfig {
    /// The paper's proposed controller (SPEC §5a).
    Proposed(ProposedGains),
    /// The reconstructed baseline "\[23\]" (SPEC §5b).
    Baseline(BaselineGains),
    /// Geometric tracking control on SE(3) (Lee, Leok, McClamroch 2010; SPEC §5c).
    #[serde(rename = "se3")]
    Se3(Se3Gains),
    /// PX4-style cascaded P/PID (SPEC §5c).
    #[serde(rename = "pid")]
    Pid(PidGains),
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig::Proposed(ProposedGains::default())
    }
}

impl ControllerConfig {
    /// The accepted `type` names.
    pub const NAMES: &'static [&'static str] = &["proposed", "baseline", "se3", "pid"];

    /// Default configuration of the controller called `name`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "proposed" => Ok(ControllerConfig::Proposed(ProposedGains::default())),
            "baseline" => Ok(ControllerConfig::Baseline(BaselineGains::default())),
            "se3" => Ok(ControllerConfig::Se3(Se3Gains::default())),
            "pid" => Ok(ControllerConfig::Pid(PidGains::default())),
            _ => Err(crate::Error::Unknown {
                kind: "controller".into(),
                name: name.into(),
                known: Self::NAMES.join(", "),
            }),
        }
    }

    /// The `type` name.
    pub fn name(&self) -> &'static str {
        match self {
            ControllerConfig::Proposed(_) => "proposed",
            ControllerConfig::Baseline(_) => "baseline",
            ControllerConfig::Se3(_) => "se3",
            ControllerConfig::Pid(_) => "pid",
        }
    }

    /// Checks every gain; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        match self {
            ControllerConfig::Proposed(g) => g.validate(field),
            ControllerConfig::Baseline(g) => g.validate(field),
            ControllerConfig::Se3(g) => g.validate(field),
            ControllerConfig::Pid(g) => g.validate(field),
        }
    }

    /// Builds the controller for the given nominal model (validates first).
    pub fn build(&self, nominal: &Nominal) -> Result<Box<dyn Controller>> {
        self.validate("controller")?;
        Ok(match self {
            ControllerConfig::Proposed(g) => Box::new(Proposed::new(g.clone(), *nominal)),
            ControllerConfig::Baseline(g) => Box::new(Baseline::new(g.clone(), *nominal)),
            ControllerConfig::Se3(g) => Box::new(Se3::new(g.clone(), *nominal)),
            ControllerConfig::Pid(g) => Box::new(Pid::new(g.clone(), *nominal)),
        })
    }
}

/// Checks that `v` is finite and strictly positive.
pub(crate) fn check_positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(crate::Error::invalid(field, v, "a finite number > 0"))
    }
}

/// Checks that `v` is finite and non-negative.
pub(crate) fn check_non_negative(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(crate::Error::invalid(field, v, "a finite number >= 0"))
    }
}

/// `Ψ(ψ)` of SPEC §5a, so that `R e3 = Ψ Θ`.
#[inline]
pub(crate) fn psi_matrix(psi: f64) -> crate::math::Mat3 {
    let (s, c) = psi.sin_cos();
    crate::math::Mat3::new(c, s, 0.0, s, -c, 0.0, 0.0, 0.0, 1.0)
}

/// Body rates `Ω` (rad/s, B) of a frame whose ZYX Euler angles `Φ = [φ, θ, ψ]` (rad)
/// change at `Φ̇` (rad/s): `p = φ̇ - sθ ψ̇`, `q = cφ θ̇ + sφ cθ ψ̇`, `r = -sφ θ̇ + cφ cθ ψ̇`.
#[inline]
pub(crate) fn euler_rate_to_body(euler: &Vec3, rate: &Vec3) -> Vec3 {
    let (sp, cp) = euler.x.sin_cos();
    let (st, ct) = euler.y.sin_cos();
    Vec3::new(
        rate.x - st * rate.z,
        cp * rate.y + sp * ct * rate.z,
        -sp * rate.y + cp * ct * rate.z,
    )
}

/// `a` wrapped into `(-π, π]`, rad.
#[inline]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::quat_from_euler;

    #[test]
    fn euler_rate_map_matches_finite_difference() {
        // Ω = vee(Rᵀ Ṙ) by central differences of R(Φ(t)), Φ(t) = Φ0 + t Φ̇.
        let e0 = Vec3::new(0.3, -0.4, 1.1);
        let de = Vec3::new(0.7, -0.2, 0.5);
        let h = 1e-6;
        let r = |t: f64| {
            quat_from_euler(&(e0 + de * t))
                .to_rotation_matrix()
                .into_inner()
        };
        let rdot = (r(h) - r(-h)) / (2.0 * h);
        let w = r(0.0).transpose() * rdot;
        let fd = Vec3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        assert!((euler_rate_to_body(&e0, &de) - fd).norm() < 1e-8, "{fd:?}");
    }

    #[test]
    fn names_round_trip_and_wrap() {
        for name in ControllerConfig::NAMES {
            assert_eq!(ControllerConfig::from_name(name).unwrap().name(), *name);
        }
        assert!((wrap_angle(3.5) - (3.5 - 2.0 * std::f64::consts::PI)).abs() < 1e-15);
        assert_eq!(wrap_angle(std::f64::consts::PI), std::f64::consts::PI);
        assert_eq!(wrap_angle(-std::f64::consts::PI), std::f64::consts::PI);
        assert!((wrap_angle(-0.2) + 0.2).abs() < 1e-15);
    }
}
