//! One FMU instance: its state machine, value array, logger, model run and FMU-state
//! snapshots. Version-independent; `fmi2.rs` and `fmi3.rs` are thin C wrappers on it.
//! Everything an instance needs lives in it (no globals); the host's callbacks are
//! copied at instantiation.

use std::ffi::{c_char, c_int, c_void, CString};

use crate::model::{CtrlRun, PlantRun, ReferenceRun, Stop, TrivialRun};
use crate::vars::{Causality, Kind, ModelKind, Table};
use uamkit_core::disturbance::DEFAULT_HORIZON;

/// Status codes (identical in FMI 2 and FMI 3 for the values used here).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// All well.
    Ok = 0,
    /// Something is not quite right; the computation can go on.
    Warning = 1,
    /// The step was not completed (early termination).
    Discard = 2,
    /// The call failed and had no effect (or the instance is unusable: see the log).
    Error = 3,
    /// Irreparable (never returned by this FMU).
    Fatal = 4,
}

impl Status {
    /// The status as the C enum value.
    pub fn code(self) -> c_int {
        self as c_int
    }

    fn category(self) -> &'static str {
        match self {
            Status::Ok => "logEvents",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        }
    }
}

/// The FMI 2 logger (variadic; the FMU never passes variadic arguments and escapes `%`).
pub type Fmi2Logger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// The FMI 3 log-message callback.
pub type Fmi3Logger = unsafe extern "C" fn(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
);

/// The host's logger, copied at instantiation.
#[derive(Debug, Clone, Copy)]
pub enum Logger {
    /// FMI 2 callback and component environment.
    Fmi2(Option<Fmi2Logger>, *mut c_void),
    /// FMI 3 callback and instance environment.
    Fmi3(Option<Fmi3Logger>, *mut c_void),
}

/// Makes a message safe for a C string and, for printf-style loggers, for the format
/// argument: NUL bytes are dropped and `%` is doubled.
pub fn c_message(msg: &str, printf_style: bool) -> CString {
    let mut s: String = msg.chars().filter(|c| *c != '\0').collect();
    if printf_style {
        s = s.replace('%', "%%");
    }
    CString::new(s).unwrap_or_default()
}

/// The life-cycle states (FMI 2 names; FMI 3's StepMode = `Step`, StepDiscarded = `StepFailed`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After instantiate / reset.
    Instantiated,
    /// Initialization mode.
    Initialization,
    /// Step complete (FMI 2) / Step Mode (FMI 3).
    Step,
    /// After a doStep that returned Discard (early termination).
    StepFailed,
    /// After terminate.
    Terminated,
    /// After an internal failure: only reset, free, state and get calls remain.
    Error,
    /// Model Exchange: Event Mode.
    Event,
    /// Model Exchange: Continuous-Time Mode.
    Continuous,
}

impl Phase {
    /// Code in serialized states.
    pub fn code(self) -> u8 {
        match self {
            Phase::Instantiated => 0,
            Phase::Initialization => 1,
            Phase::Step => 2,
            Phase::StepFailed => 3,
            Phase::Terminated => 4,
            Phase::Error => 5,
            Phase::Event => 6,
            Phase::Continuous => 7,
        }
    }

    /// From [`Phase::code`].
    pub fn from_code(c: u8) -> Option<Phase> {
        Some(match c {
            0 => Phase::Instantiated,
            1 => Phase::Initialization,
            2 => Phase::Step,
            3 => Phase::StepFailed,
            4 => Phase::Terminated,
            5 => Phase::Error,
            6 => Phase::Event,
            7 => Phase::Continuous,
            _ => return None,
        })
    }

    pub(crate) fn name(self, fmi3: bool) -> &'static str {
        match (self, fmi3) {
            (Phase::Instantiated, _) => "Instantiated",
            (Phase::Initialization, _) => "Initialization Mode",
            (Phase::Step, false) => "Step Complete",
            (Phase::Step, true) => "Step Mode",
            (Phase::StepFailed, false) => "Step Failed",
            (Phase::StepFailed, true) => "Step Discarded",
            (Phase::Terminated, _) => "Terminated",
            (Phase::Error, _) => "Error",
            (Phase::Event, _) => "Event Mode",
            (Phase::Continuous, _) => "Continuous-Time Mode",
        }
    }
}

/// Every phase.
pub const ANY: &[Phase] = &[
    Phase::Instantiated,
    Phase::Initialization,
    Phase::Step,
    Phase::StepFailed,
    Phase::Terminated,
    Phase::Error,
    Phase::Event,
    Phase::Continuous,
];

/// The running model (after exitInitializationMode).
#[derive(Debug)]
pub enum Run {
    /// Not initialized.
    None,
    /// The plant.
    Plant(Box<PlantRun>),
    /// The controller.
    Ctrl(Box<CtrlRun>),
    /// The trivial model.
    Trivial(Box<TrivialRun>),
    /// The reference model.
    Reference(Box<ReferenceRun>),
}

/// Largest `nvr` accepted by the get/set functions (a sanity bound on host arguments).
pub const MAX_NVR: usize = 1 << 20;

/// Largest number of internal steps one doStep may take (a guard against host
/// arguments that would stall the host for hours).
pub const MAX_SUBSTEPS: f64 = 1e7;

/// The error of Model Exchange with the plant's sensors on.
pub const ME_SENSING: &str = "Model Exchange needs sensor_profile = off: the sensors \
     (noise streams, latencies, the position rate) tick on the Co-Simulation grid \
     start + n internal_step, which a Model Exchange integrator does not follow; use \
     Co-Simulation for sensing";

/// The error of `GetFMUstate` with the plant's sensors on: the sensor streams' state
/// (generators, biases, delay lines, estimator) is not part of the serialized FMU state,
/// so a restored run could not repeat bit for bit.
pub const SENSING_STATE: &str = "GetFMUState: FMU states are not supported with sensing on \
     (sensor_profile is not off): the sensor streams' state (generators, biases, delay \
     lines, estimator) is not saved; set sensor_profile = off to use FMU states";

const MAGIC: u64 = 0x4d46_5449_4b4d_4155; // "UAMKITFM" little-endian

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    magic: u64,
    /// FMI 3 (else FMI 2).
    pub fmi3: bool,
    /// Model Exchange (else Co-Simulation); only the plant offers it.
    pub me: bool,
    /// The model.
    pub kind: ModelKind,
    /// Instance name as given (C string for the FMI 2 logger).
    pub name: CString,
    logger: Logger,
    /// Debug logging on (SetDebugLogging / instantiate).
    pub logging_on: bool,
    /// Enabled debug categories (indices into [`crate::vars::LOG_CATEGORIES`]).
    pub categories: Vec<bool>,
    /// Life-cycle state.
    pub phase: Phase,
    /// Every variable's value, by value reference (integers and booleans as f64).
    pub values: Vec<f64>,
    /// Current time, s.
    pub time: f64,
    /// Start time from setupExperiment / enterInitializationMode, s.
    pub start_time: f64,
    /// Stop time, when defined.
    pub stop_time: Option<f64>,
    /// The model run.
    pub run: Run,
    /// Whether the FMU asked to terminate (early termination).
    pub terminated_early: bool,
    /// Time of the last successful step end, s.
    pub last_ok: f64,
    /// Status of the last doStep.
    pub last_step: Status,
    /// FMU states handed out to the host (freed by freeFMUstate or with the instance).
    /// Boxed: the box addresses are the handles and must not move.
    #[allow(clippy::vec_box)]
    states: Vec<Box<Vec<u8>>>,
    /// How current the plant's outputs in `values` are: a Co-Simulation step leaves them
    /// [`Fresh::Stale`] and a get writes those it needs (the measured outputs cost one
    /// more plant derivative with sensing off); every other change keeps them current.
    pub fresh: Fresh,
}

/// How current the Co-Simulation plant's outputs in [`Instance::values`] are (ordered:
/// each level includes the one before).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Fresh {
    /// None written since the last step.
    Stale,
    /// Those of the true state (`X` … `mass`), not the measured ones.
    True,
    /// All.
    All,
}

impl Instance {
    /// A new instance in state Instantiated, values at their start values.
    pub fn new(fmi3: bool, kind: ModelKind, name: &str, logger: Logger, logging_on: bool) -> Self {
        Instance {
            magic: MAGIC,
            fmi3,
            me: false,
            kind,
            name: c_message(name, false),
            logger,
            logging_on,
            categories: vec![true; crate::vars::LOG_CATEGORIES.len()],
            phase: Phase::Instantiated,
            values: kind.table().start_values(),
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            run: Run::None,
            terminated_early: false,
            last_ok: 0.0,
            last_step: Status::Ok,
            states: Vec::new(),
            fresh: Fresh::All,
        }
    }

    /// Whether this is a live instance (its magic matches; cleared when freed).
    pub fn is_live(&self) -> bool {
        self.magic == MAGIC
    }

    /// Marks the instance as freed (its magic no longer matches).
    pub fn invalidate(&mut self) {
        self.magic = 0;
    }

    /// The variable table.
    pub fn table(&self) -> &'static Table {
        self.kind.table()
    }

    /// Sends a message to the host's logger. Warnings, discards and errors always go
    /// out; other messages only with debug logging on and their category enabled.
    pub fn log(&self, status: Status, msg: &str) {
        let category = status.category();
        if status < Status::Warning {
            let idx = crate::vars::LOG_CATEGORIES
                .iter()
                .position(|(c, _)| *c == category);
            let enabled = idx.map(|i| self.categories[i]).unwrap_or(false);
            if !(self.logging_on && enabled) {
                return;
            }
        }
        let cat = c_message(category, false);
        match self.logger {
            Logger::Fmi2(Some(f), env) => {
                let m = c_message(msg, true);
                // SAFETY: the host gave this callback for this purpose; all strings are
                // valid NUL-terminated C strings that outlive the call.
                unsafe {
                    f(
                        env,
                        self.name.as_ptr(),
                        status.code(),
                        cat.as_ptr(),
                        m.as_ptr(),
                    )
                }
            }
            Logger::Fmi3(Some(f), env) => {
                let m = c_message(msg, false);
                // SAFETY: the host gave this callback and `env` at instantiation for logging; both
                // message strings are NUL-terminated `CString`s that outlive the call.
                unsafe { f(env, status.code(), cat.as_ptr(), m.as_ptr()) }
            }
            _ => {}
        }
    }

    /// Logs an error and returns [`Status::Error`].
    pub fn error(&self, msg: &str) -> Status {
        self.log(Status::Error, msg);
        Status::Error
    }

    /// The host's handle of this new instance (logged as instantiated by `fname`); freed
    /// by `FreeInstance`.
    pub fn into_handle(self, fname: &str) -> *mut c_void {
        self.log(
            Status::Ok,
            &format!(
                "{fname}: {} instance \"{}\"",
                self.kind.model_identifier(),
                self.name.to_string_lossy()
            ),
        );
        Box::into_raw(Box::new(self)) as *mut c_void
    }

    /// Checks that the instance is in one of `allowed`, else logs "illegal call sequence".
    pub fn check(&self, fname: &str, allowed: &[Phase]) -> Result<(), Status> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            let names: Vec<&str> = allowed.iter().map(|p| p.name(self.fmi3)).collect();
            Err(self.error(&format!(
                "{fname}: illegal call sequence: the instance is in state {}, the call is allowed in: {}",
                self.phase.name(self.fmi3),
                names.join(", ")
            )))
        }
    }

    /// `SetDebugLogging`: categories must be declared ones.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        let cats = crate::vars::LOG_CATEGORIES;
        let mut wanted = vec![categories.is_empty(); cats.len()];
        for c in categories {
            match cats.iter().position(|(n, _)| n == c) {
                Some(i) => wanted[i] = true,
                None => {
                    let known: Vec<&str> = cats.iter().map(|(n, _)| *n).collect();
                    return self.error(&format!(
                        "SetDebugLogging: unknown log category \"{c}\" (known: {})",
                        known.join(", ")
                    ));
                }
            }
        }
        if wanted.last() == Some(&true) {
            wanted.iter_mut().for_each(|w| *w = true);
        }
        self.logging_on = on;
        self.categories = wanted;
        Status::Ok
    }

    /// Sets start and stop time (setupExperiment, enterInitializationMode).
    pub fn setup(&mut self, fname: &str, start: f64, stop: Option<f64>) -> Status {
        if !start.is_finite() {
            return self.error(&format!("{fname}: startTime = {start} is not finite"));
        }
        if let Some(s) = stop {
            if !(s.is_finite() && s >= start) {
                return self.error(&format!(
                    "{fname}: stopTime = {s} must be finite and >= startTime = {start}"
                ));
            }
        }
        self.start_time = start;
        self.time = start;
        self.stop_time = stop;
        Status::Ok
    }

    /// Builds the model run from the current values.
    pub(crate) fn build_run(&self) -> Result<Run, String> {
        Ok(match self.kind {
            ModelKind::Plant => Run::Plant(Box::new(PlantRun::new(
                &self.values,
                self.start_time,
                match self.stop_time {
                    Some(stop) if stop > 0.0 => stop,
                    _ => DEFAULT_HORIZON,
                },
            )?)),
            ModelKind::Controller => {
                Run::Ctrl(Box::new(CtrlRun::new(&self.values, self.start_time)?))
            }
            ModelKind::Trivial => Run::Trivial(Box::new(TrivialRun::new(&self.values)?)),
            ModelKind::Reference => Run::Reference(Box::new(ReferenceRun::new(&self.values)?)),
        })
    }

    /// [`Instance::refresh`], or in Model Exchange the plant's outputs for the current
    /// continuous state, inputs and time.
    fn refresh_run(&mut self, run: &mut Run) -> Result<(), String> {
        match (self.me, run) {
            (true, Run::Plant(p)) => p.me_outputs(self.time, &mut self.values),
            (_, run) => Self::refresh(run, self.time, &mut self.values),
        }
    }

    /// Writes the outputs of `run` at the current time into `values`.
    fn refresh(run: &mut Run, time: f64, values: &mut [f64]) -> Result<(), String> {
        match run {
            Run::None => Ok(()),
            Run::Plant(p) => {
                p.write_outputs(time, values);
                Ok(())
            }
            Run::Ctrl(c) => c.evaluate(time, values),
            Run::Trivial(m) => {
                m.write_outputs(values);
                Ok(())
            }
            Run::Reference(r) => {
                r.write_outputs(time, values);
                Ok(())
            }
        }
    }

    /// `ExitInitializationMode`: validates the parameters and builds the model.
    pub fn exit_initialization(&mut self, fname: &str) -> Status {
        let mut run = match self.build_run() {
            Ok(r) => r,
            Err(e) => return self.error(&format!("{fname}: {e}")),
        };
        if let (true, Run::Plant(p)) = (self.me, &run) {
            if p.sensing() {
                return self.error(&format!("{fname}: {ME_SENSING}"));
            }
        }
        self.time = self.start_time;
        if let Err(e) = self.refresh_run(&mut run) {
            return self.error(&format!("{fname}: {e}"));
        }
        self.run = run;
        self.fresh = Fresh::All;
        self.last_ok = self.time;
        self.phase = if self.me { Phase::Event } else { Phase::Step };
        self.log(
            Status::Ok,
            &format!("{fname}: initialized at t = {} s", self.time),
        );
        Status::Ok
    }

    /// `Reset`: back to Instantiated with start values (FMU states stay valid).
    pub fn reset(&mut self) -> Status {
        self.phase = Phase::Instantiated;
        self.values = self.table().start_values();
        self.time = 0.0;
        self.start_time = 0.0;
        self.stop_time = None;
        self.run = Run::None;
        self.terminated_early = false;
        self.last_ok = 0.0;
        self.last_step = Status::Ok;
        self.fresh = Fresh::All;
        Status::Ok
    }

    /// Makes the Co-Simulation plant's outputs current to `need` (written after a step
    /// only when read).
    pub(crate) fn settle_outputs(&mut self, need: Fresh) {
        if self.fresh >= need || self.me {
            return;
        }
        if let Run::Plant(p) = &mut self.run {
            match need {
                Fresh::All => p.write_outputs(self.time, &mut self.values),
                _ => p.write_true_outputs(self.time, &mut self.values),
            }
        }
        self.fresh = need;
    }

    /// Makes the outputs among `vrs` current before a get (initial values in
    /// Instantiated and Initialization Mode; the lazy controller evaluation in step
    /// mode; the plant's outputs of the last step).
    fn fresh_outputs(&mut self, fname: &str, vrs: &[u32]) -> Result<(), Status> {
        if let (Run::Plant(p), false) = (&self.run, self.me) {
            if !matches!(self.phase, Phase::Instantiated | Phase::Initialization) {
                let need = if vrs.iter().any(|vr| p.is_measured(*vr)) {
                    Fresh::All
                } else {
                    Fresh::True
                };
                self.settle_outputs(need);
                return Ok(());
            }
        }
        let result = match self.phase {
            Phase::Instantiated | Phase::Initialization => match self.build_run() {
                Ok(mut run) => Self::refresh(&mut run, self.start_time, &mut self.values),
                Err(e) => Err(e),
            },
            Phase::Step => Self::refresh(&mut self.run, self.time, &mut self.values),
            Phase::Event | Phase::Continuous => {
                let mut run = std::mem::replace(&mut self.run, Run::None);
                let r = self.refresh_run(&mut run);
                self.run = run;
                r
            }
            _ => Ok(()),
        };
        result.map_err(|e| self.error(&format!("{fname}: cannot compute the outputs: {e}")))
    }

    /// Validates value references for `kind` and returns the variables.
    fn lookup(&self, fname: &str, vrs: &[u32], kind: Kind) -> Result<(), Status> {
        for vr in vrs {
            match self.table().get(*vr) {
                Some(v) if v.group.kind == kind => {}
                Some(v) => {
                    return Err(self.error(&format!(
                    "{fname}: value reference {vr} is `{}`, a {:?} variable, not a {kind:?} one",
                    v.name, v.group.kind
                )))
                }
                None => {
                    return Err(self.error(&format!(
                        "{fname}: unknown value reference {vr} (this model has 0..{})",
                        self.table().vars.len() - 1
                    )))
                }
            }
        }
        Ok(())
    }

    /// Reads the values of `vrs` (all of type `kind`) into `out`.
    pub fn get(&mut self, fname: &str, vrs: &[u32], kind: Kind, out: &mut [f64]) -> Status {
        if vrs
            .iter()
            .any(|vr| crate::vars::is_me_variable(self.kind, *vr))
        {
            return self.me_get_with_derivatives(fname, vrs, kind, out);
        }
        if let Err(s) = self.lookup(fname, vrs, kind) {
            return s;
        }
        let table = self.table();
        if vrs
            .iter()
            .any(|vr| table.vars[*vr as usize].group.causality == Causality::Output)
        {
            if let Err(s) = self.fresh_outputs(fname, vrs) {
                return s;
            }
        }
        for (o, vr) in out.iter_mut().zip(vrs) {
            let v = &table.vars[*vr as usize];
            *o = if v.group.causality == Causality::Independent {
                self.time
            } else {
                self.values[*vr as usize]
            };
        }
        Status::Ok
    }

    /// Writes `vals` to `vrs` (all of type `kind`): all checked first, then applied.
    pub fn set(&mut self, fname: &str, vrs: &[u32], kind: Kind, vals: &[f64]) -> Status {
        if let Err(s) = self.lookup(fname, vrs, kind) {
            return s;
        }
        let table = self.table();
        for (vr, x) in vrs.iter().zip(vals) {
            let v = &table.vars[*vr as usize];
            let g = v.group;
            let ok_causality = matches!(
                (g.causality, self.phase),
                (
                    Causality::Input,
                    Phase::Instantiated
                        | Phase::Initialization
                        | Phase::Step
                        | Phase::Event
                        | Phase::Continuous
                ) | (
                    Causality::Parameter,
                    Phase::Instantiated | Phase::Initialization
                )
            );
            if !ok_causality {
                let why = match g.causality {
                    Causality::Parameter => {
                        "a fixed parameter, settable only before the end of initialization"
                    }
                    Causality::Output => "an output",
                    Causality::Independent => "the independent variable",
                    Causality::Input => "an input, not settable in this state",
                };
                return self.error(&format!(
                    "{fname}: `{}` (value reference {vr}) is {why}",
                    v.name
                ));
            }
            if let Some(spec) = g.gain.filter(|_| g.kind == Kind::Real) {
                // A controller gain: the catalogue's rule, with the scenario's message
                // (also the exclusive bounds the declared `min`/`max` cannot state).
                let index = (g.len > 0).then_some(v.element as u8);
                if let Err(e) = spec.rule.check(spec.name, index, *x) {
                    let msg = if g.arm_gain {
                        use uamkit_core::control::{arm::FIELD_PREFIX, from_control};
                        from_control(e, FIELD_PREFIX).to_string()
                    } else {
                        e.to_string()
                    };
                    return self.error(&format!("{fname}: {msg}"));
                }
            } else if g.causality == Causality::Parameter {
                let outside = g.min.is_some_and(|m| *x < m) || g.max.is_some_and(|m| *x > m);
                let bad = match g.kind {
                    Kind::Real => !x.is_finite() || outside,
                    Kind::Integer => outside,
                    Kind::Boolean => false,
                };
                if bad {
                    let what = if g.kind == Kind::Integer {
                        "an integer"
                    } else {
                        "a finite number"
                    };
                    let num = |v: f64| {
                        if g.kind == Kind::Integer {
                            format!("{}", v as i64)
                        } else {
                            format!("{v:?}")
                        }
                    };
                    let expected = match (g.min, g.max) {
                        (Some(a), Some(b)) => format!("{what} in [{}, {}]", num(a), num(b)),
                        (Some(a), None) => format!("{what} >= {}", num(a)),
                        (None, Some(b)) => format!("{what} <= {}", num(b)),
                        (None, None) => what.to_string(),
                    };
                    return self.error(&format!(
                        "{fname}: invalid value {x} for `{}` (expected {expected})",
                        v.name
                    ));
                }
            }
        }
        let mut input_changed = false;
        for (vr, x) in vrs.iter().zip(vals) {
            let g = table.vars[*vr as usize].group;
            let x = if g.kind == Kind::Boolean {
                f64::from(u8::from(*x != 0.0))
            } else {
                *x
            };
            input_changed |= g.causality == Causality::Input;
            self.values[*vr as usize] = x;
        }
        if input_changed {
            if let Run::Ctrl(c) = &mut self.run {
                c.invalidate();
            }
        }
        Status::Ok
    }

    /// `DoStep` from `t` over `h` s.
    pub fn do_step(&mut self, fname: &str, t: f64, h: f64) -> Status {
        if !t.is_finite() {
            return self.error(&format!(
                "{fname}: currentCommunicationPoint = {t} is not finite"
            ));
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(&format!(
                "{fname}: communicationStepSize = {h} must be finite and > 0"
            ));
        }
        let tol = 1e-9 * self.time.abs().max(1.0);
        if (t - self.time).abs() > tol {
            return self.error(&format!(
                "{fname}: currentCommunicationPoint = {t} s differs from the FMU's time {} s",
                self.time
            ));
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + 1e-9 * stop.abs().max(1.0) {
                return self.error(&format!(
                    "{fname}: the step from {t} s over {h} s ends past the stop time {stop} s"
                ));
            }
        }
        // The trivial and reference models take any step in one exact update: no internal
        // steps.
        let per = match &self.run {
            Run::None => return self.error(&format!("{fname}: the model is not initialized")),
            Run::Plant(p) => Some(p.internal_step()),
            Run::Ctrl(c) => Some(c.inner_period()),
            Run::Trivial(_) | Run::Reference(_) => None,
        };
        if let Some(per) = per {
            if h / per > MAX_SUBSTEPS {
                return self.error(&format!(
                    "{fname}: a step of {h} s needs more than {MAX_SUBSTEPS:e} internal steps of {per} s; use shorter communication steps"
                ));
            }
        }
        let result = match &mut self.run {
            Run::None => return self.error(&format!("{fname}: the model is not initialized")),
            Run::Plant(p) => p.do_step(t, h, &self.values),
            Run::Ctrl(c) => c.do_step(t, h, &mut self.values),
            Run::Trivial(m) => m.do_step(t, h, &mut self.values),
            Run::Reference(r) => r.do_step(t, h, &mut self.values),
        };
        match result {
            Ok(()) => {
                self.time = t + h;
                // (the plant's outputs: written when read)
                self.fresh = Fresh::Stale;
                self.last_ok = self.time;
                self.last_step = Status::Ok;
                Status::Ok
            }
            Err(Stop { t_ok, reason }) => {
                self.time = t_ok;
                if let Run::Plant(p) = &mut self.run {
                    p.write_outputs(self.time, &mut self.values);
                }
                self.fresh = Fresh::All;
                self.last_ok = t_ok;
                self.last_step = Status::Discard;
                self.terminated_early = true;
                self.phase = Phase::StepFailed;
                self.log(
                    Status::Discard,
                    &format!("{fname}: early termination at t = {t_ok} s: {reason}"),
                );
                Status::Discard
            }
        }
    }

    /// Stores a new FMU state (or overwrites `existing`, one of ours) and returns its handle.
    pub fn save_state(&mut self, existing: *mut c_void) -> Result<*mut c_void, Status> {
        if let Run::Plant(p) = &self.run {
            if p.sensing() {
                return Err(self.error(SENSING_STATE));
            }
        }
        self.settle_outputs(Fresh::All);
        let bytes = self.serialize();
        if existing.is_null() {
            self.states.push(Box::new(bytes));
            let last = self.states.last().expect("just pushed");
            return Ok(&**last as *const Vec<u8> as *mut c_void);
        }
        match self.find_state(existing) {
            Some(i) => {
                *self.states[i] = bytes;
                Ok(existing)
            }
            None => {
                Err(self
                    .error("GetFMUState: *FMUState is neither NULL nor a state of this instance"))
            }
        }
    }

    fn find_state(&self, handle: *mut c_void) -> Option<usize> {
        self.states
            .iter()
            .position(|b| std::ptr::eq(&**b as *const Vec<u8>, handle as *const Vec<u8>))
    }

    /// The bytes of one of our FMU states.
    pub fn state_bytes(&self, fname: &str, handle: *mut c_void) -> Result<&[u8], Status> {
        match self.find_state(handle) {
            Some(i) => Ok(&self.states[i]),
            None => Err(self.error(&format!(
                "{fname}: the FMU state {handle:p} was not created by this instance (or was freed)"
            ))),
        }
    }

    /// Frees one of our FMU states (NULL is a no-op).
    pub fn free_state(&mut self, fname: &str, handle: *mut c_void) -> Status {
        if handle.is_null() {
            return Status::Ok;
        }
        match self.find_state(handle) {
            Some(i) => {
                self.states.swap_remove(i);
                Status::Ok
            }
            None => self.error(&format!(
                "{fname}: the FMU state {handle:p} was not created by this instance (or was freed)"
            )),
        }
    }

    /// Keeps serialized state bytes as a new FMU state of this instance and returns its
    /// handle; the bytes must have been validated ([`Instance::import_state`]).
    pub(crate) fn store_state(&mut self, bytes: &[u8]) -> *mut c_void {
        self.states.push(Box::new(bytes.to_vec()));
        let last = self.states.last().expect("just pushed");
        &**last as *const Vec<u8> as *mut c_void
    }
}
