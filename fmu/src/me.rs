//! Model Exchange (FMI 2.0 and 3.0) of the plant: the version-independent operations on
//! an [`Instance`] behind `fmi2SetTime` / `fmi3SetTime`, `fmi2GetDerivatives` /
//! `fmi3GetContinuousStateDerivatives`, `fmi2NewDiscreteStates` /
//! `fmi3UpdateDiscreteStates`, ….
//! The [`NX`] = 19 continuous states are the core's [`State`](uamkit_core::plant::State)
//! vector (X, V in m, m/s, W; q = (w, x, y, z); Ω in rad/s, B) and the joint angles and
//! rates θ, θ̇ (rad, rad/s) of the torque-actuated arm (`13 + 2n`, SPEC §11; inert, with
//! derivative 0, when `arm_actuation = prescribed`: that arm follows its trajectory
//! exactly), their derivatives the core's plant derivative (see
//! [`crate::model::PlantRun::me_derivative`]); the time events are the events the
//! Co-Simulation grid splits at (payload grasp, disturbance steps and sample knots); the
//! state events are the rotor saturation switches of the rotor mode and the joint-limit
//! contact switches of the actuated arm ([`NZ`] = 14 event indicators, see
//! [`crate::model::PlantRun::me_indicators`]).

use crate::instance::{Instance, Phase, Run, Status};
pub use crate::vars::{is_derivative, is_me_variable, NX, NZ};

/// Nominal values of the continuous states (all 1: positions of metres, velocities of
/// m/s, a unit quaternion and rates of rad/s; the paper's flights stay within a few of
/// each).
pub const NOMINALS: [f64; NX] = [1.0; NX];

/// The phases in which the continuous states, derivatives and nominals can be read
/// (FMI 2.0 §3.2.3, FMI 3.0 §3.2; in Initialization Mode they are those of the start
/// values).
pub const GET_STATES: &[Phase] = &[
    Phase::Initialization,
    Phase::Event,
    Phase::Continuous,
    Phase::Terminated,
    Phase::Error,
];

/// The event information `fmi2NewDiscreteStates` / `fmi3UpdateDiscreteStates` report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventInfo {
    /// The next time event, s (None: none).
    pub next_event: Option<f64>,
    /// Whether the model asks to terminate.
    pub terminate: bool,
}

impl Instance {
    /// Errors unless this is a Model Exchange instance.
    fn me_only(&self, fname: &str) -> Result<(), Status> {
        if self.me {
            Ok(())
        } else {
            Err(self.error(&format!(
                "{fname}: this instance was instantiated for Co-Simulation; Model Exchange \
                 functions need an instance of fmuType = ModelExchange"
            )))
        }
    }

    /// Errors unless `n` is the number of continuous states.
    fn me_count(&self, fname: &str, what: &str, n: usize, expected: usize) -> Result<(), Status> {
        if n == expected {
            Ok(())
        } else {
            Err(self.error(&format!(
                "{fname}: {what} = {n}, but this model has {expected} (the plant's {NX} \
                 continuous states X, V, q, omega, theta, theta_dot; {NZ} event \
                 indicators, the rotor saturation and joint-limit switches)"
            )))
        }
    }

    /// Calls `f` on the plant run: the running one, or before the end of initialization
    /// one built from the current parameters (the start state).
    fn with_plant<T>(
        &mut self,
        fname: &str,
        f: impl FnOnce(&mut crate::model::PlantRun, f64, &mut [f64]) -> Result<T, String>,
    ) -> Result<T, Status> {
        let mut built;
        let (run, time) = if matches!(self.phase, Phase::Instantiated | Phase::Initialization) {
            built = match self.build_run() {
                Ok(r) => r,
                Err(e) => return Err(self.error(&format!("{fname}: {e}"))),
            };
            (&mut built, self.start_time)
        } else {
            (&mut self.run, self.time)
        };
        let Run::Plant(p) = run else {
            return Err(self.error(&format!("{fname}: the model is not initialized")));
        };
        match f(p, time, &mut self.values) {
            Ok(x) => Ok(x),
            Err(e) => Err(self.error(&format!("{fname}: {e}"))),
        }
    }

    /// `SetTime`: the time of the next evaluations, s (finite).
    pub fn me_set_time(&mut self, fname: &str, t: f64) -> Status {
        if let Err(s) = self.me_only(fname) {
            return s;
        }
        if !t.is_finite() {
            return self.error(&format!("{fname}: time = {t} is not finite"));
        }
        self.time = t;
        Status::Ok
    }

    /// Errors unless this is a Model Exchange instance and `n` is the expected count.
    fn me_check(&self, fname: &str, what: &str, n: usize, expected: usize) -> Result<(), Status> {
        self.me_only(fname)
            .and_then(|_| self.me_count(fname, what, n, expected))
    }

    /// Fills the host's array `out` (its count `what` must be `N`) with what `f` computes
    /// on the plant run (see [`Instance::with_plant`]).
    fn me_fill<const N: usize>(
        &mut self,
        fname: &str,
        what: &str,
        out: &mut [f64],
        f: impl FnOnce(&mut crate::model::PlantRun, f64, &mut [f64]) -> Result<[f64; N], String>,
    ) -> Status {
        if let Err(s) = self.me_check(fname, what, out.len(), N) {
            return s;
        }
        match self.with_plant(fname, f) {
            Ok(y) => {
                out.copy_from_slice(&y);
                Status::Ok
            }
            Err(s) => s,
        }
    }

    /// `GetContinuousStates` into `x` (13 values).
    pub fn me_get_states(&mut self, fname: &str, x: &mut [f64]) -> Status {
        self.me_fill(fname, "nx", x, |p, _, _| Ok(p.state_vector()))
    }

    /// `SetContinuousStates` from `x` (13 finite values), bit for bit (the quaternion is
    /// renormalised only at completed integrator steps).
    pub fn me_set_states(&mut self, fname: &str, x: &[f64]) -> Status {
        if let Err(s) = self.me_check(fname, "nx", x.len(), NX) {
            return s;
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return self.error(&format!(
                "{fname}: x[{i}] = {} is not finite (continuous states must be finite)",
                x[i]
            ));
        }
        let mut y = [0.0; NX];
        y.copy_from_slice(x);
        match self.with_plant(fname, |p, t, _| p.set_state_vector(&y, t)) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    /// `GetDerivatives` into `dx` (13 values) at the current time, state and inputs.
    pub fn me_get_derivatives(&mut self, fname: &str, dx: &mut [f64]) -> Status {
        self.me_fill(fname, "nx", dx, |p, t, values| p.me_derivative(t, values))
    }

    /// `GetNominalsOfContinuousStates` into `x` (13 values).
    pub fn me_get_nominals(&mut self, fname: &str, x: &mut [f64]) -> Status {
        if let Err(s) = self.me_check(fname, "nx", x.len(), NX) {
            return s;
        }
        x.copy_from_slice(&NOMINALS);
        Status::Ok
    }

    /// `GetEventIndicators` into `z` (8 values, see
    /// [`crate::model::PlantRun::me_indicators`]).
    pub fn me_get_event_indicators(&mut self, fname: &str, z: &mut [f64]) -> Status {
        self.me_fill(fname, "ni", z, |p, _, values| p.me_indicators(values))
    }

    /// `EnterEventMode` (`phase` Event, from Continuous-Time Mode) and
    /// `EnterContinuousTimeMode` (`phase` Continuous, from Event Mode); the entry points
    /// check the state they come from.
    pub fn me_enter(&mut self, fname: &str, phase: Phase) -> Status {
        if let Err(s) = self.me_only(fname) {
            return s;
        }
        self.phase = phase;
        Status::Ok
    }

    /// `NewDiscreteStates` (Event Mode): handles the time events at the current time,
    /// chooses the rotor saturation from the inputs and reports the next time event.
    pub fn me_new_discrete_states(&mut self, fname: &str) -> Result<EventInfo, Status> {
        self.me_only(fname)?;
        let t = self.time;
        let next = self.with_plant(fname, |p, _, values| Ok(p.me_event_update(t, values)))?;
        self.log(
            Status::Ok,
            &format!("{fname}: event at t = {t} s; next time event: {next:?}"),
        );
        Ok(EventInfo {
            next_event: next,
            terminate: false,
        })
    }

    /// `CompletedIntegratorStep`: renormalises the quaternion and checks the divergence
    /// bounds; returns whether the simulation must terminate (a diverged state, logged
    /// as a warning). Never asks for an event (no step events).
    pub fn me_completed_step(&mut self, fname: &str) -> Result<bool, Status> {
        self.me_only(fname)?;
        let t = self.time;
        let diverged = self.with_plant(fname, |p, _, _| Ok(p.me_completed_step(t).err()))?;
        match diverged {
            None => {
                self.last_ok = t;
                Ok(false)
            }
            Some(reason) => {
                self.terminated_early = true;
                self.log(
                    Status::Warning,
                    &format!("{fname}: terminate the simulation at t = {t} s: {reason}"),
                );
                Ok(true)
            }
        }
    }
}

/// One derivative variable of the model description (`der(X[1])`, …): not in the
/// variable table (its value references follow the table's, so the Co-Simulation
/// variables and the token are unchanged), gettable through `fmi2GetReal` in both
/// interfaces (Co-Simulation: at the communication point).
#[derive(Debug, Clone, PartialEq)]
pub struct Derivative {
    /// `der(<state>)`.
    pub name: String,
    /// Its value reference.
    pub vr: u32,
    /// The value reference of its state.
    pub state_vr: u32,
    /// Unit (the state's per second).
    pub unit: String,
    /// Description.
    pub description: String,
    /// The value references it depends on (states and inputs).
    pub dependencies: Vec<u32>,
}

/// The state groups of the plant in the order of the state vector, with the unit of
/// their derivatives.
const STATES: [(&str, &str); 6] = [
    ("X", "m/s"),
    ("V", "m/s2"),
    ("q", "1/s"),
    ("omega", "rad/s2"),
    ("theta", "rad/s"),
    ("theta_dot", "rad/s2"),
];

/// The inputs of the plant (every derivative of V and Ω depends on them).
const INPUTS: [&str; 6] = ["f", "tau", "rotor", "F_ext", "tau_ext", "tau_joint"];

/// The derivative variables of `kind` (empty unless the plant), in state-vector order.
pub fn derivatives(kind: crate::vars::ModelKind) -> Vec<Derivative> {
    if kind != crate::vars::ModelKind::Plant {
        return Vec::new();
    }
    let table = kind.table();
    let base = table.vars.len() as u32;
    let all_states = table.vrs_of(&STATES.map(|(b, _)| b));
    let mut out = Vec::with_capacity(NX);
    for (group, unit) in STATES {
        let vrs = table.vrs_of(&[group]);
        for (i, state_vr) in vrs.iter().enumerate() {
            let dependencies = match group {
                // Ẋ = V
                "X" => vec![table.vrs_of(&["V"])[i]],
                "theta" => vec![table.vrs_of(&["theta_dot"])[i]],
                // q̇ = q ⊗ (0, Ω) / 2
                "q" => table.vrs_of(&["q", "omega"]),
                // V̇, Ω̇: the whole state (the loads depend on V, the dynamics on q, Ω) and
                // every input.
                _ => {
                    let mut d = all_states.clone();
                    d.extend(table.vrs_of(&INPUTS));
                    d.sort_unstable();
                    d
                }
            };
            let state = &table.vars[*state_vr as usize];
            out.push(Derivative {
                name: format!("der({})", state.name),
                vr: base + out.len() as u32,
                state_vr: *state_vr,
                unit: unit.to_string(),
                description: format!("Time derivative of {} (Model Exchange)", state.name),
                dependencies,
            });
        }
    }
    out
}

/// One event indicator variable of the model description (`rotor_margin_min[1]`, …):
/// like the derivatives not in the variable table, its value reference after theirs.
#[derive(Debug, Clone, PartialEq)]
pub struct Indicator {
    /// `rotor_margin_min[i]` (`rotor[i] - rotor_thrust_min`) or `rotor_margin_max[i]`
    /// (`rotor_thrust_max - rotor[i]`).
    pub name: String,
    /// Its value reference.
    pub vr: u32,
    /// Description.
    pub description: String,
    /// The value references it depends on (the rotor input).
    pub dependencies: Vec<u32>,
}

/// The event indicator variables of `kind` (empty unless the plant), in the order of
/// [`crate::model::PlantRun::me_indicators`].
pub fn indicators(kind: crate::vars::ModelKind) -> Vec<Indicator> {
    if kind != crate::vars::ModelKind::Plant {
        return Vec::new();
    }
    let table = kind.table();
    let base = (table.vars.len() + NX) as u32;
    // (name prefix, the variable, its two margins with `#` for the index, unit, when the
    // sign changes)
    let families = [
        (
            "rotor_margin",
            "rotor",
            [
                ("min", "rotor[#] - rotor_thrust_min"),
                ("max", "rotor_thrust_max - rotor[#]"),
            ],
            "N; its sign changes where the rotor saturation switches (rotor mode; 1 with \
             ideal actuators)",
        ),
        (
            "joint_margin",
            "theta",
            [
                ("lower", "theta[#] - limit_lower[#]"),
                ("upper", "limit_upper[#] - theta[#]"),
            ],
            "rad; its sign changes where the joint-limit spring-damper starts or stops acting \
             (arm_actuation = torque with joint_limits on; 1 otherwise)",
        ),
    ];
    let mut out = Vec::with_capacity(NZ);
    for (prefix, var, margins, note) in families {
        for (i, vr) in table.vrs_of(&[var]).iter().enumerate() {
            for (bound, what) in margins {
                let what = what.replace('#', &(i + 1).to_string());
                out.push(Indicator {
                    name: format!("{prefix}_{bound}[{}]", i + 1),
                    vr: base + out.len() as u32,
                    description: format!("Event indicator (Model Exchange): {what}, {note}"),
                    dependencies: vec![*vr],
                });
            }
        }
    }
    out
}

impl Instance {
    /// `GetReal` of value references among which are derivative or event indicator
    /// variables: those from the derivative (the indicators) at the current time, the
    /// others as every get.
    pub fn me_get_with_derivatives(
        &mut self,
        fname: &str,
        vrs: &[u32],
        kind: crate::vars::Kind,
        out: &mut [f64],
    ) -> Status {
        if kind != crate::vars::Kind::Real {
            let vr = vrs.iter().find(|vr| is_me_variable(self.kind, **vr));
            return self.error(&format!(
                "{fname}: value reference {} is a derivative or an event indicator, a Real \
                 variable, not a {kind:?} one",
                vr.copied().unwrap_or_default()
            ));
        }
        let n = self.table().vars.len();
        let mut z = [0.0; NZ];
        if vrs.iter().any(|vr| *vr as usize >= n + NX) {
            match self.with_plant(fname, |p, _, values| p.me_indicators(values)) {
                Ok(y) => z = y,
                Err(s) => return s,
            }
        }
        let mut dx = [0.0; NX];
        if !vrs.iter().any(|vr| is_derivative(self.kind, *vr)) {
            // only indicators
        } else if self.me {
            let s = self.me_get_derivatives(fname, &mut dx);
            if s != Status::Ok {
                return s;
            }
        } else {
            // Co-Simulation: the derivative at the communication point, nothing changed.
            match self.with_plant(fname, |p, t, values| p.derivative_at(t, values)) {
                Ok((d, _)) => dx = d,
                Err(s) => return s,
            }
        }
        for (o, vr) in out.iter_mut().zip(vrs) {
            if is_derivative(self.kind, *vr) {
                *o = dx[*vr as usize - n];
            } else if is_me_variable(self.kind, *vr) {
                *o = z[*vr as usize - n - NX];
            } else {
                let s = self.get(fname, &[*vr], kind, std::slice::from_mut(o));
                if s != Status::Ok {
                    return s;
                }
            }
        }
        Status::Ok
    }
}
