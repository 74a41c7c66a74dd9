//! Prescribed joint trajectories `θ(t)`, `θ̇(t)`, `θ̈(t)` (SPEC §2: the servos are ideal).

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::trajectory::spline::solve_tridiagonal;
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
///
/// Both schemes start and end **at rest**: the rate (rad/s) and the acceleration
/// (rad/s²) are zero at the first and the last sample, where the trajectory joins the
/// held end angles. So angle, rate and acceleration are continuous for all `t`, also
/// across the first and last sample (C2 everywhere): the arm neither starts nor stops
/// with a jerk of infinite size, and the vehicle's total momentum is continuous.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Interpolation {
    /// C2 spline per joint, rest to rest: cubic on every interior segment, quartic on
    /// the first and last segment (the extra degree carries the zero end rate and zero
    /// end acceleration); with only two samples the single segment is the quintic
    /// minimum-jerk blend (equations at `rest_to_rest_cubic`).
    #[default]
    Cubic,
    /// Piecewise quintic per joint through the samples, with rates and accelerations at the
    /// interior samples estimated by finite differences (C2): the three-point non-uniform
    /// derivative and the second divided difference (both exact for quadratics, so
    /// segments between two interior samples reproduce quadratic data exactly); zero rate
    /// and acceleration at the first and last sample.
    Quintic,
}

tagged_config! {
    /// A joint trajectory, as data (TOML `[arm.joints] type = "..."`).
    #[derive(Debug, Clone, PartialEq, Default)]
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
        /// joint ([`Interpolation`]) from rest at `t[0]` to rest at `t[last]`; outside
        /// `[t[0], t[last]]` the end angles are held with zero rate and acceleration, which
        /// the interpolant joins continuously (C2).
        Samples {
            /// Sample times, s; at least 2, strictly increasing.
            t: Vec<f64>,
            /// One row of joint angles (rad) per sample time, each as long as the arm has joints.
            angles: Vec<Vec<f64>>,
            /// `"cubic"` (default) or `"quintic"`.
            #[cfg_attr(feature = "serde", serde(default))]
            interpolation: Interpolation,
        },
    }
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
                    Interpolation::Cubic => rest_to_rest_cubic(t, &flat, n),
                    Interpolation::Quintic => rest_to_rest_quintic(t, &flat, n),
                })
            }
        };
        Ok(JointTrajectory { n, kind })
    }
}

/// Knot rates and accelerations of the rest-to-rest C2 spline through `values` (laid out
/// like [`Piecewise::natural_cubic`]'s: `values[i * dim + c]` is channel `c` at knot
/// `t[i]`), returned as the [`Piecewise::quintic_hermite`] through them (which
/// reproduces each segment's polynomial exactly, being of higher degree).
///
/// With `h_i = t_{i+1} - t_i`, secants `d_i = (y_{i+1} - y_i)/h_i` and the knot
/// accelerations `M_i` (`M_0 = M_{n-1} = 0`):
/// - interior segments are cubics, rate `d_i - h_i (2 M_i + M_{i+1})/6` at `t_i` and
///   `d_i + h_i (M_i + 2 M_{i+1})/6` at `t_{i+1}`;
/// - the first segment is the quartic `y_0 + c_3 τ³ + c_4 τ⁴` (zero rate and
///   acceleration at `t_0`, acceleration `M_1` at `t_1`), whose rate at `t_1` is
///   `2 d_0 + h_0 M_1/6`; the last segment mirrors it, rate `2 d_{n-2} - h_{n-2} M_{n-2}/6`
///   at `t_{n-2}`;
/// - equal rates at the interior knots give the tridiagonal system, for `1 ≤ i ≤ n-2`,
///   `h_{i-1} M_{i-1} + (e_i h_{i-1} + f_i h_i) M_i + h_i M_{i+1} = 6 (g_i d_i - k_i d_{i-1})`
///   with `e_1 = 1, k_1 = 2` (else 2 and 1) and `f_{n-2} = 1, g_{n-2} = 2` (else 2 and 1),
///   the terms in `M_0`, `M_{n-1}` absent: strictly diagonally dominant, solved by the
///   Thomas algorithm.
///
/// With two knots there is no unknown and the one segment is the minimum-jerk quintic.
pub(crate) fn rest_to_rest_cubic(t: &[f64], values: &[f64], dim: usize) -> Piecewise {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut v = vec![0.0; values.len()];
    let mut a = vec![0.0; values.len()];
    let (mut cp, mut dp) = (vec![0.0; n], vec![0.0; n]);
    for c in 0..dim {
        let d = |i: usize| (values[(i + 1) * dim + c] - values[i * dim + c]) / h[i];
        // The unknowns M_1 … M_{n-2} (a[(n-1)·dim + c] = M_{n-1} = 0 stays zero).
        let row = |i: usize| {
            let first = i == 1;
            let last = i == n - 2;
            let lower = if first { 0.0 } else { h[i - 1] };
            let diag =
                if first { h[0] } else { 2.0 * h[i - 1] } + if last { h[i] } else { 2.0 * h[i] };
            let upper = if last { 0.0 } else { h[i] };
            let rhs = 6.0
                * (if last { 2.0 } else { 1.0 } * d(i) - if first { 2.0 } else { 1.0 } * d(i - 1));
            (lower, diag, upper, rhs)
        };
        solve_tridiagonal(row, &mut a, dim, c, &mut cp, &mut dp);
        // Rates at the interior knots, from the segment to their right.
        for i in 1..n - 1 {
            let (mi, hi) = (a[i * dim + c], h[i]);
            v[i * dim + c] = if i == n - 2 {
                2.0 * d(i) - hi * mi / 6.0
            } else {
                d(i) - hi * (2.0 * mi + a[(i + 1) * dim + c]) / 6.0
            };
        }
    }
    Piecewise::quintic_hermite(t, values, &v, &a, dim)
}

/// Quintic segments through `values` (layout as in [`rest_to_rest_cubic`]) with the
/// finite-difference rates `v_i = (h_i d_{i-1} + h_{i-1} d_i)/(h_{i-1} + h_i)` and
/// accelerations `a_i = 2 (d_i - d_{i-1})/(h_{i-1} + h_i)` at the interior knots, and zero
/// rate and acceleration at the first and last knot.
pub(crate) fn rest_to_rest_quintic(t: &[f64], values: &[f64], dim: usize) -> Piecewise {
    let n = t.len();
    let mut v = vec![0.0; values.len()];
    let mut a = vec![0.0; values.len()];
    for c in 0..dim {
        let h = |i: usize| t[i + 1] - t[i];
        let d = |i: usize| (values[(i + 1) * dim + c] - values[i * dim + c]) / h(i);
        for i in 1..n - 1 {
            let (h0, h1) = (h(i - 1), h(i));
            v[i * dim + c] = (h1 * d(i - 1) + h0 * d(i)) / (h0 + h1);
            a[i * dim + c] = 2.0 * (d(i) - d(i - 1)) / (h0 + h1);
        }
    }
    Piecewise::quintic_hermite(t, values, &v, &a, dim)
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

    /// `(q, q̇, q̈)` of joint `j` at `t`.
    fn at(jt: &JointTrajectory, t: f64, j: usize) -> (f64, f64, f64) {
        let js = jt.eval(t);
        (js.q[j], js.qd[j], js.qdd[j])
    }

    #[test]
    fn both_schemes_start_and_end_at_rest_and_are_c2_across_the_ends() {
        for interp in [Interpolation::Cubic, Interpolation::Quintic] {
            let (t, angles, jt) = samples(interp);
            for (knot, row) in [(t[0], &angles[0]), (t[5], &angles[5])] {
                for j in 0..3 {
                    let (q, qd, qdd) = at(&jt, knot, j);
                    assert!((q - row[j]).abs() < 1e-12, "{interp:?} j{j} t={knot}");
                    assert!(
                        qd.abs() < 1e-12 && qdd.abs() < 1e-11,
                        "{interp:?} j{j} t={knot}"
                    );
                    // Continuous across the knot: one side is the held end angle.
                    let e = 1e-7;
                    let (l, r) = (at(&jt, knot - e, j), at(&jt, knot + e, j));
                    assert!((l.0 - r.0).abs() < 1e-12, "{interp:?} q j{j} t={knot}");
                    assert!((l.1 - r.1).abs() < 1e-9, "{interp:?} qd j{j} t={knot}");
                    assert!((l.2 - r.2).abs() < 1e-5, "{interp:?} qdd j{j} t={knot}");
                }
            }
            // C2 at every interior knot as well.
            for &knot in &t[1..5] {
                for j in 0..3 {
                    let (l, r) = (at(&jt, knot - 1e-9, j), at(&jt, knot + 1e-9, j));
                    assert!((l.1 - r.1).abs() < 1e-7, "{interp:?} qd j{j} t={knot}");
                    assert!((l.2 - r.2).abs() < 1e-6, "{interp:?} qdd j{j} t={knot}");
                }
            }
            // The arm really moves between the ends (the rest conditions are not vacuous).
            assert!(at(&jt, 0.5, 1).1.abs() > 0.05, "{interp:?}");
            // Constant data stays constant.
            let c = JointTrajectoryConfig::Samples {
                t: t.clone(),
                angles: vec![vec![0.4, -0.1]; 6],
                interpolation: interp,
            }
            .build()
            .unwrap();
            for &x in &[0.3, 2.7, 7.9] {
                assert_eq!((at(&c, x, 0).0, at(&c, x, 1).0), (0.4, -0.1), "{interp:?}");
            }
        }
    }

    #[test]
    fn cubic_is_cubic_inside_and_quartic_on_the_end_segments() {
        // q̈ is linear on interior segments (cubic) and quadratic, not linear, on the first
        // and last (quartic): with C2, interpolation and the rest conditions this fixes the
        // spline uniquely.
        let (t, _, jt) = samples(Interpolation::Cubic);
        for (j, seg) in (0..3).flat_map(|j| (0..5).map(move |seg| (j, seg))) {
            let (t0, h) = (t[seg], t[seg + 1] - t[seg]);
            let acc = |s: f64| at(&jt, t0 + s * h, j).2;
            // Third difference of q̈ on a uniform grid vanishes for quadratics; the second
            // vanishes for lines.
            let (a1, a2, a3, a4) = (acc(0.2), acc(0.4), acc(0.6), acc(0.8));
            let second = a1 - 2.0 * a2 + a3;
            let third = a4 - 3.0 * a3 + 3.0 * a2 - a1;
            assert!(
                third.abs() < 1e-10,
                "j{j} segment {seg}: third difference {third}"
            );
            if seg == 0 || seg == 4 {
                assert!(
                    second.abs() > 1e-5,
                    "j{j} segment {seg} is not quartic: {second}"
                );
            } else {
                assert!(
                    second.abs() < 1e-10,
                    "j{j} segment {seg} is not cubic: {second}"
                );
            }
        }
        // Three samples: the middle acceleration is M_1 = 12 (d_1 - d_0)/(h_0 + h_1).
        let jt = JointTrajectoryConfig::Samples {
            t: vec![0.0, 1.0, 3.0],
            angles: vec![vec![0.0], vec![1.0], vec![0.0]],
            interpolation: Interpolation::Cubic,
        }
        .build()
        .unwrap();
        assert!((at(&jt, 1.0, 0).2 - 12.0 * (-0.5 - 1.0) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn two_samples_are_the_minimum_jerk_blend() {
        for interp in [Interpolation::Cubic, Interpolation::Quintic] {
            let jt = JointTrajectoryConfig::Samples {
                t: vec![1.0, 3.0],
                angles: vec![vec![0.2], vec![-0.6]],
                interpolation: interp,
            }
            .build()
            .unwrap();
            for &x in &[1.3, 2.0, 2.9] {
                let s: f64 = (x - 1.0) / 2.0;
                let blend = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                let want = 0.2 - 0.8 * blend;
                assert!((at(&jt, x, 0).0 - want).abs() < 1e-13, "{interp:?} t={x}");
            }
        }
    }

    #[test]
    fn quintic_is_exact_for_quadratics_between_interior_samples() {
        // Joint 3 is the quadratic 0.05 t² - 0.1; segments [1, 2.5], [2.5, 3], [3, 5] lie
        // between interior samples, whose finite-difference rates and accelerations are
        // exact for quadratics.
        let (_, _, jt) = samples(Interpolation::Quintic);
        for &t in &[1.2, 2.6, 4.0] {
            let js = jt.eval(t);
            assert!((js.q[2] - (0.05 * t * t - 0.1)).abs() < 1e-12, "t={t}");
            assert!((js.qd[2] - 0.1 * t).abs() < 1e-12, "t={t}");
            assert!((js.qdd[2] - 0.1).abs() < 1e-11, "t={t}");
        }
        // ... and the interior knots carry the exact rate: 0.1 t at t = 2.5.
        assert!((at(&jt, 2.5, 2).1 - 0.25).abs() < 1e-12);
    }

    #[test]
    fn the_paper_trajectory_is_eq_48() {
        // θ1 = 0.01π t, θ2 = 0.01π (25 - t), θ3 = 0.01π (1.2 t - 60): at t = 10 s,
        // (0.1π, 0.15π, -0.48π) rad, constant rates (0.01π, -0.01π, 0.012π) rad/s.
        let jt = JointTrajectoryConfig::Paper.build().unwrap();
        let pi = std::f64::consts::PI;
        let js = jt.eval(10.0);
        assert_eq!(js.n, 3);
        let want = [0.1 * pi, 0.15 * pi, -0.48 * pi];
        let rates = [0.01 * pi, -0.01 * pi, 0.012 * pi];
        for j in 0..3 {
            assert!((js.q[j] - want[j]).abs() < 1e-15, "j{j}: {}", js.q[j]);
            assert!((js.qd[j] - rates[j]).abs() < 1e-17, "j{j}: {}", js.qd[j]);
            assert_eq!(js.qdd[j], 0.0);
        }
        assert!((jt.eval(0.0).q[1] - 0.25 * pi).abs() < 1e-15);
        assert!((jt.eval(50.0).q[2]).abs() < 1e-15);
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
