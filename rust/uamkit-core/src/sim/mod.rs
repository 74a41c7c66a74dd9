//! The multi-rate closed loop (SPEC §6) and its columnar log.
//!
//! For each outer index `k` (t_k = k·outer_dt): read the state, outer update with
//! `X_d(t_k)`, (ideal attitude: set `q = q(Φ_r)`, `Ω = 0`), log every `log_dt`, then,
//! unless it is the last index, `inner_per_outer` times: inner update, actuators, one RK4
//! plant step with `(f, τ)` held. Disturbances are evaluated at the RK4 stage times;
//! steps are split at disturbance steps and at `t_grasp`.

use rayon::prelude::*;

use crate::control::{Controller, Nominal, OuterCommand};
use crate::disturbance::Disturbance;
use crate::math::{quat_from_euler, Vec3};
use crate::plant::{Actuators, Input, Loads, Plant, State, StateBounds};
use crate::scenario::Scenario;
use crate::trajectory::Trajectory;
use crate::{Error, Result};

mod log;

pub use log::Log;

/// Options of a run beyond the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimOptions {
    /// Also record the input applied at every inner step (`Log::inner_*`).
    pub record_inputs: bool,
    /// Divergence bounds.
    pub bounds: StateBounds,
}

/// Everything a run needs, built (and validated) from a [`Scenario`].
#[derive(Debug, Clone)]
pub struct Setup {
    /// The plant.
    pub plant: Plant,
    /// The actuators.
    pub actuators: Actuators,
    /// External disturbances.
    pub disturbance: Disturbance,
    /// The position reference.
    pub trajectory: Trajectory,
    /// Nominal data for the controllers.
    pub nominal: Nominal,
    /// Initial state.
    pub initial: State,
}

impl Setup {
    /// Builds every part of the scenario (validating it).
    pub fn new(sc: &Scenario) -> Result<Setup> {
        sc.validate()?;
        let plant = Plant::new(&sc.plant, &sc.arm, &sc.payload)?;
        let nominal = Nominal {
            mass: plant.total_mass(),
            inertia: Vec3::from(sc.plant.body_inertia),
            gravity: sc.plant.gravity,
        };
        let i = &sc.initial;
        let initial = State {
            x: Vec3::from(i.position),
            v: Vec3::from(i.velocity),
            q: quat_from_euler(&Vec3::from(i.euler)),
            omega: Vec3::from(i.omega),
        };
        Ok(Setup {
            actuators: Actuators::new(&sc.plant.actuators)?,
            disturbance: sc.disturbance.build_for(sc.duration)?,
            trajectory: sc.trajectory.build()?,
            plant,
            nominal,
            initial,
        })
    }
}

/// Runs a scenario with its own controller.
pub fn simulate(sc: &Scenario) -> Result<Log> {
    simulate_opts(sc, &SimOptions::default())
}

/// Runs a scenario with its own controller and the given options.
pub fn simulate_opts(sc: &Scenario, opts: &SimOptions) -> Result<Log> {
    let setup = Setup::new(sc)?;
    let mut ctrl = sc.controller.build(&setup.nominal)?;
    run(sc, setup, ctrl.as_mut(), opts)
}

/// Runs a scenario with a caller-supplied controller (its gains in the scenario are
/// ignored).
pub fn simulate_with(sc: &Scenario, ctrl: &mut dyn Controller, opts: &SimOptions) -> Result<Log> {
    let setup = Setup::new(sc)?;
    run(sc, setup, ctrl, opts)
}

/// Runs many scenarios in parallel (rayon); results in input order.
pub fn run_batch(scenarios: &[Scenario]) -> Vec<Result<Log>> {
    scenarios.par_iter().map(simulate).collect()
}

/// Loads from the scenario's disturbance, evaluated at stage times; a stage at the very
/// end of a step sees the left limit, so steps starting at a discontinuity switch exactly.
struct StepLoads<'a> {
    dist: &'a Disturbance,
    t_end: f64,
}

impl Loads for StepLoads<'_> {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        let te = if t >= self.t_end {
            prev_float(self.t_end)
        } else {
            t
        };
        (self.dist.force(te, &x.v), self.dist.torque(te))
    }
}

fn prev_float(t: f64) -> f64 {
    if t > 0.0 {
        f64::from_bits(t.to_bits() - 1)
    } else if t == 0.0 {
        -f64::MIN_POSITIVE
    } else {
        f64::from_bits(t.to_bits() + 1)
    }
}

/// Snaps `t` to a breakpoint within 1e-9 s, so that grid times hit event times exactly.
fn snap(t: f64, bps: &[f64]) -> f64 {
    for &b in bps {
        if (t - b).abs() <= 1e-9 * b.abs().max(1.0) {
            return b;
        }
    }
    t
}

fn diverged(t: f64, s: &State, bounds: &StateBounds) -> Result<()> {
    match s.check(bounds) {
        None => Ok(()),
        Some((variable, value, bound)) => Err(Error::divergence(
            t,
            variable,
            value,
            bound,
            s.to_vector().into(),
        )),
    }
}

fn run(sc: &Scenario, setup: Setup, ctrl: &mut dyn Controller, opts: &SimOptions) -> Result<Log> {
    let Setup {
        mut plant,
        mut actuators,
        disturbance,
        trajectory,
        initial,
        ..
    } = setup;
    ctrl.reset();
    actuators.reset();
    let h = sc.rates.inner_dt;
    let dt_outer = sc.rates.outer_dt;
    let n_inner = sc.inner_per_outer();
    let n_outer = sc.outer_steps();
    let per_log = sc.outer_per_log();
    let ideal = sc.plant.ideal_attitude;
    let mut bps = disturbance.breakpoints();
    if sc.payload.mass > 0.0 && sc.payload.t_grasp > 0.0 {
        bps.push(sc.payload.t_grasp);
    }
    bps.retain(|b| *b > 0.0 && *b < sc.duration);
    bps.sort_by(f64::total_cmp);

    let mut log = Log::with_capacity(
        n_outer / per_log + 1,
        if opts.record_inputs {
            n_outer * n_inner
        } else {
            0
        },
    );
    let mut s = initial;
    diverged(0.0, &s, &opts.bounds)?;
    let mut last_input = Input::default();
    for k in 0..=n_outer {
        let t_k = snap(k as f64 * dt_outer, &bps);
        let reference = trajectory.eval(t_k);
        let OuterCommand {
            thrust, attitude, ..
        } = ctrl
            .outer(&s.measured(t_k), &reference, dt_outer)
            .map_err(|e| at_time(e, t_k))?;
        if !thrust.is_finite() || !attitude.iter().all(|a| a.is_finite()) {
            return Err(Error::Controller {
                t: t_k,
                message: format!(
                    "non-finite outer command: thrust {thrust}, attitude {attitude:?}"
                ),
            });
        }
        if ideal {
            s.q = quat_from_euler(&attitude);
            s.omega = Vec3::zeros();
        }
        let log_row = k % per_log == 0;
        if k == n_outer {
            if log_row {
                log.push_row(
                    t_k,
                    &s,
                    &reference,
                    &attitude,
                    &last_input,
                    ctrl,
                    &disturbance,
                    &mut plant,
                );
            }
            break;
        }
        // Inner grid anchored on the outer ticks: t_k + j h, ending exactly at t_{k+1}.
        let t_next = snap((k + 1) as f64 * dt_outer, &bps);
        for j in 0..n_inner {
            let t_a = if j == 0 {
                t_k
            } else {
                snap(t_k + j as f64 * h, &bps)
            };
            let t_b = if j + 1 == n_inner {
                t_next
            } else {
                snap(t_k + (j + 1) as f64 * h, &bps)
            };
            let torque = ctrl
                .inner(&s.measured(t_a), h)
                .map_err(|e| at_time(e, t_a))?;
            if !torque.iter().all(|v| v.is_finite()) {
                return Err(Error::Controller {
                    t: t_a,
                    message: format!("non-finite torque {torque:?}"),
                });
            }
            let u = actuators.apply(&Input { thrust, torque }, h);
            last_input = u;
            if j == 0 && log_row {
                log.push_row(
                    t_k,
                    &s,
                    &reference,
                    &attitude,
                    &u,
                    ctrl,
                    &disturbance,
                    &mut plant,
                );
            }
            if opts.record_inputs {
                log.push_inner(t_a, &u, actuators.saturated());
            }
            // Split the step at any event strictly inside (t_a, t_b).
            let mut t0 = t_a;
            for &b in bps.iter().filter(|b| **b > t_a && **b < t_b) {
                let mut loads = StepLoads {
                    dist: &disturbance,
                    t_end: b,
                };
                s = plant.step_to(t0, b, &s, &u, &mut loads)?;
                t0 = b;
            }
            let mut loads = StepLoads {
                dist: &disturbance,
                t_end: t_b,
            };
            s = plant.step_to(t0, t_b, &s, &u, &mut loads)?;
            if ideal {
                s.q = quat_from_euler(&attitude);
                s.omega = Vec3::zeros();
            }
            diverged(t_b, &s, &opts.bounds)?;
        }
    }
    Ok(log)
}

fn at_time(e: Error, t: f64) -> Error {
    match e {
        Error::Controller { message, .. } => Error::Controller { t, message },
        other => other,
    }
}

#[cfg(test)]
mod tests;
