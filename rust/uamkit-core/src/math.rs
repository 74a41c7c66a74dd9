//! Small geometric helpers: skew matrices, quaternions, ZYX Euler angles (SPEC §1).
//!
//! One implementation, shared with the controllers: this is
//! [`uamkit_control::math`] re-exported.

pub use uamkit_control::math::{
    euler_from_matrix, euler_from_quat, euler_rate_to_body, quat_from_euler, rot_x, rot_z, skew,
    wrap_angle, Mat3, Vec3,
};
