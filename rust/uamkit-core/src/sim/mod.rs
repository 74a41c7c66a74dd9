//! The multi-rate closed loop (SPEC §6), built from open parts.
//!
//! For each outer index `k` (`t_k = k·outer_dt`): read the state, outer update with
//! `X_d(t_k)`, (ideal attitude: hold `q = q(Φ_r)`, `Ω = 0`), log every `log_dt`, then,
//! unless it is the last index, `inner_per_outer` times: inner update, actuators, one
//! plant step with `(f, τ)` held. How a plant step is taken (event splits, left limits,
//! ideal attitude, divergence) is the [`Stepper`]'s, shared with `uamkit.Plant` and the
//! FMUs; the time grid is [`clock`]'s; controller updates are [`schedule`]'s.
//!
//! ```
//! # #[cfg(feature = "scenario")] {
//! use uamkit_core::scenario::Scenario;
//! use uamkit_core::sim::{Parts, SimOptions};
//! use uamkit_core::trajectory::RefPoint;
//! use uamkit_core::math::Vec3;
//! use uamkit_core::plant::HeldLoads;
//!
//! // The paper's vehicle and controller, a reference and loads of our own.
//! let mut sc = Scenario::builtin("hover").unwrap();
//! sc.duration = 2.0;
//! let parts = Parts::from_scenario(&sc)
//!     .unwrap()
//!     .with_reference(|t: f64| RefPoint::fixed(Vec3::new(0.0, 0.0, 1.0 + 0.1 * t), 0.0))
//!     .with_loads(HeldLoads { force: Vec3::new(0.5, 0.0, 0.0), torque: Vec3::zeros() });
//! let mut ctrl = sc.controller.build(&parts.nominal).unwrap();
//! let log = parts.run(ctrl.as_mut(), &sc.rates, sc.duration, &SimOptions::default()).unwrap();
//! assert_eq!(log.len(), 201);
//! # }
//! ```

use crate::control::arm::ArmController;
use crate::control::{Controller, Nominal};
use crate::math::Vec3;
use crate::plant::{Actuators, Input, Plant, State, StateBounds};
use crate::Result;
#[cfg(feature = "scenario")]
use crate::{
    disturbance::Disturbance,
    math::quat_from_euler,
    scenario::{Scenario, Validated},
    trajectory::Trajectory,
};
use run::Run;

mod arm_loop;
#[cfg(feature = "parallel")]
pub mod batch;
pub mod budget;
mod cancel;
#[cfg(feature = "scenario")]
pub mod fleet;
mod inner_stats;
#[cfg(feature = "parallel")]
mod lockstep;
mod log;
mod parts;
#[cfg(feature = "scenario")]
pub mod replay;
mod run;
mod sample;
mod stepper;

pub use crate::clock::schedule::{inner_update, outer_update, Rates, Schedule};
/// The time grid, the rates and the controller updates (moved to [`crate::clock`]).
pub use crate::clock::{self, schedule};
pub use crate::clock::{Clock, Events, SubSteps, Ticks, GRID_TOL, RATIO_TOL};
/// The sensor models (moved to [`crate::sensors`]).
pub use crate::sensors;
pub use crate::sensors::{Reading, SensorSpec, Sensors};
pub use arm_loop::{joint_input, joint_model, joint_reference};
#[cfg(feature = "parallel")]
pub use batch::{run_batch, run_batch_cancellable, run_batch_with};
pub use cancel::Cancel;
pub use inner_stats::{in_window, InnerStats, WINDOW_TOL};
pub use log::{columns_markdown, Column, Log, COLUMNS};
pub use parts::{FnLoads, LoadModel, Reference};
pub use sample::{JointSample, Sample};
pub use stepper::{check_divergence, step_lanes, step_lanes_into, LaneJob, Stepper};

/// Options of a run beyond the scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimOptions {
    /// Also record the input applied at every inner step (`Log::inner_*`).
    pub record_inputs: bool,
    /// Divergence bounds.
    pub bounds: StateBounds,
    /// Polled once per outer period; once set, the run returns `Error::Interrupted`.
    pub cancel: Cancel,
    /// Start `T0` of the metric window (SPEC §6b), s: the run's [`Log::inner_stats`]
    /// count the inner steps from `T0` on. The scenario's `[metrics] from` by
    /// [`SimOptions::for_scenario`]; 0 (the default): the whole run.
    pub metrics_from: f64,
}

#[cfg(feature = "scenario")]
impl SimOptions {
    /// These options with the metric window of `sc` (`[metrics] from`).
    pub fn for_scenario(&self, sc: &Scenario) -> SimOptions {
        SimOptions {
            metrics_from: sc.metrics.from,
            ..self.clone()
        }
    }
}

#[cfg(feature = "scenario")]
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
    /// The sensors (`None`: the controllers see the true state).
    pub sensors: Option<SensorSpec>,
}

#[cfg(feature = "scenario")]
impl Setup {
    /// Builds every part of the scenario (validating it).
    pub fn new(sc: &Scenario) -> Result<Setup> {
        Setup::from_validated(&sc.validated()?)
    }

    /// Builds every part of a validated scenario, without checking its fields again.
    pub fn from_validated(v: &Validated<'_>) -> Result<Setup> {
        let sc = v.scenario();
        let plant = Plant::from_validated(&sc.plant, &sc.arm, &sc.payload)?;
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
            sensors: sc.sensors.as_ref().map(|c| c.resolve()),
            actuators: Actuators::from_validated(&sc.plant.actuators)?,
            disturbance: sc.disturbance.build_validated(sc.duration)?,
            trajectory: sc.trajectory.build_validated(),
            plant,
            nominal,
            initial,
        })
    }
}

#[cfg(feature = "scenario")]
impl Setup {
    /// A [`Stepper`] of this set-up's plant (a clone) from its initial state over
    /// `[0, t_end]` s, split at the disturbance's breakpoints and checked against
    /// `bounds`: the plant of the run without its controllers (step it with
    /// [`Setup::disturbance`] as the loads). Errors: those of [`Stepper::new`].
    pub fn stepper(&self, t_end: f64, bounds: StateBounds) -> Result<Stepper> {
        Stepper::new(
            self.plant.clone(),
            self.initial,
            self.disturbance.breakpoints(),
            0.0,
            t_end,
            bounds,
        )
    }
}

/// A validated scenario a run's parts may come from (none without the `scenario`
/// feature).
#[cfg(feature = "scenario")]
type Trusted<'a> = Validated<'a>;
#[cfg(not(feature = "scenario"))]
type Trusted<'a> = std::convert::Infallible;

/// Whether `spec` is the validated sensors' spec of `v`.
#[cfg(feature = "scenario")]
fn vouches_for_sensors(v: &Trusted<'_>, spec: &SensorSpec) -> bool {
    v.vouches_for(spec)
}
#[cfg(not(feature = "scenario"))]
fn vouches_for_sensors(v: &Trusted<'_>, _: &SensorSpec) -> bool {
    match *v {}
}

/// Whether `arm` is the validated arm of `v`.
#[cfg(feature = "scenario")]
fn vouches_for_arm(v: &Trusted<'_>, arm: &crate::arm::ArmConfig) -> bool {
    v.scenario().arm == *arm
}
#[cfg(not(feature = "scenario"))]
fn vouches_for_arm(v: &Trusted<'_>, _: &crate::arm::ArmConfig) -> bool {
    match *v {}
}

/// The parts of a closed loop: a plant with its actuators and initial state, a reference
/// `R` and loads `L` of any kind, and the nominal data the controller is built with.
#[derive(Debug, Clone)]
pub struct Parts<R, L> {
    /// The plant.
    pub plant: Plant,
    /// The actuators.
    pub actuators: Actuators,
    /// Initial state.
    pub initial: State,
    /// The position reference.
    pub reference: R,
    /// The external loads.
    pub loads: L,
    /// Nominal data for the controllers.
    pub nominal: Nominal,
    /// The sensors between plant and controllers (`None`: the true state, no delay).
    pub sensors: Option<SensorSpec>,
}

#[cfg(feature = "scenario")]
impl Parts<Trajectory, Disturbance> {
    /// The scenario's parts (validates the scenario).
    pub fn from_scenario(sc: &Scenario) -> Result<Self> {
        Ok(Setup::new(sc)?.into())
    }

    /// The parts of a validated scenario (its fields not checked again).
    pub fn from_validated(v: &Validated<'_>) -> Result<Self> {
        Ok(Setup::from_validated(v)?.into())
    }
}

#[cfg(feature = "scenario")]
impl From<Setup> for Parts<Trajectory, Disturbance> {
    fn from(s: Setup) -> Self {
        Parts {
            plant: s.plant,
            actuators: s.actuators,
            initial: s.initial,
            reference: s.trajectory,
            loads: s.disturbance,
            nominal: s.nominal,
            sensors: s.sensors,
        }
    }
}

impl<R: Reference, L: LoadModel> Parts<R, L> {
    /// The same parts with another reference.
    pub fn with_reference<R2: Reference>(self, reference: R2) -> Parts<R2, L> {
        Parts {
            plant: self.plant,
            actuators: self.actuators,
            initial: self.initial,
            reference,
            loads: self.loads,
            nominal: self.nominal,
            sensors: self.sensors,
        }
    }

    /// The same parts with other loads.
    pub fn with_loads<L2: LoadModel>(self, loads: L2) -> Parts<R, L2> {
        Parts {
            plant: self.plant,
            actuators: self.actuators,
            initial: self.initial,
            reference: self.reference,
            loads,
            nominal: self.nominal,
            sensors: self.sensors,
        }
    }

    /// Runs the closed loop with `ctrl` for `duration` s at `rates`.
    pub fn run(
        self,
        ctrl: &mut dyn Controller,
        rates: &Rates,
        duration: f64,
        opts: &SimOptions,
    ) -> Result<Log> {
        let mut log = Log::default();
        self.run_into(ctrl, rates, duration, opts, &mut log)?;
        Ok(log)
    }

    /// Runs the closed loop into `log`; on an error `log` holds every row logged before
    /// it (e.g. up to a divergence). A torque-actuated arm runs the scenario's arm
    /// controller (`arm.controller`, [`Parts::run_into_arm`] for another).
    pub fn run_into(
        self,
        ctrl: &mut dyn Controller,
        rates: &Rates,
        duration: f64,
        opts: &SimOptions,
        log: &mut Log,
    ) -> Result<()> {
        self.run_into_arm(ctrl, None, rates, duration, opts, log)
    }

    /// [`Parts::run_into`] with the arm controller `arm` of a torque-actuated arm (SPEC
    /// §11; `None`: the one of the plant's `arm.controller`). With a prescribed arm `arm`
    /// is not used.
    pub fn run_into_arm(
        self,
        ctrl: &mut dyn Controller,
        arm: Option<&mut dyn ArmController>,
        rates: &Rates,
        duration: f64,
        opts: &SimOptions,
        log: &mut Log,
    ) -> Result<()> {
        let schedule = Schedule::new(rates, duration)?;
        self.run_scheduled(ctrl, arm, &schedule, duration, opts, log, None)
    }

    /// [`Parts::run_into_arm`] for the rates and duration of the validated scenario `v`
    /// (its schedule). Sensors equal to `v`'s and the arm controller of an arm equal to
    /// `v`'s are not validated again; other ones (parts changed by the caller) are.
    #[cfg(feature = "scenario")]
    pub fn run_validated(
        self,
        ctrl: &mut dyn Controller,
        arm: Option<&mut dyn ArmController>,
        v: &Validated<'_>,
        opts: &SimOptions,
        log: &mut Log,
    ) -> Result<()> {
        let duration = v.scenario().duration;
        self.run_scheduled(ctrl, arm, v.schedule(), duration, opts, log, Some(v))
    }

    /// The run on `schedule` (of `duration` s); `trusted`: the validated scenario these
    /// parts may come from (what it vouches for is not checked again).
    #[allow(clippy::too_many_arguments)]
    fn run_scheduled(
        self,
        ctrl: &mut dyn Controller,
        arm: Option<&mut dyn ArmController>,
        schedule: &Schedule,
        duration: f64,
        opts: &SimOptions,
        log: &mut Log,
        trusted: Option<&Trusted<'_>>,
    ) -> Result<()> {
        let mut p = self.prepare(schedule, duration, opts, trusted)?;
        let actuated = p.stepper.plant().floating().is_some();
        let arm: Option<&mut dyn ArmController> = match (arm, actuated) {
            (_, false) => None,
            (Some(a), true) => Some(a),
            (None, true) => p
                .own_arm
                .as_mut()
                .map(|a| &mut **a as &mut dyn ArmController),
        };
        run_loop(
            &mut p.stepper,
            &mut p.actuators,
            &mut p.reference,
            &mut p.loads,
            ctrl,
            arm,
            schedule,
            opts,
            p.sensors.as_mut(),
            log,
        )
    }

    /// What a run on `schedule` (of `duration` s) owns besides its controller: the
    /// stepper, the sensors and (for a torque-actuated arm) the arm controller of the
    /// plant's `arm.controller`; `trusted` as in [`Parts::run_scheduled`].
    fn prepare(
        self,
        schedule: &Schedule,
        duration: f64,
        opts: &SimOptions,
        trusted: Option<&Trusted<'_>>,
    ) -> Result<Prepared<R, L>> {
        let rates = &schedule.rates;
        let Parts {
            plant,
            actuators,
            initial,
            reference,
            loads,
            sensors,
            ..
        } = self;
        let gravity = plant.config().gravity;
        let sensors = match sensors {
            Some(spec) if trusted.is_some_and(|v| vouches_for_sensors(v, &spec)) => Some(
                Sensors::from_validated(&spec, rates.inner_dt, 0.0, gravity)?,
            ),
            Some(spec) => Some(Sensors::new(&spec, rates.inner_dt, 0.0, gravity)?),
            None => None,
        };
        let stepper = Stepper::new(plant, initial, loads.events(), 0.0, duration, opts.bounds)?;
        let own_arm = match stepper.plant().floating() {
            None => None,
            Some(_) => {
                let config = stepper.plant().arm_config();
                Some(if trusted.is_some_and(|v| vouches_for_arm(v, config)) {
                    config.controller.build_validated()
                } else {
                    config.controller.build()?
                })
            }
        };
        Ok(Prepared {
            stepper,
            actuators,
            reference,
            loads,
            sensors,
            own_arm,
        })
    }
}

/// The owned pieces of a run besides its controller ([`Parts::prepare`]).
pub(crate) struct Prepared<R, L> {
    pub stepper: Stepper,
    pub actuators: Actuators,
    pub reference: R,
    pub loads: L,
    pub sensors: Option<Sensors>,
    /// The arm controller of a torque-actuated arm's `arm.controller`.
    pub own_arm: Option<Box<dyn ArmController>>,
}

#[cfg(feature = "scenario")]
/// Runs a scenario with its own controller.
pub fn simulate(sc: &Scenario) -> Result<Log> {
    simulate_opts(sc, &SimOptions::default())
}

#[cfg(feature = "scenario")]
/// Runs a scenario with its own controller and the given options.
pub fn simulate_opts(sc: &Scenario, opts: &SimOptions) -> Result<Log> {
    let mut log = Log::default();
    simulate_into(sc, None, opts, &mut log)?;
    Ok(log)
}

#[cfg(feature = "scenario")]
/// Runs a scenario with a caller-supplied controller (its gains in the scenario are
/// ignored).
pub fn simulate_with(sc: &Scenario, ctrl: &mut dyn Controller, opts: &SimOptions) -> Result<Log> {
    let mut log = Log::default();
    simulate_into(sc, Some(ctrl), opts, &mut log)?;
    Ok(log)
}

#[cfg(feature = "scenario")]
/// Runs a scenario (with `ctrl`, or the scenario's own controller) into `log`, its
/// metric window the scenario's (`[metrics] from`, in place of `opts.metrics_from`); on
/// an error `log` holds every row logged before it.
pub fn simulate_into(
    sc: &Scenario,
    ctrl: Option<&mut dyn Controller>,
    opts: &SimOptions,
    log: &mut Log,
) -> Result<()> {
    simulate_into_arm(sc, ctrl, None, opts, log)
}

#[cfg(feature = "scenario")]
/// [`simulate_into`] with the arm controller `arm` of a torque-actuated arm (`None`: the
/// scenario's `arm.controller`; not used with a prescribed arm).
pub fn simulate_into_arm(
    sc: &Scenario,
    ctrl: Option<&mut dyn Controller>,
    arm: Option<&mut dyn ArmController>,
    opts: &SimOptions,
    log: &mut Log,
) -> Result<()> {
    let v = sc.validated()?;
    let parts = Parts::from_validated(&v)?;
    let mut own;
    let ctrl = match ctrl {
        Some(c) => c,
        None => {
            own = v.controller(&parts.nominal);
            own.as_mut()
        }
    };
    parts.run_validated(ctrl, arm, &v, &opts.for_scenario(sc), log)
}

/// The reading at tick `t` (s): the sensors' (sampled now, delivered by their latency)
/// or, without sensors, the true state with the true specific force. `u_prev` is the
/// input held over the step that ends at `t` (the accelerometer's `Ẍ`).
fn sense<L: LoadModel + ?Sized>(
    sensors: Option<&mut Sensors>,
    stepper: &mut Stepper,
    loads: &mut L,
    t: f64,
    u_prev: &Input,
) -> Result<Reading> {
    let xdd = stepper.acceleration(t, u_prev, loads)?;
    let s = *stepper.state();
    match sensors {
        Some(se) => se.measure(t, &s, &xdd),
        None => {
            let g = stepper.plant().config().gravity;
            Ok(Reading {
                measured: s.measured(t),
                gyro: s.omega,
                accel: s.q.inverse_transform_vector(&(xdd + g * Vec3::z())),
            })
        }
    }
}

/// The closed loop over prepared parts (see the module docs); rows go into `log`.
///
/// With `sensors`, the controllers see [`Sensors::measure`] at every inner tick (the
/// outer update and the first inner update of a period share the tick's reading);
/// without, the true state. In ideal-attitude mode the attitude is the controller's
/// command, not a sensed state: after the hold the reading's attitude and rates are the
/// held ones, as without sensors. Each logged row keeps the reading of its tick
/// ([`Sample::sensed`]); the metrics stay against the true state.
#[allow(clippy::too_many_arguments)]
pub fn run_loop<R: Reference + ?Sized, L: LoadModel + ?Sized>(
    stepper: &mut Stepper,
    actuators: &mut Actuators,
    reference: &mut R,
    loads: &mut L,
    ctrl: &mut dyn Controller,
    arm: Option<&mut dyn ArmController>,
    schedule: &Schedule,
    opts: &SimOptions,
    sensors: Option<&mut Sensors>,
    log: &mut Log,
) -> Result<()> {
    let mut run = Run::start(
        stepper, actuators, reference, loads, ctrl, arm, schedule, opts, sensors, log,
    )?;
    while let Some(p) = run.next_step()? {
        let result = run.stepper.step(p.t_a, p.t_b, &p.u, &mut *run.loads);
        run.after_step(&p, result)?;
    }
    Ok(())
}

#[cfg(all(test, feature = "scenario"))]
mod tests;

#[cfg(all(test, feature = "scenario", feature = "parallel"))]
mod metrics_tests;

#[cfg(all(test, feature = "scenario"))]
mod arm_tests;
