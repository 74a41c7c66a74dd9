//! The columnar simulation log (SPEC §6): a passive sink of [`Sample`]s, one row per
//! `log_dt`, each column a flat row-major `Vec<f64>` (width 1, 3 or 4) so that bindings
//! can hand them out without copying. Which columns exist, their names, units and widths
//! come from the one table [`COLUMNS`] below (name, unit, frame, width and how to read a
//! column from a sample): the Rust log, its CSV, the Python arrays and the column
//! reference in the docs are all made from it.

use nalgebra::UnitQuaternion;

use super::inner_stats::InnerStats;
use super::sample::{JointSample, Sample};
use crate::arm::MAX_JOINTS;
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
    /// Joint angles `θ` of a torque-actuated arm, rad (`rows × joints`).
    pub theta: Vec<f64>,
    /// Joint rates `θ̇`, rad/s.
    pub theta_dot: Vec<f64>,
    /// Joint reference `θ_r` (`arm.joints`), rad.
    pub theta_ref: Vec<f64>,
    /// Encoder angles `θ_m` the arm controller saw, rad.
    pub theta_m: Vec<f64>,
    /// Joint rates `θ̇_m` the arm controller saw, rad/s.
    pub theta_dot_m: Vec<f64>,
    /// Commanded joint torques `τ_cmd`, N·m.
    pub tau_joint_cmd: Vec<f64>,
    /// Applied joint torques `clamp(τ_cmd, ±τ_max)`, N·m.
    pub tau_joint: Vec<f64>,
    /// 1.0 where a joint drive saturates.
    pub joint_saturated: Vec<f64>,
    /// 1.0 where a joint is beyond a soft limit.
    pub joint_limit: Vec<f64>,
    /// Number of torque-actuated joints `n`: the width of the per-joint columns (0 with a
    /// prescribed arm: the log then has none of them).
    pub joints: usize,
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
        Self::with_capacity_joints(rows, inner, 0)
    }

    /// An empty log of `joints` torque-actuated joints (0: a prescribed arm) with room for
    /// `rows` rows and `inner` inner records.
    pub fn with_capacity_joints(rows: usize, inner: usize, joints: usize) -> Self {
        let mut log = Log {
            joints,
            ..Log::default()
        };
        for c in COLUMNS {
            (c.data_mut)(&mut log).reserve_exact(rows * c.width_for(joints));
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

    /// Every per-row column as `(name, width, data)`, in the order of [`COLUMNS`]; the
    /// per-joint columns only with a torque-actuated arm, `joints` wide.
    pub fn columns(&self) -> Vec<(&'static str, usize, &[f64])> {
        self.present()
            .map(|c| (c.name, c.width_for(self.joints), (c.data)(self).as_slice()))
            .collect()
    }

    /// The columns of [`COLUMNS`] this log has (the per-joint ones only with joints).
    fn present(&self) -> impl Iterator<Item = &'static Column> {
        let joints = self.joints;
        COLUMNS.iter().filter(move |c| !c.per_joint || joints > 0)
    }

    /// The log taken apart without copying: every per-row column of [`COLUMNS`] with its
    /// data, then the inner-rate record as `inner_t` (1), `inner_input` (4) and
    /// `inner_saturated` (1).
    pub fn into_columns(mut self) -> Vec<(&'static str, usize, Vec<f64>)> {
        let joints = self.joints;
        let mut out: Vec<_> = self
            .present()
            .map(|c| {
                let w = c.width_for(joints);
                (c.name, w, std::mem::take((c.data_mut)(&mut self)))
            })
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
        let header: Vec<String> = self
            .present()
            .flat_map(|c| c.component_names_for(self.joints))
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
    /// A per-joint column of the torque-actuated arm (SPEC §11): one component per joint
    /// (`theta_1, …, theta_n`, see [`JOINTS`]); `width` is 0 and a log's width is its
    /// joint count [`Log::joints`], so a prescribed run (`n = 0`) has none of it.
    pub per_joint: bool,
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
/// Components of a per-joint column, 1-based as the joints' names in the docs and the
/// FMU (`theta_1` is the first actuated joint); a log of `n` joints has the first `n`.
pub const JOINTS: &[&str] = &["1", "2", "3", "4", "5", "6", "7", "8"];

impl Column {
    /// The one naming of a column's components, used by the CSV and Parquet files, the
    /// sweep tables and the CLI: the column name for a scalar, else `{name}_{component}`
    /// (`x_x, x_y, x_z`; `q_w, q_x, q_y, q_z`; `euler_phi, euler_theta, euler_psi`).
    ///
    /// A per-joint column names every possible joint ([`JOINTS`]); a log of `n` joints
    /// has the first `n` ([`Column::component_names_for`]).
    pub fn component_names(&self) -> Vec<String> {
        component_names(self.name, self.components)
    }

    /// The component names of this column in a log of `joints` joints: those of
    /// [`Column::component_names`], for a per-joint column the first `joints` (none
    /// for a prescribed arm).
    pub fn component_names_for(&self, joints: usize) -> Vec<String> {
        if self.per_joint {
            let n = joints.min(self.components.len());
            self.components[..n]
                .iter()
                .map(|c| format!("{}_{c}", self.name))
                .collect()
        } else {
            self.component_names()
        }
    }

    /// The width of this column in a log of `joints` joints.
    pub fn width_for(&self, joints: usize) -> usize {
        if self.per_joint {
            joints
        } else {
            self.width
        }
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

/// Appends a quaternion scalar first: `w, x, y, z`.
fn quat(out: &mut Vec<f64>, q: &UnitQuaternion<f64>) {
    let q = q.quaternion();
    out.extend_from_slice(&[q.w, q.i, q.j, q.k]);
}

/// Appends the first `n` entries of a per-joint field of the sample's joints (nothing
/// with a prescribed arm).
fn joints(out: &mut Vec<f64>, s: &Sample, field: fn(&JointSample) -> &[f64; MAX_JOINTS]) {
    if let Some(j) = &s.joints {
        out.extend_from_slice(&field(j)[..j.n]);
    }
}

/// The [`COLUMNS`] table: one [`Column`] per `name [components] unit frame: doc => push;`,
/// its data the [`Log`] field `name`, its width the number of components (1 for a scalar,
/// `[]`); the components [`JOINTS`] make a per-joint column (width 0).
macro_rules! columns {
    (@width []) => { 1 };
    (@width JOINTS) => { 0 };
    (@width $components:ident) => { $components.len() };
    (@per_joint JOINTS) => { true };
    (@per_joint $components:tt) => { false };
    (@components []) => { &[] };
    (@components $components:ident) => { $components };
    ($($name:ident $components:tt $unit:literal $frame:literal: $doc:literal => $push:expr;)*) => {
        [$(Column {
            name: stringify!($name),
            data: |l| &l.$name,
            data_mut: |l| &mut l.$name,
            width: columns!(@width $components),
            components: columns!(@components $components),
            unit: $unit,
            frame: $frame,
            doc: $doc,
            per_joint: columns!(@per_joint $components),
            push: $push,
        },)*]
    };
}

/// The per-row columns of the log, in order ([`columns!`]: `name [components] unit
/// frame: doc => push`).
pub const COLUMNS: &[Column] = &columns! {
    t [] "s" "-":
        "time"
        => |s, o| o.push(s.t);
    x XYZ "m" "W":
        "position X of the body origin O"
        => |s, o| v3(o, &s.state.x);
    x_ref XYZ "m" "W":
        "position reference X_d"
        => |s, o| v3(o, &s.reference.pos);
    v XYZ "m/s" "W":
        "velocity V of O"
        => |s, o| v3(o, &s.state.v);
    v_ref XYZ "m/s" "W":
        "velocity reference V_d"
        => |s, o| v3(o, &s.reference.vel);
    q WXYZ "-" "B→W":
        "attitude quaternion, scalar first [w, x, y, z]"
        => |s, o| quat(o, &s.state.q);
    euler EULER "rad" "-":
        "ZYX Euler angles [φ, θ, ψ] of q"
        => |s, o| v3(o, &s.euler);
    euler_ref EULER "rad" "-":
        "the controller's attitude reference Φ_r"
        => |s, o| v3(o, &s.attitude_ref);
    omega XYZ "rad/s" "B":
        "body rates Ω"
        => |s, o| v3(o, &s.state.omega);
    thrust [] "N" "B":
        "total thrust f (along +z_B) applied over the next inner step"
        => |s, o| o.push(s.input.thrust);
    torque XYZ "N·m" "B":
        "control torques τ applied over the next inner step"
        => |s, o| v3(o, &s.input.torque);
    f_ext XYZ "N" "W":
        "external force on O (profile + wind drag)"
        => |s, o| v3(o, &s.f_ext);
    tau_ext XYZ "N·m" "B":
        "external pure moment"
        => |s, o| v3(o, &s.tau_ext);
    f_hat XYZ "N·m" "B":
        "the controller's external-moment estimate (DOB f̂ / baseline τ̂)"
        => |s, o| v3(o, &s.estimates.moment);
    delta_hat XYZ "m/s²" "-":
        "the controller's internal-disturbance estimate (Δ̂ / baseline d̂)"
        => |s, o| v3(o, &s.estimates.internal);
    cog XYZ "m" "B":
        "CoG offset r from O"
        => |s, o| v3(o, &s.mass.cog);
    mass [] "kg" "-":
        "total mass M"
        => |s, o| o.push(s.mass.mass);
    x_m XYZ "m" "W":
        "measured position X_m the controllers see (= x without [sensors])"
        => |s, o| v3(o, &s.sensed.measured.x);
    v_m XYZ "m/s" "W":
        "measured velocity V_m the controllers see (= v without [sensors])"
        => |s, o| v3(o, &s.sensed.measured.v);
    q_m WXYZ "-" "B→W":
        "measured or estimated attitude the controllers see, [w, x, y, z] (= q without [sensors])"
        => |s, o| quat(o, &s.sensed.measured.q);
    euler_m EULER "rad" "-":
        "ZYX Euler angles of q_m (= euler without [sensors])"
        => |s, o| v3(o, &s.sensed.measured.euler);
    omega_m XYZ "rad/s" "B":
        "measured body rates the controllers see: gyro, less the estimator's bias in `estimated` mode (= omega without [sensors])"
        => |s, o| v3(o, &s.sensed.measured.omega);
    acc_m XYZ "m/s²" "B":
        "accelerometer: specific force Rᵀ(Ẍ + g e3) at O, delivered now (without [sensors]: the true one)"
        => |s, o| v3(o, &s.sensed.accel);
    theta JOINTS "rad" "-":
        "joint angles θ of the torque-actuated arm (SPEC §11; absent with a prescribed arm)"
        => |s, o| joints(o, s, |j| &j.theta);
    theta_dot JOINTS "rad/s" "-":
        "joint rates θ̇"
        => |s, o| joints(o, s, |j| &j.theta_dot);
    theta_ref JOINTS "rad" "-":
        "joint reference θ_r (arm.joints)"
        => |s, o| joints(o, s, |j| &j.theta_ref);
    theta_m JOINTS "rad" "-":
        "encoder angles θ_m the arm controller saw (= theta without [sensors])"
        => |s, o| joints(o, s, |j| &j.theta_m);
    theta_dot_m JOINTS "rad/s" "-":
        "joint rates θ̇_m the arm controller saw (= theta_dot without [sensors])"
        => |s, o| joints(o, s, |j| &j.theta_dot_m);
    tau_joint_cmd JOINTS "N·m" "-":
        "commanded joint torques τ_cmd, held over the next inner step"
        => |s, o| joints(o, s, |j| &j.tau_cmd);
    tau_joint JOINTS "N·m" "-":
        "applied joint torques clamp(τ_cmd, ±τ_max)"
        => |s, o| joints(o, s, |j| &j.tau);
    joint_saturated JOINTS "-" "-":
        "1 where the joint drive saturates (|τ_cmd| > τ_max), else 0"
        => |s, o| joints(o, s, |j| &j.saturated);
    joint_limit JOINTS "-" "-":
        "1 where the joint is beyond a soft limit (arm.drive.limits), else 0"
        => |s, o| joints(o, s, |j| &j.at_limit);
};

/// The column reference as a Markdown table (for the docs; a test keeps
/// `docs/model.md` in step with it).
pub fn columns_markdown() -> String {
    let mut out =
        String::from("| column | width | unit | frame | meaning |\n|---|---|---|---|---|\n");
    for c in COLUMNS {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            c.name,
            if c.per_joint {
                "n".to_string()
            } else {
                c.width.to_string()
            },
            c.unit,
            c.frame,
            c.doc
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
            if c.per_joint {
                assert_eq!(
                    (c.width, names.len()),
                    (0, crate::arm::MAX_JOINTS),
                    "{}",
                    c.name
                );
                assert_eq!(
                    c.component_names_for(2),
                    [format!("{}_1", c.name), format!("{}_2", c.name)]
                );
                assert!(c.component_names_for(0).is_empty());
                continue;
            }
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
