//! The columnar simulation log (SPEC §6): a passive sink of [`Sample`]s, one row per
//! `log_dt`, each column a flat row-major `Vec<f64>` (width 1, 3 or 4) so that bindings
//! can hand them out without copying. Which columns exist, their names, units and widths
//! come from the one table [`COLUMNS`] below (name, unit, frame, width and how to read a
//! column from a sample): the Rust log, its CSV, the Python arrays and the column
//! reference in the docs are all made from it.

use super::inner_stats::InnerStats;
use super::sample::Sample;
use crate::math::Vec3;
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
    /// ([`Column::component_names`](Column::component_names): `t, x_x, x_y,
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

/// One logged column.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// Name (CSV prefix, Python key).
    pub name: &'static str,
    /// Number of components per row.
    pub width: usize,
    /// SI unit of the components.
    pub unit: &'static str,
    /// Frame of a vector (`W`, `B`) or `-`.
    pub frame: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Names of the components (`width` of them; empty for a scalar): `x, y, z` for a
    /// vector, `w, x, y, z` for the quaternion (scalar first), `phi, theta, psi` for ZYX
    /// Euler angles. See [`Column::component_names`].
    pub components: &'static [&'static str],
    /// Appends the column's components of a sample to `out`.
    pub(crate) push: fn(&Sample, &mut Vec<f64>),
    /// The column's data in a [`Log`] (`rows × width`, row-major).
    pub data: fn(&Log) -> &Vec<f64>,
    pub(crate) data_mut: fn(&mut Log) -> &mut Vec<f64>,
}

/// Components of a 3-vector.
pub const XYZ: &[&str] = &["x", "y", "z"];
/// Components of a quaternion, scalar first.
pub const WXYZ: &[&str] = &["w", "x", "y", "z"];
/// Components of ZYX Euler angles `[φ, θ, ψ]`.
pub const EULER: &[&str] = &["phi", "theta", "psi"];

impl Column {
    /// The one naming of a column's components, used by the CSV and Parquet files, the
    /// sweep tables and the CLI: the column name for a scalar, else `{name}_{component}`
    /// (`x_x, x_y, x_z`; `q_w, q_x, q_y, q_z`; `euler_phi, euler_theta, euler_psi`).
    pub fn component_names(&self) -> Vec<String> {
        component_names(self.name, self.components)
    }
}

/// `name` for no components, else `{name}_{c}` for each component `c`.
pub fn component_names(name: &str, components: &[&str]) -> Vec<String> {
    if components.is_empty() {
        vec![name.to_string()]
    } else {
        components.iter().map(|c| format!("{name}_{c}")).collect()
    }
}

fn v3(out: &mut Vec<f64>, v: &Vec3) {
    out.extend_from_slice(v.as_slice());
}

/// The per-row columns of the log, in order.
pub const COLUMNS: &[Column] = &[
    Column {
        name: "t",
        data: |l| &l.t,
        data_mut: |l| &mut l.t,
        width: 1,
        components: &[],
        unit: "s",
        frame: "-",
        doc: "time",
        push: |s, o| o.push(s.t),
    },
    Column {
        name: "x",
        data: |l| &l.x,
        data_mut: |l| &mut l.x,
        width: 3,
        components: XYZ,
        unit: "m",
        frame: "W",
        doc: "position X of the body origin O",
        push: |s, o| v3(o, &s.state.x),
    },
    Column {
        name: "x_ref",
        data: |l| &l.x_ref,
        data_mut: |l| &mut l.x_ref,
        width: 3,
        components: XYZ,
        unit: "m",
        frame: "W",
        doc: "position reference X_d",
        push: |s, o| v3(o, &s.reference.pos),
    },
    Column {
        name: "v",
        data: |l| &l.v,
        data_mut: |l| &mut l.v,
        width: 3,
        components: XYZ,
        unit: "m/s",
        frame: "W",
        doc: "velocity V of O",
        push: |s, o| v3(o, &s.state.v),
    },
    Column {
        name: "v_ref",
        data: |l| &l.v_ref,
        data_mut: |l| &mut l.v_ref,
        width: 3,
        components: XYZ,
        unit: "m/s",
        frame: "W",
        doc: "velocity reference V_d",
        push: |s, o| v3(o, &s.reference.vel),
    },
    Column {
        name: "q",
        data: |l| &l.q,
        data_mut: |l| &mut l.q,
        width: 4,
        components: WXYZ,
        unit: "-",
        frame: "B→W",
        doc: "attitude quaternion, scalar first [w, x, y, z]",
        push: |s, o| {
            let q = s.state.q.quaternion();
            o.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        },
    },
    Column {
        name: "euler",
        data: |l| &l.euler,
        data_mut: |l| &mut l.euler,
        width: 3,
        components: EULER,
        unit: "rad",
        frame: "-",
        doc: "ZYX Euler angles [φ, θ, ψ] of q",
        push: |s, o| v3(o, &s.euler),
    },
    Column {
        name: "euler_ref",
        data: |l| &l.euler_ref,
        data_mut: |l| &mut l.euler_ref,
        width: 3,
        components: EULER,
        unit: "rad",
        frame: "-",
        doc: "the controller's attitude reference Φ_r",
        push: |s, o| v3(o, &s.attitude_ref),
    },
    Column {
        name: "omega",
        data: |l| &l.omega,
        data_mut: |l| &mut l.omega,
        width: 3,
        components: XYZ,
        unit: "rad/s",
        frame: "B",
        doc: "body rates Ω",
        push: |s, o| v3(o, &s.state.omega),
    },
    Column {
        name: "thrust",
        data: |l| &l.thrust,
        data_mut: |l| &mut l.thrust,
        width: 1,
        components: &[],
        unit: "N",
        frame: "B",
        doc: "total thrust f (along +z_B) applied over the next inner step",
        push: |s, o| o.push(s.input.thrust),
    },
    Column {
        name: "torque",
        data: |l| &l.torque,
        data_mut: |l| &mut l.torque,
        width: 3,
        components: XYZ,
        unit: "N·m",
        frame: "B",
        doc: "control torques τ applied over the next inner step",
        push: |s, o| v3(o, &s.input.torque),
    },
    Column {
        name: "f_ext",
        data: |l| &l.f_ext,
        data_mut: |l| &mut l.f_ext,
        width: 3,
        components: XYZ,
        unit: "N",
        frame: "W",
        doc: "external force on O (profile + wind drag)",
        push: |s, o| v3(o, &s.f_ext),
    },
    Column {
        name: "tau_ext",
        data: |l| &l.tau_ext,
        data_mut: |l| &mut l.tau_ext,
        width: 3,
        components: XYZ,
        unit: "N·m",
        frame: "B",
        doc: "external pure moment",
        push: |s, o| v3(o, &s.tau_ext),
    },
    Column {
        name: "f_hat",
        data: |l| &l.f_hat,
        data_mut: |l| &mut l.f_hat,
        width: 3,
        components: XYZ,
        unit: "N·m",
        frame: "B",
        doc: "the controller's external-moment estimate (DOB f̂ / baseline τ̂)",
        push: |s, o| v3(o, &s.estimates.moment),
    },
    Column {
        name: "delta_hat",
        data: |l| &l.delta_hat,
        data_mut: |l| &mut l.delta_hat,
        width: 3,
        components: XYZ,
        unit: "m/s²",
        frame: "-",
        doc: "the controller's internal-disturbance estimate (Δ̂ / baseline d̂)",
        push: |s, o| v3(o, &s.estimates.internal),
    },
    Column {
        name: "cog",
        data: |l| &l.cog,
        data_mut: |l| &mut l.cog,
        width: 3,
        components: XYZ,
        unit: "m",
        frame: "B",
        doc: "CoG offset r from O",
        push: |s, o| v3(o, &s.mass.cog),
    },
    Column {
        name: "mass",
        data: |l| &l.mass,
        data_mut: |l| &mut l.mass,
        width: 1,
        components: &[],
        unit: "kg",
        frame: "-",
        doc: "total mass M",
        push: |s, o| o.push(s.mass.mass),
    },
    Column {
        name: "x_m",
        data: |l| &l.x_m,
        data_mut: |l| &mut l.x_m,
        width: 3,
        components: XYZ,
        unit: "m",
        frame: "W",
        doc: "measured position X_m the controllers see (= x without [sensors])",
        push: |s, o| v3(o, &s.sensed.measured.x),
    },
    Column {
        name: "v_m",
        data: |l| &l.v_m,
        data_mut: |l| &mut l.v_m,
        width: 3,
        components: XYZ,
        unit: "m/s",
        frame: "W",
        doc: "measured velocity V_m the controllers see (= v without [sensors])",
        push: |s, o| v3(o, &s.sensed.measured.v),
    },
    Column {
        name: "q_m",
        data: |l| &l.q_m,
        data_mut: |l| &mut l.q_m,
        width: 4,
        components: WXYZ,
        unit: "-",
        frame: "B→W",
        doc: "measured or estimated attitude the controllers see, [w, x, y, z] (= q without [sensors])",
        push: |s, o| {
            let q = s.sensed.measured.q.quaternion();
            o.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        },
    },
    Column {
        name: "euler_m",
        data: |l| &l.euler_m,
        data_mut: |l| &mut l.euler_m,
        width: 3,
        components: EULER,
        unit: "rad",
        frame: "-",
        doc: "ZYX Euler angles of q_m (= euler without [sensors])",
        push: |s, o| v3(o, &s.sensed.measured.euler),
    },
    Column {
        name: "omega_m",
        data: |l| &l.omega_m,
        data_mut: |l| &mut l.omega_m,
        width: 3,
        components: XYZ,
        unit: "rad/s",
        frame: "B",
        doc: "measured body rates the controllers see: gyro, less the estimator's bias in `estimated` mode (= omega without [sensors])",
        push: |s, o| v3(o, &s.sensed.measured.omega),
    },
    Column {
        name: "acc_m",
        data: |l| &l.acc_m,
        data_mut: |l| &mut l.acc_m,
        width: 3,
        components: XYZ,
        unit: "m/s²",
        frame: "B",
        doc: "accelerometer: specific force Rᵀ(Ẍ + g e3) at O, delivered now (without [sensors]: the true one)",
        push: |s, o| v3(o, &s.sensed.accel),
    },
];

/// The column reference as a Markdown table (for the docs; a test keeps
/// `docs/model.md` in step with it).
pub fn columns_markdown() -> String {
    let mut out =
        String::from("| column | width | unit | frame | meaning |\n|---|---|---|---|---|\n");
    for c in COLUMNS {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            c.name, c.width, c.unit, c.frame, c.doc
        ));
    }
    out
}

#[cfg(test)]
mod component_tests {
    use super::*;

    #[test]
    fn every_column_names_each_component_once() {
        let mut seen = std::collections::HashSet::new();
        for c in COLUMNS {
            let names = c.component_names();
            assert_eq!(names.len(), c.width, "{}", c.name);
            assert_eq!(c.components.len(), if c.width == 1 { 0 } else { c.width });
            for n in names {
                assert!(seen.insert(n.clone()), "{n} twice");
            }
        }
        let q = COLUMNS.iter().find(|c| c.name == "q").unwrap();
        assert_eq!(q.component_names(), ["q_w", "q_x", "q_y", "q_z"]);
        let e = COLUMNS.iter().find(|c| c.name == "euler").unwrap();
        assert_eq!(
            e.component_names(),
            ["euler_phi", "euler_theta", "euler_psi"]
        );
    }

    #[test]
    fn the_csv_header_is_the_component_names() {
        let sc = crate::scenario::Scenario::builtin("hover")
            .unwrap()
            .with_override("duration", "0.05")
            .unwrap();
        let log = crate::sim::simulate(&sc).unwrap();
        let csv = log.to_csv();
        let header = csv.lines().next().unwrap();
        assert!(header.starts_with("t,x_x,x_y,x_z,x_ref_x,"), "{header}");
        assert!(header.contains(",q_w,q_x,q_y,q_z,euler_phi,euler_theta,euler_psi,"));
        let n: usize = COLUMNS.iter().map(|c| c.width).sum();
        assert_eq!(header.split(',').count(), n);
        assert_eq!(csv.lines().nth(1).unwrap().split(',').count(), n);
    }
}
