//! Position references `X_d(t)` with analytic first and second derivatives (SPEC §6).
//!
//! All positions are in the world frame W (ENU, m); velocities in m/s, accelerations
//! in m/s²; yaw `ψ_d` in rad.

use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::{Error, Result};

/// One sample of a reference: position, velocity, acceleration (W) and yaw.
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
    /// A motionless reference at `pos` with yaw `yaw`.
    pub fn fixed(pos: Vec3, yaw: f64) -> Self {
        RefPoint {
            pos,
            vel: Vec3::zeros(),
            acc: Vec3::zeros(),
            yaw,
        }
    }
}

/// A reference trajectory, as data (TOML: `[trajectory] type = "..."`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TrajectoryConfig {
    /// The paper reference `X_d = (2 sin 0.2t, 2(1 - cos 0.2t), 1.5 - cos 0.1t)`, `ψ_d = 0`.
    Paper,
    /// Hold a fixed position (m, W) and yaw (rad).
    Hover {
        /// Position, m (W).
        #[serde(default)]
        position: [f64; 3],
        /// Yaw, rad.
        #[serde(default)]
        yaw: f64,
    },
}

impl TrajectoryConfig {
    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        match self {
            TrajectoryConfig::Paper => Ok(()),
            TrajectoryConfig::Hover { position, yaw } => {
                check_finite3(&format!("{field}.position"), position)?;
                check_finite(&format!("{field}.yaw"), *yaw)
            }
        }
    }

    /// Builds the evaluable trajectory (validates first).
    pub fn build(&self) -> Result<Trajectory> {
        self.validate("trajectory")?;
        Ok(Trajectory {
            config: self.clone(),
        })
    }
}

/// An evaluable reference trajectory, built from a [`TrajectoryConfig`].
#[derive(Debug, Clone)]
pub struct Trajectory {
    config: TrajectoryConfig,
}

impl Trajectory {
    /// Evaluates the reference at time `t` (s).
    pub fn eval(&self, t: f64) -> RefPoint {
        match &self.config {
            TrajectoryConfig::Paper => paper(t),
            TrajectoryConfig::Hover { position, yaw } => {
                RefPoint::fixed(Vec3::from(*position), *yaw)
            }
        }
    }
}

/// The paper reference (SPEC §6).
pub fn paper(t: f64) -> RefPoint {
    let (s2, c2) = (0.2 * t).sin_cos();
    let (s1, c1) = (0.1 * t).sin_cos();
    RefPoint {
        pos: Vec3::new(2.0 * s2, 2.0 * (1.0 - c2), 1.5 - c1),
        vel: Vec3::new(0.4 * c2, 0.4 * s2, 0.1 * s1),
        acc: Vec3::new(-0.08 * s2, 0.08 * c2, 0.01 * c1),
        yaw: 0.0,
    }
}

pub(crate) fn check_finite(field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "a finite number"))
    }
}

pub(crate) fn check_finite3(field: &str, v: &[f64; 3]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        check_finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of position/velocity match the analytic derivatives.
    pub(crate) fn check_derivatives(tr: &Trajectory, ts: &[f64]) {
        let h = 1e-5;
        for &t in ts {
            let (a, b, c) = (tr.eval(t - h), tr.eval(t), tr.eval(t + h));
            let v = (c.pos - a.pos) / (2.0 * h);
            let acc = (c.vel - a.vel) / (2.0 * h);
            assert!(
                (v - b.vel).norm() < 1e-6,
                "vel at t={t}: fd {v:?} vs {:?}",
                b.vel
            );
            assert!(
                (acc - b.acc).norm() < 1e-6,
                "acc at t={t}: fd {acc:?} vs {:?}",
                b.acc
            );
        }
    }

    #[test]
    fn paper_derivatives() {
        let tr = TrajectoryConfig::Paper.build().unwrap();
        check_derivatives(&tr, &[0.0, 1.3, 10.0, 33.3, 50.0]);
        let p0 = tr.eval(0.0);
        assert!((p0.pos - Vec3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
    }
}
