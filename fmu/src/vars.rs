//! The variable tables of the three models. One `const` table per model drives the
//! get/set dispatch, the model code's value layout, `modelDescription.xml`, the HTML
//! documentation, the Markdown table in `docs/fmu.md` and the GUID/instantiation token
//! (a hash of the table), so none of them can drift from the binary.
//!
//! A table is a list of [`Group`]s; a group of length `n > 0` expands to the scalar
//! variables `base[1] … base[n]` (structured naming), length 0 to the scalar `base`.
//! Value references are the positions of the scalars in the expanded list (0 = `time`).

use std::sync::LazyLock;
use uamkit_core::control::catalogue::{GainKind, GainSpec, Value};
use uamkit_core::control::registry::{self, ControllerKind};

/// Data type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `Real` (FMI 2) / `Float64` (FMI 3).
    Real,
    /// `Integer` (FMI 2) / `Int32` (FMI 3); used for choices, with `min`/`max`.
    Integer,
    /// `Boolean`.
    Boolean,
}

/// Causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// The independent variable `time`.
    Independent,
    /// A fixed parameter (settable before and during initialization only).
    Parameter,
    /// A continuous input (settable at every communication point).
    Input,
    /// An output (calculated).
    Output,
}

impl Causality {
    /// The FMI attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Independent => "independent",
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// A group of variables sharing a base name, type, causality, unit and description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Group {
    /// Base name (`tau` for `tau[1..3]`).
    pub base: &'static str,
    /// Number of elements; 0 for a scalar without index.
    pub len: usize,
    /// Data type.
    pub kind: Kind,
    /// Causality.
    pub causality: Causality,
    /// Unit (one of [`UNITS`]), or "" for none.
    pub unit: &'static str,
    /// Start values: one per element, or one for all; empty for outputs and `time`.
    pub start: &'static [f64],
    /// Smallest accepted value (parameters), declared in the XML as `min` and checked
    /// by every set.
    pub min: Option<f64>,
    /// Largest accepted value (parameters), declared in the XML as `max` and checked
    /// by every set.
    pub max: Option<f64>,
    /// Description (units in brackets are not repeated here).
    pub description: &'static str,
    /// Choices (Integer parameters): the item names of the values `1..=n`, declared as
    /// an enumeration type (FMI 2 `SimpleType`, FMI 3 `EnumerationType`, get/set
    /// through `fmi3GetInt64`/`fmi3SetInt64`); empty for other variables.
    pub items: &'static [&'static str],
    /// Outputs: the base names of the inputs the output depends on at a communication
    /// point (direct feedthrough); empty: none.
    pub out_deps: &'static [&'static str],
    /// Outputs: the base names of the parameters and inputs the initial value depends on.
    pub init_deps: &'static [&'static str],
    /// The controller model's gains: the catalogue entry, whose rule (with the bounds
    /// FMI's inclusive `min`/`max` cannot state: `> 0`, `< π/2`) every set checks.
    pub gain: Option<&'static GainSpec>,
    /// Whether [`Group::gain`] is an arm-controller gain (variable `arm_<name>`, messages
    /// under the scenario's `arm.controller`), not a flight controller's.
    pub arm_gain: bool,
}

impl Group {
    /// The same group with the smallest accepted value `m` (inclusive).
    pub const fn at_least(self, m: f64) -> Group {
        let mut g = self;
        g.min = Some(m);
        g
    }

    /// The same group with the accepted range `[lo, hi]` (inclusive).
    pub const fn within(self, lo: f64, hi: f64) -> Group {
        let mut g = self;
        g.min = Some(lo);
        g.max = Some(hi);
        g
    }
}

const fn group(
    base: &'static str,
    len: usize,
    kind: Kind,
    causality: Causality,
    unit: &'static str,
    start: &'static [f64],
    description: &'static str,
) -> Group {
    Group {
        base,
        len,
        kind,
        causality,
        unit,
        start,
        min: None,
        max: None,
        description,
        items: &[],
        out_deps: &[],
        init_deps: &[],
        gain: None,
        arm_gain: false,
    }
}

/// Generates the constructors of real groups of one causality (`param`, `input`).
macro_rules! real_groups {
    ($($(#[$doc:meta])* $name:ident => $causality:ident;)*) => {$(
        $(#[$doc])*
        const fn $name(
            base: &'static str,
            len: usize,
            unit: &'static str,
            start: &'static [f64],
            description: &'static str,
        ) -> Group {
            group(base, len, Kind::Real, Causality::$causality, unit, start, description)
        }
    )*};
}

/// A scalar integer parameter (no unit).
const fn int_param(base: &'static str, start: &'static [f64], description: &'static str) -> Group {
    group(
        base,
        0,
        Kind::Integer,
        Causality::Parameter,
        "",
        start,
        description,
    )
}

real_groups! {
    /// A real parameter.
    param => Parameter;
    /// A real input.
    input => Input;
}

const fn choice(
    base: &'static str,
    start: &'static [f64],
    items: &'static [&'static str],
    description: &'static str,
) -> Group {
    let mut g = int_param(base, start, description);
    g.min = Some(1.0);
    g.max = Some(items.len() as f64);
    g.items = items;
    g
}

const fn integer(
    base: &'static str,
    start: &'static [f64],
    min: f64,
    max: f64,
    description: &'static str,
) -> Group {
    int_param(base, start, description).within(min, max)
}

/// A Boolean parameter that starts false.
const fn flag_off(base: &'static str, description: &'static str) -> Group {
    group(
        base,
        0,
        Kind::Boolean,
        Causality::Parameter,
        "",
        &[0.0],
        description,
    )
}

const fn flag(base: &'static str, description: &'static str) -> Group {
    group(
        base,
        0,
        Kind::Boolean,
        Causality::Parameter,
        "",
        &[1.0],
        description,
    )
}

const fn output(
    base: &'static str,
    len: usize,
    unit: &'static str,
    description: &'static str,
    out_deps: &'static [&'static str],
    init_deps: &'static [&'static str],
) -> Group {
    let mut g = group(
        base,
        len,
        Kind::Real,
        Causality::Output,
        unit,
        &[],
        description,
    );
    g.out_deps = out_deps;
    g.init_deps = init_deps;
    g
}

const TIME: Group = group(
    "time",
    0,
    Kind::Real,
    Causality::Independent,
    "s",
    &[],
    "Simulation time",
);

/// Parameters the arm's kinematics (and so the CoG) depend on.
const ARM_DEPS: &[&str] = &[
    "body_mass",
    "link_mass",
    "dh_alpha",
    "dh_a",
    "dh_d",
    "dh_theta",
    "mount_translation",
    "mount_rpy",
    "payload_mass",
    "t_grasp",
    "joint_trajectory",
    "joint_angle",
];
const MASS_DEPS: &[&str] = &["body_mass", "link_mass", "payload_mass", "t_grasp"];
/// Parameters the initial measured state depends on.
const SENSE_DEPS: &[&str] = &[
    "X0",
    "V0",
    "euler0",
    "omega0",
    "internal_step",
    "sensor_profile",
    "sensor_seed",
    "sigma_gyro",
    "sigma_accel",
    "sigma_position",
    "sigma_velocity",
    "position_rate",
    "position_latency",
];
/// The concatenation of `parts`, an array of their total length `N` (checked where the
/// constant is evaluated; the first part must not be empty). The variable tables and the
/// dependency lists are built from parts with it, through [`concat_slices!`], which
/// counts `N`.
const fn concat_slices<T: Copy, const N: usize>(parts: &[&[T]]) -> [T; N] {
    let mut out = [parts[0][0]; N];
    let mut k = 0;
    let mut p = 0;
    while p < parts.len() {
        let mut i = 0;
        while i < parts[p].len() {
            out[k] = parts[p][i];
            k += 1;
            i += 1;
        }
        p += 1;
    }
    assert!(k == N, "N is the parts' total length");
    out
}

/// The concatenation of the slices given, in order, as an array (compile time).
macro_rules! concat_slices {
    ($($part:expr),+ $(,)?) => {
        concat_slices::<_, { 0 $(+ $part.len())+ }>(&[$($part),+])
    };
}

/// The loads in the initial accelerometer reading (the plant's derivative at the start,
/// with zero input): the inputs and the disturbance parameters, and the body's.
const LOAD_DEPS: &[&str] = &[
    "F_ext",
    "tau_ext",
    "J_b",
    "gravity",
    "thrust_line",
    "force_constant",
    "force_sin1_amplitude",
    "force_sin1_omega",
    "force_sin1_phase",
    "force_sin2_amplitude",
    "force_sin2_omega",
    "force_sin2_phase",
    "force_step_time",
    "force_step",
    "wind",
    "wind_mean",
    "drag_coefficient",
    "dryden",
    "dryden_altitude",
    "dryden_w20",
    "dryden_airspeed",
    "dryden_seed",
    "dryden_dt",
    "gust",
    "gust_t0",
    "gust_duration",
    "gust_amplitude",
];
/// Every parameter and input the initial accelerometer reading depends on: the arm's,
/// the sensing parameters and the loads.
const SENSE_ALL_DEPS: &[&str] = &concat_slices!(ARM_DEPS, SENSE_DEPS, LOAD_DEPS);

/// Default body mass m_b, kg (paper Table 1).
const BODY_MASS: f64 = 1.68;
/// Default link point masses, kg (paper Table 1).
const LINK_MASSES: [f64; 3] = [0.05, 0.08, 0.09];
/// Default payload mass, kg.
const PAYLOAD_MASS: f64 = 1.0;
/// Default gravitational acceleration, m/s².
const GRAVITY: f64 = 9.81;
/// Hover thrust `M g` of the default vehicle (body, links and the payload held from
/// t = 0), N: the start value of `f`, so that the default experiment hovers.
pub const HOVER_THRUST: f64 =
    (BODY_MASS + LINK_MASSES[0] + LINK_MASSES[1] + LINK_MASSES[2] + PAYLOAD_MASS) * GRAVITY;

/// Largest number of joint samples of `joint_trajectory = samples`.
pub const MAX_JOINT_SAMPLES: usize = 16;

/// The parameters of the torque-actuated arm's model that the plant and the controller
/// model share (SPEC §11): link inertias, armature and the joint samples.
const ARM_SHARED: &[Group] = &[
    param("link_inertia_xx", 3, "kg.m2", &[0.0], "Rotational inertia of link mass i about its point mass, Ixx in the axes of DH frame i (arm_actuation = torque)").at_least(0.0),
    param("link_inertia_yy", 3, "kg.m2", &[0.0], "Link inertia Iyy in the axes of DH frame i (arm_actuation = torque)").at_least(0.0),
    param("link_inertia_zz", 3, "kg.m2", &[0.0], "Link inertia Izz in the axes of DH frame i (arm_actuation = torque)").at_least(0.0),
    param("armature", 3, "kg.m2", &[DRIVE_ARMATURE], "Joint drive armature I_a (reflected rotor inertia), added to the joint's diagonal of the mass matrix (arm_actuation = torque)").at_least(0.0),
    integer("joint_sample_count", &[2.0], 2.0, MAX_JOINT_SAMPLES as f64, "Joint samples (joint_trajectory = 3): how many of the samples below are used (the first ones)"),
    param("joint_sample_t", MAX_JOINT_SAMPLES, "s", &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0], "Joint samples: sample times, strictly increasing over the samples used"),
    param("joint_sample_angle_1", MAX_JOINT_SAMPLES, "rad", &[0.0], "Joint samples: joint 1's angle at each sample time"),
    param("joint_sample_angle_2", MAX_JOINT_SAMPLES, "rad", &[0.0], "Joint samples: joint 2's angle at each sample time"),
    param("joint_sample_angle_3", MAX_JOINT_SAMPLES, "rad", &[0.0], "Joint samples: joint 3's angle at each sample time"),
    choice("joint_interpolation", &[1.0], &["cubic", "quintic"], "Joint samples: interpolation per joint, 1 = cubic, 2 = quintic"),
];

/// Default drive armature, kg·m² (the core's `[arm.drive]` default).
const DRIVE_ARMATURE: f64 = uamkit_core::arm::actuation::DriveConfig::ARMATURE;

/// The plant model without the actuated arm (SPEC §2–4, §7): the head, the arm geometry
/// ([`ARM_GEOMETRY`]), the payload ([`PAYLOAD`]), the rest.
const PLANT_HEAD: &[Group] = &[
    TIME,
    // Inputs.
    input("f", 0, "N", &[HOVER_THRUST], "Total thrust along +z_B (ideal actuators; actuators = 1); starts at the hover thrust of the default vehicle, M g"),
    input("tau", 3, "N.m", &[0.0], "Body torques (B frame; ideal actuators; actuators = 1)"),
    input("rotor", 4, "N", &[HOVER_THRUST / 4.0], "Rotor thrusts, front-left, back-left, back-right, front-right (rotor mode; actuators = 2), clamped to [rotor_thrust_min, rotor_thrust_max]; start at a quarter of the default hover thrust each"),
    input("F_ext", 3, "N", &[0.0], "External force on O (W frame)"),
    input("tau_ext", 3, "N.m", &[0.0], "External pure moment (B frame)"),
    // Outputs.
    output("X", 3, "m", "Position of O (W frame, ENU)", &[], &["X0"]),
    output("V", 3, "m/s", "Velocity of O (W frame)", &[], &["V0"]),
    output("q", 4, "", "Attitude quaternion [w, x, y, z], body to world", &[], &["euler0"]),
    output("euler", 3, "rad", "ZYX Euler angles [roll, pitch, yaw]", &[], &["euler0"]),
    output("omega", 3, "rad/s", "Body rates [p, q, r] (B frame)", &[], &["omega0"]),
    output("cog", 3, "m", "CoG offset from O (B frame), arm and payload included", &[], ARM_DEPS),
    output("mass", 0, "kg", "Total mass (body, arm and payload when held)", &[], MASS_DEPS),
    // Parameters: body.
    param("body_mass", 0, "kg", &[BODY_MASS], "Body mass m_b").at_least(0.0),
    param("J_b", 3, "kg.m2", &[0.0211, 0.0219, 0.0366], "Diagonal of the body inertia about O (B frame)").at_least(0.0),
    param("gravity", 0, "m/s2", &[GRAVITY], "Gravitational acceleration").at_least(0.0),
];

/// The prescribed arm's geometry and joint motion, in the plant and the controller model
/// (their nominal arm; paper Table 1; modified DH rows 1-3 are joints, row 4 is the fixed
/// tool frame).
const ARM_GEOMETRY: &[Group] = &[
    param("link_mass", 3, "kg", &LINK_MASSES, "Point masses at the midpoints of the segments o1-o2, o2-o3, o3-o4").at_least(0.0),
    param("dh_alpha", 4, "rad", &[0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0], "Modified DH alpha_{j-1} of row j"),
    param("dh_a", 4, "m", &[0.03, 0.06, 0.08, 0.03], "Modified DH a_{j-1} of row j"),
    param("dh_d", 4, "m", &[0.0], "Modified DH d_j of row j"),
    param("dh_theta", 4, "rad", &[0.0], "Constant offset added to theta_j of row j (the whole theta_4)"),
    param("mount_translation", 3, "m", &[0.0, 0.0, -0.05], "Position of the arm's base frame 0 in B"),
    param("mount_rpy", 3, "rad", &[std::f64::consts::PI, 0.0, 0.0], "Rotation of frame 0 in B as ZYX Euler angles [roll, pitch, yaw]"),
    choice("joint_trajectory", &[1.0], &["paper", "fixed", "samples"], "Joint motion (the arm's motion with arm_actuation = prescribed, the arm controller's reference with torque): 1 = paper Eq. 48, 2 = fixed angles joint_angle, 3 = the samples joint_sample_* interpolated per joint from rest to rest"),
    param("joint_angle", 3, "rad", &[0.0], "Fixed joint angles (joint_trajectory = 2)"),
];

/// The payload, in the plant and the controller model (after [`ARM_GEOMETRY`] in the
/// plant's table).
const PAYLOAD: &[Group] = &[
    param(
        "payload_mass",
        0,
        "kg",
        &[PAYLOAD_MASS],
        "Payload point mass at o4",
    )
    .at_least(0.0),
    param(
        "t_grasp",
        0,
        "s",
        &[0.0],
        "Time at which the payload is attached (step change of mass)",
    )
    .at_least(0.0),
];

/// The rest of the plant model without the actuated arm (after [`PAYLOAD`]): model
/// choices, integration, initial state, disturbances.
const PLANT_REST: &[Group] = &[
    // Model choices.
    choice("thrust_line", &[1.0], &["through_cog", "at_body_origin"], "Thrust line: 1 = through the CoG (paper, SPEC 3a), 2 = at the body origin (SPEC 3b)"),
    choice("actuators", &[1.0], &["ideal", "rotors"], "Actuators: 1 = ideal (inputs f, tau), 2 = X-quad rotors (inputs rotor)"),
    param("rotor_arm_length", 0, "m", &[0.225], "Rotor mode: distance from O to each rotor axis").at_least(0.0),
    param("rotor_yaw_coefficient", 0, "m", &[0.016], "Rotor mode: yaw moment per unit thrust").at_least(0.0),
    param("rotor_thrust_min", 0, "N", &[0.0], "Rotor mode: smallest rotor thrust").at_least(0.0),
    param("rotor_thrust_max", 0, "N", &[10.0], "Rotor mode: largest rotor thrust").at_least(0.0),
    // Integration and initial state.
    param("internal_step", 0, "s", &[0.001], "Internal RK4 step; a communication step is split into steps of this size and a shorter remainder").within(0.0, 0.1),
    param("X0", 3, "m", &[0.0], "Initial position of O (W frame)"),
    param("V0", 3, "m/s", &[0.0], "Initial velocity of O (W frame)"),
    param("euler0", 3, "rad", &[0.0], "Initial ZYX Euler angles"),
    param("omega0", 3, "rad/s", &[0.0], "Initial body rates (B frame)"),
    param("bound_position", 0, "m", &[1e4], "Divergence bound on |X_i|: beyond it doStep stops early (Discard, terminate)").at_least(0.0),
    param("bound_velocity", 0, "m/s", &[1e3], "Divergence bound on |V_i|").at_least(0.0),
    param("bound_rate", 0, "rad/s", &[1e3], "Divergence bound on |omega_i|").at_least(0.0),
    // Disturbances (SPEC §4), evaluated by the core at every RK4 stage (steps split at the
    // step times) and added to the inputs F_ext, tau_ext. All zero by default.
    param("force_constant", 3, "N", &[0.0], "Disturbance force on O (W frame): constant part"),
    param("force_sin1_amplitude", 3, "N", &[0.0], "Disturbance force: first sinusoid a_i sin(w_i t + phi_i), amplitude per W axis"),
    param("force_sin1_omega", 3, "rad/s", &[0.0], "Disturbance force: first sinusoid, angular frequency per axis"),
    param("force_sin1_phase", 3, "rad", &[0.0], "Disturbance force: first sinusoid, phase per axis"),
    param("force_sin2_amplitude", 3, "N", &[0.0], "Disturbance force: second sinusoid, amplitude per W axis"),
    param("force_sin2_omega", 3, "rad/s", &[0.0], "Disturbance force: second sinusoid, angular frequency per axis"),
    param("force_sin2_phase", 3, "rad", &[0.0], "Disturbance force: second sinusoid, phase per axis"),
    param("force_step_time", 0, "s", &[0.0], "Disturbance force: time of the step"),
    param("force_step", 3, "N", &[0.0], "Disturbance force: step added from force_step_time on (W frame)"),
    param("torque_constant", 3, "N.m", &[0.0], "Disturbance moment (B frame): constant part"),
    param("torque_sin1_amplitude", 3, "N.m", &[0.0], "Disturbance moment: first sinusoid a_i sin(w_i t + phi_i), amplitude per B axis"),
    param("torque_sin1_omega", 3, "rad/s", &[0.0], "Disturbance moment: first sinusoid, angular frequency per axis"),
    param("torque_sin1_phase", 3, "rad", &[0.0], "Disturbance moment: first sinusoid, phase per axis"),
    param("torque_sin2_amplitude", 3, "N.m", &[0.0], "Disturbance moment: second sinusoid, amplitude per B axis"),
    param("torque_sin2_omega", 3, "rad/s", &[0.0], "Disturbance moment: second sinusoid, angular frequency per axis"),
    param("torque_sin2_phase", 3, "rad", &[0.0], "Disturbance moment: second sinusoid, phase per axis"),
    param("torque_step_time", 0, "s", &[0.0], "Disturbance moment: time of the step"),
    param("torque_step", 3, "N.m", &[0.0], "Disturbance moment: step added from torque_step_time on (B frame)"),
    flag_off("wind", "Wind on: adds the linear drag drag_coefficient (v_wind - V) to the force, v_wind = wind_mean + Dryden turbulence + gust"),
    param("wind_mean", 3, "m/s", &[0.0], "Wind: mean velocity (W frame)"),
    param("drag_coefficient", 0, "N.s/m", &[0.3], "Wind: linear drag coefficient c_d").at_least(0.0),
    flag_off("dryden", "Wind: Dryden turbulence (MIL-F-8785C low altitude, seeded, deterministic) on; generated over [0, stop time] (100 s without a positive stop time) and held after it"),
    param("dryden_altitude", 0, "m", &[10.0], "Dryden: altitude above ground (10-1000 ft)").within(3.048, 304.8),
    param("dryden_w20", 0, "m/s", &[5.0], "Dryden: wind speed at 20 ft, sets sigma_w = 0.1 W20").at_least(0.0),
    param("dryden_airspeed", 0, "m/s", &[5.0], "Dryden: airspeed of the frozen-field model (> 0)").at_least(0.0),
    integer("dryden_seed", &[0.0], 0.0, 2147483647.0, "Dryden: seed of the white-noise generator"),
    param("dryden_dt", 0, "s", &[0.001], "Dryden: grid step of the generated series").within(0.0, 1.0),
    flag_off("gust", "Wind: 1-cosine gust on"),
    param("gust_t0", 0, "s", &[1.0], "Gust: start time"),
    param("gust_duration", 0, "s", &[1.0], "Gust: length (> 0)").at_least(0.0),
    param("gust_amplitude", 3, "m/s", &[0.0], "Gust: peak velocity (W frame), reached at gust_t0 + gust_duration/2"),
    // Sensing (SPEC 10): the core's sensor set after every internal sub-step; the overrides
    // below replace the profile's value unless they are -1.
    choice("sensor_profile", &[1.0], &["off", "ideal", "mocap_lab", "gnss_imu"], "Measured outputs X_m ... acc_m: 1 = off (the truth), 2 = ideal (every sigma, bias and latency zero), 3 = mocap_lab, 4 = gnss_imu (docs/model.md, Sensing); with 2-4 every communication step must be a multiple of internal_step and FMU states are not supported"),
    integer("sensor_seed", &[0.0], 0.0, 2147483647.0, "Sensing: seed of the sensor streams"),
    param("sigma_gyro", 0, "", &[-1.0], "Sensing override: gyro white-noise density, rad/s/sqrt(Hz), in [0, 10]; -1 = the profile's").within(-1.0, 10.0),
    param("sigma_accel", 0, "", &[-1.0], "Sensing override: accelerometer white-noise density, m/s2/sqrt(Hz), in [0, 100]; -1 = the profile's").within(-1.0, 100.0),
    param("sigma_position", 0, "m", &[-1.0], "Sensing override: position noise per axis (W frame), in [0, 100]; -1 = the profile's").within(-1.0, 100.0),
    param("sigma_velocity", 0, "m/s", &[-1.0], "Sensing override: velocity noise per axis (W frame), in [0, 100]; -1 = the profile's").within(-1.0, 100.0),
    param("position_rate", 0, "", &[-1.0], "Sensing override: rate of the position/velocity source, Hz (0 = every internal step; the period a multiple of internal_step); -1 = the profile's").within(-1.0, 1e6),
    param("position_latency", 0, "s", &[-1.0], "Sensing override: latency of the position/velocity source, a multiple of internal_step in [0, 1]; -1 = the profile's").within(-1.0, 1.0),
    // Measured outputs (after the parameters: the value references before them are
    // those of the FMU without sensing).
    output("X_m", 3, "m", "Measured position of O (W frame): the core sensors' position source; = X with sensor_profile = off", &[], SENSE_DEPS),
    output("V_m", 3, "m/s", "Measured velocity of O (W frame); = V with sensor_profile = off", &[], SENSE_DEPS),
    output("q_m", 4, "", "Measured (truth+noise) or estimated (Mahony) attitude quaternion [w, x, y, z], body to world; = q with sensor_profile = off", &[], SENSE_DEPS),
    output("omega_m", 3, "rad/s", "Measured body rates (B frame): the delivered gyro, less the estimator's bias estimate in estimated mode; = omega with sensor_profile = off", &[], SENSE_DEPS),
    output("acc_m", 3, "m/s2", "Accelerometer: specific force R^T (X'' + g e3) at O (B frame), X'' the plant's derivative with the input of the last sub-step (zero input at the start); the true one with sensor_profile = off", &[], SENSE_ALL_DEPS),
];

/// Parameters the joint reference `θ_r(t)` depends on (the prescribed motion; the
/// actuated arm's initial joint state).
const JOINT_DEPS: &[&str] = &[
    "joint_trajectory",
    "joint_angle",
    "joint_sample_count",
    "joint_sample_t",
    "joint_sample_angle_1",
    "joint_sample_angle_2",
    "joint_sample_angle_3",
    "joint_interpolation",
];
/// The sensing parameters and the joint reference's (the initial encoder reading).
const SENSE_JOINT_DEPS: &[&str] = &concat_slices!(SENSE_DEPS, JOINT_DEPS);

/// The plant's torque-actuated arm (SPEC §11), after the other variables (their value
/// references are those of the FMU without it).
const PLANT_ARM_HEAD: &[Group] = &[
    choice("arm_actuation", &[1.0], &["prescribed", "torque"], "Joint motion: 1 = prescribed (the joints follow joint_trajectory exactly, SPEC 2; tau_joint is ignored), 2 = torque (the joints are states driven by the joint torques tau_joint through the drives below, SPEC 11; needs thrust_line = at_body_origin)"),
    input("tau_joint", 3, "N.m", &[0.0], "Joint torque commands about each joint axis z_j, positive in the sense of increasing theta_j (arm_actuation = torque), held over the step; applied clamped to [-torque_max, torque_max]"),
    output("theta", 3, "rad", "Joint angles theta_j (the DH variable without the offset dh_theta): the prescribed motion, or the states of the torque-actuated arm", &[], JOINT_DEPS),
    output("theta_dot", 3, "rad/s", "Joint rates", &[], JOINT_DEPS),
    output("theta_m", 3, "rad", "Joint encoders: measured joint angles (quantised and delayed with sensing on, the core's encoders); = theta with sensor_profile = off", &[], SENSE_JOINT_DEPS),
    output("theta_dot_m", 3, "rad/s", "Joint encoders: measured joint rates (the servo's dirty derivative of theta_m with sensing on); = theta_dot with sensor_profile = off", &[], SENSE_JOINT_DEPS),
];

/// The plant's joint drives (SPEC §11, `[arm.drive]`; defaults: docs/model.md).
const PLANT_DRIVES: &[Group] = &[
    param("torque_max", 3, "N.m", &[uamkit_core::arm::actuation::DriveConfig::TORQUE_MAX], "Joint drive torque limit tau_max (> 0)").at_least(0.0),
    param("viscous", 3, "N.m.s/rad", &[uamkit_core::arm::actuation::DriveConfig::VISCOUS], "Joint drive viscous friction b").at_least(0.0),
    param("coulomb", 3, "N.m", &[uamkit_core::arm::actuation::DriveConfig::COULOMB], "Joint drive Coulomb friction tau_c, smoothed by tanh(theta_dot / 0.01 rad/s)").at_least(0.0),
    flag_off("joint_limits", "Soft joint limits on: beyond [limit_lower, limit_upper] a spring-damper pushes the joint back"),
    param("limit_lower", 3, "rad", &[-std::f64::consts::PI], "Soft joint limits: lower limit (< limit_upper)"),
    param("limit_upper", 3, "rad", &[std::f64::consts::PI], "Soft joint limits: upper limit"),
    param("limit_stiffness", 3, "N.m/rad", &[uamkit_core::arm::actuation::DriveConfig::LIMIT_STIFFNESS], "Soft joint limits: spring stiffness k_lim beyond a limit").at_least(0.0),
    param("limit_damping", 3, "N.m.s/rad", &[uamkit_core::arm::actuation::DriveConfig::LIMIT_DAMPING], "Soft joint limits: damping c_lim beyond a limit").at_least(0.0),
];

/// The plant model (SPEC §2–4, §7, §11).
pub const PLANT: &[Group] = &concat_slices!(
    PLANT_HEAD,
    ARM_GEOMETRY,
    PAYLOAD,
    PLANT_REST,
    PLANT_ARM_HEAD,
    ARM_SHARED,
    PLANT_DRIVES,
);

/// Every input of the controller model (the direct feedthrough of its outputs).
const CTRL_INPUTS: &[&str] = &["X", "V", "q", "omega", "X_d", "V_d", "A_d", "yaw_d"];

/// The controller model (SPEC §5, §7): the inputs, outputs and shared parameters below,
/// then one parameter per gain name of the catalogue ([`controller_gains`]).
const CONTROLLER_HEAD: &[Group] = &[
    TIME,
    // Inputs: measured state and reference.
    input("X", 3, "m", &[0.0], "Measured position of O (W frame)"),
    input("V", 3, "m/s", &[0.0], "Measured velocity of O (W frame)"),
    input(
        "q",
        4,
        "",
        &[1.0, 0.0, 0.0, 0.0],
        "Measured attitude quaternion [w, x, y, z] (renormalised)",
    ),
    input("omega", 3, "rad/s", &[0.0], "Measured body rates (B frame)"),
    input("X_d", 3, "m", &[0.0], "Reference position (W frame)"),
    input("V_d", 3, "m/s", &[0.0], "Reference velocity (W frame)"),
    input("A_d", 3, "m/s2", &[0.0], "Reference acceleration (W frame)"),
    input("yaw_d", 0, "rad", &[0.0], "Reference yaw"),
    // Outputs.
    output(
        "f",
        0,
        "N",
        "Total thrust command (from the last outer update)",
        CTRL_INPUTS,
        &[],
    ),
    output(
        "tau",
        3,
        "N.m",
        "Body torque command (from the last inner update)",
        CTRL_INPUTS,
        &[],
    ),
    output(
        "att_ref",
        3,
        "rad",
        "Attitude reference Phi_r (ZYX) of the last outer update",
        CTRL_INPUTS,
        &[],
    ),
    output(
        "att_ref_rate",
        3,
        "rad/s",
        "Rate of the attitude reference (dirty derivative)",
        CTRL_INPUTS,
        &[],
    ),
    output(
        "f_hat",
        3,
        "N.m",
        "External-moment estimate: DOB output (proposed), adaptive tau_hat (baseline), 0 (se3), minus the rate integrator (pid)",
        CTRL_INPUTS,
        &[],
    ),
    output(
        "delta_hat",
        3,
        "",
        "Internal-disturbance estimate: Delta_hat (proposed), d_hat in m/s2 (baseline), 0 (se3), minus the velocity integrator in m/s2 (pid)",
        CTRL_INPUTS,
        &[],
    ),
    // Parameters.
    // Items and description from the registry (`controller_groups`).
    choice("controller", &[1.0], &[], ""),
    param(
        "mass",
        0,
        "kg",
        &[2.9],
        "Nominal total mass m (body, arm and payload)",
    ).at_least(0.0),
    param(
        "J",
        3,
        "kg.m2",
        &[0.0211, 0.0219, 0.0366],
        "Nominal inertia diagonal (J_b)",
    ).at_least(0.0),
    param("gravity", 0, "m/s2", &[9.81], "Gravitational acceleration").at_least(0.0),
    param(
        "outer_period",
        0,
        "s",
        &[0.01],
        "Period of the outer (position) update; an integer multiple of inner_period",
    ).at_least(0.0),
    param(
        "inner_period",
        0,
        "s",
        &[0.001],
        "Period of the inner (attitude) update",
    ).at_least(0.0),
];

/// The gains of the controller model: every gain name of the registry's controllers
/// once, in registry and field order, the choices (the derivative form) last; each with
/// the controllers that read it (a gain shared by two controllers is declared alike by
/// both, a test of `uamkit_control::registry`).
pub fn controller_gains() -> Vec<(&'static GainSpec, Vec<&'static ControllerKind>)> {
    gains_of(registry::KINDS)
}

/// The gains of the arm controllers (SPEC §11), as [`controller_gains`] lists the flight
/// controllers': every gain name of [`uamkit_core::control::arm::KINDS`] once, each with
/// the arm controllers that read it; the FMU variable of gain `k_p` is `arm_k_p`.
pub fn arm_controller_gains() -> Vec<(&'static GainSpec, Vec<&'static ControllerKind>)> {
    gains_of(uamkit_core::control::arm::KINDS)
}

/// Every gain name of `kinds` once, in registry and field order, the choices last.
fn gains_of(
    kinds: &'static [ControllerKind],
) -> Vec<(&'static GainSpec, Vec<&'static ControllerKind>)> {
    let mut out: Vec<(&'static GainSpec, Vec<&'static ControllerKind>)> = Vec::new();
    for choices in [false, true] {
        for k in kinds {
            for g in k.gains {
                if (g.kind == GainKind::Choice) != choices {
                    continue;
                }
                match out.iter_mut().find(|(s, _)| s.name == g.name) {
                    Some((_, users)) => users.push(k),
                    None => out.push((g, vec![k])),
                }
            }
        }
    }
    out
}

/// The FMI unit of a catalogue unit (`N·m·s/rad` → `N.m.s/rad`, `m/s²` → `m/s2`,
/// dimensionless `1` → none).
pub fn fmi_unit(unit: &str) -> String {
    if unit == "1" {
        return String::new();
    }
    unit.replace('·', ".").replace('²', "2")
}

/// The FMU description of a gain: the controllers that read it, then its doc comment
/// (without Markdown code marks).
fn gain_description(spec: &GainSpec, users: &[&ControllerKind], of: usize, every: &str) -> String {
    let who = if users.len() == of {
        every.to_string()
    } else {
        let labels: Vec<&str> = users.iter().map(|k| k.label).collect();
        match labels.split_last() {
            Some((last, [])) => last.to_string(),
            Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
            None => String::new(),
        }
    };
    let doc = spec.doc.replace('`', "");
    // "Command filter on" reads "Proposed: command filter on" (not "Position gain k_x"'s
    // symbols, which stay as they are).
    let mut chars = doc.chars();
    let doc = match (chars.next(), chars.next()) {
        (Some(a), Some(b)) if a.is_ascii_uppercase() && b.is_ascii_lowercase() => {
            a.to_ascii_lowercase().to_string() + &doc[1..]
        }
        _ => doc,
    };
    format!("{who}: {doc}")
}

fn leak<T>(v: Vec<T>) -> &'static [T] {
    Vec::leak(v)
}

fn leak_str(s: String) -> &'static str {
    String::leak(s)
}

/// The controller model's groups: [`CONTROLLER_HEAD`] with the registry's `controller`
/// choice, then one group per gain of [`controller_gains`] (built once).
fn controller_groups() -> Vec<Group> {
    let gains = controller_gains();
    let mut params: Vec<&'static str> = CTRL_INPUTS.to_vec();
    params.extend(
        CONTROLLER_HEAD
            .iter()
            .filter(|g| g.causality == Causality::Parameter)
            .map(|g| g.base),
    );
    params.extend(gains.iter().map(|(s, _)| s.name));
    let all: &'static [&'static str] = leak(params.clone());
    // The arm controller's command: every input and parameter.
    params.extend(CTRL_ARM_INPUTS.iter().filter(|n| !CTRL_INPUTS.contains(n)));
    params.extend(
        controller_arm_params()
            .iter()
            .filter(|g| g.causality == Causality::Parameter)
            .map(|g| g.base),
    );
    let arm_gains = arm_controller_gains();
    let arm_names: Vec<&'static str> = arm_gains
        .iter()
        .map(|(s, _)| leak_str(format!("arm_{}", s.name)))
        .collect();
    params.extend(arm_names);
    let all_arm: &'static [&'static str] = leak(params);
    let names: Vec<&'static str> = registry::KINDS.iter().map(|k| k.name).collect();
    let codes: Vec<String> = registry::KINDS
        .iter()
        .map(|k| format!("{} = {}", k.code, k.name))
        .collect();
    let mut out: Vec<Group> = CONTROLLER_HEAD
        .iter()
        .map(|g| {
            let mut g = *g;
            if g.causality == Causality::Output {
                g.init_deps = all;
            }
            if g.base == "controller" {
                g = choice("controller", &[1.0], leak(names.clone()), "");
                g.description = leak_str(format!(
                    "Controller: {} (docs/controllers.md)",
                    codes.join(", ")
                ));
            }
            g
        })
        .collect();
    out.extend(gain_groups(&gains, false));
    for g in controller_arm_params() {
        let mut g = *g;
        if g.causality == Causality::Output {
            g.init_deps = all_arm;
        }
        out.push(g);
    }
    out.extend(gain_groups(&arm_gains, true));
    out
}

/// One parameter group per gain of `gains` (arm gains as `arm_<name>`), generated from
/// the catalogue: kind, unit, default, bounds and description.
fn gain_groups(
    gains: &[(&'static GainSpec, Vec<&'static ControllerKind>)],
    arm: bool,
) -> Vec<Group> {
    let mut out = Vec::new();
    let (of, every) = if arm {
        (
            uamkit_core::control::arm::KINDS.len(),
            "Every arm controller",
        )
    } else {
        (registry::KINDS.len(), "Every controller")
    };
    for (spec, users) in gains {
        let mut description = gain_description(spec, users, of, every);
        if arm {
            description = format!(
                "Arm controller gain arm.controller.{} (arm_actuation = torque). {description}",
                spec.name
            );
        }
        let description = leak_str(description);
        let unit = leak_str(fmi_unit(spec.unit));
        let name = if arm {
            leak_str(format!("arm_{}", spec.name))
        } else {
            spec.name
        };
        let mut g = match spec.default {
            Value::Float(x) => param(name, 0, unit, leak(vec![x]), description),
            Value::Vector3(a) => param(name, 3, unit, leak(a.to_vec()), description),
            Value::Switch(b) => {
                let mut g = flag(name, description);
                g.start = leak(vec![f64::from(u8::from(b))]);
                g
            }
            Value::Choice(i) => {
                let items: Vec<&'static str> = spec
                    .choices
                    .iter()
                    .map(|c| leak_str(c.replace('-', "_")))
                    .collect();
                choice(name, leak(vec![(i + 1) as f64]), leak(items), description)
            }
        };
        if g.kind == Kind::Real {
            g.min = spec.rule.min().map(|b| b.value);
            g.max = spec.rule.max().map(|b| b.value);
        }
        g.gain = Some(spec);
        g.arm_gain = arm;
        out.push(g);
    }
    out
}

/// The inputs of the controller model's arm controller (the direct feedthrough of
/// `tau_joint`, with the attitude `q`).
const CTRL_ARM_INPUTS: &[&str] = &["q", "theta", "theta_dot"];

/// The controller model's arm controller (SPEC §11): its inputs, output, the choice of
/// the law and the nominal arm it evaluates `M̂_aa`, `n̂`, `ĝ` on (the plant's arm
/// parameters, the same names); the gains follow ([`arm_controller_gains`]).
fn controller_arm_params() -> &'static [Group] {
    static GROUPS: LazyLock<Vec<Group>> = LazyLock::new(|| {
        let names: Vec<&'static str> = uamkit_core::control::arm::KINDS
            .iter()
            .map(|k| leak_str(k.name.replace('-', "_")))
            .collect();
        let codes: Vec<String> = uamkit_core::control::arm::KINDS
            .iter()
            .map(|k| format!("{} = {}", k.code, k.name))
            .collect();
        let mut arm_ctrl = choice("arm_controller", &[1.0], leak(names), "");
        arm_ctrl.description = leak_str(format!(
            "Arm controller (arm_actuation = torque): {} (docs/controllers.md)",
            codes.join(", ")
        ));
        let mut out = vec![
            input("theta", 3, "rad", &[0.0], "Measured joint angles (the plant's theta_m; arm_actuation = torque)"),
            input("theta_dot", 3, "rad/s", &[0.0], "Measured joint rates (the plant's theta_dot_m; arm_actuation = torque)"),
            output("tau_joint", 3, "N.m", "Joint torque commands of the last inner update (arm_actuation = torque; 0 with prescribed)", CTRL_ARM_INPUTS, &[]),
            choice("arm_actuation", &[1.0], &["prescribed", "torque"], "The arm: 1 = prescribed (no arm controller; tau_joint = 0), 2 = torque (the arm controller runs at every inner update after the flight controller's)"),
            arm_ctrl,
        ];
        out.extend_from_slice(PAYLOAD);
        out.extend_from_slice(ARM_GEOMETRY);
        out.extend_from_slice(ARM_SHARED);
        out
    });
    &GROUPS
}

/// The trivial model: 12 first-order lags of 4 inputs, the floor of the per-step cost
/// of a host driving an FMU of this crate (the benchmark's reference).
pub const TRIVIAL: &[Group] = &[
    TIME,
    input("u", 4, "", &[0.0], "Inputs; y[i] follows u[((i - 1) mod 4) + 1]"),
    output(
        "y",
        12,
        "",
        "First-order lag dy/dt = (u - y)/tau of u[((i - 1) mod 4) + 1]; 0 at the start time; exact for inputs held over a step",
        &[],
        &[],
    ),
    param("tau", 0, "s", &[0.1], "Time constant of the lags (> 0)").at_least(0.0),
];

/// Largest number of waypoints of the reference model's `waypoints` trajectory.
pub const MAX_WAYPOINTS: usize = 8;

/// Every parameter of the reference model (its outputs' initial values depend on them).
const REF_PARAMS: &[&str] = &[
    "trajectory",
    "center",
    "radius",
    "omega",
    "climb_rate",
    "a",
    "yaw",
    "waypoint_count",
    "waypoint_x",
    "waypoint_y",
    "waypoint_z",
    "waypoint_t",
];

/// The reference model (SPEC §6): the core's shipped position references with their
/// analytic derivatives; the outputs are the controller model's reference inputs.
pub const REFERENCE: &[Group] = &[
    TIME,
    output("X_d", 3, "m", "Reference position (W frame, ENU) at the current time", &[], REF_PARAMS),
    output("V_d", 3, "m/s", "Reference velocity (W frame), the analytic derivative of X_d", &[], REF_PARAMS),
    output("A_d", 3, "m/s2", "Reference acceleration (W frame), the analytic second derivative of X_d", &[], REF_PARAMS),
    output("yaw_d", 0, "rad", "Reference yaw", &[], REF_PARAMS),
    choice("trajectory", &[1.0], &["paper", "hover", "circle", "helix", "figure_eight", "waypoints"], "Reference: paper = (2 sin 0.2t, 2(1 - cos 0.2t), 1.5 - cos 0.1t) with yaw 0; hover = hold center; circle = center + radius (cos omega t, sin omega t, 0); helix = circle + (0, 0, climb_rate t); figure_eight = center + (a sin omega t, (a/2) sin 2 omega t, 0); waypoints = minimum-jerk segments through the first waypoint_count waypoints"),
    param("center", 3, "m", &[0.0, 0.0, 1.0], "Hover: the position held; circle, helix, figure eight: the centre (W frame)"),
    param("radius", 0, "m", &[1.0], "Circle, helix: radius (> 0)").at_least(0.0),
    param("omega", 0, "rad/s", &[0.5], "Circle, helix, figure eight: angular rate (sign = direction)"),
    param("climb_rate", 0, "m/s", &[0.1], "Helix: vertical rate (+ up)"),
    param("a", 0, "m", &[1.0], "Figure eight: half-width along x (> 0)").at_least(0.0),
    param("yaw", 0, "rad", &[0.0], "Reference yaw of every trajectory but paper (whose yaw is 0)"),
    integer("waypoint_count", &[4.0], 2.0, MAX_WAYPOINTS as f64, "Waypoints: how many of the waypoints below are used (the first ones)"),
    param("waypoint_x", MAX_WAYPOINTS, "m", &[0.0, 1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 0.0], "Waypoints: x of each waypoint (W frame)"),
    param("waypoint_y", MAX_WAYPOINTS, "m", &[0.0, 0.0, 1.0, 1.0, 0.0, 0.0, -1.0, -1.0], "Waypoints: y of each waypoint (W frame)"),
    param("waypoint_z", MAX_WAYPOINTS, "m", &[1.0], "Waypoints: z of each waypoint (W frame)"),
    param("waypoint_t", MAX_WAYPOINTS, "s", &[0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0], "Waypoints: arrival time of each waypoint, strictly increasing over the waypoints used; the first waypoint is held before its time, the last one after"),
];

/// Units used by the tables with their SI base-unit exponents `(kg, m, s, rad)`.
pub const UNITS: &[(&str, [i32; 4])] = &[
    ("s", [0, 0, 1, 0]),
    ("m", [0, 1, 0, 0]),
    ("kg", [1, 0, 0, 0]),
    ("rad", [0, 0, 0, 1]),
    ("N", [1, 1, -2, 0]),
    ("N.m", [1, 2, -2, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("rad/s", [0, 0, -1, 1]),
    ("kg.m2", [1, 2, 0, 0]),
    ("1/s", [0, 0, -1, 0]),
    ("N.m.s/rad", [1, 2, -1, -1]),
    ("N/m", [1, 0, -2, 0]),
    ("N.s/m", [1, 0, -1, 0]),
    ("N.m/rad", [1, 2, -2, -1]),
    ("1/s2", [0, 0, -2, 0]),
    // The Model Exchange derivative of Ω (`crate::me::derivatives`).
    ("rad/s2", [0, 0, -2, 1]),
];

/// One scalar variable of the expanded table.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    /// Full name, e.g. `tau[2]`.
    pub name: String,
    /// Value reference (= position in the expanded list).
    pub vr: u32,
    /// The group it belongs to.
    pub group: &'static Group,
    /// 0-based element index in the group.
    pub element: usize,
    /// Start value (0 where the group has none).
    pub start: f64,
}

/// Which model an instance runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The UAM plant.
    Plant,
    /// The controllers.
    Controller,
    /// The trivial first-order model (the benchmark's per-step reference).
    Trivial,
    /// The reference trajectories (the controller's reference inputs).
    Reference,
}

impl ModelKind {
    /// Every model.
    pub const ALL: [ModelKind; 4] = [
        ModelKind::Plant,
        ModelKind::Controller,
        ModelKind::Trivial,
        ModelKind::Reference,
    ];

    /// The short name used by the packaging (`plant`, `controller`, `trivial`).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Plant => "plant",
            ModelKind::Controller => "controller",
            ModelKind::Trivial => "trivial",
            ModelKind::Reference => "reference",
        }
    }

    /// The FMI model identifier (file name of the shared library in the FMU).
    pub fn model_identifier(self) -> &'static str {
        match self {
            ModelKind::Plant => "uamkit_plant",
            ModelKind::Controller => "uamkit_controller",
            ModelKind::Trivial => "uamkit_trivial",
            ModelKind::Reference => "uamkit_reference",
        }
    }

    /// One-line description.
    pub fn description(self) -> &'static str {
        match self {
            ModelKind::Plant => {
                "uamkit unmanned aerial manipulator plant: quadrotor, 3-joint DH arm, payload (RK4)"
            }
            ModelKind::Controller => {
                "uamkit UAM controllers (proposed / baseline / SE(3) / PID), outer and inner updates at their own rates"
            }
            ModelKind::Trivial => {
                "uamkit trivial model: 12 exact first-order lags of 4 inputs (reference for the per-step host overhead)"
            }
            ModelKind::Reference => {
                "uamkit reference trajectories (paper, hover, circle, helix, figure eight, waypoints): X_d, V_d, A_d, yaw_d for the controller"
            }
        }
    }

    /// The model's group table.
    pub fn groups(self) -> &'static [Group] {
        match self {
            ModelKind::Plant => PLANT,
            ModelKind::Controller => {
                static GROUPS: LazyLock<Vec<Group>> = LazyLock::new(controller_groups);
                &GROUPS
            }
            ModelKind::Trivial => TRIVIAL,
            ModelKind::Reference => REFERENCE,
        }
    }

    /// The expanded scalar table (built once per process; immutable).
    pub fn table(self) -> &'static Table {
        static PLANT_TABLE: LazyLock<Table> = LazyLock::new(|| Table::new(ModelKind::Plant));
        static CTRL_TABLE: LazyLock<Table> = LazyLock::new(|| Table::new(ModelKind::Controller));
        static TRIVIAL_TABLE: LazyLock<Table> = LazyLock::new(|| Table::new(ModelKind::Trivial));
        static REF_TABLE: LazyLock<Table> = LazyLock::new(|| Table::new(ModelKind::Reference));
        match self {
            ModelKind::Plant => &PLANT_TABLE,
            ModelKind::Controller => &CTRL_TABLE,
            ModelKind::Trivial => &TRIVIAL_TABLE,
            ModelKind::Reference => &REF_TABLE,
        }
    }

    /// Number used in serialized FMU states.
    pub fn code(self) -> u32 {
        match self {
            ModelKind::Plant => 1,
            ModelKind::Controller => 2,
            ModelKind::Trivial => 3,
            ModelKind::Reference => 4,
        }
    }
}

/// The expanded scalar table of a model, with its token.
#[derive(Debug, Clone)]
pub struct Table {
    /// The model.
    pub kind: ModelKind,
    /// Scalars in value-reference order.
    pub vars: Vec<Var>,
    /// GUID (FMI 2) / instantiation token (FMI 3): a hash of the table.
    pub token: String,
    /// The 64-bit hash behind the token (checked in serialized FMU states).
    pub hash: u64,
}

/// 64-bit FNV-1a.
pub fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = seed;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

impl Table {
    fn new(kind: ModelKind) -> Table {
        let mut vars = Vec::new();
        for g in kind.groups() {
            let n = g.len.max(1);
            for e in 0..n {
                let name = if g.len == 0 {
                    g.base.to_string()
                } else {
                    format!("{}[{}]", g.base, e + 1)
                };
                let start = match g.start.len() {
                    0 => 0.0,
                    1 => g.start[0],
                    _ => g.start[e],
                };
                vars.push(Var {
                    name,
                    vr: vars.len() as u32,
                    group: g,
                    element: e,
                    start,
                });
            }
        }
        // The token hashes everything an importer relies on: names, references, types,
        // causalities, units, start values, bounds and enumeration items, plus the crate
        // version.
        let mut text = format!("{}|{}|", kind.model_identifier(), env!("CARGO_PKG_VERSION"));
        for v in &vars {
            text.push_str(&format!(
                "{}|{}|{:?}|{}|{}|{:e}|{:?}|{:?}|{:?}|{:?}|{:?};",
                v.name,
                v.vr,
                v.group.kind,
                v.group.causality.as_str(),
                v.group.unit,
                v.start,
                v.group.min,
                v.group.max,
                v.group.out_deps,
                v.group.init_deps,
                v.group.items
            ));
        }
        let a = fnv1a(FNV_OFFSET, text.as_bytes());
        let b = fnv1a(a ^ 0x9e37_79b9_7f4a_7c15, text.as_bytes());
        let token = format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            a >> 32,
            (a >> 16) & 0xffff,
            a & 0xffff,
            b >> 48,
            b & 0xffff_ffff_ffff
        );
        Table {
            kind,
            vars,
            token,
            hash: a,
        }
    }

    /// The first value reference of the group called `base` (panics if absent: the
    /// model code and the table are checked against each other by the unit tests).
    pub fn vr(&self, base: &str) -> usize {
        self.vars
            .iter()
            .position(|v| v.group.base == base)
            .unwrap_or_else(|| panic!("no variable group `{base}` in the {:?} table", self.kind))
    }

    /// The scalar with value reference `vr`, if any.
    pub fn get(&self, vr: u32) -> Option<&Var> {
        self.vars.get(vr as usize)
    }

    /// Start values, in value-reference order.
    pub fn start_values(&self) -> Vec<f64> {
        self.vars.iter().map(|v| v.start).collect()
    }

    /// Value references of the scalars of the named groups (in table order).
    pub fn vrs_of(&self, bases: &[&str]) -> Vec<u32> {
        self.vars
            .iter()
            .filter(|v| bases.contains(&v.group.base))
            .map(|v| v.vr)
            .collect()
    }
}

/// Log categories declared in the XML and accepted by `SetDebugLogging`.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logEvents",
        "Life-cycle events: instantiation, initialization, reset, termination",
    ),
    ("logStatusWarning", "Warnings"),
    (
        "logStatusDiscard",
        "Early termination (divergence, non-finite inputs)",
    ),
    (
        "logStatusError",
        "Errors: illegal call sequences, bad arguments, invalid parameters",
    ),
    ("logStatusFatal", "Internal failures"),
    ("logAll", "Everything"),
];

/// Number of joints of the FMU's arm (DH rows 1–3; row 4 is the fixed tool frame): the
/// variables of the per-joint groups, the continuous states and the event indicators.
pub const JOINTS: usize = 3;

/// Number of continuous states of the plant: X, V, q, Ω (13), then θ, θ̇ of the
/// torque-actuated arm (`13 + 2n`, n = 3 joints; inert with `arm_actuation = prescribed`).
pub const NX: usize = 13 + 2 * JOINTS;

/// Number of event indicators of the plant: per rotor `rotor[i] - rotor_thrust_min` and
/// `rotor_thrust_max - rotor[i]` (N), the saturation switches of the rotor mode; per joint
/// `theta[j] - limit_lower[j]` and `limit_upper[j] - theta[j]` (rad), the joint-limit
/// contact switches of the torque-actuated arm.
pub const NZ: usize = 8 + 2 * JOINTS;

/// Whether `vr` is a derivative variable of `kind` (see [`crate::me::derivatives`]).
pub fn is_derivative(kind: ModelKind, vr: u32) -> bool {
    let n = kind.table().vars.len();
    kind == ModelKind::Plant && (vr as usize) >= n && (vr as usize) < n + NX
}

/// Whether `vr` is a Model Exchange variable of `kind` beyond the table: a derivative
/// or an event indicator (see [`crate::me::derivatives`], [`crate::me::indicators`]).
pub fn is_me_variable(kind: ModelKind, vr: u32) -> bool {
    let n = kind.table().vars.len();
    kind == ModelKind::Plant && (vr as usize) >= n && (vr as usize) < n + NX + NZ
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_are_consistent() {
        for kind in ModelKind::ALL {
            let t = kind.table();
            let mut names = std::collections::HashSet::new();
            for (i, v) in t.vars.iter().enumerate() {
                assert_eq!(v.vr as usize, i);
                assert!(names.insert(v.name.clone()), "duplicate {}", v.name);
                let g = v.group;
                let has_start = matches!(g.causality, Causality::Parameter | Causality::Input);
                assert_eq!(has_start, !g.start.is_empty(), "{}", v.name);
                assert!(
                    g.start.len() <= 1 || g.start.len() == g.len,
                    "{}: start values",
                    v.name
                );
                assert!(
                    g.unit.is_empty() || UNITS.iter().any(|(u, _)| *u == g.unit),
                    "{}: unit {}",
                    v.name,
                    g.unit
                );
                for d in g.out_deps.iter().chain(g.init_deps) {
                    let dep = t.vars.iter().find(|w| w.group.base == *d);
                    let dep = dep.unwrap_or_else(|| panic!("{}: dependency {d}", v.name));
                    assert!(matches!(
                        dep.group.causality,
                        Causality::Parameter | Causality::Input
                    ));
                }
                for d in g.out_deps {
                    assert!(t
                        .vars
                        .iter()
                        .any(|w| w.group.base == *d && w.group.causality == Causality::Input));
                }
                if g.kind == Kind::Integer {
                    assert!(g.min.is_some() && g.max.is_some());
                }
            }
            assert_eq!(t.vars[0].name, "time");
        }
        let tokens: std::collections::HashSet<&str> = ModelKind::ALL
            .iter()
            .map(|k| k.table().token.as_str())
            .collect();
        assert_eq!(tokens.len(), ModelKind::ALL.len(), "tokens must differ");
        let codes: std::collections::HashSet<u32> =
            ModelKind::ALL.iter().map(|k| k.code()).collect();
        assert_eq!(codes.len(), ModelKind::ALL.len(), "state codes must differ");
        for kind in ModelKind::ALL {
            assert_eq!(kind.table().token.len(), 38);
        }
    }
}
