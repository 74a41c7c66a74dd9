//! The entry points FMI 2 and FMI 3 share, generated for both versions from one
//! definition ([`shared_entry_points!`]), and the "unsupported function" generator
//! ([`unsupported_entry_points!`]). The two versions differ only in names, in the C
//! type of a Boolean (`fmi2Boolean` = `int`, `fmi3Boolean` = `bool`), in the byte type
//! of serialized states (`char` / `uint8_t`), in FMI 3's extra `nValues` argument of
//! get/set and in the states a get is allowed in; everything else is this one body.
//!
//! Every generated function forwards raw host pointers to the helpers of
//! [`crate::common`], which check them ([`crate::ffi`]) before any use. The `unsafe`
//! block in each generated body relies on one invariant, stated at the block: the
//! pointers are the host's, of the types and lengths the FMI header declares for this
//! function; the helpers check NULL, alignment and the instance magic, and treat the
//! lengths as given by the host.

/// Generates one version's instance life-cycle, typed get/set and FMU-state entry
/// points. Each slot on the left is given the version's exported name.
macro_rules! shared_entry_points {
    (
        values: $nv:tt,
        boolean: $bool:ty,
        integer: $int:ty,
        byte: $byte:ty,
        get_in: $get_in:expr,
        set_in: $set_in:expr,
        FreeInstance: $free:ident,
        Reset: $reset:ident,
        Terminate: $terminate:ident,
        ExitInitializationMode: $exit:ident,
        SetDebugLogging: $debug:ident,
        GetFloat64: $get_real:ident,
        GetInteger: $get_int:ident,
        GetBoolean: $get_bool:ident,
        SetFloat64: $set_real:ident,
        SetInteger: $set_int:ident,
        SetBoolean: $set_bool:ident,
        GetFMUState: $get_state:ident,
        SetFMUState: $set_state:ident,
        FreeFMUState: $free_state:ident,
        SerializedFMUStateSize: $state_size:ident,
        SerializeFMUState: $serialize:ident,
        DeserializeFMUState: $deserialize:ident $(,)?
    ) => {
        #[no_mangle]
        pub unsafe extern "C" fn $free(c: *mut c_void) {
            // SAFETY: `c` is NULL or a pointer this library returned from instantiate
            // and the host does not use again; `free_instance` ignores NULL and pointers
            // without our magic.
            unsafe { $crate::common::free_instance(c) }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $debug(
            c: *mut c_void,
            logging_on: $bool,
            n_categories: usize,
            categories: *const *const c_char,
        ) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by `guard`);
            // `categories` is NULL or `n_categories` pointers to C strings, each checked
            // for NULL by `set_debug_logging_call`.
            unsafe {
                $crate::ffi::guard(c, stringify!($debug), $crate::instance::ANY, |inst| {
                    $crate::ffi::set_debug_logging_call(
                        inst,
                        stringify!($debug),
                        logging_on != 0,
                        n_categories,
                        categories,
                    )
                })
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $exit(c: *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by `guard`).
            unsafe {
                $crate::ffi::guard(c, stringify!($exit), &[Phase::Initialization], |inst| {
                    inst.exit_initialization(stringify!($exit))
                })
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $terminate(c: *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by `guard`).
            unsafe {
                $crate::ffi::guard(
                    c,
                    stringify!($terminate),
                    &[
                        Phase::Step,
                        Phase::StepFailed,
                        Phase::Event,
                        Phase::Continuous,
                    ],
                    |inst| {
                        inst.phase = Phase::Terminated;
                        inst.log(Status::Ok, stringify!($terminate));
                        Status::Ok
                    },
                )
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $reset(c: *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by `guard`).
            unsafe {
                $crate::ffi::guard(c, stringify!($reset), $crate::instance::ANY, |inst| {
                    inst.reset()
                })
            }
        }

        shared_entry_points!(@access $nv, $get_real, get_values, mut, $get_in, Real, f64, |x| x);
        shared_entry_points!(@access $nv, $get_int, get_values, mut, $get_in, Integer, $int, |x| x as $int);
        shared_entry_points!(@access $nv, $get_bool, get_values, mut, $get_in, Boolean, $bool, |x| <$bool>::from(x != 0.0));
        shared_entry_points!(@access $nv, $set_real, set_values, const, $set_in, Real, f64, |x| x);
        shared_entry_points!(@access $nv, $set_int, set_values, const, $set_in, Integer, $int, |x| x as f64);
        shared_entry_points!(@access $nv, $set_bool, set_values, const, $set_in, Boolean, $bool, |x| f64::from(u8::from(x != 0)));

        #[no_mangle]
        pub unsafe extern "C" fn $get_state(c: *mut c_void, state: *mut *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `state` is NULL (reported) or
            // a writable pointer holding NULL or a handle this instance made.
            unsafe { $crate::common::get_state(c, stringify!($get_state), state) }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set_state(c: *mut c_void, state: *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `state` is only compared with
            // the instance's own handles, never dereferenced unless it is one of them.
            unsafe { $crate::common::set_state(c, stringify!($set_state), state) }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $free_state(c: *mut c_void, state: *mut *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `state` is NULL (reported) or
            // a readable and writable pointer to a handle.
            unsafe { $crate::common::free_state(c, stringify!($free_state), state) }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $state_size(
            c: *mut c_void,
            state: *mut c_void,
            size: *mut usize,
        ) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `size` is NULL (reported) or
            // writable; `state` is looked up among the instance's handles.
            unsafe { $crate::common::state_size(c, stringify!($state_size), state, size) }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $serialize(
            c: *mut c_void,
            state: *mut c_void,
            bytes: *mut $byte,
            size: usize,
        ) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `bytes` is NULL (reported) or
            // `size` writable bytes (`char` and `uint8_t` have the same layout).
            unsafe {
                $crate::common::serialize(c, stringify!($serialize), state, bytes as *mut u8, size)
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $deserialize(
            c: *mut c_void,
            bytes: *const $byte,
            size: usize,
            state: *mut *mut c_void,
        ) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `bytes` is NULL (reported) or
            // `size` readable bytes; `state` NULL (reported) or writable.
            unsafe {
                $crate::common::deserialize(
                    c,
                    stringify!($deserialize),
                    bytes as *const u8,
                    size,
                    state,
                )
            }
        }
    };
    // A typed get (`get_values`, `*mut`) or set (`set_values`, `*const`): FMI 2 without,
    // FMI 3 with the value count.
    (@access fmi2, $name:ident, $fn:ident, $m:tt, $in:expr, $kind:ident, $t:ty, $conv:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, vr: *const u32, nvr: usize, value: *$m $t) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `vr` and `value` are NULL
            // (reported when `nvr > 0`) or arrays of `nvr` elements (FMI 2 has no
            // separate value count).
            unsafe { shared_entry_points!(@call $fn, $name, $in, $kind, c, vr, nvr, nvr, value, $conv) }
        }
    };
    (@access fmi3, $name:ident, $fn:ident, $m:tt, $in:expr, $kind:ident, $t:ty, $conv:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: *mut c_void,
            vr: *const u32,
            nvr: usize,
            values: *$m $t,
            n_values: usize,
        ) -> c_int {
            // SAFETY: `c` is NULL or one of our instances; `vr` is NULL (reported) or
            // `nvr` elements and `values` NULL or `n_values` elements; `nValues` must
            // equal `nvr` (checked before either array is read).
            unsafe { shared_entry_points!(@call $fn, $name, $in, $kind, c, vr, nvr, n_values, values, $conv) }
        }
    };
    (@call $fn:ident, $name:ident, $in:expr, $kind:ident, $c:ident, $vr:ident, $nvr:ident, $n:ident, $value:ident, $conv:expr) => {
        $crate::common::$fn(
            $crate::common::Access {
                c: $c,
                fname: stringify!($name),
                allowed: $in,
                kind: Kind::$kind,
                vr: $vr,
                nvr: $nvr,
                n_values: $n,
            },
            $value,
            $conv,
        )
    };
}

/// Generates functions that log why they are not supported and return Error, from a
/// list `name(arguments) => reason;`. The first argument, the instance, is implicit.
macro_rules! unsupported_entry_points {
    ($($name:ident($($arg:ident: $t:ty),* $(,)?) => $why:expr;)*) => {
        $(
            #[no_mangle]
            pub unsafe extern "C" fn $name(c: *mut c_void, $($arg: $t),*) -> c_int {
                $(let _ = $arg;)*
                // SAFETY: `c` is NULL or one of our instances (magic-checked by `guard`);
                // no other argument is read.
                unsafe { $crate::common::unsupported(c, stringify!($name), $why) }
            }
        )*
    };
}

/// Generates the Model Exchange entry points that FMI 2 and FMI 3 share but for their
/// names, the flag type (`fmi2Boolean` = `c_int`, `fmi3Boolean` = `u8`) and the guard
/// (`call`: `guard`, or FMI 3's `me_call`, which first refuses a Co-Simulation instance):
/// the mode changes, `CompletedIntegratorStep`, `SetTime`, `SetContinuousStates` and the
/// getters of real arrays (the host's array checked, then filled by the `Instance`
/// method). The bodies are in [`crate::me`].
macro_rules! me_entry_points {
    (
        call: $call:ident,
        flag: $flag:ty,
        get_in: $get_in:expr,
        EnterEventMode: $enter_event:ident,
        EnterContinuousTimeMode: $enter_ct:ident,
        CompletedIntegratorStep: $completed:ident,
        SetTime: $set_time:ident,
        SetContinuousStates: $set_states:ident,
        $($getter:ident($what:literal) => $method:ident,)*
    ) => {
        me_entry_points!(@enter $call, $enter_event, Continuous, Event);
        me_entry_points!(@enter $call, $enter_ct, Event, Continuous);

        #[no_mangle]
        pub unsafe extern "C" fn $completed(
            c: *mut c_void,
            _no_set_fmu_state_prior: $flag,
            enter_event_mode: *mut $flag,
            terminate_simulation: *mut $flag,
        ) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by the guard);
            // the two out-pointers are NULL (reported) or writable, written only after
            // the NULL checks.
            unsafe {
                $call(c, stringify!($completed), &[Phase::Continuous], |inst| {
                    if enter_event_mode.is_null() || terminate_simulation.is_null() {
                        return inst.error(concat!(
                            stringify!($completed),
                            ": enterEventMode or terminateSimulation is NULL"
                        ));
                    }
                    match inst.me_completed_step(stringify!($completed)) {
                        Ok(stop) => {
                            *enter_event_mode = <$flag>::from(false);
                            *terminate_simulation = <$flag>::from(stop);
                            Status::Ok
                        }
                        Err(s) => s,
                    }
                })
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set_time(c: *mut c_void, time: f64) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by the guard).
            unsafe {
                $call(c, stringify!($set_time), &[Phase::Event, Phase::Continuous], |inst| {
                    inst.me_set_time(stringify!($set_time), time)
                })
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set_states(c: *mut c_void, x: *const f64, nx: usize) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by the guard);
            // `x` is NULL (reported when `nx > 0`) or `nx` readable values (`slice`
            // checks NULL and alignment).
            unsafe {
                $call(c, stringify!($set_states), &[Phase::Continuous], |inst| {
                    match $crate::ffi::slice(inst, stringify!($set_states), "x", x, nx) {
                        Ok(x) => inst.me_set_states(stringify!($set_states), x),
                        Err(s) => s,
                    }
                })
            }
        }

        $(
            #[no_mangle]
            pub unsafe extern "C" fn $getter(c: *mut c_void, x: *mut f64, n: usize) -> c_int {
                // SAFETY: `c` is NULL or one of our instances (magic-checked by the
                // guard); `x` is NULL (reported when `n > 0`) or `n` writable values
                // (`slice_mut` checks NULL and alignment).
                unsafe {
                    $call(c, stringify!($getter), $get_in, |inst| {
                        match $crate::ffi::slice_mut(inst, stringify!($getter), $what, x, n) {
                            Ok(x) => inst.$method(stringify!($getter), x),
                            Err(s) => s,
                        }
                    })
                }
            }
        )*
    };
    (@enter $call:ident, $name:ident, $from:ident, $to:ident) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void) -> c_int {
            // SAFETY: `c` is NULL or one of our instances (magic-checked by the guard).
            unsafe {
                $call(c, stringify!($name), &[Phase::$from], |inst| {
                    inst.me_enter(stringify!($name), Phase::$to)
                })
            }
        }
    };
}

/// Generates the get/set pairs of the value types no model has (FMI 2 `String`; FMI 3
/// `Float32`, the small integers, `String`, `Binary`): checked like every get/set, then
/// an Error naming the type (`no_such_type`). After the value-reference array each
/// function takes its own value arguments, never read.
macro_rules! no_type_entry_points {
    (
        get_in: $get_in:expr,
        set_in: $set_in:expr,
        $($get:ident($($ga:ident: $gt:ty),*) / $set:ident($($sa:ident: $st:ty),*) => $name:literal;)*
    ) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $get(c: *mut c_void, vr: *const u32, nvr: usize, $($ga: $gt),*) -> c_int {
            $(let _ = $ga;)*
            // SAFETY: `c` is NULL or a live instance of ours (magic-checked by `guard`);
            // `vr` is NULL (reported when `nvr > 0`) or `nvr` readable value references.
            unsafe { $crate::common::no_such_type(c, stringify!($get), $get_in, $name, vr, nvr) }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set(c: *mut c_void, vr: *const u32, nvr: usize, $($sa: $st),*) -> c_int {
            $(let _ = $sa;)*
            // SAFETY: as for the get.
            unsafe { $crate::common::no_such_type(c, stringify!($set), $set_in, $name, vr, nvr) }
        }
    )*};
}

/// Generates entry points whose whole body runs on the instance under `guard` (the
/// handle checked, the call refused with "illegal call sequence" outside `allowed`):
/// `name(arguments) in allowed => |inst| body;`. A body writes an out-pointer only after
/// checking it for NULL.
macro_rules! guarded_entry_points {
    ($($name:ident($($arg:ident: $t:ty),* $(,)?) in $allowed:expr => |$inst:ident| $body:expr;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, $($arg: $t),*) -> c_int {
            // SAFETY: `c` is NULL or a pointer this library returned from instantiate and
            // the host has not freed; `guard` checks NULL, alignment and the magic before
            // use. Out-pointers are checked for NULL before they are written.
            unsafe { $crate::ffi::guard(c, stringify!($name), $allowed, |$inst| $body) }
        }
    )*};
}

pub(crate) use guarded_entry_points;
pub(crate) use me_entry_points;
pub(crate) use no_type_entry_points;
pub(crate) use shared_entry_points;
pub(crate) use unsupported_entry_points;
