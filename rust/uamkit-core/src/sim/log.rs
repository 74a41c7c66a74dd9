//! The columnar simulation log (SPEC §6): one row per `log_dt`, each column a flat
//! row-major `Vec<f64>` (width 1, 3 or 4), so that bindings can hand them out without
//! copying.

use crate::control::Controller;
use crate::disturbance::Disturbance;
use crate::math::Vec3;
use crate::plant::{Input, Plant, State};
use crate::trajectory::RefPoint;

/// A run's log. Vector columns are `rows × 3` (quaternion `rows × 4`), row-major.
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
    /// Inner-rate record (with `SimOptions::record_inputs`): step start times, s.
    pub inner_t: Vec<f64>,
    /// Inner-rate record: `[f, τx, τy, τz]` applied over each step (N, N·m).
    pub inner_input: Vec<f64>,
    /// Inner-rate record: 1.0 where a rotor limit was hit.
    pub inner_saturated: Vec<f64>,
}

fn push3(col: &mut Vec<f64>, v: &Vec3) {
    col.extend_from_slice(v.as_slice());
}

impl Log {
    /// An empty log with room for `rows` rows and `inner` inner records.
    pub fn with_capacity(rows: usize, inner: usize) -> Self {
        let v = |w: usize| Vec::with_capacity(rows * w);
        Log {
            t: v(1),
            x: v(3),
            x_ref: v(3),
            v: v(3),
            v_ref: v(3),
            q: v(4),
            euler: v(3),
            euler_ref: v(3),
            omega: v(3),
            thrust: v(1),
            torque: v(3),
            f_ext: v(3),
            tau_ext: v(3),
            f_hat: v(3),
            delta_hat: v(3),
            cog: v(3),
            mass: v(1),
            inner_t: Vec::with_capacity(inner),
            inner_input: Vec::with_capacity(inner * 4),
            inner_saturated: Vec::with_capacity(inner),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn push_row(
        &mut self,
        t: f64,
        s: &State,
        r: &RefPoint,
        att_ref: &Vec3,
        u: &Input,
        ctrl: &dyn Controller,
        dist: &Disturbance,
        plant: &mut Plant,
    ) {
        self.t.push(t);
        push3(&mut self.x, &s.x);
        push3(&mut self.x_ref, &r.pos);
        push3(&mut self.v, &s.v);
        push3(&mut self.v_ref, &r.vel);
        let q = s.q.quaternion();
        self.q.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        push3(&mut self.euler, &s.euler());
        push3(&mut self.euler_ref, att_ref);
        push3(&mut self.omega, &s.omega);
        self.thrust.push(u.thrust);
        push3(&mut self.torque, &u.torque);
        push3(&mut self.f_ext, &dist.force(t, &s.v));
        push3(&mut self.tau_ext, &dist.torque(t));
        let est = ctrl.estimates();
        push3(&mut self.f_hat, &est.moment);
        push3(&mut self.delta_hat, &est.internal);
        let held = plant.payload_held(t);
        let mp = plant.mass_properties(t, held);
        push3(&mut self.cog, &mp.cog);
        self.mass.push(mp.mass);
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

    /// Every per-row column as `(name, width, data)`, in a fixed order (CSV, bindings).
    pub fn columns(&self) -> Vec<(&'static str, usize, &[f64])> {
        vec![
            ("t", 1, &self.t),
            ("x", 3, &self.x),
            ("x_ref", 3, &self.x_ref),
            ("v", 3, &self.v),
            ("v_ref", 3, &self.v_ref),
            ("q", 4, &self.q),
            ("euler", 3, &self.euler),
            ("euler_ref", 3, &self.euler_ref),
            ("omega", 3, &self.omega),
            ("thrust", 1, &self.thrust),
            ("torque", 3, &self.torque),
            ("f_ext", 3, &self.f_ext),
            ("tau_ext", 3, &self.tau_ext),
            ("f_hat", 3, &self.f_hat),
            ("delta_hat", 3, &self.delta_hat),
            ("cog", 3, &self.cog),
            ("mass", 1, &self.mass),
        ]
    }

    /// The log as CSV text with a header row (`x_0, x_1, x_2, …` for vector columns).
    pub fn to_csv(&self) -> String {
        let cols = self.columns();
        let mut out = String::new();
        let header: Vec<String> = cols
            .iter()
            .flat_map(|(n, w, _)| {
                if *w == 1 {
                    vec![n.to_string()]
                } else {
                    (0..*w).map(|i| format!("{n}_{i}")).collect()
                }
            })
            .collect();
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
