//! The closed loop of [`super::run_loop`] as a resumable run: [`Run::next_step`] does
//! everything up to the next plant step and returns it, [`Run::after_step`] takes the
//! step's result. The one-vehicle loop alternates the two around
//! [`Stepper::step`]; a batch ([`super::lanes`]) interleaves many runs and takes their
//! plant steps together in lanes ([`step_lanes`](super::step_lanes)). Both are the same
//! loop, so their logs are the same bit for bit.

use super::arm_loop::ArmLoop;
use super::{
    budget, inner_update, outer_update, sense, InnerStats, JointSample, LoadModel, Log, Reference,
    Sample, Schedule, SimOptions, Stepper, SubSteps,
};
use crate::control::arm::ArmController;
use crate::control::{Controller, OuterCommand};
use crate::plant::{Actuators, Input, State};
use crate::sensors::encoders::Encoders;
use crate::sensors::{Reading, Sensors};
use crate::trajectory::RefPoint;
use crate::Result;

/// The plant step a run waits for: from `t_a` to `t_b` (s) with `u` held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pending {
    pub t_a: f64,
    pub t_b: f64,
    pub u: Input,
}

/// Where a run is within the current outer period.
#[derive(Debug, Clone, Copy)]
struct Period {
    t_k: f64,
    r: RefPoint,
    log_row: bool,
    reading: Option<Reading>,
    cmd: OuterCommand,
    grid: SubSteps,
    /// The next sub-step.
    j: u64,
    /// The inner torque of the pending step (for the step statistics).
    torque: crate::math::Vec3,
}

/// One closed-loop run in progress (module docs); its parts are borrowed.
pub(crate) struct Run<'p, 'c, 'a, R: Reference + ?Sized, L: LoadModel + ?Sized> {
    pub stepper: &'p mut Stepper,
    actuators: &'p mut Actuators,
    reference: &'p mut R,
    pub loads: &'p mut L,
    ctrl: &'p mut (dyn Controller + 'c),
    arm: Option<ArmLoop<'a>>,
    schedule: &'p Schedule,
    opts: &'p SimOptions,
    sensors: Option<&'p mut Sensors>,
    log: &'p mut Log,
    last_input: Input,
    /// The next outer index.
    k: usize,
    period: Option<Period>,
}

impl<'p, 'c, 'a, R: Reference + ?Sized, L: LoadModel + ?Sized> Run<'p, 'c, 'a, R, L> {
    /// Starts the run (see [`super::run_loop`]): resets the controllers and actuators,
    /// checks the memory budget and prepares `log`.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        stepper: &'p mut Stepper,
        actuators: &'p mut Actuators,
        reference: &'p mut R,
        loads: &'p mut L,
        ctrl: &'p mut (dyn Controller + 'c),
        arm: Option<&'a mut dyn ArmController>,
        schedule: &'p Schedule,
        opts: &'p SimOptions,
        sensors: Option<&'p mut Sensors>,
        log: &'p mut Log,
    ) -> Result<Self> {
        ctrl.reset();
        actuators.reset();
        let arm = match arm {
            Some(a) if stepper.actuated() => {
                let encoders = match sensors.as_deref() {
                    // Validated with the sensors' spec when they were made, for their step.
                    Some(se) if se.step() == schedule.rates.inner_dt => {
                        Encoders::from_validated(&se.spec().encoders, se.step(), 0.0)?
                    }
                    Some(se) => Encoders::new(&se.spec().encoders, schedule.rates.inner_dt, 0.0)?,
                    None => Encoders::exact(),
                };
                ArmLoop::new(a, stepper, encoders)
            }
            _ => None,
        };
        if stepper.actuated() && arm.is_none() {
            return Err(crate::Error::invalid(
                "arm.controller",
                "none",
                "an arm controller for the torque-actuated arm (arm.actuation = \"torque\")",
            ));
        }
        let n_outer = schedule.outer_steps;
        let rows = n_outer / schedule.outer_per_log + 1;
        let inner = if opts.record_inputs {
            n_outer * schedule.inner_per_outer
        } else {
            0
        };
        if log.is_empty() {
            budget::check(schedule, opts.record_inputs, stepper.joint_count())?;
            *log = Log::with_capacity_joints(rows, inner, stepper.joint_count());
            log.inner_stats = InnerStats::new(opts.metrics_from);
        }
        Ok(Run {
            stepper,
            actuators,
            reference,
            loads,
            ctrl,
            arm,
            schedule,
            opts,
            sensors,
            log,
            last_input: Input::default(),
            k: 0,
            period: None,
        })
    }

    /// Runs the loop up to the next plant step and returns it; `None` when the run is
    /// complete (the last row logged). After `Some`, call [`Run::after_step`] with the
    /// step's result before calling this again.
    #[inline]
    pub fn next_step(&mut self) -> Result<Option<Pending>> {
        let h = self.schedule.rates.inner_dt;
        loop {
            if let Some(p) = &self.period {
                if p.j < p.grid.count() {
                    break;
                }
            }
            match self.begin_period()? {
                Some(p) => self.period = Some(p),
                None => return Ok(None),
            }
        }
        // The period in place (no copy of it per step), beside the other fields.
        let p = self.period.as_mut().expect("a period with steps left");
        let j = p.j;
        let (t_a, t_b) = self.stepper.substep(&p.grid, j);
        let meas = match self.sensors.as_deref_mut() {
            None => self.stepper.state().measured(t_a),
            Some(_) if j == 0 => p
                .reading
                .map_or_else(|| self.stepper.state().measured(t_a), |r| r.measured),
            Some(se) => sense(Some(se), self.stepper, self.loads, t_a, &self.last_input)?.measured,
        };
        let torque = inner_update(self.ctrl, &meas, h)?;
        let u = self.actuators.apply(
            &Input {
                thrust: p.cmd.thrust,
                torque,
            },
            h,
        );
        self.last_input = u;
        if let Some(al) = self.arm.as_mut() {
            al.update(t_a, h, &meas.q, self.stepper)?;
        }
        p.torque = torque;
        if let Some(sensed) = p.reading.filter(|_| j == 0 && p.log_row) {
            let row = Row {
                t_k: p.t_k,
                r: p.r,
                attitude_ref: p.cmd.attitude,
                u,
                sensed,
                joints: self.arm.as_ref().map(|al| al.sample(self.stepper)),
            };
            self.record(&row);
        }
        if self.opts.record_inputs {
            self.log.push_inner(t_a, &u, self.actuators.saturated());
        }
        Ok(Some(Pending { t_a, t_b, u }))
    }

    /// Takes the result of the pending step (the stepper already advanced on `Ok`).
    #[inline]
    pub fn after_step(&mut self, step: &Pending, result: Result<()>) -> Result<()> {
        result?;
        let p = self.period.as_mut().expect("a pending step");
        p.j += 1;
        self.log.inner_stats.push(
            step.t_a,
            step.t_b,
            p.torque.into(),
            self.actuators.saturated(),
        );
        if let Some(al) = self.arm.as_ref() {
            let (peak, saturated) = al.step_stats(self.stepper);
            self.log.inner_stats.push_joints(step.t_a, peak, saturated);
        }
        Ok(())
    }

    /// Logs `row`: the state, the loads and the mass properties at its tick, the
    /// controller's estimates.
    fn record(&mut self, row: &Row) {
        let t_k = row.t_k;
        let s = *self.stepper.state();
        let (f_ext, tau_ext) = self.loads.loads(t_k, &s);
        let plant = self.stepper.plant_mut();
        let held = plant.payload_held(t_k);
        self.log.record(&Sample {
            t: t_k,
            state: s,
            euler: s.euler(),
            reference: row.r,
            attitude_ref: row.attitude_ref,
            input: row.u,
            f_ext,
            tau_ext,
            estimates: self.ctrl.estimates(),
            mass: plant.mass_properties(t_k, held),
            sensed: row.sensed,
            joints: row.joints,
        });
    }

    /// The outer part of the next outer index: reading, outer update, hold, the last row
    /// at the end (then `None`).
    fn begin_period(&mut self) -> Result<Option<Period>> {
        let schedule = self.schedule;
        let n_outer = schedule.outer_steps;
        let k = self.k;
        if k > n_outer {
            return Ok(None);
        }
        self.k += 1;
        let h = schedule.rates.inner_dt;
        let dt_outer = schedule.rates.outer_dt;
        let t_k = self.stepper.snap(schedule.outer_time(k), h);
        self.opts.cancel.check(t_k)?;
        let r = self.reference.at(t_k);
        let log_row = schedule.logs(k);
        // The tick's reading: needed by the controllers with sensors, by the log without.
        let mut reading = if self.sensors.is_some() || log_row {
            Some(sense(
                self.sensors.as_deref_mut(),
                self.stepper,
                self.loads,
                t_k,
                &self.last_input,
            )?)
        } else {
            None
        };
        let outer_meas = match (&self.sensors, &reading) {
            (Some(_), Some(rd)) => rd.measured,
            _ => self.stepper.state().measured(t_k),
        };
        let cmd = outer_update(self.ctrl, &outer_meas, &r, dt_outer)?;
        self.stepper.hold_attitude(&cmd.attitude);
        if let Some(rd) = reading.as_mut().filter(|_| self.stepper.ideal_attitude()) {
            // The measured position and velocity with the held attitude and Ω = 0.
            let (m, held) = (rd.measured, self.stepper.state());
            rd.measured = State {
                x: m.x,
                v: m.v,
                q: held.q,
                omega: held.omega,
            }
            .measured(t_k);
        }
        let mut p = Period {
            t_k,
            r,
            log_row,
            reading,
            cmd,
            grid: SubSteps::new(t_k, t_k, h),
            j: 0,
            torque: crate::math::Vec3::zeros(),
        };
        if k == n_outer {
            if let Some(sensed) = reading.filter(|_| log_row) {
                let joints = match self.arm.as_mut() {
                    Some(al) => {
                        al.observe(t_k, self.stepper);
                        Some(al.sample(self.stepper))
                    }
                    None => None,
                };
                self.record(&Row {
                    t_k,
                    r,
                    attitude_ref: cmd.attitude,
                    u: self.last_input,
                    sensed,
                    joints,
                });
            }
            self.k = n_outer + 1;
            self.period = None;
            return Ok(None);
        }
        // Inner grid anchored on the outer ticks: t_k + j h, ending exactly at t_{k+1}.
        let t_next = self.stepper.snap(schedule.outer_time(k + 1), h);
        p.grid = SubSteps::new(t_k, t_next, h);
        Ok(Some(p))
    }
}

/// A logged row: the tick `t_k`, what it takes from its outer period, the input `u`
/// applied over the next inner step, the reading `sensed` and the joints.
struct Row {
    t_k: f64,
    r: RefPoint,
    attitude_ref: crate::math::Vec3,
    u: Input,
    sensed: Reading,
    joints: Option<JointSample>,
}
