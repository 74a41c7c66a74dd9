//! Actuators between controller and plant (SPEC §3): ideal (the paper's), or an X-quad
//! rotor model with a mixer, per-rotor thrust limits and first-order motor lag.

use nalgebra::{Matrix4, Vector4};
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use super::Input;
use crate::math::Vec3;
use crate::{Error, Result};

/// X-quad rotor model parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct RotorConfig {
    /// Distance from O to each rotor axis, m.
    pub arm_length: f64,
    /// Smallest rotor thrust, N.
    pub thrust_min: f64,
    /// Largest rotor thrust, N.
    pub thrust_max: f64,
    /// Yaw moment per unit thrust, m (rotor drag torque / thrust).
    pub yaw_coefficient: f64,
    /// Motor time constant, s (0: no lag).
    pub time_constant: f64,
}

impl Default for RotorConfig {
    fn default() -> Self {
        RotorConfig {
            arm_length: 0.225,
            thrust_min: 0.0,
            thrust_max: 10.0,
            yaw_coefficient: 0.016,
            time_constant: 0.03,
        }
    }
}

tagged_config! {
    /// Actuator model, as data (TOML `[plant.actuators] type = "ideal" | "rotors"`).
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub enum ActuatorConfig {
        /// The commanded thrust and torques act exactly (paper).
        #[default]
        Ideal,
        /// X-quad rotors: mixer, limits, motor lag.
        Rotors(RotorConfig),
    }
}

impl ActuatorConfig {
    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        crate::checks::note("actuators");
        let ActuatorConfig::Rotors(r) = self else {
            return Ok(());
        };
        let thrust_max = format!("a finite thrust > thrust_min = {} N", r.thrust_min);
        // (name, value, rule besides finiteness, the accepted range in words)
        let checks: [(&str, f64, bool, &str); 5] = [
            (
                "arm_length",
                r.arm_length,
                r.arm_length > 0.0,
                "a finite length > 0 m",
            ),
            (
                "thrust_min",
                r.thrust_min,
                r.thrust_min >= 0.0,
                "a finite thrust >= 0 N",
            ),
            (
                "thrust_max",
                r.thrust_max,
                r.thrust_max > r.thrust_min,
                &thrust_max,
            ),
            (
                "yaw_coefficient",
                r.yaw_coefficient,
                r.yaw_coefficient > 0.0,
                "a finite number > 0 m",
            ),
            (
                "time_constant",
                r.time_constant,
                r.time_constant >= 0.0,
                "a finite time >= 0 s",
            ),
        ];
        for (name, v, ok, expected) in checks {
            if !(v.is_finite() && ok) {
                return Err(Error::invalid(format!("{field}.{name}"), v, expected));
            }
        }
        Ok(())
    }
}

/// Actuator state (rotor thrusts for the rotor model).
#[derive(Debug, Clone)]
pub struct Actuators {
    config: ActuatorConfig,
    mix: Matrix4<f64>,
    unmix: Matrix4<f64>,
    thrusts: Option<Vector4<f64>>,
    saturated: bool,
}

impl Actuators {
    /// Builds the actuators (validates first).
    pub fn new(config: &ActuatorConfig) -> Result<Self> {
        config.validate("plant.actuators")?;
        Self::from_validated(config)
    }

    /// [`Actuators::new`] of a configuration already validated (by
    /// [`crate::scenario::Scenario::validate`]: a run validates it once).
    pub(crate) fn from_validated(config: &ActuatorConfig) -> Result<Self> {
        let (mix, unmix) = match config {
            ActuatorConfig::Ideal => (Matrix4::identity(), Matrix4::identity()),
            ActuatorConfig::Rotors(r) => {
                // Rotors at ±45°: front-left (CCW), back-left (CW), back-right (CCW),
                // front-right (CW); x forward, y left. Row 0 = f, rows 1–3 = τ.
                let l = r.arm_length / std::f64::consts::SQRT_2;
                let pos = [(l, l), (-l, l), (-l, -l), (l, -l)];
                let spin = [1.0, -1.0, 1.0, -1.0];
                let mut m = Matrix4::zeros();
                for i in 0..4 {
                    m[(0, i)] = 1.0;
                    m[(1, i)] = pos[i].1;
                    m[(2, i)] = -pos[i].0;
                    m[(3, i)] = spin[i] * r.yaw_coefficient;
                }
                let inv = m
                    .try_inverse()
                    .ok_or_else(|| Error::Numerical("rotor mixer is singular".into()))?;
                (m, inv)
            }
        };
        Ok(Actuators {
            config: *config,
            mix,
            unmix,
            thrusts: None,
            saturated: false,
        })
    }

    /// Back to the initial state (rotor thrusts start at the first command).
    pub fn reset(&mut self) {
        self.thrusts = None;
        self.saturated = false;
    }

    /// Whether the last command hit a rotor limit.
    pub fn saturated(&self) -> bool {
        self.saturated
    }

    /// Current rotor thrusts, N (rotor model only).
    pub fn rotor_thrusts(&self) -> Option<[f64; 4]> {
        self.thrusts.map(|t| [t[0], t[1], t[2], t[3]])
    }

    /// Applies a command over the next `dt` s and returns the input the plant sees
    /// (held over the step). Rotor model: mix, clamp, exact first-order lag update.
    pub fn apply(&mut self, cmd: &Input, dt: f64) -> Input {
        let ActuatorConfig::Rotors(r) = &self.config else {
            self.saturated = false;
            return *cmd;
        };
        let wrench = Vector4::new(cmd.thrust, cmd.torque.x, cmd.torque.y, cmd.torque.z);
        let wanted = self.unmix * wrench;
        let clamped = wanted.map(|t| t.clamp(r.thrust_min, r.thrust_max));
        self.saturated = clamped != wanted;
        let now = match self.thrusts {
            None => clamped,
            Some(prev) if r.time_constant > 0.0 => {
                let decay = (-dt / r.time_constant).exp();
                clamped + (prev - clamped) * decay
            }
            Some(_) => clamped,
        };
        self.thrusts = Some(now);
        let out = self.mix * now;
        Input {
            thrust: out[0],
            torque: Vec3::new(out[1], out[2], out[3]),
        }
    }

    /// Applies rotor thrusts directly (rotor mode of the FMU), returning the wrench.
    pub fn wrench_of(&self, thrusts: &[f64; 4]) -> Input {
        let out = self.mix * Vector4::from(*thrusts);
        Input {
            thrust: out[0],
            torque: Vec3::new(out[1], out[2], out[3]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixer_round_trip_and_saturation() {
        let mut a = Actuators::new(&ActuatorConfig::Rotors(RotorConfig {
            time_constant: 0.0,
            ..Default::default()
        }))
        .unwrap();
        let cmd = Input {
            thrust: 20.0,
            torque: Vec3::new(0.1, -0.2, 0.05),
        };
        let out = a.apply(&cmd, 0.001);
        assert!((out.thrust - 20.0).abs() < 1e-12 && (out.torque - cmd.torque).norm() < 1e-12);
        assert!(!a.saturated());
        let big = Input {
            thrust: 60.0,
            torque: Vec3::zeros(),
        };
        let out = a.apply(&big, 0.001);
        assert!(a.saturated());
        assert!((out.thrust - 40.0).abs() < 1e-12);
    }

    #[test]
    fn lag_is_first_order() {
        let mut a = Actuators::new(&ActuatorConfig::Rotors(RotorConfig::default())).unwrap();
        a.apply(
            &Input {
                thrust: 10.0,
                torque: Vec3::zeros(),
            },
            0.001,
        );
        // Step to 20 N: after one time constant, 63.2% of the way.
        let mut out = Input::default();
        for _ in 0..30 {
            out = a.apply(
                &Input {
                    thrust: 20.0,
                    torque: Vec3::zeros(),
                },
                0.001,
            );
        }
        let want = 20.0 - 10.0 * (-1.0f64).exp();
        assert!((out.thrust - want).abs() < 1e-9, "{}", out.thrust);
    }

    fn rotors(time_constant: f64) -> Actuators {
        Actuators::new(&ActuatorConfig::Rotors(RotorConfig {
            time_constant,
            ..Default::default()
        }))
        .unwrap()
    }

    fn thrust(f: f64) -> Input {
        Input {
            thrust: f,
            torque: Vec3::zeros(),
        }
    }

    #[test]
    fn each_rotor_pushes_up_at_its_corner_and_twists_by_its_spin() {
        // Rotor i at (x, y) = (±l, ±l), l = 0.225/√2, thrust 1 N along +z_B: force 1 N,
        // torque (x, y, 0) × (0, 0, 1) = (y, -x, 0) plus ±0.016 N·m of yaw.
        let a = rotors(0.0);
        let l = 0.225 / std::f64::consts::SQRT_2;
        let corners = [(l, l, 1.0), (-l, l, -1.0), (-l, -l, 1.0), (l, -l, -1.0)];
        for (i, (x, y, spin)) in corners.into_iter().enumerate() {
            let mut t = [0.0; 4];
            t[i] = 1.0;
            let w = a.wrench_of(&t);
            assert!((w.thrust - 1.0).abs() < 1e-15, "rotor {i}");
            let want = Vec3::new(y, -x, spin * 0.016);
            assert!(
                (w.torque - want).norm() < 1e-15,
                "rotor {i}: {:?}",
                w.torque
            );
        }
        // Linear in the thrusts.
        let w = a.wrench_of(&[1.0, 2.0, 3.0, 4.0]);
        assert!((w.thrust - 10.0).abs() < 1e-14);
        let want = Vec3::new(
            l * (1.0 + 2.0 - 3.0 - 4.0),
            -l * (1.0 - 2.0 - 3.0 + 4.0),
            0.016 * (1.0 - 2.0 + 3.0 - 4.0),
        );
        assert!((w.torque - want).norm() < 1e-15);
    }

    #[test]
    fn the_rotor_thrusts_are_the_inverse_mix_of_the_command() {
        let mut a = rotors(0.0);
        assert_eq!(a.rotor_thrusts(), None);
        // Pure thrust: a quarter on each rotor.
        a.apply(&thrust(20.0), 0.01);
        let t = a.rotor_thrusts().unwrap();
        assert!(t.iter().all(|x| (x - 5.0).abs() < 1e-14), "{t:?}");
        // With torques: the rotor thrusts mix back to the command.
        let cmd = Input {
            thrust: 18.0,
            torque: Vec3::new(0.2, -0.1, 0.03),
        };
        let out = a.apply(&cmd, 0.01);
        let t = a.rotor_thrusts().unwrap();
        let back = a.wrench_of(&t);
        assert!(
            (back.thrust - cmd.thrust).abs() < 1e-13 && (back.torque - cmd.torque).norm() < 1e-13
        );
        assert_eq!(out, back);
        assert!(t.iter().any(|&x| (x - 4.5).abs() > 0.1), "{t:?}");
    }

    #[test]
    fn saturation_at_and_beyond_the_rotor_limits() {
        let mut a = rotors(0.0);
        // 4 × 10 N is the limit: just below it nothing is clamped, just above it is.
        let out = a.apply(&thrust(40.0 - 1e-9), 0.01);
        assert!(!a.saturated());
        assert!((out.thrust - (40.0 - 1e-9)).abs() < 1e-12);
        let out = a.apply(&thrust(40.0 + 1e-9), 0.01);
        assert!(a.saturated());
        assert!((out.thrust - 40.0).abs() < 1e-12);
        // Zero thrust is the lower limit (not saturated); below it is.
        a.apply(&thrust(1e-9), 0.01);
        assert!(!a.saturated());
        let out = a.apply(&thrust(-1.0), 0.01);
        assert!(a.saturated());
        assert_eq!(out.thrust, 0.0);
        // Without lag the command acts at once, also over a zero-length step.
        a.apply(&thrust(8.0), 0.0);
        let t = a.rotor_thrusts().unwrap();
        assert!(t.iter().all(|x| (x - 2.0).abs() < 1e-14), "{t:?}");
        // The ideal actuators pass anything and never saturate.
        let mut ideal = Actuators::new(&ActuatorConfig::Ideal).unwrap();
        let cmd = Input {
            thrust: 1e6,
            torque: Vec3::new(-5.0, 3.0, 1.0),
        };
        assert_eq!(ideal.apply(&cmd, 0.01), cmd);
        assert!(!ideal.saturated() && ideal.rotor_thrusts().is_none());
    }

    #[test]
    fn reset_restarts_the_lag_at_the_next_command() {
        let mut a = rotors(0.03);
        a.apply(&thrust(10.0), 0.001);
        a.apply(&thrust(40.0 + 1.0), 0.001);
        assert!(a.saturated());
        // One lag step from 2.5 N per rotor towards 10 N: exactly the first-order update.
        let t = a.rotor_thrusts().unwrap()[0];
        let want = 10.0 + (2.5 - 10.0) * (-0.001f64 / 0.03).exp();
        assert!((t - want).abs() < 1e-12, "{t} vs {want}");
        a.reset();
        assert!(!a.saturated());
        assert_eq!(a.rotor_thrusts(), None);
        // The first command after a reset acts at once (no lag from the old thrusts).
        let out = a.apply(&thrust(20.0), 0.001);
        let t = a.rotor_thrusts().unwrap();
        assert!(t.iter().all(|x| (x - 5.0).abs() < 1e-14), "{t:?}");
        assert!((out.thrust - 20.0).abs() < 1e-12);
    }
}
