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

    /// One update over `dt` s with the samples delivered this step. Returns the estimate
    /// after the update.
    fn update(&mut self, dt: f64, input: &EstimatorInput) -> AttitudeEstimate;
}

/// What an [`AttitudeEstimator`] reads at one update: the samples delivered this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorInput {
    /// The gyro, rad/s (B).
    pub gyro: Vec3,
    /// The accelerometer's specific force, m/s² (B).
    pub accel: Vec3,
    /// An attitude sample of the attitude source (B to W), when a new one was delivered
    /// this step (the Mahony filter takes only its yaw).
    pub attitude: Option<UnitQuaternion<f64>>,
}

impl EstimatorInput {
    /// The input of the gyro `gyro` (rad/s, B), the specific force `accel` (m/s², B) and
    /// the attitude sample `attitude` (if any).
    pub const fn new(gyro: Vec3, accel: Vec3, attitude: Option<UnitQuaternion<f64>>) -> Self {
        EstimatorInput {
            gyro,
            accel,
            attitude,
        }
    }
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

    fn update(&mut self, dt: f64, input: &EstimatorInput) -> AttitudeEstimate {
        let (gyro, accel) = (&input.gyro, &input.accel);
        if let Some(r) = &input.attitude {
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn angles_wrap_into_the_half_open_interval() {
        assert_eq!(wrap(0.0), 0.0);
        assert_eq!(wrap(0.5), 0.5);
        assert_eq!(wrap(-0.5), -0.5);
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
        assert!((wrap(1.5 * PI) + 0.5 * PI).abs() < 1e-15);
        assert!((wrap(-1.5 * PI) - 0.5 * PI).abs() < 1e-15);
        assert!((wrap(6.0) - (6.0 - 2.0 * PI)).abs() < 1e-15);
        assert!((wrap(2.0 * PI + 0.25) - 0.25).abs() < 1e-15);
        assert!((wrap(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-15);
    }

    #[test]
    fn the_yaw_turns_the_short_way_to_the_source() {
        // Level, gyro silent: only the yaw error acts, and it turns the estimate the short
        // way (across ±π when that is shorter) at the rate k_p.
        let g = 9.81 * Vec3::z();
        for (from, to) in [(0.0, 0.3), (0.3, 0.0), (-3.0, 3.0), (3.0, -3.0)] {
            let src = UnitQuaternion::from_euler_angles(0.0, 0.0, to);
            let mut m = Mahony::new(2.0, 0.0, UnitQuaternion::from_euler_angles(0.0, 0.0, from));
            let gap = |q: &UnitQuaternion<f64>| wrap(to - euler_from_quat(q.quaternion()).z);
            let mut prev = gap(&UnitQuaternion::from_euler_angles(0.0, 0.0, from));
            for _ in 0..100 {
                let e = m.update(0.001, &EstimatorInput::new(Vec3::zeros(), g, Some(src)));
                let now = gap(&e.q);
                assert!(now.abs() < prev.abs() && now * prev > 0.0, "{from} -> {to}");
                prev = now;
            }
            // 0.1 s at k_p = 2 /s: the gap shrinks by e^{-0.2}.
            let start = wrap(to - from);
            assert!(
                (prev / start - (-0.2f64).exp()).abs() < 1e-3,
                "{prev} of {start}"
            );
        }
    }

    #[test]
    fn the_bias_estimate_integrates_the_error_against_it() {
        // A constant gyro bias b with k_p = 0: the estimate drifts by b, the error then
        // grows against the drift and b̂ follows it with the sign that cancels it.
        let g = 9.81 * Vec3::z();
        let b = Vec3::new(0.02, 0.0, 0.0);
        let mut m = Mahony::new(0.0, 1.0, UnitQuaternion::identity());
        let mut first = None;
        for _ in 0..200 {
            let e = m.update(0.001, &EstimatorInput::new(b, g, None));
            first.get_or_insert(e.omega);
        }
        // The first step had no error yet: ω̂ = ω_m.
        assert_eq!(first.unwrap(), b);
        assert!(m.bias().x > 0.0, "{:?}", m.bias());
    }
}
