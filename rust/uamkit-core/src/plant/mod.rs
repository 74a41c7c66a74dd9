//! The UAM plant (SPEC §3): a rigid quadrotor body with the arm's point masses and the
//! payload, 13 states `[X, V, q, Ω]`, and two thrust-line models.
//!
//! Frames and units: `X` position of O (m, W), `V = Ẋ` (m/s, W), `q = [w, x, y, z]`
//! (body to world), `Ω` body rates (rad/s, B). Inputs: total thrust `f` (N, along
//! `+z_B`), body torques `τ` (N·m, B), external force `F_ext` on O (N, W), external pure
//! moment `τ_ext` (N·m, B).

use std::sync::Arc;

use nalgebra::{Quaternion, SVector, UnitQuaternion};
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::arm::{Actuation, ArmConfig, ArmKinematics, ArmModel};
use crate::control::Measured;
use crate::integrate::Dynamics;
use crate::integrate::{rk4_step_to, DormandPrince, Stats};
use crate::math::{euler_from_quat, Mat3, Vec3};
use crate::{Error, Result};

mod actuator;
pub mod floating;
mod mass;
pub(crate) mod rhs;
mod table;

pub use actuator::{ActuatorConfig, Actuators, RotorConfig};
pub use mass::{ArmSums, MassProperties, MassTerms, Moments};
pub use rhs::Structure;
pub use table::{ArmRecorder, ArmTable};

use rhs::Rigid;

/// Where the rotor thrust resultant acts (SPEC §3a/§3b).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ThrustLine {
    /// Through the instantaneous system CoG (the paper's model, Eq. 2–3).
    #[default]
    ThroughCog,
    /// At the body origin O (rigid rotor frame; gravity of the arm makes a moment).
    AtBodyOrigin,
}

/// A grasped payload: a point mass at the last DH frame's origin from `t_grasp` on.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Payload {
    /// Mass, kg.
    pub mass: f64,
    /// Time of the grasp, s (mass steps from 0 to `mass`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub t_grasp: f64,
}

impl Payload {
    /// Checks the mass (finite, >= 0 kg) and the grasp time (finite, >= 0 s); errors name
    /// `payload.mass` / `payload.t_grasp`, the value and the range.
    pub fn validate(&self) -> Result<()> {
        crate::checks::note("payload");
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return Err(Error::invalid(
                "payload.mass",
                self.mass,
                "a finite mass >= 0 kg",
            ));
        }
        if !(self.t_grasp.is_finite() && self.t_grasp >= 0.0) {
            return Err(Error::invalid(
                "payload.t_grasp",
                self.t_grasp,
                "a finite time >= 0 s",
            ));
        }
        Ok(())
    }
}

impl Default for Payload {
    fn default() -> Self {
        Payload {
            mass: 0.0,
            t_grasp: 0.0,
        }
    }
}

/// Plant parameters, as data (TOML `[plant]`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct PlantConfig {
    /// Body mass `m_b`, kg.
    #[cfg_attr(feature = "serde", serde(default = "PlantConfig::paper_body_mass"))]
    pub body_mass: f64,
    /// Diagonal of the body inertia `J_b` about O, kg·m² (B).
    #[cfg_attr(feature = "serde", serde(default = "PlantConfig::paper_inertia"))]
    pub body_inertia: [f64; 3],
    /// Gravity, m/s².
    #[cfg_attr(feature = "serde", serde(default = "PlantConfig::gravity"))]
    pub gravity: f64,
    /// Thrust-line model.
    #[cfg_attr(feature = "serde", serde(default))]
    pub thrust_line: ThrustLine,
    /// Ideal-attitude mode (paper §IV-B): attitude set to the reference, `Ω = 0`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub ideal_attitude: bool,
    /// Actuators.
    #[cfg_attr(feature = "serde", serde(default))]
    pub actuators: ActuatorConfig,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            body_mass: Self::paper_body_mass(),
            body_inertia: Self::paper_inertia(),
            gravity: Self::gravity(),
            thrust_line: ThrustLine::ThroughCog,
            ideal_attitude: false,
            actuators: ActuatorConfig::Ideal,
        }
    }
}

impl PlantConfig {
    fn paper_body_mass() -> f64 {
        1.68
    }
    fn paper_inertia() -> [f64; 3] {
        [0.0211, 0.0219, 0.0366]
    }
    fn gravity() -> f64 {
        crate::G
    }

    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        crate::checks::note("plant");
        if !(self.body_mass.is_finite() && self.body_mass > 0.0) {
            return Err(Error::invalid(
                format!("{field}.body_mass"),
                self.body_mass,
                "a finite mass > 0 kg",
            ));
        }
        for i in 0..3 {
            let v = self.body_inertia[i];
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    format!("{field}.body_inertia[{i}]"),
                    v,
                    "a finite inertia > 0 kg·m²",
                ));
            }
        }
        let [a, b, c] = self.body_inertia;
        if a + b < c || a + c < b || b + c < a {
            return Err(Error::invalid(
                format!("{field}.body_inertia"),
                format!("{:?}", self.body_inertia),
                "principal moments satisfying the triangle inequality (each <= sum of the others)",
            ));
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(Error::invalid(
                format!("{field}.gravity"),
                self.gravity,
                "a finite number >= 0 m/s²",
            ));
        }
        self.actuators.validate(&format!("{field}.actuators"))
    }
}

/// Checks the interval of one plant step, `[t0, t1]` (s): `t1 > t0` and finite; the
/// error names the field `step`.
pub(crate) fn check_step(t0: f64, t1: f64) -> Result<()> {
    if t0.is_nan() || t1 <= t0 || !t1.is_finite() {
        return Err(Error::invalid(
            "step",
            format!("[{t0}, {t1}]"),
            "an interval with t1 > t0, finite",
        ));
    }
    Ok(())
}

/// The 13-component plant state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position of O, m (W).
    pub x: Vec3,
    /// Velocity of O, m/s (W).
    pub v: Vec3,
    /// Attitude, body to world.
    pub q: UnitQuaternion<f64>,
    /// Body rates, rad/s (B).
    pub omega: Vec3,
}

impl Default for State {
    fn default() -> Self {
        State {
            x: Vec3::zeros(),
            v: Vec3::zeros(),
            q: UnitQuaternion::identity(),
            omega: Vec3::zeros(),
        }
    }
}

impl State {
    /// As a flat vector `[X, V, q(w,x,y,z), Ω]`.
    pub fn to_vector(&self) -> SVector<f64, 13> {
        let q = self.q.quaternion();
        let mut y = SVector::<f64, 13>::zeros();
        y.fixed_rows_mut::<3>(0).copy_from(&self.x);
        y.fixed_rows_mut::<3>(3).copy_from(&self.v);
        y[6] = q.w;
        y[7] = q.i;
        y[8] = q.j;
        y[9] = q.k;
        y.fixed_rows_mut::<3>(10).copy_from(&self.omega);
        y
    }

    /// From a flat vector; the quaternion is renormalised.
    pub fn from_vector(y: &SVector<f64, 13>) -> Self {
        State {
            x: y.fixed_rows::<3>(0).into_owned(),
            v: y.fixed_rows::<3>(3).into_owned(),
            q: UnitQuaternion::from_quaternion(Quaternion::new(y[6], y[7], y[8], y[9])),
            omega: y.fixed_rows::<3>(10).into_owned(),
        }
    }

    /// ZYX Euler angles `[φ, θ, ψ]`, rad.
    pub fn euler(&self) -> Vec3 {
        euler_from_quat(self.q.quaternion())
    }

    /// What a controller measures at time `t`.
    pub fn measured(&self, t: f64) -> Measured {
        Measured {
            t,
            x: self.x,
            v: self.v,
            q: self.q,
            euler: self.euler(),
            omega: self.omega,
        }
    }

    /// First non-finite or out-of-bound component, as `(name, value, bound)`.
    pub fn check(&self, bounds: &StateBounds) -> Option<(String, f64, f64)> {
        // Fast path (every inner step): all in bounds; NaN fails every comparison.
        let within = |v: &[f64], b: f64| v.iter().all(|x| x.abs() <= b);
        if within(self.x.as_slice(), bounds.position)
            && within(self.v.as_slice(), bounds.velocity)
            && within(self.q.coords.as_slice(), 1.0 + 1e-6)
            && within(self.omega.as_slice(), bounds.rate)
        {
            return None;
        }
        let groups: [(&str, &[f64], f64); 4] = [
            ("X", self.x.as_slice(), bounds.position),
            ("V", self.v.as_slice(), bounds.velocity),
            ("q", self.q.coords.as_slice(), 1.0 + 1e-6),
            ("omega", self.omega.as_slice(), bounds.rate),
        ];
        for (name, vals, bound) in groups {
            for (i, v) in vals.iter().enumerate() {
                if !v.is_finite() || v.abs() > bound {
                    let idx = if name == "q" {
                        ["x", "y", "z", "w"][i].to_string()
                    } else {
                        i.to_string()
                    };
                    return Some((format!("{name}[{idx}]"), *v, bound));
                }
            }
        }
        None
    }
}

/// Bounds beyond which a run counts as diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateBounds {
    /// |X_i| bound, m.
    pub position: f64,
    /// |V_i| bound, m/s.
    pub velocity: f64,
    /// |Ω_i| bound, rad/s.
    pub rate: f64,
}

impl Default for StateBounds {
    fn default() -> Self {
        StateBounds {
            position: 1e4,
            velocity: 1e3,
            rate: 1e3,
        }
    }
}

/// Control input held over a plant step (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Input {
    /// Total thrust `f`, N (along `+z_B`).
    pub thrust: f64,
    /// Body torques `τ`, N·m (B).
    pub torque: Vec3,
}

/// Exogenous loads as a function of time and state (evaluated at RK4 stage times).
pub trait Loads {
    /// `(F_ext in W, N; τ_ext in B, N·m)` at time `t` (s) and state `x`.
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3);
}

/// Loads held constant over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeldLoads {
    /// External force on O, N (W).
    pub force: Vec3,
    /// External pure moment, N·m (B).
    pub torque: Vec3,
}

impl Loads for HeldLoads {
    fn loads(&mut self, _t: f64, _x: &State) -> (Vec3, Vec3) {
        (self.force, self.torque)
    }
}

/// The plant: parameters plus a small per-time cache of the arm's mass terms.
#[derive(Debug, Clone)]
pub struct Plant {
    config: PlantConfig,
    arm: ArmModel,
    payload: Payload,
    j_b: Mat3,
    /// The two most recent `(time bits, payload held, filled, terms)`, written in place;
    /// RK4 stages share time points.
    cache: [(u64, bool, bool, MassTerms); 2],
    cache_next: usize,
    /// Scratch space for the kinematics of a cache miss.
    scratch: ArmKinematics,
    /// Shared arm sums of another run with the same arm and grid, and where to look next.
    table: Option<Arc<ArmTable>>,
    table_hint: usize,
    /// Where to record the arm sums this plant computes.
    recorder: Option<ArmRecorder>,
    /// The arm as configured (to check a shared table against).
    arm_config: ArmConfig,
    /// Time points at which the arm's kinematics were computed (not taken from a table).
    arm_evaluations: u64,
    /// The floating-base model with `arm.actuation = "torque"` (SPEC §11), else `None`.
    floating: Option<Box<floating::FloatingBase>>,
}

impl Plant {
    /// Builds a plant (validates every field).
    pub fn new(config: &PlantConfig, arm: &ArmConfig, payload: &Payload) -> Result<Self> {
        config.validate("plant")?;
        payload.validate()?;
        Self::build(config, arm, payload, true)
    }

    /// [`Plant::new`] of a plant, arm and payload already validated (by
    /// [`crate::scenario::Scenario::validate`]: a run validates its scenario once). The
    /// floating base of a torque-actuated arm still checks its own inputs.
    #[cfg_attr(not(feature = "scenario"), allow(dead_code))]
    pub(crate) fn from_validated(
        config: &PlantConfig,
        arm: &ArmConfig,
        payload: &Payload,
    ) -> Result<Self> {
        Self::build(config, arm, payload, false)
    }

    /// The plant, validating the arm first when `check_arm` (the plant and payload are
    /// checked by the caller).
    fn build(
        config: &PlantConfig,
        arm: &ArmConfig,
        payload: &Payload,
        check_arm: bool,
    ) -> Result<Self> {
        let floating = match arm.actuation {
            Actuation::Prescribed => None,
            Actuation::Torque => {
                let drives = arm.drive.drives("arm.drive", arm.joint_count())?;
                Some(Box::new(floating::FloatingBase::new(
                    config,
                    arm,
                    &arm.link_inertias,
                    &drives,
                    payload,
                )?))
            }
        };
        let model = if check_arm {
            ArmModel::new(arm)?
        } else {
            ArmModel::from_validated(arm)?
        };
        let scratch = model.kinematics(0.0);
        Ok(Plant {
            config: config.clone(),
            arm: model,
            payload: *payload,
            j_b: Mat3::from_diagonal(&Vec3::from(config.body_inertia)),
            cache: [
                (0, false, false, MassTerms::zeroed()),
                (0, false, false, MassTerms::zeroed()),
            ],
            cache_next: 0,
            scratch,
            table: None,
            table_hint: 0,
            recorder: None,
            arm_config: arm.clone(),
            arm_evaluations: 0,
            floating,
        })
    }

    /// The arm as configured (`[arm]`: DH rows, masses, joints, actuation, drives, arm
    /// controller).
    pub fn arm_config(&self) -> &ArmConfig {
        &self.arm_config
    }

    /// The floating-base model of the torque-actuated arm (SPEC §11), `None` with
    /// `arm.actuation = "prescribed"`.
    pub fn floating(&self) -> Option<&floating::FloatingBase> {
        self.floating.as_deref()
    }

    /// Whether the arm is torque-actuated (`arm.actuation = "torque"`): its joints are
    /// then states of the [`crate::sim::Stepper`], and this plant's 13-state methods
    /// ([`Plant::step_to`], [`Plant::derivative`]) refuse.
    pub fn actuated(&self) -> bool {
        self.floating.is_some()
    }

    /// The error of a 13-state method called on a torque-actuated plant.
    fn refuse_actuated(&self, what: &str) -> Result<()> {
        if self.floating.is_some() {
            return Err(Error::invalid(
                "arm.actuation",
                "\"torque\"",
                format!(
                    "\"prescribed\" for {what} (the torque-actuated arm has the 13 + 2n \
                     state of sim::Stepper)"
                ),
            ));
        }
        Ok(())
    }

    /// The plant parameters.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The arm.
    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// The payload.
    pub fn payload(&self) -> &Payload {
        &self.payload
    }

    /// Whether the payload is held at time `t` (s).
    pub fn payload_held(&self, t: f64) -> bool {
        self.payload.mass > 0.0 && t >= self.payload.t_grasp
    }

    /// Total mass after the grasp (body + arm + payload), kg — the controllers' `m`.
    pub fn total_mass(&self) -> f64 {
        self.config.body_mass + self.arm.link_masses().iter().sum::<f64>() + self.payload.mass
    }

    /// Arm kinematics at time `t` (s).
    pub fn kinematics(&self, t: f64) -> ArmKinematics {
        self.arm.kinematics(t)
    }

    /// The arm's mass terms at `t` with the payload held or not, cached for the last two
    /// time points (computed once per time point and shared by the RK4 stages).
    pub fn mass_terms(&mut self, t: f64, payload: bool) -> MassTerms {
        let i = self.mass_terms_slot(t, payload);
        self.cache[i].3
    }

    /// Index of the cache slot holding the mass terms at `(t, payload)`, filling it if
    /// needed.
    fn mass_terms_slot(&mut self, t: f64, payload: bool) -> usize {
        let key = t.to_bits();
        for (i, (ct, cp, filled, _)) in self.cache.iter().enumerate() {
            if *ct == key && *cp == payload && *filled {
                return i;
            }
        }
        let i = self.cache_next;
        self.cache_next ^= 1;
        let pm = if payload { self.payload.mass } else { 0.0 };
        // The sums: borrowed from the shared table if it holds `t`, else computed.
        let shared = match &self.table {
            Some(table) => table.get(t, &mut self.table_hint),
            None => None,
        };
        let computed;
        let sums = match shared {
            Some(s) => s,
            None => {
                self.arm.kinematics_at_time_into(t, &mut self.scratch);
                self.arm_evaluations += 1;
                computed = ArmSums::new(&self.scratch, self.arm.link_masses());
                if let Some(r) = &self.recorder {
                    r.push(t, &computed);
                }
                &computed
            }
        };
        let slot = &mut self.cache[i];
        slot.3.set_from_sums(
            sums,
            self.arm.link_masses(),
            pm,
            self.config.body_mass,
            &self.j_b,
        );
        (slot.0, slot.1, slot.2) = (key, payload, true);
        i
    }

    /// Uses `table` for the arm's sums at the times it holds, so this plant skips the
    /// arm's kinematics there (the numbers are the same with or without it). Errors if
    /// the table was recorded with another arm.
    pub fn share_arm_table(&mut self, table: Arc<ArmTable>) -> Result<()> {
        if table.arm() != &self.arm_config {
            return Err(Error::invalid(
                "arm",
                "a shared arm table recorded with another arm",
                "a table recorded by a plant with the same [arm] (Plant::record_arm_sums)",
            ));
        }
        self.table = Some(table);
        self.table_hint = 0;
        Ok(())
    }

    /// How many time points this plant has evaluated the arm's kinematics at itself
    /// (cache misses not served by a shared table).
    pub fn arm_evaluations(&self) -> u64 {
        self.arm_evaluations
    }

    /// Records the arm's sums at every time point this plant computes from now on; the
    /// returned handle makes the [`ArmTable`] of them (for [`Plant::share_arm_table`]).
    pub fn record_arm_sums(&mut self) -> ArmRecorder {
        let r = ArmRecorder::new(self.arm_config.clone());
        self.recorder = Some(r.clone());
        r
    }

    /// Mass properties at time `t` with the payload held or not.
    pub fn mass_properties(&mut self, t: f64, payload: bool) -> MassProperties {
        self.mass_terms(t, payload).properties()
    }

    /// Accelerations `(Ẍ in W, Ω̇ in B)` for the state, inputs and loads, given the
    /// arm's mass terms at this instant (SPEC §3a/§3b).
    ///
    /// Both models reduce to the system inertia about the CoG, `J_c`: §3a directly, and
    /// §3b through the Schur complement of its 6×6 system, whose rotational block is
    /// `J_b + J_arm + M S(r)² = J_c`; so no 6×6 factorisation is needed per evaluation.
    pub fn accelerations(
        &self,
        mt: &MassTerms,
        s: &State,
        u: &Input,
        f_ext: &Vec3,
        tau_ext: &Vec3,
    ) -> (Vec3, Vec3) {
        rhs::accelerations(
            self.structure(),
            self.body(),
            mt,
            &Rigid::of(s),
            u.thrust,
            &u.torque,
            f_ext,
            tau_ext,
        )
    }

    /// What the equations branch on (the thrust-line model, ideal attitude).
    pub fn structure(&self) -> Structure {
        Structure {
            thrust_line: self.config.thrust_line,
            ideal_attitude: self.config.ideal_attitude,
        }
    }

    /// Gravity and `J_b` for the generic equations.
    fn body(&self) -> rhs::Body<'_, f64> {
        rhs::Body {
            gravity: self.config.gravity,
            j_b: &self.j_b,
        }
    }

    /// The shared arm table this plant reads ([`Plant::share_arm_table`]), if any.
    pub(crate) fn shared_table(&self) -> Option<&Arc<ArmTable>> {
        self.table.as_ref()
    }

    /// Where this plant looks next in its shared table (the hint of [`ArmTable::get`]);
    /// the lane stepper reads the table with it too, so that it keeps up with the run.
    pub(crate) fn table_hint_mut(&mut self) -> &mut usize {
        &mut self.table_hint
    }

    /// `J_b`, kg·m² (B).
    pub(crate) fn j_b(&self) -> &Mat3 {
        &self.j_b
    }

    /// The arm's mass terms at `(t, payload)` from the two-slot cache (filled if needed),
    /// by reference: what the RK4 stages at `t` use.
    pub(crate) fn mass_terms_ref(&mut self, t: f64, payload: bool) -> &MassTerms {
        let i = self.mass_terms_slot(t, payload);
        &self.cache[i].3
    }

    /// State derivative `[V, Ẍ, q̇, Ω̇]` at time `t` with held input and loads.
    pub fn derivative(
        &mut self,
        t: f64,
        s: &State,
        u: &Input,
        f_ext: &Vec3,
        tau_ext: &Vec3,
    ) -> Result<SVector<f64, 13>> {
        self.refuse_actuated("Plant::derivative")?;
        let payload = self.payload_held(t);
        let mt = self.mass_terms(t, payload);
        let (xdd, wd) = self.accelerations(&mt, s, u, f_ext, tau_ext);
        Ok(compose_derivative(s, &xdd, &wd, self.config.ideal_attitude))
    }

    /// Linear momentum (N·s, W) and angular momentum about the system CoG (N·m·s, W) of
    /// the whole vehicle at time `t` — conserved with no gravity and no inputs.
    /// Computed point by point from the kinematics (independently of [`MassTerms`]).
    pub fn momentum(&mut self, t: f64, s: &State) -> (Vec3, Vec3) {
        let kin = self.arm.kinematics(t);
        let mut m = [0.0; crate::arm::MAX_MASSES];
        let links = self.arm.link_masses();
        m[..links.len()].copy_from_slice(links);
        if self.payload_held(t) {
            m[kin.masses - 1] = self.payload.mass;
        }
        let rot = s.q.to_rotation_matrix().into_inner();
        let w = s.omega;
        let total: f64 = self.config.body_mass + m.iter().sum::<f64>();
        let cog_b: Vec3 = (0..kin.masses).map(|i| m[i] * kin.rho[i]).sum::<Vec3>() / total;
        let cog_w = s.x + rot * cog_b;
        let mut p = self.config.body_mass * s.v;
        let mut l = rot * (self.j_b * w) + (s.x - cog_w).cross(&(self.config.body_mass * s.v));
        for i in 0..kin.masses {
            if m[i] == 0.0 {
                continue;
            }
            // Velocity (W) of a point at ρ with relative velocity ρ̇ (B): V + R(Ω×ρ + ρ̇).
            let vi = s.v + rot * (w.cross(&kin.rho[i]) + kin.rho_dot[i]);
            let pos = s.x + rot * kin.rho[i];
            p += m[i] * vi;
            l += (pos - cog_w).cross(&(m[i] * vi));
        }
        (p, l)
    }

    /// One RK4 step from `t0` to `t1` with the input held and the loads evaluated at the
    /// stage times (the last stage exactly at `t1`); the quaternion is renormalised after
    /// the step, and in ideal-attitude mode nothing rotational changes. The payload is
    /// held over the whole step iff it is held at `t0` (callers split steps at `t_grasp`).
    pub fn step_to<L: Loads + ?Sized>(
        &mut self,
        t0: f64,
        t1: f64,
        s: &State,
        u: &Input,
        loads: &mut L,
    ) -> Result<State> {
        check_step(t0, t1)?;
        self.refuse_actuated("Plant::step_to")?;
        let payload = self.payload_held(t0);
        let mut rhs = PlantRhs {
            plant: self,
            u,
            loads,
            payload,
        };
        let y = rk4_step_to(&mut rhs, t0, t1, &s.to_vector());
        let out = State::from_vector(&y);
        Ok(out)
    }

    /// One RK4 step of `h` s from `t` (see [`Plant::step_to`]).
    pub fn step<L: Loads + ?Sized>(
        &mut self,
        t: f64,
        s: &State,
        u: &Input,
        loads: &mut L,
        h: f64,
    ) -> Result<State> {
        self.step_to(t, t + h, s, u, loads)
    }

    /// Integrates the plant alone from `t0` to `t1` with the adaptive Dormand–Prince
    /// 5(4) integrator (for accuracy studies), input and loads held.
    pub fn integrate_adaptive<L: Loads + ?Sized>(
        &mut self,
        t0: f64,
        t1: f64,
        s: &State,
        u: &Input,
        loads: &mut L,
        dp: &DormandPrince,
    ) -> Result<(State, Stats)> {
        let payload = self.payload_held(t0);
        let mut rhs = PlantRhs {
            plant: self,
            u,
            loads,
            payload,
        };
        let (y, stats) = dp.integrate(&mut rhs, t0, &s.to_vector(), t1)?;
        Ok((State::from_vector(&y), stats))
    }
}

/// Builds the 13-vector derivative from the accelerations.
fn compose_derivative(s: &State, xdd: &Vec3, wd: &Vec3, ideal_attitude: bool) -> SVector<f64, 13> {
    rhs::compose(&Rigid::of(s), xdd, wd, ideal_attitude)
}

impl Rigid<f64> {
    /// The generic equations' view of `s`.
    #[inline(always)]
    fn of(s: &State) -> Self {
        let q = s.q.quaternion();
        Rigid {
            v: s.v,
            q: [q.w, q.i, q.j, q.k],
            omega: s.omega,
        }
    }
}

/// The plant as a [`Dynamics`] system for one step (input held, payload phase fixed).
struct PlantRhs<'a, L: Loads + ?Sized> {
    plant: &'a mut Plant,
    u: &'a Input,
    loads: &'a mut L,
    payload: bool,
}

impl<L: Loads + ?Sized> Dynamics<13> for PlantRhs<'_, L> {
    fn rhs(&mut self, t: f64, y: &SVector<f64, 13>) -> SVector<f64, 13> {
        // Stage states are not renormalised (standard RK4 on the 13-vector).
        let s = State {
            x: y.fixed_rows::<3>(0).into_owned(),
            v: y.fixed_rows::<3>(3).into_owned(),
            q: UnitQuaternion::new_unchecked(Quaternion::new(y[6], y[7], y[8], y[9])),
            omega: y.fixed_rows::<3>(10).into_owned(),
        };
        let (f_ext, tau_ext) = self.loads.loads(t, &s);
        let slot = self.plant.mass_terms_slot(t, self.payload);
        let plant = &*self.plant;
        let mt = &plant.cache[slot].3;
        let (xdd, wd) = plant.accelerations(mt, &s, self.u, &f_ext, &tau_ext);
        compose_derivative(&s, &xdd, &wd, self.plant.config.ideal_attitude)
    }
}

#[cfg(test)]
mod tests;
