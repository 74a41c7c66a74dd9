//! Attitude estimation (SPEC §10): the [`AttitudeEstimator`] trait, so a user can bring
//! another filter (an EKF, say), and the built-in [`Mahony`] explicit complementary
//! filter (Mahony, Hamel, Pflimlin, "Nonlinear complementary filters on the special
//! orthogonal group", IEEE TAC 53(5), 2008).

use nalgebra::UnitQuaternion;

use crate::math::{euler_from_quat, Vec3};

/// What an estimator hands to the controllers: attitude (B to W) and body rates
/// (rad/s, B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeEstimate {
    /// Estimated attitude, body to world.
    pub q: UnitQuaternion<f64>,
    /// Estimated body rates `[p, q, r]`, rad/s (B).
    pub omega: Vec3,
}

/// An attitude estimator driven once per inner step by the delivered (delayed) sensor
/// samples. Implementations must not allocate in [`AttitudeEstimator::update`].
pub trait AttitudeEstimator: std::fmt::Debug + Send + Sync {
    /// Starts over at attitude `q0` (B to W) with no bias estimate.
    fn reset(&mut self, q0: UnitQuaternion<f64>);

    /// One update over `dt` s with the gyro `gyro` (rad/s, B), the accelerometer's
    /// specific force `accel` (m/s², B) and, when a new one was delivered this step, an
    /// attitude sample `reference` (B to W) of the attitude source (the Mahony filter
    /// takes only its yaw). Returns the estimate after the update.
    fn update(
        &mut self,
        dt: f64,
        gyro: &Vec3,
        accel: &Vec3,
        reference: Option<&UnitQuaternion<f64>>,
    ) -> AttitudeEstimate;
}

/// The Mahony filter: with `v = a/|a|` the measured and `v̂ = R̂ᵀ e3` the estimated
/// "up" direction in B, and `e_ψ = wrap(ψ_src − ψ̂) R̂ᵀ e3` the yaw error from the
/// attitude source (held between its samples),
///
/// `e = v × v̂ + e_ψ`, `b̂ ← b̂ − k_i e dt`, `ω̂ = ω_m − b̂`, `q̂ ← q̂ ⊗ exp((ω̂ + k_p e) dt)`.
///
/// Linearised about level hover the tilt error obeys `δθ̇ = −k_p δθ + n_g − k_p n_a/g`
/// (with `k_i = 0`): it converges at rate `k_p` (1/s) and, with white gyro noise of
/// density `σ_g` and accelerometer noise of density `σ_a`, its stationary variance per
/// axis is `σ_g²/(2 k_p) + k_p σ_a²/(2 g²)` (rad²). An accelerometer reading shorter than
/// 10⁻⁶ m/s² (free fall) gives no tilt correction.
#[derive(Debug, Clone)]
pub struct Mahony {
    /// Proportional gain `k_p`, 1/s.
    pub k_p: f64,
    /// Integral (gyro-bias) gain `k_i`, 1/s².
    pub k_i: f64,
    q: UnitQuaternion<f64>,
    bias: Vec3,
    yaw_ref: Option<f64>,
}

impl Mahony {
    /// A filter with gains `k_p` (1/s) and `k_i` (1/s²) starting at `q0`.
    pub fn new(k_p: f64, k_i: f64, q0: UnitQuaternion<f64>) -> Self {
        Mahony {
            k_p,
            k_i,
            q: q0,
            bias: Vec3::zeros(),
            yaw_ref: None,
        }
    }

    /// The gyro-bias estimate `b̂`, rad/s (B).
    pub fn bias(&self) -> Vec3 {
        self.bias
    }
}

/// `a` wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r - two_pi
    } else {
        r
    }
}

impl AttitudeEstimator for Mahony {
    fn reset(&mut self, q0: UnitQuaternion<f64>) {
        self.q = q0;
        self.bias = Vec3::zeros();
        self.yaw_ref = None;
    }

    fn update(
        &mut self,
        dt: f64,
        gyro: &Vec3,
        accel: &Vec3,
        reference: Option<&UnitQuaternion<f64>>,
    ) -> AttitudeEstimate {
        if let Some(r) = reference {
            self.yaw_ref = Some(euler_from_quat(r.quaternion()).z);
        }
        let up_b = self.q.inverse_transform_vector(&Vec3::z());
        let mut e = Vec3::zeros();
        let n = accel.norm();
        if n > 1e-6 && n.is_finite() {
            e += (accel / n).cross(&up_b);
        }
        if let Some(psi) = self.yaw_ref {
            let psi_hat = euler_from_quat(self.q.quaternion()).z;
            e += wrap(psi - psi_hat) * up_b;
        }
        self.bias -= self.k_i * e * dt;
        let omega = gyro - self.bias;
        let corrected = omega + self.k_p * e;
        self.q *= UnitQuaternion::from_scaled_axis(corrected * dt);
        self.q.renormalize();
        AttitudeEstimate { q: self.q, omega }
    }
}
