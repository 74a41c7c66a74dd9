//! Small geometric helpers: skew matrices, quaternions, ZYX Euler angles (SPEC §1), and
//! the scalar functions the controllers use: `libm`'s without the `std` feature (the
//! crate is `no_std`, so `f64::sin` and friends are not available), the platform's
//! (`f64::sin`, …) with it, so that `uamkit-core`, which enables `std`, computes exactly
//! what it computed before the controllers moved here.
//!
//! Frames: rotations and quaternions map the body frame B to the world frame W; angles
//! are in rad.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// 3-vector of `f64`.
pub type Vec3 = Vector3<f64>;
/// 3×3 matrix of `f64`.
pub type Mat3 = Matrix3<f64>;

/// `π` as `f64`.
pub const PI: f64 = core::f64::consts::PI;

/// `(sin a, cos a)` of an angle `a` in rad.
#[inline]
pub fn sin_cos(a: f64) -> (f64, f64) {
    #[cfg(feature = "std")]
    return a.sin_cos();
    #[cfg(not(feature = "std"))]
    (libm::sin(a), libm::cos(a))
}

/// Four-quadrant arctangent of `y / x`, rad in `[-π, π]`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    #[cfg(feature = "std")]
    return y.atan2(x);
    #[cfg(not(feature = "std"))]
    libm::atan2(y, x)
}

/// Arcsine, rad in `[-π/2, π/2]` (NaN outside `[-1, 1]`).
#[inline]
pub fn asin(x: f64) -> f64 {
    #[cfg(feature = "std")]
    return x.asin();
    #[cfg(not(feature = "std"))]
    libm::asin(x)
}

/// Tangent of an angle in rad.
#[inline]
pub fn tan(a: f64) -> f64 {
    #[cfg(feature = "std")]
    return a.tan();
    #[cfg(not(feature = "std"))]
    libm::tan(a)
}

/// `e^x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    #[cfg(feature = "std")]
    return x.exp();
    #[cfg(not(feature = "std"))]
    libm::exp(x)
}

/// Square root (NaN for negative input).
#[inline]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    return x.sqrt();
    #[cfg(not(feature = "std"))]
    libm::sqrt(x)
}

/// `sqrt(x² + y²)` without undue overflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    #[cfg(feature = "std")]
    return x.hypot(y);
    #[cfg(not(feature = "std"))]
    libm::hypot(x, y)
}

/// `|x|`.
#[inline]
pub fn abs(x: f64) -> f64 {
    #[cfg(feature = "std")]
    return x.abs();
    #[cfg(not(feature = "std"))]
    libm::fabs(x)
}

/// The least non-negative remainder of `a / b` for `b > 0` (as `f64::rem_euclid`).
#[inline]
pub fn rem_euclid(a: f64, b: f64) -> f64 {
    let r = a % b;
    if r < 0.0 {
        r + abs(b)
    } else {
        r
    }
}

/// Skew-symmetric matrix `S(v)` with `S(v) w = v × w`.
#[inline]
pub fn skew(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// ZYX Euler angles `[φ, θ, ψ]` (rad) of a unit quaternion `[w, x, y, z]`, exactly as
/// SPEC §1 writes them (`θ` from a clamped `asin`).
#[inline]
pub fn euler_from_quat(q: &Quaternion<f64>) -> Vec3 {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let phi = atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    let theta = asin((2.0 * (w * y - z * x)).clamp(-1.0, 1.0));
    let psi = atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
    Vec3::new(phi, theta, psi)
}

/// Unit quaternion of ZYX Euler angles `[φ, θ, ψ]` (rad): `R = Rz(ψ) Ry(θ) Rx(φ)`.
#[inline]
pub fn quat_from_euler(e: &Vec3) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(e.x, e.y, e.z)
}

/// Rotation about x by `a` rad.
#[inline]
pub fn rot_x(a: f64) -> Mat3 {
    let (s, c) = sin_cos(a);
    Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about z by `a` rad.
#[inline]
pub fn rot_z(a: f64) -> Mat3 {
    let (s, c) = sin_cos(a);
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// ZYX Euler angles `[φ, θ, ψ]` (rad) of a rotation matrix `R = Rz(ψ) Ry(θ) Rx(φ)`; the
/// same branch as [`euler_from_quat`].
#[inline]
pub fn euler_from_matrix(r: &Mat3) -> Vec3 {
    Vec3::new(
        atan2(r[(2, 1)], r[(2, 2)]),
        asin((-r[(2, 0)]).clamp(-1.0, 1.0)),
        atan2(r[(1, 0)], r[(0, 0)]),
    )
}

/// `Ψ(ψ)` of SPEC §5a, so that `R e3 = Ψ Θ` (`ψ` in rad).
#[inline]
pub(crate) fn psi_matrix(psi: f64) -> Mat3 {
    let (s, c) = sin_cos(psi);
    Mat3::new(c, s, 0.0, s, -c, 0.0, 0.0, 0.0, 1.0)
}

/// Body rates `Ω` (rad/s, B) of a frame whose ZYX Euler angles `Φ = [φ, θ, ψ]` (rad)
/// change at `Φ̇` (rad/s): `p = φ̇ - sθ ψ̇`, `q = cφ θ̇ + sφ cθ ψ̇`, `r = -sφ θ̇ + cφ cθ ψ̇`.
#[inline]
pub fn euler_rate_to_body(euler: &Vec3, rate: &Vec3) -> Vec3 {
    let (sp, cp) = sin_cos(euler.x);
    let (st, ct) = sin_cos(euler.y);
    Vec3::new(
        rate.x - st * rate.z,
        cp * rate.y + sp * ct * rate.z,
        -sp * rate.y + cp * ct * rate.z,
    )
}

/// `a` (rad) wrapped into `(-π, π]`.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let w = rem_euclid(a + PI, 2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        let e = Vec3::new(0.3, -0.4, 1.2);
        let q = quat_from_euler(&e);
        let back = euler_from_quat(q.quaternion());
        assert!((back - e).norm() < 1e-12);
        // R = Rz Ry Rx
        let r = q.to_rotation_matrix().into_inner();
        let manual = rot_z(e.z)
            * nalgebra::Rotation3::from_axis_angle(&Vec3::y_axis(), e.y).into_inner()
            * rot_x(e.x);
        assert!((r - manual).norm() < 1e-12);
        assert!((euler_from_matrix(&r) - e).norm() < 1e-12);
    }

    #[test]
    fn skew_is_cross() {
        let a = Vec3::new(1.0, -2.0, 0.5);
        let b = Vec3::new(0.3, 0.7, -1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }

    #[test]
    fn euler_rate_map_matches_finite_difference() {
        // Ω = vee(Rᵀ Ṙ) by central differences of R(Φ(t)), Φ(t) = Φ0 + t Φ̇.
        let e0 = Vec3::new(0.3, -0.4, 1.1);
        let de = Vec3::new(0.7, -0.2, 0.5);
        let h = 1e-6;
        let r = |t: f64| {
            quat_from_euler(&(e0 + de * t))
                .to_rotation_matrix()
                .into_inner()
        };
        let rdot = (r(h) - r(-h)) / (2.0 * h);
        let w = r(0.0).transpose() * rdot;
        let fd = Vec3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        assert!((euler_rate_to_body(&e0, &de) - fd).norm() < 1e-8);
    }

    #[test]
    fn wrap_and_rem_euclid() {
        assert!((wrap_angle(3.5) - (3.5 - 2.0 * PI)).abs() < 1e-15);
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(-0.2) + 0.2).abs() < 1e-15);
        for (a, b) in [
            (7.5, 2.0),
            (-7.5, 2.0),
            (-0.0, 3.0),
            (-6.0, 3.0),
            (1e-3, 7.0),
        ] {
            assert_eq!(rem_euclid(a, b), f64::rem_euclid(a, b), "{a} {b}");
        }
    }

    #[test]
    fn libm_agrees_with_std() {
        for k in -40..40 {
            let x = 0.173 * k as f64;
            assert!((sin_cos(x).0 - x.sin()).abs() < 1e-15);
            assert!((sin_cos(x).1 - x.cos()).abs() < 1e-15);
            assert!((exp(x * 0.1) - (x * 0.1).exp()).abs() < 1e-14 * (x * 0.1).exp());
            assert!((atan2(x, 0.7) - x.atan2(0.7)).abs() < 1e-15);
        }
    }
}
