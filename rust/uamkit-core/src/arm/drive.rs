//! One joint's drive (SPEC §11): the torque limit, the armature, viscous and Coulomb
//! friction and the optional soft limits, as the floating-base plant
//! ([`crate::plant::floating`]) applies them.

use crate::{Error, Result};

/// Rate scale `ω_c` of the smoothed Coulomb friction `τ_c tanh(θ̇ / ω_c)`, rad/s (SPEC §11).
pub const COULOMB_RATE: f64 = 0.01;

/// A joint's soft limits: beyond `[lower, upper]` a spring–damper pushes the joint back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower limit, rad.
    pub lower: f64,
    /// Upper limit, rad.
    pub upper: f64,
    /// Spring stiffness `k_lim` beyond a limit, N·m/rad.
    pub stiffness: f64,
    /// Damping `c_lim` beyond a limit, N·m·s/rad.
    pub damping: f64,
}

/// One joint's drive (SPEC §11): torque limit, armature, friction and optional limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointDrive {
    /// `τ_max`, N·m: applied torque `clamp(τ_cmd, ±τ_max)` (`inf` for no limit).
    pub torque_max: f64,
    /// Armature `I_a` (reflected rotor inertia), kg·m², added to the joint's diagonal of `M`.
    pub armature: f64,
    /// Viscous friction `b`, N·m·s/rad.
    pub viscous: f64,
    /// Coulomb friction `τ_c`, N·m (smoothed by `tanh(θ̇ / ω_c)`, [`COULOMB_RATE`]).
    pub coulomb: f64,
    /// Soft joint limits, if any.
    pub limits: Option<JointLimits>,
}

impl Default for JointDrive {
    /// An ideal drive: no torque limit, no armature, no friction, no limits.
    fn default() -> Self {
        JointDrive {
            torque_max: f64::INFINITY,
            armature: 0.0,
            viscous: 0.0,
            coulomb: 0.0,
            limits: None,
        }
    }
}

/// Each `(name, value, unit)` of joint `j` finite and `>= 0`, else the error naming
/// `{field}.{name}[{j}]`.
fn check_non_negative<const N: usize>(
    field: &str,
    j: usize,
    values: [(&str, f64, &str); N],
) -> Result<()> {
    for (name, v, unit) in values {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::invalid(
                format!("{field}.{name}[{j}]"),
                v,
                format!("a finite number >= 0 {unit}"),
            ));
        }
    }
    Ok(())
}

impl JointDrive {
    /// Applied drive torque for the command `command` (N·m): `clamp(command, ±τ_max)`.
    #[inline]
    pub fn apply(&self, command: f64) -> f64 {
        command.clamp(-self.torque_max, self.torque_max)
    }

    /// Whether the command (N·m) exceeds the torque limit (the drive saturates).
    #[inline]
    pub fn saturates(&self, command: f64) -> bool {
        command.abs() > self.torque_max
    }

    /// Friction torque at the joint rate `theta_dot` (rad/s), N·m:
    /// `-b θ̇ - τ_c tanh(θ̇ / ω_c)`.
    #[inline]
    pub fn friction(&self, theta_dot: f64) -> f64 {
        let mut t = -self.viscous * theta_dot;
        if self.coulomb != 0.0 {
            t -= self.coulomb * (theta_dot / COULOMB_RATE).tanh();
        }
        t
    }

    /// Joint-limit torque at `theta` (rad), `theta_dot` (rad/s), N·m: zero within the
    /// limits; beyond one, the spring–damper `-k (θ - limit) - c θ̇`, which only pushes
    /// back (it never pulls the joint further out: the stop cannot stick).
    #[inline]
    pub fn limit_torque(&self, theta: f64, theta_dot: f64) -> f64 {
        match &self.limits {
            Some(l) if theta > l.upper => {
                (-l.stiffness * (theta - l.upper) - l.damping * theta_dot).min(0.0)
            }
            Some(l) if theta < l.lower => {
                (-l.stiffness * (theta - l.lower) - l.damping * theta_dot).max(0.0)
            }
            _ => 0.0,
        }
    }

    /// Whether `theta` (rad) is beyond a limit (the limit is in contact).
    #[inline]
    pub fn at_limit(&self, theta: f64) -> bool {
        matches!(&self.limits, Some(l) if theta > l.upper || theta < l.lower)
    }

    /// The joint's generalized force for the applied drive torque `applied` (N·m) at
    /// `theta` (rad), `theta_dot` (rad/s): drive plus friction plus limit torque, N·m.
    #[inline]
    pub fn internal_torque(&self, applied: f64, theta: f64, theta_dot: f64) -> f64 {
        applied + self.friction(theta_dot) + self.limit_torque(theta, theta_dot)
    }

    /// Checks every field; `field` is the dotted prefix (e.g. `arm.drive`), `j` the joint.
    pub fn validate(&self, field: &str, j: usize) -> Result<()> {
        if self.torque_max.is_nan() || self.torque_max <= 0.0 {
            return Err(Error::invalid(
                format!("{field}.torque_max[{j}]"),
                self.torque_max,
                "a torque > 0 N·m (inf for no limit)",
            ));
        }
        check_non_negative(
            field,
            j,
            [
                ("armature", self.armature, "kg·m²"),
                ("viscous", self.viscous, "N·m·s/rad"),
                ("coulomb", self.coulomb, "N·m"),
            ],
        )?;
        if let Some(l) = &self.limits {
            if !(l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper) {
                return Err(Error::invalid(
                    format!("{field}.limits[{j}]"),
                    format!("[{}, {}]", l.lower, l.upper),
                    "finite [lower, upper] with lower < upper, rad",
                ));
            }
            check_non_negative(
                field,
                j,
                [
                    ("limit_stiffness", l.stiffness, "N·m/rad"),
                    ("limit_damping", l.damping, "N·m·s/rad"),
                ],
            )?;
        }
        Ok(())
    }
}
