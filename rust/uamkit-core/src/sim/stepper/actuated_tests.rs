//! The stepper with a torque-actuated arm (SPEC §11): the scenario fields that build it,
//! the refusals, the held joint torques and the conservation laws through the one stepper.

use super::*;
use crate::plant::HeldLoads;
use crate::scenario::Scenario;
use crate::sim::Setup;

/// `hover` with a torque-actuated arm (thrust at O), with extra TOML lines for `[arm]`.
fn actuated(extra_arm: &str) -> Scenario {
    let text = format!(
        r#"
name = "t"
duration = 1.0
[plant]
thrust_line = "at-body-origin"
[arm]
actuation = "torque"
{extra_arm}
[arm.joints]
type = "fixed"
angles = [0.3, -0.4, 0.5]
[trajectory]
type = "hover"
position = [0.0, 0.0, 1.0]
"#
    );
    Scenario::from_toml(&text).unwrap()
}

fn stepper_of(sc: &Scenario) -> Stepper {
    let setup = Setup::new(sc).unwrap();
    Stepper::new(
        setup.plant,
        setup.initial,
        vec![],
        0.0,
        sc.duration,
        StateBounds::default(),
    )
    .unwrap()
}

#[test]
fn the_arm_fields_build_the_actuated_plant() {
    let sc = actuated(
        "link_inertias = [[1e-5, 1e-5, 2e-5], [1e-5, 2e-5, 2e-5], [0.0, 0.0, 0.0]]\n\
         [arm.drive]\ntorque_max = [1.0, 2.0, 3.0]\narmature = 0.01",
    );
    let st = stepper_of(&sc);
    assert!(st.actuated());
    assert_eq!(st.joint_count(), 3);
    let fb = st.plant().floating().unwrap();
    assert_eq!(fb.drive(1).torque_max, 2.0);
    assert_eq!(fb.drive(2).armature, 0.01);
    assert_eq!(fb.drive(0).viscous, crate::arm::DriveConfig::VISCOUS);
    // The joints start on their reference, at rest (a fixed reference).
    let fs = st.full_state().unwrap();
    assert_eq!(&fs.theta[..3], &[0.3, -0.4, 0.5]);
    assert_eq!(&fs.theta_dot[..3], &[0.0; 3]);
    // The prescribed default builds none of it.
    let hover = stepper_of(&Scenario::builtin("hover").unwrap());
    assert!(!hover.actuated() && hover.joint_count() == 0);
    assert!(hover.full_state().is_none());
}

#[test]
fn the_scenario_path_refuses_the_idealisations_with_their_fields() {
    let sc = actuated("");
    let through = sc.with_override("plant.thrust_line", "\"through-cog\"");
    let e = through.unwrap_err().to_string();
    assert!(
        e.contains("plant.thrust_line") && e.contains("arm.actuation = \"torque\""),
        "{e}"
    );
    let ideal = sc.with_override("plant.ideal_attitude", "true");
    let e = ideal.unwrap_err().to_string();
    assert!(e.contains("plant.ideal_attitude"), "{e}");
    let bad = sc.with_override("arm.drive.torque_max", "[1.0, 2.0]");
    let e = bad.unwrap_err().to_string();
    assert!(
        e.contains("arm.drive.torque_max") && e.contains("2 values"),
        "{e}"
    );
    let bad = sc.with_override(
        "arm.link_inertias",
        "[[1.0, 1.0, 3.0], [0, 0, 0], [0, 0, 0]]",
    );
    let e = bad.unwrap_err().to_string();
    assert!(e.contains("arm.link_inertias[0]"), "{e}");
    let bad = sc.with_override("arm.actuation", "\"servo\"");
    assert!(bad.unwrap_err().to_string().contains("arm.actuation"));
}

#[test]
fn the_joint_command_is_clamped_and_checked() {
    let mut st = stepper_of(&actuated("[arm.drive]\ntorque_max = [1.0, 2.0, 3.0]"));
    st.set_joint_command(&[5.0, -5.0, 0.5]).unwrap();
    assert_eq!(st.joint_command(), &[5.0, -5.0, 0.5]);
    assert_eq!(st.joint_torque(), &[1.0, -2.0, 0.5]);
    assert!(st.joint_saturated(0) && st.joint_saturated(1) && !st.joint_saturated(2));
    let e = st.set_joint_command(&[1.0]).unwrap_err().to_string();
    assert!(e.contains("tau_joint") && e.contains("3 torques"), "{e}");
    let e = st.set_joint_command(&[0.0, f64::NAN, 0.0]).unwrap_err();
    assert!(e.to_string().contains("tau_joint[1]"), "{e}");
    assert_eq!(
        st.joint_torque(),
        &[1.0, -2.0, 0.5],
        "unchanged by a refused command"
    );
    let mut hover = stepper_of(&Scenario::builtin("hover").unwrap());
    let e = hover.set_joint_command(&[0.0; 3]).unwrap_err().to_string();
    assert!(e.contains("arm.actuation"), "{e}");
}

/// A free-floating actuated UAM: no gravity, no friction, a 0.5 kg payload held.
fn free_floating() -> Stepper {
    let mut sc = actuated(
        "link_inertias = [[1e-4, 2e-4, 2e-4], [1e-4, 3e-4, 3e-4], [2e-4, 2e-4, 3e-4]]\n\
         [arm.drive]\nviscous = 0.0\ncoulomb = 0.0\narmature = 0.004",
    );
    sc.plant.gravity = 0.0;
    sc.payload.mass = 0.5;
    let mut st = stepper_of(&sc);
    let s = *st.full_state().unwrap();
    let moving = FloatingState {
        v: Vec3::new(0.3, -0.2, 0.1),
        omega: Vec3::new(0.4, -0.3, 0.8),
        theta_dot: [1.5, -2.0, 2.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..s
    };
    st.set_full_state(moving, 0.0).unwrap();
    st
}

/// Runs [`free_floating`] for 0.5 s in steps of `h` with `torques` held: the changes of the
/// linear momentum, of the angular momentum about the CoG (both relative) and of the
/// kinetic energy (relative), and the final state.
fn drift(torques: [f64; 3], h: f64) -> (f64, f64, f64, FloatingState) {
    let mut st = free_floating();
    st.set_joint_command(&torques).unwrap();
    let fb = st.plant().floating().unwrap().clone();
    let m0 = st.full_momentum(0.0).unwrap();
    let e0 = fb.kinetic_energy(st.full_state().unwrap(), true);
    let steps = (0.5 / h).round() as usize;
    for k in 0..steps {
        let (t0, t1) = (k as f64 * h, (k + 1) as f64 * h);
        st.step(t0, t1, &Input::default(), &mut HeldLoads::default())
            .unwrap();
    }
    let m1 = st.full_momentum(0.5).unwrap();
    let e1 = fb.kinetic_energy(st.full_state().unwrap(), true);
    let dp = (m1.linear - m0.linear).norm() / m0.linear.norm();
    // About the CoG (it moves with the constant linear momentum).
    let (l0, l1) = (m0.about(&m0.cog), m1.about(&m1.cog));
    let dl = (l1 - l0).norm() / l0.norm();
    (dp, dl, (e1 - e0) / e0, *st.full_state().unwrap())
}

#[test]
fn momentum_is_conserved_through_the_stepper_and_energy_without_joint_torques() {
    for torques in [[0.0, 0.0, 0.0], [0.3, -0.2, 0.15]] {
        let (dp, dl, de, s) = drift(torques, 1e-3);
        assert!(dp < 1e-8 && dl < 1e-8, "{torques:?}: {dp:e} {dl:e}");
        // The joints really moved (a stepper that froze them would conserve trivially).
        assert!((s.theta[0] - 0.3).abs() > 0.3, "{:?}", s.theta);
        if torques == [0.0; 3] {
            assert!(de.abs() < 1e-8, "{de:e}");
        } else {
            assert!(de.abs() > 1e-3, "the drives do work: {de:e}");
            // What drift there is, is RK4's: halving the step cuts it by ~2⁴.
            let (dp2, dl2, _, _) = drift(torques, 5e-4);
            assert!(
                dp2 < dp / 8.0 && dl2 < dl / 8.0,
                "{dp:e} -> {dp2:e}, {dl:e} -> {dl2:e}"
            );
        }
    }
}

#[test]
fn an_actuated_step_across_the_grasp_is_split_there() {
    let mut sc = actuated("");
    sc.payload.mass = 0.5;
    sc.payload.t_grasp = 0.0105;
    let make = || {
        let mut st = stepper_of(&sc);
        st.set_joint_command(&[0.1, 0.2, -0.1]).unwrap();
        st
    };
    let u = Input {
        thrust: 25.0,
        torque: Vec3::new(0.01, -0.02, 0.0),
    };
    let (one, two) = super::tests::stepped_whole_and_split(make, &u);
    assert_eq!(one.full_state(), two.full_state());
    assert_eq!(one.state(), &one.full_state().unwrap().base());
    // The 13-state methods of the plant refuse: the joints are the stepper's.
    let mut plant = one.plant().clone();
    let e = plant
        .step_to(0.0, 0.01, one.state(), &u, &mut HeldLoads::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("arm.actuation"), "{e}");
}

#[test]
fn the_full_derivative_and_mass_matrix_are_the_models() {
    let mut st = free_floating();
    st.set_joint_command(&[0.2, 0.0, -0.1]).unwrap();
    let u = Input {
        thrust: 3.0,
        torque: Vec3::new(0.0, 0.01, 0.0),
    };
    let d = st
        .full_derivative(0.0, &u, &mut HeldLoads::default())
        .unwrap();
    let fb = st.plant().floating().unwrap().clone();
    let fs = *st.full_state().unwrap();
    let fi = FloatingInput {
        thrust: 3.0,
        torque: u.torque,
        joint_torque: [0.2, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..FloatingInput::default()
    };
    let mut sys = FloatingSystem::default();
    assert_eq!(d, fb.derivative(&fs, &fi, true, &mut sys));
    assert_eq!(d[13], fs.theta_dot[0]);
    let m = st.mass_matrix(0.0).unwrap();
    assert_eq!(m, sys.mass_matrix());
    // Armature on the joints' diagonal: M_jj > the armature, symmetric.
    assert!(m[6][6] > 0.004 && m[6][7] == m[7][6]);
    // Accelerometer rows: Ẍ of the actuated plant.
    let a = st.acceleration(0.0, &u, &mut HeldLoads::default()).unwrap();
    assert_eq!(a, Vec3::new(d[3], d[4], d[5]));
}

#[test]
fn a_diverging_joint_is_reported_and_not_committed() {
    let mut st = stepper_of(&actuated("[arm.drive]\ntorque_max = inf\narmature = 1e-9"));
    st.set_joint_command(&[0.0, 0.0, 2.0]).unwrap();
    let before = *st.full_state().unwrap();
    let u = Input {
        thrust: 0.0,
        torque: Vec3::zeros(),
    };
    let mut err = None;
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        if let Err(e) = st.step(t, t + 1e-3, &u, &mut HeldLoads::default()) {
            err = Some(e);
            break;
        }
    }
    match err {
        Some(Error::Divergence { variable, .. }) => assert_eq!(variable, "theta_dot[2]"),
        other => panic!("expected a divergence, got {other:?}"),
    }
    assert_ne!(
        st.full_state().unwrap(),
        &before,
        "earlier good steps were committed"
    );
    assert!(st.full_state().unwrap().theta_dot[2].abs() <= 1e3);
}

#[test]
fn a_full_state_from_numbers_is_checked_and_round_trips() {
    let st = free_floating();
    let s = *st.full_state().unwrap();
    let y = s.to_vector();
    let back = FloatingState::from_slice(&y.as_slice()[..19], 3).unwrap();
    assert_eq!(back.theta, s.theta);
    assert_eq!(back.theta_dot, s.theta_dot);
    assert_eq!(back.v, s.v);
    let e = FloatingState::from_slice(&y.as_slice()[..13], 3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("13 entries") && e.contains("19 entries"), "{e}");
    let mut bad = y.as_slice()[..19].to_vec();
    bad[14] = f64::NAN;
    let e = FloatingState::from_slice(&bad, 3).unwrap_err().to_string();
    assert!(e.contains("state[14]"), "{e}");
    bad[14] = 0.0;
    bad[6..10].fill(0.0);
    let e = FloatingState::from_slice(&bad, 3).unwrap_err().to_string();
    assert!(e.contains("quaternion"), "{e}");
    // A state of another joint count is refused by the stepper.
    let mut st = free_floating();
    let two = FloatingState::new(&s.base(), &[0.1, 0.2], &[0.0, 0.0]).unwrap();
    let e = st.set_full_state(two, 0.0).unwrap_err().to_string();
    assert!(e.contains("19 entries"), "{e}");
}
