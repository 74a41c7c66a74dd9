//! Tests of the arm controllers: the laws against a hand-written two-link arm (closed
//! form `M`, `n`, `g`), their error dynamics, refusals and the registry.

use super::*;
use crate::catalogue::{Gains, Value};
use std::boxed::Box;
use std::vec::Vec;

/// A planar two-link arm in a vertical plane (revolute joints about parallel axes, angles
/// from the horizontal, point masses at the link ends), its dynamics in closed form:
/// `M(θ) θ̈ + n(θ, θ̇) + g(θ) = τ` (Spong, Hutchinson, Vidyasagar, §7.3).
#[derive(Clone, Copy)]
struct TwoLink {
    /// Link masses, kg.
    m: [f64; 2],
    /// Link lengths, m.
    l: [f64; 2],
    /// Gravity, m/s².
    g: f64,
}

const ARM: TwoLink = TwoLink {
    m: [0.3, 0.2],
    l: [0.25, 0.2],
    g: 9.81,
};

impl TwoLink {
    fn inertia(&self, th: &[f64; 2]) -> [[f64; 2]; 2] {
        let [m1, m2] = self.m;
        let [l1, l2] = self.l;
        let c2 = th[1].cos();
        let m12 = m2 * l2 * l2 + m2 * l1 * l2 * c2;
        [
            [
                (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2,
                m12,
            ],
            [m12, m2 * l2 * l2],
        ]
    }

    fn velocity(&self, th: &[f64; 2], w: &[f64; 2]) -> [f64; 2] {
        let h = self.m[1] * self.l[0] * self.l[1] * th[1].sin();
        [-h * (2.0 * w[0] * w[1] + w[1] * w[1]), h * w[0] * w[0]]
    }

    fn gravity(&self, th: &[f64; 2]) -> [f64; 2] {
        let [m1, m2] = self.m;
        let [l1, l2] = self.l;
        let c12 = (th[0] + th[1]).cos();
        [
            (m1 + m2) * self.g * l1 * th[0].cos() + m2 * self.g * l2 * c12,
            m2 * self.g * l2 * c12,
        ]
    }

    /// The model terms at `(θ, θ̇)`, the inertia scaled by `inertia_scale` (1: exact).
    fn model(&self, th: &[f64; 2], w: &[f64; 2], inertia_scale: f64) -> JointModel {
        let mut m = JointModel::zeros(2);
        let inertia = self.inertia(th);
        for i in 0..2 {
            for j in 0..2 {
                m.inertia[i][j] = inertia_scale * inertia[i][j];
            }
        }
        m.velocity[..2].copy_from_slice(&self.velocity(th, w));
        m.gravity[..2].copy_from_slice(&self.gravity(th));
        m
    }

    /// `θ̈ = M⁻¹ (τ − n − g)`.
    fn acceleration(&self, th: &[f64; 2], w: &[f64; 2], tau: &[f64; 2]) -> [f64; 2] {
        let m = self.inertia(th);
        let n = self.velocity(th, w);
        let g = self.gravity(th);
        let r = [tau[0] - n[0] - g[0], tau[1] - n[1] - g[1]];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        [
            (m[1][1] * r[0] - m[0][1] * r[1]) / det,
            (m[0][0] * r[1] - m[1][0] * r[0]) / det,
        ]
    }
}

/// A smooth joint reference with analytic rates and accelerations.
fn reference_at(t: f64) -> JointReference {
    let mut r = JointReference::default();
    r.theta[0] = 0.5 * (1.3 * t).sin();
    r.theta_dot[0] = 0.65 * (1.3 * t).cos();
    r.theta_ddot[0] = -0.845 * (1.3 * t).sin();
    r.theta[1] = -0.4 + 0.3 * (2.0 * t).cos();
    r.theta_dot[1] = -0.6 * (2.0 * t).sin();
    r.theta_ddot[1] = -1.2 * (2.0 * t).cos();
    r
}

fn measured(th: &[f64; 2], w: &[f64; 2]) -> JointMeasured {
    let mut m = JointMeasured::default();
    m.theta[..2].copy_from_slice(th);
    m.theta_dot[..2].copy_from_slice(w);
    m
}

/// The continuous closed loop of `c` on [`ARM`] (the controller evaluated at every
/// stage of a classical RK4 step of `h` s, its model's inertia scaled by
/// `inertia_scale`), from `(θ0, θ̇0)` at t = 0; returns `(t, θ, θ̇)` after every step.
fn closed_loop(
    c: &mut dyn ArmController,
    reference: fn(f64) -> JointReference,
    inertia_scale: f64,
    x0: [f64; 4],
    h: f64,
    steps: usize,
) -> Vec<(f64, [f64; 4])> {
    let mut f = |t: f64, x: &[f64; 4]| -> [f64; 4] {
        let (th, w) = ([x[0], x[1]], [x[2], x[3]]);
        let mut tau = [0.0; 2];
        c.update(
            &JointInput::new(
                measured(&th, &w),
                reference(t),
                ARM.model(&th, &w, inertia_scale),
            ),
            h,
            &mut tau,
        )
        .unwrap();
        let a = ARM.acceleration(&th, &w, &tau);
        [w[0], w[1], a[0], a[1]]
    };
    let axpy = |x: &[f64; 4], k: &[f64; 4], s: f64| core::array::from_fn(|i| x[i] + s * k[i]);
    let mut x = x0;
    let mut out = Vec::with_capacity(steps);
    for i in 0..steps {
        let t = i as f64 * h;
        let k1 = f(t, &x);
        let k2 = f(t + h / 2.0, &axpy(&x, &k1, h / 2.0));
        let k3 = f(t + h / 2.0, &axpy(&x, &k2, h / 2.0));
        let k4 = f(t + h, &axpy(&x, &k3, h));
        x = core::array::from_fn(|j| x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]));
        out.push((t + h, x));
    }
    out
}

/// The solution of `ë + 2ζω ė + ω² e = 0` with `e(0) = e0`, `ė(0) = v0`, at `t`.
fn second_order(omega: f64, zeta: f64, e0: f64, v0: f64, t: f64) -> f64 {
    if zeta == 1.0 {
        (e0 + (v0 + omega * e0) * t) * (-omega * t).exp()
    } else {
        assert!(zeta < 1.0);
        let wd = omega * (1.0 - zeta * zeta).sqrt();
        (-zeta * omega * t).exp()
            * (e0 * (wd * t).cos() + (v0 + zeta * omega * e0) / wd * (wd * t).sin())
    }
}

/// The largest deviation of the closed loop's joint errors from the analytic second-order
/// solution over 2 s (RK4 at 1 ms).
fn deviation_from_error_dynamics(omega_n: f64, zeta: f64, inertia_scale: f64) -> f64 {
    let mut c = ComputedTorque::new(ComputedTorqueGains { omega_n, zeta });
    let x0 = [0.3, -0.3, 0.0, 0.8];
    let r0 = reference_at(0.0);
    let e0 = [r0.theta[0] - x0[0], r0.theta[1] - x0[1]];
    let v0 = [r0.theta_dot[0] - x0[2], r0.theta_dot[1] - x0[3]];
    assert!(e0.iter().chain(&v0).all(|e| e.abs() > 0.05));
    let run = closed_loop(&mut c, reference_at, inertia_scale, x0, 1e-3, 2000);
    let mut worst: f64 = 0.0;
    for (t, x) in run {
        let r = reference_at(t);
        for j in 0..2 {
            let e = r.theta[j] - x[j];
            worst = worst.max((e - second_order(omega_n, zeta, e0[j], v0[j], t)).abs());
        }
    }
    worst
}

#[test]
fn computed_torque_with_the_true_model_gives_the_linear_error_dynamics() {
    // ë + K_d ė + K_p e = 0 per joint, K_p = ω_n², K_d = 2ζω_n: critically damped at the
    // defaults, under-damped at ζ = 0.4. RK4's error at ω_n h = 0.02 is ~1e-9.
    let d = ComputedTorqueGains::default();
    assert!(deviation_from_error_dynamics(d.omega_n, d.zeta, 1.0) < 1e-8);
    assert!(deviation_from_error_dynamics(8.0, 0.4, 1.0) < 1e-8);
    // The comparison can fail: a 20 % inertia error breaks the decoupling visibly.
    assert!(deviation_from_error_dynamics(d.omega_n, d.zeta, 1.2) > 1e-3);
    assert!(deviation_from_error_dynamics(8.0, 0.4, 0.8) > 1e-3);
}

#[test]
fn computed_torque_commands_the_reference_acceleration_plus_the_feedback() {
    // At arbitrary states the true plant's acceleration under the law is exactly
    // θ̈_r + K_p e + K_d ė (to rounding), joint by joint.
    let c = &mut ComputedTorque::new(ComputedTorqueGains {
        omega_n: 7.0,
        zeta: 0.6,
    });
    assert_eq!((c.k_p(), c.k_d()), (49.0, 8.4));
    for k in 0..50 {
        let s = k as f64;
        let th = [0.7 * (0.3 * s).sin(), -1.1 + 0.05 * s];
        let w = [0.4 * (0.7 * s).cos(), -0.9 + 0.03 * s];
        let r = reference_at(0.13 * s);
        let mut tau = [0.0; 2];
        c.update(
            &JointInput::new(measured(&th, &w), r, ARM.model(&th, &w, 1.0)),
            1e-3,
            &mut tau,
        )
        .unwrap();
        let a = ARM.acceleration(&th, &w, &tau);
        for j in 0..2 {
            let want =
                r.theta_ddot[j] + 49.0 * (r.theta[j] - th[j]) + 8.4 * (r.theta_dot[j] - w[j]);
            assert!((a[j] - want).abs() < 1e-10 * (1.0 + want.abs()), "{k} {j}");
        }
    }
}

#[test]
fn computed_torque_is_the_inertia_row_times_the_acceleration_plus_n_and_g() {
    // A non-symmetric matrix shows rows and columns are not swapped; values past `n`
    // (NaN) are never read, and torques past `n` are not written.
    let c = &mut ComputedTorque::new(ComputedTorqueGains {
        omega_n: 2.0,
        zeta: 0.25,
    }); // K_p = 4, K_d = 1
    let mut model = JointModel::zeros(2);
    for row in model.inertia.iter_mut() {
        row.fill(f64::NAN);
    }
    model.velocity.fill(f64::NAN);
    model.gravity.fill(f64::NAN);
    model.inertia[0][..2].copy_from_slice(&[2.0, 0.5]);
    model.inertia[1][..2].copy_from_slice(&[0.25, 4.0]);
    model.velocity[..2].copy_from_slice(&[0.125, -1.0]);
    model.gravity[..2].copy_from_slice(&[3.0, 0.75]);
    let mut r = JointReference::default();
    r.theta[..2].copy_from_slice(&[1.0, 0.0]);
    r.theta_dot[..2].copy_from_slice(&[0.0, 2.0]);
    r.theta_ddot[..2].copy_from_slice(&[0.5, -1.0]);
    r.theta[2] = f64::NAN;
    let meas = measured(&[0.5, 0.25], &[1.0, 1.0]);
    let mut tau = [7.0; 3];
    c.update(&JointInput::new(meas, r, model), 1e-3, &mut tau)
        .unwrap();
    // a = θ̈_r + 4 e + ė = [0.5 + 2 - 1, -1 - 1 + 1] = [1.5, -1].
    assert_eq!(
        tau,
        [
            2.0 * 1.5 - 0.5 + 0.125 + 3.0,
            0.25 * 1.5 - 4.0 - 1.0 + 0.75,
            7.0
        ]
    );
    assert_eq!(c.model_terms(), ModelTerms::Full);
}

#[test]
fn joint_pd_on_the_reference_returns_exactly_the_gravity_torques() {
    let mut c = JointPd::new(JointPdGains::default());
    assert_eq!(c.model_terms(), ModelTerms::Gravity);
    for k in 0..20 {
        let s = k as f64;
        let mut model = JointModel::zeros(MAX_ARM_JOINTS);
        let mut r = JointReference::default();
        for j in 0..MAX_ARM_JOINTS {
            let x = s + j as f64;
            model.gravity[j] = 0.37 * (1.7 * x).sin();
            r.theta[j] = (0.9 * x).cos();
            r.theta_dot[j] = 3.0 * (0.4 * x).sin();
            r.theta_ddot[j] = 1e3; // not read
        }
        let meas = JointMeasured {
            theta: r.theta,
            theta_dot: r.theta_dot,
        };
        let mut tau = [f64::NAN; MAX_ARM_JOINTS];
        c.update(&JointInput::new(meas, r, model), 1e-3, &mut tau)
            .unwrap();
        let bits = |a: &[f64]| a.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&tau), bits(&model.gravity), "{k}");
    }
}

#[test]
fn joint_pd_is_linear_in_its_gains_with_positive_signs() {
    let run = |k_p: f64, k_d: f64, gravity_compensation: bool| {
        let mut c = JointPd::new(JointPdGains {
            k_p,
            k_d,
            gravity_compensation,
        });
        let mut model = JointModel::zeros(3);
        model.gravity[..3].copy_from_slice(&[0.5, -0.25, 1.0]);
        let mut r = JointReference::default();
        r.theta[..3].copy_from_slice(&[0.75, 0.0, -0.5]);
        r.theta_dot[..3].copy_from_slice(&[0.0, 1.5, 0.25]);
        let meas = measured(&[0.25, 0.0], &[0.0, 0.5]); // joint 3 at rest at 0
        let mut tau = [0.0; 3];
        c.update(&JointInput::new(meas, r, model), 1e-3, &mut tau)
            .unwrap();
        tau
    };
    // e = [0.5, 0, -0.5], ė = [0, 1, 0.25]: each term alone, then both, then doubled.
    assert_eq!(run(4.0, 0.0, false), [2.0, 0.0, -2.0]);
    assert_eq!(run(1.0, 2.0, false), [0.5, 2.0, 0.0]);
    assert_eq!(run(4.0, 2.0, true), [2.5, 1.75, -0.5]);
    assert_eq!(run(8.0, 4.0, false), [4.0, 4.0, -3.0]);
    // A positive error (reference ahead) gives a positive torque, and the reverse.
    let c = &mut JointPd::new(JointPdGains::default());
    let one = |theta: f64, theta_dot: f64, c: &mut JointPd| {
        let mut r = JointReference::default();
        r.theta[0] = theta;
        r.theta_dot[0] = theta_dot;
        let mut tau = [0.0];
        c.update(
            &JointInput::new(JointMeasured::default(), r, JointModel::zeros(1)),
            1e-3,
            &mut tau,
        )
        .unwrap();
        tau[0]
    };
    assert!(one(0.1, 0.0, c) > 0.0 && one(0.0, 0.1, c) > 0.0);
    assert!(one(-0.1, 0.0, c) < 0.0 && one(0.0, -0.1, c) < 0.0);
    let off = JointPd::new(JointPdGains {
        gravity_compensation: false,
        ..Default::default()
    });
    assert_eq!(off.model_terms(), ModelTerms::None);
}

/// One joint of the two-link arm (the second locked at 0 by taking `n = 1` with the
/// first link's gravity and inertia only): a pendulum `I θ̈ + G cos θ = τ`.
fn pendulum_settles_at(gravity_compensation: bool) -> f64 {
    let (inertia, gravity) = (0.02, 0.6); // kg·m², N·m
    let mut c = JointPd::new(JointPdGains {
        gravity_compensation,
        ..Default::default()
    });
    let mut r = JointReference::default();
    r.theta[0] = 0.4;
    let (mut th, mut w) = (0.0_f64, 0.0_f64);
    let h = 1e-4;
    for _ in 0..50_000 {
        let mut model = JointModel::zeros(1);
        model.gravity[0] = gravity * th.cos();
        let mut tau = [0.0];
        let meas = measured(&[th, 0.0], &[w, 0.0]);
        c.update(&JointInput::new(meas, r, model), h, &mut tau)
            .unwrap();
        // Semi-implicit Euler is enough for a settling value.
        w += h * (tau[0] - gravity * th.cos()) / inertia;
        th += h * w;
    }
    assert!(w.abs() < 1e-9, "still moving: {w}");
    th
}

#[test]
fn joint_pd_holds_the_reference_only_with_gravity_compensation() {
    assert!((pendulum_settles_at(true) - 0.4).abs() < 1e-9);
    // Without ĝ it sags to K_p (0.4 − θ) = G cos θ: about 0.043 rad low at K_p = 12.8.
    let th = pendulum_settles_at(false);
    let k_p = JointPdGains::default().k_p;
    assert!((k_p * (0.4 - th) - 0.6 * th.cos()).abs() < 1e-9, "{th}");
    assert!(0.4 - th > 0.04, "{th}");
}

#[test]
fn the_default_gains_follow_the_stated_sizing() {
    // K_p = I ω², K_d = 2 ζ ω I for the paper arm's largest joint inertia, rounded to
    // within 1 %; computed torque at the same bandwidth and damping.
    let d = JointPdGains::default();
    let i = PAPER_JOINT_INERTIA;
    assert!((i - 0.03190725).abs() < 1e-12, "{i}");
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 0.01;
    assert!(close(d.k_p, i * PD_BANDWIDTH * PD_BANDWIDTH), "{}", d.k_p);
    assert!(
        close(d.k_d, 2.0 * PD_DAMPING * PD_BANDWIDTH * i),
        "{}",
        d.k_d
    );
    assert!(d.gravity_compensation);
    let ct = ComputedTorqueGains::default();
    assert_eq!((ct.omega_n, ct.zeta), (PD_BANDWIDTH, PD_DAMPING));
}

#[test]
fn bad_gains_are_refused_by_the_catalogue_with_their_range() {
    let msg = |r: Result<()>| r.unwrap_err().to_string();
    let pd = |k_p, k_d| JointPdGains {
        k_p,
        k_d,
        gravity_compensation: true,
    };
    assert_eq!(
        msg(pd(0.0, 1.0).validate()),
        "invalid value for `controller.k_p`: 0 (expected a finite number > 0)"
    );
    assert_eq!(
        msg(pd(1.0, -0.5).validate()),
        "invalid value for `controller.k_d`: -0.5 (expected a finite number >= 0)"
    );
    let e = pd(f64::NAN, 1.0).validate().unwrap_err();
    assert!(
        matches!(e, Error::InvalidGain { field: "k_p", index: None, value, expected }
            if value.is_nan() && expected == "a finite number > 0"),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "invalid value for `controller.k_p`: NaN (expected a finite number > 0)"
    );
    assert_eq!(
        msg(Gains::check(&pd(2e6, 1.0))),
        "invalid value for `controller.k_p`: 2e6 (expected a gain of magnitude <= 1e6 \
         (larger gains overflow the commands))"
    );
    let ct = |omega_n, zeta| ComputedTorqueGains { omega_n, zeta };
    assert_eq!(
        msg(ct(-20.0, 1.0).validate()),
        "invalid value for `controller.omega_n`: -20 (expected a finite number > 0)"
    );
    assert_eq!(
        msg(ct(20.0, f64::INFINITY).validate()),
        "invalid value for `controller.zeta`: inf (expected a finite number >= 0)"
    );
    assert_eq!(
        msg(Gains::check(&ct(20.0, 3e6))),
        "invalid value for `controller.zeta`: 3e6 (expected a gain of magnitude <= 1e6 \
         (larger gains overflow the commands))"
    );
    // Zero damping and the cap itself are accepted.
    ct(1e6, 0.0).check().unwrap();
    pd(1e6, 0.0).check().unwrap();
    // The same rule through the table, gain by gain.
    let spec = &JointPdGains::GAINS[0];
    assert_eq!(
        msg(spec.check(&Value::Float(-1.0))),
        "invalid value for `controller.k_p`: -1 (expected a finite number > 0)"
    );
}

#[test]
fn non_finite_commands_and_bad_joint_counts_are_errors() {
    let mut pd = JointPd::new(JointPdGains::default());
    let mut ct = ComputedTorque::new(ComputedTorqueGains::default());
    let r = JointReference::default();
    let meas = JointMeasured::default();
    let mut model = JointModel::zeros(3);
    model.gravity[1] = f64::NAN;
    let mut tau = [0.0; 3];
    for c in [&mut pd as &mut dyn ArmController, &mut ct] {
        let e = c
            .update(&JointInput::new(meas, r, model), 1e-3, &mut tau)
            .unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { index: Some(1), .. }),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "non-finite arm joint torque command[1]: NaN");
    }
    // An overflow of finite inputs: K_p e beyond f64.
    let mut big = JointReference::default();
    big.theta[0] = 1e308;
    let mut tau1 = [0.0];
    let e = pd
        .update(
            &JointInput::new(meas, big, JointModel::zeros(1)),
            1e-3,
            &mut tau1,
        )
        .unwrap_err();
    assert_eq!(e.to_string(), "non-finite arm joint torque command[0]: inf");
    // Joint counts: 0, above the maximum, above the buffer.
    for (n, len, max) in [(0, 3, 3), (9, 9, 8), (3, 2, 2)] {
        let model = JointModel::zeros(n);
        let mut tau = [0.0; 9];
        for c in [&mut pd as &mut dyn ArmController, &mut ct] {
            let e = c
                .update(&JointInput::new(meas, r, model), 1e-3, &mut tau[..len])
                .unwrap_err();
            assert_eq!(e, Error::JointCount { n, max });
            assert_eq!(
                e.to_string(),
                std::format!("arm model has {n} joints, expected 1 to {max}")
            );
        }
    }
}

macro_rules! build_all {
    ($($(#[doc = $doc:literal])* $variant:ident { name: $name:literal, code: $code:literal,
        label: $label:literal, gains: $gains:path, controller: $ctrl:path $(,)? },)*) => {
        /// Every registered arm controller with its default gains, by name.
        fn all() -> Vec<(&'static str, Box<dyn ArmController>)> {
            std::vec![$(($name, Box::new(<$ctrl>::new(<$gains>::default())) as Box<dyn ArmController>),)*]
        }
    };
}
crate::for_each_arm_controller!(build_all);

#[test]
fn snapshot_restore_round_trips_and_checks_the_length() {
    let r = reference_at(0.3);
    let meas = measured(&[0.1, -0.2], &[0.3, 0.0]);
    let model = ARM.model(&[0.1, -0.2], &[0.3, 0.0], 1.0);
    for (name, mut c) in all() {
        let n = c.state_len();
        assert_eq!(n, 0, "{name}: stateless");
        let mut first = [0.0; 2];
        c.update(&JointInput::new(meas, r, model), 1e-3, &mut first)
            .unwrap();
        let mut snap = std::vec![0.0; n];
        c.save_state(&mut snap);
        c.reset();
        c.restore_state(&snap).unwrap();
        let mut again = [0.0; 2];
        c.update(&JointInput::new(meas, r, model), 1e-3, &mut again)
            .unwrap();
        assert_eq!(first.map(f64::to_bits), again.map(f64::to_bits), "{name}");
        assert_ne!(first, [0.0; 2], "{name}");
        let e = c.restore_state(&[0.0]).unwrap_err();
        assert_eq!(
            e,
            Error::StateLength {
                expected: 0,
                got: 1
            },
            "{name}"
        );
        assert_eq!(e.to_string(), "controller state has 1 values, expected 0");
        // Through the `&mut` impl as well (what a generic caller holds).
        fn by_value(mut c: impl ArmController, want: ModelTerms) {
            assert_eq!(c.model_terms(), want);
            assert_eq!(c.state_len(), 0);
            c.save_state(&mut []);
            c.reset();
            assert_eq!(c.restore_state(&[]), Ok(()));
            let mut tau = [0.0];
            let model = JointModel::zeros(1);
            let r = JointReference::default();
            c.update(
                &JointInput::new(JointMeasured::default(), r, model),
                1e-3,
                &mut tau,
            )
            .unwrap();
            assert_eq!(tau, [0.0]);
        }
        let want = c.model_terms();
        by_value(c.as_mut(), want);
    }
}

#[test]
fn the_arm_registry_lists_each_controller_once() {
    let names: Vec<&str> = KINDS.iter().map(|k| k.name).collect();
    assert_eq!(names, ["joint-pd", "computed-torque"]);
    let built: Vec<&str> = all().iter().map(|(n, _)| *n).collect();
    assert_eq!(built, names);
    for (i, k) in KINDS.iter().enumerate() {
        assert_eq!(usize::from(k.code), i + 1, "{}", k.name);
        assert_eq!(kind(k.name), Some(k));
        assert_eq!(by_code(k.code), Some(k));
        assert!(!k.title.is_empty() && !k.label.is_empty());
        // No name is also a flight controller's (the tuning tables share one lookup).
        assert_eq!(crate::registry::kind(k.name), None, "{}", k.name);
        assert_eq!(crate::tuning::gain_table(k.name), Some(k.gains));
    }
    assert_eq!(KINDS[0].gains, JointPdGains::GAINS);
    assert_eq!(KINDS[1].gains, ComputedTorqueGains::GAINS);
    assert_eq!(
        KINDS[0].title,
        "Joint PD with gravity compensation (SPEC §11, the default)."
    );
    assert_eq!(kind("proposed"), None);
    assert_eq!(by_code(0), None);
    assert_eq!(by_code(3), None);
}

/// A stateful arm controller of the tests: counts its updates and commands the count.
struct Counter(f64);

impl ArmController for Counter {
    fn reset(&mut self) {
        self.0 = 0.0;
    }
    fn model_terms(&self) -> ModelTerms {
        ModelTerms::None
    }
    fn update(&mut self, input: &JointInput, _: f64, tau_cmd: &mut [f64]) -> Result<()> {
        self.0 += 1.0;
        let k = self.0;
        command(&input.model, tau_cmd, |_, tau| tau.fill(k))
    }
    fn state_len(&self) -> usize {
        1
    }
    fn save_state(&self, out: &mut [f64]) {
        out[0] = self.0;
    }
    fn restore_state(&mut self, state: &[f64]) -> Result<()> {
        crate::check_state(state, 1)?;
        self.0 = state[0];
        Ok(())
    }
}

#[test]
fn a_borrowed_controller_forwards_every_method() {
    fn drive(mut c: impl ArmController) -> [f64; 6] {
        let (m, r, model) = (
            JointMeasured::default(),
            JointReference::default(),
            JointModel::zeros(1),
        );
        let mut tau = [0.0];
        c.update(&JointInput::new(m, r, model), 1e-3, &mut tau)
            .unwrap();
        c.update(&JointInput::new(m, r, model), 1e-3, &mut tau)
            .unwrap();
        let mut snap = [0.0];
        c.save_state(&mut snap);
        c.reset();
        c.update(&JointInput::new(m, r, model), 1e-3, &mut tau)
            .unwrap();
        let after_reset = tau[0];
        c.restore_state(&snap).unwrap();
        c.update(&JointInput::new(m, r, model), 1e-3, &mut tau)
            .unwrap();
        let len = c.state_len() as f64;
        let bad = c.restore_state(&[f64::NAN]).is_err() as u8 as f64;
        [
            snap[0],
            after_reset,
            tau[0],
            len,
            bad,
            (c.model_terms() == ModelTerms::None) as u8 as f64,
        ]
    }
    let mut c = Counter(0.0);
    assert_eq!(drive(&mut c), [2.0, 1.0, 3.0, 1.0, 1.0, 1.0]);
    assert_eq!(c.0, 3.0);
    assert_eq!(drive(Counter(0.0)), drive(&mut Counter(0.0)));
}

#[test]
fn the_controllers_keep_their_gains() {
    let g = JointPdGains {
        k_p: 3.0,
        k_d: 0.5,
        gravity_compensation: false,
    };
    assert_eq!(JointPd::new(g.clone()).gains(), &g);
    let g = ComputedTorqueGains {
        omega_n: 5.0,
        zeta: 0.7,
    };
    assert_eq!(ComputedTorque::new(g.clone()).gains(), &g);
}

/// The largest `|θ|` over the last 100 of 4000 updates at 1 kHz of the default joint-pd
/// on a free inertia `inertia` (kg·m²) started 0.1 rad off, the torque held over each
/// period (the exact solution of `I θ̈ = τ` under a zero-order hold); `inf` once the law
/// refuses a non-finite command.
fn held_pd_amplitude(inertia: f64) -> f64 {
    let mut c = JointPd::new(JointPdGains::default());
    let (dt, model, r) = (1e-3, JointModel::zeros(1), JointReference::default());
    let (mut th, mut w) = (0.1_f64, 0.0_f64);
    let mut last = 0.0_f64;
    for k in 0..4000 {
        let mut tau = [0.0];
        let meas = measured(&[th, 0.0], &[w, 0.0]);
        if c.update(&JointInput::new(meas, r, model), dt, &mut tau)
            .is_err()
        {
            return f64::INFINITY;
        }
        let a = tau[0] / inertia;
        th += w * dt + 0.5 * a * dt * dt;
        w += a * dt;
        if k >= 3900 {
            last = last.max(th.abs());
        }
    }
    last
}

#[test]
fn held_joint_pd_needs_the_inertia_the_docs_state() {
    // K_d dt / I < 2: stable (and settled) at I = 1e-3 kg·m² (1.28), divergent at
    // I = 5e-4 kg·m² (2.56); the default armature 0.012 kg·m² is far inside.
    assert!(held_pd_amplitude(1e-3) < 1e-9);
    assert!(held_pd_amplitude(0.012 + PAPER_JOINT_INERTIA) < 1e-9);
    assert!(held_pd_amplitude(5e-4) > 1.0);
}
