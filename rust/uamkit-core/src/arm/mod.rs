//! The robot arm (SPEC §2): a Craig (modified) Denavit–Hartenberg chain mounted under
//! the body, with point masses at the segment midpoints and the payload at the last
//! frame's origin. Kinematics are relative to the body frame B, expressed in B axes.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::control::ArmControllerConfig;
use crate::math::{rot_x, Mat3, Vec3};
use crate::trajectory::check_finite;
use crate::{Error, Result};

pub mod actuation;
pub mod drive;
pub mod frames;
mod joints;
#[cfg(test)]
pub(crate) mod reference_tests;
mod trig;

pub use actuation::{Actuation, DriveConfig, PerJoint};
pub use joints::{Interpolation, JointState, JointTrajectory, JointTrajectoryConfig};

/// Largest number of DH rows (frames) supported (static sizes, no allocation per step).
pub const MAX_FRAMES: usize = 8;
/// Largest number of actuated joints.
pub const MAX_JOINTS: usize = MAX_FRAMES;
/// Largest number of point masses (segments plus the payload).
pub const MAX_MASSES: usize = MAX_FRAMES;

/// One row of a modified-DH table: `T_{j-1,j} = RotX(α_{j-1}) TransX(a_{j-1}) RotZ(θ_j) TransZ(d_j)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DhRow {
    /// `α_{j-1}`, rad.
    pub alpha: f64,
    /// `a_{j-1}`, m.
    pub a: f64,
    /// `d_j`, m.
    #[cfg_attr(feature = "serde", serde(default))]
    pub d: f64,
    /// Constant offset added to `θ_j`, rad (the whole `θ_j` for a fixed row).
    #[cfg_attr(feature = "serde", serde(default))]
    pub theta: f64,
    /// Whether `θ_j` is an actuated joint (driven by the joint trajectory).
    #[cfg_attr(feature = "serde", serde(default = "yes"))]
    pub joint: bool,
}

#[cfg(feature = "serde")]
fn yes() -> bool {
    true
}

/// Mount of the arm's base frame 0 in the body frame B.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Mount {
    /// Translation of frame 0's origin, m (B).
    pub translation: [f64; 3],
    /// Rotation as ZYX Euler angles `[roll, pitch, yaw]`, rad.
    pub rpy: [f64; 3],
}

/// The arm, as data (TOML `[arm]`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ArmConfig {
    /// DH table (paper Table 1 by default).
    #[cfg_attr(feature = "serde", serde(default = "ArmConfig::table1"))]
    pub dh: Vec<DhRow>,
    /// Mount of frame 0 in B.
    #[cfg_attr(feature = "serde", serde(default = "ArmConfig::paper_mount"))]
    pub mount: Mount,
    /// Point masses at the midpoints of the segments `o1–o2, o2–o3, …`, kg.
    #[cfg_attr(feature = "serde", serde(default = "ArmConfig::paper_masses"))]
    pub link_masses: Vec<f64>,
    /// Joint trajectory.
    #[cfg_attr(feature = "serde", serde(default))]
    pub joints: JointTrajectoryConfig,
    /// How the joints move (SPEC §11): `"prescribed"` (default: they follow `joints`
    /// exactly, SPEC §2) or `"torque"` (servos driven by the arm controller, with `joints`
    /// as its reference).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Actuation::is_prescribed")
    )]
    pub actuation: Actuation,
    /// Rotational inertia of each link mass (SPEC §11): one `[Ixx, Iyy, Izz]` per link
    /// mass, kg·m², diagonal in the link's DH frame (entry `i` in frame `i`), about the
    /// point mass; empty (the default): none. Used with `actuation = "torque"`.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub link_inertias: Vec<[f64; 3]>,
    /// The joint drives (SPEC §11), used with `actuation = "torque"`.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "DriveConfig::is_default")
    )]
    pub drive: DriveConfig,
    /// The arm controller and its gains (SPEC §11), used with `actuation = "torque"`:
    /// `joint-pd` (default) or `computed-torque`.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "ArmControllerConfig::is_default")
    )]
    pub controller: ArmControllerConfig,
}

impl Default for ArmConfig {
    fn default() -> Self {
        ArmConfig {
            dh: Self::table1(),
            mount: Self::paper_mount(),
            link_masses: Self::paper_masses(),
            joints: JointTrajectoryConfig::Paper,
            actuation: Actuation::Prescribed,
            link_inertias: Vec::new(),
            drive: DriveConfig::default(),
            controller: ArmControllerConfig::default(),
        }
    }
}

impl ArmConfig {
    /// Paper Table 1.
    pub fn table1() -> Vec<DhRow> {
        let row = |alpha, a, joint| DhRow {
            alpha,
            a,
            d: 0.0,
            theta: 0.0,
            joint,
        };
        vec![
            row(0.0, 0.03, true),
            row(-std::f64::consts::FRAC_PI_2, 0.06, true),
            row(0.0, 0.08, true),
            row(0.0, 0.03, false),
        ]
    }

    /// SPEC §2 mount: 0.05 m below O, `RotX(π)`.
    pub fn paper_mount() -> Mount {
        Mount {
            translation: [0.0, 0.0, -0.05],
            rpy: [std::f64::consts::PI, 0.0, 0.0],
        }
    }

    /// SPEC §2 link masses, kg.
    pub fn paper_masses() -> Vec<f64> {
        vec![0.05, 0.08, 0.09]
    }

    /// Number of actuated joints.
    pub fn joint_count(&self) -> usize {
        self.dh.iter().filter(|r| r.joint).count()
    }

    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        crate::checks::note("arm");
        if self.dh.is_empty() || self.dh.len() > MAX_FRAMES {
            return Err(Error::invalid(
                format!("{field}.dh"),
                format!("{} rows", self.dh.len()),
                format!("1 to {MAX_FRAMES} rows"),
            ));
        }
        for (j, r) in self.dh.iter().enumerate() {
            for (name, v) in [
                ("alpha", r.alpha),
                ("a", r.a),
                ("d", r.d),
                ("theta", r.theta),
            ] {
                check_finite(&format!("{field}.dh[{j}].{name}"), v)?;
            }
        }
        for i in 0..3 {
            check_finite(
                &format!("{field}.mount.translation[{i}]"),
                self.mount.translation[i],
            )?;
            check_finite(&format!("{field}.mount.rpy[{i}]"), self.mount.rpy[i])?;
        }
        let segments = self.dh.len() - 1;
        if self.link_masses.len() != segments {
            return Err(Error::invalid(
                format!("{field}.link_masses"),
                format!("{} masses", self.link_masses.len()),
                format!("{segments} masses, one per segment between consecutive DH frames"),
            ));
        }
        for (i, m) in self.link_masses.iter().enumerate() {
            if !(m.is_finite() && *m >= 0.0) {
                return Err(Error::invalid(
                    format!("{field}.link_masses[{i}]"),
                    m,
                    "a finite mass >= 0 kg",
                ));
            }
        }
        self.joints
            .validate(&format!("{field}.joints"), self.joint_count())?;
        actuation::check_link_inertias(
            &format!("{field}.link_inertias"),
            &self.link_inertias,
            segments,
        )?;
        self.drive
            .drives(&format!("{field}.drive"), self.joint_count())?;
        self.controller.validate(&format!("{field}.controller"))
    }
}

/// Positions, velocities and accelerations of every point mass relative to B (B axes),
/// and the frame origins, at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmKinematics {
    /// Number of frames (DH rows).
    pub frames: usize,
    /// Origins `o_1 … o_n` of the DH frames, m (B).
    pub origins: [Vec3; MAX_FRAMES],
    /// Number of point masses (`frames - 1` segments, then the payload slot at `o_n`).
    pub masses: usize,
    /// `ρ_i`, m (B).
    pub rho: [Vec3; MAX_MASSES],
    /// `ρ̇_i`, m/s (B axes, derivative relative to B).
    pub rho_dot: [Vec3; MAX_MASSES],
    /// `ρ̈_i`, m/s² (relative to B).
    pub rho_ddot: [Vec3; MAX_MASSES],
}

impl ArmKinematics {
    /// No frame and no mass, every vector zero (a buffer for
    /// [`ArmModel::kinematics_into`]).
    #[inline]
    pub fn zeroed() -> Self {
        ArmKinematics {
            frames: 0,
            origins: [Vec3::zeros(); MAX_FRAMES],
            masses: 0,
            rho: [Vec3::zeros(); MAX_MASSES],
            rho_dot: [Vec3::zeros(); MAX_MASSES],
            rho_ddot: [Vec3::zeros(); MAX_MASSES],
        }
    }
}

/// Per-row constants of the recursion.
#[derive(Debug, Clone, Copy)]
struct RowConst {
    /// `(cos α, sin α)`, or `None` when `α = 0` (the columns then pass unchanged).
    alpha_cs: Option<(f64, f64)>,
    /// Origin offset `a x̂ + d RotX(α) ẑ` in frame j-1.
    offset: Vec3,
    /// Whether the offset is along x only (`d = 0`).
    offset_x_only: bool,
    /// `(sin θ, cos θ)` of a fixed row.
    fixed_theta: Option<(f64, f64)>,
}

/// The arm's geometry, evaluated by forward recursion (SPEC §2).
#[derive(Debug, Clone)]
pub struct ArmModel {
    dh: Vec<DhRow>,
    /// Per row, precomputed: `RotX(α)`, the origin offset `a x̂ + d RotX(α) ẑ`, and for a
    /// fixed row the whole constant rotation `RotX(α) RotZ(θ)`.
    rows: Vec<RowConst>,
    mount_r: Mat3,
    mount_p: Vec3,
    link_masses: Vec<f64>,
    joints: JointTrajectory,
}

impl ArmModel {
    /// Builds the arm from its configuration (validates first).
    pub fn new(cfg: &ArmConfig) -> Result<Self> {
        cfg.validate("arm")?;
        Self::from_validated(cfg)
    }

    /// [`ArmModel::new`] of a configuration already validated (a run validates its
    /// scenario once).
    pub(crate) fn from_validated(cfg: &ArmConfig) -> Result<Self> {
        let [r, p, y] = cfg.mount.rpy;
        let mount_r = crate::math::quat_from_euler(&Vec3::new(r, p, y))
            .to_rotation_matrix()
            .into_inner();
        let rows = cfg
            .dh
            .iter()
            .map(|row| {
                let rx = rot_x(row.alpha);
                let offset = Vec3::new(row.a, 0.0, 0.0) + rx * Vec3::new(0.0, 0.0, row.d);
                RowConst {
                    alpha_cs: (row.alpha != 0.0).then(|| (row.alpha.cos(), row.alpha.sin())),
                    offset,
                    offset_x_only: offset.y == 0.0 && offset.z == 0.0,
                    fixed_theta: (!row.joint).then(|| row.theta.sin_cos()),
                }
            })
            .collect();
        Ok(ArmModel {
            rows,
            dh: cfg.dh.clone(),
            mount_r,
            mount_p: Vec3::from(cfg.mount.translation),
            link_masses: cfg.link_masses.clone(),
            joints: cfg.joints.build()?,
        })
    }

    /// Link point masses, kg (one per segment).
    pub fn link_masses(&self) -> &[f64] {
        &self.link_masses
    }

    /// Origin of the base frame 0 in B, m (the mount point).
    pub fn mount_point(&self) -> Vec3 {
        self.mount_p
    }

    /// The joint trajectory.
    pub fn joint_trajectory(&self) -> &JointTrajectory {
        &self.joints
    }

    /// Kinematics at time `t` (s), with the joint state from the joint trajectory.
    pub fn kinematics(&self, t: f64) -> ArmKinematics {
        self.kinematics_at(&self.joints.eval(t))
    }

    /// Kinematics for a given joint state (forward recursion, SPEC §2).
    pub fn kinematics_at(&self, js: &JointState) -> ArmKinematics {
        let mut k = ArmKinematics::zeroed();
        self.kinematics_into(js, &mut k);
        k
    }

    /// Kinematics at time `t` (s) written into `k` (no allocation, no zeroing; only the
    /// first `frames`/`masses` entries are meaningful).
    pub fn kinematics_at_time_into(&self, t: f64, k: &mut ArmKinematics) {
        self.kinematics_into(&self.joints.eval(t), k);
    }

    /// Kinematics for a joint state written into `k` (see [`ArmModel::kinematics_at`]).
    pub fn kinematics_into(&self, js: &JointState, k: &mut ArmKinematics) {
        self.kinematics_walk(js, k, |_| {});
    }

    /// [`ArmModel::kinematics_into`], calling `visit` with each frame's rotation and
    /// rates as the recursion passes it (how [`ArmModel::frames_into`] gets them without
    /// a second recursion).
    #[inline(always)]
    pub(crate) fn kinematics_walk<F: FnMut(&frames::FrameVisit)>(
        &self,
        js: &JointState,
        k: &mut ArmKinematics,
        mut visit: F,
    ) {
        let n = self.dh.len();
        k.frames = n;
        k.masses = n;
        // Frame velocities/accelerations go into rho_dot/rho_ddot first and are turned
        // into segment midpoints in place below.
        // Frame j-1 (start: frame 0 = mount, fixed in B); its rotation as three columns.
        let (mut cx, mut cy, mut cz) = (
            self.mount_r.column(0).into_owned(),
            self.mount_r.column(1).into_owned(),
            self.mount_r.column(2).into_owned(),
        );
        let mut o = self.mount_p;
        let mut v = Vec3::zeros();
        let mut a = Vec3::zeros();
        let mut w = Vec3::zeros();
        let mut wd = Vec3::zeros();
        let mut ji = 0;
        for (j, (row, c)) in self.dh.iter().zip(&self.rows).enumerate() {
            // Origin of frame j: o_{j-1} + R_{j-1} (a x̂ + d RotX(α) ẑ).
            let r_local = if c.offset_x_only {
                c.offset.x * cx
            } else {
                c.offset.x * cx + c.offset.y * cy + c.offset.z * cz
            };
            let o_new = o + r_local;
            let wr = w.cross(&r_local);
            let v_new = v + wr;
            let a_new = a + wd.cross(&r_local) + w.cross(&wr);
            // R_j = R_{j-1} RotX(α) RotZ(θ), applied column-wise.
            if let Some((ca, sa)) = c.alpha_cs {
                (cy, cz) = (ca * cy + sa * cz, ca * cz - sa * cy);
            }
            let joint = c.fixed_theta.is_none().then_some(ji);
            let ((st, ct), thd, thdd) = match c.fixed_theta {
                Some(cs) => (cs, 0.0, 0.0),
                None => {
                    let out = (trig::sin_cos(row.theta + js.q[ji]), js.qd[ji], js.qdd[ji]);
                    ji += 1;
                    out
                }
            };
            (cx, cy) = (ct * cx + st * cy, ct * cy - st * cx);
            let z = cz;
            let w_new = w + thd * z;
            wd = wd + thdd * z + w.cross(&(thd * z));
            w = w_new;
            o = o_new;
            v = v_new;
            a = a_new;
            k.origins[j] = o;
            k.rho_dot[j] = v;
            k.rho_ddot[j] = a;
            visit(&frames::FrameVisit {
                frame: j,
                joint,
                moved_by: ji,
                columns: [cx, cy, cz],
                omega: w,
                omega_dot: wd,
                origin: o,
            });
        }
        // Ascending, so that entry i + 1 still holds the frame value when entry i is set.
        for i in 0..n - 1 {
            k.rho[i] = 0.5 * (k.origins[i] + k.origins[i + 1]);
            k.rho_dot[i] = 0.5 * (k.rho_dot[i] + k.rho_dot[i + 1]);
            k.rho_ddot[i] = 0.5 * (k.rho_ddot[i] + k.rho_ddot[i + 1]);
        }
        // Payload slot at the last origin (its velocity/acceleration are already there).
        k.rho[n - 1] = k.origins[n - 1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_arm() -> ArmModel {
        ArmModel::new(&ArmConfig::default()).unwrap()
    }

    #[test]
    fn tip_by_hand_at_zero_angles() {
        // θ = 0: frame 0 at (0,0,-0.05) with RotX(π): x0 = x_B, y0 = -y_B, z0 = -z_B.
        // o1 = o0 + 0.03 x0; frame 2: RotX(-π/2) then the chain lies along x0.
        let arm = ArmModel::new(&ArmConfig {
            joints: JointTrajectoryConfig::Fixed {
                angles: vec![0.0, 0.0, 0.0],
            },
            ..Default::default()
        })
        .unwrap();
        let k = arm.kinematics(0.0);
        let tip = k.origins[3];
        assert!(
            (tip - Vec3::new(0.03 + 0.06 + 0.08 + 0.03, 0.0, -0.05)).norm() < 1e-15,
            "{tip:?}"
        );
    }

    #[test]
    fn tip_by_hand_bent() {
        // θ1 = π/2 turns x1 to y0 = -y_B; θ2 = π/2 about z2 (= RotX(-π/2) z1 = y1 ... ).
        let arm = ArmModel::new(&ArmConfig {
            joints: JointTrajectoryConfig::Fixed {
                angles: vec![std::f64::consts::FRAC_PI_2, 0.0, 0.0],
            },
            ..Default::default()
        })
        .unwrap();
        let k = arm.kinematics(0.0);
        // o1 = (0.03, 0, -0.05); then 0.06 + 0.08 + 0.03 along x1 = R0 RotZ(π/2) x̂ = R0 ŷ = -y_B.
        let tip = k.origins[3];
        assert!(
            (tip - Vec3::new(0.03, -0.17, -0.05)).norm() < 1e-15,
            "{tip:?}"
        );
        // θ2 = π/2 (θ1 = 0): x2 = R1 RotX(-π/2) RotZ(π/2) x̂ = R0 RotX(-π/2) ŷ = R0 (-ẑ) = +z_B.
        let arm = ArmModel::new(&ArmConfig {
            joints: JointTrajectoryConfig::Fixed {
                angles: vec![0.0, std::f64::consts::FRAC_PI_2, 0.0],
            },
            ..Default::default()
        })
        .unwrap();
        let tip = arm.kinematics(0.0).origins[3];
        assert!(
            (tip - Vec3::new(0.09, 0.0, -0.05 + 0.11)).norm() < 1e-15,
            "{tip:?}"
        );
    }

    #[test]
    fn finite_differences_match_velocities_and_accelerations() {
        let arm = paper_arm();
        let h = 1e-5;
        for &t in &[0.0, 7.3, 25.0, 41.9] {
            let (a, b, c) = (
                arm.kinematics(t - h),
                arm.kinematics(t),
                arm.kinematics(t + h),
            );
            for i in 0..b.masses {
                let v = (c.rho[i] - a.rho[i]) / (2.0 * h);
                let acc = (c.rho_dot[i] - a.rho_dot[i]) / (2.0 * h);
                let acc2 = (c.rho[i] - 2.0 * b.rho[i] + a.rho[i]) / (h * h);
                assert!((v - b.rho_dot[i]).norm() < 1e-9, "v mass {i} t {t}");
                assert!((acc - b.rho_ddot[i]).norm() < 1e-9, "a mass {i} t {t}");
                assert!((acc2 - b.rho_ddot[i]).norm() < 1e-4, "a2 mass {i} t {t}");
            }
        }
    }
}
