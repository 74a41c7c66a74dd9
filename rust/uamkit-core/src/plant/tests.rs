//! SPEC §3c checks: hover equilibrium, momentum conservation, model agreement.

use super::*;
use crate::arm::JointTrajectoryConfig;
use crate::math::quat_from_euler;

fn plant(line: ThrustLine, gravity: f64, joints: JointTrajectoryConfig, payload: f64) -> Plant {
    let cfg = PlantConfig {
        thrust_line: line,
        gravity,
        ..Default::default()
    };
    let arm = ArmConfig {
        joints,
        ..Default::default()
    };
    Plant::new(
        &cfg,
        &arm,
        &Payload {
            mass: payload,
            t_grasp: 0.0,
        },
    )
    .unwrap()
}

/// The default plant and arm with a payload of `mass` kg grasped at t = 2 s.
fn grasping_at_2s(mass: f64) -> Plant {
    let payload = Payload { mass, t_grasp: 2.0 };
    Plant::new(&PlantConfig::default(), &ArmConfig::default(), &payload).unwrap()
}

fn fixed() -> JointTrajectoryConfig {
    JointTrajectoryConfig::Fixed {
        angles: vec![0.3, -0.5, 0.8],
    }
}

#[test]
fn hover_equilibrium_with_fixed_arm() {
    // ThroughCog: thrust M g holds any fixed arm at rest (the thrust line passes the CoG).
    let mut p = plant(ThrustLine::ThroughCog, 9.81, fixed(), 1.0);
    let m = p.total_mass();
    let mut s = State::default();
    let u = Input {
        thrust: m * 9.81,
        torque: Vec3::zeros(),
    };
    for k in 0..2000 {
        s = p
            .step(k as f64 * 1e-3, &s, &u, &mut HeldLoads::default(), 1e-3)
            .unwrap();
    }
    assert!(
        s.x.norm() < 1e-10 && s.v.norm() < 1e-10 && s.omega.norm() < 1e-10,
        "{s:?}"
    );
    // AtBodyOrigin: hover also needs the torque that balances the arm's gravity moment
    // M g (r × (-e3))... i.e. τ = M r × (g e3) at level attitude.
    let mut p = plant(ThrustLine::AtBodyOrigin, 9.81, fixed(), 1.0);
    let r = p.mass_properties(0.0, true).cog;
    let u = Input {
        thrust: m * 9.81,
        torque: m * r.cross(&(9.81 * Vec3::z())),
    };
    let mut s = State::default();
    for k in 0..2000 {
        s = p
            .step(k as f64 * 1e-3, &s, &u, &mut HeldLoads::default(), 1e-3)
            .unwrap();
    }
    assert!(s.x.norm() < 1e-10 && s.omega.norm() < 1e-10, "{s:?}");
    // ... and without it the body tips: the arm's static moment is real in that model.
    let u = Input {
        thrust: m * 9.81,
        torque: Vec3::zeros(),
    };
    let s = p
        .step(0.0, &State::default(), &u, &mut HeldLoads::default(), 0.1)
        .unwrap();
    assert!(s.omega.norm() > 1e-3);
}

#[test]
fn momentum_is_conserved_while_the_arm_moves() {
    for line in [ThrustLine::ThroughCog, ThrustLine::AtBodyOrigin] {
        let mut p = plant(line, 0.0, JointTrajectoryConfig::Paper, 1.0);
        let mut s = State {
            x: Vec3::new(0.1, -0.2, 0.3),
            v: Vec3::new(0.2, 0.1, -0.1),
            q: quat_from_euler(&Vec3::new(0.1, -0.2, 0.3)),
            omega: Vec3::new(0.3, -0.2, 0.5),
        };
        let (p0, l0) = p.momentum(0.0, &s);
        let h = 1e-3;
        for k in 0..5000 {
            s = p
                .step(
                    k as f64 * h,
                    &s,
                    &Input::default(),
                    &mut HeldLoads::default(),
                    h,
                )
                .unwrap();
        }
        let (p1, l1) = p.momentum(5.0, &s);
        assert!(
            (p1 - p0).norm() < 1e-9 * p0.norm().max(1.0),
            "{line:?} linear {p0:?} -> {p1:?}"
        );
        assert!(
            (l1 - l0).norm() < 1e-8 * l0.norm().max(1.0),
            "{line:?} angular {l0:?} -> {l1:?}"
        );
        // The arm really moved the attitude (the test is not vacuous).
        assert!(s.omega.norm() > 0.0);
    }
}

#[test]
fn thrust_lines_agree_without_arm_masses() {
    let cfg = |line| PlantConfig {
        thrust_line: line,
        ..Default::default()
    };
    let arm = ArmConfig {
        link_masses: vec![0.0; 3],
        ..Default::default()
    };
    let none = Payload {
        mass: 0.0,
        t_grasp: 0.0,
    };
    let mut a = Plant::new(&cfg(ThrustLine::ThroughCog), &arm, &none).unwrap();
    let mut b = Plant::new(&cfg(ThrustLine::AtBodyOrigin), &arm, &none).unwrap();
    let s = State {
        x: Vec3::new(1.0, 2.0, 3.0),
        v: Vec3::new(0.5, -0.5, 0.2),
        q: quat_from_euler(&Vec3::new(0.2, 0.1, -0.4)),
        omega: Vec3::new(1.0, -0.5, 0.3),
    };
    let u = Input {
        thrust: 18.0,
        torque: Vec3::new(0.1, -0.05, 0.02),
    };
    let (f, t) = (Vec3::new(0.5, 0.3, -0.2), Vec3::new(0.25, 0.25, 0.1));
    for time in [0.0, 12.5, 33.0] {
        let da = a.derivative(time, &s, &u, &f, &t).unwrap();
        let db = b.derivative(time, &s, &u, &f, &t).unwrap();
        assert!((da - db).norm() < 1e-12, "{da:?} vs {db:?}");
    }
    // With masses they differ (the comparison is not vacuous).
    let mut c = plant(
        ThrustLine::ThroughCog,
        9.81,
        JointTrajectoryConfig::Paper,
        1.0,
    );
    let mut d = plant(
        ThrustLine::AtBodyOrigin,
        9.81,
        JointTrajectoryConfig::Paper,
        1.0,
    );
    assert!(
        (c.derivative(1.0, &s, &u, &f, &t).unwrap() - d.derivative(1.0, &s, &u, &f, &t).unwrap())
            .norm()
            > 1e-3
    );
}

#[test]
fn rigid_body_without_arm_is_euler_and_newton() {
    // A bare body: Ẍ = f/M R e3 - g e3 + F/M, J Ω̇ = τ - Ω × JΩ.
    let arm = ArmConfig {
        link_masses: vec![0.0; 3],
        ..Default::default()
    };
    let mut p = Plant::new(&PlantConfig::default(), &arm, &Payload::default()).unwrap();
    let s = State {
        omega: Vec3::new(0.4, -0.3, 0.2),
        q: quat_from_euler(&Vec3::new(0.1, 0.2, 0.3)),
        ..Default::default()
    };
    let u = Input {
        thrust: 10.0,
        torque: Vec3::new(0.01, 0.02, -0.03),
    };
    let d = p
        .derivative(0.0, &s, &u, &Vec3::zeros(), &Vec3::zeros())
        .unwrap();
    let j = Vec3::new(0.0211, 0.0219, 0.0366);
    let jw = j.component_mul(&s.omega);
    let wd = (u.torque - s.omega.cross(&jw)).component_div(&j);
    let xdd = 10.0 / 1.68 * (s.q * Vec3::z()) - 9.81 * Vec3::z();
    assert!((d.fixed_rows::<3>(10) - wd).norm() < 1e-12);
    assert!((d.fixed_rows::<3>(3) - xdd).norm() < 1e-12);
}

#[test]
fn grasp_steps_the_mass_and_keeps_o_continuous() {
    let mut p = grasping_at_2s(1.0);
    assert!(!p.payload_held(1.999) && p.payload_held(2.0));
    let before = p.mass_properties(2.0, false).mass;
    let after = p.mass_properties(2.0, true).mass;
    assert!((after - before - 1.0).abs() < 1e-15 && (before - 1.9).abs() < 1e-12);
}

#[test]
fn invalid_parameters_name_their_field() {
    let bad = PlantConfig {
        body_mass: -1.0,
        ..Default::default()
    };
    let e = Plant::new(&bad, &ArmConfig::default(), &Payload::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("plant.body_mass") && e.contains("-1"), "{e}");
    let bad = PlantConfig {
        body_inertia: [0.01, 0.01, 0.5],
        ..Default::default()
    };
    let e = Plant::new(&bad, &ArmConfig::default(), &Payload::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("triangle"), "{e}");
}

/// Largest deviation of the linear and angular momentum from their initial values over a
/// run with gravity 0 and no inputs (1 ms RK4 steps from `t0` for `steps` steps).
fn momentum_drift(p: &mut Plant, t0: f64, steps: usize) -> (f64, f64, Vec3, Vec3) {
    let mut s = State {
        x: Vec3::new(0.1, -0.2, 0.3),
        v: Vec3::new(0.2, 0.1, -0.1),
        q: quat_from_euler(&Vec3::new(0.1, -0.2, 0.3)),
        omega: Vec3::new(0.3, -0.2, 0.5),
    };
    let h = 1e-3;
    let (p0, l0) = p.momentum(t0, &s);
    let (mut dp, mut dl) = (0.0f64, 0.0f64);
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        s = p
            .step(t, &s, &Input::default(), &mut HeldLoads::default(), h)
            .unwrap();
        let (p1, l1) = p.momentum(t0 + (k + 1) as f64 * h, &s);
        dp = dp.max((p1 - p0).norm());
        dl = dl.max((l1 - l0).norm());
    }
    (dp, dl, p0, l0)
}

#[test]
fn momentum_is_conserved_across_the_ends_of_a_sampled_joint_trajectory() {
    use crate::arm::Interpolation;
    // Samples from 0.1 s to 0.7 s; the run (0 to 1 s) crosses the start (the arm leaves
    // its held first angles) and the end (it comes to rest at the last ones).
    for interpolation in [Interpolation::Cubic, Interpolation::Quintic] {
        for line in [ThrustLine::ThroughCog, ThrustLine::AtBodyOrigin] {
            let joints = JointTrajectoryConfig::Samples {
                t: vec![0.1, 0.3, 0.45, 0.7],
                angles: vec![
                    vec![0.0, 0.2, -0.3],
                    vec![0.6, -0.4, 0.5],
                    vec![0.9, 0.3, 0.1],
                    vec![0.4, 0.8, -0.6],
                ],
                interpolation,
            };
            let mut p = plant(line, 0.0, joints, 1.0);
            // The arm really moves fast near the end (rates of order 1 rad/s).
            let js = p.arm().joint_trajectory().eval(0.6);
            assert!(js.qd[..3].iter().any(|r| r.abs() > 0.5), "{js:?}");
            let (dp, dl, p0, l0) = momentum_drift(&mut p, 0.0, 1000);
            eprintln!(
                "{interpolation:?} {line:?}: max |Δp| = {dp:.3e} N·s, max |ΔL| = {dl:.3e} N·m·s"
            );
            assert!(
                dp < 1e-9 * p0.norm().max(1.0),
                "{interpolation:?} {line:?}: linear momentum drifts {dp:e}"
            );
            assert!(
                dl < 1e-9 * l0.norm().max(1.0),
                "{interpolation:?} {line:?}: angular momentum drifts {dl:e}"
            );
        }
    }
}

/// `(field, value)` of an `Error::Invalid`.
fn invalid(r: Result<()>) -> (String, String) {
    match r {
        Err(Error::Invalid { field, value, .. }) => (field, value),
        other => panic!("expected an invalid field, got {other:?}"),
    }
}

#[test]
fn plant_validation_at_and_beyond_every_limit() {
    let with = |f: &dyn Fn(&mut PlantConfig)| {
        let mut c = PlantConfig::default();
        f(&mut c);
        c.validate("plant")
    };
    assert!(with(&|_| {}).is_ok());
    for m in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let (field, _) = invalid(with(&|c| c.body_mass = m));
        assert_eq!(field, "plant.body_mass");
    }
    for i in 0..3 {
        for v in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            let (field, _) = invalid(with(&|c| c.body_inertia[i] = v));
            assert_eq!(field, format!("plant.body_inertia[{i}]"));
        }
    }
    // The triangle inequality holds with equality (a flat body: each moment the sum of
    // the other two), and fails just beyond it, for each of the three moments.
    for k in 0..3 {
        let mut j = [0.01, 0.01, 0.01];
        j[k] = 0.02;
        assert!(with(&|c| c.body_inertia = j).is_ok(), "{j:?}");
        j[k] = 0.020001;
        let (field, value) = invalid(with(&|c| c.body_inertia = j));
        assert_eq!(
            (field.as_str(), value),
            ("plant.body_inertia", format!("{j:?}"))
        );
    }
    assert!(with(&|c| c.gravity = 0.0).is_ok());
    for g in [-1e-9, f64::NAN, f64::INFINITY] {
        assert_eq!(invalid(with(&|c| c.gravity = g)).0, "plant.gravity");
    }
    // The actuators are checked under the plant's prefix.
    let (field, value) = invalid(with(&|c| {
        c.actuators = ActuatorConfig::Rotors(RotorConfig {
            arm_length: -0.5,
            ..Default::default()
        })
    }));
    assert_eq!(
        (field.as_str(), value.as_str()),
        ("plant.actuators.arm_length", "-0.5")
    );
}

#[test]
fn rotor_validation_at_and_beyond_every_limit() {
    let with = |f: &dyn Fn(&mut RotorConfig)| {
        let mut r = RotorConfig::default();
        f(&mut r);
        ActuatorConfig::Rotors(r).validate("act")
    };
    assert!(with(&|_| {}).is_ok());
    assert!(ActuatorConfig::Ideal.validate("act").is_ok());
    let bad = |f: &dyn Fn(&mut RotorConfig)| invalid(with(f)).0;
    for v in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(bad(&|r| r.arm_length = v), "act.arm_length");
        assert_eq!(bad(&|r| r.yaw_coefficient = v), "act.yaw_coefficient");
    }
    assert!(with(&|r| r.thrust_min = 0.0).is_ok());
    for v in [-0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(bad(&|r| r.thrust_min = v), "act.thrust_min");
        assert_eq!(bad(&|r| r.time_constant = v), "act.time_constant");
    }
    assert!(with(&|r| r.time_constant = 0.0).is_ok());
    // thrust_max must exceed thrust_min: equal fails, just above passes.
    assert!(with(&|r| (r.thrust_min, r.thrust_max) = (2.0, 2.0 + 1e-12)).is_ok());
    for v in [2.0, 1.0, f64::NAN, f64::INFINITY] {
        let e = with(&|r| (r.thrust_min, r.thrust_max) = (2.0, v));
        assert_eq!(invalid(e).0, "act.thrust_max", "{v}");
    }
    // A zero yaw coefficient is rejected by the check, not by a singular mixer later.
    let e = Actuators::new(&ActuatorConfig::Rotors(RotorConfig {
        yaw_coefficient: 0.0,
        ..Default::default()
    }))
    .unwrap_err();
    assert!(
        e.to_string().contains("plant.actuators.yaw_coefficient"),
        "{e}"
    );
}

#[test]
fn state_check_names_the_first_component_out_of_bounds() {
    let b = StateBounds::default();
    let ok = State {
        x: Vec3::new(1e4, -1e4, 0.0),
        v: Vec3::new(-1e3, 0.0, 1e3),
        q: quat_from_euler(&Vec3::new(0.3, -0.2, 1.0)),
        omega: Vec3::new(1e3, -1e3, 0.0),
    };
    // Every bound is inclusive.
    assert_eq!(ok.check(&b), None);
    let case = |f: &dyn Fn(&mut State)| {
        let mut s = ok;
        f(&mut s);
        s.check(&b)
    };
    assert_eq!(
        case(&|s| s.x.y = -1.5e4),
        Some(("X[1]".to_string(), -1.5e4, 1e4))
    );
    assert_eq!(
        case(&|s| s.v.z = 1000.5),
        Some(("V[2]".to_string(), 1000.5, 1e3))
    );
    assert_eq!(
        case(&|s| s.omega.x = -1e3 - 1e-9),
        Some(("omega[0]".to_string(), -1e3 - 1e-9, 1e3))
    );
    // The first one in the order X, V, q, Ω is named.
    assert_eq!(
        case(&|s| {
            s.omega.z = 2e3;
            s.v.x = 3e3;
        }),
        Some(("V[0]".to_string(), 3e3, 1e3))
    );
    // Non-finite values fail whatever the bound.
    let (name, value, bound) = case(&|s| s.v.y = f64::NAN).unwrap();
    assert_eq!((name.as_str(), bound), ("V[1]", 1e3));
    assert!(value.is_nan());
    assert_eq!(
        case(&|s| s.x.z = f64::NEG_INFINITY),
        Some(("X[2]".to_string(), f64::NEG_INFINITY, 1e4))
    );
    // The quaternion's components are named x, y, z, w (bound 1 + 1e-6).
    let q = |w, i, j, k| UnitQuaternion::new_unchecked(Quaternion::new(w, i, j, k));
    assert_eq!(
        case(&|s| s.q = q(1.1, 0.0, 0.0, 0.0)),
        Some(("q[w]".to_string(), 1.1, 1.0 + 1e-6))
    );
    assert_eq!(
        case(&|s| s.q = q(0.0, 0.0, -1.0 - 2e-6, 0.0)),
        Some(("q[y]".to_string(), -1.0 - 2e-6, 1.0 + 1e-6))
    );
    assert_eq!(case(&|s| s.q = q(0.0, 0.0, 0.0, 1.0 + 1e-7)), None);
}

#[test]
fn step_to_rejects_an_empty_reversed_or_infinite_interval() {
    let mut p = plant(ThrustLine::ThroughCog, 9.81, fixed(), 0.0);
    let s = State::default();
    for (t0, t1) in [
        (1.0, 0.5),
        (1.0, 1.0),
        (0.0, f64::NAN),
        (0.0, f64::INFINITY),
    ] {
        let e = p
            .step_to(t0, t1, &s, &Input::default(), &mut HeldLoads::default())
            .unwrap_err();
        match e {
            Error::Invalid { field, value, .. } => {
                assert_eq!((field.as_str(), value), ("step", format!("[{t0}, {t1}]")));
            }
            other => panic!("{other:?}"),
        }
    }
    // step(t, h) is step_to(t, t + h).
    let u = Input {
        thrust: 30.0,
        torque: Vec3::new(0.01, 0.0, -0.02),
    };
    let a = p
        .step(2.0, &s, &u, &mut HeldLoads::default(), 0.01)
        .unwrap();
    let b = p
        .step_to(2.0, 2.01, &s, &u, &mut HeldLoads::default())
        .unwrap();
    assert_eq!(a, b);
    assert!(a.v.z > 0.0);
}

#[test]
fn momentum_equals_the_mass_terms_cog_velocity_and_angular_momentum() {
    // p = M (V + R (Ω×r + ṙ)) and L = R (J_c Ω + h) about the CoG: the mass terms (sums
    // about O) against the point-by-point momentum, before and after the grasp.
    let mut p = grasping_at_2s(0.4);
    let s = State {
        x: Vec3::new(0.5, -1.0, 2.0),
        v: Vec3::new(0.3, 0.2, -0.4),
        q: quat_from_euler(&Vec3::new(0.2, -0.3, 0.7)),
        omega: Vec3::new(0.4, -0.6, 0.9),
    };
    for t in [1.0, 3.5, 30.0] {
        let held = p.payload_held(t);
        let mt = p.mass_terms(t, held);
        let rot = s.q.to_rotation_matrix().into_inner();
        let want_p = mt.mass * (s.v + rot * (s.omega.cross(&mt.cog) + mt.cog_dot));
        let want_l = rot * (mt.jc * s.omega + mt.h);
        let (lin, ang) = p.momentum(t, &s);
        assert!(
            (lin - want_p).norm() < 1e-13 * want_p.norm(),
            "t {t}: {lin:?} vs {want_p:?}"
        );
        assert!(
            (ang - want_l).norm() < 1e-13 * want_l.norm(),
            "t {t}: {ang:?} vs {want_l:?}"
        );
        // The mass is the plant's total (with the payload only once held).
        let m = if held {
            p.total_mass()
        } else {
            p.total_mass() - 0.4
        };
        assert!((mt.mass - m).abs() < 1e-14);
    }
    assert_eq!(
        *p.payload(),
        Payload {
            mass: 0.4,
            t_grasp: 2.0
        }
    );
}

#[test]
fn ideal_attitude_moves_the_cog_as_a_point_mass_and_freezes_the_rotation() {
    // With the rotation frozen the CoG X + R r obeys M Ẍ_c = f R e3 - M g e3 + F: a
    // parabola, while the arm moves r inside the vehicle.
    let cfg = PlantConfig {
        ideal_attitude: true,
        ..Default::default()
    };
    let payload = Payload {
        mass: 0.3,
        t_grasp: 0.0,
    };
    let mut p = Plant::new(&cfg, &ArmConfig::default(), &payload).unwrap();
    let s0 = State {
        x: Vec3::new(1.0, 2.0, -0.5),
        v: Vec3::new(0.1, -0.2, 0.3),
        q: quat_from_euler(&Vec3::new(0.15, -0.1, 0.6)),
        omega: Vec3::new(0.2, 0.1, -0.3),
    };
    let u = Input {
        thrust: 25.0,
        torque: Vec3::new(0.3, -0.2, 0.1),
    };
    let mut loads = HeldLoads {
        force: Vec3::new(0.4, -0.3, 0.2),
        torque: Vec3::new(0.5, 0.5, -0.5),
    };
    let rot = s0.q.to_rotation_matrix().into_inner();
    let t0 = 10.0;
    let mp0 = p.mass_properties(t0, true);
    let m = mp0.mass;
    let xc0 = s0.x + rot * mp0.cog;
    let vc0 = s0.v + rot * mp0.cog_dot;
    let acc = u.thrust / m * (rot * Vec3::z()) - 9.81 * Vec3::z() + loads.force / m;
    let d = p
        .derivative(t0, &s0, &u, &loads.force, &loads.torque)
        .unwrap();
    assert_eq!(
        d.fixed_rows::<7>(6).into_owned(),
        SVector::<f64, 7>::zeros()
    );
    let mut s = s0;
    let h = 0.01;
    for k in 0..100 {
        let t = t0 + k as f64 * h;
        s = p.step_to(t, t + h, &s, &u, &mut loads).unwrap();
        let tk = t + h;
        let mp = p.mass_properties(tk, true);
        let xc = s.x + rot * mp.cog;
        let el = tk - t0;
        let want = xc0 + vc0 * el + 0.5 * acc * el * el;
        assert!((xc - want).norm() < 1e-11, "t {tk}: {xc:?} vs {want:?}");
    }
    // The arm moved (r changed) and the attitude and rates did not.
    assert!((p.mass_properties(t0 + 1.0, true).cog - mp0.cog).norm() > 1e-4);
    assert!(s.q.angle_to(&s0.q) < 1e-15);
    assert_eq!(s.omega, s0.omega);
}

#[test]
fn the_mass_terms_of_the_last_two_time_points_are_cached() {
    let mut p = plant(
        ThrustLine::ThroughCog,
        9.81,
        JointTrajectoryConfig::Paper,
        1.0,
    );
    let (a, b, c) = (0.5, 0.75, 1.0);
    let ma = p.mass_terms(a, true);
    p.mass_terms(b, true);
    assert_eq!(p.arm_evaluations(), 2);
    // a and b are both held: no new kinematics, the same terms.
    assert_eq!(p.mass_terms(a, true), ma);
    p.mass_terms(b, true);
    assert_eq!(p.arm_evaluations(), 2);
    // c replaces the older of the two (a); b stays.
    p.mass_terms(c, true);
    p.mass_terms(b, true);
    assert_eq!(p.arm_evaluations(), 3);
    assert_eq!(p.mass_terms(a, true), ma);
    assert_eq!(p.arm_evaluations(), 4);
    // The payload phase is part of the key.
    let without = p.mass_terms(a, false);
    assert!((ma.mass - without.mass - 1.0).abs() < 1e-15);
}

#[test]
fn a_recorded_arm_table_gives_the_same_numbers_without_the_kinematics() {
    let arm = ArmConfig {
        link_masses: vec![0.05, 0.07, 0.11],
        ..Default::default()
    };
    let cfg = PlantConfig::default();
    let payload = Payload {
        mass: 0.5,
        t_grasp: 0.0,
    };
    let mut rec = Plant::new(&cfg, &arm, &payload).unwrap();
    let recorder = rec.record_arm_sums();
    // Three distinct time points, 0.3 twice (recomputed after it left the cache).
    let times = [0.3, 0.1, 0.2, 0.1, 0.3];
    for t in times {
        rec.mass_terms(t, true);
    }
    assert_eq!(rec.arm_evaluations(), 4);
    let table = recorder.table();
    assert_eq!(table.len(), 3);
    assert!(!table.is_empty());
    // The entries' memory: at least the 3 entries, at most twice that (spare capacity).
    let entry = std::mem::size_of::<f64>() + std::mem::size_of::<ArmSums>();
    assert!(
        (3 * entry..=6 * entry).contains(&table.bytes()),
        "{}",
        table.bytes()
    );
    assert_eq!(table.arm(), &arm);
    // The recorder starts empty again.
    let empty = recorder.table();
    assert_eq!((empty.len(), empty.is_empty()), (0, true));
    // Lookups by exact time, in any order and with any hint, give the sums at that time.
    let model = ArmModel::new(&arm).unwrap();
    let sums = |t: f64| ArmSums::new(&model.kinematics(t), model.link_masses());
    for order in [[0.1, 0.2, 0.3], [0.3, 0.2, 0.1], [0.2, 0.3, 0.1]] {
        for start in [0, 1, 2, 3, 7, usize::MAX] {
            let mut hint = start;
            for t in order {
                assert_eq!(table.get(t, &mut hint), Some(&sums(t)), "{order:?} {start}");
            }
        }
    }
    let mut hint = 0;
    for t in [0.0, 0.15, 0.35, 0.1 + 1e-17 + 1e-16] {
        assert_eq!(table.get(t, &mut hint), None, "{t}");
    }
    // Another plant (other body, payload) with the table: the same terms, bit for bit,
    // and kinematics only at a time the table does not hold.
    let other_cfg = PlantConfig {
        body_mass: 2.5,
        ..Default::default()
    };
    let other_payload = Payload {
        mass: 0.2,
        t_grasp: 0.0,
    };
    let mut shared = Plant::new(&other_cfg, &arm, &other_payload).unwrap();
    let mut alone = Plant::new(&other_cfg, &arm, &other_payload).unwrap();
    shared.share_arm_table(Arc::new(table.clone())).unwrap();
    for t in [0.1, 0.2, 0.3, 0.25] {
        assert_eq!(shared.mass_terms(t, true), alone.mass_terms(t, true), "{t}");
    }
    assert_eq!(shared.arm_evaluations(), 1);
    assert_eq!(alone.arm_evaluations(), 4);
    // A table of another arm is refused.
    let mut other_arm = arm.clone();
    other_arm.link_masses[1] = 0.1;
    let mut p = Plant::new(&cfg, &other_arm, &payload).unwrap();
    assert_eq!(invalid(p.share_arm_table(Arc::new(table))).0, "arm");
}

#[test]
fn accessors_return_what_the_plant_was_built_with() {
    let cfg = PlantConfig {
        body_mass: 2.0,
        gravity: 3.7,
        ..Default::default()
    };
    let arm = ArmConfig {
        joints: fixed(),
        ..Default::default()
    };
    let p = Plant::new(&cfg, &arm, &Payload::default()).unwrap();
    assert_eq!(p.config(), &cfg);
    let model = ArmModel::new(&arm).unwrap();
    assert_eq!(p.kinematics(1.5), model.kinematics(1.5));
    assert_eq!(p.arm().kinematics(0.0), model.kinematics(0.0));
    // No payload mass: nothing is ever held.
    assert!(!p.payload_held(0.0) && !p.payload_held(100.0));
    assert!((p.total_mass() - (2.0 + 0.05 + 0.08 + 0.09)).abs() < 1e-15);
}

#[test]
fn adaptive_and_fixed_step_integration_of_the_plant_agree() {
    // Two integrators on the same plant (moving arm, payload, rotated, spinning): RK4 with
    // 1 ms steps and Dormand–Prince at tight tolerances agree to RK4's error.
    let mut p = plant(
        ThrustLine::AtBodyOrigin,
        9.81,
        JointTrajectoryConfig::Paper,
        0.5,
    );
    let s0 = State {
        x: Vec3::new(0.1, -0.2, 0.3),
        v: Vec3::new(0.2, 0.1, -0.1),
        q: quat_from_euler(&Vec3::new(0.1, -0.2, 0.3)),
        omega: Vec3::new(0.3, -0.2, 0.5),
    };
    let u = Input {
        thrust: 25.0,
        torque: Vec3::new(0.01, -0.02, 0.005),
    };
    let mut loads = HeldLoads {
        force: Vec3::new(0.2, 0.0, -0.1),
        torque: Vec3::new(0.0, 0.01, 0.0),
    };
    let (t0, t1) = (3.0, 3.5);
    // (A step budget far above the few hundred steps needed: a wrong integrator fails
    // fast.)
    let dp = DormandPrince {
        rtol: 1e-11,
        atol: 1e-13,
        max_steps: 20_000,
        ..Default::default()
    };
    let (a, stats) = p
        .integrate_adaptive(t0, t1, &s0, &u, &mut loads, &dp)
        .unwrap();
    assert!(stats.accepted > 5 && stats.accepted < 2000, "{stats:?}");
    let mut s = s0;
    let h = 1e-3;
    for k in 0..500 {
        let t = t0 + k as f64 * h;
        s = p
            .step_to(t, t0 + (k + 1) as f64 * h, &s, &u, &mut loads)
            .unwrap();
    }
    // (RK4's own error here is a few 1e-10.)
    assert!((a.x - s.x).norm() < 1e-9, "{:?} vs {:?}", a.x, s.x);
    assert!((a.v - s.v).norm() < 2e-9, "{:?} vs {:?}", a.v, s.v);
    assert!(
        (a.omega - s.omega).norm() < 2e-9,
        "{:?} vs {:?}",
        a.omega,
        s.omega
    );
    assert!(a.q.angle_to(&s.q) < 1e-9);
    // ... and the motion is not trivial.
    assert!((a.x - s0.x).norm() > 0.1 && (a.omega - s0.omega).norm() > 1e-3);
}

#[test]
fn a_step_needs_an_interval_with_t1_after_t0_finite() {
    let ok = [(0.0, 1e-3), (-1.0, -0.5), (f64::NEG_INFINITY, 0.0)];
    for (t0, t1) in ok {
        assert_eq!(check_step(t0, t1), Ok(()), "[{t0}, {t1}]");
    }
    let bad = [
        (0.0, 0.0),
        (0.0, -1e-3),
        (0.0, f64::NAN),
        (0.0, f64::INFINITY),
        (f64::NAN, 1.0),
    ];
    for (t0, t1) in bad {
        let want = Error::Invalid {
            field: "step".into(),
            value: format!("[{t0}, {t1}]"),
            expected: "an interval with t1 > t0, finite".into(),
        };
        assert_eq!(check_step(t0, t1), Err(want.clone()), "[{t0}, {t1}]");
        // Both plants' steps refuse it with this error, before any work.
        let mut p = plant(
            ThrustLine::ThroughCog,
            9.81,
            JointTrajectoryConfig::Paper,
            0.0,
        );
        let got = p.step_to(
            t0,
            t1,
            &State::default(),
            &Input::default(),
            &mut HeldLoads::default(),
        );
        assert_eq!(got, Err(want.clone()));
    }
}
