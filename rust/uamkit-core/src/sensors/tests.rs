//! The must-holds of SPEC §10: bit-identity when ideal, noise and bias statistics, exact
//! latency, Mahony convergence and its noise bound, seeding, and the errors.

use nalgebra::UnitQuaternion;

use super::*;
use crate::math::Vec3;
use crate::plant::State;
use crate::scenario::Scenario;
use crate::sim::{simulate, Log};

const H: f64 = 0.001;
const G: f64 = 9.81;

fn ideal() -> SensorSpec {
    Profile::Ideal.spec()
}

/// [`ideal`] with `seed` and white noise of densities `gyro` (rad/s/√Hz) and `accel`
/// (m/s²/√Hz) on the inertial sensors.
fn noisy(seed: u64, gyro: f64, accel: f64) -> SensorSpec {
    let mut spec = ideal();
    spec.seed = seed;
    spec.gyro.noise_density = gyro;
    spec.accel.noise_density = accel;
    spec
}

/// A slowly moving, turning state at time `t` (s), and its `Ẍ` (W).
fn moving(t: f64) -> (State, Vec3) {
    let s = State {
        x: Vec3::new(t.sin(), 0.5 * t, 1.0 - t.cos()),
        v: Vec3::new(t.cos(), 0.5, t.sin()),
        q: UnitQuaternion::from_euler_angles(0.1 * t.sin(), -0.05 * t, 0.3 * t),
        omega: Vec3::new(0.2 * t.cos(), -0.05, 0.3),
    };
    (s, Vec3::new(-t.sin(), 0.0, t.cos()))
}

/// `n` readings of `spec` on the moving state.
fn readings(spec: &SensorSpec, n: usize) -> Vec<Reading> {
    let mut se = Sensors::new(spec, H, 0.0, G).unwrap();
    (0..n)
        .map(|k| {
            let t = k as f64 * H;
            let (s, a) = moving(t);
            se.measure(t, &s, &a).unwrap()
        })
        .collect()
}

fn with_sensors(name: &str, sensors: Option<SensorsConfig>, duration: f64) -> Scenario {
    let mut sc = Scenario::builtin(name).unwrap();
    sc.duration = duration;
    sc.sensors = sensors;
    sc
}

#[test]
fn ideal_sensors_are_bit_identical_to_none() {
    for name in ["paper-position", "paper-attitude-s1", "paper-attitude-s2"] {
        for ctrl in ["proposed", "baseline"] {
            let plain = with_sensors(name, None, 1.0).with_controller(ctrl).unwrap();
            let mut sensed = plain.clone();
            // Zero σ, bias and latency, but every stream present and a non-default seed.
            sensed.sensors = Some(SensorsConfig {
                seed: 99,
                ..SensorsConfig::default()
            });
            let (a, b) = (simulate(&plain).unwrap(), simulate(&sensed).unwrap());
            for c in crate::sim::COLUMNS {
                assert!(
                    (c.data)(&a) == (c.data)(&b),
                    "{name}/{ctrl}: column {}",
                    c.name
                );
            }
            assert_eq!(a, b);
            // Without sensors the measured columns are the truth.
            assert_eq!(a.x_m, a.x);
            assert_eq!(a.v_m, a.v);
            assert_eq!(a.q_m, a.q);
            assert_eq!(a.euler_m, a.euler);
            assert_eq!(a.omega_m, a.omega);
        }
    }
}

/// Sample mean and variance of each axis of `e`, against `N(0, σ²)`: the mean within 4
/// standard errors, `(n−1)s²/σ²` within 4 standard deviations of χ²(n−1).
fn check_white(what: &str, e: &[Vec3], sigma: f64) {
    let n = e.len() as f64;
    for i in 0..3 {
        let mean = e.iter().map(|v| v[i]).sum::<f64>() / n;
        let var = e.iter().map(|v| (v[i] - mean).powi(2)).sum::<f64>() / (n - 1.0);
        assert!(
            mean.abs() < 4.0 * sigma / n.sqrt(),
            "{what}[{i}]: mean {mean:e} vs σ {sigma:e}"
        );
        let chi = (n - 1.0) * var / (sigma * sigma);
        let sd = (2.0 * (n - 1.0)).sqrt();
        assert!(
            (chi - (n - 1.0)).abs() < 4.0 * sd,
            "{what}[{i}]: variance {var:e} vs {:e}",
            sigma * sigma
        );
    }
}

#[test]
fn noise_statistics_match_the_configuration() {
    let n = 20_000;
    let mut spec = noisy(7, 2e-4, 3e-3);
    spec.position.sigma_position = 0.01;
    spec.position.sigma_velocity = 0.02;
    spec.attitude.sigma = 0.005;
    let r = readings(&spec, n);
    let truth: Vec<(State, Vec3)> = (0..n).map(|k| moving(k as f64 * H)).collect();
    let err = |f: &dyn Fn(&Reading, &State, &Vec3) -> Vec3| -> Vec<Vec3> {
        r.iter().zip(&truth).map(|(r, (s, a))| f(r, s, a)).collect()
    };
    check_white("gyro", &err(&|r, s, _| r.gyro - s.omega), 2e-4 / H.sqrt());
    check_white(
        "accel",
        &err(&|r, s, a| r.accel - s.q.inverse_transform_vector(&(a + G * Vec3::z()))),
        3e-3 / H.sqrt(),
    );
    check_white("position", &err(&|r, s, _| r.measured.x - s.x), 0.01);
    check_white("velocity", &err(&|r, s, _| r.measured.v - s.v), 0.02);
    check_white(
        "attitude",
        &err(&|r, s, _| (s.q.inverse() * r.measured.q).scaled_axis()),
        0.005,
    );
}

#[test]
fn the_bias_random_walk_variance_grows_linearly() {
    // Var b(t) = σ_b² t per axis, over many seeds, at t and 2t.
    let (seeds, steps) = (400u64, 1000usize);
    let sigma_b = 0.01;
    let mut at = [Vec::new(), Vec::new()];
    for seed in 0..seeds {
        let mut spec = ideal().gyro;
        spec.bias_walk = sigma_b;
        let mut gyro = super::noise::Inertial::new(&spec, H, &mut super::noise::Seeds::new(seed));
        for k in 0..2 * steps {
            gyro.sample(&Vec3::zeros());
            if k + 1 == steps || k + 1 == 2 * steps {
                at[usize::from(k + 1 == 2 * steps)].push(gyro.bias());
            }
        }
    }
    for (i, b) in at.iter().enumerate() {
        let t = ((i + 1) * steps) as f64 * H;
        check_white(&format!("bias at {t} s"), b, sigma_b * t.sqrt());
    }
}

#[test]
fn a_delayed_stream_is_the_undelayed_one_shifted_exactly() {
    let mut fast = noisy(3, 1e-3, 1e-2);
    fast.position.sigma_position = 0.01;
    fast.position.rate = 100.0;
    fast.attitude.sigma = 0.01;
    let mut slow = fast;
    slow.gyro.latency = 0.002;
    slow.accel.latency = 0.003;
    slow.position.latency = 0.005;
    slow.attitude.latency = 0.007;
    let (a, b) = (readings(&fast, 300), readings(&slow, 300));
    for n in 10..300 {
        assert!(b[n].gyro == a[n - 2].gyro, "gyro at {n}");
        assert!(b[n].accel == a[n - 3].accel, "accel at {n}");
        assert!(b[n].measured.x == a[n - 5].measured.x, "position at {n}");
        assert!(b[n].measured.q == a[n - 7].measured.q, "attitude at {n}");
    }
    // Before the first delivery the stream holds its first sample.
    assert!(b[1].gyro == a[0].gyro);
}

#[test]
fn in_the_loop_the_controller_sees_the_state_of_d_earlier() {
    // Noiseless position and velocity 10 ms late (one log period): each logged X_m is
    // exactly the X logged one row earlier.
    let cfg = SensorsConfig {
        position: PositionConfig {
            latency: Some(0.01),
            ..PositionConfig::default()
        },
        ..SensorsConfig::default()
    };
    let log = simulate(&with_sensors("paper-attitude-s1", Some(cfg), 2.0)).unwrap();
    let row = |c: &[f64], k: usize| [c[3 * k], c[3 * k + 1], c[3 * k + 2]];
    for k in 1..log.len() {
        assert_eq!(row(&log.x_m, k), row(&log.x, k - 1), "row {k}");
        assert_eq!(row(&log.v_m, k), row(&log.v, k - 1), "row {k}");
    }
    // And the loop still differs from the undelayed one.
    let plain = simulate(&with_sensors("paper-attitude-s1", None, 2.0)).unwrap();
    assert_ne!(plain.x, log.x);
}

#[test]
fn jitter_never_reorders_position_samples() {
    let mut spec = ideal();
    spec.position.latency = 0.002;
    spec.position.jitter = 5;
    let r = readings(&spec, 2000);
    // x = sin t is increasing on [0, 2]: delivered samples never go back in time.
    for w in r.windows(2) {
        assert!(w[1].measured.x.y >= w[0].measured.x.y);
    }
    let lags: Vec<usize> = (10..2000)
        .map(|n| ((n as f64 * H * 0.5 - r[n].measured.x.y) / (0.5 * H)).round() as usize)
        .collect();
    assert!(lags.iter().all(|l| (2..=7).contains(l)), "{lags:?}");
    assert!(lags.contains(&2) && lags.contains(&7));
}

#[test]
fn dropouts_hold_the_last_sample() {
    let mut spec = ideal();
    spec.position.dropout = 0.3;
    let r = readings(&spec, 5000);
    let held = r
        .windows(2)
        .filter(|w| w[1].measured.x == w[0].measured.x)
        .count() as f64;
    // A held sample is a lost one: about 30 % (binomial, 4 σ).
    let (n, p) = (4999.0, 0.3);
    assert!(
        (held - n * p).abs() < 4.0 * (n * p * (1.0 - p)).sqrt(),
        "{held}"
    );
}

fn tilt_error(est: &UnitQuaternion<f64>, truth: &UnitQuaternion<f64>) -> Vec3 {
    let up_t = truth.inverse_transform_vector(&Vec3::z());
    let up_e = est.inverse_transform_vector(&Vec3::z());
    up_t.cross(&up_e)
}

#[test]
fn mahony_converges_to_the_true_attitude_in_noiseless_hover() {
    let truth = UnitQuaternion::from_euler_angles(0.05, -0.02, 0.4);
    let start = UnitQuaternion::from_euler_angles(0.3, 0.2, -0.3);
    let mut m = Mahony::new(2.0, 0.0, start);
    let up = truth.inverse_transform_vector(&(G * Vec3::z()));
    let mut prev = f64::INFINITY;
    for k in 1..=10_000 {
        let e = m.update(H, &EstimatorInput::new(Vec3::zeros(), up, Some(truth)));
        if k % 1000 == 0 {
            let err = (truth.inverse() * e.q).angle();
            assert!(err < prev, "not decreasing at {k}: {err}");
            prev = err;
        }
    }
    // 10 s at k_p = 2 /s: e^{-20} of the initial error.
    assert!(prev < 1e-6, "{prev}");
}

#[test]
fn mahony_learns_a_constant_gyro_bias() {
    let truth = UnitQuaternion::identity();
    let mut m = Mahony::new(2.0, 1.0, truth);
    let bias = Vec3::new(0.01, -0.02, 0.005);
    for _ in 0..30_000 {
        m.update(H, &EstimatorInput::new(bias, G * Vec3::z(), Some(truth)));
    }
    assert!((m.bias() - bias).norm() < 1e-6, "{:?}", m.bias());
}

#[test]
fn mahony_error_with_noise_matches_the_gain_bound() {
    // Stationary tilt-error variance per axis: σ_g²/(2 k_p) + k_p σ_a²/(2 g²).
    let (k_p, sg, sa) = (5.0, 1e-3, 2e-3);
    let mut spec = noisy(11, sg, sa);
    spec.attitude.mode = AttitudeMode::Estimated;
    spec.attitude.k_p = k_p;
    spec.attitude.k_i = 0.0;
    let mut se = Sensors::new(&spec, H, 0.0, G).unwrap();
    let s = State::default();
    let var = sg * sg / (2.0 * k_p) + k_p * sa * sa / (2.0 * G * G);
    let (mut sum, mut n, mut worst) = (Vec3::zeros(), 0.0, 0.0f64);
    for k in 0..60_000 {
        let r = se.measure(k as f64 * H, &s, &Vec3::zeros()).unwrap();
        if k >= 2000 {
            let e = tilt_error(&r.measured.q, &s.q);
            sum += e.component_mul(&e);
            n += 1.0;
            worst = worst.max(e.x.abs()).max(e.y.abs());
        }
    }
    for i in 0..2 {
        let rms = (sum[i] / n).sqrt();
        let want = var.sqrt();
        // 58 s over a correlation time of 1/k_p = 0.2 s: ~290 independent samples.
        assert!(
            (0.75 * want..1.25 * want).contains(&rms),
            "axis {i}: RMS {rms:e} vs {want:e}"
        );
    }
    assert!(worst < 6.0 * var.sqrt(), "{worst:e}");
}

#[test]
fn the_estimated_mode_starts_at_the_truth() {
    let spec = Profile::MocapLab.spec();
    let r = readings(&spec, 1);
    assert_eq!(r[0].measured.q, moving(0.0).0.q);
}

#[test]
fn same_seed_same_run_other_seed_other_noise() {
    let run = |seed: u64| {
        let cfg = SensorsConfig {
            profile: Profile::MocapLab,
            seed,
            ..SensorsConfig::default()
        };
        simulate(&with_sensors("paper-attitude-s1", Some(cfg), 1.0)).unwrap()
    };
    let (a, b, c): (Log, Log, Log) = (run(1), run(1), run(2));
    assert_eq!(a, b);
    assert_ne!(a.x_m, c.x_m);
    assert_ne!(a.omega_m, c.omega_m);
    // Different streams of one seed are independent: gyro and accelerometer noise differ.
    let r = readings(
        &SensorSpec {
            seed: 1,
            ..Profile::MocapLab.spec()
        },
        2,
    );
    assert_ne!(r[1].gyro - moving(H).0.omega, r[1].accel);
}

#[test]
fn measuring_out_of_order_is_an_error() {
    let mut se = Sensors::new(&ideal(), H, 0.0, G).unwrap();
    let s = State::default();
    let a = se.measure(0.0, &s, &Vec3::zeros()).unwrap();
    // The same tick again: the same reading.
    assert_eq!(se.measure(0.0, &s, &Vec3::zeros()).unwrap(), a);
    let e = se.measure(0.003, &s, &Vec3::zeros()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid value for `sensors.measure t`: 0.003 (expected the next sensor tick 0.001 s \
         (t0 + n·inner_dt, one call per inner step))"
    );
}

fn toml_error(table: &str) -> String {
    let mut text = Scenario::builtin("hover").unwrap().to_toml();
    text.push_str(table);
    Scenario::from_toml(&text).unwrap_err().to_string()
}

#[test]
fn bad_sensor_values_name_the_field_value_and_range() {
    let cases = [
        (
            "[sensors.position]\nlatency = 0.0015\n",
            "invalid value for `sensors.position.latency`: 0.0015 (expected a multiple of \
             rates.inner_dt = 0.001 s in [0, 1] s)",
        ),
        (
            "[sensors.gyro]\nnoise_density = -1.0\n",
            "invalid value for `sensors.gyro.noise_density`: -1 (expected a finite value in \
             [0, 10] rad/s/√Hz)",
        ),
        (
            "[sensors.accel]\nbias0 = [0.0, nan, 0.0]\n",
            "invalid value for `sensors.accel.bias0[1]`: NaN (expected a finite value in \
             [-100, 100] m/s²)",
        ),
        (
            "[sensors.position]\ndropout = 1.0\n",
            "invalid value for `sensors.position.dropout`: 1 (expected a probability in [0, 1))",
        ),
        (
            "[sensors.position]\nrate = 300.0\n",
            "invalid value for `sensors.position.rate`: 300 (expected 0 (every inner step) or \
             a rate in (0, 1000] Hz whose period is a multiple of rates.inner_dt = 0.001 s)",
        ),
        (
            "[sensors.attitude]\njitter = 5000\n",
            "invalid value for `sensors.attitude.jitter`: 5000 (expected an integer number of \
             inner steps in [0, 1000])",
        ),
        (
            "[sensors]\nseed = 9223372036854775807\n[sensors.attitude]\nk_p = inf\n",
            "invalid value for `sensors.attitude.k_p`: inf (expected a finite value in [0, \
             1000] 1/s)",
        ),
    ];
    for (table, want) in cases {
        assert_eq!(toml_error(table), want, "{table}");
    }
    let e = toml_error("[sensors]\nprofile = \"lab\"\n");
    assert!(
        e.contains("unknown variant `lab`, expected one of `ideal`, `mocap-lab`, `gnss-imu`"),
        "{e}"
    );
    let e = toml_error("[sensors.gyro]\nnoise = 1.0\n");
    assert!(e.contains("unknown field `noise`"), "{e}");
}

#[test]
fn profile_fields_are_overridden_and_round_trip() {
    let sc = Scenario::builtin("hover")
        .unwrap()
        .with_override("sensors.profile", "gnss-imu")
        .unwrap()
        .with_override("sensors.position.sigma_position", "0.5")
        .unwrap();
    let spec = sc.sensors.unwrap().resolve();
    assert_eq!(spec.position.sigma_position, 0.5);
    assert_eq!(spec.position.rate, 10.0);
    assert_eq!(spec.attitude.mode, AttitudeMode::Estimated);
    let back = Scenario::from_toml(&sc.to_toml()).unwrap();
    assert_eq!(back, sc);
    let e = Scenario::builtin("hover")
        .unwrap()
        .with_override("sensors.gyro.noise", "1.0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("sensors.gyro.noise"), "{e}");
}

#[test]
fn a_user_estimator_replaces_mahony() {
    /// Dead reckoning on the gyro alone, counting its updates.
    #[derive(Debug)]
    struct Gyro {
        q: UnitQuaternion<f64>,
        updates: usize,
    }
    impl AttitudeEstimator for Gyro {
        fn reset(&mut self, q0: UnitQuaternion<f64>) {
            self.q = q0;
        }
        fn update(&mut self, dt: f64, input: &EstimatorInput) -> AttitudeEstimate {
            self.updates += 1;
            self.q *= UnitQuaternion::from_scaled_axis(input.gyro * dt);
            AttitudeEstimate {
                q: self.q,
                omega: input.gyro,
            }
        }
    }
    let mut spec = ideal();
    spec.attitude.mode = AttitudeMode::Estimated;
    let est = Gyro {
        q: UnitQuaternion::identity(),
        updates: 0,
    };
    let mut se = Sensors::new(&spec, H, 0.0, G)
        .unwrap()
        .with_estimator(Box::new(est));
    // A constant 0.5 rad/s roll from level: the estimate is the integral, exactly as the
    // composition of the per-step rotations.
    let mut want = UnitQuaternion::identity();
    for k in 0..100 {
        let t = k as f64 * H;
        let s = State {
            omega: Vec3::new(0.5, 0.0, 0.0),
            ..State::default()
        };
        let r = se.measure(t, &s, &Vec3::zeros()).unwrap();
        if k > 0 {
            want *= UnitQuaternion::from_scaled_axis(Vec3::new(0.5, 0.0, 0.0) * H);
        }
        assert_eq!(r.measured.q, want, "tick {k}");
    }
}
