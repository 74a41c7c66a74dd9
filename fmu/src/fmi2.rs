//! FMI 2.0 entry points (every function of `fmi2Functions.h`). Co-Simulation for every
//! model, Model Exchange for the plant (the bodies in [`crate::me`]); the unsupported
//! optional functions log why and return `fmi2Error`.
//!
//! Safety contract of every function here: the pointers are those the FMI 2.0
//! standard describes (NULL where it allows a check is detected and reported; a
//! freed or foreign pointer cannot be detected in general).
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, c_void};

use crate::entry::{
    guarded_entry_points, me_entry_points, no_type_entry_points, shared_entry_points,
    unsupported_entry_points,
};
use crate::ffi::{c_str, guard};
use crate::instance::{Fmi2Logger, Instance, Logger, Phase, Status, ANY};
use crate::me::GET_STATES;
use crate::vars::{Kind, ModelKind};

use Phase::*;

/// Every state but Instantiated (FMI 2 allows no get before initialization; `ANY`
/// starts with Instantiated).
const GET: &[Phase] = ANY.split_at(1).1;
const SET_REAL: &[Phase] = &[Instantiated, Initialization, Step, Event, Continuous];
const STATUS: &[Phase] = &[Step, StepFailed, Terminated];

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug)]
pub struct Fmi2CallbackFunctions {
    /// Logger.
    pub logger: Option<Fmi2Logger>,
    /// Memory allocation (unused: `canNotUseMemoryManagementFunctions`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Memory release (unused).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Asynchronous step notification (unused: steps are synchronous).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    /// Passed back to the callbacks.
    pub component_environment: *mut c_void,
}

static TYPES_PLATFORM: &[u8] = b"default\0";
static VERSION: &[u8] = b"2.0\0";

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    TYPES_PLATFORM.as_ptr() as *const c_char
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    VERSION.as_ptr() as *const c_char
}

/// Logs through a logger that has no instance yet (failed instantiation).
unsafe fn early_log(logger: Option<Fmi2Logger>, env: *mut c_void, name: &str, msg: &str) {
    let inst = Instance::new(
        false,
        ModelKind::Plant,
        name,
        Logger::Fmi2(logger, env),
        false,
    );
    inst.log(Status::Error, msg);
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    _resource_location: *const c_char,
    functions: *const Fmi2CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let result = std::panic::catch_unwind(|| {
        // SAFETY: `functions` is NULL or points to the host's fmi2CallbackFunctions, which
        // outlive this call; the fields are copied out here and the pointer is not kept.
        let (logger, env) = match unsafe { functions.as_ref() } {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        // SAFETY: NULL or a NUL-terminated string alive for this call; `c_str` copies it.
        let name = unsafe { c_str(instance_name) };
        // A refused instantiation: logged through the host's logger, NULL.
        let refuse = |who: &str, msg: &str| -> *mut c_void {
            // SAFETY: `logger` and `env` are the host's own callback and environment,
            // copied from its callback struct; the callback is valid for the whole call.
            unsafe { early_log(logger, env, who, msg) };
            std::ptr::null_mut()
        };
        let Some(name) = name else {
            return refuse("?", "fmi2Instantiate: instanceName is NULL or not UTF-8");
        };
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        if fmu_type != 0 && fmu_type != 1 {
            let msg = format!(
                "fmi2Instantiate: fmuType = {fmu_type} is neither fmi2ModelExchange (0) nor \
                 fmi2CoSimulation (1)"
            );
            return refuse(&name, &msg);
        }
        // SAFETY: NULL or a NUL-terminated string alive for this call; `c_str` copies it.
        let guid = unsafe { c_str(guid) }.unwrap_or_default();
        let Some(kind) = ModelKind::ALL.into_iter().find(|k| k.table().token == guid) else {
            let known: Vec<String> = ModelKind::ALL
                .iter()
                .map(|k| format!("{} {}", k.model_identifier(), k.table().token))
                .collect();
            return refuse(
                &name,
                &format!(
                    "fmi2Instantiate: wrong GUID \"{guid}\" (this binary serves: {})",
                    known.join(", ")
                ),
            );
        };
        if fmu_type == 0 && kind != ModelKind::Plant {
            let msg = format!(
                "fmi2Instantiate: fmuType = fmi2ModelExchange: {} is Co-Simulation only (Model \
                 Exchange: uamkit_plant)",
                kind.model_identifier()
            );
            return refuse(&name, &msg);
        }
        let mut inst = Instance::new(
            false,
            kind,
            &name,
            Logger::Fmi2(logger, env),
            logging_on != 0,
        );
        inst.me = fmu_type == 0;
        inst.into_handle("fmi2Instantiate")
    });
    result.unwrap_or(std::ptr::null_mut())
}

guarded_entry_points! {
    // (the tolerance is the host's business: the plant integrates on its own grid)
    fmi2SetupExperiment(_tol_defined: c_int, _tol: f64, start: f64, stop_defined: c_int, stop: f64)
        in &[Instantiated] => |inst| {
        inst.setup("fmi2SetupExperiment", start, (stop_defined != 0).then_some(stop))
    };
    fmi2EnterInitializationMode() in &[Instantiated] => |inst| {
        inst.phase = Initialization;
        Status::Ok
    };
    fmi2DoStep(t: f64, h: f64, _no_set_fmu_state_prior: c_int) in &[Step] => |inst| {
        inst.do_step("fmi2DoStep", t, h)
    };
    fmi2CancelStep() in ANY => |inst| {
        inst.error(
            "fmi2CancelStep: illegal call sequence: doStep is synchronous, no step is in \
             progress",
        )
    };
}

no_type_entry_points! {
    get_in: GET,
    set_in: SET_REAL,
    fmi2GetString(value: *mut *const c_char) / fmi2SetString(value: *const *const c_char) => "String";
}

/// Generates the `fmi2Get*Status` functions: the one status kind each offers (`Some`:
/// its number, the value read from the instance and the message's list of what is
/// available), or none (`None`: always an Error saying why).
macro_rules! status_getters {
    ($($name:ident($ty:ty) => $offer:tt;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, kind: c_int, value: *mut $ty) -> c_int {
            // SAFETY: `c` is NULL or a pointer this library returned from instantiate and
            // the host has not freed; `guard` checks NULL, alignment and the magic before
            // use. `value` is checked for NULL before it is written.
            unsafe {
                guard(c, stringify!($name), STATUS, |inst| {
                    status_getters!(@body $name, inst, kind, value, $offer)
                })
            }
        }
    )*};
    (@body $name:ident, $inst:ident, $kind:ident, $value:ident, ($k:literal, $read:expr, $only:literal)) => {{
        if $value.is_null() {
            return $inst.error(concat!(stringify!($name), ": value is NULL"));
        }
        if $kind == $k {
            *$value = $read($inst);
            Status::Ok
        } else {
            $inst.error(&format!(
                concat!(stringify!($name), ": status kind {} is not available (", $only, ")"),
                $kind
            ))
        }
    }};
    (@body $name:ident, $inst:ident, $kind:ident, $value:ident, ($why:literal)) => {{
        let _ = $value;
        $inst.error(&format!(
            concat!(stringify!($name), ": status kind {} is not available (", $why, ")"),
            $kind
        ))
    }};
}

status_getters! {
    fmi2GetStatus(c_int) => (0, |i: &mut Instance| i.last_step.code(), "only fmi2DoStepStatus; steps are synchronous");
    fmi2GetRealStatus(f64) => (2, |i: &mut Instance| i.last_ok, "only fmi2LastSuccessfulTime");
    fmi2GetBooleanStatus(c_int) => (3, |i: &mut Instance| c_int::from(i.terminated_early), "only fmi2Terminated");
    fmi2GetIntegerStatus(c_int) => ("the standard defines no Integer status");
    fmi2GetStringStatus(*const c_char) => ("fmi2PendingStatus needs an asynchronous step");
}

shared_entry_points! {
    values: fmi2,
    boolean: c_int,
    integer: c_int,
    byte: c_char,
    get_in: GET,
    set_in: SET_REAL,
    FreeInstance: fmi2FreeInstance,
    Reset: fmi2Reset,
    Terminate: fmi2Terminate,
    ExitInitializationMode: fmi2ExitInitializationMode,
    SetDebugLogging: fmi2SetDebugLogging,
    GetFloat64: fmi2GetReal,
    GetInteger: fmi2GetInteger,
    GetBoolean: fmi2GetBoolean,
    SetFloat64: fmi2SetReal,
    SetInteger: fmi2SetInteger,
    SetBoolean: fmi2SetBoolean,
    GetFMUState: fmi2GetFMUstate,
    SetFMUState: fmi2SetFMUstate,
    FreeFMUState: fmi2FreeFMUstate,
    SerializedFMUStateSize: fmi2SerializedFMUstateSize,
    SerializeFMUState: fmi2SerializeFMUstate,
    DeserializeFMUState: fmi2DeSerializeFMUstate,
}

unsupported_entry_points! {
    fmi2GetDirectionalDerivative(_v_unknown: *const u32, _n_unknown: usize, _v_known: *const u32, _n_known: usize, _dv_known: *const f64, _dv_unknown: *mut f64) => "providesDirectionalDerivative=\"false\": the plant is a black-box RK4 integrator";
    fmi2SetRealInputDerivatives(_vr: *const u32, _nvr: usize, _order: *const c_int, _value: *const f64) => "canInterpolateInputs=\"false\": inputs are held constant over a step";
    fmi2GetRealOutputDerivatives(_vr: *const u32, _nvr: usize, _order: *const c_int, _value: *mut f64) => "maxOutputDerivativeOrder=\"0\"";
}

/// `fmi2EventInfo`.
#[repr(C)]
#[derive(Debug)]
pub struct Fmi2EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: c_int,
    /// `terminateSimulation`.
    pub terminate_simulation: c_int,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_changed: c_int,
    /// `valuesOfContinuousStatesChanged`.
    pub values_changed: c_int,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: c_int,
    /// `nextEventTime`, s.
    pub next_event_time: f64,
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: *mut c_void, info: *mut Fmi2EventInfo) -> c_int {
    // SAFETY: `c` is NULL or one of our instances (magic-checked by `guard`); `info` is
    // NULL (reported) or the host's writable fmi2EventInfo, written only after the
    // NULL check.
    unsafe {
        guard(c, "fmi2NewDiscreteStates", &[Event], |inst| {
            if info.is_null() {
                return inst.error("fmi2NewDiscreteStates: fmi2EventInfo is NULL");
            }
            match inst.me_new_discrete_states("fmi2NewDiscreteStates") {
                Ok(e) => {
                    *info = Fmi2EventInfo {
                        new_discrete_states_needed: 0,
                        terminate_simulation: c_int::from(e.terminate),
                        nominals_changed: 0,
                        values_changed: 0,
                        next_event_time_defined: c_int::from(e.next_event.is_some()),
                        next_event_time: e.next_event.unwrap_or(0.0),
                    };
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

me_entry_points! {
    call: guard,
    flag: c_int,
    get_in: GET_STATES,
    EnterEventMode: fmi2EnterEventMode,
    EnterContinuousTimeMode: fmi2EnterContinuousTimeMode,
    CompletedIntegratorStep: fmi2CompletedIntegratorStep,
    SetTime: fmi2SetTime,
    SetContinuousStates: fmi2SetContinuousStates,
    fmi2GetContinuousStates("x") => me_get_states,
    fmi2GetDerivatives("derivatives") => me_get_derivatives,
    fmi2GetNominalsOfContinuousStates("x_nominal") => me_get_nominals,
    fmi2GetEventIndicators("eventIndicators") => me_get_event_indicators,
}
