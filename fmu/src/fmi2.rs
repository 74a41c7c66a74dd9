//! FMI 2.0 entry points (every function of `fmi2Functions.h`). Co-Simulation is
//! implemented; Model Exchange functions and the unsupported optional ones log why and
//! return `fmi2Error`.
//!
//! Safety contract of every function here: the pointers are those the FMI 2.0
//! standard describes (NULL where it allows a check is detected and reported; a
//! freed or foreign pointer cannot be detected in general).
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, c_void};

use crate::common::*;
use crate::instance::{
    c_str, guard, set_debug_logging_call, Fmi2Logger, Instance, Logger, Phase, Status, ANY,
};
use crate::vars::{Kind, ModelKind};

use Phase::*;

const GET: &[Phase] = &[Initialization, Step, StepFailed, Terminated, Error];
const SET_REAL: &[Phase] = &[Instantiated, Initialization, Step];
const STATUS: &[Phase] = &[Step, StepFailed, Terminated];
const ME: &str = "this FMU implements Co-Simulation only (no Model Exchange)";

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
        // SAFETY: FMI contract: NULL or valid pointers.
        let (logger, env) = match unsafe { functions.as_ref() } {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        // SAFETY: as above.
        let name = unsafe { c_str(instance_name) };
        let Some(name) = name else {
            // SAFETY: copied callback.
            unsafe {
                early_log(
                    logger,
                    env,
                    "?",
                    "fmi2Instantiate: instanceName is NULL or not UTF-8",
                )
            };
            return std::ptr::null_mut();
        };
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        if fmu_type != 1 {
            // SAFETY: copied callback.
            unsafe {
                early_log(
                    logger,
                    env,
                    &name,
                    &format!("fmi2Instantiate: fmuType = {fmu_type}: {ME}"),
                )
            };
            return std::ptr::null_mut();
        }
        // SAFETY: as above.
        let guid = unsafe { c_str(guid) }.unwrap_or_default();
        let Some(kind) = ModelKind::ALL.into_iter().find(|k| k.table().token == guid) else {
            let known: Vec<String> = ModelKind::ALL
                .iter()
                .map(|k| format!("{} {}", k.model_identifier(), k.table().token))
                .collect();
            // SAFETY: copied callback.
            unsafe {
                early_log(
                    logger,
                    env,
                    &name,
                    &format!(
                        "fmi2Instantiate: wrong GUID \"{guid}\" (this binary serves: {})",
                        known.join(", ")
                    ),
                )
            };
            return std::ptr::null_mut();
        };
        let inst = Instance::new(
            false,
            kind,
            &name,
            Logger::Fmi2(logger, env),
            logging_on != 0,
        );
        inst.log(
            Status::Ok,
            &format!(
                "fmi2Instantiate: {} instance \"{name}\"",
                kind.model_identifier()
            ),
        );
        Box::into_raw(Box::new(inst)) as *mut c_void
    });
    result.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    // SAFETY: FMI contract.
    unsafe { free_instance(c) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    n_categories: usize,
    categories: *const *const c_char,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2SetDebugLogging", ANY, |inst| {
            set_debug_logging_call(
                inst,
                "fmi2SetDebugLogging",
                logging_on != 0,
                n_categories,
                categories,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: c_int,
    stop_time: f64,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2SetupExperiment", &[Instantiated], |inst| {
            let stop = (stop_time_defined != 0).then_some(stop_time);
            inst.setup("fmi2SetupExperiment", start_time, stop)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2EnterInitializationMode", &[Instantiated], |inst| {
            inst.phase = Initialization;
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2ExitInitializationMode", &[Initialization], |inst| {
            inst.exit_initialization("fmi2ExitInitializationMode")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2Terminate", &[Step, StepFailed], |inst| {
            inst.phase = Terminated;
            inst.log(Status::Ok, "fmi2Terminate");
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { guard(c, "fmi2Reset", ANY, |inst| inst.reset()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *mut f64,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        get_values(
            c,
            "fmi2GetReal",
            GET,
            Kind::Real,
            vr,
            nvr,
            value,
            nvr,
            |x| x,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *mut c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        get_values(
            c,
            "fmi2GetInteger",
            GET,
            Kind::Integer,
            vr,
            nvr,
            value,
            nvr,
            |x| x as c_int,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *mut c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        get_values(
            c,
            "fmi2GetBoolean",
            GET,
            Kind::Boolean,
            vr,
            nvr,
            value,
            nvr,
            |x| c_int::from(x != 0.0),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    _value: *mut *const c_char,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { no_such_type(c, "fmi2GetString", GET, "String", vr, nvr) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *const f64,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        set_values(
            c,
            "fmi2SetReal",
            SET_REAL,
            Kind::Real,
            vr,
            nvr,
            value,
            nvr,
            |x| x,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *const c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        set_values(
            c,
            "fmi2SetInteger",
            SET_REAL,
            Kind::Integer,
            vr,
            nvr,
            value,
            nvr,
            f64::from,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *const c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        set_values(
            c,
            "fmi2SetBoolean",
            SET_REAL,
            Kind::Boolean,
            vr,
            nvr,
            value,
            nvr,
            |x| f64::from(u8::from(x != 0)),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    _value: *const *const c_char,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { no_such_type(c, "fmi2SetString", SET_REAL, "String", vr, nvr) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { get_state(c, "fmi2GetFMUstate", state) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { set_state(c, "fmi2SetFMUstate", state) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { free_state(c, "fmi2FreeFMUstate", state) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { state_size(c, "fmi2SerializedFMUstateSize", state, size) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    state: *mut c_void,
    bytes: *mut c_char,
    size: usize,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { serialize(c, "fmi2SerializeFMUstate", state, bytes as *mut u8, size) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    bytes: *const c_char,
    size: usize,
    state: *mut *mut c_void,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        deserialize(
            c,
            "fmi2DeSerializeFMUstate",
            bytes as *const u8,
            size,
            state,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _v_unknown: *const u32,
    _n_unknown: usize,
    _v_known: *const u32,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        unsupported(
            c,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative=\"false\": the plant is a black-box RK4 integrator",
        )
    }
}

// ---- Model Exchange (not provided) ----

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2EnterEventMode", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: *mut c_void, _info: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2NewDiscreteStates", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2EnterContinuousTimeMode", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: *mut c_void,
    _no_set_prior: c_int,
    _enter_event_mode: *mut c_int,
    _terminate: *mut c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2CompletedIntegratorStep", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: *mut c_void, _time: f64) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2SetTime", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: *mut c_void,
    _x: *const f64,
    _nx: usize,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2SetContinuousStates", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(c: *mut c_void, _dx: *mut f64, _nx: usize) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2GetDerivatives", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: *mut c_void, _z: *mut f64, _ni: usize) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2GetEventIndicators", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: *mut c_void,
    _x: *mut f64,
    _nx: usize,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2GetContinuousStates", ME) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: *mut c_void,
    _x: *mut f64,
    _nx: usize,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe { unsupported(c, "fmi2GetNominalsOfContinuousStates", ME) }
}

// ---- Co-Simulation ----

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const u32,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        unsupported(
            c,
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs=\"false\": inputs are held constant over a step",
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const u32,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        unsupported(
            c,
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder=\"0\"",
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2DoStep", &[Step], |inst| {
            inst.do_step(
                "fmi2DoStep",
                current_communication_point,
                communication_step_size,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2CancelStep", ANY, |inst| {
            inst.error("fmi2CancelStep: illegal call sequence: doStep is synchronous, no step is in progress")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: *mut c_void, kind: c_int, value: *mut c_int) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2GetStatus", STATUS, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetStatus: value is NULL");
            }
            match kind {
                0 => {
                    *value = inst.last_step.code();
                    Status::Ok
                }
                _ => inst.error(&format!(
                    "fmi2GetStatus: status kind {kind} is not available (only fmi2DoStepStatus; steps are synchronous)"
                )),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, kind: c_int, value: *mut f64) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2GetRealStatus", STATUS, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetRealStatus: value is NULL");
            }
            match kind {
                2 => {
                    *value = inst.last_ok;
                    Status::Ok
                }
                _ => inst.error(&format!(
                    "fmi2GetRealStatus: status kind {kind} is not available (only fmi2LastSuccessfulTime)"
                )),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: *mut c_void,
    kind: c_int,
    _value: *mut c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2GetIntegerStatus", STATUS, |inst| {
            inst.error(&format!("fmi2GetIntegerStatus: status kind {kind} is not available (the standard defines no Integer status)"))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2GetBooleanStatus", STATUS, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetBooleanStatus: value is NULL");
            }
            match kind {
                3 => {
                    *value = c_int::from(inst.terminated_early);
                    Status::Ok
                }
                _ => inst.error(&format!(
                    "fmi2GetBooleanStatus: status kind {kind} is not available (only fmi2Terminated)"
                )),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: *mut c_void,
    kind: c_int,
    _value: *mut *const c_char,
) -> c_int {
    // SAFETY: FMI contract.
    unsafe {
        guard(c, "fmi2GetStringStatus", STATUS, |inst| {
            inst.error(&format!("fmi2GetStringStatus: status kind {kind} is not available (fmi2PendingStatus needs an asynchronous step)"))
        })
    }
}
