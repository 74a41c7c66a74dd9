//! A quadrotor flown to a hover point by the paper's proposed controller, with no
//! scenario machinery: a hand-written 6-DoF rigid body (explicit Euler, 1 kHz), the
//! outer update at 100 Hz and the inner update at 1 kHz.
//!
//! World frame W: ENU, z up, gravity `-g e3`; body frame B: thrust along `+z_B`.
//!
//! ```text
//! cargo run -p uamkit-control --example hover
//! ```

use uamkit_control::math::Vec3;
use uamkit_control::nalgebra::{Quaternion, UnitQuaternion};
use uamkit_control::{Controller, Measured, Nominal, Proposed, ProposedGains, RefPoint};

/// Rigid-body state: position (m, W), velocity (m/s, W), attitude (B to W), body rates
/// (rad/s, B).
#[derive(Debug, Clone, Copy)]
pub struct Body {
    /// Position, m (W).
    pub x: Vec3,
    /// Velocity, m/s (W).
    pub v: Vec3,
    /// Attitude, body to world.
    pub q: UnitQuaternion<f64>,
    /// Body rates, rad/s (B).
    pub omega: Vec3,
}

/// Flies from rest at the origin (level, yaw 0) to `target` (m, W) with yaw `yaw` (rad)
/// for `seconds` s; returns the final state.
pub fn fly(target: Vec3, yaw: f64, seconds: f64) -> Body {
    let nominal = Nominal {
        mass: 1.9,
        inertia: Vec3::new(0.0211, 0.0219, 0.0366),
        gravity: 9.81,
    };
    let (m, j, g) = (nominal.mass, nominal.inertia, nominal.gravity);
    let mut ctrl = Proposed::new(ProposedGains::default(), nominal);
    let reference = RefPoint::fixed(target, yaw);
    let (dt, per_outer) = (0.001, 10);
    let mut b = Body {
        x: Vec3::zeros(),
        v: Vec3::zeros(),
        q: UnitQuaternion::identity(),
        omega: Vec3::zeros(),
    };
    let mut thrust = 0.0;
    let steps = (seconds / dt).round() as usize;
    for k in 0..steps {
        let meas = Measured::new(k as f64 * dt, b.x, b.v, b.q, b.omega);
        if k % per_outer == 0 {
            thrust = ctrl
                .outer(&meas, &reference, dt * per_outer as f64)
                .expect("outer update")
                .thrust;
        }
        let tau = ctrl.inner(&meas, dt).expect("inner update");
        // m V̇ = f R e3 - m g e3;  J Ω̇ = τ - Ω × JΩ;  q̇ = ½ q ⊗ (0, Ω).
        let acc = b.q * Vec3::z() * (thrust / m) - Vec3::new(0.0, 0.0, g);
        let omega_dot = (tau - b.omega.cross(&j.component_mul(&b.omega))).component_div(&j);
        let q_dot = b.q.into_inner() * Quaternion::from_imag(b.omega) * 0.5;
        b.x += b.v * dt;
        b.v += acc * dt;
        b.q = UnitQuaternion::from_quaternion(b.q.into_inner() + q_dot * dt);
        b.omega += omega_dot * dt;
    }
    b
}

#[allow(dead_code)]
fn main() {
    let target = Vec3::new(1.0, -0.5, 2.0);
    let b = fly(target, 0.3, 15.0);
    let euler = uamkit_control::math::euler_from_quat(b.q.quaternion());
    println!(
        "after 15 s: position error {:.2e} m, speed {:.2e} m/s, attitude (φ, θ, ψ) = ({:.2e}, {:.2e}, {:.4}) rad",
        (b.x - target).norm(),
        b.v.norm(),
        euler.x,
        euler.y,
        euler.z
    );
}
