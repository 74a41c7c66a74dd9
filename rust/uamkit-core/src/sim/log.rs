//! The columnar simulation log (SPEC §6): a passive sink of [`Sample`]s, one row per
//! `log_dt`, each column a flat row-major `Vec<f64>` (width 1, 3 or 4) so that bindings
//! can hand them out without copying. Which columns exist, their names, units and widths
//! come from the one table [`COLUMNS`].

use super::sample::{Sample, COLUMNS};
use crate::math::Vec3;
use crate::metrics::InnerStats;
use crate::plant::Input;

/// A run's log. Vector columns are `rows × 3` (quaternion `rows × 4`), row-major; see
/// [`COLUMNS`] for units and frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Log {
    /// Time, s.
    pub t: Vec<f64>,
    /// Position of O, m (W).
    pub x: Vec<f64>,
    /// Reference position `X_d`, m (W).
    pub x_ref: Vec<f64>,
    /// Velocity, m/s (W).
    pub v: Vec<f64>,
    /// Reference velocity, m/s (W).
    pub v_ref: Vec<f64>,
    /// Attitude quaternion `[w, x, y, z]`.
    pub q: Vec<f64>,
    /// ZYX Euler angles `Φ`, rad.
    pub euler: Vec<f64>,
    /// The controller's attitude reference `Φ_r`, rad.
    pub euler_ref: Vec<f64>,
    /// Body rates `Ω`, rad/s (B).
    pub omega: Vec<f64>,
    /// Thrust applied over the next inner step, N.
    pub thrust: Vec<f64>,
    /// Torques applied over the next inner step, N·m (B).
    pub torque: Vec<f64>,
    /// External force on O, N (W).
    pub f_ext: Vec<f64>,
    /// External moment, N·m (B).
    pub tau_ext: Vec<f64>,
    /// The controller's estimate of the external moment (DOB `f̂` / baseline `τ̂`), N·m.
    pub f_hat: Vec<f64>,
    /// The controller's internal-disturbance estimate (`Δ̂` / baseline `d̂`).
    pub delta_hat: Vec<f64>,
    /// CoG offset from O, m (B).
    pub cog: Vec<f64>,
    /// Total mass, kg.
    pub mass: Vec<f64>,
    /// Measured position the controllers saw, m (W).
    pub x_m: Vec<f64>,
    /// Measured velocity, m/s (W).
    pub v_m: Vec<f64>,
    /// Measured or estimated attitude quaternion `[w, x, y, z]`.
    pub q_m: Vec<f64>,
    /// ZYX Euler angles of `q_m`, rad.
    pub euler_m: Vec<f64>,
    /// Measured body rates, rad/s (B).
    pub omega_m: Vec<f64>,
    /// Accelerometer specific force, m/s² (B).
    pub acc_m: Vec<f64>,
    /// Inner-rate record (with `SimOptions::record_inputs`): step start times, s.
    pub inner_t: Vec<f64>,
    /// Inner-rate record: `[f, τx, τy, τz]` applied over each step (N, N·m).
    pub inner_input: Vec<f64>,
    /// Inner-rate record: 1.0 where a rotor limit was hit.
    pub inner_saturated: Vec<f64>,
    /// The study metrics accumulated at every inner step of the metric window (SPEC
    /// §6b; always, not a column): the window start and the chatter and saturation sums.
    pub inner_stats: InnerStats,
}

impl Log {
    /// An empty log with room for `rows` rows and `inner` inner records.
    pub fn with_capacity(rows: usize, inner: usize) -> Self {
        let mut log = Log::default();
        for c in COLUMNS {
            (c.data_mut)(&mut log).reserve_exact(rows * c.width);
        }
        log.inner_t.reserve_exact(inner);
        log.inner_input.reserve_exact(inner * 4);
        log.inner_saturated.reserve_exact(inner);
        log
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Appends one row from a sample (every column of [`COLUMNS`]).
    pub fn record(&mut self, sample: &Sample) {
        for c in COLUMNS {
            (c.push)(sample, (c.data_mut)(self));
        }
    }

    pub(crate) fn push_inner(&mut self, t: f64, u: &Input, saturated: bool) {
        self.inner_t.push(t);
        self.inner_input
            .extend_from_slice(&[u.thrust, u.torque.x, u.torque.y, u.torque.z]);
        self.inner_saturated.push(if saturated { 1.0 } else { 0.0 });
    }

    /// The row-`k` 3-vector of a width-3 column.
    pub fn vec3(col: &[f64], k: usize) -> Vec3 {
        Vec3::new(col[3 * k], col[3 * k + 1], col[3 * k + 2])
    }

    /// Every per-row column as `(name, width, data)`, in the order of [`COLUMNS`].
    pub fn columns(&self) -> Vec<(&'static str, usize, &[f64])> {
        COLUMNS
            .iter()
            .map(|c| (c.name, c.width, (c.data)(self).as_slice()))
            .collect()
    }

    /// The log taken apart without copying: every per-row column of [`COLUMNS`] with its
    /// data, then the inner-rate record as `inner_t` (1), `inner_input` (4) and
    /// `inner_saturated` (1).
    pub fn into_columns(mut self) -> Vec<(&'static str, usize, Vec<f64>)> {
        let mut out: Vec<_> = COLUMNS
            .iter()
            .map(|c| (c.name, c.width, std::mem::take((c.data_mut)(&mut self))))
            .collect();
        out.push(("inner_t", 1, self.inner_t));
        out.push(("inner_input", 4, self.inner_input));
        out.push(("inner_saturated", 1, self.inner_saturated));
        out
    }

    /// The log as CSV text with a header row: the component names of the column table
    /// ([`Column::component_names`](super::sample::Column::component_names): `t, x_x, x_y,
    /// x_z, …, q_w, q_x, q_y, q_z, euler_phi, …`).
    pub fn to_csv(&self) -> String {
        let cols = self.columns();
        let mut out = String::new();
        // Component names from the column table (`x_x, …, q_w, …, euler_phi, …`).
        let header: Vec<String> = COLUMNS.iter().flat_map(|c| c.component_names()).collect();
        out.push_str(&header.join(","));
        out.push('\n');
        for k in 0..self.len() {
            let mut first = true;
            for (_, w, data) in &cols {
                for i in 0..*w {
                    if !first {
                        out.push(',');
                    }
                    first = false;
                    out.push_str(&format!("{:.17e}", data[k * w + i]));
                }
            }
            out.push('\n');
        }
        out
    }
}
