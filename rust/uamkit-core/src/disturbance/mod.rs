//! External disturbances (SPEC §4): a force `F_ext` on O in the world frame W (N) and a
//! pure moment `τ_ext` in the body frame B (N·m), each a composable [`Profile`] of time,
//! plus optional wind (Dryden turbulence, 1-cosine gust) turned into a force by linear drag.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::trajectory::spline::segment;
use crate::trajectory::{check_count, check_finite, check_finite3, check_knots};
use crate::Result;

mod wind;

pub use wind::{
    DrydenConfig, DrydenScales, GustConfig, Wind, WindConfig, FOOT, MAX_TURBULENCE_SAMPLES,
};
pub(crate) use wind::{Normal, SplitMix64};

/// Horizon, s, over which [`DisturbanceConfig::build`] generates turbulence; use
/// [`DisturbanceConfig::build_for`] for longer runs (beyond the horizon the turbulence
/// holds its last value).
pub const DEFAULT_HORIZON: f64 = 100.0;

tagged_config! {
    /// A vector-valued function of time (units those of the quantity it drives).
    #[derive(Debug, Clone, PartialEq, Default)]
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
            #[cfg_attr(feature = "serde", serde(default))]
            phase: [f64; 3],
        },
        /// The sum of the terms.
        Sum {
            /// The summed profiles.
            terms: Vec<Profile>,
        },
        /// User samples `values[i]` at times `t[i]` (s), linearly interpolated (continuous);
        /// the first/last value is held before/after the samples.
        Samples {
            /// Sample times, s; at least 2, strictly increasing.
            t: Vec<f64>,
            /// One value per sample time.
            values: Vec<[f64; 3]>,
        },
    }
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
            Profile::Samples { t: ts, values } => {
                let n = ts.len();
                if t >= ts[n - 1] {
                    return Vec3::from(values[n - 1]);
                }
                if t <= ts[0] || t.is_nan() {
                    return Vec3::from(values[0]);
                }
                let i = segment(ts, t);
                let f = (t - ts[i]) / (ts[i + 1] - ts[i]);
                let (a, b) = (Vec3::from(values[i]), Vec3::from(values[i + 1]));
                a + f * (b - a)
            }
        }
    }

    /// Times at which the profile or its slope jumps: step times and sample knots. The
    /// simulator ends a step at each, so that no RK4 stage sees a jump (SPEC §3).
    pub fn breakpoints(&self, out: &mut Vec<f64>) {
        match self {
            Profile::Step { t0, .. } => out.push(*t0),
            Profile::Sum { terms } => terms.iter().for_each(|p| p.breakpoints(out)),
            Profile::Samples { t, .. } => out.extend_from_slice(t),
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
            Profile::Samples { t, values } => {
                check_knots(&format!("{field}.t"), t)?;
                check_count(
                    &format!("{field}.values"),
                    values.len(),
                    t.len(),
                    "sample time in `t`",
                )?;
                for (i, v) in values.iter().enumerate() {
                    check_finite3(&format!("{field}.values[{i}]"), v)?;
                }
                Ok(())
            }
        }
    }
}

/// Disturbance configuration of a scenario (TOML `[disturbance]`).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DisturbanceConfig {
    /// External force on O, N, world frame.
    #[cfg_attr(feature = "serde", serde(default))]
    pub force: Profile,
    /// External pure moment, N·m, body frame.
    #[cfg_attr(feature = "serde", serde(default))]
    pub torque: Profile,
    /// Wind (none by default): adds the drag `c_d (v_wind(t) - V)` to `force`.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub wind: Option<WindConfig>,
}

impl DisturbanceConfig {
    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        crate::checks::note("disturbance");
        self.force.validate(&format!("{field}.force"))?;
        self.torque.validate(&format!("{field}.torque"))?;
        if let Some(w) = &self.wind {
            w.validate(&format!("{field}.wind"))?;
        }
        Ok(())
    }

    /// Builds the evaluable disturbance (validates first), generating any turbulence over
    /// [`DEFAULT_HORIZON`] s; same as `build_for(DEFAULT_HORIZON)`.
    pub fn build(&self) -> Result<Disturbance> {
        self.build_for(DEFAULT_HORIZON)
    }

    /// Builds the evaluable disturbance (validates first) for a run of `duration` s: any
    /// Dryden turbulence is generated over `[0, duration]` (and held after it).
    pub fn build_for(&self, duration: f64) -> Result<Disturbance> {
        self.validate("disturbance")?;
        self.build_validated(duration)
    }

    /// [`DisturbanceConfig::build_for`] of a configuration already validated (a run
    /// validates its scenario once).
    pub(crate) fn build_validated(&self, duration: f64) -> Result<Disturbance> {
        let wind = match &self.wind {
            Some(w) => Some(w.build_validated("disturbance.wind", duration)?),
            None => None,
        };
        Ok(Disturbance {
            config: self.clone(),
            wind,
        })
    }
}

/// An evaluable disturbance built from a [`DisturbanceConfig`].
#[derive(Debug, Clone)]
pub struct Disturbance {
    config: DisturbanceConfig,
    wind: Option<Wind>,
}

impl Disturbance {
    /// No disturbance at all.
    pub fn none() -> Self {
        Disturbance {
            config: DisturbanceConfig::default(),
            wind: None,
        }
    }

    /// External force on O at time `t` (s), N, world frame: the force profile plus, with
    /// wind, the drag `c_d (v_wind(t) - velocity)`, where `velocity` is the vehicle's
    /// velocity `V` (m/s, W). Never allocates.
    pub fn force(&self, t: f64, velocity: &Vec3) -> Vec3 {
        let f = self.config.force.eval(t);
        match &self.wind {
            Some(w) => f + w.drag_force(t, velocity),
            None => f,
        }
    }

    /// External moment at time `t` (s), N·m, body frame.
    pub fn torque(&self, t: f64) -> Vec3 {
        self.config.torque.eval(t)
    }

    /// Wind velocity `v_wind(t)` at `t` (s), m/s (W); zero without wind.
    pub fn wind_velocity(&self, t: f64) -> Vec3 {
        self.wind
            .as_ref()
            .map_or_else(Vec3::zeros, |w| w.velocity(t))
    }

    /// The built wind, if any.
    pub fn wind(&self) -> Option<&Wind> {
        self.wind.as_ref()
    }

    /// Times at which force or torque (or its slope) jumps: profile steps and sample
    /// knots. The Dryden turbulence grid is not among them: it is a random process
    /// linearly interpolated on its own grid, and the steps are not split at its knots.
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

    #[test]
    fn samples_interpolate_linearly_and_hold() {
        let p = Profile::Samples {
            t: vec![1.0, 2.0, 4.0],
            values: vec![[0.0, 1.0, -1.0], [2.0, 1.0, 0.0], [0.0, 0.0, 4.0]],
        };
        assert!(p.validate("disturbance.force").is_ok());
        assert_eq!(p.eval(1.0), Vec3::new(0.0, 1.0, -1.0));
        assert!((p.eval(1.25) - Vec3::new(0.5, 1.0, -0.75)).norm() < 1e-15);
        assert_eq!(p.eval(2.0), Vec3::new(2.0, 1.0, 0.0));
        assert!((p.eval(3.5) - Vec3::new(0.5, 0.25, 3.0)).norm() < 1e-15);
        assert_eq!(p.eval(0.0), Vec3::new(0.0, 1.0, -1.0));
        assert_eq!(p.eval(f64::NAN), Vec3::new(0.0, 1.0, -1.0));
        assert_eq!(p.eval(9.0), Vec3::new(0.0, 0.0, 4.0));
        // The knots are kinks: the loop ends steps there.
        let mut bp = vec![];
        p.breakpoints(&mut bp);
        assert_eq!(bp, vec![1.0, 2.0, 4.0]);
        let sum = Profile::Sum {
            terms: vec![
                p.clone(),
                Profile::Step {
                    t0: 3.0,
                    value: [1.0; 3],
                },
            ],
        };
        assert!((sum.eval(3.5) - Vec3::new(1.5, 1.25, 4.0)).norm() < 1e-15);
        let mut bp = vec![];
        sum.breakpoints(&mut bp);
        assert_eq!(bp, vec![1.0, 2.0, 4.0, 3.0]);
    }

    #[test]
    fn samples_validation_names_the_field() {
        let err = |p: Profile| match p.validate("disturbance.torque") {
            Err(crate::Error::Invalid { field, value, .. }) => (field, value),
            other => panic!("expected invalid, got {other:?}"),
        };
        assert_eq!(
            err(Profile::Samples {
                t: vec![0.0],
                values: vec![[0.0; 3]]
            }),
            ("disturbance.torque.t".into(), "1 samples".into())
        );
        assert_eq!(
            err(Profile::Samples {
                t: vec![0.0, 1.0],
                values: vec![[0.0; 3]]
            }),
            ("disturbance.torque.values".into(), "1 entries".into())
        );
        assert_eq!(
            err(Profile::Samples {
                t: vec![0.0, -1.0],
                values: vec![[0.0; 3]; 2]
            }),
            ("disturbance.torque.t[1]".into(), "-1".into())
        );
        assert_eq!(
            err(Profile::Samples {
                t: vec![0.0, 1.0],
                values: vec![[0.0; 3], [0.0, 0.0, f64::INFINITY]]
            }),
            ("disturbance.torque.values[1][2]".into(), "inf".into())
        );
        let nested = Profile::Sum {
            terms: vec![
                Profile::Zero,
                Profile::Samples {
                    t: vec![],
                    values: vec![],
                },
            ],
        };
        assert_eq!(err(nested).0, "disturbance.torque.terms[1].t");
    }

    #[cfg(feature = "scenario")]
    #[test]
    fn wind_drag_adds_to_the_force_profile() {
        let cfg: DisturbanceConfig = toml::from_str(
            "[force]\ntype = 'constant'\nvalue = [0.5, 0.3, -0.2]\n\
             [wind]\nmean = [3.0, 0.0, 0.0]\n",
        )
        .unwrap();
        let w = cfg.wind.as_ref().unwrap();
        assert_eq!(w.drag_coefficient, 0.3);
        assert!(w.dryden.is_none() && w.gust.is_none());
        let d = cfg.build().unwrap();
        let v = Vec3::new(1.0, -1.0, 0.5);
        // (0.5, 0.3, -0.2) + 0.3 ((3, 0, 0) - (1, -1, 0.5)) = (1.1, 0.6, -0.35).
        assert!((d.force(7.0, &v) - Vec3::new(1.1, 0.6, -0.35)).norm() < 1e-15);
        assert_eq!(d.wind_velocity(7.0), Vec3::new(3.0, 0.0, 0.0));
        assert_eq!(d.torque(7.0), Vec3::zeros());
        assert!(d.breakpoints().is_empty());
        // Without wind the velocity is ignored.
        let none = Disturbance::none();
        assert_eq!(none.force(1.0, &v), Vec3::zeros());
        assert_eq!(none.wind_velocity(1.0), Vec3::zeros());
    }

    #[test]
    fn build_for_covers_the_run_and_build_the_default_horizon() {
        let cfg = DisturbanceConfig {
            wind: Some(WindConfig {
                dryden: Some(DrydenConfig {
                    altitude: 10.0,
                    w20: 8.0,
                    airspeed: 5.0,
                    seed: 3,
                    dt: 0.01,
                }),
                ..Default::default()
            }),
            ..Default::default()
        };
        let short = cfg.build_for(10.0).unwrap();
        let long = cfg.build().unwrap();
        // Identical where both are defined; the short one holds after its horizon.
        for &t in &[0.0, 0.005, 3.3, 9.99, 10.0] {
            assert_eq!(short.wind_velocity(t), long.wind_velocity(t), "t={t}");
        }
        assert_eq!(short.wind_velocity(50.0), short.wind_velocity(10.02));
        assert_ne!(long.wind_velocity(50.0), long.wind_velocity(10.02));
        assert_ne!(
            long.wind_velocity(DEFAULT_HORIZON - 1.0),
            long.wind_velocity(DEFAULT_HORIZON)
        );
        let e = cfg.build_for(f64::NAN).unwrap_err().to_string();
        assert!(e.contains("duration"), "{e}");
        // Validation reaches the wind.
        let mut bad = cfg.clone();
        bad.wind.as_mut().unwrap().dryden.as_mut().unwrap().airspeed = -2.0;
        let e = bad.build_for(10.0).unwrap_err().to_string();
        assert!(
            e.contains("disturbance.wind.dryden.airspeed") && e.contains("-2"),
            "{e}"
        );
    }

    #[test]
    fn step_switches_exactly_at_its_time() {
        let p = Profile::Step {
            t0: 2.5,
            value: [1.0, -2.0, 0.5],
        };
        let before = 2.5f64.next_down();
        assert_eq!(p.eval(before), Vec3::zeros());
        assert_eq!(p.eval(2.5), Vec3::new(1.0, -2.0, 0.5));
        assert_eq!(p.eval(1e9), Vec3::new(1.0, -2.0, 0.5));
        assert_eq!(p.eval(-1e9), Vec3::zeros());
    }

    #[test]
    fn sinusoid_is_per_axis() {
        let p = Profile::Sinusoid {
            amplitude: [1.0, -0.5, 2.0],
            omega: [3.0, 0.25, 1.0],
            phase: [0.0, 1.0, -0.5],
        };
        for t in [0.0f64, 0.3, 2.0, 7.7] {
            let want = Vec3::new(
                (3.0 * t).sin(),
                -0.5 * (0.25 * t + 1.0).sin(),
                2.0 * (t - 0.5).sin(),
            );
            assert!((p.eval(t) - want).norm() < 1e-15, "t={t}");
        }
        // A quarter period after a zero crossing: the amplitude.
        assert!((p.eval(std::f64::consts::FRAC_PI_6).x - 1.0).abs() < 1e-15);
    }

    #[test]
    fn samples_are_exact_at_every_knot_and_linear_between() {
        let p = Profile::Samples {
            t: vec![-1.0, 0.5, 0.75, 3.0],
            values: vec![
                [1.0, 0.0, 0.0],
                [4.0, -3.0, 1.0],
                [0.0, 0.0, 2.0],
                [1.0, 1.0, 1.0],
            ],
        };
        let Profile::Samples { t, values } = &p else {
            unreachable!()
        };
        for (ti, v) in t.iter().zip(values) {
            assert_eq!(p.eval(*ti), Vec3::from(*v), "t={ti}");
        }
        for w in 0..3 {
            let (a, b) = (Vec3::from(values[w]), Vec3::from(values[w + 1]));
            for f in [0.25, 0.5, 0.9] {
                let tt = t[w] + f * (t[w + 1] - t[w]);
                assert!((p.eval(tt) - (a + f * (b - a))).norm() < 1e-14, "t={tt}");
            }
        }
    }

    #[test]
    fn validate_names_the_force_the_torque_and_the_wind() {
        let field = |cfg: &DisturbanceConfig| match cfg.validate("x.disturbance") {
            Err(crate::Error::Invalid { field, value, .. }) => (field, value),
            other => panic!("expected invalid, got {other:?}"),
        };
        let bad_force = DisturbanceConfig {
            force: Profile::Step {
                t0: f64::NAN,
                value: [0.0; 3],
            },
            ..Default::default()
        };
        assert_eq!(
            field(&bad_force),
            ("x.disturbance.force.t0".into(), "NaN".into())
        );
        let e = bad_force.build().unwrap_err().to_string();
        assert!(e.contains("disturbance.force.t0"), "{e}");
        let bad_torque = DisturbanceConfig {
            torque: Profile::Sum {
                terms: vec![
                    Profile::Constant { value: [1.0; 3] },
                    Profile::Sinusoid {
                        amplitude: [1.0; 3],
                        omega: [1.0, f64::INFINITY, 1.0],
                        phase: [0.0; 3],
                    },
                ],
            },
            ..Default::default()
        };
        assert_eq!(
            field(&bad_torque),
            (
                "x.disturbance.torque.terms[1].omega[1]".into(),
                "inf".into()
            )
        );
        assert!(bad_torque.build_for(5.0).is_err());
        let bad_wind = DisturbanceConfig {
            wind: Some(WindConfig {
                mean: [0.0, f64::NAN, 0.0],
                ..Default::default()
            }),
            ..Default::default()
        };
        assert_eq!(
            field(&bad_wind),
            ("x.disturbance.wind.mean[1]".into(), "NaN".into())
        );
        // Every other profile field is checked too.
        let cases: [(Profile, &str); 5] = [
            (
                Profile::Constant {
                    value: [0.0, 0.0, f64::NAN],
                },
                "x.disturbance.force.value[2]",
            ),
            (
                Profile::Step {
                    t0: 1.0,
                    value: [f64::NEG_INFINITY, 0.0, 0.0],
                },
                "x.disturbance.force.value[0]",
            ),
            (
                Profile::Sinusoid {
                    amplitude: [0.0, f64::NAN, 0.0],
                    omega: [0.0; 3],
                    phase: [0.0; 3],
                },
                "x.disturbance.force.amplitude[1]",
            ),
            (
                Profile::Sinusoid {
                    amplitude: [0.0; 3],
                    omega: [0.0; 3],
                    phase: [0.0, 0.0, f64::INFINITY],
                },
                "x.disturbance.force.phase[2]",
            ),
            (
                Profile::Samples {
                    t: vec![0.0, 1.0],
                    values: vec![[f64::NAN, 0.0, 0.0], [0.0; 3]],
                },
                "x.disturbance.force.values[0][0]",
            ),
        ];
        for (force, name) in cases {
            let cfg = DisturbanceConfig {
                force,
                ..Default::default()
            };
            assert_eq!(field(&cfg).0, name);
        }
        assert!(DisturbanceConfig::default().validate("d").is_ok());
    }

    #[test]
    fn built_disturbance_evaluates_force_torque_and_breakpoints() {
        let cfg = DisturbanceConfig {
            force: Profile::Sum {
                terms: vec![
                    Profile::Step {
                        t0: 3.0,
                        value: [1.0, 0.0, 0.0],
                    },
                    Profile::Step {
                        t0: 1.0,
                        value: [0.0, 2.0, 0.0],
                    },
                ],
            },
            torque: Profile::Samples {
                t: vec![0.5, 1.0, 3.0],
                values: vec![[0.0; 3], [0.2, -0.4, 0.0], [0.2, 0.0, 0.6]],
            },
            wind: None,
        };
        let d = cfg.build().unwrap();
        let v = Vec3::new(5.0, 5.0, 5.0);
        assert_eq!(d.force(0.5, &v), Vec3::zeros());
        assert_eq!(d.force(2.0, &v), Vec3::new(0.0, 2.0, 0.0));
        assert_eq!(d.force(3.0, &v), Vec3::new(1.0, 2.0, 0.0));
        assert_eq!(d.torque(1.0), Vec3::new(0.2, -0.4, 0.0));
        assert!((d.torque(2.0) - Vec3::new(0.2, -0.2, 0.3)).norm() < 1e-15);
        assert_eq!(d.torque(9.0), Vec3::new(0.2, 0.0, 0.6));
        assert!(d.wind().is_none());
        assert_eq!(d.wind_velocity(2.0), Vec3::zeros());
        // Sorted, each time once.
        assert_eq!(d.breakpoints(), vec![0.5, 1.0, 3.0]);
        let windy = DisturbanceConfig {
            wind: Some(WindConfig {
                mean: [1.0, 2.0, 3.0],
                drag_coefficient: 0.5,
                ..Default::default()
            }),
            ..cfg
        };
        let d = windy.build().unwrap();
        let w = d.wind().expect("a wind");
        assert_eq!(w.velocity(4.0), Vec3::new(1.0, 2.0, 3.0));
        // Profile plus drag 0.5 ((1, 2, 3) - (5, 5, 5)).
        assert_eq!(d.force(4.0, &v), Vec3::new(-1.0, 0.5, -1.0));
    }

    #[cfg(feature = "scenario")]
    #[test]
    fn wind_round_trips_through_toml() {
        let cfg = DisturbanceConfig {
            force: Profile::Samples {
                t: vec![0.0, 1.5],
                values: vec![[0.0; 3], [1.0, 2.0, 3.0]],
            },
            torque: Profile::Zero,
            wind: Some(WindConfig {
                mean: [1.0, 2.0, 0.0],
                drag_coefficient: 0.25,
                dryden: Some(DrydenConfig {
                    altitude: 20.0,
                    w20: 6.0,
                    airspeed: 2.5,
                    seed: 12345,
                    dt: 0.002,
                }),
                gust: Some(GustConfig {
                    t0: 4.0,
                    duration: 1.5,
                    amplitude: [1.0, 0.0, -0.5],
                }),
            }),
        };
        let text = toml::to_string(&cfg).unwrap();
        let back: DisturbanceConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, cfg, "{text}");
        let no_wind = DisturbanceConfig::default();
        let text = toml::to_string(&no_wind).unwrap();
        assert!(!text.contains("wind"), "{text}");
        assert_eq!(toml::from_str::<DisturbanceConfig>(&text).unwrap(), no_wind);
    }
}
