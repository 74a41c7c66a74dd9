//! The reference FMU (`uamkit_reference`, SPEC §6): the core's shipped position
//! references ([`TrajectoryConfig`] built into a [`Trajectory`]) evaluated at the
//! FMU's time. It has no state: the outputs at a communication point `t` are
//! `Trajectory::eval(t)`, the very function the native closed loop samples.

use uamkit_core::trajectory::{Trajectory, TrajectoryConfig};

use super::{put3, Stop};
use crate::vars::{ModelKind, MAX_WAYPOINTS};

/// Value layout of the reference model.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceLayout {
    x_d: usize,
    v_d: usize,
    a_d: usize,
    yaw_d: usize,
    trajectory: usize,
    center: usize,
    radius: usize,
    omega: usize,
    climb_rate: usize,
    a: usize,
    yaw: usize,
    waypoint_count: usize,
    waypoint_x: usize,
    waypoint_y: usize,
    waypoint_z: usize,
    waypoint_t: usize,
}

impl ReferenceLayout {
    /// The layout from the reference table.
    pub fn new() -> Self {
        let t = ModelKind::Reference.table();
        ReferenceLayout {
            x_d: t.vr("X_d"),
            v_d: t.vr("V_d"),
            a_d: t.vr("A_d"),
            yaw_d: t.vr("yaw_d"),
            trajectory: t.vr("trajectory"),
            center: t.vr("center"),
            radius: t.vr("radius"),
            omega: t.vr("omega"),
            climb_rate: t.vr("climb_rate"),
            a: t.vr("a"),
            yaw: t.vr("yaw"),
            waypoint_count: t.vr("waypoint_count"),
            waypoint_x: t.vr("waypoint_x"),
            waypoint_y: t.vr("waypoint_y"),
            waypoint_z: t.vr("waypoint_z"),
            waypoint_t: t.vr("waypoint_t"),
        }
    }
}

impl Default for ReferenceLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// The core's trajectory configuration described by the parameters in `values`.
pub fn trajectory_config(values: &[f64]) -> Result<TrajectoryConfig, String> {
    let l = ReferenceLayout::new();
    let c3 = |at: usize| [values[at], values[at + 1], values[at + 2]];
    let yaw = values[l.yaw];
    let (center, radius, omega) = (c3(l.center), values[l.radius], values[l.omega]);
    Ok(match values[l.trajectory] {
        1.0 => TrajectoryConfig::Paper,
        2.0 => TrajectoryConfig::Hover {
            position: center,
            yaw,
        },
        3.0 => TrajectoryConfig::Circle {
            center,
            radius,
            omega,
            yaw,
        },
        4.0 => TrajectoryConfig::Helix {
            climb_rate: values[l.climb_rate],
            center,
            radius,
            omega,
            yaw,
        },
        5.0 => TrajectoryConfig::FigureEight {
            a: values[l.a],
            center,
            omega,
            yaw,
        },
        6.0 => {
            let n = values[l.waypoint_count];
            if !(2.0..=MAX_WAYPOINTS as f64).contains(&n) || n.fract() != 0.0 {
                return Err(format!(
                    "invalid value for `waypoint_count`: {n} (expected an integer in [2, {MAX_WAYPOINTS}])"
                ));
            }
            let n = n as usize;
            TrajectoryConfig::Waypoints {
                points: (0..n)
                    .map(|i| {
                        [
                            values[l.waypoint_x + i],
                            values[l.waypoint_y + i],
                            values[l.waypoint_z + i],
                        ]
                    })
                    .collect(),
                times: values[l.waypoint_t..l.waypoint_t + n].to_vec(),
                yaw,
            }
        }
        other => {
            return Err(format!(
                "invalid value for `trajectory`: {other} (expected 1 = paper, 2 = hover, 3 = circle, 4 = helix, 5 = figure_eight or 6 = waypoints)"
            ))
        }
    })
}

/// The core's error message with its field names turned into the FMU's parameter names
/// (`trajectory.radius` -> `radius`, `trajectory.times[2]` -> `waypoint_t[3]`).
fn fmu_message(core: &str) -> String {
    let mut msg = core.replace("`trajectory.position", "`center");
    for (field, name) in [("times", "waypoint_t"), ("points", "waypoint_x/y/z")] {
        let key = format!("`trajectory.{field}[");
        while let Some(at) = msg.find(&key) {
            let rest = &msg[at + key.len()..];
            let Some(end) = rest.find(']') else { break };
            let Ok(i) = rest[..end].parse::<usize>() else {
                break;
            };
            let after = rest[end + 1..].to_string();
            msg = format!("{}`{name}[{}]{after}", &msg[..at], i + 1);
        }
        msg = msg.replace(&format!("`trajectory.{field}"), &format!("`{name}"));
    }
    msg.replace("`trajectory.", "`")
}

/// The reference model while stepping.
#[derive(Debug, Clone)]
pub struct ReferenceRun {
    lay: ReferenceLayout,
    trajectory: Trajectory,
}

impl ReferenceRun {
    /// Builds the trajectory from the parameters in `values` (validated by the core).
    pub fn new(values: &[f64]) -> Result<ReferenceRun, String> {
        let config = trajectory_config(values)?;
        let trajectory = config.build().map_err(|e| fmu_message(&e.to_string()))?;
        Ok(ReferenceRun {
            lay: ReferenceLayout::new(),
            trajectory,
        })
    }

    /// Writes the reference at time `t` (s) into the outputs.
    pub fn write_outputs(&self, t: f64, values: &mut [f64]) {
        let l = self.lay;
        let r = self.trajectory.eval(t);
        put3(values, l.x_d, &r.pos);
        put3(values, l.v_d, &r.vel);
        put3(values, l.a_d, &r.acc);
        values[l.yaw_d] = r.yaw;
    }

    /// One communication step to `t0 + step`: writes the outputs there (nothing to
    /// integrate; a non-finite result, which the core's references cannot produce for
    /// finite parameters, stops the step).
    pub fn do_step(&mut self, t0: f64, step: f64, values: &mut [f64]) -> Result<(), Stop> {
        let t = t0 + step;
        let r = self.trajectory.eval(t);
        if let Some(x) = r
            .pos
            .iter()
            .chain(r.vel.iter())
            .chain(r.acc.iter())
            .find(|x| !x.is_finite())
        {
            return Err(Stop {
                t_ok: t0,
                reason: format!("the reference at t = {t} s is not finite ({x})"),
            });
        }
        self.write_outputs(t, values);
        Ok(())
    }
}
