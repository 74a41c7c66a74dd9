//! Per-frame orientations, angular velocities and Jacobians of the arm (SPEC §11): what
//! the floating-base equations of motion need beyond the point-mass kinematics of SPEC §2.
//!
//! Everything is relative to the body frame B and expressed in B axes. Indices follow
//! [`ArmKinematics`]: frame `j` (0-based) is the frame DH row `j` places (frame `j + 1` in
//! SPEC §2's 1-based numbering), with origin `origins[j]`. Point mass `i` — the midpoint
//! of the segment `origins[i]`–`origins[i + 1]`, or the payload slot at the last origin —
//! is rigidly attached to frame `i`: both ends of segment `i` are fixed in frame `i`
//! (`origins[i]` lies on frame `i`'s own joint axis, `origins[i + 1]` is offset from it by
//! constants of row `i + 1`), and the payload slot lies on the last frame's axis.

use super::{ArmKinematics, ArmModel, JointState, MAX_FRAMES, MAX_JOINTS, MAX_MASSES};
use crate::math::{Mat3, Vec3};

/// Frames, axes and Jacobians of the arm at one joint state (B axes, relative to B).
///
/// Only the first `frames` frames, `joints` joints and `kin.masses` masses are meaningful;
/// [`ArmModel::frames_into`] overwrites them without zeroing the rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmFrames {
    /// Number of frames (DH rows).
    pub frames: usize,
    /// Number of actuated joints.
    pub joints: usize,
    /// Point-mass positions, velocities and accelerations (m, m/s, m/s²; the
    /// accelerations with the joint accelerations of the joint state given).
    pub kin: ArmKinematics,
    /// Rotation of frame `j` relative to B: its x, y, z axes as columns (B axes).
    pub rot: [Mat3; MAX_FRAMES],
    /// Angular velocity of frame `j` relative to B, rad/s (B axes): `Σ_{k moves j} θ̇_k z_k`.
    pub omega: [Vec3; MAX_FRAMES],
    /// Angular acceleration of frame `j` relative to B, rad/s² (derivative relative to B,
    /// B axes): `Σ_{k moves j} (θ̈_k z_k + ω_{k-1} × θ̇_k z_k)`.
    pub omega_dot: [Vec3; MAX_FRAMES],
    /// Number of joints among rows `0..=j`: the joints `0..moved_by[j]` move frame `j`
    /// (and point mass `j`).
    pub moved_by: [usize; MAX_FRAMES],
    /// DH row of joint `k`.
    pub joint_row: [usize; MAX_JOINTS],
    /// Axis `z` of joint `k` (the z axis of its frame), unit vector (B axes).
    pub axis: [Vec3; MAX_JOINTS],
    /// A point on joint `k`'s axis: its frame's origin, m (B).
    pub axis_point: [Vec3; MAX_JOINTS],
    /// Linear Jacobian of point mass `i`: `∂ρ̇_i / ∂θ̇_k = z_k × (ρ_i - o_k)` for
    /// `k < moved_by[i]`, zero otherwise (m/rad, B axes).
    pub jac: [[Vec3; MAX_JOINTS]; MAX_MASSES],
}

impl ArmFrames {
    /// All zero (a buffer for [`ArmModel::frames_into`]).
    pub fn zeroed() -> Self {
        ArmFrames {
            frames: 0,
            joints: 0,
            kin: ArmKinematics::zeroed(),
            rot: [Mat3::zeros(); MAX_FRAMES],
            omega: [Vec3::zeros(); MAX_FRAMES],
            omega_dot: [Vec3::zeros(); MAX_FRAMES],
            moved_by: [0; MAX_FRAMES],
            joint_row: [0; MAX_JOINTS],
            axis: [Vec3::zeros(); MAX_JOINTS],
            axis_point: [Vec3::zeros(); MAX_JOINTS],
            jac: [[Vec3::zeros(); MAX_JOINTS]; MAX_MASSES],
        }
    }

    /// Angular Jacobian column `k` of frame `j`: `z_k` if joint `k` moves frame `j`, else 0.
    #[inline]
    pub fn angular_jac(&self, j: usize, k: usize) -> Vec3 {
        if k < self.moved_by[j] {
            self.axis[k]
        } else {
            Vec3::zeros()
        }
    }
}

/// One frame as [`ArmModel::kinematics_walk`] passes it (B axes, relative to B).
pub(crate) struct FrameVisit {
    /// Frame index (DH row).
    pub frame: usize,
    /// The joint this row actuates, if any.
    pub joint: Option<usize>,
    /// Number of joints among rows `0..=frame`.
    pub moved_by: usize,
    /// The frame's x, y, z axes.
    pub columns: [Vec3; 3],
    /// Angular velocity relative to B, rad/s.
    pub omega: Vec3,
    /// Angular acceleration relative to B, rad/s² (at the joint state's `θ̈`).
    pub omega_dot: Vec3,
    /// The frame's origin, m.
    pub origin: Vec3,
}

impl ArmModel {
    /// Number of DH rows (frames).
    pub fn frame_count(&self) -> usize {
        self.dh.len()
    }

    /// Number of actuated joints.
    pub fn joint_count(&self) -> usize {
        self.dh.iter().filter(|r| r.joint).count()
    }

    /// Frames and Jacobians for the joint state `js` (see [`ArmFrames`]).
    pub fn frames(&self, js: &JointState) -> ArmFrames {
        let mut f = ArmFrames::zeroed();
        self.frames_into(js, &mut f);
        f
    }

    /// Frames and Jacobians for the joint state `js` written into `f` (no allocation).
    ///
    /// The point-mass kinematics come from [`ArmModel::kinematics_into`]; the rotations
    /// follow the same column recursion `R_j = R_{j-1} RotX(α) RotZ(θ_j)` from the mount.
    pub fn frames_into(&self, js: &JointState, f: &mut ArmFrames) {
        let mut ji = 0;
        let (rot, omega, omega_dot, moved_by) =
            (&mut f.rot, &mut f.omega, &mut f.omega_dot, &mut f.moved_by);
        let (joint_row, axis, axis_point) = (&mut f.joint_row, &mut f.axis, &mut f.axis_point);
        self.kinematics_walk(js, &mut f.kin, |v| {
            let j = v.frame;
            if let Some(k) = v.joint {
                joint_row[k] = j;
                axis[k] = v.columns[2];
                axis_point[k] = v.origin;
            }
            rot[j] = Mat3::from_columns(&v.columns);
            omega[j] = v.omega;
            omega_dot[j] = v.omega_dot;
            moved_by[j] = v.moved_by;
            ji = v.moved_by;
        });
        f.frames = self.dh.len();
        f.joints = ji;
        for i in 0..f.kin.masses {
            for k in 0..f.moved_by[i] {
                f.jac[i][k] = f.axis[k].cross(&(f.kin.rho[i] - f.axis_point[k]));
            }
            for k in f.moved_by[i]..ji {
                f.jac[i][k] = Vec3::zeros();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::arm::reference_tests::{joint_path, model_and_state, points};
    use crate::arm::{ArmConfig, DhRow};
    use crate::math::{quat_from_euler, rot_x, rot_z};

    /// Frame rotations by products of elementary rotations (independent of the column
    /// recursion): `R_j = R_mount Π RotX(α) RotZ(θ)`.
    fn reference_rotations(cfg: &ArmConfig, q: &[f64]) -> Vec<Mat3> {
        let [r, p, y] = cfg.mount.rpy;
        let mut rot = quat_from_euler(&Vec3::new(r, p, y))
            .to_rotation_matrix()
            .into_inner();
        let mut joint = q.iter();
        cfg.dh
            .iter()
            .map(|row: &DhRow| {
                let th = row.theta
                    + if row.joint {
                        *joint.next().unwrap()
                    } else {
                        0.0
                    };
                rot = rot * rot_x(row.alpha) * rot_z(th);
                rot
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Rotations equal the elementary products; the mass Jacobians equal central
        /// differences of the homogeneous-transform positions per joint; `J θ̇ = ρ̇`; the
        /// frames' relative angular velocities match the rotations' rates
        /// (`Ṙ Rᵀ = S(ω)`, by differences); the point-mass kinematics are
        /// [`ArmModel::kinematics_into`]'s, bit for bit.
        #[test]
        fn frames_match_the_references((cfg, arm, js) in model_and_state()) {
            let f = arm.frames(&js);
            prop_assert_eq!(f.kin, arm.kinematics_at(&js));
            prop_assert_eq!((f.frames, f.joints), (cfg.dh.len(), js.n));
            let q = &js.q[..js.n];
            let rots = reference_rotations(&cfg, q);
            for (j, r) in rots.iter().enumerate() {
                prop_assert!((f.rot[j] - r).norm() < 1e-13, "R_{} {} vs {}", j, f.rot[j], r);
            }
            // Jacobians by central differences of the reference positions.
            let h = 1e-3;
            for k in 0..js.n {
                let moved = |e: f64| {
                    let mut qe = q.to_vec();
                    qe[k] += e;
                    points(&cfg, &qe)
                };
                for i in 0..f.kin.masses {
                    let fd = d5(|e| moved(e)[i], h);
                    prop_assert!((f.jac[i][k] - fd).norm() < 1e-10 * (1.0 + fd.norm()),
                                 "J[{}][{}] {:?} vs {:?}", i, k, f.jac[i][k], fd);
                }
            }
            for i in 0..f.kin.masses {
                let v: Vec3 = (0..js.n).map(|k| f.jac[i][k] * js.qd[k]).sum();
                prop_assert!((v - f.kin.rho_dot[i]).norm() < 1e-12 * (1.0 + v.norm()));
            }
            // ω_j from the rotation's rate along the joint path, ω̇_j from ω's.
            // (A shorter step: the path's rates reach 16 rad/s.)
            let h = 1e-4;
            for j in 0..cfg.dh.len() {
                let rate = d5m(|s| reference_rotations(&cfg, &joint_path(&js, s))[j], h);
                let wm = rate * rots[j].transpose();
                let w = Vec3::new(wm[(2, 1)], wm[(0, 2)], wm[(1, 0)]);
                prop_assert!((w - f.omega[j]).norm() < 1e-9 * (1.0 + w.norm()),
                             "ω_{} {:?} vs {:?}", j, f.omega[j], w);
                let ang: Vec3 = (0..js.n).map(|k| f.angular_jac(j, k) * js.qd[k]).sum();
                prop_assert!((ang - f.omega[j]).norm() < 1e-12 * (1.0 + ang.norm()));
                let wd = d5(|s| arm.frames(&path_state(&js, s)).omega[j], h);
                prop_assert!((wd - f.omega_dot[j]).norm() < 1e-9 * (1.0 + wd.norm()),
                             "ω̇_{} {:?} vs {:?}", j, f.omega_dot[j], wd);
            }
        }
    }

    /// Five-point central difference at 0 of a vector function (error `O(h⁴)`).
    fn d5<F: Fn(f64) -> Vec3>(f: F, h: f64) -> Vec3 {
        (f(-2.0 * h) - 8.0 * f(-h) + 8.0 * f(h) - f(2.0 * h)) / (12.0 * h)
    }

    /// [`d5`] of a matrix function.
    fn d5m<F: Fn(f64) -> Mat3>(f: F, h: f64) -> Mat3 {
        (f(-2.0 * h) - 8.0 * f(-h) + 8.0 * f(h) - f(2.0 * h)) / (12.0 * h)
    }

    /// The joint state at `s` along the path `q + q̇ s + q̈ s²/2` (rates `q̇ + q̈ s`).
    fn path_state(js: &JointState, s: f64) -> JointState {
        let mut out = *js;
        for k in 0..js.n {
            out.q[k] = js.q[k] + js.qd[k] * s + 0.5 * js.qdd[k] * s * s;
            out.qd[k] = js.qd[k] + js.qdd[k] * s;
        }
        out
    }

    #[test]
    fn paper_arm_frames_by_hand() {
        // θ = 0: frame 0 = RotX(π) (z down); joint 1's axis is -z_B through o_1, joint 2's
        // (RotX(-π/2) after it) is y of frame 1 = -y_B... i.e. R0 RotX(-π/2) ẑ = R0 ŷ = -y_B.
        let arm = ArmModel::new(&ArmConfig::default()).unwrap();
        let js = JointState {
            n: 3,
            ..Default::default()
        };
        let f = arm.frames(&js);
        assert_eq!((f.frames, f.joints), (4, 3));
        assert_eq!(f.joint_row[..3], [0, 1, 2]);
        assert_eq!(f.moved_by[..4], [1, 2, 3, 3]);
        let close = |a: Vec3, b: Vec3| (a - b).norm() < 1e-15;
        assert!(close(f.axis[0], -Vec3::z()), "{:?}", f.axis[0]);
        assert!(close(f.axis[1], -Vec3::y()), "{:?}", f.axis[1]);
        assert!(close(f.axis[2], -Vec3::y()), "{:?}", f.axis[2]);
        assert!(close(f.axis_point[0], Vec3::new(0.03, 0.0, -0.05)));
        assert!(close(f.axis_point[1], Vec3::new(0.09, 0.0, -0.05)));
        // Joint 1 turns the whole arm about -z_B: the tip (0.2, 0, -0.05) moves along
        // -z × (0.17 x̂) = -0.17 ŷ per rad; joint 3 (at o_3 = 0.17 x̂) moves the tip
        // -ŷ × 0.03 x̂ = +0.03 ẑ per rad.
        assert!(
            close(f.jac[3][0], Vec3::new(0.0, -0.17, 0.0)),
            "{:?}",
            f.jac[3][0]
        );
        assert!(
            close(f.jac[3][2], Vec3::new(0.0, 0.0, 0.03)),
            "{:?}",
            f.jac[3][2]
        );
        // Mass 0 (segment o_1–o_2) is not moved by joints 2 and 3.
        assert_eq!(f.jac[0][1], Vec3::zeros());
        assert_eq!(f.jac[0][2], Vec3::zeros());
        assert_eq!(f.angular_jac(0, 1), Vec3::zeros());
    }
}
