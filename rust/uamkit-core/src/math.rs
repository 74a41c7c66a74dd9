//! Small geometric helpers: skew matrices, quaternions, ZYX Euler angles (SPEC §1).

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// 3-vector of `f64`.
pub type Vec3 = Vector3<f64>;
/// 3×3 matrix of `f64`.
pub type Mat3 = Matrix3<f64>;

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
    let phi = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let theta = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let psi = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    Vec3::new(phi, theta, psi)
}

/// Unit quaternion of ZYX Euler angles `[φ, θ, ψ]`: `R = Rz(ψ) Ry(θ) Rx(φ)`.
#[inline]
pub fn quat_from_euler(e: &Vec3) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(e.x, e.y, e.z)
}

/// Rotation about x by `a` rad.
#[inline]
pub fn rot_x(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about z by `a` rad.
#[inline]
pub fn rot_z(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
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
    }

    #[test]
    fn skew_is_cross() {
        let a = Vec3::new(1.0, -2.0, 0.5);
        let b = Vec3::new(0.3, 0.7, -1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }
}
