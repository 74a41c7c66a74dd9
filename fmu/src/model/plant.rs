//! The plant FMU (`uamkit_plant`, SPEC §2–4, §11): the core's [`Stepper`] advanced over
//! the core's [`SubSteps`] grid of each communication step, inputs held — with
//! `arm_actuation = torque` the stepper's `13 + 2n` state and the joint torques
//! `tau_joint` (held like `f`, `tau`), the encoders read with the other sensors.

use nalgebra::{Quaternion, UnitQuaternion};
use uamkit_core::arm::actuation::Actuation;
use uamkit_core::arm::DriveConfig;
use uamkit_core::clock::prev_float;
use uamkit_core::control::arm::JointMeasured;
use uamkit_core::disturbance::{
    Disturbance, DisturbanceConfig, DrydenConfig, GustConfig, Profile, WindConfig,
};
use uamkit_core::math::{quat_from_euler, Vec3};
use uamkit_core::plant::{
    ActuatorConfig, Actuators, HeldLoads, Input, Loads, Payload, Plant, PlantConfig, RotorConfig,
    State, StateBounds, ThrustLine,
};
use uamkit_core::sensors::encoders::Encoders;
use uamkit_core::sim::sensors::{Profile as SensorProfile, Reading, SensorSpec, Sensors};
use uamkit_core::sim::{Stepper, SubSteps, GRID_TOL};
use uamkit_core::Error;

use super::{a3, finite, fmu_state_name, positive, put3, v3, Stop};
use crate::vars::{ModelKind, NX, NZ};
use uamkit_core::plant::floating::FloatingState;

/// Value layout of the plant model (first value reference of each group).
#[derive(Debug, Clone, Copy)]
pub struct PlantLayout {
    f: usize,
    tau: usize,
    rotor: usize,
    f_ext: usize,
    tau_ext: usize,
    x: usize,
    v: usize,
    q: usize,
    euler: usize,
    omega: usize,
    cog: usize,
    mass: usize,
    x_m: usize,
    v_m: usize,
    q_m: usize,
    omega_m: usize,
    acc_m: usize,
    body_mass: usize,
    j_b: usize,
    gravity: usize,
    payload_mass: usize,
    t_grasp: usize,
    thrust_line: usize,
    actuators: usize,
    rotor_arm_length: usize,
    rotor_yaw_coefficient: usize,
    rotor_thrust_min: usize,
    rotor_thrust_max: usize,
    internal_step: usize,
    x0: usize,
    v0: usize,
    euler0: usize,
    omega0: usize,
    bound_position: usize,
    bound_velocity: usize,
    bound_rate: usize,
    force_constant: usize,
    force_sin: [(usize, usize, usize); 2],
    force_step_time: usize,
    force_step: usize,
    torque_constant: usize,
    torque_sin: [(usize, usize, usize); 2],
    torque_step_time: usize,
    torque_step: usize,
    wind: usize,
    wind_mean: usize,
    drag_coefficient: usize,
    dryden: usize,
    dryden_altitude: usize,
    dryden_w20: usize,
    dryden_airspeed: usize,
    dryden_seed: usize,
    dryden_dt: usize,
    gust: usize,
    gust_t0: usize,
    gust_duration: usize,
    gust_amplitude: usize,
    sensor_profile: usize,
    sensor_seed: usize,
    sigma_gyro: usize,
    sigma_accel: usize,
    sigma_position: usize,
    sigma_velocity: usize,
    position_rate: usize,
    position_latency: usize,
    arm_actuation: usize,
    tau_joint: usize,
    theta: usize,
    theta_dot: usize,
    theta_m: usize,
    theta_dot_m: usize,
}

impl PlantLayout {
    /// The layout from the plant table.
    pub fn new() -> Self {
        let t = ModelKind::Plant.table();
        // (amplitude, omega, phase) of the two sinusoids of a disturbance channel.
        let sinusoids = |channel: &str| {
            [1, 2].map(|k| {
                let at = |part: &str| t.vr(&format!("{channel}_sin{k}_{part}"));
                (at("amplitude"), at("omega"), at("phase"))
            })
        };
        PlantLayout {
            f: t.vr("f"),
            tau: t.vr("tau"),
            rotor: t.vr("rotor"),
            f_ext: t.vr("F_ext"),
            tau_ext: t.vr("tau_ext"),
            x: t.vr("X"),
            v: t.vr("V"),
            q: t.vr("q"),
            euler: t.vr("euler"),
            omega: t.vr("omega"),
            cog: t.vr("cog"),
            mass: t.vr("mass"),
            x_m: t.vr("X_m"),
            v_m: t.vr("V_m"),
            q_m: t.vr("q_m"),
            omega_m: t.vr("omega_m"),
            acc_m: t.vr("acc_m"),
            body_mass: t.vr("body_mass"),
            j_b: t.vr("J_b"),
            gravity: t.vr("gravity"),
            payload_mass: t.vr("payload_mass"),
            t_grasp: t.vr("t_grasp"),
            thrust_line: t.vr("thrust_line"),
            actuators: t.vr("actuators"),
            rotor_arm_length: t.vr("rotor_arm_length"),
            rotor_yaw_coefficient: t.vr("rotor_yaw_coefficient"),
            rotor_thrust_min: t.vr("rotor_thrust_min"),
            rotor_thrust_max: t.vr("rotor_thrust_max"),
            internal_step: t.vr("internal_step"),
            x0: t.vr("X0"),
            v0: t.vr("V0"),
            euler0: t.vr("euler0"),
            omega0: t.vr("omega0"),
            bound_position: t.vr("bound_position"),
            bound_velocity: t.vr("bound_velocity"),
            bound_rate: t.vr("bound_rate"),
            force_constant: t.vr("force_constant"),
            force_sin: sinusoids("force"),
            force_step_time: t.vr("force_step_time"),
            force_step: t.vr("force_step"),
            torque_constant: t.vr("torque_constant"),
            torque_sin: sinusoids("torque"),
            torque_step_time: t.vr("torque_step_time"),
            torque_step: t.vr("torque_step"),
            wind: t.vr("wind"),
            wind_mean: t.vr("wind_mean"),
            drag_coefficient: t.vr("drag_coefficient"),
            dryden: t.vr("dryden"),
            dryden_altitude: t.vr("dryden_altitude"),
            dryden_w20: t.vr("dryden_w20"),
            dryden_airspeed: t.vr("dryden_airspeed"),
            dryden_seed: t.vr("dryden_seed"),
            dryden_dt: t.vr("dryden_dt"),
            gust: t.vr("gust"),
            gust_t0: t.vr("gust_t0"),
            gust_duration: t.vr("gust_duration"),
            gust_amplitude: t.vr("gust_amplitude"),
            sensor_profile: t.vr("sensor_profile"),
            sensor_seed: t.vr("sensor_seed"),
            sigma_gyro: t.vr("sigma_gyro"),
            sigma_accel: t.vr("sigma_accel"),
            sigma_position: t.vr("sigma_position"),
            sigma_velocity: t.vr("sigma_velocity"),
            position_rate: t.vr("position_rate"),
            position_latency: t.vr("position_latency"),
            arm_actuation: t.vr("arm_actuation"),
            tau_joint: t.vr("tau_joint"),
            theta: t.vr("theta"),
            theta_dot: t.vr("theta_dot"),
            theta_m: t.vr("theta_m"),
            theta_dot_m: t.vr("theta_dot_m"),
        }
    }
}

impl Default for PlantLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// One disturbance channel as the core's [`Profile`]: the sum, in this order, of the
/// constant part, the two sinusoids and the step, leaving out the parts that are zero
/// (so that a run without them is bit for bit the one without the parameters).
fn profile(
    values: &[f64],
    constant: usize,
    sin: &[(usize, usize, usize); 2],
    step_time: usize,
    step: usize,
) -> Profile {
    let nonzero = |at: usize| a3(values, at).iter().any(|x| *x != 0.0);
    let mut terms = Vec::new();
    if nonzero(constant) {
        terms.push(Profile::Constant {
            value: a3(values, constant),
        });
    }
    for (amp, omega, phase) in sin {
        if nonzero(*amp) {
            terms.push(Profile::Sinusoid {
                amplitude: a3(values, *amp),
                omega: a3(values, *omega),
                phase: a3(values, *phase),
            });
        }
    }
    if nonzero(step) {
        terms.push(Profile::Step {
            t0: values[step_time],
            value: a3(values, step),
        });
    }
    match terms.len() {
        0 => Profile::Zero,
        1 => terms.pop().unwrap_or_default(),
        _ => Profile::Sum { terms },
    }
}

/// The core's disturbance configuration described by the plant parameters in `values`
/// (None when every disturbance parameter leaves the loads at zero).
pub fn disturbance_config(values: &[f64]) -> Option<DisturbanceConfig> {
    let l = PlantLayout::new();
    let force = profile(
        values,
        l.force_constant,
        &l.force_sin,
        l.force_step_time,
        l.force_step,
    );
    let torque = profile(
        values,
        l.torque_constant,
        &l.torque_sin,
        l.torque_step_time,
        l.torque_step,
    );
    let on = |at: usize| values[at] != 0.0;
    let wind = on(l.wind).then(|| WindConfig {
        mean: a3(values, l.wind_mean),
        drag_coefficient: values[l.drag_coefficient],
        dryden: on(l.dryden).then(|| DrydenConfig {
            altitude: values[l.dryden_altitude],
            w20: values[l.dryden_w20],
            airspeed: values[l.dryden_airspeed],
            seed: values[l.dryden_seed] as u64,
            dt: values[l.dryden_dt],
        }),
        gust: on(l.gust).then(|| GustConfig {
            t0: values[l.gust_t0],
            duration: values[l.gust_duration],
            amplitude: a3(values, l.gust_amplitude),
        }),
    });
    let config = DisturbanceConfig {
        force,
        torque,
        wind,
    };
    (config != DisturbanceConfig::default()).then_some(config)
}

/// The core's error message with its field names turned into the FMU's parameter names
/// (`disturbance.wind.dryden.altitude` -> `dryden_altitude`, `plant.body_inertia[0]` ->
/// `J_b[1]`: scenario indices count from 0, FMU array elements from 1).
pub(crate) fn fmu_message(core: &str) -> String {
    let msg = core
        .replace("`disturbance.wind.dryden.", "`dryden_")
        .replace("`disturbance.wind.gust.", "`gust_")
        .replace("`disturbance.wind.mean", "`wind_mean")
        .replace("`disturbance.wind.", "`")
        .replace("`disturbance.", "`");
    match msg.split('`').nth(1) {
        Some(key) => match plant_variable(key).or_else(|| super::arm::arm_variable(key)) {
            Some(name) => msg.replacen(&format!("`{key}`"), &format!("`{name}`"), 1),
            None => msg,
        },
        None => msg,
    }
}

/// The FMU variable of a scenario key of the plant, arm or payload (`None`: not one).
fn plant_variable(key: &str) -> Option<String> {
    const NAMES: [(&str, &str); 8] = [
        ("plant.body_mass", "body_mass"),
        ("plant.body_inertia", "J_b"),
        ("plant.gravity", "gravity"),
        ("arm.link_masses", "link_mass"),
        ("arm.mount.translation", "mount_translation"),
        ("arm.mount.rpy", "mount_rpy"),
        ("payload.mass", "payload_mass"),
        ("payload.t_grasp", "t_grasp"),
    ];
    // `base[i]` or `base[j].column` (the DH table: `arm.dh[j].alpha` -> `dh_alpha[j+1]`).
    let (base, rest) = match key.find('[') {
        Some(i) => (&key[..i], Some(&key[i + 1..])),
        None => (key, None),
    };
    let index = |r: &str| -> Option<(usize, String)> {
        let close = r.find(']')?;
        Some((r[..close].parse().ok()?, r[close + 1..].to_string()))
    };
    if base == "arm.dh" {
        let (j, tail) = index(rest?)?;
        let column = tail.strip_prefix('.')?;
        return Some(format!("dh_{column}[{}]", j + 1));
    }
    let name = NAMES.iter().find(|(k, _)| *k == base)?.1;
    match rest {
        None => Some(name.to_string()),
        Some(r) => {
            let (i, tail) = index(r)?;
            tail.is_empty().then(|| format!("{name}[{}]", i + 1))
        }
    }
}

/// The value of a sensing override parameter meaning "the profile's value".
pub const PROFILE_VALUE: f64 = -1.0;

/// The FMU parameter of each overridable field of the core's `[sensors]` table.
const SENSOR_FIELDS: [(&str, &str); 6] = [
    ("sensors.gyro.noise_density", "sigma_gyro"),
    ("sensors.accel.noise_density", "sigma_accel"),
    ("sensors.position.sigma_position", "sigma_position"),
    ("sensors.position.sigma_velocity", "sigma_velocity"),
    ("sensors.position.rate", "position_rate"),
    ("sensors.position.latency", "position_latency"),
];

/// The core's sensor parameters described by the plant parameters in `values`: the
/// profile `sensor_profile` with the overrides that are not [`PROFILE_VALUE`] (None for
/// `sensor_profile = off`). Not validated here: [`Sensors::new`] does it.
pub fn sensor_spec(values: &[f64]) -> Option<SensorSpec> {
    let l = PlantLayout::new();
    let profile = match values[l.sensor_profile] as i64 {
        2 => SensorProfile::Ideal,
        3 => SensorProfile::MocapLab,
        4 => SensorProfile::GnssImu,
        _ => return None,
    };
    let mut spec = profile.spec();
    spec.seed = values[l.sensor_seed] as u64;
    let set = |field: &mut f64, at: usize| {
        if values[at] != PROFILE_VALUE {
            *field = values[at];
        }
    };
    set(&mut spec.gyro.noise_density, l.sigma_gyro);
    set(&mut spec.accel.noise_density, l.sigma_accel);
    set(&mut spec.position.sigma_position, l.sigma_position);
    set(&mut spec.position.sigma_velocity, l.sigma_velocity);
    set(&mut spec.position.rate, l.position_rate);
    set(&mut spec.position.latency, l.position_latency);
    Some(spec)
}

/// The core's sensor error message with its field names turned into the FMU's
/// parameter names (`sensors.position.rate` -> `position_rate`, `rates.inner_dt` ->
/// `internal_step`; a field that is no FMU parameter is named as the profile's field:
/// `sensor_profile` field `gyro.latency`).
fn sensor_message(core: &str) -> String {
    let mut m = core.to_string();
    for (field, name) in SENSOR_FIELDS {
        m = m.replace(&format!("`{field}`"), &format!("`{name}`"));
    }
    m.replace("`sensors.", "`sensor_profile` field `")
        .replace("rates.inner_dt", "internal_step")
        .replace("inner step", "internal step")
}

/// The loads of an RK4 stage: the built-in disturbance (if any) at the stage's time and
/// state plus the inputs `F_ext`, `tau_ext` held over the step.
struct StageLoads<'a> {
    disturbance: Option<&'a Disturbance>,
    held: HeldLoads,
}

impl Loads for StageLoads<'_> {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        match self.disturbance {
            None => (self.held.force, self.held.torque),
            Some(d) => (
                d.force(t, &x.v) + self.held.force,
                d.torque(t) + self.held.torque,
            ),
        }
    }
}

/// `<variable> = <value> (bound <bound>)` of a divergence error of the core (the
/// variable as the FMU names it), None for another error.
fn divergence(e: &Error) -> Option<String> {
    match e {
        Error::Divergence {
            variable,
            value,
            bound,
            ..
        } => Some(format!(
            "{} = {value:e} (bound {bound:e})",
            fmu_state_name(variable)
        )),
        _ => None,
    }
}

/// The plant while stepping.
#[derive(Debug)]
pub struct PlantRun {
    lay: PlantLayout,
    /// The plant, its state and the core's stepping rules (event splits, divergence).
    stepper: Stepper,
    /// Rotor mode: the mixer and the thrust limits.
    rotors: Option<(Actuators, f64, f64)>,
    /// The built-in disturbance (SPEC §4), None when its parameters are all zero.
    disturbance: Option<Disturbance>,
    h: f64,
    /// Start time of the run, s (the sensors' first tick).
    start: f64,
    /// The core's sensor set (SPEC §10), None with `sensor_profile = off`.
    sensors: Option<Sensors>,
    /// The last reading (the measured outputs): the sensors' at the last sub-step's end,
    /// or without sensors the true state and specific force there.
    reading: Reading,
    /// Without sensors: the reading at the end of the last step not taken yet — its time
    /// and the input and loads of its last sub-step. The true reading needs one more
    /// plant derivative (the specific force), so it is taken only when a measured output
    /// is read ([`PlantRun::settle_reading`]); the state has not moved since, so the
    /// numbers are those of reading it at once.
    pending: Option<(f64, Input, HeldLoads)>,
    /// Model Exchange: the index of the first event (of the stepper's) not yet handled
    /// in Event Mode.
    me_event: usize,
    /// Model Exchange, rotor mode: the saturation of each rotor chosen at the last event
    /// (-1 at `rotor_thrust_min`, +1 at `rotor_thrust_max`, 0 free). Between events the
    /// thrust follows this mode, not the clamp, so that the derivative is smooth in
    /// Continuous-Time Mode and the switch happens at the state event the indicators
    /// locate. None (before the first event, and in Co-Simulation): the clamp.
    me_saturation: Option<[i8; 4]>,
    /// The joint encoders of a torque-actuated arm (exact with `sensor_profile = off`),
    /// read with the other sensors.
    encoders: Encoders,
    /// Their last reading (zero with a prescribed arm).
    joints_m: JointMeasured,
}

/// Model Exchange: a time within this tolerance (relative, at least absolute for
/// `|t| < 1` s) after an event is at the event (hosts compute event times in floating
/// point).
pub const ME_EVENT_TOL: f64 = 1e-9;

impl PlantRun {
    /// Builds the plant from the parameters in `values` (validating them) for a run from
    /// `start` s; any Dryden turbulence is generated over `[0, horizon]` s (the stop
    /// time). The first reading is taken at `start` with zero input (none applied yet)
    /// and the loads at `start` (disturbance and the inputs `F_ext`, `tau_ext`).
    pub fn new(values: &[f64], start: f64, horizon: f64) -> Result<PlantRun, String> {
        let l = PlantLayout::new();
        let val = |i: usize| values[i];
        let rotor_mode = val(l.actuators) == 2.0;
        let actuators = if rotor_mode {
            ActuatorConfig::Rotors(RotorConfig {
                arm_length: val(l.rotor_arm_length),
                thrust_min: val(l.rotor_thrust_min),
                thrust_max: val(l.rotor_thrust_max),
                yaw_coefficient: val(l.rotor_yaw_coefficient),
                time_constant: 0.0,
            })
        } else {
            ActuatorConfig::Ideal
        };
        let config = PlantConfig {
            body_mass: val(l.body_mass),
            body_inertia: a3(values, l.j_b),
            gravity: val(l.gravity),
            thrust_line: if val(l.thrust_line) == 2.0 {
                ThrustLine::AtBodyOrigin
            } else {
                ThrustLine::ThroughCog
            },
            ideal_attitude: false,
            actuators,
        };
        let torque = val(l.arm_actuation) == 2.0;
        if torque && config.thrust_line != ThrustLine::AtBodyOrigin {
            return Err(
                "invalid value for `thrust_line`: 1 = through_cog (expected 2 = at_body_origin \
                 with arm_actuation = torque: a thrust line through the moving CoG has no \
                 joint reactions)"
                    .to_string(),
            );
        }
        let t = ModelKind::Plant.table();
        let drive = DriveConfig {
            torque_max: super::arm::per_joint(t, values, "torque_max"),
            viscous: super::arm::per_joint(t, values, "viscous"),
            coulomb: super::arm::per_joint(t, values, "coulomb"),
            limits: (values[t.vr("joint_limits")] != 0.0).then(|| {
                let (lo, hi) = (t.vr("limit_lower"), t.vr("limit_upper"));
                (0..super::arm::JOINTS)
                    .map(|j| [values[lo + j], values[hi + j]])
                    .collect()
            }),
            limit_stiffness: super::arm::per_joint(t, values, "limit_stiffness"),
            limit_damping: super::arm::per_joint(t, values, "limit_damping"),
            ..DriveConfig::default()
        };
        let actuation = if torque {
            Actuation::Torque
        } else {
            Actuation::Prescribed
        };
        let arm = super::arm::arm_config(t, values, actuation, drive);
        let payload = Payload {
            mass: val(l.payload_mass),
            t_grasp: val(l.t_grasp),
        };
        let plant = Plant::new(&config, &arm, &payload).map_err(|e| fmu_message(&e.to_string()))?;
        let rotors = if rotor_mode {
            let a = Actuators::new(&actuators).map_err(|e| fmu_message(&e.to_string()))?;
            Some((a, val(l.rotor_thrust_min), val(l.rotor_thrust_max)))
        } else {
            None
        };
        let h = positive("internal_step", val(l.internal_step))?;
        if h > 0.1 {
            return Err(format!(
                "invalid value for `internal_step`: {h} (expected a step in (0, 0.1] s)"
            ));
        }
        let bounds = StateBounds {
            position: positive("bound_position", val(l.bound_position))?,
            velocity: positive("bound_velocity", val(l.bound_velocity))?,
            rate: positive("bound_rate", val(l.bound_rate))?,
        };
        for (name, at) in [
            ("X0", l.x0),
            ("V0", l.v0),
            ("euler0", l.euler0),
            ("omega0", l.omega0),
        ] {
            finite(name, &values[at..at + 3])?;
        }
        let state = State {
            x: v3(values, l.x0),
            v: v3(values, l.v0),
            q: quat_from_euler(&v3(values, l.euler0)),
            omega: v3(values, l.omega0),
        };
        let disturbance = match disturbance_config(values) {
            Some(c) => Some(
                c.build_for(horizon)
                    .map_err(|e| fmu_message(&e.to_string()))?,
            ),
            None => None,
        };
        let events = disturbance
            .as_ref()
            .map(Disturbance::breakpoints)
            .unwrap_or_default();
        let stepper =
            Stepper::new(plant, state, events, 0.0, f64::INFINITY, bounds).map_err(|e| {
                match divergence(&e) {
                    Some(d) => format!("the initial state is outside the divergence bounds: {d}"),
                    None => e.to_string(),
                }
            })?;
        let sensors = match sensor_spec(values) {
            Some(spec) => Some(
                Sensors::new(&spec, h, start, val(l.gravity))
                    .map_err(|e| sensor_message(&e.to_string()))?,
            ),
            None => None,
        };
        let s = *stepper.state();
        let encoders = match (sensor_spec(values), stepper.actuated()) {
            (Some(spec), true) => Encoders::new(&spec.encoders, h, start)
                .map_err(|e| sensor_message(&e.to_string()))?,
            _ => Encoders::exact(),
        };
        let mut run = PlantRun {
            lay: l,
            stepper,
            rotors,
            disturbance,
            h,
            start,
            sensors,
            reading: Reading {
                measured: s.measured(start),
                gyro: s.omega,
                accel: Vec3::zeros(),
            },
            me_event: 0,
            me_saturation: None,
            pending: None,
            encoders,
            joints_m: JointMeasured::default(),
        };
        run.me_sync(start);
        let held = HeldLoads {
            force: v3(values, l.f_ext),
            torque: v3(values, l.tau_ext),
        };
        if run.sensing() {
            // A non-finite load would enter the sensors' streams for good (without
            // sensors the reading is just the truth, and doStep refuses such inputs).
            for (name, at) in [("F_ext", l.f_ext), ("tau_ext", l.tau_ext)] {
                finite(name, &values[at..at + 3])?;
            }
        }
        run.sense(start, &Input::default(), held)
            .map_err(|e| format!("the first sensor reading at t = {start} s failed: {e}"))?;
        Ok(run)
    }

    /// Whether the core's sensors run (`sensor_profile` is not `off`).
    pub fn sensing(&self) -> bool {
        self.sensors.is_some()
    }

    /// The reading at the tick `t` (s) of the current state, with the input `u` held over
    /// the sub-step that ends at `t` and the loads at `t` (the native loop's rule).
    fn sense(&mut self, t: f64, u: &Input, held: HeldLoads) -> Result<(), Error> {
        let mut loads = StageLoads {
            disturbance: self.disturbance.as_ref(),
            held,
        };
        let xdd = self.stepper.acceleration(t, u, &mut loads)?;
        let s = *self.stepper.state();
        if let Some(fs) = self.stepper.full_state() {
            self.joints_m = self.encoders.measure(t, fs);
        }
        self.reading = match self.sensors.as_mut() {
            Some(se) => se.measure(t, &s, &xdd)?,
            None => {
                let g = self.stepper.plant().config().gravity;
                Reading {
                    measured: s.measured(t),
                    gyro: s.omega,
                    accel: s.q.inverse_transform_vector(&(xdd + g * Vec3::z())),
                }
            }
        };
        Ok(())
    }

    /// The current state.
    pub fn state(&self) -> &State {
        self.stepper.state()
    }

    /// The internal RK4 step, s.
    pub fn internal_step(&self) -> f64 {
        self.h
    }

    /// Takes the pending reading (sensing off: the truth at the end of the last step).
    /// Infallible: without sensors the reading is the plant derivative, which never
    /// fails.
    pub fn settle_reading(&mut self) {
        if let Some((t, u, held)) = self.pending.take() {
            let r = self.sense(t, &u, held);
            debug_assert!(r.is_ok(), "the true reading cannot fail: {r:?}");
        }
    }

    /// Whether `vr` is a measured output (`X_m`, `V_m`, `q_m`, `omega_m`, `acc_m`: the
    /// reading; `theta_m`, `theta_dot_m` with sensing on, the encoders' reading — without
    /// sensing they are the true joints, written with the true outputs).
    pub fn is_measured(&self, vr: u32) -> bool {
        let l = self.lay;
        let vr = vr as usize;
        let encoders = if self.sensing() { 3 } else { 0 };
        [
            (l.x_m, 3),
            (l.v_m, 3),
            (l.q_m, 4),
            (l.omega_m, 3),
            (l.acc_m, 3),
            (l.theta_m, encoders),
            (l.theta_dot_m, encoders),
        ]
        .iter()
        .any(|(at, n)| (*at..at + n).contains(&vr))
    }

    /// Writes the outputs for time `t` into `values` (the reading taken first).
    pub fn write_outputs(&mut self, t: f64, values: &mut [f64]) {
        self.settle_reading();
        self.write_true_outputs(t, values);
        self.write_reading(values);
    }

    /// Writes the outputs of the true state for time `t` into `values` (`X`, `V`, `q`,
    /// `euler`, `omega`, `cog`, `mass`).
    pub fn write_true_outputs(&mut self, t: f64, values: &mut [f64]) {
        let l = self.lay;
        let s = *self.stepper.state();
        put3(values, l.x, &s.x);
        put3(values, l.v, &s.v);
        let q = s.q.quaternion();
        values[l.q..l.q + 4].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        put3(values, l.euler, &s.euler());
        put3(values, l.omega, &s.omega);
        let plant = self.stepper.plant_mut();
        let held = plant.payload_held(t);
        let mp = plant.mass_properties(t, held);
        put3(values, l.cog, &mp.cog);
        values[l.mass] = mp.mass;
        let (theta, theta_dot) = self.joints(t);
        values[l.theta..l.theta + 3].copy_from_slice(&theta);
        values[l.theta_dot..l.theta_dot + 3].copy_from_slice(&theta_dot);
        if !self.sensing() || !self.stepper.actuated() {
            // Exact encoders (sensing off; the prescribed motion): the truth.
            values[l.theta_m..l.theta_m + 3].copy_from_slice(&theta);
            values[l.theta_dot_m..l.theta_dot_m + 3].copy_from_slice(&theta_dot);
        }
    }

    /// The joint angles and rates at time `t` (s): the states of a torque-actuated arm,
    /// or the prescribed motion (`joint_trajectory` at `t`).
    pub fn joints(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let mut theta = [0.0; 3];
        let mut theta_dot = [0.0; 3];
        match self.stepper.full_state() {
            Some(fs) => {
                theta.copy_from_slice(&fs.theta[..3]);
                theta_dot.copy_from_slice(&fs.theta_dot[..3]);
            }
            None => {
                let r = self.stepper.plant().arm().joint_trajectory().eval(t);
                theta.copy_from_slice(&r.q[..3]);
                theta_dot.copy_from_slice(&r.qd[..3]);
            }
        }
        (theta, theta_dot)
    }

    /// Writes the measured outputs of the last reading into `values`.
    fn write_reading(&self, values: &mut [f64]) {
        let l = self.lay;
        let m = &self.reading.measured;
        put3(values, l.x_m, &m.x);
        put3(values, l.v_m, &m.v);
        let q = m.q.quaternion();
        values[l.q_m..l.q_m + 4].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        put3(values, l.omega_m, &m.omega);
        put3(values, l.acc_m, &self.reading.accel);
        if self.sensing() && self.stepper.actuated() {
            let m = &self.joints_m;
            values[l.theta_m..l.theta_m + 3].copy_from_slice(&m.theta[..3]);
            values[l.theta_dot_m..l.theta_dot_m + 3].copy_from_slice(&m.theta_dot[..3]);
        }
    }

    /// A torque-actuated arm: the joint torque commands `tau_joint` in `values`, held by
    /// the core's stepper (through the drive clamp) until the next call. Nothing with a
    /// prescribed arm.
    pub fn hold_joint_command(&mut self, values: &[f64]) -> Result<(), String> {
        if !self.stepper.actuated() {
            return Ok(());
        }
        let at = self.lay.tau_joint;
        let tau = &values[at..at + 3];
        if let Some(i) = tau.iter().position(|x| !x.is_finite()) {
            return Err(format!(
                "input `tau_joint[{}]` is not finite ({})",
                i + 1,
                tau[i]
            ));
        }
        self.stepper
            .set_joint_command(tau)
            .map_err(|e| fmu_message(&e.to_string()))
    }

    /// The input held over the step, from the input values.
    fn input(&self, values: &[f64]) -> Result<(Input, HeldLoads), String> {
        let l = self.lay;
        let check = |name: &str, at: usize, n: usize| -> Result<(), String> {
            for i in 0..n {
                let x = values[at + i];
                if !x.is_finite() {
                    let full = if n == 1 {
                        name.to_string()
                    } else {
                        format!("{name}[{}]", i + 1)
                    };
                    return Err(format!("input `{full}` is not finite ({x})"));
                }
            }
            Ok(())
        };
        check("F_ext", l.f_ext, 3)?;
        check("tau_ext", l.tau_ext, 3)?;
        let u = match &self.rotors {
            Some((mixer, lo, hi)) => {
                check("rotor", l.rotor, 4)?;
                let mut t = [0.0; 4];
                for i in 0..4 {
                    let r = values[l.rotor + i];
                    t[i] = match self.me_saturation.map(|m| m[i]) {
                        None => r.clamp(*lo, *hi),
                        Some(-1) => *lo,
                        Some(1) => *hi,
                        Some(_) => r,
                    };
                }
                mixer.wrench_of(&t)
            }
            None => {
                check("f", l.f, 1)?;
                check("tau", l.tau, 3)?;
                Input {
                    thrust: values[l.f],
                    torque: v3(values, l.tau),
                }
            }
        };
        let loads = HeldLoads {
            force: v3(values, l.f_ext),
            torque: v3(values, l.tau_ext),
        };
        Ok((u, loads))
    }

    /// Integrates from `t0` over `step` s with the inputs in `values` held: RK4
    /// sub-steps of the internal step on the grid `t0 + k h`, the last one ending at
    /// `t0 + step` exactly (the core's [`SubSteps`]), each split at `t_grasp` by the
    /// core's [`Stepper`]. With sensors, the core's [`Sensors::measure`] after every
    /// sub-step (with that sub-step's input), so every sub-step must end on the sensors'
    /// grid `start + n h`; without, the true reading at the end of the step. On failure
    /// the state is the last good one, the reading the one there, and `Stop::t_ok` its
    /// time.
    pub fn do_step(&mut self, t0: f64, step: f64, values: &[f64]) -> Result<(), Stop> {
        let (u, loads) = self
            .input(values)
            .map_err(|reason| Stop { t_ok: t0, reason })?;
        self.hold_joint_command(values)
            .map_err(|reason| Stop { t_ok: t0, reason })?;
        let grid = SubSteps::new(t0, t0 + step, self.h);
        if self.sensors.is_some() {
            // The sensors tick on `start + n h`: the step must end on that grid (its
            // start does, by induction).
            let r = (t0 + step - self.start) / self.h;
            if (r - r.round()).abs() > GRID_TOL {
                return Err(Stop {
                    t_ok: t0,
                    reason: format!(
                        "with sensing on (sensor_profile is not off) a communication step must \
                         end on the grid start + n internal_step = {} + n {} s; the step from \
                         {t0} s over {step} s does not (use multiples of internal_step)",
                        self.start, self.h
                    ),
                });
            }
        }
        for j in 0..grid.count() {
            let (t, next) = self.stepper.substep(&grid, j);
            let mut stage = StageLoads {
                disturbance: self.disturbance.as_ref(),
                held: loads,
            };
            let stepped = self.stepper.step(t, next, &u, &mut stage);
            if stepped.is_err() && self.sensors.is_none() && j > 0 {
                // Without sensors the reading is the truth at the state kept (`t`, the
                // end of the last good sub-step, with its input); the plant derivative
                // behind it cannot fail. (At j = 0 the state kept is the communication
                // point's and so is the pending reading.)
                self.pending = Some((t, u, loads));
            }
            if let Err(e) = stepped {
                let reason = match divergence(&e) {
                    Some(d) => format!(
                        "the state diverged in the sub-step from t = {t} s to {next} s: {d}; \
                         stopped at t = {t} s"
                    ),
                    None => format!("the plant step from t = {t} s failed: {e}"),
                };
                return Err(Stop { t_ok: t, reason });
            }
            if self.sensors.is_some() {
                self.sense(next, &u, loads).map_err(|e| Stop {
                    t_ok: next,
                    reason: format!("the sensor reading at t = {next} s failed: {e}"),
                })?;
            } else if j + 1 == grid.count() {
                self.pending = Some((next, u, loads));
            }
        }
        Ok(())
    }

    /// Model Exchange: the time at which the model is evaluated for the host's time `t`
    /// (s). Mirrors the left-limit rule of the core's stepper: up to a time event not yet
    /// handled in Event Mode the model sees the left limit there (no jump of the mass or
    /// the loads before the event is announced), after it the new value.
    fn me_time(&self, t: f64) -> f64 {
        let times = self.stepper.events().times();
        let t = match self.me_event.checked_sub(1).and_then(|i| times.get(i)) {
            // at (or within the event tolerance below) a handled event: the right value
            Some(&e) if t < e => e,
            _ => t,
        };
        match times.get(self.me_event) {
            Some(&e) if t >= e => prev_float(e),
            _ => t,
        }
    }

    /// Model Exchange: the derivative of the [`NX`] continuous states (X, V, q, Ω: the
    /// layout of [`State::to_vector`], then θ, θ̇ of the torque-actuated arm) at the
    /// host's time `t` (s) with the inputs in `values`: the core's [`Plant::derivative`]
    /// or, with `arm_actuation = torque`, [`Stepper::full_derivative`] (the functions every
    /// RK4 stage of the Co-Simulation calls) with the built-in disturbance at `t` and the
    /// inputs `F_ext`, `tau_ext`, `tau_joint`. With a prescribed arm the joint states are
    /// inert (derivative 0): the arm follows `joint_trajectory` exactly. Also refreshes
    /// the reading (the measured outputs: the truth at `t`, the specific force from this
    /// derivative).
    pub fn me_derivative(&mut self, t: f64, values: &[f64]) -> Result<[f64; NX], String> {
        let te = self.me_time(t);
        let (d, accel) = self.derivative_at(te, values)?;
        let s = *self.stepper.state();
        self.reading = Reading {
            measured: s.measured(t),
            gyro: s.omega,
            accel,
        };
        if let Some(fs) = self.stepper.full_state() {
            self.joints_m = self.encoders.measure(t, fs);
        }
        Ok(d)
    }

    /// The derivative of the 13 continuous states at time `te` (s, as the model sees
    /// it) for the current state and the inputs in `values`, and the specific force
    /// there (m/s², B); nothing changes (a Co-Simulation get of `der(...)` reads it at
    /// the communication point).
    pub fn derivative_at(&mut self, te: f64, values: &[f64]) -> Result<([f64; NX], Vec3), String> {
        let t = te;
        let (u, held) = self.input(values)?;
        let s = *self.stepper.state();
        let g = self.stepper.plant().config().gravity;
        if self.stepper.actuated() {
            self.hold_joint_command(values)?;
            let mut loads = StageLoads {
                disturbance: self.disturbance.as_ref(),
                held,
            };
            let d = self
                .stepper
                .full_derivative(te, &u, &mut loads)
                .map_err(|e| format!("the plant derivative at t = {t} s failed: {e}"))?;
            let xdd = Vec3::new(d[3], d[4], d[5]);
            let mut out = [0.0; NX];
            out.copy_from_slice(&d.as_slice()[..NX]);
            return Ok((out, s.q.inverse_transform_vector(&(xdd + g * Vec3::z()))));
        }
        let (f_ext, tau_ext) = StageLoads {
            disturbance: self.disturbance.as_ref(),
            held,
        }
        .loads(te, &s);
        let d = self
            .stepper
            .plant_mut()
            .derivative(te, &s, &u, &f_ext, &tau_ext)
            .map_err(|e| format!("the plant derivative at t = {t} s failed: {e}"))?;
        let xdd = Vec3::new(d[3], d[4], d[5]);
        let mut out = [0.0; NX];
        out[..13].copy_from_slice(d.as_slice());
        Ok((out, s.q.inverse_transform_vector(&(xdd + g * Vec3::z()))))
    }

    /// Model Exchange: the outputs at the host's time `t` (s) for the current state and
    /// inputs (the mass properties at the evaluation time of [`PlantRun::me_derivative`]).
    pub fn me_outputs(&mut self, t: f64, values: &mut [f64]) -> Result<(), String> {
        self.me_derivative(t, values)?;
        let te = self.me_time(t);
        self.write_outputs(te, values);
        Ok(())
    }

    /// Model Exchange, Event Mode at the host's time `t` (s) with the inputs in `values`:
    /// every time event at or before `t` (within [`ME_EVENT_TOL`]) is handled from now
    /// on, and the rotor saturation is chosen anew from the inputs (the state events of
    /// [`PlantRun::me_indicators`]); returns the next time event (the payload grasp, a
    /// disturbance step or sample knot: the events the Co-Simulation grid splits at),
    /// None when there is none.
    pub fn me_event_update(&mut self, t: f64, values: &[f64]) -> Option<f64> {
        let times = self.stepper.events().times();
        let tol = ME_EVENT_TOL * t.abs().max(1.0);
        while times.get(self.me_event).is_some_and(|e| *e <= t + tol) {
            self.me_event += 1;
        }
        let next = times.get(self.me_event).copied();
        self.me_choose_saturation(values);
        next
    }

    /// Model Exchange: the rotor saturation the rotor inputs in `values` select (at an
    /// event; for a restored FMU state of a Model Exchange instance).
    pub fn me_choose_saturation(&mut self, values: &[f64]) {
        if let Some((_, lo, hi)) = &self.rotors {
            let r = &values[self.lay.rotor..self.lay.rotor + 4];
            self.me_saturation = Some(std::array::from_fn(|i| {
                if r[i] < *lo {
                    -1
                } else if r[i] > *hi {
                    1
                } else {
                    0
                }
            }));
        }
    }

    /// Model Exchange: the [`NZ`] event indicators for the state and the inputs in
    /// `values`: per rotor `rotor[i] - rotor_thrust_min` and `rotor_thrust_max - rotor[i]`
    /// (N; a sign change is a saturation switch), then per joint `theta[j] -
    /// limit_lower[j]` and `limit_upper[j] - theta[j]` (rad; a sign change is a
    /// joint-limit contact switch, where the limit spring-damper starts or stops
    /// acting). An indicator of a switch the model does not have (ideal actuators; a
    /// prescribed arm or `joint_limits` off) is 1.
    pub fn me_indicators(&self, values: &[f64]) -> Result<[f64; NZ], String> {
        let mut z = [1.0; NZ];
        if let Some((_, lo, hi)) = &self.rotors {
            for i in 0..4 {
                let r = values[self.lay.rotor + i];
                if !r.is_finite() {
                    return Err(format!("input `rotor[{}]` is not finite ({r})", i + 1));
                }
                z[2 * i] = r - lo;
                z[2 * i + 1] = hi - r;
            }
        }
        if let (Some(fs), Some(fb)) = (self.stepper.full_state(), self.stepper.plant().floating()) {
            for j in 0..fs.n.min(3) {
                if let Some(l) = fb.drive(j).limits {
                    z[8 + 2 * j] = fs.theta[j] - l.lower;
                    z[9 + 2 * j] = l.upper - fs.theta[j];
                }
            }
        }
        Ok(z)
    }

    /// Model Exchange: forgets which events were handled and handles those strictly
    /// before `t` (s) (a restored FMU state; the start of a run).
    pub fn me_sync(&mut self, t: f64) {
        self.me_event = self.stepper.events().times().partition_point(|e| *e < t);
    }

    /// Model Exchange, completed integrator step: renormalises the quaternion (as every
    /// Co-Simulation RK4 step does) and checks the divergence bounds; the error names the
    /// variable, its value and its bound.
    pub fn me_completed_step(&mut self, t: f64) -> Result<(), String> {
        if let Some(fs) = self.stepper.full_state() {
            let fs = FloatingState::from_vector(&fs.to_vector(), fs.n);
            return self
                .stepper
                .set_full_state(fs, t)
                .map_err(|e| match divergence(&e) {
                    Some(d) => format!("the state diverged at t = {t} s: {d}"),
                    None => e.to_string(),
                });
        }
        let s = State::from_vector(&self.stepper.state().to_vector());
        self.stepper.set_state(s);
        match s.check(self.stepper.bounds()) {
            None => Ok(()),
            Some((variable, value, bound)) => Err(format!(
                "the state diverged at t = {t} s: {} = {value:e} (bound {bound:e})",
                fmu_state_name(&variable)
            )),
        }
    }

    /// The plant state as [`NX`] numbers (the continuous states; for snapshots): the
    /// base's 13, then θ, θ̇ of a torque-actuated arm (0 with a prescribed arm).
    pub fn state_vector(&self) -> [f64; NX] {
        let mut out = [0.0; NX];
        match self.stepper.full_state() {
            Some(fs) => out.copy_from_slice(&fs.to_vector().as_slice()[..NX]),
            None => out[..13].copy_from_slice(self.stepper.state().to_vector().as_slice()),
        }
        out
    }

    /// Restores the last reading (sensing off) at time `t` (s) from the measured outputs
    /// in `values` (of a saved state), so that the outputs after an early stop in the next step's first
    /// sub-step are the saved ones.
    pub fn set_reading(&mut self, t: f64, values: &[f64]) {
        self.pending = None;
        let l = self.lay;
        let q = &values[l.q_m..l.q_m + 4];
        let s = State {
            x: v3(values, l.x_m),
            v: v3(values, l.v_m),
            q: UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3])),
            omega: v3(values, l.omega_m),
        };
        self.reading = Reading {
            measured: s.measured(t),
            gyro: s.omega,
            accel: v3(values, l.acc_m),
        };
        if self.stepper.actuated() {
            self.joints_m.theta[..3].copy_from_slice(&values[l.theta_m..l.theta_m + 3]);
            self.joints_m.theta_dot[..3].copy_from_slice(&values[l.theta_dot_m..l.theta_dot_m + 3]);
        }
    }

    /// Restores a state from [`PlantRun::state_vector`] (bit-exact: the quaternion is
    /// not renormalised; the joint entries are ignored with a prescribed arm). With a
    /// torque-actuated arm a state outside the divergence bounds is refused (at time `t`,
    /// s), the state unchanged.
    pub fn set_state_vector(&mut self, y: &[f64; NX], t: f64) -> Result<(), String> {
        let base = State {
            x: Vec3::new(y[0], y[1], y[2]),
            v: Vec3::new(y[3], y[4], y[5]),
            q: UnitQuaternion::new_unchecked(Quaternion::new(y[6], y[7], y[8], y[9])),
            omega: Vec3::new(y[10], y[11], y[12]),
        };
        if !self.stepper.actuated() {
            self.stepper.set_state(base);
            return Ok(());
        }
        let (theta, theta_dot) = y[13..].split_at(3);
        let fs = FloatingState::new(&base, theta, theta_dot).map_err(|e| e.to_string())?;
        self.stepper
            .set_full_state(fs, t)
            .map_err(|e| match divergence(&e) {
                Some(d) => format!("the state at t = {t} s is outside the divergence bounds: {d}"),
                None => e.to_string(),
            })?;
        self.joints_m = self.encoders.measure(t, &fs);
        Ok(())
    }
}

#[cfg(test)]
mod message_tests {
    use super::{fmu_message, plant_variable};

    #[test]
    fn scenario_keys_become_fmu_variables() {
        assert_eq!(
            plant_variable("plant.body_inertia[0]").as_deref(),
            Some("J_b[1]")
        );
        assert_eq!(plant_variable("plant.body_inertia").as_deref(), Some("J_b"));
        assert_eq!(
            plant_variable("arm.dh[2].alpha").as_deref(),
            Some("dh_alpha[3]")
        );
        assert_eq!(
            plant_variable("arm.link_masses[1]").as_deref(),
            Some("link_mass[2]")
        );
        assert_eq!(
            plant_variable("payload.t_grasp").as_deref(),
            Some("t_grasp")
        );
        assert_eq!(plant_variable("plant.thrust_line"), None);
        assert_eq!(plant_variable("arm.dh[x].alpha"), None);
        assert_eq!(
            fmu_message("invalid value for `plant.body_inertia`: [1.0, 1.0, 3.0] (expected x)"),
            "invalid value for `J_b`: [1.0, 1.0, 3.0] (expected x)"
        );
        assert_eq!(
            fmu_message("invalid value for `disturbance.wind.gust.start`: -1 (expected y)"),
            "invalid value for `gust_start`: -1 (expected y)"
        );
    }
}
