//! The arm as the plant and the controller model describe it (SPEC §2, §11): the core's
//! [`ArmConfig`] from the parameters both tables share under the same names (DH table,
//! mount, link masses and inertias, armature, the joint trajectory), so that the
//! controller's nominal arm is the plant's arm whenever the two get the same parameters.

use uamkit_core::arm::actuation::Actuation;
use uamkit_core::arm::{
    ArmConfig, DhRow, DriveConfig, Interpolation, JointTrajectoryConfig, Mount, PerJoint,
};

use super::a3;
use crate::vars::Table;

pub use crate::vars::JOINTS;

/// The three values of the per-joint group `base` as the core's [`PerJoint`].
pub fn per_joint(t: &Table, values: &[f64], base: &str) -> PerJoint {
    PerJoint::Each(a3(values, t.vr(base)).to_vec())
}

/// The joint trajectory (`joint_trajectory`: 1 paper, 2 fixed `joint_angle`, 3 the first
/// `joint_sample_count` samples `joint_sample_t`, `joint_sample_angle_j`, interpolated
/// with `joint_interpolation`).
pub fn joint_trajectory(t: &Table, values: &[f64]) -> JointTrajectoryConfig {
    match values[t.vr("joint_trajectory")] as i64 {
        2 => JointTrajectoryConfig::Fixed {
            angles: a3(values, t.vr("joint_angle")).to_vec(),
        },
        3 => {
            let k = (values[t.vr("joint_sample_count")] as usize).max(2);
            let times = t.vr("joint_sample_t");
            let cols = [
                "joint_sample_angle_1",
                "joint_sample_angle_2",
                "joint_sample_angle_3",
            ]
            .map(|c| t.vr(c));
            JointTrajectoryConfig::Samples {
                t: values[times..times + k].to_vec(),
                angles: (0..k)
                    .map(|i| cols.iter().map(|c| values[c + i]).collect())
                    .collect(),
                interpolation: if values[t.vr("joint_interpolation")] == 2.0 {
                    Interpolation::Quintic
                } else {
                    Interpolation::Cubic
                },
            }
        }
        _ => JointTrajectoryConfig::Paper,
    }
}

/// The arm described by the shared parameters in `values` (laid out by `t`), with
/// `actuation` and the drives `drive` (its armature from the `armature` parameters).
/// Not validated here: the core's plant / floating base does it.
pub fn arm_config(
    t: &Table,
    values: &[f64],
    actuation: Actuation,
    drive: DriveConfig,
) -> ArmConfig {
    let val = |name: &str, j: usize| values[t.vr(name) + j];
    let dh = (0..JOINTS + 1)
        .map(|j| DhRow {
            alpha: val("dh_alpha", j),
            a: val("dh_a", j),
            d: val("dh_d", j),
            theta: val("dh_theta", j),
            joint: j < JOINTS,
        })
        .collect();
    let inertias: Vec<[f64; 3]> = (0..JOINTS)
        .map(|i| {
            [
                val("link_inertia_xx", i),
                val("link_inertia_yy", i),
                val("link_inertia_zz", i),
            ]
        })
        .collect();
    ArmConfig {
        dh,
        mount: Mount {
            translation: a3(values, t.vr("mount_translation")),
            rpy: a3(values, t.vr("mount_rpy")),
        },
        link_masses: a3(values, t.vr("link_mass")).to_vec(),
        joints: joint_trajectory(t, values),
        actuation,
        // None (the scenario's default) when all zero: the same model either way.
        link_inertias: if inertias.iter().flatten().all(|x| *x == 0.0) {
            Vec::new()
        } else {
            inertias
        },
        drive: DriveConfig {
            armature: per_joint(t, values, "armature"),
            ..drive
        },
        ..ArmConfig::default()
    }
}

/// The FMU variable of a scenario key of the arm's joints, drives or link inertias
/// (`arm.drive.torque_max[0]` -> `torque_max[1]`, `arm.link_inertias[1][2]` ->
/// `link_inertia_zz[2]`, `arm.joints.t` -> `joint_sample_t`); `None`: not one.
pub fn arm_variable(key: &str) -> Option<String> {
    if let Some(rest) = key.strip_prefix("arm.drive.") {
        let (name, index) = split_index(rest);
        let name = match name {
            "limits" => "limit_lower",
            n => n,
        };
        return Some(match index {
            Some(j) => format!("{name}[{}]", j + 1),
            None => name.to_string(),
        });
    }
    if let Some(rest) = key.strip_prefix("arm.link_inertias") {
        let (_, i) = split_index(rest);
        let i = i?;
        let tail = &rest[rest.find(']')? + 1..];
        let (_, k) = split_index(tail);
        return Some(match k {
            Some(k) => format!("link_inertia_{}[{}]", ["xx", "yy", "zz"].get(k)?, i + 1),
            None => format!("link_inertia_xx[{}]", i + 1),
        });
    }
    match key.strip_prefix("arm.joints.")? {
        k if k.starts_with("t") => Some("joint_sample_t".to_string()),
        k if k.starts_with("angles") => Some("joint_sample_angle_1".to_string()),
        _ => None,
    }
}

/// `name[i]` as `(name, Some(i))`, `name` as `(name, None)`.
fn split_index(s: &str) -> (&str, Option<usize>) {
    match s.find('[') {
        Some(at) => {
            let close = s[at..].find(']').map_or(s.len(), |c| at + c);
            (&s[..at], s[at + 1..close].parse().ok())
        }
        None => (s, None),
    }
}

#[cfg(test)]
mod tests {
    use super::arm_variable;

    #[test]
    fn scenario_keys_become_fmu_variables() {
        let v = |k: &str| arm_variable(k);
        assert_eq!(
            v("arm.drive.torque_max[0]").as_deref(),
            Some("torque_max[1]")
        );
        assert_eq!(v("arm.drive.limits[2]").as_deref(), Some("limit_lower[3]"));
        assert_eq!(v("arm.drive.viscous").as_deref(), Some("viscous"));
        assert_eq!(
            v("arm.link_inertias[1][2]").as_deref(),
            Some("link_inertia_zz[2]")
        );
        assert_eq!(v("arm.joints.t").as_deref(), Some("joint_sample_t"));
        assert_eq!(v("arm.dh[0].a"), None);
    }
}
