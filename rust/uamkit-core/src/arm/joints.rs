//! Prescribed joint trajectories `θ(t)`, `θ̇(t)`, `θ̈(t)` (SPEC §2: the servos are ideal).

use serde::{Deserialize, Serialize};

use crate::trajectory::check_finite;
use crate::{Error, Result};

use super::MAX_JOINTS;

/// Joint angles (rad), rates (rad/s) and accelerations (rad/s²) at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Number of joints in use.
    pub n: usize,
    /// Angles, rad.
    pub q: [f64; MAX_JOINTS],
    /// Rates, rad/s.
    pub qd: [f64; MAX_JOINTS],
    /// Accelerations, rad/s².
    pub qdd: [f64; MAX_JOINTS],
}

/// A joint trajectory, as data (TOML `[arm.joints] type = "..."`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum JointTrajectoryConfig {
    /// Paper Eq. 48: `θ1 = 0.01π t`, `θ2 = 0.01π(25 - t)`, `θ3 = 0.01π(1.2 t - 60)` (3 joints).
    #[default]
    Paper,
    /// Fixed angles, rad.
    Fixed {
        /// One angle per joint, rad.
        angles: Vec<f64>,
    },
}

impl JointTrajectoryConfig {
    /// Number of joints this trajectory drives.
    pub fn joints(&self) -> usize {
        match self {
            JointTrajectoryConfig::Paper => 3,
            JointTrajectoryConfig::Fixed { angles } => angles.len(),
        }
    }

    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str, joints: usize) -> Result<()> {
        if self.joints() != joints {
            return Err(Error::invalid(
                field,
                format!("a trajectory for {} joints", self.joints()),
                format!("{joints} joints, as many as the DH table's joint rows"),
            ));
        }
        match self {
            JointTrajectoryConfig::Paper => Ok(()),
            JointTrajectoryConfig::Fixed { angles } => {
                for (i, a) in angles.iter().enumerate() {
                    check_finite(&format!("{field}.angles[{i}]"), *a)?;
                }
                Ok(())
            }
        }
    }

    /// Builds the evaluable trajectory.
    pub fn build(&self) -> Result<JointTrajectory> {
        if self.joints() > MAX_JOINTS {
            return Err(Error::invalid(
                "arm.joints",
                self.joints(),
                format!("at most {MAX_JOINTS} joints"),
            ));
        }
        Ok(JointTrajectory {
            config: self.clone(),
        })
    }
}

/// An evaluable joint trajectory.
#[derive(Debug, Clone)]
pub struct JointTrajectory {
    config: JointTrajectoryConfig,
}

impl JointTrajectory {
    /// Evaluates angles, rates and accelerations at time `t` (s).
    pub fn eval(&self, t: f64) -> JointState {
        let mut js = JointState {
            n: self.config.joints(),
            ..Default::default()
        };
        match &self.config {
            JointTrajectoryConfig::Paper => {
                let k = 0.01 * std::f64::consts::PI;
                js.q[..3].copy_from_slice(&[k * t, k * (25.0 - t), k * (1.2 * t - 60.0)]);
                js.qd[..3].copy_from_slice(&[k, -k, 1.2 * k]);
            }
            JointTrajectoryConfig::Fixed { angles } => js.q[..angles.len()].copy_from_slice(angles),
        }
        js
    }
}
