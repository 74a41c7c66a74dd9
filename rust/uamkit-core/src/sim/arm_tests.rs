//! The closed loop with a torque-actuated arm (SPEC §11c): a locked arm hovers, stiffer
//! computed-torque gains approach the prescribed model, the log and the metrics.

use crate::metrics::Summary;
use crate::scenario::Scenario;
use crate::sim::{simulate, Log};

/// `name` with thrust at O and the arm torque-actuated, with overrides.
fn actuated(name: &str, extra: &[(&str, &str)]) -> Scenario {
    let mut o = vec![
        ("plant.thrust_line", "\"at-body-origin\""),
        ("arm.actuation", "\"torque\""),
    ];
    o.extend_from_slice(extra);
    Scenario::builtin(name)
        .unwrap()
        .with_overrides(None, &o)
        .unwrap()
}

/// Largest distance between the positions of two logs of the same grid, m.
fn max_position_gap(a: &Log, b: &Log) -> f64 {
    a.x.chunks(3)
        .zip(b.x.chunks(3))
        .map(|(p, q)| {
            let d: f64 = p.iter().zip(q).map(|(x, y)| (x - y) * (x - y)).sum();
            d.sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_locked_arm_with_gravity_compensation_hovers() {
    let sc = actuated(
        "hover",
        &[
            ("duration", "4.0"),
            ("arm.joints.angles", "[0.3, -0.5, 0.4]"),
        ],
    );
    let log = simulate(&sc).unwrap();
    assert_eq!(log.joints, 3);
    let s = Summary::of(&log);
    eprintln!("{s:?}");
    let last = log.len() - 1;
    let x = Log::vec3(&log.x, last);
    assert!(
        (x - nalgebra::Vector3::new(0.0, 0.0, 1.0)).norm() < 0.01,
        "{x}"
    );
    // The joints hold their reference (gravity compensated: no steady PD error).
    for j in 0..3 {
        let th = log.theta[3 * last + j];
        let r = log.theta_ref[3 * last + j];
        assert!((th - r).abs() < 1e-3, "joint {j}: {th} vs {r}");
    }
    assert!(s.joint_rmse.unwrap() < 0.01, "{s:?}");
    assert_eq!(s.joint_saturation_fraction, Some(0.0));
    assert!(s.joint_torque_peak.unwrap() > 0.0);
}

#[test]
fn stiffer_computed_torque_gains_approach_the_prescribed_model() {
    let base = [
        ("duration", "3.0"),
        ("plant.thrust_line", "\"at-body-origin\""),
    ];
    let prescribed = Scenario::builtin("paper-attitude-s1")
        .unwrap()
        .with_overrides(None, &base)
        .unwrap();
    let reference = simulate(&prescribed).unwrap();
    let mut gaps = Vec::new();
    for w in ["5.0", "10.0", "20.0", "40.0", "80.0"] {
        let sc = actuated(
            "paper-attitude-s1",
            &[
                ("duration", "3.0"),
                ("arm.controller.type", "\"computed-torque\""),
                ("arm.controller.omega_n", w),
                ("arm.drive.torque_max", "inf"),
            ],
        );
        let log = simulate(&sc).unwrap();
        gaps.push(max_position_gap(&log, &reference));
    }
    eprintln!("{gaps:?}");
    for w in gaps.windows(2) {
        assert!(w[1] < w[0], "not monotone: {gaps:?}");
    }
    assert!(gaps[4] < 0.1 * gaps[0], "{gaps:?}");
}

#[test]
fn prescribed_logs_have_no_joint_columns() {
    let sc = Scenario::builtin("hover")
        .unwrap()
        .with_override("duration", "0.05")
        .unwrap();
    let log = simulate(&sc).unwrap();
    assert_eq!(log.joints, 0);
    assert!(log.theta.is_empty() && log.tau_joint.is_empty());
    assert!(!log.columns().iter().any(|(n, _, _)| *n == "theta"));
    assert!(!log.to_csv().lines().next().unwrap().contains("theta_1"));
    let s = Summary::of(&log);
    assert_eq!(
        (
            s.joint_rmse,
            s.joint_torque_peak,
            s.joint_saturation_fraction
        ),
        (None, None, None)
    );
}

#[test]
fn actuated_logs_have_one_column_per_joint() {
    let sc = actuated("hover", &[("duration", "0.05")]);
    let log = simulate(&sc).unwrap();
    let csv = log.to_csv();
    let header = csv.lines().next().unwrap();
    assert!(
        header.ends_with(
            ",theta_1,theta_2,theta_3,theta_dot_1,theta_dot_2,theta_dot_3,theta_ref_1,\
             theta_ref_2,theta_ref_3,theta_m_1,theta_m_2,theta_m_3,theta_dot_m_1,\
             theta_dot_m_2,theta_dot_m_3,tau_joint_cmd_1,tau_joint_cmd_2,tau_joint_cmd_3,\
             tau_joint_1,tau_joint_2,tau_joint_3,joint_saturated_1,joint_saturated_2,\
             joint_saturated_3,joint_limit_1,joint_limit_2,joint_limit_3"
        ),
        "{header}"
    );
    assert_eq!(
        csv.lines().nth(1).unwrap().split(',').count(),
        header.split(',').count()
    );
    for (name, w, data) in log.columns() {
        assert_eq!(data.len(), w * log.len(), "{name}");
    }
    // Without [sensors] the encoders are exact.
    assert_eq!(log.theta_m, log.theta);
    assert_eq!(log.theta_dot_m, log.theta_dot);
}

#[test]
fn with_sensors_the_arm_controller_sees_quantised_late_encoders() {
    let sc = actuated(
        "hover",
        &[
            ("duration", "0.5"),
            ("arm.joints.angles", "[0.3, -0.5, 0.4]"),
            ("sensors.profile", "\"mocap-lab\""),
        ],
    );
    let log = simulate(&sc).unwrap();
    let q = std::f64::consts::TAU / 4096.0;
    for v in &log.theta_m {
        let k = v / q;
        assert!(
            (k - k.round()).abs() < 1e-9,
            "{v} is not a multiple of 2π/4096"
        );
    }
    assert_ne!(log.theta_m, log.theta);
    // Still within one step of the truth, and the loop still holds the arm.
    let err = log
        .theta_m
        .iter()
        .zip(&log.theta)
        .map(|(m, t)| (m - t).abs())
        .fold(0.0, f64::max);
    assert!(err < 0.01, "{err}");
    assert!(Summary::of(&log).joint_rmse.unwrap() < 0.01);
    // A bad encoder field is named.
    let e = sc
        .with_override("sensors.encoders.rate_cutoff", "-1.0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("sensors.encoders.rate_cutoff"), "{e}");
}

#[test]
fn the_shipped_actuated_scenarios_run_and_hover_reach_saturates() {
    let sc = Scenario::builtin("hover-reach").unwrap();
    assert!(sc.validate().is_ok());
    let log = simulate(&sc).unwrap();
    let s = Summary::of(&log);
    eprintln!("hover-reach: {s:?}");
    let sat = s.joint_saturation_fraction.unwrap();
    assert!(sat > 0.0, "{s:?}");
    assert!(s.joint_torque_peak.unwrap() <= crate::arm::DriveConfig::TORQUE_MAX);
    assert!(log.joint_saturated.contains(&1.0));
    // The vehicle rides it out: still near the hover point at the end.
    let last = log.len() - 1;
    let x = Log::vec3(&log.x, last);
    assert!(
        (x - nalgebra::Vector3::new(0.0, 0.0, 1.0)).norm() < 0.05,
        "{x}"
    );
    let sc = Scenario::builtin("paper-attitude-s1-actuated")
        .unwrap()
        .with_override("duration", "5.0")
        .unwrap();
    let s = Summary::of(&simulate(&sc).unwrap());
    eprintln!("s1-actuated: {s:?}");
    assert!(s.joint_rmse.unwrap() < 0.01, "{s:?}");
    assert_eq!(s.joint_saturation_fraction, Some(0.0));
}

#[test]
fn a_joint_beyond_its_soft_limit_is_pushed_back_and_logged() {
    // Joint 2 asked for 0.4 rad with a stop at 0.2 rad: it rests against the stop.
    let sc = actuated(
        "hover",
        &[
            ("duration", "2.0"),
            ("arm.joints.angles", "[0.0, 0.4, 0.0]"),
            (
                "arm.drive.limits",
                "[[-3.0, 3.0], [-0.2, 0.2], [-3.0, 3.0]]",
            ),
            ("arm.drive.limit_stiffness", "200.0"),
        ],
    );
    let log = simulate(&sc).unwrap();
    let last = log.len() - 1;
    let th = log.theta[3 * last + 1];
    assert!(th > 0.2 && th < 0.3, "{th}");
    assert_eq!(log.joint_limit[3 * last + 1], 1.0);
    assert_eq!(log.joint_limit[3 * last], 0.0);
    // Without the stop it reaches its reference.
    let free = simulate(
        &sc.with_override("arm.drive.limit_stiffness", "0.0")
            .unwrap(),
    )
    .unwrap();
    assert!((free.theta[3 * last + 1] - 0.4).abs() < 0.01);
}
