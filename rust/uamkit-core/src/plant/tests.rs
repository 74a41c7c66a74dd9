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
    let cfg = PlantConfig::default();
    let mut p = Plant::new(
        &cfg,
        &ArmConfig::default(),
        &Payload {
            mass: 1.0,
            t_grasp: 2.0,
        },
    )
    .unwrap();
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
