//! Scenario tests: the shipped files, validation errors (property tests), round trips.
use super::*;

/// The message of the error `result` must hold, checked to contain every one of `parts`.
#[track_caller]
pub(super) fn assert_error<T: std::fmt::Debug>(result: Result<T>, parts: &[&str]) -> String {
    let e = result.unwrap_err().to_string();
    for part in parts {
        assert!(e.contains(part), "{part:?} not in: {e}");
    }
    e
}

#[test]
fn builtins_parse_and_round_trip() {
    for name in Scenario::builtin_names() {
        let sc = Scenario::builtin(name).unwrap();
        let again = Scenario::from_toml(&sc.to_toml()).unwrap();
        assert_eq!(sc, again, "{name}");
    }
}

#[test]
fn paper_scenarios_match_spec() {
    let s1 = Scenario::builtin("paper-attitude-s1").unwrap();
    assert_eq!(
        s1.disturbance.force.eval(3.0),
        crate::math::Vec3::new(0.5, 0.3, -0.2)
    );
    assert_eq!(
        s1.disturbance.torque.eval(3.0),
        crate::math::Vec3::new(0.25, 0.25, 0.10)
    );
    assert_eq!(s1.payload.mass, 1.0);
    assert_eq!(s1.schedule().unwrap().outer_steps, 5000);
    assert_eq!(s1.schedule().unwrap().inner_per_outer, 10);
    let s2 = Scenario::builtin("paper-attitude-s2").unwrap();
    let t = 40.0f64;
    let want = crate::math::Vec3::new(
        0.08 + 0.08 * (0.5 * t).sin() + 0.15,
        0.08 * (0.5 * t).cos() + 0.10,
        0.03 * (0.3 * t).sin() + 0.05,
    );
    assert!((s2.disturbance.torque.eval(t) - want).norm() < 1e-12);
    let p = Scenario::builtin("paper-position").unwrap();
    assert!(p.plant.ideal_attitude);
    assert_eq!(p.disturbance.torque.eval(10.0), crate::math::Vec3::zeros());
}

#[test]
fn unknown_names_and_keys() {
    assert_error(Scenario::builtin("nope"), &["paper-position"]);
    let sc = Scenario::builtin("hover").unwrap();
    assert_error(
        sc.with_override("plant.bogus", "1"),
        &["plant.bogus", "body_mass"],
    );
    assert_error(sc.with_controller("pidx"), &["proposed"]);
    assert_error(
        Scenario::from_toml("name = 'x'\nduration = 1.0\n[controller]\ntype = 'magic'\n"),
        &["magic"],
    );
}

#[test]
fn outer_rate_must_be_a_multiple() {
    let sc = Scenario::builtin("hover").unwrap();
    assert_error(
        sc.with_override("rates.outer_dt", "0.0105"),
        &["rates.outer_dt", "multiple"],
    );
}

// ---------------------------------------------------------------------------------------
// The new scenario files.

/// The new scenarios run (shortened, but past the gust and the grasp) with their default
/// (proposed) controller without diverging, and track their references.
#[test]
fn new_builtins_run_without_divergence() {
    use crate::metrics::Summary;
    for (name, duration) in [("gusty-circle", 12.0), ("waypoints-grasp", 8.0)] {
        let mut sc = Scenario::builtin(name).unwrap();
        assert_eq!(sc.controller, ControllerConfig::default(), "{name}");
        sc.duration = duration;
        let log = crate::sim::simulate(&sc).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(log.len(), (duration / 0.01) as usize + 1, "{name}");
        let s = Summary::of(&log);
        assert!(
            s.position_rmse.iter().all(|v| v.is_finite() && *v < 0.5),
            "{name}: {s:?}"
        );
        let k = log.len() - 1;
        let err = crate::sim::Log::vec3(&log.x, k) - crate::sim::Log::vec3(&log.x_ref, k);
        assert!(err.norm() < 0.3, "{name}: final error {err:?}");
    }
}

#[test]
fn new_builtins_use_the_new_features() {
    use crate::math::Vec3;
    let gc = Scenario::builtin("gusty-circle").unwrap();
    assert!(matches!(gc.trajectory, TrajectoryConfig::Circle { .. }));
    let wind = gc.disturbance.wind.as_ref().unwrap();
    assert!(wind.dryden.is_some() && wind.gust.is_some());
    let d = gc.disturbance.build_for(gc.duration).unwrap();
    // Turbulence makes the wind vary; the drag acts on the relative velocity.
    assert_ne!(d.wind_velocity(1.0), d.wind_velocity(2.0));
    let v = Vec3::new(0.1, 0.2, 0.0);
    assert!((d.force(3.0, &v) - 0.3 * (d.wind_velocity(3.0) - v)).norm() < 1e-15);
    // Circle starts at the origin's height offset: (0, 0, 1).
    let r0 = gc.trajectory.build().unwrap().eval(0.0);
    assert!((r0.pos - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-15);

    let wg = Scenario::builtin("waypoints-grasp").unwrap();
    assert_eq!(wg.payload.t_grasp, 5.0);
    assert!(matches!(
        wg.arm.joints,
        crate::arm::JointTrajectoryConfig::Samples {
            interpolation: crate::arm::Interpolation::Quintic,
            ..
        }
    ));
    // Sweeps override the seed by its dotted key; a bad one names the key.
    let other = gc
        .with_override("disturbance.wind.dryden.seed", "7")
        .unwrap();
    let d7 = other.disturbance.build_for(other.duration).unwrap();
    assert_ne!(d7.wind_velocity(1.0), d.wind_velocity(1.0));
    assert_error(
        gc.with_override("disturbance.wind.dryden.seed", "-1"),
        &["disturbance.wind.dryden.seed"],
    );

    let tr = wg.trajectory.build().unwrap();
    assert_eq!(tr.eval(3.0).pos, Vec3::new(0.0, 0.0, 1.0));
    assert_eq!(tr.eval(30.0).pos, Vec3::new(0.0, 0.0, 1.0));
}

// ---------------------------------------------------------------------------------------
// Property tests: invalid values name the field and the value; valid scenarios round-trip.

mod props {
    use proptest::prelude::*;

    use super::*;
    use crate::arm::{Interpolation, JointTrajectoryConfig};
    use crate::control::{BaselineGains, ProposedGains};
    use crate::disturbance::{DrydenConfig, GustConfig, Profile, WindConfig};
    use crate::plant::{ActuatorConfig, RotorConfig, ThrustLine};

    fn base() -> Scenario {
        Scenario::builtin("hover").unwrap()
    }

    /// A value as TOML source (`nan`, `inf` and `-0.0` included).
    fn toml_f64(v: f64) -> String {
        if v.is_nan() {
            "nan".into()
        } else if v.is_infinite() {
            if v > 0.0 { "inf" } else { "-inf" }.into()
        } else {
            format!("{v:?}")
        }
    }

    /// `r` is an `Invalid` error naming exactly `field` and `value`, and its message says so.
    fn expect_invalid(
        r: Result<Scenario>,
        field: &str,
        value: &str,
    ) -> std::result::Result<(), TestCaseError> {
        match r {
            Err(e @ Error::Invalid { .. }) => {
                let msg = e.to_string();
                let Error::Invalid {
                    field: f, value: v, ..
                } = e
                else {
                    unreachable!()
                };
                prop_assert_eq!(&f, field);
                prop_assert_eq!(&v, value);
                prop_assert!(
                    msg.contains(&format!("`{field}`")) && msg.contains(value),
                    "{}",
                    msg
                );
                Ok(())
            }
            other => Err(TestCaseError::fail(format!(
                "expected invalid `{field}` = {value}, got {other:?}"
            ))),
        }
    }

    /// Validation of `sc` and of its TOML text both give the error for `field`/`value`.
    fn check(sc: Scenario, field: &str, value: &str) -> std::result::Result<(), TestCaseError> {
        expect_invalid(sc.validate().map(|_| sc.clone()), field, value)?;
        expect_invalid(Scenario::from_toml(&sc.to_toml()), field, value)
    }

    /// [`check`] of the base scenario changed by `edit`.
    fn check_edit(
        edit: impl FnOnce(&mut Scenario),
        field: &str,
        value: &str,
    ) -> std::result::Result<(), TestCaseError> {
        let mut sc = base();
        edit(&mut sc);
        check(sc, field, value)
    }

    /// Zero, negative or non-finite.
    fn not_positive() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            -1e6..-1e-9f64,
        ]
    }

    /// Negative or non-finite.
    fn negative_or_non_finite() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            -1e6..-1e-9f64,
        ]
    }

    fn non_finite() -> impl Strategy<Value = f64> {
        prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn bad_masses(v in not_positive(), w in negative_or_non_finite(), i in 0..3usize) {
            check_edit(|sc| sc.plant.body_mass = v, "plant.body_mass", &v.to_string())?;
            check_edit(|sc| sc.payload.mass = w, "payload.mass", &w.to_string())?;
            let field = format!("arm.link_masses[{i}]");
            check_edit(|sc| sc.arm.link_masses[i] = w, &field, &w.to_string())?;
        }

        #[test]
        fn bad_inertia(v in not_positive(), i in 0..3usize, a in 0.01..0.05f64,
                       b in 0.01..0.05f64, extra in 1e-6..1.0f64, at in 0..3usize) {
            let field = format!("plant.body_inertia[{i}]");
            check_edit(|sc| sc.plant.body_inertia[i] = v, &field, &v.to_string())?;
            // One moment larger than the sum of the other two.
            let mut inertia = [a, b, a + b + extra];
            inertia.rotate_right(at);
            let value = format!("{inertia:?}");
            check_edit(|sc| sc.plant.body_inertia = inertia, "plant.body_inertia", &value)?;
        }

        #[test]
        fn bad_gravity_and_times(g in negative_or_non_finite(), t in negative_or_non_finite(),
                                 d in not_positive()) {
            check_edit(|sc| sc.plant.gravity = g, "plant.gravity", &g.to_string())?;
            check_edit(|sc| sc.payload.t_grasp = t, "payload.t_grasp", &t.to_string())?;
            check_edit(|sc| sc.duration = d, "duration", &d.to_string())?;
        }

        #[test]
        fn wrong_link_mass_count(n in 0..9usize) {
            prop_assume!(n != 3);
            let mut sc = base();
            sc.arm.link_masses = vec![0.05; n];
            check(sc, "arm.link_masses", &format!("{n} masses"))?;
        }

        #[test]
        fn bad_steps(v in not_positive(), big in 0.1000001..1e3f64,
                     inner_k in 1..20u32, k in 1..50u32, frac in 0.05..0.95f64) {
            check_edit(|sc| sc.rates.inner_dt = v, "rates.inner_dt", &v.to_string())?;
            check_edit(|sc| sc.rates.inner_dt = big, "rates.inner_dt", &big.to_string())?;
            // outer_dt not an integer multiple of inner_dt.
            let inner = 0.0005 * inner_k as f64;
            let outer = inner * (k as f64 + frac);
            let mut sc = base();
            sc.rates.inner_dt = inner;
            sc.rates.outer_dt = outer;
            check(sc, "rates.outer_dt", &outer.to_string())?;
            // log_dt not a multiple of outer_dt, then duration not a multiple of log_dt.
            let mut sc = base();
            let log = sc.rates.outer_dt * (k as f64 + frac);
            sc.rates.log_dt = log;
            check(sc, "rates.log_dt", &log.to_string())?;
            let mut sc = base();
            let dur = sc.rates.log_dt * (k as f64 + frac);
            sc.duration = dur;
            check(sc, "duration", &dur.to_string())?;
            check_edit(|sc| sc.rates.outer_dt = v, "rates.outer_dt", &v.to_string())?;
        }

        #[test]
        fn unknown_controller_type(name in "[a-z][a-z0-9-]{0,12}") {
            prop_assume!(!ControllerConfig::NAMES.contains(&name.as_str()));
            let text = format!("name = 'x'\nduration = 1.0\n[controller]\ntype = '{name}'\n");
            match Scenario::from_toml(&text) {
                Err(Error::Parse(msg)) => {
                    prop_assert!(msg.contains(&format!("`{name}`")), "{}", msg);
                    prop_assert!(msg.contains("type") && msg.contains("proposed"), "{}", msg);
                }
                other => prop_assert!(false, "expected a parse error, got {:?}", other),
            }
            // Through an override, the error names the key.
            let e = base().with_override("controller.type", &format!("'{name}'")).unwrap_err();
            prop_assert!(e.to_string().contains("controller.type"), "{}", e);
        }

        #[test]
        fn bad_gains_via_override(v in not_positive(), w in negative_or_non_finite(),
                                  which in 0..6usize, i in 0..3usize) {
            // Strictly positive gains of the proposed controller.
            let pos = ["rho1", "epsilon", "nu", "alpha", "tau_d", "rho1"][which];
            let r = base().with_override(&format!("controller.{pos}"), &toml_f64(v));
            expect_invalid(r, &format!("controller.{pos}"), &v.to_string())?;
            // Non-negative ones.
            let nn = ["beta", "xi", "rho_l", "rho_a", "beta", "xi"][which];
            let r = base().with_override(&format!("controller.{nn}"), &toml_f64(w));
            expect_invalid(r, &format!("controller.{nn}"), &w.to_string())?;
            // Arrays name the element.
            let arr = ["lambda", "k_angle", "k_rate", "lambda", "k_angle", "k_rate"][which];
            let mut vals = ["1.0".to_string(), "2.0".to_string(), "3.0".to_string()];
            vals[i] = toml_f64(v);
            let r = base().with_override(&format!("controller.{arr}"), &format!("[{}]", vals.join(", ")));
            expect_invalid(r, &format!("controller.{arr}[{i}]"), &v.to_string())?;
            // The baseline's gains likewise.
            let b = base().with_controller("baseline").unwrap();
            let r = b.with_override("controller.epsilon", &toml_f64(v));
            expect_invalid(r, "controller.epsilon", &v.to_string())?;
        }

        #[test]
        fn bad_trajectories(v in not_positive(), x in non_finite(), i in 1..5usize,
                            back in 0.0..2.0f64, n in 0..6usize) {
            let center = [0.0, 0.0, 1.0];
            let circle = TrajectoryConfig::Circle { center, radius: v, omega: 0.5, yaw: 0.0 };
            check_edit(|sc| sc.trajectory = circle, "trajectory.radius", &v.to_string())?;
            let eight = TrajectoryConfig::FigureEight { center, a: 1.0, omega: x, yaw: 0.0 };
            check_edit(|sc| sc.trajectory = eight, "trajectory.omega", &x.to_string())?;
            // Times not strictly increasing at index i.
            let mut times: Vec<f64> = (0..6).map(|k| 2.0 * k as f64).collect();
            times[i] = times[i - 1] - back;
            let mut sc = base();
            sc.trajectory = TrajectoryConfig::Waypoints { points: vec![[0.0; 3]; 6], times: times.clone(), yaw: 0.0 };
            check(sc, &format!("trajectory.times[{i}]"), &times[i].to_string())?;
            // Length mismatch.
            prop_assume!(n != 6);
            let mut sc = base();
            sc.trajectory = TrajectoryConfig::Samples {
                t: (0..6).map(|k| k as f64).collect(),
                pos: vec![[0.0; 3]; n],
                yaw: 0.0,
            };
            check(sc, "trajectory.pos", &format!("{n} entries"))?;
        }

        #[test]
        fn bad_joint_samples(rows in 2..6usize, bad_row in 0..6usize, width in 0..8usize) {
            prop_assume!(width != 3 && bad_row < rows);
            let mut angles = vec![vec![0.1; 3]; rows];
            angles[bad_row] = vec![0.0; width];
            let mut sc = base();
            sc.arm.joints = JointTrajectoryConfig::Samples {
                t: (0..rows).map(|k| k as f64).collect(),
                angles,
                interpolation: Interpolation::Cubic,
            };
            check(sc, &format!("arm.joints.angles[{bad_row}]"), &format!("{width} angles"))?;
        }

        #[test]
        fn bad_wind(v in not_positive(), w in negative_or_non_finite(), x in non_finite(),
                    low in 0.0..3.0f64, high in 305.0..1e4f64) {
            let dryden = DrydenConfig { altitude: 10.0, w20: 5.0, airspeed: 3.0, seed: 1, dt: 0.001 };
            let with = |wind: WindConfig| {
                let mut sc = base();
                sc.disturbance.wind = Some(wind);
                sc
            };
            check(with(WindConfig { drag_coefficient: w, ..Default::default() }),
                  "disturbance.wind.drag_coefficient", &w.to_string())?;
            check(with(WindConfig { mean: [1.0, x, 0.0], ..Default::default() }),
                  "disturbance.wind.mean[1]", &x.to_string())?;
            check(with(WindConfig { dryden: Some(DrydenConfig { airspeed: v, ..dryden }), ..Default::default() }),
                  "disturbance.wind.dryden.airspeed", &v.to_string())?;
            for alt in [low, high, x] {
                check(with(WindConfig { dryden: Some(DrydenConfig { altitude: alt, ..dryden }), ..Default::default() }),
                      "disturbance.wind.dryden.altitude", &alt.to_string())?;
            }
            check(with(WindConfig { gust: Some(GustConfig { t0: 1.0, duration: v, amplitude: [1.0; 3] }), ..Default::default() }),
                  "disturbance.wind.gust.duration", &v.to_string())?;
        }

        #[test]
        fn bad_initial_state(x in non_finite(), i in 0..3usize, which in 0..4usize) {
            let mut sc = base();
            let name = ["position", "velocity", "euler", "omega"][which];
            let slot = match which {
                0 => &mut sc.initial.position,
                1 => &mut sc.initial.velocity,
                2 => &mut sc.initial.euler,
                _ => &mut sc.initial.omega,
            };
            slot[i] = x;
            check(sc, &format!("initial.{name}[{i}]"), &x.to_string())?;
        }
    }

    // ----- random valid scenarios -----

    fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
        [lo..hi, lo..hi, lo..hi]
    }

    /// Strictly increasing times starting in [0, 1), 2 to 6 of them.
    fn times() -> impl Strategy<Value = Vec<f64>> {
        (0.0..1.0f64, prop::collection::vec(0.01..5.0f64, 1..6)).prop_map(|(t0, gaps)| {
            let mut t = vec![t0];
            for g in gaps {
                t.push(t.last().unwrap() + g);
            }
            t
        })
    }

    fn leaf_profile() -> impl Strategy<Value = Profile> {
        prop_oneof![
            Just(Profile::Zero),
            vec3(-2.0, 2.0).prop_map(|value| Profile::Constant { value }),
            (0.0..50.0f64, vec3(-2.0, 2.0)).prop_map(|(t0, value)| Profile::Step { t0, value }),
            (vec3(-1.0, 1.0), vec3(0.0, 3.0), vec3(-3.0, 3.0)).prop_map(
                |(amplitude, omega, phase)| Profile::Sinusoid {
                    amplitude,
                    omega,
                    phase
                }
            ),
            times()
                .prop_flat_map(|t| {
                    let n = t.len();
                    (Just(t), prop::collection::vec(vec3(-1.0, 1.0), n))
                })
                .prop_map(|(t, values)| Profile::Samples { t, values }),
        ]
    }

    fn profile() -> impl Strategy<Value = Profile> {
        prop_oneof![
            3 => leaf_profile(),
            1 => prop::collection::vec(leaf_profile(), 0..4).prop_map(|terms| Profile::Sum { terms }),
        ]
    }

    fn wind() -> impl Strategy<Value = Option<WindConfig>> {
        let dryden = (
            3.1..300.0f64,
            0.0..20.0f64,
            0.1..30.0f64,
            0..i64::MAX as u64,
            0.0005..0.01f64,
        )
            .prop_map(|(altitude, w20, airspeed, seed, dt)| DrydenConfig {
                altitude,
                w20,
                airspeed,
                seed,
                dt,
            });
        let gust =
            (0.0..50.0f64, 0.1..10.0f64, vec3(-5.0, 5.0)).prop_map(|(t0, duration, amplitude)| {
                GustConfig {
                    t0,
                    duration,
                    amplitude,
                }
            });
        prop::option::of(
            (
                vec3(-10.0, 10.0),
                0.0..1.0f64,
                prop::option::of(dryden),
                prop::option::of(gust),
            )
                .prop_map(|(mean, drag_coefficient, dryden, gust)| WindConfig {
                    mean,
                    drag_coefficient,
                    dryden,
                    gust,
                }),
        )
    }

    fn trajectory() -> impl Strategy<Value = TrajectoryConfig> {
        let yaw = -3.0..3.0f64;
        prop_oneof![
            Just(TrajectoryConfig::Paper),
            (vec3(-5.0, 5.0), yaw.clone())
                .prop_map(|(position, yaw)| TrajectoryConfig::Hover { position, yaw }),
            (vec3(-5.0, 5.0), 0.1..5.0f64, -2.0..2.0f64, yaw.clone()).prop_map(
                |(center, radius, omega, yaw)| TrajectoryConfig::Circle {
                    center,
                    radius,
                    omega,
                    yaw
                }
            ),
            (
                vec3(-5.0, 5.0),
                0.1..5.0f64,
                -2.0..2.0f64,
                -1.0..1.0f64,
                yaw.clone()
            )
                .prop_map(|(center, radius, omega, climb_rate, yaw)| {
                    TrajectoryConfig::Helix {
                        center,
                        radius,
                        omega,
                        climb_rate,
                        yaw,
                    }
                }),
            (vec3(-5.0, 5.0), 0.1..5.0f64, -2.0..2.0f64, yaw.clone()).prop_map(
                |(center, a, omega, yaw)| TrajectoryConfig::FigureEight {
                    center,
                    a,
                    omega,
                    yaw
                }
            ),
            (times(), yaw.clone())
                .prop_flat_map(|(times, yaw)| {
                    let n = times.len();
                    (
                        Just(times),
                        prop::collection::vec(vec3(-5.0, 5.0), n),
                        Just(yaw),
                    )
                })
                .prop_map(|(times, points, yaw)| TrajectoryConfig::Waypoints {
                    points,
                    times,
                    yaw
                }),
            (times(), yaw)
                .prop_flat_map(|(t, yaw)| {
                    let n = t.len();
                    (
                        Just(t),
                        prop::collection::vec(vec3(-5.0, 5.0), n),
                        Just(yaw),
                    )
                })
                .prop_map(|(t, pos, yaw)| TrajectoryConfig::Samples { t, pos, yaw }),
        ]
    }

    fn joints() -> impl Strategy<Value = JointTrajectoryConfig> {
        prop_oneof![
            Just(JointTrajectoryConfig::Paper),
            vec3(-3.0, 3.0).prop_map(|a| JointTrajectoryConfig::Fixed { angles: a.to_vec() }),
            (times(), any::<bool>())
                .prop_flat_map(|(t, quintic)| {
                    let n = t.len();
                    (
                        Just(t),
                        prop::collection::vec(vec3(-1.0, 1.0).prop_map(|a| a.to_vec()), n),
                        Just(quintic),
                    )
                })
                .prop_map(|(t, angles, quintic)| JointTrajectoryConfig::Samples {
                    t,
                    angles,
                    interpolation: if quintic {
                        Interpolation::Quintic
                    } else {
                        Interpolation::Cubic
                    },
                }),
        ]
    }

    fn controller() -> impl Strategy<Value = ControllerConfig> {
        prop_oneof![
            (
                vec3(0.5, 10.0),
                0.0..5.0f64,
                0.1..2.0f64,
                vec3(1.0, 20.0),
                any::<bool>()
            )
                .prop_map(|(lambda, beta, rho1, k_angle, dob)| {
                    ControllerConfig::Proposed(ProposedGains {
                        lambda,
                        beta,
                        rho1,
                        k_angle,
                        dob,
                        ..Default::default()
                    })
                }),
            (vec3(0.5, 10.0), 0.0..0.1f64, 0.01..0.2f64).prop_map(|(lambda, xi, tau_d)| {
                ControllerConfig::Baseline(BaselineGains {
                    lambda,
                    xi,
                    tau_d,
                    ..Default::default()
                })
            }),
        ]
    }

    prop_compose! {
        fn rates()(inner in prop::sample::select(vec![0.0005, 0.001, 0.002, 0.005]),
                   k in 1..20u32, l in 1..5u32, n in 1..2000u32) -> (Rates, f64) {
            let outer_dt = inner * k as f64;
            let log_dt = outer_dt * l as f64;
            (Rates { inner_dt: inner, outer_dt, log_dt }, log_dt * n as f64)
        }
    }

    prop_compose! {
        fn plant()(body_mass in 0.1..10.0f64, body_inertia in vec3(0.02, 0.04),
                   gravity in 0.0..20.0f64, cog in any::<bool>(), ideal in any::<bool>(),
                   rotors in prop::option::of((0.1..0.5f64, 0.0..1.0f64, 5.0..20.0f64)))
                   -> crate::plant::PlantConfig {
            crate::plant::PlantConfig {
                body_mass,
                body_inertia,
                gravity,
                thrust_line: if cog { ThrustLine::ThroughCog } else { ThrustLine::AtBodyOrigin },
                ideal_attitude: ideal,
                actuators: match rotors {
                    None => ActuatorConfig::Ideal,
                    Some((arm_length, thrust_min, thrust_max)) => ActuatorConfig::Rotors(RotorConfig {
                        arm_length, thrust_min, thrust_max, ..Default::default()
                    }),
                },
            }
        }
    }

    prop_compose! {
        fn scenario()(name in "[a-z][a-z0-9-]{0,10}", description in "[ -~]{0,30}",
                      (rates, duration) in rates(), plant in plant(),
                      link_masses in vec3(0.0, 0.5), joints in joints(),
                      payload_mass in 0.0..2.0f64, t_grasp in 0.0..50.0f64,
                      force in profile(), torque in profile(), wind in wind(),
                      trajectory in trajectory(), controller in controller(),
                      window in 0.0..1.0f64,
                      initial in (vec3(-5.0, 5.0), vec3(-1.0, 1.0), vec3(-0.5, 0.5), vec3(-1.0, 1.0)))
                      -> Scenario {
            Scenario {
                name,
                description,
                duration,
                rates,
                plant,
                arm: crate::arm::ArmConfig { link_masses: link_masses.to_vec(), joints, ..Default::default() },
                payload: crate::plant::Payload { mass: payload_mass, t_grasp },
                disturbance: crate::disturbance::DisturbanceConfig { force, torque, wind },
                trajectory,
                controller,
                initial: Initial {
                    position: initial.0,
                    velocity: initial.1,
                    euler: initial.2,
                    omega: initial.3,
                },
                sensors: None,
                metrics: super::MetricsConfig { from: window * duration },
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn valid_scenarios_round_trip(sc in scenario()) {
            prop_assert_eq!(sc.validate(), Ok(()));
            let text = sc.to_toml();
            let back = Scenario::from_toml(&text);
            prop_assert_eq!(back.as_ref(), Ok(&sc), "{}", text);
            // And the evaluable parts build.
            prop_assert!(sc.trajectory.build().is_ok());
            prop_assert!(sc.arm.joints.build().is_ok());
        }
    }
}

#[test]
fn overrides_address_array_elements() {
    let sc = Scenario::builtin("paper-attitude-s1").unwrap();
    let a = sc
        .with_override("disturbance.torque.value[1]", "0.4")
        .unwrap();
    assert_eq!(
        a.disturbance.torque.eval(0.0),
        crate::math::Vec3::new(0.25, 0.4, 0.10)
    );
    let b = sc.with_override("arm.dh[2].a", "0.1").unwrap();
    assert_eq!(b.arm.dh[2].a, 0.1);
    assert_eq!(b.arm.dh[1].a, 0.06);
    assert_error(
        sc.with_override("disturbance.torque.value[3]", "0.4"),
        &["disturbance.torque.value", "length 3"],
    );
    assert_error(
        sc.with_override("plant.body_mass[0]", "1"),
        &["not an array"],
    );
    assert_error(sc.with_override("arm.dh[x].a", "1"), &["indices"]);
    assert_error(sc.with_override("payload.mass[1", "1"), &["indices"]);
}

// ------------------------------------------------- the override rule (issue 9, item 1)

fn gains_of(sc: &Scenario) -> toml::Value {
    toml::Value::try_from(&sc.controller).unwrap()
}

#[test]
fn override_rule_type_first_then_gains() {
    let sc = Scenario::builtin("hover").unwrap();
    // A gain of a named controller is kept (it used to be reset by the type change).
    let b = sc
        .with_overrides(Some("baseline"), &[("controller.rho1", "5.0")])
        .unwrap();
    let kept = matches!(&b.controller, ControllerConfig::Baseline(g) if g.rho1 == 5.0);
    assert!(kept, "{:?}", b.controller);
    // A gain that exists only in the named type (se3's k_x) is accepted; integer to float.
    let s = sc
        .with_overrides(Some("se3"), &[("controller.k_x", "5")])
        .unwrap();
    let accepted = matches!(&s.controller, ControllerConfig::Se3(g) if g.k_x == 5.0);
    assert!(accepted, "{:?}", s.controller);
    // `controller.type` as an override switches the type, in any position of the list.
    for ov in [
        [("controller.type", "se3"), ("controller.k_x", "5")],
        [("controller.k_x", "5"), ("controller.type", "\"se3\"")],
    ] {
        assert_eq!(sc.with_overrides(None, &ov).unwrap(), s);
    }
    // Both ways of choosing must agree.
    assert_error(
        sc.with_overrides(Some("pid"), &[("controller.type", "se3")]),
        &["controller.type", "pid"],
    );
    let e = sc
        .with_overrides::<&str, &str>(Some("magic"), &[])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "unknown controller `magic` (known: proposed, baseline, se3, pid)"
    );
    let e = sc
        .with_overrides(None, &[("controller.type", "magic")])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "unknown controller.type `magic` (known: proposed, baseline, se3, pid)"
    );
    // A key given twice is an error, not "last one wins".
    assert_error(
        sc.with_overrides(None, &[("duration", "2"), ("duration", "3")]),
        &["duration", "once"],
    );
}

#[test]
fn choosing_the_files_type_keeps_its_gains() {
    let tuned = Scenario::builtin("hover")
        .unwrap()
        .with_override("controller.beta", "3.5")
        .unwrap();
    let same = tuned.with_controller("proposed").unwrap();
    assert_eq!(gains_of(&same), gains_of(&tuned));
    // Another type starts from its defaults; back again gives the defaults, not the file's.
    let other = tuned.with_controller("baseline").unwrap();
    assert_eq!(
        other.controller,
        ControllerConfig::from_name("baseline").unwrap()
    );
    let back = other.with_controller("proposed").unwrap();
    assert_eq!(
        back.controller,
        ControllerConfig::from_name("proposed").unwrap()
    );
}

#[test]
fn override_order_never_matters_and_validation_is_once() {
    let sc = Scenario::builtin("hover").unwrap();
    // Raising outer_dt above log_dt one at a time is invalid in one of the orders.
    assert!(sc.with_override("rates.outer_dt", "0.02").is_err());
    let a = [("rates.outer_dt", "0.02"), ("rates.log_dt", "0.04")];
    let b = [("rates.log_dt", "0.04"), ("rates.outer_dt", "0.02")];
    let ra = sc.with_overrides(None, &a).unwrap();
    let rb = sc.with_overrides(None, &b).unwrap();
    assert_eq!(ra, rb);
    assert_eq!((ra.rates.outer_dt, ra.rates.log_dt), (0.02, 0.04));
    // The final scenario is still validated; a wrong type is reported on its own key.
    assert_error(
        sc.with_overrides(None, &[("duration", "2"), ("plant.body_mass", "\"heavy\"")]),
        &["plant.body_mass", "heavy"],
    );
    assert_error(
        sc.with_overrides(None, &[("rates.outer_dt", "0.0105"), ("duration", "2")]),
        &["rates.outer_dt", "multiple"],
    );
}

// ------------------------------------------- fixed-length fields (issue 9, item 3)

#[test]
fn fixed_length_fields_reject_extra_elements_naming_the_field() {
    let base = "name = 'x'\nduration = 1.0\n";
    let cases = [
        (
            "[plant]\nbody_inertia = [0.1, 0.1, 0.2, 9.0]\n",
            "plant.body_inertia",
            3,
            4,
        ),
        (
            "[initial]\nposition = [0.0, 0.0, 1.0, 5.0]\n",
            "initial.position",
            3,
            4,
        ),
        (
            "[initial]\nvelocity = [0.0, 0.0, 1.0, 5.0, 6.0]\n",
            "initial.velocity",
            3,
            5,
        ),
        (
            "[initial]\neuler = [0.0, 0.0, 0.0, 0.0]\n",
            "initial.euler",
            3,
            4,
        ),
        (
            "[initial]\nomega = [0.0, 0.0, 0.0, 0.0]\n",
            "initial.omega",
            3,
            4,
        ),
        (
            "[arm.mount]\nrpy = [0.0, 0.0, 0.0]\ntranslation = [0.0, 0.0, -0.1, 1.0]\n",
            "arm.mount.translation",
            3,
            4,
        ),
        (
            "[arm.mount]\ntranslation = [0.0, 0.0, 0.0]\nrpy = [0.0, 0.0, 0.0, 0.0]\n",
            "arm.mount.rpy",
            3,
            4,
        ),
        (
            "[disturbance.wind]\nmean = [1.0, 0.0, 0.0, 2.0]\n",
            "disturbance.wind.mean",
            3,
            4,
        ),
    ];
    for (table, field, n, got) in cases {
        let e = Scenario::from_toml(&format!("{base}{table}")).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Invalid { .. }), "{msg}");
        assert!(
            msg.contains(field)
                && msg.contains(&format!("exactly {n} entries (got {got})"))
                && msg.contains("[0.") | msg.contains("[1."),
            "{msg}"
        );
        // The exact-length version of the same file parses.
        let ok = table.replace(", 9.0]", "]").replace(", 5.0, 6.0]", "]");
        let ok = if ok == table {
            ok.rsplit_once(", ")
                .map(|(a, _)| format!("{a}]\n"))
                .unwrap()
        } else {
            ok
        };
        Scenario::from_toml(&format!("{base}{ok}")).unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}

#[test]
fn overrides_reject_extra_elements_naming_the_key() {
    let sc = Scenario::builtin("gusty-circle").unwrap();
    for key in [
        "plant.body_inertia",
        "initial.position",
        "arm.mount.translation",
        "disturbance.wind.mean",
    ] {
        let e = sc
            .with_override(key, "[0.1, 0.1, 0.1, 0.1]")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!(
                "invalid value for `{key}`: [0.1, 0.1, 0.1, 0.1] (expected an array of \
                 exactly 3 entries (got 4))"
            )
        );
        sc.with_override(key, "[0.1, 0.1, 0.1]").unwrap();
        // Too short is an error naming the key too.
        assert_error(sc.with_override(key, "[0.1, 0.1]"), &[key, "3"]);
    }
    // Inside a tagged table (a trajectory) serde checks the length itself; the error
    // gives the line of the table.
    let text = "name = 'x'\nduration = 1.0\n[trajectory]\ntype = 'waypoints'\n\
                points = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0, 7.0]]\ntimes = [0.0, 1.0]\n";
    assert_error(
        Scenario::from_toml(text),
        &["[trajectory]", "invalid length 4, expected 3"],
    );
}

// ------------------------------------------------ reliability (issue 11)

#[test]
fn an_initial_state_beyond_the_divergence_bounds_is_invalid_input() {
    let sc = Scenario::builtin("hover").unwrap();
    let cases = [
        (
            "initial.position",
            "[0.0, 2e4, 1.0]",
            "initial.position[1]",
            "1e4 m",
        ),
        (
            "initial.velocity",
            "[0.0, 0.0, -1e3001]",
            "initial.velocity[2]",
            "",
        ),
        (
            "initial.velocity",
            "[5e3, 0.0, 0.0]",
            "initial.velocity[0]",
            "1e3 m/s",
        ),
        (
            "initial.omega",
            "[0.0, 1001.0, 0.0]",
            "initial.omega[1]",
            "1e3 rad/s",
        ),
    ];
    for (key, value, field, bound) in cases {
        let e = sc.with_override(key, value).unwrap_err();
        let msg = e.to_string();
        if bound.is_empty() {
            assert!(msg.contains(key), "{msg}");
            continue;
        }
        assert!(
            matches!(&e, Error::Invalid { field: f, .. } if f == field),
            "{msg}"
        );
        assert!(
            msg.contains(&format!("|value| <= {bound} (the divergence bound")),
            "{msg}"
        );
    }
    // Exactly at the bound is accepted (the run's own check is `> bound`).
    sc.with_override("initial.omega", "[1000.0, -1000.0, 0.0]")
        .unwrap();
}

#[test]
fn huge_gains_are_invalid_input_naming_the_gain() {
    let sc = Scenario::builtin("paper-attitude-s1").unwrap();
    let e = sc.with_override("controller.beta", "1e300").unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid value for `controller.beta`: 1e300 (expected a gain of magnitude <= 1e6 \
         (larger gains overflow the commands))"
    );
    let e = sc
        .with_override("controller.k_rate", "[6.0, 2e7, 6.0]")
        .unwrap_err();
    assert!(
        matches!(&e, Error::Invalid { field, .. } if field == "controller.k_rate[1]"),
        "{e}"
    );
    sc.with_override("controller.beta", "1e6").unwrap();
    // Every shipped scenario's gains are well inside the bound.
    for name in Scenario::builtin_names() {
        Scenario::builtin(name).unwrap();
    }
}

#[test]
fn every_tagged_table_refuses_an_unknown_field() {
    // `type` names the kind; a field no kind of that table has is refused. Serde refuses
    // it for a kind with fields (at its line); for a kind without fields it ignores it,
    // so the kept-versus-given check names it (it once was dropped silently).
    let at_line = "cannot parse scenario: line 5, column 1 (`bogus = 1`): unknown field `bogus`";
    for (table, kind, with_fields) in [
        ("plant.actuators", "ideal", false),
        ("plant.actuators", "rotors", true),
        ("trajectory", "paper", false),
        ("trajectory", "hover", true),
        ("arm.joints", "paper", false),
        ("disturbance.force", "zero", false),
        ("disturbance.torque", "zero", false),
    ] {
        let text = format!("name = 'x'\nduration = 1.0\n[{table}]\ntype = '{kind}'\nbogus = 1\n");
        let msg = Scenario::from_toml(&text).unwrap_err().to_string();
        let named = format!("unknown scenario key `{table}.bogus` (known: type)");
        if with_fields {
            assert!(msg.starts_with(at_line), "{table}: {msg}");
        } else {
            assert_eq!(msg, named, "{table}");
        }
        let data: toml::Value = toml::from_str(&text).unwrap();
        let e = Scenario::from_data(data).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("unknown scenario key `{table}.bogus`")),
            "{e}"
        );
        // Without the stray key the table is accepted.
        let text = text.replace("bogus = 1\n", "");
        assert!(Scenario::from_toml(&text).is_ok(), "{table} {kind}");
    }
}

#[test]
fn a_typo_in_a_gain_is_reported_at_its_own_line() {
    let text = "name = 'x'\nduration = 1.0\n[controller]\ntype = 'proposed'\nbeta = 1.0\n\
                  \u{20}\u{20}betta = 2.0\n";
    let msg = Scenario::from_toml(text).unwrap_err().to_string();
    assert!(
        msg.starts_with(
            "cannot parse scenario: line 6, column 3 (`betta = 2.0`): unknown field `betta`"
        ),
        "{msg}"
    );
    let text = "name = 'x'\nduration = 1.0\n[controller]\ntype = 'proposed'\nbeta = 1.0\nrho1 = 0.5\nbetaa = 2.0\n";
    let msg = Scenario::from_toml(text).unwrap_err().to_string();
    assert!(
        msg.starts_with("cannot parse scenario: line 7, column 1 (`betaa = 2.0`)"),
        "{msg}"
    );
}

#[test]
fn parse_errors_quote_a_bounded_excerpt_of_the_line() {
    let long: Vec<String> = (0..10_000).map(|i| format!("{i}.0")).collect();
    let text = format!(
        "name = 'x'\nduration = 1.0\nbogus = [{}]\n",
        long.join(", ")
    );
    let msg = Scenario::from_toml(&text).unwrap_err().to_string();
    assert!(msg.len() < 300, "{} chars: {}", msg.len(), &msg[..300]);
    assert!(
        msg.contains("line 3, column 1 (`bogus = [0.0, 1.0,"),
        "{msg}"
    );
    assert!(msg.contains("…`)"), "{msg}");
    // A short line is quoted whole.
    assert_error(
        Scenario::from_toml("name = 'x'\nduration = 'long'\n"),
        &["(`duration = 'long'`)"],
    );
}

#[test]
fn the_builtins_are_the_shipped_files_and_files_load_like_text() {
    // Independent path: the names are the files of scenarios/.
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter_map(|n| n.strip_suffix(".toml").map(str::to_string))
        .collect();
    files.sort();
    let mut names: Vec<String> = Scenario::builtin_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    names.sort();
    assert_eq!(names, files);
    for name in Scenario::builtin_names() {
        let path = std::path::PathBuf::from(dir).join(format!("{name}.toml"));
        let text = std::fs::read_to_string(&path).unwrap();
        let sc = Scenario::from_path(&path).unwrap();
        assert_eq!(sc, Scenario::from_toml(&text).unwrap(), "{name}");
        assert_eq!(sc, Scenario::builtin(name).unwrap(), "{name}");
    }
    let missing = std::path::Path::new(dir).join("no-such-scenario.toml");
    match Scenario::from_path(&missing) {
        Err(Error::Io { path, message }) => {
            assert_eq!(path, missing.display().to_string());
            assert!(!message.is_empty());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_override_of_a_missing_key_names_the_key_and_the_known_ones() {
    let sc = Scenario::builtin("hover").unwrap();
    match sc.with_override("plant.bogus", "1") {
        Err(Error::Unknown { kind, name, known }) => {
            assert_eq!(
                (kind.as_str(), name.as_str()),
                ("scenario key", "plant.bogus")
            );
            let mut want: Vec<String> = toml::Value::try_from(&sc.plant)
                .unwrap()
                .as_table()
                .unwrap()
                .keys()
                .cloned()
                .collect();
            want.sort();
            let mut got: Vec<&str> = known.split(", ").collect();
            got.sort();
            assert_eq!(got, want);
        }
        other => panic!("{other:?}"),
    }
    // A missing table of the optional `[sensors]` is created instead.
    let sc = sc
        .with_override("sensors.position.dropout", "0.25")
        .unwrap();
    assert_eq!(sc.sensors.unwrap().position.dropout, Some(0.25));
    // An override sets exactly its key: the rest of the scenario is unchanged.
    let base = Scenario::builtin("hover").unwrap();
    let mut want = base.clone();
    want.plant.body_mass = 2.5;
    assert_eq!(base.with_override("plant.body_mass", "2.5").unwrap(), want);
    // `2` for a float field, `[1, 0, 2]` for a float array: the numbers as floats.
    want.plant.body_mass = 2.0;
    assert_eq!(base.with_override("plant.body_mass", "2").unwrap(), want);
    let mut want = base.clone();
    want.initial.position = [1.0, 0.0, 2.0];
    assert_eq!(
        base.with_override("initial.position", "[1, 0, 2]").unwrap(),
        want
    );
}

#[test]
fn an_unknown_key_is_looked_for_in_its_own_table_only() {
    // Quoted, the key is not found at the start of a line of its table: the error points
    // at the table's header, not at the same name in the next table.
    let text = "name = 'x'\nduration = 1.0\n[controller]\ntype = 'proposed'\n\"betta\" = 2.0\n\
                [initial]\nbetta = 1.0\n";
    let msg = Scenario::from_toml(text).unwrap_err().to_string();
    assert!(
        msg.starts_with(
            "cannot parse scenario: line 3, column 1 (`[controller]`): unknown field `betta`"
        ),
        "{msg}"
    );
}

// ------------------------------------------------ overrides as values, data (issue 23)

#[test]
fn value_overrides_are_the_text_overrides() {
    let sc = Scenario::builtin("waypoints-grasp").unwrap();
    let cases: [(&str, &str); 5] = [
        ("payload.mass", "0.25"),
        ("plant.body_inertia", "[0.02, 0.02, 0.035]"),
        ("arm.dh[1].a", "0.2"),
        ("plant.thrust_line", "\"at-body-origin\""),
        ("duration", "3"),
    ];
    let text: Vec<(&str, &str)> = cases.to_vec();
    let values: Vec<(&str, OverrideValue)> = cases
        .iter()
        .map(|(k, v)| (*k, OverrideValue::new(OverrideValue::parse(v).value)))
        .collect();
    let by_text = sc.with_overrides(Some("se3"), &text).unwrap();
    assert_eq!(
        sc.with_override_values(Some("se3"), &values).unwrap(),
        by_text
    );
    assert_eq!(by_text.duration, 3.0); // an integer for a float field stays a float
                                       // Errors show the value's TOML literal, as the text form shows the text.
    let bad = [(
        "plant.body_mass",
        OverrideValue::new(toml::Value::String("heavy".into())),
    )];
    assert_eq!(
        sc.with_override_values(None, &bad).unwrap_err().to_string(),
        sc.with_override("plant.body_mass", "\"heavy\"")
            .unwrap_err()
            .to_string()
    );
}

#[test]
fn literals_parse_back_to_their_values() {
    for v in [
        toml::Value::Float(0.1),
        toml::Value::Float(1e-300),
        toml::Value::Float(f64::INFINITY),
        toml::Value::Float(f64::NEG_INFINITY),
        toml::Value::Integer(i64::MIN),
        toml::Value::Boolean(true),
        toml::Value::String("a \"quoted\"\nline".into()),
        toml::Value::Array(vec![toml::Value::Float(2.0), toml::Value::Integer(3)]),
    ] {
        assert_eq!(
            OverrideValue::parse(&literal(&v)).value,
            v,
            "{}",
            literal(&v)
        );
    }
    assert_eq!(literal(&toml::Value::Float(2.0)), "2.0");
    assert!(OverrideValue::parse("nan")
        .value
        .as_float()
        .unwrap()
        .is_nan());
}

#[test]
fn data_errors_name_the_field_not_a_line() {
    let mut root = toml::Value::try_from(Scenario::builtin("waypoints-grasp").unwrap()).unwrap();
    root["arm"]["dh"][1]
        .as_table_mut()
        .unwrap()
        .insert("a".into(), toml::Value::String("long".into()));
    let e = Scenario::from_data(root.clone()).unwrap_err();
    assert!(
        matches!(&e, Error::Invalid { field, value, .. } if field == "arm.dh[1].a" && value == "\"long\""),
        "{e}"
    );
    assert!(!e.to_string().contains("line"), "{e}");
    let mut unknown = root.clone();
    unknown["arm"]["dh"][1]["a"] = toml::Value::Float(0.1);
    unknown["plant"]
        .as_table_mut()
        .unwrap()
        .insert("bodymass".into(), toml::Value::Float(1.0));
    let e = Scenario::from_data(unknown).unwrap_err().to_string();
    assert!(
        e.starts_with("unknown scenario key `plant.bodymass` (known: body_mass, "),
        "{e}"
    );
    // A missing field names itself.
    let mut missing = toml::Table::new();
    missing.insert("name".into(), toml::Value::String("m".into()));
    assert_error(
        Scenario::from_data(toml::Value::Table(missing)),
        &["missing field `duration`"],
    );
}

#[test]
fn an_arm_gain_or_drive_override_starts_from_the_defaults_in_force() {
    // hover-reach leaves `[arm.controller]` and `[arm.drive]` out (defaults): a gain or a
    // drive field overrides the default joint-pd controller and drives, keeping the rest.
    let sc = Scenario::builtin("hover-reach").unwrap();
    let got = sc
        .with_overrides(
            None,
            &[
                ("arm.controller.k_p", "20.0"),
                ("arm.drive.torque_max", "2.5"),
            ],
        )
        .unwrap();
    let mut want = toml::Value::try_from(&sc).unwrap();
    let arm = want["arm"].as_table_mut().unwrap();
    let mut controller = toml::Value::try_from(&sc.arm.controller).unwrap();
    controller["k_p"] = toml::Value::Float(20.0);
    arm.insert("controller".into(), controller);
    let mut drive = toml::Value::try_from(&sc.arm.drive).unwrap();
    drive["torque_max"] = toml::Value::Float(2.5);
    arm.insert("drive".into(), drive);
    assert_eq!(got, Scenario::from_data(want).unwrap());
    assert_ne!(got.arm.controller, sc.arm.controller);
    // A prescribed scenario overridden elsewhere writes the same TOML as before.
    let hover = Scenario::builtin("hover").unwrap();
    let moved = hover.with_override("duration", "2.0").unwrap();
    assert_eq!(
        toml::to_string(&moved).unwrap(),
        toml::to_string(&hover)
            .unwrap()
            .replace("duration = 10.0", "duration = 2.0")
    );
}

#[test]
fn the_arm_tables_are_written_only_when_they_differ_from_the_defaults() {
    // The TOML of a scenario leaves out `[arm.controller]` and `[arm.drive]` at their
    // defaults (every prescribed scenario's text stays as it was) and writes them when set.
    let sc = Scenario::builtin("hover-reach").unwrap();
    let text = sc.to_toml();
    assert!(!text.contains("[arm.controller]") && !text.contains("[arm.drive]"));
    let tuned = sc
        .with_overrides(None, &[("arm.controller.k_p", "20.0")])
        .unwrap();
    let text = tuned.to_toml();
    assert!(text.contains("[arm.controller]") && !text.contains("[arm.drive]"));
    let driven = sc
        .with_overrides(None, &[("arm.drive.torque_max", "2.5")])
        .unwrap();
    let text = driven.to_toml();
    assert!(!text.contains("[arm.controller]") && text.contains("[arm.drive]"));
    assert_eq!(Scenario::from_toml(&text).unwrap(), driven);
}
