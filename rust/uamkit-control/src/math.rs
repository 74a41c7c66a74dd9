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

/// Defines scalar functions of `f64` arguments: with `std` the platform's method on
/// the first argument (`y.atan2(x)`), without it the `libm` function of the same
/// arguments (`libm::atan2(y, x)`).
macro_rules! platform_fns {
    ($(
        $(#[$attr:meta])*
        fn $name:ident($first:ident $(, $arg:ident)*) = $method:ident | libm::$libm:ident;
    )*) => {$(
        $(#[$attr])*
        #[inline]
        pub fn $name($first: f64 $(, $arg: f64)*) -> f64 {
            #[cfg(feature = "std")]
            return $first.$method($($arg),*);
            #[cfg(not(feature = "std"))]
            libm::$libm($first $(, $arg)*)
        }
    )*};
}

platform_fns! {
    /// Four-quadrant arctangent of `y / x`, rad in `[-π, π]`.
    fn atan2(y, x) = atan2 | libm::atan2;
    /// Arcsine, rad in `[-π/2, π/2]` (NaN outside `[-1, 1]`).
    fn asin(x) = asin | libm::asin;
    /// Tangent of an angle in rad.
    fn tan(a) = tan | libm::tan;
    /// `e^x`.
    fn exp(x) = exp | libm::exp;
    /// Square root (NaN for negative input).
    fn sqrt(x) = sqrt | libm::sqrt;
    /// `sqrt(x² + y²)` without undue overflow.
    fn hypot(x, y) = hypot | libm::hypot;
    /// `|x|`.
    fn abs(x) = abs | libm::fabs;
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

/// Attitude decoupling (SPEC §5a): the magnitude `|a|` of the commanded specific force
/// `a` (m/s², W, gravity included) and the Euler angles `Φ_r = [φ_r, θ_r, ψ]` (rad) that
/// turn the thrust axis `R(Φ_r) e3` along `a` at the heading `ψ` (rad):
/// `Θ = Ψ(ψ) a / |a|`, `φ_r = asin(Θ_y)` (clamped), `θ_r = atan2(Θ_x, Θ_z)`.
#[inline]
pub(crate) fn decoupled_attitude(a: &Vec3, yaw: f64) -> (f64, Vec3) {
    let norm = a.norm();
    let theta_r = psi_matrix(yaw) * a / norm;
    let att = Vec3::new(
        asin(theta_r.y.clamp(-1.0, 1.0)),
        atan2(theta_r.x, theta_r.z),
        yaw,
    );
    (norm, att)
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
