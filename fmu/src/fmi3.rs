//! FMI 3.0 entry points (every function of `fmi3Functions.h`). Co-Simulation without
//! Event Mode for every model and Model Exchange for the plant (the bodies in
//! [`crate::me`]) are implemented; Scheduled Execution, clocks,
//! configuration mode, derivatives and the types the models do not use log why and
//! return `fmi3Error`.
//!
//! Safety contract of every function here: the pointers are those the FMI 3.0
//! standard describes (NULL where it allows a check is detected and reported).
#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{c_char, c_int, c_void};

use crate::entry::{
    guarded_entry_points, me_entry_points, no_type_entry_points, shared_entry_points,
    unsupported_entry_points,
};
use crate::ffi::{c_str, guard};
use crate::instance::{Fmi3Logger, Instance, Logger, Phase, Status, ANY};
use crate::vars::{Causality, Kind, ModelKind};

use Phase::*;

/// FMI 3 allows gets in every state (Instantiated: the start values).
const GET: &[Phase] = ANY;
const SET: &[Phase] = &[Instantiated, Initialization, Step, Event, Continuous];
const SE: &str = "this FMU implements Co-Simulation only (no Scheduled Execution)";
const CLOCKS: &str = "the model has no clocks";

static VERSION: &[u8] = b"3.0\0";

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr() as *const c_char
}

fn early_log(logger: Option<Fmi3Logger>, env: *mut c_void, msg: &str) {
    let inst = Instance::new(true, ModelKind::Plant, "", Logger::Fmi3(logger, env), false);
    inst.log(Status::Error, msg);
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: *const c_char,
    token: *const c_char,
    _resource_path: *const c_char,
    _visible: u8,
    logging_on: u8,
    env: *mut c_void,
    log: Option<Fmi3Logger>,
) -> *mut c_void {
    let result = std::panic::catch_unwind(|| {
        let fname = "fmi3InstantiateModelExchange";
        // SAFETY: `instance_name` is NULL (reported) or a NUL-terminated string the host
        // keeps alive for this call; `c_str` copies it.
        let Some(name) = (unsafe { c_str(instance_name) }) else {
            early_log(
                log,
                env,
                &format!("{fname}: instanceName is NULL or not UTF-8"),
            );
            return std::ptr::null_mut();
        };
        // SAFETY: NULL or a NUL-terminated string alive for this call; `c_str` copies it.
        let token = unsafe { c_str(token) }.unwrap_or_default();
        let plant = ModelKind::Plant;
        if token != plant.table().token {
            let other = ModelKind::ALL
                .into_iter()
                .find(|k| k.table().token == token);
            let msg = match other {
                Some(k) => format!(
                    "{fname}: {} is Co-Simulation only (Model Exchange: uamkit_plant)",
                    k.model_identifier()
                ),
                None => format!(
                    "{fname}: wrong instantiationToken \"{token}\" (Model Exchange: uamkit_plant {})",
                    plant.table().token
                ),
            };
            early_log(log, env, &msg);
            return std::ptr::null_mut();
        }
        let mut inst = Instance::new(true, plant, &name, Logger::Fmi3(log, env), logging_on != 0);
        inst.me = true;
        inst.into_handle(fname)
    });
    result.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    token: *const c_char,
    _resource_path: *const c_char,
    _visible: u8,
    logging_on: u8,
    event_mode_used: u8,
    _early_return_allowed: u8,
    _required_intermediate: *const u32,
    n_required_intermediate: usize,
    env: *mut c_void,
    log: Option<Fmi3Logger>,
    _intermediate_update: *mut c_void,
) -> *mut c_void {
    let result = std::panic::catch_unwind(|| {
        // SAFETY: `instance_name` is NULL (reported) or a NUL-terminated string the host
        // keeps alive for this call; `c_str` copies it.
        let Some(name) = (unsafe { c_str(instance_name) }) else {
            early_log(
                log,
                env,
                "fmi3InstantiateCoSimulation: instanceName is NULL or not UTF-8",
            );
            return std::ptr::null_mut();
        };
        // SAFETY: NULL or a NUL-terminated string alive for this call; `c_str` copies it.
        let token = unsafe { c_str(token) }.unwrap_or_default();
        let Some(kind) = ModelKind::ALL
            .into_iter()
            .find(|k| k.table().token == token)
        else {
            let known: Vec<String> = ModelKind::ALL
                .iter()
                .map(|k| format!("{} {}", k.model_identifier(), k.table().token))
                .collect();
            early_log(log, env, &format!(
                "fmi3InstantiateCoSimulation: wrong instantiationToken \"{token}\" (this binary serves: {})",
                known.join(", ")
            ));
            return std::ptr::null_mut();
        };
        if event_mode_used != 0 {
            early_log(log, env, "fmi3InstantiateCoSimulation: eventModeUsed = true, but the FMU has no Event Mode (hasEventMode=\"false\")");
            return std::ptr::null_mut();
        }
        let inst = Instance::new(true, kind, &name, Logger::Fmi3(log, env), logging_on != 0);
        if n_required_intermediate > 0 {
            inst.log(Status::Warning, "fmi3InstantiateCoSimulation: requiredIntermediateVariables ignored: the FMU provides no intermediate update");
        }
        inst.into_handle("fmi3InstantiateCoSimulation")
    });
    result.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: u8,
    _logging_on: u8,
    env: *mut c_void,
    log: Option<Fmi3Logger>,
    _clock_update: *mut c_void,
    _lock: *mut c_void,
    _unlock: *mut c_void,
) -> *mut c_void {
    let _ = std::panic::catch_unwind(|| {
        early_log(
            log,
            env,
            &format!("fmi3InstantiateScheduledExecution: {SE}"),
        )
    });
    std::ptr::null_mut()
}

guarded_entry_points! {
    // (the tolerance is the host's business: the plant integrates on its own grid)
    fmi3EnterInitializationMode(_tol_defined: u8, _tol: f64, start: f64, stop_defined: u8, stop: f64)
        in &[Instantiated] => |inst| {
        let st = inst.setup("fmi3EnterInitializationMode", start, (stop_defined != 0).then_some(stop));
        if st == Status::Ok {
            inst.phase = Initialization;
        }
        st
    };
}

no_type_entry_points! {
    get_in: GET,
    set_in: SET,
    fmi3GetFloat32(values: *mut f32, n: usize) / fmi3SetFloat32(values: *const f32, n: usize) => "Float32";
    fmi3GetInt8(values: *mut i8, n: usize) / fmi3SetInt8(values: *const i8, n: usize) => "Int8";
    fmi3GetUInt8(values: *mut u8, n: usize) / fmi3SetUInt8(values: *const u8, n: usize) => "UInt8";
    fmi3GetInt16(values: *mut i16, n: usize) / fmi3SetInt16(values: *const i16, n: usize) => "Int16";
    fmi3GetUInt16(values: *mut u16, n: usize) / fmi3SetUInt16(values: *const u16, n: usize) => "UInt16";
    fmi3GetUInt32(values: *mut u32, n: usize) / fmi3SetUInt32(values: *const u32, n: usize) => "UInt32";
    fmi3GetInt32(values: *mut i32, n: usize) / fmi3SetInt32(values: *const i32, n: usize) => "Int32";
    fmi3GetUInt64(values: *mut u64, n: usize) / fmi3SetUInt64(values: *const u64, n: usize) => "UInt64";
    fmi3GetString(values: *mut *const c_char, n: usize) / fmi3SetString(values: *const *const c_char, n: usize) => "String";
    fmi3GetBinary(sizes: *mut usize, values: *mut *const u8, n: usize)
        / fmi3SetBinary(sizes: *const usize, values: *const *const u8, n: usize) => "Binary";
}

/// The scalars that the output, state derivative or event indicator `vr` depends on (as
/// its ModelStructure element declares), or an error message when `vr` is none of them.
fn dependencies(inst: &Instance, vr: u32) -> Result<Vec<u32>, String> {
    if let Some(d) = crate::me::derivatives(inst.kind)
        .into_iter()
        .find(|d| d.vr == vr)
    {
        return Ok(d.dependencies);
    }
    if let Some(z) = crate::me::indicators(inst.kind)
        .into_iter()
        .find(|z| z.vr == vr)
    {
        return Ok(z.dependencies);
    }
    let table = inst.table();
    match table.get(vr) {
        Some(v) if v.group.causality == Causality::Output => Ok(table.vrs_of(v.group.out_deps)),
        Some(v) => Err(format!(
            "`{}` (value reference {vr}) is not an output; dependencies are declared for outputs",
            v.name
        )),
        None => Err(format!("unknown value reference {vr}")),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: *mut c_void,
    vr: u32,
    n: *mut usize,
) -> c_int {
    // SAFETY: `c` is NULL or a pointer this library returned from instantiate and the
    // host has not freed; `guard` checks NULL, alignment and the magic before use.
    unsafe {
        guard(c, "fmi3GetNumberOfVariableDependencies", ANY, |inst| {
            if n.is_null() {
                return inst.error("fmi3GetNumberOfVariableDependencies: nDependencies is NULL");
            }
            match dependencies(inst, vr) {
                Ok(d) => {
                    *n = d.len();
                    Status::Ok
                }
                Err(e) => inst.error(&format!("fmi3GetNumberOfVariableDependencies: {e}")),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: *mut c_void,
    dependent: u32,
    element_indices_of_dependent: *mut usize,
    independents: *mut u32,
    element_indices_of_independents: *mut usize,
    kinds: *mut c_int,
    n: usize,
) -> c_int {
    let fname = "fmi3GetVariableDependencies";
    // SAFETY: `c` is NULL or a pointer this library returned from instantiate and the
    // host has not freed; `guard` checks NULL, alignment and the magic before use.
    unsafe {
        guard(c, fname, ANY, |inst| {
            let deps = match dependencies(inst, dependent) {
                Ok(d) => d,
                Err(e) => return inst.error(&format!("{fname}: {e}")),
            };
            if n != deps.len() {
                return inst.error(&format!(
                    "{fname}: nDependencies = {n}, but `{dependent}` has {} (see fmi3GetNumberOfVariableDependencies)",
                    deps.len()
                ));
            }
            // the four host arrays of `n` elements
            macro_rules! out {
                ($what:literal, $p:expr) => {
                    crate::ffi::slice_mut(inst, fname, $what, $p, n)
                };
            }
            let outs = (
                out!("elementIndicesOfDependent", element_indices_of_dependent),
                out!("independents", independents),
                out!(
                    "elementIndicesOfIndependents",
                    element_indices_of_independents
                ),
                out!("dependencyKinds", kinds),
            );
            let (Ok(a), Ok(b), Ok(d), Ok(k)) = outs else {
                return Status::Error;
            };
            for i in 0..n {
                a[i] = 0;
                b[i] = deps[i];
                d[i] = 0;
                // fmi3Dependent: the controller's outputs are discrete functions of the inputs.
                k[i] = 5;
            }
            Status::Ok
        })
    }
}

const NO_DERIVATIVES: &str = "providesDirectionalDerivatives=\"false\" and providesAdjointDerivatives=\"false\": the plant is a black-box RK4 integrator";

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: *mut c_void) -> c_int {
    // SAFETY: `c` is NULL or a pointer this library returned from instantiate and the
    // host has not freed; `guard` checks NULL, alignment and the magic before use.
    unsafe {
        guard(c, "fmi3EnterStepMode", ANY, |inst| {
            inst.error("fmi3EnterStepMode: illegal call sequence: without Event Mode the FMU enters Step Mode at fmi3ExitInitializationMode")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: u8,
    event_handling_needed: *mut u8,
    terminate_simulation: *mut u8,
    early_return: *mut u8,
    last_successful_time: *mut f64,
) -> c_int {
    // SAFETY: `c` is NULL or a pointer this library returned from instantiate and the
    // host has not freed; `guard` checks NULL, alignment and the magic before use.
    // Out-pointers are checked for NULL before they are written.
    unsafe {
        guard(c, "fmi3DoStep", &[Step], |inst| {
            for (p, name) in [
                (event_handling_needed.is_null(), "eventHandlingNeeded"),
                (terminate_simulation.is_null(), "terminateSimulation"),
                (early_return.is_null(), "earlyReturn"),
                (last_successful_time.is_null(), "lastSuccessfulTime"),
            ] {
                if p {
                    return inst.error(&format!("fmi3DoStep: {name} is NULL"));
                }
            }
            let st = inst.do_step(
                "fmi3DoStep",
                current_communication_point,
                communication_step_size,
            );
            *event_handling_needed = 0;
            *early_return = 0;
            *terminate_simulation = u8::from(inst.terminated_early);
            *last_successful_time = inst.time;
            st
        })
    }
}

shared_entry_points! {
    values: fmi3,
    boolean: u8,
    integer: i64,
    byte: u8,
    get_in: GET,
    set_in: SET,
    FreeInstance: fmi3FreeInstance,
    Reset: fmi3Reset,
    Terminate: fmi3Terminate,
    ExitInitializationMode: fmi3ExitInitializationMode,
    SetDebugLogging: fmi3SetDebugLogging,
    GetFloat64: fmi3GetFloat64,
    GetInteger: fmi3GetInt64,
    GetBoolean: fmi3GetBoolean,
    SetFloat64: fmi3SetFloat64,
    SetInteger: fmi3SetInt64,
    SetBoolean: fmi3SetBoolean,
    GetFMUState: fmi3GetFMUState,
    SetFMUState: fmi3SetFMUState,
    FreeFMUState: fmi3FreeFMUState,
    SerializedFMUStateSize: fmi3SerializedFMUStateSize,
    SerializeFMUState: fmi3SerializeFMUState,
    DeserializeFMUState: fmi3DeserializeFMUState,
}

unsupported_entry_points! {
    fmi3GetClock(_vr: *const u32, _nvr: usize, _values: *mut u8) => CLOCKS;
    fmi3SetClock(_vr: *const u32, _nvr: usize, _values: *const u8) => CLOCKS;
    fmi3GetDirectionalDerivative(_unknowns: *const u32, _n_unknowns: usize, _knowns: *const u32, _n_knowns: usize, _seed: *const f64, _n_seed: usize, _sensitivity: *mut f64, _n_sensitivity: usize) => NO_DERIVATIVES;
    fmi3GetAdjointDerivative(_unknowns: *const u32, _n_unknowns: usize, _knowns: *const u32, _n_knowns: usize, _seed: *const f64, _n_seed: usize, _sensitivity: *mut f64, _n_sensitivity: usize) => NO_DERIVATIVES;
    fmi3EnterConfigurationMode() => "the model has no structural parameters";
    fmi3ExitConfigurationMode() => "the model has no structural parameters";
    fmi3GetIntervalDecimal(_vr: *const u32, _nvr: usize, _intervals: *mut f64, _qualifiers: *mut c_int) => CLOCKS;
    fmi3GetIntervalFraction(_vr: *const u32, _nvr: usize, _counters: *mut u64, _resolutions: *mut u64, _qualifiers: *mut c_int) => CLOCKS;
    fmi3GetShiftDecimal(_vr: *const u32, _nvr: usize, _shifts: *mut f64) => CLOCKS;
    fmi3GetShiftFraction(_vr: *const u32, _nvr: usize, _counters: *mut u64, _resolutions: *mut u64) => CLOCKS;
    fmi3SetIntervalDecimal(_vr: *const u32, _nvr: usize, _intervals: *const f64) => CLOCKS;
    fmi3SetIntervalFraction(_vr: *const u32, _nvr: usize, _counters: *const u64, _resolutions: *const u64) => CLOCKS;
    fmi3SetShiftDecimal(_vr: *const u32, _nvr: usize, _shifts: *const f64) => CLOCKS;
    fmi3SetShiftFraction(_vr: *const u32, _nvr: usize, _counters: *const u64, _resolutions: *const u64) => CLOCKS;
    fmi3EvaluateDiscreteStates() => "providesEvaluateDiscreteStates=\"false\"";
    fmi3GetOutputDerivatives(_vr: *const u32, _nvr: usize, _orders: *const i32, _values: *mut f64, _n: usize) => "maxOutputDerivativeOrder=\"0\"";
    fmi3ActivateModelPartition(_clock: u32, _time: f64) => SE;
}

/// Runs `f` on a Model Exchange instance in one of `allowed`; a Co-Simulation instance
/// gets the Co-Simulation reason (`hasEventMode="false"`: no Event Mode, no continuous
/// time) without a phase check.
///
/// # Safety
/// `c` NULL or a live instance of ours.
unsafe fn me_call(
    c: *mut c_void,
    fname: &str,
    allowed: &[Phase],
    f: impl FnOnce(&mut Instance) -> Status,
) -> c_int {
    // SAFETY: `c` is NULL or one of our instances (this function's contract); `guard`
    // checks NULL, alignment and the magic.
    unsafe {
        guard(c, fname, ANY, |inst| {
            if !inst.me {
                return inst.error(&format!(
                    "{fname}: this is a Co-Simulation instance (hasEventMode=\"false\"); \
                     Model Exchange needs fmi3InstantiateModelExchange (uamkit_plant)"
                ));
            }
            if let Err(s) = inst.check(fname, allowed) {
                return s;
            }
            f(inst)
        })
    }
}

/// Writes `v` to a host flag pointer (checked for NULL by the caller).
unsafe fn put<T>(p: *mut T, v: T) {
    // SAFETY: the caller checked `p` for NULL; it is the host's writable out-argument.
    unsafe { *p = v }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: *mut c_void,
    discrete_states_need_update: *mut u8,
    terminate: *mut u8,
    nominals_changed: *mut u8,
    values_changed: *mut u8,
    next_event_time_defined: *mut u8,
    next_event_time: *mut f64,
) -> c_int {
    let fname = "fmi3UpdateDiscreteStates";
    // SAFETY: `c` is NULL or one of our instances; the out-pointers are NULL (reported)
    // or writable, written only after the NULL checks.
    unsafe {
        me_call(c, fname, &[Event], |inst| {
            let flags = [
                discrete_states_need_update,
                terminate,
                nominals_changed,
                values_changed,
                next_event_time_defined,
            ];
            if flags.iter().any(|p| p.is_null()) || next_event_time.is_null() {
                return inst.error(&format!("{fname}: an output argument is NULL"));
            }
            match inst.me_new_discrete_states(fname) {
                Ok(e) => {
                    put(discrete_states_need_update, 0);
                    put(terminate, u8::from(e.terminate));
                    put(nominals_changed, 0);
                    put(values_changed, 0);
                    put(next_event_time_defined, u8::from(e.next_event.is_some()));
                    put(next_event_time, e.next_event.unwrap_or(0.0));
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// The phases in which FMI 3 reads states, derivatives, nominals and indicators.
const ME_GET: &[Phase] = &[Initialization, Event, Continuous, Terminated, Error];

me_entry_points! {
    call: me_call,
    flag: u8,
    get_in: ME_GET,
    EnterEventMode: fmi3EnterEventMode,
    EnterContinuousTimeMode: fmi3EnterContinuousTimeMode,
    CompletedIntegratorStep: fmi3CompletedIntegratorStep,
    SetTime: fmi3SetTime,
    SetContinuousStates: fmi3SetContinuousStates,
    fmi3GetContinuousStates("continuousStates") => me_get_states,
    fmi3GetContinuousStateDerivatives("derivatives") => me_get_derivatives,
    fmi3GetNominalsOfContinuousStates("nominals") => me_get_nominals,
    fmi3GetEventIndicators("eventIndicators") => me_get_event_indicators,
}

/// Generates `fmi3GetNumberOf...`: writes `$n` to the host's counter.
macro_rules! me_count3 {
    ($name:ident, $n:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, n: *mut usize) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `n` is NULL (reported) or
            // writable, written after the NULL check.
            unsafe {
                me_call(c, stringify!($name), ANY, |inst| {
                    if n.is_null() {
                        return inst
                            .error(concat!(stringify!($name), ": the count pointer is NULL"));
                    }
                    put(n, $n);
                    Status::Ok
                })
            }
        }
    };
}

me_count3!(fmi3GetNumberOfContinuousStates, crate::me::NX);
me_count3!(fmi3GetNumberOfEventIndicators, crate::me::NZ);
