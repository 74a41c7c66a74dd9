//! Metrics (SPEC §6): RMSE per axis, max error, settling time, control effort and the
//! disturbance-estimate error, computed from a [`Log`]; and the study metrics of §6b:
//! the metric window `[metrics] from`, torque chatter and actuator saturation (measured
//! at the inner rate by the loop, [`InnerStats`]).

#[cfg(feature = "serde")]
use serde::Serialize;

use crate::sim::Log;
/// The inner-rate accumulator the loop keeps in its log (in [`crate::sim`]).
pub use crate::sim::{in_window, InnerStats, WINDOW_TOL};

/// Root-mean-square per axis of a `rows × 3` error.
pub fn rmse3(err: &[f64]) -> [f64; 3] {
    let n = err.len() / 3;
    let mut acc = [0.0; 3];
    for k in 0..n {
        for (i, a) in acc.iter_mut().enumerate() {
            *a += err[3 * k + i] * err[3 * k + i];
        }
    }
    acc.map(|a| if n == 0 { 0.0 } else { (a / n as f64).sqrt() })
}

/// Largest absolute value per axis of a `rows × 3` error.
pub fn max_abs3(err: &[f64]) -> [f64; 3] {
    let mut m = [0.0f64; 3];
    for row in err.chunks_exact(3) {
        for i in 0..3 {
            m[i] = m[i].max(row[i].abs());
        }
    }
    m
}

/// The earliest time after which `|e_k| <= tol` for every later sample (`None` if the last
/// sample is still outside).
pub fn settling_time(t: &[f64], err: &[f64], tol: f64) -> Option<f64> {
    let last_out = err.iter().rposition(|e| e.abs() > tol);
    match last_out {
        None => t.first().copied(),
        Some(k) if k + 1 < t.len() => Some(t[k + 1]),
        Some(_) => None,
    }
}

/// Element-wise difference `a - b` of two equal-length columns.
pub fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// One axis of a `rows × 3` column.
pub fn axis(col: &[f64], i: usize) -> Vec<f64> {
    col.iter().skip(i).step_by(3).copied().collect()
}

/// The first row of `t` (s, increasing) in the metric window starting at `from` (s).
pub fn window_start(t: &[f64], from: f64) -> usize {
    t.partition_point(|&tk| !in_window(tk, from))
}

/// The rows `k0..` of a column of `width` values a row (empty past its end).
pub fn rows_from(col: &[f64], width: usize, k0: usize) -> &[f64] {
    &col[(width * k0).min(col.len())..]
}

/// The standard summary of a run. Every RMSE, maximum and effort metric is over the
/// rows in the metric window `t ≥ T0` (`[metrics] from`, SPEC §6b; `T0 = 0`: every row,
/// the paper's metrics), the chatter and saturation metrics over the inner steps that
/// start in it; the settling times are measured from `t = 0` over every row.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize))]
pub struct Summary {
    /// RMSE of `X - X_d` per axis, m.
    pub position_rmse: [f64; 3],
    /// Max |X - X_d| per axis, m.
    pub position_max: [f64; 3],
    /// RMSE of `Φ - Φ_r` per axis (the controller's own reference), rad.
    pub attitude_rmse: [f64; 3],
    /// Max |Φ - Φ_r| per axis, rad.
    pub attitude_max: [f64; 3],
    /// Settling time of `|X - X_d|` into 0.05 m, s.
    pub position_settling: Option<f64>,
    /// RMS thrust, N.
    pub thrust_rms: f64,
    /// RMS torque per axis, N·m.
    pub torque_rms: [f64; 3],
    /// RMSE of the moment estimate against the true external moment, per axis, N·m.
    pub estimate_rmse: [f64; 3],
    /// Settling time of the roll moment estimate into 10% of the true mean |τ_ext,1|
    /// (or 0.01 N·m if that is smaller), s (paper Fig. 5).
    pub estimate_settling: Option<f64>,
    /// Chatter: total variation of the commanded torque per second per axis, at the
    /// inner rate, N·m/s ([`InnerStats::torque_variation`]).
    pub torque_variation: [f64; 3],
    /// RMS of the first difference of the commanded torque per axis, at the inner rate,
    /// N·m ([`InnerStats::torque_diff_rms`]).
    pub torque_diff_rms: [f64; 3],
    /// Fraction of the inner steps with an actuator limit active, in [0, 1].
    pub saturation_fraction: f64,
    /// Longest interval of consecutive saturated inner steps, s.
    pub saturation_longest: f64,
    /// Joint tracking RMSE of a torque-actuated arm (SPEC §11): RMS of `θ - θ_r` over
    /// every joint and logged row of the window, rad; `None` with a prescribed arm.
    pub joint_rmse: Option<f64>,
    /// Largest applied joint torque `|τ_j|` over the window's inner steps, N·m; `None`
    /// with a prescribed arm.
    pub joint_torque_peak: Option<f64>,
    /// Fraction of the window's inner steps with a joint drive saturated
    /// (`|τ_cmd| > τ_max`), in [0, 1]; `None` with a prescribed arm.
    pub joint_saturation_fraction: Option<f64>,
}

impl Summary {
    /// Computes the summary of a log, over its metric window
    /// ([`InnerStats::from`] of `log.inner_stats`).
    pub fn of(log: &Log) -> Summary {
        let inner = &log.inner_stats;
        let k0 = window_start(&log.t, inner.from());
        let e_x = diff(&log.x, &log.x_ref);
        let e_a = diff(&log.euler, &log.euler_ref);
        let e_f = diff(&log.f_hat, &log.tau_ext);
        let norm: Vec<f64> = e_x
            .chunks_exact(3)
            .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
            .collect();
        let n = log.len().max(1) as f64;
        let thrust = rows_from(&log.thrust, 1, k0);
        let n_window = thrust.len().max(1) as f64;
        let thrust_rms = (thrust.iter().map(|f| f * f).sum::<f64>() / n_window).sqrt();
        let tau1 = axis(&log.tau_ext, 0);
        let mean_abs = tau1.iter().map(|v| v.abs()).sum::<f64>() / n;
        let tol = (0.1 * mean_abs).max(0.01);
        let (e_xw, e_aw, e_fw) = (
            rows_from(&e_x, 3, k0),
            rows_from(&e_a, 3, k0),
            rows_from(&e_f, 3, k0),
        );
        Summary {
            position_rmse: rmse3(e_xw),
            position_max: max_abs3(e_xw),
            attitude_rmse: rmse3(e_aw),
            attitude_max: max_abs3(e_aw),
            position_settling: settling_time(&log.t, &norm, 0.05),
            thrust_rms,
            torque_rms: rmse3(rows_from(&log.torque, 3, k0)),
            estimate_rmse: rmse3(e_fw),
            estimate_settling: settling_time(&log.t, &axis(&e_f, 0), tol),
            torque_variation: inner.torque_variation(),
            torque_diff_rms: inner.torque_diff_rms(),
            saturation_fraction: inner.saturation_fraction(),
            saturation_longest: inner.saturation_longest(),
            joint_rmse: joint_rmse(log, k0),
            joint_torque_peak: inner.joint_torque_peak(),
            joint_saturation_fraction: inner.joint_saturation_fraction(),
        }
    }
}

/// RMS of `θ - θ_r` over every joint of the rows from `k0` on, rad; `None` without
/// joints (a prescribed arm) or rows.
fn joint_rmse(log: &Log, k0: usize) -> Option<f64> {
    let n = log.joints;
    if n == 0 {
        return None;
    }
    let (a, r) = (
        rows_from(&log.theta, n, k0),
        rows_from(&log.theta_ref, n, k0),
    );
    if a.is_empty() {
        return None;
    }
    let sq: f64 = a.iter().zip(r).map(|(x, y)| (x - y) * (x - y)).sum();
    Some((sq / a.len() as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rmse_and_settling_by_hand() {
        let e = [3.0, 0.0, 1.0, 4.0, 0.0, -1.0];
        let r = rmse3(&e);
        assert!(
            (r[0] - (12.5f64).sqrt()).abs() < 1e-15 && r[1] == 0.0 && (r[2] - 1.0).abs() < 1e-15
        );
        assert_eq!(max_abs3(&e), [4.0, 0.0, 1.0]);
        let t = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(settling_time(&t, &[1.0, 0.5, 0.01, 0.02], 0.1), Some(2.0));
        assert_eq!(settling_time(&t, &[1.0, 0.5, 0.01, 0.2], 0.1), None);
        assert_eq!(settling_time(&t, &[0.0; 4], 0.1), Some(0.0));
    }

    #[test]
    fn settling_counts_the_tolerance_itself_as_inside() {
        let t = [0.5, 1.5, 2.5];
        // |e| = tol is settled; the first sample above tol is not.
        assert_eq!(settling_time(&t, &[1.0, 0.1, -0.1], 0.1), Some(1.5));
        assert_eq!(settling_time(&t, &[1.0, 0.1, 0.1 + 1e-12], 0.1), None);
        assert_eq!(settling_time(&t, &[0.1, -0.1, 0.1], 0.1), Some(0.5));
        // No samples: nothing settles.
        assert_eq!(settling_time(&[], &[], 0.1), None);
        // Empty columns: zero RMSE and zero max.
        assert_eq!(rmse3(&[]), [0.0; 3]);
        assert_eq!(max_abs3(&[]), [0.0; 3]);
    }

    #[test]
    fn diff_and_axis_by_hand() {
        assert_eq!(
            diff(&[3.0, -1.0, 0.5], &[1.0, 2.0, 0.25]),
            vec![2.0, -3.0, 0.25]
        );
        let col = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(axis(&col, 0), vec![1.0, 4.0]);
        assert_eq!(axis(&col, 1), vec![2.0, 5.0]);
        assert_eq!(axis(&col, 2), vec![3.0, 6.0]);
    }

    /// Four rows; every quantity computed by hand from its definition.
    #[test]
    fn summary_of_a_small_log_by_hand() {
        let t = vec![0.0, 0.5, 1.25, 2.0];
        let offset = [1.0, -1.0, 2.0];
        // Position errors: the norm leaves 0.05 m for good after row 1
        // (|(0.03, 0.03, 0.03)| = 0.052 > 0.05, |(0.028, 0.028, 0.028)| = 0.0485).
        let e_x = [
            [3.0, 4.0, 12.0],
            [0.03, 0.03, 0.03],
            [0.028, 0.028, 0.028],
            [0.001, -0.002, 0.002],
        ];
        let x_ref: Vec<f64> = (0..4).flat_map(|_| offset).collect();
        let x: Vec<f64> = e_x
            .iter()
            .flat_map(|e| [e[0] + offset[0], e[1] + offset[1], e[2] + offset[2]])
            .collect();
        let e_a = [
            [0.1, -0.2, 0.0],
            [0.0, 0.1, 0.3],
            [-0.3, 0.0, 0.0],
            [0.2, 0.2, -0.1],
        ];
        let euler_ref = vec![0.5; 12];
        let euler: Vec<f64> = e_a.iter().flatten().map(|e| e + 0.5).collect();
        let thrust = vec![1.0, 2.0, 3.0, 4.0];
        let torque = vec![
            0.1, 0.0, -0.2, //
            0.1, 0.4, 0.0, //
            -0.1, 0.0, 0.2, //
            -0.1, 0.0, 0.0,
        ];
        // True roll moment alternating ±2 N·m: mean |τ_ext,1| = 2, tolerance 0.2 N·m.
        let tau_ext = vec![
            2.0, 0.5, 0.0, //
            -2.0, 0.5, 0.0, //
            2.0, 0.5, 0.0, //
            -2.0, 0.5, 0.0,
        ];
        // Roll estimate errors 1, 0.3, 0.1, 0.15: settled (≤ 0.2) from row 2 on.
        let e_f = [
            [1.0, 0.0, 0.0],
            [0.3, 0.1, 0.0],
            [0.1, -0.1, 0.0],
            [0.15, 0.0, 0.0],
        ];
        let f_hat: Vec<f64> = e_f
            .iter()
            .zip(tau_ext.chunks_exact(3))
            .flat_map(|(e, tau)| [e[0] + tau[0], e[1] + tau[1], e[2] + tau[2]])
            .collect();
        let log = Log {
            t: t.clone(),
            x,
            x_ref,
            euler,
            euler_ref,
            thrust,
            torque: torque.clone(),
            tau_ext,
            f_hat,
            ..Default::default()
        };
        let s = Summary::of(&log);
        let rms =
            |col: &dyn Fn(usize) -> f64| ((0..4).map(|k| col(k).powi(2)).sum::<f64>() / 4.0).sqrt();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        for i in 0..3 {
            assert!(close(s.position_rmse[i], rms(&|k| e_x[k][i])), "{s:?}");
            assert!(close(s.attitude_rmse[i], rms(&|k| e_a[k][i])), "{s:?}");
            assert!(close(s.torque_rms[i], rms(&|k| torque[3 * k + i])), "{s:?}");
            assert!(close(s.estimate_rmse[i], rms(&|k| e_f[k][i])), "{s:?}");
        }
        for (got, want) in s.position_max.iter().zip([3.0, 4.0, 12.0]) {
            assert!(close(*got, want), "{s:?}");
        }
        for (got, want) in s.attitude_max.iter().zip([0.3, 0.2, 0.3]) {
            assert!(close(*got, want), "{s:?}");
        }
        // RMS thrust sqrt((1 + 4 + 9 + 16)/4) = sqrt(7.5).
        assert!(close(s.thrust_rms, 7.5f64.sqrt()), "{s:?}");
        assert_eq!(s.position_settling, Some(1.25));
        assert_eq!(s.estimate_settling, Some(1.25));
        // The estimate tolerance is never below 0.01 N·m: with τ_ext = 0 the same errors
        // settle only when they are within 0.01 (never, here).
        let quiet = Log {
            tau_ext: vec![0.0; 12],
            f_hat: e_f.iter().flatten().copied().collect(),
            ..log.clone()
        };
        assert_eq!(Summary::of(&quiet).estimate_settling, None);
        let small = Log {
            tau_ext: vec![0.0; 12],
            f_hat: vec![
                1.0, 0.0, 0.0, //
                0.011, 0.0, 0.0, //
                0.01, 0.0, 0.0, //
                -0.01, 0.0, 0.0,
            ],
            ..log
        };
        assert_eq!(Summary::of(&small).estimate_settling, Some(1.25));
    }

    /// The window keeps the rows with `t ≥ T0` for every RMSE, maximum and effort
    /// metric, by hand; the settling times still count from the first row.
    #[test]
    fn the_window_drops_the_rows_before_it() {
        let t = vec![0.0, 1.0, 2.0, 3.0];
        // A large start-up error on row 0, then small ones.
        let x = vec![
            3.0, -4.0, 12.0, //
            0.1, 0.0, 0.0, //
            0.0, -0.2, 0.0, //
            0.0, 0.0, 0.03,
        ];
        let thrust = vec![100.0, 3.0, 4.0, 0.0];
        let torque = vec![
            9.0, 9.0, 9.0, //
            1.0, 0.0, 0.0, //
            -1.0, 2.0, 0.0, //
            1.0, 0.0, 0.0,
        ];
        let log = Log {
            t: t.clone(),
            x,
            x_ref: vec![0.0; 12],
            euler: vec![0.0; 12],
            euler_ref: vec![0.0; 12],
            thrust,
            torque,
            tau_ext: vec![0.0; 12],
            f_hat: vec![0.0; 12],
            ..Default::default()
        };
        let whole = Summary::of(&log);
        assert_eq!(whole.position_max, [3.0, 4.0, 12.0]);
        for from in [0.5, 1.0, 1.0 - 1e-12] {
            let w = Summary::of(&Log {
                inner_stats: InnerStats::new(from),
                ..log.clone()
            });
            // Rows 1..3: x errors (0.1, 0, 0), (0, -0.2, 0), (0, 0, 0.03).
            let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
            assert!(close(w.position_rmse[0], (0.01f64 / 3.0).sqrt()), "{w:?}");
            assert!(close(w.position_rmse[1], (0.04f64 / 3.0).sqrt()), "{w:?}");
            assert!(close(w.position_rmse[2], (0.0009f64 / 3.0).sqrt()), "{w:?}");
            assert_eq!(w.position_max, [0.1, 0.2, 0.03]);
            // RMS thrust sqrt((9 + 16 + 0)/3), torque x sqrt(3/3), y sqrt(4/3).
            assert!(close(w.thrust_rms, (25.0f64 / 3.0).sqrt()), "{w:?}");
            assert!(close(w.torque_rms[0], 1.0) && close(w.torque_rms[1], (4.0f64 / 3.0).sqrt()));
            assert_eq!(w.torque_rms[2], 0.0);
            // Settling from t = 0 as without the window: |e| ≤ 0.05 from row 3 on.
            assert_eq!(w.position_settling, Some(3.0));
            assert_eq!(w.position_settling, whole.position_settling);
        }
        // Past the last row: the window is empty, every windowed metric zero.
        assert_eq!(window_start(&t, 3.5), 4);
        let empty = Summary::of(&Log {
            inner_stats: InnerStats::new(3.5),
            ..log.clone()
        });
        assert_eq!(empty.position_rmse, [0.0; 3]);
        assert_eq!(empty.thrust_rms, 0.0);
        assert_eq!(window_start(&t, 0.0), 0);
        assert_eq!(window_start(&t, 2.0), 2);
        assert_eq!(window_start(&t, 2.0 + 1e-6), 3);
        assert_eq!(rows_from(&[1.0, 2.0, 3.0, 4.0], 2, 1), &[3.0, 4.0]);
        assert!(rows_from(&[1.0, 2.0], 3, 5).is_empty());
    }
}
