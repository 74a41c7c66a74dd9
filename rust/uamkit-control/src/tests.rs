//! Crate-level tests: snapshot/restore of every controller, the error type, `Measured`.

use super::*;
use crate::math::quat_from_euler;

/// The nominal model the controllers' unit tests share: 2.9 kg, the paper's inertia
/// (kg·m²), 9.81 m/s².
pub(crate) fn nominal() -> Nominal {
    Nominal {
        mass: 2.9,
        inertia: Vec3::new(0.0211, 0.0219, 0.0366),
        gravity: 9.81,
    }
}

/// A measurement at `t = 0` of position `x` (m, W), velocity `v` (m/s, W), Euler angles
/// `euler` (rad; the quaternion made from them) and body rates `omega` (rad/s, B).
pub(crate) fn measured(x: Vec3, v: Vec3, euler: Vec3, omega: Vec3) -> Measured {
    Measured {
        t: 0.0,
        x,
        v,
        q: quat_from_euler(&euler),
        euler,
        omega,
    }
}

/// A reference passing the origin at velocity `vel` (m/s, W) with acceleration `acc`
/// (m/s², W) and heading `yaw` (rad).
pub(crate) fn passing_origin(vel: Vec3, acc: Vec3, yaw: f64) -> RefPoint {
    RefPoint {
        pos: Vec3::zeros(),
        vel,
        acc,
        yaw,
    }
}

/// Asserts that the thrust vector `f R(Φ_r) e3` of `out` is `want` (N, W) within 1e-9 N.
#[track_caller]
pub(crate) fn assert_thrust_vector(out: &OuterCommand, want: Vec3) {
    let got = quat_from_euler(&out.attitude) * Vec3::z() * out.thrust;
    assert!((got - want).norm() < 1e-9, "{got:?} vs {want:?}");
}

/// A deterministic, varying measurement at outer tick `k` (not a closed loop: the point
/// is that every internal state is exercised).
fn meas(k: usize, j: usize) -> Measured {
    let s = 0.01 * k as f64 + 0.001 * j as f64;
    Measured::new(
        s,
        Vec3::new(
            0.2 * libm::sin(s),
            -0.1 + 0.05 * s,
            0.9 + 0.1 * libm::cos(2.0 * s),
        ),
        Vec3::new(0.1 * libm::cos(s), 0.05, -0.02 * s),
        quat_from_euler(&Vec3::new(0.03 * libm::sin(3.0 * s), -0.02, 0.1 + 0.2 * s)),
        Vec3::new(0.2 * libm::sin(5.0 * s), -0.1, 0.05 * libm::cos(s)),
    )
}

fn reference(k: usize) -> RefPoint {
    let t = 0.01 * k as f64;
    RefPoint {
        pos: Vec3::new(0.5 * libm::sin(0.5 * t), 0.2, 1.0),
        vel: Vec3::new(0.25 * libm::cos(0.5 * t), 0.0, 0.0),
        acc: Vec3::new(-0.125 * libm::sin(0.5 * t), 0.0, 0.0),
        yaw: 0.3,
    }
}

type Tick = (OuterCommand, [Vec3; 10], Estimates);

/// Runs outer ticks `k0..k0 + n`, each with 10 inner updates; returns every output.
fn run(c: &mut dyn Controller, k0: usize, n: usize) -> std::vec::Vec<Tick> {
    (k0..k0 + n)
        .map(|k| {
            let o = c.outer(&meas(k, 0), &reference(k), 0.01).unwrap();
            let mut tau = [Vec3::zeros(); 10];
            for (j, t) in tau.iter_mut().enumerate() {
                *t = c.inner(&meas(k, j), 0.001).unwrap();
            }
            (o, tau, c.estimates())
        })
        .collect()
}

/// Bitwise equality of two runs (`==` on f64 would also accept -0.0 == 0.0).
fn bits(r: &[Tick]) -> std::vec::Vec<u64> {
    let mut out = std::vec::Vec::new();
    for (o, tau, e) in r {
        out.push(o.thrust.to_bits());
        for v in [o.attitude, o.attitude_rate, e.moment, e.internal]
            .iter()
            .chain(tau.iter())
        {
            out.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    out
}

fn all() -> [std::boxed::Box<dyn Controller>; 4] {
    [
        std::boxed::Box::new(Proposed::new(ProposedGains::default(), nominal())),
        std::boxed::Box::new(Baseline::new(BaselineGains::default(), nominal())),
        std::boxed::Box::new(Se3::new(Se3Gains::default(), nominal())),
        std::boxed::Box::new(Pid::new(PidGains::default(), nominal())),
    ]
}

#[test]
fn snapshot_restore_is_bit_identical_for_every_controller() {
    let lens = [
        Proposed::STATE_LEN,
        Baseline::STATE_LEN,
        Se3::STATE_LEN,
        Pid::STATE_LEN,
    ];
    for (mut c, len) in all().into_iter().zip(lens) {
        assert_eq!(c.state_len(), len, "{}", c.name());
        run(c.as_mut(), 0, 37);
        let mut snap = std::vec![f64::NAN; len];
        c.save_state(&mut snap);
        assert!(snap.iter().all(|v| v.is_finite()), "{}", c.name());
        let first = run(c.as_mut(), 37, 25);
        c.restore_state(&snap).unwrap();
        let again = run(c.as_mut(), 37, 25);
        assert_eq!(bits(&first), bits(&again), "{}", c.name());
        // The snapshot is not trivially the initial state, and a fresh controller
        // restored from it continues identically too.
        c.reset();
        let mut fresh = std::vec![0.0; len];
        c.save_state(&mut fresh);
        assert_ne!(fresh, snap, "{}", c.name());
        let from_reset = run(c.as_mut(), 37, 25);
        assert_ne!(bits(&from_reset), bits(&first), "{}", c.name());
        c.restore_state(&snap).unwrap();
        // Every value is restored, also those the outputs seldom show (SE(3)'s R_d).
        let mut back = std::vec![f64::NAN; len];
        c.save_state(&mut back);
        assert_eq!(back, snap, "{}", c.name());
        assert_eq!(bits(&run(c.as_mut(), 37, 25)), bits(&first), "{}", c.name());
    }
}

#[test]
fn restore_checks_length_and_finiteness() {
    for mut c in all() {
        let n = c.state_len();
        let mut s = std::vec![0.0; n + 1];
        c.save_state(&mut s);
        for bad in [n - 1, n + 1, 0] {
            assert_eq!(
                c.restore_state(&s[..bad]),
                Err(Error::StateLength {
                    expected: n,
                    got: bad
                }),
                "{}",
                c.name()
            );
        }
        s[n - 1] = f64::INFINITY;
        let e = c.restore_state(&s[..n]).unwrap_err();
        assert_eq!(
            e,
            Error::NonFinite {
                what: "controller state",
                index: Some(n - 1),
                value: f64::INFINITY
            }
        );
        assert_eq!(
            e.to_string(),
            std::format!("non-finite controller state[{}]: inf", n - 1)
        );
    }
}

struct Stateless;

impl Controller for Stateless {
    fn name(&self) -> &str {
        "stateless"
    }
    fn reset(&mut self) {}
    fn outer(&mut self, _: &Measured, _: &RefPoint, _: f64) -> Result<OuterCommand> {
        Err(Error::External)
    }
    fn inner(&mut self, _: &Measured, _: f64) -> Result<Vec3> {
        Ok(Vec3::zeros())
    }
}

#[test]
fn default_snapshot_of_a_stateless_controller() {
    let mut c = Stateless;
    assert_eq!(c.state_len(), 0);
    c.save_state(&mut []);
    assert_eq!(c.restore_state(&[]), Ok(()));
    assert_eq!(
        c.restore_state(&[1.0]),
        Err(Error::StateLength {
            expected: 0,
            got: 1
        })
    );
    let e = c.outer(&meas(0, 0), &reference(0), 0.01).unwrap_err();
    assert_eq!(e, Error::External);
    let r = &mut c;
    assert_eq!(Controller::name(&r), "stateless");
    assert!(r.inner(&meas(0, 0), 0.001).is_ok());
}

#[test]
fn error_messages() {
    let e = Error::invalid_gain("rho1", None, -1.0, "a finite number > 0");
    assert_eq!(
        e.to_string(),
        "invalid value for `controller.rho1`: -1 (expected a finite number > 0)"
    );
    let g = ProposedGains {
        k_rate: [6.0, f64::NAN, 6.0],
        ..Default::default()
    };
    assert_eq!(
        g.validate().unwrap_err().to_string(),
        "invalid value for `controller.k_rate[1]`: NaN (expected a finite number > 0)"
    );
    let g = BaselineGains {
        xi: -0.5,
        ..Default::default()
    };
    assert_eq!(
        g.validate(),
        Err(Error::InvalidGain {
            field: "xi",
            index: None,
            value: -0.5,
            expected: "a finite number >= 0"
        })
    );
    assert_eq!(
        Error::StateLength {
            expected: 20,
            got: 3
        }
        .to_string(),
        "controller state has 3 values, expected 20"
    );
    let boxed: std::boxed::Box<dyn core::error::Error> = std::boxed::Box::new(Error::External);
    assert_eq!(boxed.to_string(), "the user-supplied controller failed");
    for g in [
        ProposedGains::default().validate(),
        BaselineGains::default().validate(),
        Se3Gains::default().validate(),
        PidGains::default().validate(),
    ] {
        g.unwrap();
    }
}

#[test]
fn measured_new_derives_the_euler_angles() {
    let e = Vec3::new(0.2, -0.3, 2.5);
    let m = Measured::new(1.5, Vec3::x(), Vec3::y(), quat_from_euler(&e), Vec3::z());
    assert!((m.euler - e).norm() < 1e-12, "{:?}", m.euler);
    assert_eq!(
        (m.t, m.x, m.v, m.omega),
        (1.5, Vec3::x(), Vec3::y(), Vec3::z())
    );
}
