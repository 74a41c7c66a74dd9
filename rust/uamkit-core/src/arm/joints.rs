//! Prescribed joint trajectories `θ(t)`, `θ̇(t)`, `θ̈(t)` (SPEC §2: the servos are ideal).

#[cfg(feature = "scenario")]
use serde::{Deserialize, Serialize};

use crate::trajectory::{check_count, check_finite, check_knots, Piecewise};
use crate::{Error, Result};

use super::MAX_JOINTS;

/// Joint angles (rad), rates (rad/s) and accelerations (rad/s²) at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Number of joints in use.
    pub n: usize,
    /// Angles, rad.
    pub q: [f64; MAX_JOINTS],
    /// Rates, rad/s.
    pub qd: [f64; MAX_JOINTS],
    /// Accelerations, rad/s².
    pub qdd: [f64; MAX_JOINTS],
}

/// How [`JointTrajectoryConfig::Samples`] interpolates between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "scenario", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "scenario", serde(rename_all = "kebab-case"))]
pub enum Interpolation {
    /// Natural cubic spline per joint (C2, zero acceleration at the first and last sample).
    #[default]
    Cubic,
    /// Piecewise quintic per joint through the samples, with rates and accelerations at the
    /// samples estimated by finite differences (C2): interior rates by the three-point
    /// non-uniform derivative, interior accelerations by the second divided difference
    /// (both exact for quadratics), zero acceleration and the secant rate at the first and
    /// last sample. See [`crate::trajectory::Piecewise::quintic_fd`].
    Quintic,
}

/// A joint trajectory, as data (TOML `[arm.joints] type = "..."`).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "scenario", derive(Serialize, Deserialize))]
#[cfg_attr(
    feature = "scenario",
    serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum JointTrajectoryConfig {
    /// Paper Eq. 48: `θ1 = 0.01π t`, `θ2 = 0.01π(25 - t)`, `θ3 = 0.01π(1.2 t - 60)` (3 joints).
    #[default]
    Paper,
    /// Fixed angles, rad.
    Fixed {
        /// One angle per joint, rad.
        angles: Vec<f64>,
    },
    /// User samples: `angles[i][j]` (rad) is joint `j` at time `t[i]` (s), interpolated per
    /// joint ([`Interpolation`]); outside `[t[0], t[last]]` the end angles are held with
    /// zero rate and acceleration.
    Samples {
        /// Sample times, s; at least 2, strictly increasing.
        t: Vec<f64>,
        /// One row of joint angles (rad) per sample time, each as long as the arm has joints.
        angles: Vec<Vec<f64>>,
        /// `"cubic"` (default) or `"quintic"`.
        #[cfg_attr(feature = "scenario", serde(default))]
        interpolation: Interpolation,
    },
}

impl JointTrajectoryConfig {
    /// Number of joints this trajectory drives (for samples: the length of the first row).
    pub fn joints(&self) -> usize {
        match self {
            JointTrajectoryConfig::Paper => 3,
            JointTrajectoryConfig::Fixed { angles } => angles.len(),
            JointTrajectoryConfig::Samples { angles, .. } => angles.first().map_or(0, Vec::len),
        }
    }

    /// Checks every field; `field` is the dotted prefix used in error messages and
    /// `joints` the number of actuated joints of the arm.
    pub fn validate(&self, field: &str, joints: usize) -> Result<()> {
        if let JointTrajectoryConfig::Samples { t, angles, .. } = self {
            check_knots(&format!("{field}.t"), t)?;
            check_count(
                &format!("{field}.angles"),
                angles.len(),
                t.len(),
                "sample time in `t`",
            )?;
            for (i, row) in angles.iter().enumerate() {
                if row.len() != joints {
                    return Err(Error::invalid(
                        format!("{field}.angles[{i}]"),
                        format!("{} angles", row.len()),
                        format!("{joints} angles, one per actuated joint of the DH table"),
                    ));
                }
                for (j, a) in row.iter().enumerate() {
                    check_finite(&format!("{field}.angles[{i}][{j}]"), *a)?;
                }
            }
            return Ok(());
        }
        if self.joints() != joints {
            return Err(Error::invalid(
                field,
                format!("a trajectory for {} joints", self.joints()),
                format!("{joints} joints, as many as the DH table's joint rows"),
            ));
        }
        match self {
            JointTrajectoryConfig::Fixed { angles } => {
                for (i, a) in angles.iter().enumerate() {
                    check_finite(&format!("{field}.angles[{i}]"), *a)?;
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// Builds the evaluable trajectory (checks its own consistency first; the joint count
    /// against the DH table is checked by [`crate::arm::ArmConfig::validate`]).
    pub fn build(&self) -> Result<JointTrajectory> {
        let n = self.joints();
        if n > MAX_JOINTS {
            return Err(Error::invalid(
                "arm.joints",
                n,
                format!("at most {MAX_JOINTS} joints"),
            ));
        }
        self.validate("arm.joints", n)?;
        let kind = match self {
            JointTrajectoryConfig::Paper => Kind::Paper,
            JointTrajectoryConfig::Fixed { angles } => {
                let mut q = [0.0; MAX_JOINTS];
                q[..n].copy_from_slice(angles);
                Kind::Fixed(q)
            }
            // An arm without actuated joints: nothing to interpolate.
            JointTrajectoryConfig::Samples { .. } if n == 0 => Kind::Fixed([0.0; MAX_JOINTS]),
            JointTrajectoryConfig::Samples {
                t,
                angles,
                interpolation,
            } => {
                let flat: Vec<f64> = angles.iter().flatten().copied().collect();
                Kind::Samples(match interpolation {
                    Interpolation::Cubic => Piecewise::natural_cubic(t, &flat, n),
                    Interpolation::Quintic => Piecewise::quintic_fd(t, &flat, n),
                })
            }
        };
        Ok(JointTrajectory { n, kind })
    }
}

/// What [`JointTrajectory::eval`] evaluates, precomputed by [`JointTrajectoryConfig::build`].
#[derive(Debug, Clone)]
enum Kind {
    Paper,
    Fixed([f64; MAX_JOINTS]),
    Samples(Piecewise),
}

/// An evaluable joint trajectory.
#[derive(Debug, Clone)]
pub struct JointTrajectory {
    n: usize,
    kind: Kind,
}

impl JointTrajectory {
    /// Evaluates angles (rad), rates (rad/s) and accelerations (rad/s²) at time `t` (s);
    /// never allocates.
    pub fn eval(&self, t: f64) -> JointState {
        let mut js = JointState {
            n: self.n,
            ..Default::default()
        };
        match &self.kind {
            Kind::Paper => {
                let k = 0.01 * std::f64::consts::PI;
                js.q[..3].copy_from_slice(&[k * t, k * (25.0 - t), k * (1.2 * t - 60.0)]);
                js.qd[..3].copy_from_slice(&[k, -k, 1.2 * k]);
            }
            Kind::Fixed(q) => js.q = *q,
            Kind::Samples(pw) => pw.eval(t, &mut js.q, &mut js.qd, &mut js.qdd),
        }
        js
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(interpolation: Interpolation) -> (Vec<f64>, Vec<Vec<f64>>, JointTrajectory) {
        let t = vec![0.0, 1.0, 2.5, 3.0, 5.0, 8.0];
        let angles: Vec<Vec<f64>> = t
            .iter()
            .map(|&x: &f64| vec![0.3 * x.sin(), -0.2 * x + 0.5, 0.05 * x * x - 0.1])
            .collect();
        let jt = JointTrajectoryConfig::Samples {
            t: t.clone(),
            angles: angles.clone(),
            interpolation,
        }
        .build()
        .unwrap();
        (t, angles, jt)
    }

    /// Central differences of angles/rates match the analytic rates/accelerations.
    fn check_fd(jt: &JointTrajectory, ts: &[f64]) {
        let h = 1e-5;
        for &t in ts {
            let (a, b, c) = (jt.eval(t - h), jt.eval(t), jt.eval(t + h));
            for j in 0..b.n {
                let v = (c.q[j] - a.q[j]) / (2.0 * h);
                let acc = (c.qd[j] - a.qd[j]) / (2.0 * h);
                assert!(
                    (v - b.qd[j]).abs() < 1e-7,
                    "rate j{j} t={t}: {v} vs {}",
                    b.qd[j]
                );
                assert!(
                    (acc - b.qdd[j]).abs() < 1e-6,
                    "acc j{j} t={t}: {acc} vs {}",
                    b.qdd[j]
                );
            }
        }
    }

    #[test]
    fn samples_hit_and_differentiate() {
        for interp in [Interpolation::Cubic, Interpolation::Quintic] {
            let (t, angles, jt) = samples(interp);
            for (ti, row) in t.iter().zip(&angles) {
                let js = jt.eval(*ti);
                assert_eq!(js.n, 3);
                for j in 0..3 {
                    assert!((js.q[j] - row[j]).abs() < 1e-12, "{interp:?} t={ti} j={j}");
                }
                assert!(js.q[3..].iter().all(|v| *v == 0.0));
            }
            check_fd(&jt, &[0.3, 0.9, 1.7, 2.8, 4.1, 6.6, 7.9]);
            // C2 across an interior sample.
            let (l, r) = (jt.eval(2.5 - 1e-9), jt.eval(2.5 + 1e-9));
            for j in 0..3 {
                assert!((l.qd[j] - r.qd[j]).abs() < 1e-7, "{interp:?}");
                assert!((l.qdd[j] - r.qdd[j]).abs() < 1e-6, "{interp:?}");
            }
            // Hold outside.
            let before = jt.eval(-2.0);
            let after = jt.eval(20.0);
            for j in 0..3 {
                assert_eq!(before.q[j], angles[0][j]);
                assert_eq!(after.q[j], angles[5][j]);
                assert_eq!((before.qd[j], after.qdd[j]), (0.0, 0.0));
            }
        }
    }

    #[test]
    fn cubic_is_natural_and_quintic_is_exact_for_quadratics() {
        let (_, _, jt) = samples(Interpolation::Cubic);
        let (s, e) = (jt.eval(0.0), jt.eval(8.0));
        assert!(s.qdd[..3]
            .iter()
            .chain(&e.qdd[..3])
            .all(|a| a.abs() < 1e-12));
        // Joint 2 is the linear -0.2 t + 0.5: both schemes reproduce it exactly.
        for interp in [Interpolation::Cubic, Interpolation::Quintic] {
            let (_, _, jt) = samples(interp);
            for &t in &[0.2, 2.7, 7.5] {
                let js = jt.eval(t);
                assert!((js.q[1] - (-0.2 * t + 0.5)).abs() < 1e-13, "{interp:?}");
                assert!((js.qd[1] + 0.2).abs() < 1e-13, "{interp:?}");
                assert!(js.qdd[1].abs() < 1e-12, "{interp:?}");
            }
        }
        // Joint 3 is the quadratic 0.05 t² - 0.1: quintic exact on interior segments.
        let (_, _, jt) = samples(Interpolation::Quintic);
        for &t in &[1.2, 2.6, 4.0] {
            let js = jt.eval(t);
            assert!((js.q[2] - (0.05 * t * t - 0.1)).abs() < 1e-12, "t={t}");
            assert!((js.qd[2] - 0.1 * t).abs() < 1e-12, "t={t}");
            assert!((js.qdd[2] - 0.1).abs() < 1e-11, "t={t}");
        }
    }

    #[test]
    fn samples_for_an_arm_without_joints() {
        let c = JointTrajectoryConfig::Samples {
            t: vec![0.0, 1.0],
            angles: vec![vec![], vec![]],
            interpolation: Interpolation::Quintic,
        };
        let js = c.build().unwrap().eval(0.5);
        assert_eq!(js.n, 0);
        assert_eq!(js, JointState::default());
    }

    #[cfg(feature = "scenario")]
    #[test]
    fn samples_parse_from_toml() {
        let cfg: JointTrajectoryConfig = toml::from_str(
            "type = 'samples'\nt = [0, 1]\nangles = [[0, 0, 0], [0.1, 0.2, 0.3]]\n\
             interpolation = 'quintic'\n",
        )
        .unwrap();
        assert!(matches!(
            cfg,
            JointTrajectoryConfig::Samples {
                interpolation: Interpolation::Quintic,
                ..
            }
        ));
        assert_eq!(cfg.joints(), 3);
        let err = toml::from_str::<JointTrajectoryConfig>(
            "type = 'samples'\nt = [0, 1]\nangles = [[0], [1]]\ninterpolation = 'linear'\n",
        )
        .unwrap_err();
        assert!(err.to_string().contains("linear"), "{err}");
    }

    #[test]
    fn validation_names_the_field() {
        let cfg = |t: Vec<f64>, angles: Vec<Vec<f64>>| JointTrajectoryConfig::Samples {
            t,
            angles,
            interpolation: Interpolation::Cubic,
        };
        let field = |r: Result<()>| match r {
            Err(Error::Invalid { field, value, .. }) => (field, value),
            other => panic!("expected an invalid field, got {other:?}"),
        };
        let ok = cfg(vec![0.0, 1.0], vec![vec![0.0; 3], vec![1.0; 3]]);
        assert!(ok.validate("arm.joints", 3).is_ok());
        // Per-sample joint count must equal the arm's.
        assert_eq!(
            field(ok.validate("arm.joints", 2)),
            ("arm.joints.angles[0]".into(), "3 angles".into())
        );
        let c = cfg(vec![0.0, 1.0], vec![vec![0.0; 3], vec![1.0; 2]]);
        assert_eq!(
            field(c.validate("arm.joints", 3)),
            ("arm.joints.angles[1]".into(), "2 angles".into())
        );
        assert!(c.build().is_err());
        let c = cfg(vec![0.0, 1.0, 1.0], vec![vec![0.0; 3]; 3]);
        assert_eq!(
            field(c.validate("arm.joints", 3)),
            ("arm.joints.t[2]".into(), "1".into())
        );
        let c = cfg(vec![0.0], vec![vec![0.0; 3]]);
        assert_eq!(
            field(c.validate("arm.joints", 3)),
            ("arm.joints.t".into(), "1 samples".into())
        );
        let c = cfg(vec![0.0, 1.0], vec![vec![0.0; 3]]);
        assert_eq!(
            field(c.validate("arm.joints", 3)),
            ("arm.joints.angles".into(), "1 entries".into())
        );
        let c = cfg(vec![0.0, 1.0], vec![vec![0.0; 3], vec![0.0, f64::NAN, 0.0]]);
        assert_eq!(
            field(c.validate("arm.joints", 3)),
            ("arm.joints.angles[1][1]".into(), "NaN".into())
        );
        // Through the arm: the dotted path starts at `arm`.
        let arm = crate::arm::ArmConfig {
            joints: cfg(vec![0.0, 1.0], vec![vec![0.0; 2], vec![0.0; 2]]),
            ..Default::default()
        };
        let e = arm.validate("arm").unwrap_err().to_string();
        assert!(
            e.contains("arm.joints.angles[0]") && e.contains("3 angles"),
            "{e}"
        );
    }

    #[test]
    fn samples_drive_the_arm_kinematics_smoothly() {
        let arm = crate::arm::ArmModel::new(&crate::arm::ArmConfig {
            joints: JointTrajectoryConfig::Samples {
                t: vec![0.0, 1.0, 2.5, 3.0, 5.0, 8.0],
                angles: (0..6).map(|i| vec![0.1 * i as f64, -0.05, 0.2]).collect(),
                interpolation: Interpolation::Quintic,
            },
            ..Default::default()
        })
        .unwrap();
        let h = 1e-5;
        let (a, b, c) = (
            arm.kinematics(1.7 - h),
            arm.kinematics(1.7),
            arm.kinematics(1.7 + h),
        );
        for i in 0..b.masses {
            let v = (c.rho[i] - a.rho[i]) / (2.0 * h);
            assert!((v - b.rho_dot[i]).norm() < 1e-9, "mass {i}");
            let acc = (c.rho_dot[i] - a.rho_dot[i]) / (2.0 * h);
            assert!((acc - b.rho_ddot[i]).norm() < 1e-8, "mass {i}");
        }
    }
}
