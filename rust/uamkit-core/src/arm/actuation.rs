//! How the arm's joints move (SPEC §11), as scenario data: `arm.actuation`, the joint
//! drives `[arm.drive]` and the link inertias (the arm controller `[arm.controller]` is
//! [`crate::control::ArmControllerConfig`]).
//!
//! `"prescribed"` (the default) is SPEC §2–3: the joints follow `arm.joints` exactly and
//! none of the fields below enters the model (they are still validated, so a scenario can
//! switch between the two modes with one override). `"torque"` makes the joints states of
//! the floating-base plant ([`crate::plant::floating`]) driven by the arm controller.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use super::drive::{JointDrive, JointLimits};
use crate::{Error, Result};

/// How the joints move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Actuation {
    /// The joints follow `arm.joints` exactly (infinitely strong servos, SPEC §2).
    #[default]
    Prescribed,
    /// The joints are driven by torque-limited servos and the arm controller (SPEC §11).
    Torque,
}

impl Actuation {
    /// Whether this is the default, [`Actuation::Prescribed`].
    pub fn is_prescribed(&self) -> bool {
        *self == Actuation::Prescribed
    }
}

/// One value for every joint, or one per joint.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(untagged))]
pub enum PerJoint {
    /// The same value for every joint.
    All(f64),
    /// One value per joint, in DH-row order of the actuated joints.
    Each(Vec<f64>),
}

impl PerJoint {
    /// The value of joint `j` of `n`; errors (naming `field`) if a list is not `n` long.
    fn values(&self, field: &str, n: usize) -> Result<Vec<f64>> {
        match self {
            PerJoint::All(v) => Ok(vec![*v; n]),
            PerJoint::Each(v) if v.len() == n => Ok(v.clone()),
            PerJoint::Each(v) => Err(Error::invalid(
                field,
                format!("{} values", v.len()),
                format!("one number for every joint or a list of {n}, one per joint"),
            )),
        }
    }
}

/// The joint drives `[arm.drive]` (SPEC §11): applied torque `clamp(τ_cmd, ±τ_max)`,
/// armature, viscous and Coulomb friction, optional soft limits. Every per-joint field
/// takes one number for all joints or a list with one per joint. The defaults are a
/// Dynamixel XM430-W350-class servo (see docs/model.md).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct DriveConfig {
    /// Torque limit `τ_max`, N·m (> 0; `inf` for none). Default 4.1 (XM430-W350 stall
    /// torque at 12 V).
    pub torque_max: PerJoint,
    /// Armature `I_a` (reflected rotor inertia), kg·m² (>= 0). Default 0.012.
    pub armature: PerJoint,
    /// Viscous friction `b`, N·m·s/rad (>= 0). Default 0.02.
    pub viscous: PerJoint,
    /// Coulomb friction `τ_c`, N·m (>= 0; smoothed by `tanh(θ̇ / 0.01 rad/s)`). Default 0.03.
    pub coulomb: PerJoint,
    /// Soft joint limits `[lower, upper]`, rad, one pair per joint; absent: none.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub limits: Option<Vec<[f64; 2]>>,
    /// Limit spring stiffness `k_lim` beyond a limit, N·m/rad (>= 0). Default 50.
    pub limit_stiffness: PerJoint,
    /// Limit damping `c_lim` beyond a limit, N·m·s/rad (>= 0). Default 1.
    pub limit_damping: PerJoint,
}

impl DriveConfig {
    /// Default `τ_max`, N·m.
    pub const TORQUE_MAX: f64 = 4.1;
    /// Default armature, kg·m².
    pub const ARMATURE: f64 = 0.012;
    /// Default viscous friction, N·m·s/rad.
    pub const VISCOUS: f64 = 0.02;
    /// Default Coulomb friction, N·m.
    pub const COULOMB: f64 = 0.03;
    /// Default limit stiffness, N·m/rad.
    pub const LIMIT_STIFFNESS: f64 = 50.0;
    /// Default limit damping, N·m·s/rad.
    pub const LIMIT_DAMPING: f64 = 1.0;

    /// Whether every field has its default (it is then left out of a written scenario).
    pub fn is_default(&self) -> bool {
        *self == DriveConfig::default()
    }

    /// The validated drives of `n` joints; `field` is the dotted prefix (`arm.drive`).
    pub fn drives(&self, field: &str, n: usize) -> Result<Vec<JointDrive>> {
        let get = |name: &str, v: &PerJoint| v.values(&format!("{field}.{name}"), n);
        let torque_max = get("torque_max", &self.torque_max)?;
        let armature = get("armature", &self.armature)?;
        let viscous = get("viscous", &self.viscous)?;
        let coulomb = get("coulomb", &self.coulomb)?;
        let stiffness = get("limit_stiffness", &self.limit_stiffness)?;
        let damping = get("limit_damping", &self.limit_damping)?;
        if let Some(l) = &self.limits {
            if l.len() != n {
                return Err(Error::invalid(
                    format!("{field}.limits"),
                    format!("{} pairs", l.len()),
                    format!("{n} [lower, upper] pairs, one per joint"),
                ));
            }
        }
        let mut out = Vec::with_capacity(n);
        for j in 0..n {
            let d = JointDrive {
                torque_max: torque_max[j],
                armature: armature[j],
                viscous: viscous[j],
                coulomb: coulomb[j],
                limits: self.limits.as_ref().map(|l| JointLimits {
                    lower: l[j][0],
                    upper: l[j][1],
                    stiffness: stiffness[j],
                    damping: damping[j],
                }),
            };
            d.validate(field, j)?;
            // Validated even without limits (a typo must not wait for the limits).
            for (name, v) in [
                ("limit_stiffness", stiffness[j]),
                ("limit_damping", damping[j]),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Error::invalid(
                        format!("{field}.{name}[{j}]"),
                        v,
                        "a finite number >= 0",
                    ));
                }
            }
            out.push(d);
        }
        Ok(out)
    }
}

impl Default for DriveConfig {
    fn default() -> Self {
        DriveConfig {
            torque_max: PerJoint::All(Self::TORQUE_MAX),
            armature: PerJoint::All(Self::ARMATURE),
            viscous: PerJoint::All(Self::VISCOUS),
            coulomb: PerJoint::All(Self::COULOMB),
            limits: None,
            limit_stiffness: PerJoint::All(Self::LIMIT_STIFFNESS),
            limit_damping: PerJoint::All(Self::LIMIT_DAMPING),
        }
    }
}

/// Checks link inertias: none, or one diagonal per link mass (`segments`), each finite,
/// >= 0 and satisfying the triangle inequality; `field` names them (`arm.link_inertias`).
pub fn check_link_inertias(field: &str, inertias: &[[f64; 3]], segments: usize) -> Result<()> {
    if !inertias.is_empty() && inertias.len() != segments {
        return Err(Error::invalid(
            field,
            format!("{} inertias", inertias.len()),
            format!("{segments} inertias, one per link mass (or none)"),
        ));
    }
    for (i, d) in inertias.iter().enumerate() {
        for (k, v) in d.iter().enumerate() {
            if !(v.is_finite() && *v >= 0.0) {
                return Err(Error::invalid(
                    format!("{field}[{i}][{k}]"),
                    v,
                    "a finite inertia >= 0 kg·m²",
                ));
            }
        }
        let [a, b, c] = *d;
        if a + b < c || a + c < b || b + c < a {
            return Err(Error::invalid(
                format!("{field}[{i}]"),
                format!("{d:?}"),
                "principal moments satisfying the triangle inequality (each <= sum of \
                 the others)",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_number_is_every_joints_and_a_list_is_one_per_joint() {
        let d = DriveConfig {
            torque_max: PerJoint::Each(vec![1.0, 2.0, 3.0]),
            ..DriveConfig::default()
        };
        let drives = d.drives("arm.drive", 3).unwrap();
        assert_eq!(
            drives.iter().map(|d| d.torque_max).collect::<Vec<_>>(),
            [1.0, 2.0, 3.0]
        );
        assert!(drives.iter().all(|d| d.armature == DriveConfig::ARMATURE));
        assert!(drives.iter().all(|d| d.limits.is_none()));
        let e = d.drives("arm.drive", 2).unwrap_err().to_string();
        assert!(
            e.contains("arm.drive.torque_max") && e.contains("3 values"),
            "{e}"
        );
    }

    #[test]
    fn bad_values_name_the_field_and_the_joint() {
        let d = DriveConfig {
            viscous: PerJoint::Each(vec![0.1, -0.1]),
            ..DriveConfig::default()
        };
        let e = d.drives("arm.drive", 2).unwrap_err().to_string();
        assert!(
            e.contains("arm.drive.viscous[1]") && e.contains("-0.1"),
            "{e}"
        );
        let d = DriveConfig {
            limits: Some(vec![[0.0, 1.0], [1.0, -1.0]]),
            ..DriveConfig::default()
        };
        let e = d.drives("arm.drive", 2).unwrap_err().to_string();
        assert!(e.contains("arm.drive.limits[1]"), "{e}");
        let d = DriveConfig {
            limit_damping: PerJoint::All(f64::NAN),
            ..DriveConfig::default()
        };
        let e = d.drives("arm.drive", 1).unwrap_err().to_string();
        assert!(e.contains("arm.drive.limit_damping[0]"), "{e}");
        let d = DriveConfig {
            torque_max: PerJoint::All(0.0),
            ..DriveConfig::default()
        };
        let e = d.drives("arm.drive", 1).unwrap_err().to_string();
        assert!(e.contains("arm.drive.torque_max[0]"), "{e}");
    }
}
