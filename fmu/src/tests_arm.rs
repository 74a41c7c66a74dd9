//! The torque-actuated arm (SPEC §11) through the C entry points: plant FMU + controller
//! FMU against the native closed loop of the actuated scenarios, bit for bit; the
//! parameters' refusals; the FMU state and Model Exchange of the `13 + 2n` state.

use std::ffi::{c_int, CString};

use uamkit_core::arm::JointTrajectoryConfig;
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::Reference;
use uamkit_core::sim::{simulate_opts, Log, Setup, SimOptions};

use crate::fmi3::*;
use crate::tests::{
    assert_refused_at_the_set, fmi3_capturing, logged, override_error, vr, Fmu2, ERROR,
    LOAD_INPUTS, LOG, OK, S1_DISTURBANCE, STATE,
};
use crate::vars::ModelKind;

/// The joint outputs of the plant.
const JOINTS: [&str; 6] = [
    "theta[1]",
    "theta[2]",
    "theta[3]",
    "theta_dot[1]",
    "theta_dot[2]",
    "theta_dot[3]",
];
const JOINTS_M: [&str; 6] = [
    "theta_m[1]",
    "theta_m[2]",
    "theta_m[3]",
    "theta_dot_m[1]",
    "theta_dot_m[2]",
    "theta_dot_m[3]",
];
const TAU_JOINT: [&str; 3] = ["tau_joint[1]", "tau_joint[2]", "tau_joint[3]"];

/// Named values of one type.
type Named<T> = Vec<(String, T)>;

/// The parameters both FMUs take for the arm of `sc` (real and integer ones).
fn arm_params(sc: &Scenario) -> (Named<f64>, Named<c_int>) {
    let mut reals = vec![];
    let mut ints = vec![("arm_actuation".to_string(), 2)];
    match &sc.arm.joints {
        JointTrajectoryConfig::Paper => ints.push(("joint_trajectory".into(), 1)),
        JointTrajectoryConfig::Fixed { angles } => {
            ints.push(("joint_trajectory".into(), 2));
            for (j, a) in angles.iter().enumerate() {
                reals.push((format!("joint_angle[{}]", j + 1), *a));
            }
        }
        JointTrajectoryConfig::Samples {
            t,
            angles,
            interpolation,
        } => {
            ints.push(("joint_trajectory".into(), 3));
            ints.push(("joint_sample_count".into(), t.len() as c_int));
            let quintic = *interpolation == uamkit_core::arm::Interpolation::Quintic;
            ints.push(("joint_interpolation".into(), if quintic { 2 } else { 1 }));
            for (i, ti) in t.iter().enumerate() {
                reals.push((format!("joint_sample_t[{}]", i + 1), *ti));
                for j in 0..3 {
                    reals.push((
                        format!("joint_sample_angle_{}[{}]", j + 1, i + 1),
                        angles[i][j],
                    ));
                }
            }
        }
    }
    reals.push(("payload_mass".into(), sc.payload.mass));
    reals.push(("t_grasp".into(), sc.payload.t_grasp));
    (reals, ints)
}

fn set_all(f: &Fmu2, reals: &[(String, f64)], ints: &[(String, c_int)]) {
    for (n, v) in reals {
        assert_eq!(f.set(&[n.as_str()], &[*v]), OK, "{n}");
    }
    for (n, v) in ints {
        assert_eq!(f.set_int(&[n.as_str()], &[*v]), OK, "{n}");
    }
}

/// The plant and controller FMUs of the actuated scenario `sc` (ideal actuators, the
/// disturbance as constant inputs `F_ext`, `tau_ext`, thrust at O), initialized at 0.
fn actuated_pair(sc: &Scenario) -> (Fmu2, Fmu2) {
    let (reals, ints) = arm_params(sc);
    let plant = Fmu2::new(ModelKind::Plant);
    set_all(&plant, &reals, &ints);
    assert_eq!(plant.set_int(&["thrust_line"], &[2]), OK);
    let p0 = sc.initial.position;
    assert_eq!(plant.set(&["X0[1]", "X0[2]", "X0[3]"], &p0), OK);
    plant.init(0.0);
    let ctrl = Fmu2::new(ModelKind::Controller);
    set_all(&ctrl, &reals, &ints);
    ctrl.init(0.0);
    (plant, ctrl)
}

/// The native run of `sc` over `duration` s.
fn native(mut sc: Scenario, duration: f64) -> Log {
    sc.duration = duration;
    simulate_opts(&sc, &SimOptions::default()).unwrap()
}

/// Plant FMU + controller FMU over the inner steps `0..steps` of 1 ms (Gauss–Seidel as
/// the native loop: plant outputs → controller → plant inputs, then both step), with
/// the constant loads `loads` (F_ext, tau_ext) and the reference of `sc`; per log row
/// (every 10 steps) the plant's state and joints and the controller's joint torques.
fn actuated_loop(sc: &Scenario, loads: [f64; 6], steps: usize) -> Vec<Vec<f64>> {
    let (plant, ctrl) = actuated_pair(sc);
    assert_eq!(plant.set(&LOAD_INPUTS, &loads), OK);
    let mut reference = Setup::new(sc).unwrap().trajectory;
    let mut rows = Vec::new();
    let mut plant_out: Vec<&str> = STATE.to_vec();
    plant_out.extend(JOINTS_M);
    let mut ctrl_in: Vec<&str> = STATE.to_vec();
    ctrl_in.extend(["theta[1]", "theta[2]", "theta[3]"]);
    ctrl_in.extend(["theta_dot[1]", "theta_dot[2]", "theta_dot[3]"]);
    ctrl_in.extend([
        "X_d[1]", "X_d[2]", "X_d[3]", "V_d[1]", "V_d[2]", "V_d[3]", "A_d[1]", "A_d[2]", "A_d[3]",
        "yaw_d",
    ]);
    let mut cmd_names = vec!["f", "tau[1]", "tau[2]", "tau[3]"];
    cmd_names.extend(TAU_JOINT);
    // The native inner grid: t_k + j h, anchored on the outer ticks t_k = k 0.01 s.
    let grid = |n: usize| (n / 10) as f64 * 0.01 + (n % 10) as f64 * 0.001;
    for n in 0..steps {
        let (t, t_b) = (grid(n), grid(n + 1));
        let y = plant.get(&plant_out);
        let r = reference.at(t);
        let mut inputs = y.clone();
        inputs.extend_from_slice(r.pos.as_slice());
        inputs.extend_from_slice(r.vel.as_slice());
        inputs.extend_from_slice(r.acc.as_slice());
        inputs.push(r.yaw);
        assert_eq!(ctrl.set(&ctrl_in, &inputs), OK);
        let u = ctrl.get(&cmd_names);
        if n % 10 == 0 {
            let mut row = plant.get(&STATE);
            row.extend(plant.get(&JOINTS));
            row.extend_from_slice(&u[4..7]);
            rows.push(row);
        }
        assert_eq!(plant.set(&cmd_names, &u), OK);
        assert_eq!(plant.step(t, t_b - t), OK, "plant at t = {t}");
        assert_eq!(ctrl.step(t, t_b - t), OK, "controller at t = {t}");
    }
    rows
}

/// The log row `k` in the layout of [`actuated_loop`]'s rows.
fn log_row(log: &Log, k: usize) -> Vec<f64> {
    let mut row = Vec::new();
    row.extend_from_slice(&log.x[3 * k..3 * k + 3]);
    row.extend_from_slice(&log.v[3 * k..3 * k + 3]);
    row.extend_from_slice(&log.q[4 * k..4 * k + 4]);
    row.extend_from_slice(&log.omega[3 * k..3 * k + 3]);
    row.extend_from_slice(&log.theta[3 * k..3 * k + 3]);
    row.extend_from_slice(&log.theta_dot[3 * k..3 * k + 3]);
    row.extend_from_slice(&log.tau_joint_cmd[3 * k..3 * k + 3]);
    row
}

/// Plant + controller FMUs equal the native run of `name` over `duration` s bit for bit
/// (every log row: X, V, q, Ω, θ, θ̇, τ_joint,cmd).
fn assert_bit_for_bit(name: &str, loads: [f64; 6], duration: f64) {
    let sc = Scenario::builtin(name).unwrap();
    let log = native(sc.clone(), duration);
    let steps = (duration * 1000.0).round() as usize;
    let rows = actuated_loop(&sc, loads, steps);
    assert_eq!(rows.len(), steps / 10);
    for (k, row) in rows.iter().enumerate() {
        let want = log_row(&log, k);
        let worst = row
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            row == &want,
            "{name}: row {k} (t = {} s) differs by {worst:e}:\n FMU    {row:?}\n native {want:?}",
            log.t[k]
        );
    }
}

#[test]
fn actuated_paper_s1_fmus_equal_the_native_run_bit_for_bit() {
    assert_bit_for_bit("paper-attitude-s1-actuated", S1_DISTURBANCE, 1.0);
}

#[test]
fn hover_reach_fmus_equal_the_native_run_bit_for_bit_through_the_saturation() {
    // The reach starts at 1 s and saturates the default servos.
    let duration = 1.3;
    assert_bit_for_bit("hover-reach", [0.0; 6], duration);
    let sc = Scenario::builtin("hover-reach").unwrap();
    let log = native(sc, duration);
    assert!(
        log.joint_saturated.iter().any(|s| *s != 0.0),
        "the run must cover the saturation"
    );
}

/// An FMI 3 instance of `kind` in Initialization Mode logging into [`LOG`], with the
/// integer (enumeration) parameters `ints` set.
///
/// # Safety
/// The caller frees the instance.
unsafe fn initializing(kind: ModelKind, ints: &[(&str, i64)]) -> *mut std::ffi::c_void {
    let token = CString::new(kind.table().token.clone()).unwrap();
    let name = CString::new("arm").unwrap();
    // SAFETY: valid arguments (the caller frees the instance).
    unsafe {
        let c = fmi3_capturing(&name, &token);
        assert!(!c.is_null());
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0), OK);
        for (n, v) in ints {
            let r = vr(kind, n);
            assert_eq!(fmi3SetInt64(c, &r, 1, v, 1), OK, "{n}");
        }
        c
    }
}

#[test]
fn arm_gains_are_refused_at_the_set_with_the_scenario_message() {
    // The scenario path's messages, under `arm.controller`.
    let sc = Scenario::builtin("hover-reach").unwrap();
    let cases = [
        (
            "arm_k_p",
            0.0,
            override_error(&sc, "arm.controller.k_p", "0.0"),
        ),
        (
            "arm_k_d",
            -1.0,
            override_error(&sc, "arm.controller.k_d", "-1.0"),
        ),
        (
            "arm_k_p",
            2e6,
            override_error(&sc, "arm.controller.k_p", "2e6"),
        ),
    ];
    assert_eq!(
        cases[0].2,
        "invalid value for `arm.controller.k_p`: 0 (expected a finite number > 0)"
    );
    // SAFETY: a live instance, one value per call; freed at the end.
    unsafe {
        let c = initializing(ModelKind::Controller, &[]);
        assert_refused_at_the_set(c, &cases);
        // A valid gain is taken.
        let r = vr(ModelKind::Controller, "arm_k_p");
        assert_eq!(fmi3SetFloat64(c, &r, 1, &20.0, 1), OK);
        fmi3FreeInstance(c);
    }
}

#[test]
fn arm_gain_variables_are_the_arm_catalogue() {
    let t = ModelKind::Controller.table();
    for k in uamkit_core::control::arm::KINDS {
        for spec in k.gains {
            let g = t.vars[t.vr(&format!("arm_{}", spec.name))].group;
            assert!(g.arm_gain, "{}", spec.name);
            assert_eq!(g.gain.map(|s| s.name), Some(spec.name));
            assert_eq!(g.unit, crate::vars::fmi_unit(spec.unit), "{}", spec.name);
            assert!(
                g.description
                    .contains(&format!("arm.controller.{}", spec.name)),
                "{}",
                g.description
            );
        }
    }
    // The arm controller choice: the arm registry's codes and names.
    let g = t.vars[t.vr("arm_controller")].group;
    assert_eq!(g.items, ["joint_pd", "computed_torque"]);
    assert!(g.description.contains("1 = joint-pd, 2 = computed-torque"));
}

#[test]
fn actuated_plant_parameters_are_checked_with_fmu_names() {
    /// The model, the choices set, a real value set, what the message at exit contains.
    type Case = (
        ModelKind,
        &'static [(&'static str, i64)],
        Option<(&'static str, f64)>,
        &'static str,
    );
    let cases: [Case; 4] = [
        // Torque actuation needs thrust at O.
        (
            ModelKind::Plant,
            &[("arm_actuation", 2)],
            None,
            "invalid value for `thrust_line`: 1 = through_cog (expected 2",
        ),
        // A drive value the core refuses, named as the FMU's variable.
        (
            ModelKind::Plant,
            &[("arm_actuation", 2), ("thrust_line", 2)],
            Some(("torque_max[2]", 0.0)),
            "invalid value for `torque_max[2]`: 0 (expected a torque > 0",
        ),
        // Joint samples that are not increasing.
        (
            ModelKind::Plant,
            &[("joint_trajectory", 3), ("joint_sample_count", 3)],
            Some(("joint_sample_t[3]", 0.5)),
            "`joint_sample_t",
        ),
        // The controller's nominal arm is checked too (link inertias).
        (
            ModelKind::Controller,
            &[("arm_actuation", 2)],
            Some(("link_inertia_zz[1]", 1.0)),
            "`link_inertia_xx[1]`",
        ),
    ];
    for (kind, ints, real, message) in cases {
        // SAFETY: a live instance, one value per call; freed at the end.
        unsafe {
            let c = initializing(kind, ints);
            if let Some((name, value)) = real {
                let r = vr(kind, name);
                assert_eq!(fmi3SetFloat64(c, &r, 1, &value, 1), OK, "{name}");
            }
            assert_eq!(fmi3ExitInitializationMode(c), ERROR, "{message}");
            assert!(
                logged(message),
                "{message}: {:?}",
                LOG.lock().unwrap().last()
            );
            fmi3FreeInstance(c);
        }
    }
}

#[test]
fn actuated_state_save_restore_repeats_the_run_exactly() {
    // The 13 + 2n state and the held joint command survive an FMU state round trip.
    let sc = Scenario::builtin("hover-reach").unwrap();
    let (plant, _) = actuated_pair(&sc);
    let tau = [0.3, -4.5, 2.0];
    assert_eq!(plant.set(&TAU_JOINT, &tau), OK);
    let step = |from: usize, to: usize| {
        for n in from..to {
            assert_eq!(plant.step(n as f64 * 0.001, 0.001), OK);
        }
        let mut y = plant.get(&STATE);
        y.extend(plant.get(&JOINTS));
        y
    };
    let initial = step(0, 0);
    step(0, 100);
    let saved = plant.save();
    let first = step(100, 300);
    plant.restore(saved);
    assert_eq!(plant.get(&JOINTS)[..3], step(100, 100)[13..16]);
    assert_eq!(step(100, 300), first);
    // The joints moved under the torques (saturated at 4.1 N·m on joint 2).
    assert!(first[13..19]
        .iter()
        .zip(&initial[13..19])
        .all(|(a, b)| a != b));
}

#[test]
fn prescribed_joint_outputs_are_the_trajectory() {
    // With the default prescribed arm theta, theta_dot (and the encoders) follow the
    // paper's Eq. 48, and tau_joint is ignored.
    let plant = Fmu2::new(ModelKind::Plant);
    plant.init(0.0);
    assert_eq!(plant.set(&TAU_JOINT, &[5.0, 5.0, 5.0]), OK);
    for n in 0..20 {
        assert_eq!(plant.step(n as f64 * 0.05, 0.05), OK);
    }
    let js = uamkit_core::arm::JointTrajectoryConfig::Paper
        .build()
        .unwrap()
        .eval(1.0);
    let got = plant.get(&JOINTS);
    assert_eq!(got[..3], js.q[..3]);
    assert_eq!(got[3..], js.qd[..3]);
    assert_eq!(plant.get(&JOINTS_M), got);
}

#[test]
fn with_sensing_the_encoders_quantise_and_delay_the_joints() {
    // sensor_profile = mocap_lab: the core's servo encoders (2π/4096 rad, one inner step
    // of latency, a 100 Hz dirty derivative) read after every sub-step.
    let sc = Scenario::builtin("hover-reach").unwrap();
    let (reals, mut ints) = arm_params(&sc);
    ints.push(("thrust_line".into(), 2));
    ints.push(("sensor_profile".into(), 3));
    let plant = Fmu2::new(ModelKind::Plant);
    set_all(&plant, &reals, &ints);
    plant.init(0.0);
    assert_eq!(plant.set(&TAU_JOINT, &[0.2, -3.0, 1.0]), OK);
    let q = std::f64::consts::TAU / 4096.0;
    let mut previous = plant.get(&JOINTS);
    for n in 0..200 {
        assert_eq!(plant.step(n as f64 * 0.001, 0.001), OK);
        let truth = plant.get(&JOINTS);
        let measured = plant.get(&JOINTS_M);
        for j in 0..3 {
            // The angle of one inner step ago, on the encoder's grid.
            assert_eq!(
                measured[j],
                q * (previous[j] / q).round(),
                "step {n}, joint {j}"
            );
        }
        // The rate is the servo's estimate, not the truth.
        if n > 10 {
            assert_ne!(measured[3..], truth[3..]);
        }
        previous = truth;
    }
}
