//! A fleet: `N` independent vehicles of one scenario structure, stepped together with
//! one action per vehicle — the engine of `uamkit.envs` (docs/envs.md).
//!
//! Each vehicle is the closed loop's own machinery without its controller: a
//! [`Stepper`] (event splits, left limits, divergence bounds), the scenario's
//! [`Disturbance`], its [`Sensors`] (when the scenario has `[sensors]`), its
//! [`Actuators`] and, for the body-rate action, the cascaded PID's rate loop
//! ([`Pid::rate_torque`]). One control step of `control_dt` s holds the action and covers
//! `control_dt / inner_dt` inner steps on the closed loop's grid ([`SubSteps`]):
//!
//! - `wrench`: `f = (1 + a₀) m g` (N; `a₀ = 0` is the exact hover thrust of the nominal
//!   total mass `m`), `τ_i = a_i τ_max,i` (N·m, B);
//! - `rotors` (`plant.actuators.type = "rotors"`): rotor thrust
//!   `T_i = T_min + (a_i + 1)/2 (T_max - T_min)` (N), through the rotor model (mixer,
//!   limits, motor lag);
//! - `rates`: `f` as for `wrench`, body-rate set point `Ω_sp,i = a_i Ω_max,i` (rad/s, B)
//!   tracked at every inner step by the PID's rate loop on the measured rates.
//!
//! Actions are clipped to `[-1, 1]`. After the step the vehicle is observed, rewarded and
//! checked: see [`FleetSpec`] for the observation, reward and termination. Vehicles are
//! independent, so stepping `N` of them equals stepping each alone, bit for bit, in any
//! order and on any number of threads.

use super::{check_divergence, step_lanes_into, LaneJob, Setup, Stepper};
use crate::clock::schedule::ratio;
use crate::clock::SubSteps;
use crate::control::{ControllerConfig, Measured, Pid, PidGains, RefPoint};
use crate::disturbance::{Disturbance, DisturbanceConfig};
use crate::lanes::Width;
use crate::math::{wrap_angle, Vec3};
use crate::plant::{ActuatorConfig, Actuators, Input, State, StateBounds};
use crate::scenario::{Scenario, Validated};
use crate::sensors::{SensorSpec, Sensors};
use crate::trajectory::Trajectory;
use crate::{Error, Result};

/// Components of one action.
pub const ACTION_DIM: usize = 4;

/// Observation components before the arm's joint angles (see [`FleetSpec`]).
pub const STATE_OBS: usize = 14;

/// What an action commands (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionKind {
    /// Normalised collective thrust + body torques.
    Wrench,
    /// Normalised rotor thrusts (needs the rotor actuator model).
    Rotors,
    /// Normalised collective thrust + body-rate set points (the PID's rate loop).
    Rates,
}

impl ActionKind {
    /// The accepted names.
    pub const NAMES: &'static [&'static str] = &["wrench", "rotors", "rates"];

    /// The kind called `name` (`field`: the name in errors).
    pub fn from_name(field: &str, name: &str) -> Result<Self> {
        match name {
            "wrench" => Ok(ActionKind::Wrench),
            "rotors" => Ok(ActionKind::Rotors),
            "rates" => Ok(ActionKind::Rates),
            _ => Err(Error::invalid(
                field,
                format!("{name:?}"),
                "one of \"wrench\", \"rotors\", \"rates\"",
            )),
        }
    }
}

/// What one action commands over a control step ([`Fleet::command`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Collective thrust (N) and body torques (N·m, B), held over the step (`wrench`,
    /// and `rotors` as the wrench of the rotor thrusts).
    Input(Input),
    /// Collective thrust (N) and body-rate set points (rad/s, B), tracked at every inner
    /// step by the cascaded PID's rate loop on the measured rates (`rates`).
    Rates {
        /// Collective thrust, N.
        thrust: f64,
        /// Body-rate set points, rad/s (B).
        rates: Vec3,
    },
}

/// Reward weights: `r = alive - position‖e_X‖ - velocity‖e_V‖ - tilt·θ - rate‖Ω‖ -
/// action‖a‖²` per control step, on the true state (`e_X = X - X_d` in m, `e_V = V - Ẋ_d`
/// in m/s, `θ` the angle between `z_B` and `z_W` in rad, `Ω` in rad/s, `a` the clipped
/// action).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Reward per step survived.
    pub alive: f64,
    /// Per m of position error.
    pub position: f64,
    /// Per m/s of velocity error.
    pub velocity: f64,
    /// Per rad of tilt.
    pub tilt: f64,
    /// Per rad/s of body rate.
    pub rate: f64,
    /// Per unit of squared action norm.
    pub action: f64,
}

/// The task of every vehicle of a fleet.
///
/// Observation (`STATE_OBS + 2 joints` values), all *measured* (what the controllers see:
/// the sensors' output when the scenario has `[sensors]`, else the true state):
/// `[X - X_d (m, W), V - Ẋ_d (m/s, W), q (w, x, y, z; body to world, w ≥ 0),
/// Ω (rad/s, B), wrap(ψ - ψ_d) (rad), arm joint angles (rad), arm joint rates (rad/s)]`
/// (the arm's prescribed joint states at the time of the observation).
///
/// Termination: a state beyond `bounds` (the core's divergence check; the state stays
/// the last one inside), `‖X - X_d‖ > max_distance` or tilt `> max_tilt` (true state).
/// Truncation: `duration / control_dt` steps taken without termination.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetSpec {
    /// What an action commands.
    pub action: ActionKind,
    /// Control step, s (a multiple of the scenario's `rates.inner_dt`).
    pub control_dt: f64,
    /// Episode length, s (a multiple of `control_dt`).
    pub duration: f64,
    /// The fixed target `(X_d in m, W; ψ_d in rad)`; `None`: the scenario's trajectory.
    pub target: Option<([f64; 3], f64)>,
    /// Body torque at `|a_i| = 1`, N·m (`wrench`).
    pub torque_max: [f64; 3],
    /// Body-rate set point at `|a_i| = 1`, rad/s (`rates`).
    pub rate_max: [f64; 3],
    /// Divergence bounds (terminate).
    pub bounds: StateBounds,
    /// Largest position error before termination, m (`inf`: none).
    pub max_distance: f64,
    /// Largest tilt before termination, rad (`inf`: none).
    pub max_tilt: f64,
    /// Reward weights.
    pub weights: Weights,
}

fn positive(field: &str, v: f64, unit: &str) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            v,
            format!("a finite number > 0 {unit}"),
        ))
    }
}

fn limit(field: &str, v: f64, unit: &str) -> Result<()> {
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            v,
            format!("a number > 0 {unit} (inf: no limit)"),
        ))
    }
}

impl FleetSpec {
    /// Checks every field against the scenario's inner step `inner_dt` (s); errors name
    /// `task.<field>`.
    pub fn validate(&self, inner_dt: f64) -> Result<()> {
        positive("task.control_dt", self.control_dt, "s")?;
        if ratio(self.control_dt, inner_dt).is_none() {
            return Err(Error::invalid(
                "task.control_dt",
                self.control_dt,
                format!("a whole multiple of the scenario's rates.inner_dt = {inner_dt} s"),
            ));
        }
        positive("task.duration", self.duration, "s")?;
        if ratio(self.duration, self.control_dt).is_none() {
            return Err(Error::invalid(
                "task.duration",
                self.duration,
                format!(
                    "a whole multiple of task.control_dt = {} s",
                    self.control_dt
                ),
            ));
        }
        if let Some((p, yaw)) = &self.target {
            for (i, x) in p.iter().enumerate() {
                if !x.is_finite() {
                    return Err(Error::invalid(
                        format!("task.target[{i}]"),
                        x,
                        "a finite position in m",
                    ));
                }
            }
            if !yaw.is_finite() {
                return Err(Error::invalid(
                    "task.target_yaw",
                    yaw,
                    "a finite angle in rad",
                ));
            }
        }
        for i in 0..3 {
            positive(&format!("task.torque_max[{i}]"), self.torque_max[i], "N·m")?;
            positive(&format!("task.rate_max[{i}]"), self.rate_max[i], "rad/s")?;
        }
        let b = &self.bounds;
        positive("task.bounds.position", b.position, "m")?;
        positive("task.bounds.velocity", b.velocity, "m/s")?;
        positive("task.bounds.rate", b.rate, "rad/s")?;
        limit("task.max_distance", self.max_distance, "m")?;
        limit("task.max_tilt", self.max_tilt, "rad")?;
        let w = &self.weights;
        for (name, v) in [
            ("alive", w.alive),
            ("position", w.position),
            ("velocity", w.velocity),
            ("tilt", w.tilt),
            ("rate", w.rate),
            ("action", w.action),
        ] {
            if !v.is_finite() {
                return Err(Error::invalid(
                    format!("task.weights.{name}"),
                    v,
                    "a finite number",
                ));
            }
        }
        Ok(())
    }

    /// Control steps per episode.
    pub fn steps(&self) -> u64 {
        ratio(self.duration, self.control_dt).unwrap_or(1) as u64
    }
}

/// What one control step of one vehicle returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The reward.
    pub reward: f64,
    /// Ended by the task (bounds, distance, tilt).
    pub terminated: bool,
    /// Ended by the time limit.
    pub truncated: bool,
}

/// The structure every vehicle of a fleet shares (checked at each rebuild).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Structure {
    joints: usize,
    inner_dt: f64,
    rotors: bool,
}

impl Structure {
    fn of(sc: &Scenario) -> Self {
        Structure {
            joints: sc.arm.joint_count(),
            inner_dt: sc.rates.inner_dt,
            rotors: matches!(sc.plant.actuators, ActuatorConfig::Rotors(_)),
        }
    }
}

/// One vehicle (module docs).
#[derive(Debug)]
struct Vehicle {
    stepper: Stepper,
    disturbance_config: DisturbanceConfig,
    disturbance: Disturbance,
    reference: Option<Trajectory>,
    sensor_spec: Option<SensorSpec>,
    sensors: Option<Sensors>,
    actuators: Actuators,
    rates: Option<Pid>,
    initial: State,
    /// `m g` of the nominal total mass, N.
    hover: f64,
    /// Rotor thrust limits, N.
    rotor_range: (f64, f64),
    h: f64,
    /// Control steps taken.
    k: u64,
    last_input: Input,
    measured: Measured,
    done: bool,
}

/// A control step of one vehicle in progress.
#[derive(Debug, Clone, Copy)]
struct Control {
    /// The clipped action.
    a: [f64; ACTION_DIM],
    command: Command,
    /// End of the control step, s.
    t_next: f64,
    grid: SubSteps,
    /// The next inner step.
    j: u64,
    diverged: bool,
}

/// Checks the `field` argument `actions`: `len` values (described by `expected()` in
/// the error), each finite (value `k` named `name(k)` in the error; the values are
/// clipped to `[-1, 1]` afterwards).
fn check_actions(
    field: &str,
    actions: &[f64],
    len: usize,
    expected: impl Fn() -> String,
    name: impl Fn(usize) -> String,
) -> Result<()> {
    if actions.len() != len {
        let got = format!("{} values", actions.len());
        return Err(Error::invalid(field, got, expected()));
    }
    if let Some(k) = actions.iter().position(|a| !a.is_finite()) {
        return Err(Error::invalid(
            name(k),
            actions[k],
            "a finite number (clipped to [-1, 1])",
        ));
    }
    Ok(())
}

/// Action `a` (any real numbers, at least [`ACTION_DIM`] of them) clipped to `[-1, 1]`.
fn clip(a: &[f64]) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| a[i].clamp(-1.0, 1.0))
}

/// SplitMix64's output function: a second seed from `seed` (for the turbulence).
fn mix(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Vehicle {
    /// A vehicle of scenario `sc` for `spec` (validated by the caller), not yet started;
    /// `validated`: `sc` as validated by the caller (`None`: validated here, after the
    /// vehicle's own checks).
    fn new(sc: &Scenario, validated: Option<&Validated<'_>>, spec: &FleetSpec) -> Result<Self> {
        if sc.plant.ideal_attitude {
            return Err(Error::invalid(
                "plant.ideal_attitude",
                true,
                "false (the env commands thrust and torques or rates, not an attitude)",
            ));
        }
        let rotor_range = match (&sc.plant.actuators, spec.action) {
            (ActuatorConfig::Rotors(r), _) => (r.thrust_min, r.thrust_max),
            (ActuatorConfig::Ideal, ActionKind::Rotors) => {
                return Err(Error::invalid(
                    "plant.actuators.type",
                    "\"ideal\"",
                    "\"rotors\" for the rotor-thrust action (task.action = \"rotors\")",
                ))
            }
            (ActuatorConfig::Ideal, _) => (0.0, 0.0),
        };
        let setup = match validated {
            Some(v) => Setup::from_validated(v)?,
            None => Setup::new(sc)?,
        };
        if setup.plant.actuated() {
            return Err(Error::invalid(
                "arm.actuation",
                "\"torque\"",
                "\"prescribed\" in the vector environment (it has no joint-torque action \
                 yet)",
            ));
        }
        let h = sc.rates.inner_dt;
        let rates = (spec.action == ActionKind::Rates).then(|| {
            let gains = match &sc.controller {
                ControllerConfig::Pid(g) => g.clone(),
                _ => PidGains::default(),
            };
            Pid::new(gains, setup.nominal)
        });
        let disturbance = sc.disturbance.build_for(spec.duration)?;
        let hover = setup.nominal.mass * setup.nominal.gravity;
        let stepper = Stepper::new(
            setup.plant,
            setup.initial,
            disturbance.breakpoints(),
            0.0,
            spec.duration,
            spec.bounds,
        )?;
        let measured = setup.initial.measured(0.0);
        Ok(Vehicle {
            stepper,
            disturbance_config: sc.disturbance.clone(),
            disturbance,
            reference: spec.target.is_none().then_some(setup.trajectory),
            sensor_spec: setup.sensors,
            sensors: None,
            actuators: setup.actuators,
            rates,
            initial: setup.initial,
            hover,
            rotor_range,
            h,
            k: 0,
            last_input: Input::default(),
            measured,
            done: true,
        })
    }

    /// Starts an episode at `initial` (default: the scenario's initial state) at `t = 0`,
    /// with `seed` for the sensors and the turbulence (default: the scenario's seeds).
    fn start(&mut self, spec: &FleetSpec, initial: Option<State>, seed: Option<u64>) -> Result<()> {
        let s = initial.unwrap_or(self.initial);
        check_divergence(0.0, &s, &spec.bounds)?;
        if let Some(seed) = seed {
            let wind_seed = mix(seed) & (i64::MAX as u64);
            if let Some(d) = self
                .disturbance_config
                .wind
                .as_mut()
                .and_then(|w| w.dryden.as_mut())
            {
                d.seed = wind_seed;
                self.disturbance = self.disturbance_config.build_for(spec.duration)?;
            }
            if let Some(sp) = self.sensor_spec.as_mut() {
                sp.seed = seed & (i64::MAX as u64);
            }
        }
        let g = self.stepper.plant().config().gravity;
        self.sensors = match &self.sensor_spec {
            Some(sp) => Some(Sensors::new(sp, self.h, 0.0, g)?),
            None => None,
        };
        self.stepper.reset(s);
        self.actuators.reset();
        if let Some(p) = self.rates.as_mut() {
            crate::control::Controller::reset(p);
        }
        self.k = 0;
        self.last_input = Input::default();
        self.measured = self.measure(0.0)?;
        self.done = false;
        Ok(())
    }

    /// What the controllers see at tick `t` (s): the sensors' reading (one call per inner
    /// tick, in order) or the true state.
    fn measure(&mut self, t: f64) -> Result<Measured> {
        match self.sensors.as_mut() {
            Some(se) => {
                let xdd = self
                    .stepper
                    .acceleration(t, &self.last_input, &mut self.disturbance)?;
                Ok(se.measure(t, self.stepper.state(), &xdd)?.measured)
            }
            None => Ok(self.stepper.state().measured(t)),
        }
    }

    /// The reference at `t` (s).
    fn reference(&self, spec: &FleetSpec, t: f64) -> RefPoint {
        match (&spec.target, &self.reference) {
            (Some((p, yaw)), _) => RefPoint::fixed(Vec3::from(*p), *yaw),
            (None, Some(tr)) => tr.eval(t),
            (None, None) => RefPoint::fixed(self.initial.x, 0.0),
        }
    }

    /// The time now, s.
    fn time(&self, spec: &FleetSpec) -> f64 {
        self.stepper.snap(self.k as f64 * spec.control_dt, self.h)
    }

    /// Writes the observation (module docs of [`FleetSpec`]) into `out`.
    fn observe(&self, spec: &FleetSpec, out: &mut [f64]) {
        self.observe_measured(spec, self.time(spec), &self.measured, out);
    }

    /// Writes the observation of the measurement `m` at time `t` (s) into `out`: the
    /// one observation rule, for the env's steps and for a policy run as a controller.
    fn observe_measured(&self, spec: &FleetSpec, t: f64, m: &Measured, out: &mut [f64]) {
        let r = self.reference(spec, t);
        let q = m.q.quaternion();
        let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
        let ex = m.x - r.pos;
        let ev = m.v - r.vel;
        let head = [
            ex.x,
            ex.y,
            ex.z,
            ev.x,
            ev.y,
            ev.z,
            sign * q.w,
            sign * q.i,
            sign * q.j,
            sign * q.k,
            m.omega.x,
            m.omega.y,
            m.omega.z,
            wrap_angle(m.euler.z - r.yaw),
        ];
        out[..STATE_OBS].copy_from_slice(&head);
        let js = self.stepper.plant().arm().joint_trajectory().eval(t);
        let n = (out.len() - STATE_OBS) / 2;
        out[STATE_OBS..STATE_OBS + n].copy_from_slice(&js.q[..n]);
        out[STATE_OBS + n..].copy_from_slice(&js.qd[..n]);
    }

    /// What the clipped action `a` ([`clip`]) commands: the one
    /// action rule (module docs), for the env's steps and for a policy run as a
    /// controller.
    fn command(&self, spec: &FleetSpec, a: &[f64; ACTION_DIM]) -> Command {
        let thrust = (1.0 + a[0]) * self.hover;
        let (lo, hi) = self.rotor_range;
        match spec.action {
            ActionKind::Wrench => Command::Input(Input {
                thrust,
                torque: Vec3::from_fn(|i, _| a[i + 1] * spec.torque_max[i]),
            }),
            ActionKind::Rotors => {
                let t = a.map(|x| lo + 0.5 * (x + 1.0) * (hi - lo));
                Command::Input(self.actuators.wrench_of(&t))
            }
            ActionKind::Rates => Command::Rates {
                thrust,
                rates: Vec3::from_fn(|i, _| a[i + 1] * spec.rate_max[i]),
            },
        }
    }

    /// Starts a control step with action `a` (any real numbers; clipped to `[-1, 1]`).
    fn begin(&self, spec: &FleetSpec, a: &[f64]) -> Control {
        let a = clip(a);
        let command = self.command(spec, &a);
        let t_k = self.time(spec);
        let t_next = self
            .stepper
            .snap((self.k + 1) as f64 * spec.control_dt, self.h);
        Control {
            a,
            command,
            t_next,
            grid: SubSteps::new(t_k, t_next, self.h),
            j: 0,
            diverged: false,
        }
    }

    /// The next inner step of the control step `c`: its interval (s) and input, after
    /// the sensors' reading and the rate loop; `None` when the step is done.
    fn next_input(&mut self, c: &Control) -> Result<Option<(f64, f64, Input)>> {
        if c.diverged || c.j >= c.grid.count() {
            return Ok(None);
        }
        let j = c.j;
        let (t_a, t_b) = self.stepper.substep(&c.grid, j);
        if j > 0 && (self.sensors.is_some() || self.rates.is_some()) {
            self.measured = self.measure(t_a)?;
        }
        let cmd = match (c.command, self.rates.as_mut()) {
            (Command::Input(c), _) => c,
            (Command::Rates { thrust, rates }, Some(pid)) => Input {
                thrust,
                torque: pid.rate_torque(&rates, &self.measured.omega, self.h),
            },
            (Command::Rates { .. }, None) => Input::default(),
        };
        let u = self.actuators.apply(&cmd, self.h);
        self.last_input = u;
        Ok(Some((t_a, t_b, u)))
    }

    /// Takes the result of the inner step of `c` (a divergence ends the control step).
    fn took(c: &mut Control, r: Result<()>) -> Result<()> {
        match r {
            Ok(()) => c.j += 1,
            Err(Error::Divergence { .. }) => c.diverged = true,
            Err(e) => return Err(e),
        }
        Ok(())
    }

    /// [`Vehicle::finish`] of `c`, written into row `i` of the step's outputs `out`.
    fn conclude(
        &mut self,
        spec: &FleetSpec,
        c: &Control,
        i: usize,
        out: &mut Outputs<'_>,
    ) -> Result<()> {
        let done = self.finish(spec, c)?;
        let d = out.obs_dim;
        self.observe(spec, &mut out.obs[i * d..(i + 1) * d]);
        out.reward[i] = done.reward;
        out.terminated[i] = done.terminated;
        out.truncated[i] = done.truncated;
        Ok(())
    }

    /// Ends the control step `c`: the reading at its end, the reward and the flags.
    fn finish(&mut self, spec: &FleetSpec, c: &Control) -> Result<Outcome> {
        let (a, t_next, diverged) = (c.a, c.t_next, c.diverged);
        self.k += 1;
        // The tick's reading, shared with the first inner step of the next control step;
        // after a divergence the sensors' tick sequence is broken: the true state.
        self.measured = if diverged {
            self.stepper.state().measured(t_next)
        } else {
            self.measure(t_next)?
        };
        let s = *self.stepper.state();
        let r = self.reference(spec, t_next);
        let e_x = (s.x - r.pos).norm();
        let e_v = (s.v - r.vel).norm();
        let c = s.q.quaternion();
        let cos_tilt = 1.0 - 2.0 * (c.i * c.i + c.j * c.j);
        let tilt = cos_tilt.clamp(-1.0, 1.0).acos();
        let w = &spec.weights;
        let a2: f64 = a.iter().map(|x| x * x).sum();
        let reward = w.alive
            - w.position * e_x
            - w.velocity * e_v
            - w.tilt * tilt
            - w.rate * s.omega.norm()
            - w.action * a2;
        let terminated = diverged || e_x > spec.max_distance || tilt > spec.max_tilt;
        let truncated = !terminated && self.k >= spec.steps();
        self.done = terminated || truncated;
        Ok(Outcome {
            reward,
            terminated,
            truncated,
        })
    }
}

/// `N` vehicles of one scenario structure (module docs).
#[derive(Debug)]
pub struct Fleet {
    spec: FleetSpec,
    structure: Structure,
    template: Vehicle,
    vehicles: Vec<Vehicle>,
    /// Lanes of the plant steps ([`Fleet::set_width`]).
    width: Width,
}

impl Fleet {
    /// `n ≥ 1` vehicles of scenario `sc` for the task `spec` (validates both). Every
    /// vehicle must be [reset](Fleet::reset) before its first step.
    pub fn new(sc: &Scenario, spec: FleetSpec, n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::invalid("num_envs", n, "an integer >= 1"));
        }
        let v = sc.validated()?;
        spec.validate(sc.rates.inner_dt)?;
        let template = Vehicle::new(sc, Some(&v), &spec)?;
        check_memory(&sc.disturbance, &spec, n, super::budget::limit()?)?;
        let vehicles = (0..n).map(|_| template.clone_fresh()).collect();
        Ok(Fleet {
            structure: Structure::of(sc),
            spec,
            template,
            vehicles,
            width: Width::fleet_default(),
        })
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    /// Whether there are no vehicles (never: a fleet has at least one).
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// The task.
    pub fn spec(&self) -> &FleetSpec {
        &self.spec
    }

    /// Values per observation: [`STATE_OBS`] + the arm's joint angles and rates.
    pub fn obs_dim(&self) -> usize {
        STATE_OBS + 2 * self.structure.joints
    }

    /// The scenario's initial state (for the vehicles built from the fleet's scenario).
    pub fn initial(&self) -> State {
        self.template.initial
    }

    /// `m g` of the nominal total mass of vehicle `i`, N (the thrust at `a₀ = 0`).
    pub fn hover_thrust(&self, i: usize) -> Result<f64> {
        Ok(self.vehicle(i)?.hover)
    }

    /// The true state of vehicle `i`.
    pub fn state(&self, i: usize) -> Result<State> {
        Ok(*self.vehicle(i)?.stepper.state())
    }

    /// The time of vehicle `i`, s.
    pub fn time(&self, i: usize) -> Result<f64> {
        Ok(self.vehicle(i)?.time(&self.spec))
    }

    /// Whether vehicle `i` ended its episode (or never started one).
    pub fn done(&self, i: usize) -> Result<bool> {
        Ok(self.vehicle(i)?.done)
    }

    /// What `action` ([`ACTION_DIM`] finite values, clipped to `[-1, 1]`) commands
    /// vehicle `i` (the rule of its steps, for a policy run as a controller).
    pub fn command(&self, i: usize, action: &[f64]) -> Result<Command> {
        let v = self.vehicle(i)?;
        let want = || format!("{ACTION_DIM} values");
        check_actions("action", action, ACTION_DIM, want, |k| {
            format!("action[{k}]")
        })?;
        Ok(v.command(&self.spec, &clip(action)))
    }

    /// Writes the observation of measurement `m` (at `m.t`, s) of vehicle `i` into `obs`
    /// ([`Fleet::obs_dim`] values): the rule of its steps, for a policy run as a
    /// controller on the closed loop's measurements.
    pub fn observe(&self, i: usize, m: &Measured, obs: &mut [f64]) -> Result<()> {
        let v = self.vehicle(i)?;
        self.check_obs_len(obs.len(), 1)?;
        v.observe_measured(&self.spec, m.t, m, obs);
        Ok(())
    }

    /// The torque (N·m, B) of vehicle `i`'s rate loop (the `rates` action's) for the
    /// set points `rates` (rad/s, B) and the measured rates `omega` (rad/s, B), one inner
    /// step of the scenario's `rates.inner_dt` (the loop's state advances).
    pub fn rate_torque(&mut self, i: usize, rates: &Vec3, omega: &Vec3) -> Result<Vec3> {
        self.vehicle(i)?;
        let v = &mut self.vehicles[i];
        match v.rates.as_mut() {
            Some(pid) => Ok(pid.rate_torque(rates, omega, v.h)),
            None => Err(Error::invalid(
                "task.action",
                format!("{:?}", self.spec.action),
                "\"rates\" for a rate loop",
            )),
        }
    }

    fn vehicle(&self, i: usize) -> Result<&Vehicle> {
        let n = self.vehicles.len();
        self.vehicles
            .get(i)
            .ok_or_else(|| Error::invalid("index", i, format!("a vehicle index in [0, {}]", n - 1)))
    }

    /// Starts a new episode of vehicle `i` and writes its observation into `obs`
    /// ([`Fleet::obs_dim`] values). `scenario`: a new scenario of the same structure
    /// (domain randomisation; default: the fleet's); `initial`: the initial state
    /// (default: the scenario's); `seed`: the sensors' and turbulence's seed of the
    /// episode (default: the scenario's).
    pub fn reset(
        &mut self,
        i: usize,
        scenario: Option<&Scenario>,
        initial: Option<State>,
        seed: Option<u64>,
        obs: &mut [f64],
    ) -> Result<()> {
        self.vehicle(i)?;
        self.check_obs_len(obs.len(), 1)?;
        let mut v = match scenario {
            None => self.template.clone_fresh(),
            Some(sc) => {
                let st = Structure::of(sc);
                if st != self.structure {
                    return Err(Error::invalid(
                        "scenario",
                        format!(
                            "{} joints, inner_dt {} s, rotors {}",
                            st.joints, st.inner_dt, st.rotors
                        ),
                        format!(
                            "the fleet's structure: {} joints, inner_dt {} s, rotors {}",
                            self.structure.joints, self.structure.inner_dt, self.structure.rotors
                        ),
                    ));
                }
                Vehicle::new(sc, None, &self.spec)?
            }
        };
        v.start(&self.spec, initial, seed)?;
        v.observe(&self.spec, obs);
        self.vehicles[i] = v;
        Ok(())
    }

    fn check_obs_len(&self, len: usize, rows: usize) -> Result<()> {
        let want = rows * self.obs_dim();
        if len != want {
            return Err(Error::invalid(
                "obs",
                format!("{len} values"),
                format!("{rows} × {} values", self.obs_dim()),
            ));
        }
        Ok(())
    }

    /// Steps every running vehicle by one control step: `actions` is `N × 4` (row-major),
    /// `obs` `N × obs_dim`, the others `N`. Vehicles that ended (or never started) are
    /// skipped and their slots left as they were. With the `parallel` feature the
    /// vehicles are spread over rayon's threads in chunks; the results do not depend on it.
    /// Errors: a non-finite action (naming its index), wrong lengths, or a numerical
    /// failure of the plant (the other vehicles may have stepped).
    pub fn step(
        &mut self,
        actions: &[f64],
        obs: &mut [f64],
        reward: &mut [f64],
        terminated: &mut [bool],
        truncated: &mut [bool],
    ) -> Result<()> {
        let n = self.vehicles.len();
        let want = || format!("{n} × {ACTION_DIM} values");
        check_actions("actions", actions, n * ACTION_DIM, want, |k| {
            format!("actions[{}, {}]", k / ACTION_DIM, k % ACTION_DIM)
        })?;
        self.check_obs_len(obs.len(), n)?;
        for (name, len) in [
            ("reward", reward.len()),
            ("terminated", terminated.len()),
            ("truncated", truncated.len()),
        ] {
            if len != n {
                return Err(Error::invalid(
                    name,
                    format!("{len} values"),
                    format!("{n} values"),
                ));
            }
        }
        let out = Outputs {
            obs_dim: self.obs_dim(),
            obs,
            reward,
            terminated,
            truncated,
        };
        let spec = &self.spec;
        let width = self.width;
        #[cfg(feature = "parallel")]
        if n >= PARALLEL_MIN {
            use rayon::prelude::*;
            let chunk = n.div_ceil(4 * rayon::current_num_threads()).max(8);
            return self
                .vehicles
                .par_chunks_mut(chunk)
                .zip(actions.par_chunks(ACTION_DIM * chunk))
                .zip(out.par_chunks(chunk))
                .try_for_each(|((v, a), o)| step_chunk(spec, width, v, a, o));
        }
        step_chunk(spec, width, &mut self.vehicles, actions, out)
    }

    /// Steps the plants of later [`Fleet::step`]s in lanes of `width` (default:
    /// [`Width::fleet_default`]; [`Width::Scalar`]: one vehicle after another); the
    /// results do not depend on it.
    pub fn set_width(&mut self, width: Width) {
        self.width = width;
    }
}

/// The outputs of a [`Fleet::step`] (or of a chunk of its vehicles), one row per vehicle:
/// `obs` `N × obs_dim`, the others `N`.
struct Outputs<'a> {
    obs_dim: usize,
    obs: &'a mut [f64],
    reward: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
}

impl<'a> Outputs<'a> {
    /// The rows in chunks of `chunk` vehicles (the last one shorter), for the threads.
    #[cfg(feature = "parallel")]
    fn par_chunks(
        self,
        chunk: usize,
    ) -> impl rayon::iter::IndexedParallelIterator<Item = Outputs<'a>> {
        use rayon::prelude::*;
        let d = self.obs_dim;
        self.obs
            .par_chunks_mut(d * chunk)
            .zip(self.reward.par_chunks_mut(chunk))
            .zip(self.terminated.par_chunks_mut(chunk))
            .zip(self.truncated.par_chunks_mut(chunk))
            .map(move |(((obs, reward), terminated), truncated)| Outputs {
                obs_dim: d,
                obs,
                reward,
                terminated,
                truncated,
            })
    }
}

/// [`Fleet::step`] of the vehicles `vs` (with their rows of the actions and of `out`) in
/// lock step: each running vehicle's inner steps taken together in lanes of `width`
/// ([`step_lanes`](super::step_lanes)), equal bit for bit to each vehicle stepped alone.
fn step_chunk(
    spec: &FleetSpec,
    width: Width,
    vs: &mut [Vehicle],
    actions: &[f64],
    mut out: Outputs<'_>,
) -> Result<()> {
    if width == Width::Scalar {
        // One vehicle after another: nothing to share lanes with.
        for (i, (v, a)) in vs.iter_mut().zip(actions.chunks(ACTION_DIM)).enumerate() {
            if v.done {
                continue;
            }
            let mut c = v.begin(spec, a);
            while let Some((t_a, t_b, u)) = v.next_input(&c)? {
                let r = v.stepper.step(t_a, t_b, &u, &mut v.disturbance);
                Vehicle::took(&mut c, r)?;
            }
            v.conclude(spec, &c, i, &mut out)?;
        }
        return Ok(());
    }
    let mut controls: Vec<Option<Control>> = vs
        .iter()
        .zip(actions.chunks(ACTION_DIM))
        .map(|(v, a)| (!v.done).then(|| v.begin(spec, a)))
        .collect();
    let mut pending: Vec<Option<(f64, f64, Input)>> = vec![None; vs.len()];
    let mut results: Vec<Result<()>> = Vec::with_capacity(vs.len());
    loop {
        for ((v, c), p) in vs.iter_mut().zip(&controls).zip(&mut pending) {
            *p = match c {
                Some(c) => v.next_input(c)?,
                None => None,
            };
        }
        if pending.iter().all(Option::is_none) {
            break;
        }
        {
            let mut jobs: Vec<LaneJob<'_>> = vs
                .iter_mut()
                .zip(&pending)
                .filter_map(|(v, p)| {
                    p.map(|(t_a, t_b, u)| {
                        LaneJob::new(&mut v.stepper, t_a, t_b, u, &mut v.disturbance)
                    })
                })
                .collect();
            step_lanes_into(&mut jobs, width, &mut results);
        }
        let mut outcomes = results.drain(..);
        for (c, p) in controls.iter_mut().zip(&pending) {
            if let (Some(c), Some(_)) = (c.as_mut(), p) {
                Vehicle::took(c, outcomes.next().expect("one result per job"))?;
            }
        }
    }
    for (i, (v, c)) in vs.iter_mut().zip(&controls).enumerate() {
        if let Some(c) = c {
            v.conclude(spec, c, i, &mut out)?;
        }
    }
    Ok(())
}

/// Bytes of the Dryden series one vehicle holds over an episode of `duration` s (three
/// `f64` per grid point of `dt`; none without turbulence).
fn turbulence_bytes(cfg: &DisturbanceConfig, duration: f64) -> u64 {
    match cfg.wind.as_ref().and_then(|w| w.dryden.as_ref()) {
        Some(d) => ((duration / d.dt).ceil() as u64 + 2) * 24,
        None => 0,
    }
}

/// `n` vehicles (and the template) must fit the run allocation limit (`limit` bytes,
/// [`super::budget::limit`]): an error on `num_envs` instead of an aborted allocation.
fn check_memory(cfg: &DisturbanceConfig, spec: &FleetSpec, n: usize, limit: u64) -> Result<()> {
    let per = turbulence_bytes(cfg, spec.duration);
    if per == 0 || per.saturating_mul(n as u64 + 1) <= limit {
        return Ok(());
    }
    Err(Error::invalid(
        "num_envs",
        n,
        format!(
            "at most {} vehicles: each holds {:.1} MB of Dryden turbulence over \
             task.duration = {} s (limit {} bytes, {})",
            (limit / per).saturating_sub(1),
            per as f64 / 1e6,
            spec.duration,
            limit,
            super::budget::LIMIT_ENV
        ),
    ))
}

/// Fewer vehicles than this are stepped on the calling thread.
#[cfg(feature = "parallel")]
const PARALLEL_MIN: usize = 16;

impl Vehicle {
    /// A copy of a built, unstarted vehicle (the template), for a new episode.
    fn clone_fresh(&self) -> Vehicle {
        Vehicle {
            stepper: self.stepper.clone(),
            disturbance_config: self.disturbance_config.clone(),
            disturbance: self.disturbance.clone(),
            reference: self.reference.clone(),
            sensor_spec: self.sensor_spec,
            sensors: None,
            actuators: self.actuators.clone(),
            rates: self.rates.clone(),
            initial: self.initial,
            hover: self.hover,
            rotor_range: self.rotor_range,
            h: self.h,
            k: 0,
            last_input: Input::default(),
            measured: self.measured,
            done: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(action: ActionKind) -> FleetSpec {
        FleetSpec {
            action,
            control_dt: 0.01,
            duration: 1.0,
            target: Some(([0.0, 0.0, 1.0], 0.0)),
            torque_max: [1.0, 1.0, 0.5],
            rate_max: [3.0, 3.0, 2.0],
            bounds: StateBounds::default(),
            max_distance: f64::INFINITY,
            max_tilt: f64::INFINITY,
            weights: Weights {
                alive: 1.0,
                position: 1.0,
                velocity: 0.1,
                tilt: 0.1,
                rate: 0.01,
                action: 0.01,
            },
        }
    }

    #[test]
    fn a_fleet_validates_its_scenario_once() {
        let sc = Scenario::builtin("paper-attitude-s1-mocap").unwrap();
        crate::checks::take();
        Fleet::new(&sc, spec(ActionKind::Wrench), 4).unwrap();
        crate::checks::assert_each_once(crate::checks::RUN_PARTS);
    }

    fn run(fleet: &mut Fleet, steps: usize, action: &[f64]) -> Vec<f64> {
        let n = fleet.len();
        let d = fleet.obs_dim();
        let mut obs = vec![0.0; n * d];
        for i in 0..n {
            fleet
                .reset(i, None, None, Some(i as u64), &mut obs[i * d..(i + 1) * d])
                .unwrap();
        }
        let (mut r, mut te, mut tr) = (vec![0.0; n], vec![false; n], vec![false; n]);
        for _ in 0..steps {
            fleet
                .step(action, &mut obs, &mut r, &mut te, &mut tr)
                .unwrap();
        }
        obs
    }

    #[test]
    fn exact_hover_thrust_holds_the_hover() {
        // The hover scenario starts at rest at the origin; the target is there too.
        let sc = Scenario::builtin("hover").unwrap();
        let mut sp = spec(ActionKind::Wrench);
        sp.target = Some(([0.0; 3], 0.0));
        let mut f = Fleet::new(&sc, sp, 1).unwrap();
        let obs = run(&mut f, 100, &[0.0; 4]);
        let s = f.state(0).unwrap();
        assert!(s.x.norm() < 1e-9 && s.v.norm() < 1e-9, "{:?}", s.x);
        assert!(obs[..3].iter().all(|e| e.abs() < 1e-9), "{obs:?}");
        assert_eq!(f.time(0).unwrap(), 1.0);
        assert!(f.done(0).unwrap());
    }

    #[test]
    fn the_lane_width_changes_no_bit() {
        // 13 vehicles (remainder lanes at every width), sensors, turbulence and a gust.
        for name in ["gusty-circle", "paper-attitude-s1-mocap", "hover"] {
            let sc = Scenario::builtin(name).unwrap();
            for kind in [ActionKind::Wrench, ActionKind::Rates] {
                let n = 13;
                let actions: Vec<f64> = (0..n * 4)
                    .map(|k| ((k * 29) % 13) as f64 / 26.0 - 0.25)
                    .collect();
                let mut want = None;
                for width in [Width::Scalar, Width::X2, Width::X4, Width::X8] {
                    let mut f = Fleet::new(&sc, spec(kind), n).unwrap();
                    f.set_width(width);
                    let obs = run(&mut f, 25, &actions);
                    let bits: Vec<u64> = obs.iter().map(|v| v.to_bits()).collect();
                    match &want {
                        None => want = Some(bits),
                        Some(w) => assert!(w == &bits, "{name} {kind:?} {width:?}"),
                    }
                }
            }
        }
    }

    #[test]
    fn a_fleet_equals_its_vehicles_alone_bit_for_bit() {
        let sc = Scenario::builtin("paper-attitude-s1-mocap").unwrap();
        for kind in [ActionKind::Wrench, ActionKind::Rates] {
            let n = 20;
            let actions: Vec<f64> = (0..n * 4)
                .map(|k| ((k * 37) % 11) as f64 / 20.0 - 0.25)
                .collect();
            let mut all = Fleet::new(&sc, spec(kind), n).unwrap();
            let together = run(&mut all, 30, &actions);
            let d = all.obs_dim();
            for i in [0, 7, 19] {
                let mut one = Fleet::new(&sc, spec(kind), 1).unwrap();
                let mut obs = vec![0.0; d];
                one.reset(0, None, None, Some(i as u64), &mut obs).unwrap();
                let (mut r, mut te, mut tr) = ([0.0], [false], [false]);
                for _ in 0..30 {
                    one.step(
                        &actions[i * 4..i * 4 + 4],
                        &mut obs,
                        &mut r,
                        &mut te,
                        &mut tr,
                    )
                    .unwrap();
                }
                assert_eq!(
                    &together[i * d..(i + 1) * d],
                    &obs[..],
                    "{kind:?} vehicle {i}"
                );
            }
        }
    }

    #[test]
    fn observe_and_command_are_the_rules_of_the_steps() {
        let sc = Scenario::builtin("paper-attitude-s1").unwrap();
        let mut f = Fleet::new(&sc, spec(ActionKind::Wrench), 1).unwrap();
        let obs = run(&mut f, 7, &[0.1, -0.2, 0.3, 0.05]);
        // The observation of the vehicle's own (true: no sensors) state at its time.
        let m = f.state(0).unwrap().measured(f.time(0).unwrap());
        let mut again = vec![0.0; f.obs_dim()];
        f.observe(0, &m, &mut again).unwrap();
        assert_eq!(again, obs);
        let hover = f.hover_thrust(0).unwrap();
        let c = f.command(0, &[0.5, 2.0, -0.5, -3.0]).unwrap();
        let want = Input {
            thrust: 1.5 * hover,
            torque: Vec3::new(1.0, -0.5, -0.5),
        };
        assert_eq!(c, Command::Input(want));
        let e = f.command(0, &[0.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid value for `action[1]`: NaN (expected a finite number (clipped to [-1, 1]))"
        );
        let e = f.command(0, &[0.0; 3]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid value for `action`: 3 values (expected 4 values)"
        );
        let e = f
            .rate_torque(0, &Vec3::zeros(), &Vec3::zeros())
            .unwrap_err();
        assert!(e.to_string().contains("task.action"), "{e}");
        let mut r = Fleet::new(&sc, spec(ActionKind::Rates), 1).unwrap();
        let c = r.command(0, &[0.0, 0.5, 0.0, -1.0]).unwrap();
        assert_eq!(
            c,
            Command::Rates {
                thrust: hover,
                rates: Vec3::new(1.5, 0.0, -2.0)
            }
        );
        assert!(
            r.rate_torque(0, &Vec3::new(1.5, 0.0, -2.0), &Vec3::zeros())
                .unwrap()[0]
                > 0.0
        );
    }

    #[test]
    fn the_divergence_bound_terminates() {
        let sc = Scenario::builtin("hover").unwrap();
        let mut sp = spec(ActionKind::Wrench);
        sp.bounds.position = 1.5;
        let mut f = Fleet::new(&sc, sp, 1).unwrap();
        let d = f.obs_dim();
        let mut obs = vec![0.0; d];
        f.reset(0, None, None, None, &mut obs).unwrap();
        let (mut r, mut te, mut tr) = ([0.0], [false], [false]);
        let mut steps = 0;
        while !te[0] && steps < 100 {
            f.step(&[1.0, 0.0, 0.0, 0.0], &mut obs, &mut r, &mut te, &mut tr)
                .unwrap();
            steps += 1;
        }
        assert!(te[0] && !tr[0], "after {steps} steps");
        // The last state is the last one inside the bound.
        let z = f.state(0).unwrap().x.z;
        assert!(z <= 1.5 && z > 1.4, "{z}");
        // Full thrust (2 m g) from rest at the origin: z = g t²/2 reaches 1.5 m at
        // t = √(3/g) ≈ 0.553 s, in the 56th step of 0.01 s.
        assert_eq!(steps, 56);
    }

    #[test]
    fn ended_vehicles_are_skipped_until_reset() {
        let sc = Scenario::builtin("hover").unwrap();
        let mut sp = spec(ActionKind::Wrench);
        sp.duration = 0.02;
        let mut f = Fleet::new(&sc, sp, 2).unwrap();
        let d = f.obs_dim();
        let mut obs = vec![0.0; 2 * d];
        // Never started: skipped, slots untouched.
        let (mut r, mut te, mut tr) = ([7.0; 2], [false; 2], [false; 2]);
        f.reset(1, None, None, None, &mut obs[d..]).unwrap();
        f.step(&[0.0; 8], &mut obs, &mut r, &mut te, &mut tr)
            .unwrap();
        assert_eq!(r[0], 7.0);
        assert!(r[1] < 7.0 && !tr[1]);
        f.step(&[0.0; 8], &mut obs, &mut r, &mut te, &mut tr)
            .unwrap();
        assert!(tr[1] && !te[1] && f.done(1).unwrap());
        assert_eq!(f.time(1).unwrap(), 0.02);
        let before = f.state(1).unwrap();
        f.step(&[1.0; 8], &mut obs, &mut r, &mut te, &mut tr)
            .unwrap();
        assert_eq!(f.state(1).unwrap(), before);
        f.reset(1, None, None, None, &mut obs[d..]).unwrap();
        assert_eq!(f.time(1).unwrap(), 0.0);
        assert!(!f.done(1).unwrap());
    }

    #[test]
    fn the_rotor_action_drives_the_rotor_model() {
        let mut sc = Scenario::builtin("hover").unwrap();
        sc.plant.actuators = ActuatorConfig::Rotors(Default::default());
        let mut f = Fleet::new(&sc, spec(ActionKind::Rotors), 1).unwrap();
        let hover = f.hover_thrust(0).unwrap();
        // Rotors in [0, 10] N: each at m g / 4.
        let a = 2.0 * (hover / 4.0) / 10.0 - 1.0;
        run(&mut f, 50, &[a; 4]);
        let s = f.state(0).unwrap();
        assert!(s.x.norm() < 1e-9 && s.omega.norm() < 1e-9, "{s:?}");
        // All rotors at their maximum: 40 N up.
        run(&mut f, 10, &[1.0; 4]);
        let s = f.state(0).unwrap();
        assert!(
            s.v.z > 0.9 * (40.0 / (hover / 9.81) - 9.81) * 0.1,
            "{:?}",
            s.v
        );
    }

    #[test]
    fn resets_check_their_arguments() {
        let sc = Scenario::builtin("hover").unwrap();
        let mut f = Fleet::new(&sc, spec(ActionKind::Wrench), 2).unwrap();
        let d = f.obs_dim();
        let e = f.reset(2, None, None, None, &mut vec![0.0; d]).unwrap_err();
        assert!(e.to_string().contains("[0, 1]"), "{e}");
        let e = f
            .reset(0, None, None, None, &mut vec![0.0; d + 1])
            .unwrap_err();
        assert!(e.to_string().contains("1 × 20 values"), "{e}");
        let other = Scenario::builtin("paper-attitude-s1").unwrap();
        f.reset(0, Some(&other), None, None, &mut vec![0.0; d])
            .unwrap();
        let mut rot = sc.clone();
        rot.plant.actuators = ActuatorConfig::Rotors(Default::default());
        let e = f
            .reset(0, Some(&rot), None, None, &mut vec![0.0; d])
            .unwrap_err();
        assert!(e.to_string().contains("rotors true"), "{e}");
        let far = State {
            x: Vec3::new(2e4, 0.0, 0.0),
            ..State::default()
        };
        let e = f
            .reset(0, None, Some(far), None, &mut vec![0.0; d])
            .unwrap_err();
        assert!(matches!(e, Error::Divergence { .. }), "{e}");
        let mut obs = vec![0.0; 2 * d];
        let (mut r, mut te, mut tr) = ([0.0; 2], [false; 2], [false; 2]);
        let mut a = [0.0; 8];
        a[6] = f64::NAN;
        let e = f.step(&a, &mut obs, &mut r, &mut te, &mut tr).unwrap_err();
        assert!(e.to_string().contains("actions[1, 2]"), "{e}");
        let e = f
            .step(&a[..7], &mut obs, &mut r, &mut te, &mut tr)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid value for `actions`: 7 values (expected 2 × 4 values)"
        );
    }

    #[test]
    fn the_episode_seed_drives_the_sensors() {
        let sc = Scenario::builtin("paper-attitude-s1-mocap").unwrap();
        let mut f = Fleet::new(&sc, spec(ActionKind::Wrench), 1).unwrap();
        let d = f.obs_dim();
        let mut first = |seed| {
            let mut obs = vec![0.0; d];
            f.reset(0, None, None, Some(seed), &mut obs).unwrap();
            let (mut r, mut te, mut tr) = ([0.0], [false], [false]);
            f.step(&[0.0; 4], &mut obs, &mut r, &mut te, &mut tr)
                .unwrap();
            obs
        };
        let (a, b, c) = (first(1), first(2), first(1));
        assert_eq!(a, c);
        assert_ne!(a[..3], b[..3]);
    }

    #[test]
    fn the_turbulence_of_all_vehicles_must_fit_the_limit() {
        let sc = Scenario::builtin("gusty-circle").unwrap();
        let mut sp = spec(ActionKind::Wrench);
        sp.duration = 10.0;
        // 10 s at 1 ms: 10,002 points of 24 bytes per vehicle.
        assert_eq!(turbulence_bytes(&sc.disturbance, 10.0), 240_048);
        assert!(check_memory(&sc.disturbance, &sp, 99, 240_048 * 100).is_ok());
        let e = check_memory(&sc.disturbance, &sp, 100, 240_048 * 100)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("invalid value for `num_envs`: 100 (expected at most 99 vehicles"),
            "{e}"
        );
        let calm = Scenario::builtin("hover").unwrap();
        assert!(check_memory(&calm.disturbance, &sp, 1 << 40, 1).is_ok());
    }

    #[test]
    fn bad_specs_name_the_field() {
        let sc = Scenario::builtin("hover").unwrap();
        let mut sp = spec(ActionKind::Wrench);
        sp.control_dt = 0.0015;
        let e = Fleet::new(&sc, sp, 1).unwrap_err().to_string();
        assert!(e.contains("task.control_dt") && e.contains("0.0015"), "{e}");
        let e = Fleet::new(&sc, spec(ActionKind::Rotors), 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("plant.actuators.type"), "{e}");
        let e = Fleet::new(&sc, spec(ActionKind::Wrench), 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("num_envs"), "{e}");
        // A torque-actuated arm has no action here yet: refused, naming the field.
        let sc = Scenario::builtin("hover-reach").unwrap();
        let e = Fleet::new(&sc, spec(ActionKind::Wrench), 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("arm.actuation") && e.contains("vector environment"),
            "{e}"
        );
    }
}
