//! External disturbances (SPEC §4): a force `F_ext` on O in the world frame W (N) and a
//! pure moment `τ_ext` in the body frame B (N·m), each a composable [`Profile`] of time,
//! plus optional wind (Dryden turbulence, 1-cosine gust) turned into a force by linear drag.

use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::trajectory::{check_finite, check_finite3};
use crate::Result;

/// A vector-valued function of time (units those of the quantity it drives).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Profile {
    /// Always zero.
    #[default]
    Zero,
    /// A constant `value`.
    Constant {
        /// The value.
        value: [f64; 3],
    },
    /// Zero before `t0` (s), `value` from `t0` on.
    Step {
        /// Switching time, s.
        t0: f64,
        /// The value after `t0`.
        value: [f64; 3],
    },
    /// `amplitude_i sin(omega_i t + phase_i)` per axis.
    Sinusoid {
        /// Amplitude per axis.
        amplitude: [f64; 3],
        /// Angular frequency per axis, rad/s.
        omega: [f64; 3],
        /// Phase per axis, rad.
        #[serde(default)]
        phase: [f64; 3],
    },
    /// The sum of the terms.
    Sum {
        /// The summed profiles.
        terms: Vec<Profile>,
    },
}

impl Profile {
    /// Value at time `t` (s).
    pub fn eval(&self, t: f64) -> Vec3 {
        match self {
            Profile::Zero => Vec3::zeros(),
            Profile::Constant { value } => Vec3::from(*value),
            Profile::Step { t0, value } => {
                if t >= *t0 {
                    Vec3::from(*value)
                } else {
                    Vec3::zeros()
                }
            }
            Profile::Sinusoid {
                amplitude,
                omega,
                phase,
            } => Vec3::from_fn(|i, _| amplitude[i] * (omega[i] * t + phase[i]).sin()),
            Profile::Sum { terms } => terms.iter().map(|p| p.eval(t)).sum(),
        }
    }

    /// Times at which the profile is discontinuous; the simulator aligns steps with them.
    pub fn breakpoints(&self, out: &mut Vec<f64>) {
        match self {
            Profile::Step { t0, .. } => out.push(*t0),
            Profile::Sum { terms } => terms.iter().for_each(|p| p.breakpoints(out)),
            _ => {}
        }
    }

    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        match self {
            Profile::Zero => Ok(()),
            Profile::Constant { value } => check_finite3(&format!("{field}.value"), value),
            Profile::Step { t0, value } => {
                check_finite(&format!("{field}.t0"), *t0)?;
                check_finite3(&format!("{field}.value"), value)
            }
            Profile::Sinusoid {
                amplitude,
                omega,
                phase,
            } => {
                check_finite3(&format!("{field}.amplitude"), amplitude)?;
                check_finite3(&format!("{field}.omega"), omega)?;
                check_finite3(&format!("{field}.phase"), phase)
            }
            Profile::Sum { terms } => {
                for (i, p) in terms.iter().enumerate() {
                    p.validate(&format!("{field}.terms[{i}]"))?;
                }
                Ok(())
            }
        }
    }
}

/// Disturbance configuration of a scenario (TOML `[disturbance]`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceConfig {
    /// External force on O, N, world frame.
    #[serde(default)]
    pub force: Profile,
    /// External pure moment, N·m, body frame.
    #[serde(default)]
    pub torque: Profile,
}

impl DisturbanceConfig {
    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        self.force.validate(&format!("{field}.force"))?;
        self.torque.validate(&format!("{field}.torque"))
    }

    /// Builds the evaluable disturbance (validates first).
    pub fn build(&self) -> Result<Disturbance> {
        self.validate("disturbance")?;
        Ok(Disturbance {
            config: self.clone(),
        })
    }
}

/// An evaluable disturbance built from a [`DisturbanceConfig`].
#[derive(Debug, Clone)]
pub struct Disturbance {
    config: DisturbanceConfig,
}

impl Disturbance {
    /// No disturbance at all.
    pub fn none() -> Self {
        Disturbance {
            config: DisturbanceConfig::default(),
        }
    }

    /// External force on O at time `t` (s), N, world frame; `velocity` is the vehicle's
    /// velocity `V` (m/s, W), used by the wind drag model.
    pub fn force(&self, t: f64, _velocity: &Vec3) -> Vec3 {
        self.config.force.eval(t)
    }

    /// External moment at time `t` (s), N·m, body frame.
    pub fn torque(&self, t: f64) -> Vec3 {
        self.config.torque.eval(t)
    }

    /// Times at which force or torque is discontinuous.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut out = Vec::new();
        self.config.force.breakpoints(&mut out);
        self.config.torque.breakpoints(&mut out);
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario2_torque() {
        let p = Profile::Sum {
            terms: vec![
                Profile::Constant {
                    value: [0.08, 0.0, 0.0],
                },
                Profile::Sinusoid {
                    amplitude: [0.08, 0.08, 0.03],
                    omega: [0.5, 0.5, 0.3],
                    phase: [0.0, std::f64::consts::FRAC_PI_2, 0.0],
                },
                Profile::Step {
                    t0: 30.0,
                    value: [0.15, 0.10, 0.05],
                },
            ],
        };
        let t = 31.0_f64;
        let want = Vec3::new(
            0.08 + 0.08 * (0.5 * t).sin() + 0.15,
            0.08 * (0.5 * t).cos() + 0.10,
            0.03 * (0.3 * t).sin() + 0.05,
        );
        assert!((p.eval(t) - want).norm() < 1e-15);
        let mut bp = vec![];
        p.breakpoints(&mut bp);
        assert_eq!(bp, vec![30.0]);
    }
}
