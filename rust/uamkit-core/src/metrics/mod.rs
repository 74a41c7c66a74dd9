//! Metrics (SPEC §6): RMSE per axis, max error, settling time, control effort and the
//! disturbance-estimate error, computed from a [`Log`].

#[cfg(feature = "scenario")]
use serde::Serialize;

use crate::sim::Log;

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

/// The standard summary of a run.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "scenario", derive(Serialize))]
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
}

impl Summary {
    /// Computes the summary of a log.
    pub fn of(log: &Log) -> Summary {
        let e_x = diff(&log.x, &log.x_ref);
        let e_a = diff(&log.euler, &log.euler_ref);
        let e_f = diff(&log.f_hat, &log.tau_ext);
        let norm: Vec<f64> = e_x
            .chunks_exact(3)
            .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
            .collect();
        let n = log.len().max(1) as f64;
        let thrust_rms = (log.thrust.iter().map(|f| f * f).sum::<f64>() / n).sqrt();
        let tau1 = axis(&log.tau_ext, 0);
        let mean_abs = tau1.iter().map(|v| v.abs()).sum::<f64>() / n;
        let tol = (0.1 * mean_abs).max(0.01);
        Summary {
            position_rmse: rmse3(&e_x),
            position_max: max_abs3(&e_x),
            attitude_rmse: rmse3(&e_a),
            attitude_max: max_abs3(&e_a),
            position_settling: settling_time(&log.t, &norm, 0.05),
            thrust_rms,
            torque_rms: rmse3(&log.torque),
            estimate_rmse: rmse3(&e_f),
            estimate_settling: settling_time(&log.t, &axis(&e_f, 0), tol),
        }
    }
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
}
