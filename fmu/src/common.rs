//! Argument handling shared by the FMI 2 and FMI 3 entry points: typed get/set with
//! null, size and type checks, FMU-state functions and the "unsupported" reply.

use std::ffi::{c_int, c_void};

use crate::ffi::{guard, slice, slice_mut};
use crate::instance::{Instance, Phase, Status, ANY};
use crate::vars::Kind;

/// The arguments a typed get or set shares: the instance handle, the call's name, the
/// states it is allowed in, the variables' type and the host's value-reference array
/// (`nvr` long) with the value count (`n_values`; FMI 2 has none: `nvr`).
#[derive(Debug)]
pub struct Access<'a> {
    /// The instance handle from the host.
    pub c: *mut c_void,
    /// The entry point's name (for messages).
    pub fname: &'a str,
    /// The states the call is allowed in.
    pub allowed: &'a [Phase],
    /// The type of every variable addressed.
    pub kind: Kind,
    /// The value-reference array.
    pub vr: *const u32,
    /// Its length.
    pub nvr: usize,
    /// The value array's length (must equal `nvr`: every variable is a scalar).
    pub n_values: usize,
}

impl Access<'_> {
    /// Runs `f` on the instance (under `guard`) with the checked value references; `f`
    /// returns the call's status, `Err` when a check failed (already logged).
    ///
    /// # Safety
    /// FMI contract: `c` NULL or an instance of ours, `vr` NULL or `nvr` readable
    /// value references.
    unsafe fn run(self, f: impl FnOnce(&mut Instance, &[u32]) -> Result<Status, Status>) -> c_int {
        let Access {
            c,
            fname,
            allowed,
            vr,
            nvr,
            n_values,
            ..
        } = self;
        // SAFETY: this function's contract is what `guard` and `slice` need; they check
        // NULL, alignment and the instance magic.
        unsafe {
            guard(c, fname, allowed, |inst| {
                if n_values != nvr {
                    return inst.error(&format!(
                        "{fname}: nValues = {n_values} differs from nValueReferences = {nvr} (every variable is a scalar)"
                    ));
                }
                slice(inst, fname, "the value-reference array", vr, nvr)
                    .and_then(|vrs| f(inst, vrs))
                    .unwrap_or_else(|s| s)
            })
        }
    }
}

/// Reads the values of `a` into the host array `value` (`a.n_values` long).
///
/// # Safety
/// FMI contract: as for [`Access::run`], and `value` NULL or `n_values` writable
/// elements.
pub unsafe fn get_values<T>(a: Access<'_>, value: *mut T, conv: impl Fn(f64) -> T) -> c_int {
    let (fname, kind, nvr) = (a.fname, a.kind, a.nvr);
    // SAFETY: this function's contract; `slice_mut` checks NULL and alignment.
    unsafe {
        a.run(|inst, vrs| {
            let out = slice_mut(inst, fname, "the value array", value, nvr)?;
            let mut tmp = vec![0.0; nvr];
            let st = inst.get(fname, vrs, kind, &mut tmp);
            if st == Status::Ok {
                for (o, x) in out.iter_mut().zip(tmp) {
                    *o = conv(x);
                }
            }
            Ok(st)
        })
    }
}

/// Writes the values of `a` from the host array `value` (`a.n_values` long).
///
/// # Safety
/// As for [`get_values`], `value` readable.
pub unsafe fn set_values<T: Copy>(
    a: Access<'_>,
    value: *const T,
    conv: impl Fn(T) -> f64,
) -> c_int {
    let (fname, kind, nvr) = (a.fname, a.kind, a.nvr);
    // SAFETY: this function's contract; `slice` checks NULL and alignment.
    unsafe {
        a.run(|inst, vrs| {
            let vals = slice(inst, fname, "the value array", value, nvr)?;
            let vals: Vec<f64> = vals.iter().map(|x| conv(*x)).collect();
            Ok(inst.set(fname, vrs, kind, &vals))
        })
    }
}

/// Get or set of a type the model has no variables of: OK for zero variables, else Error.
///
/// # Safety
/// As for [`get_values`].
pub unsafe fn no_such_type(
    c: *mut c_void,
    fname: &str,
    allowed: &[Phase],
    type_name: &str,
    vr: *const u32,
    nvr: usize,
) -> c_int {
    // SAFETY: by this function's contract `categories` is NULL or `n` readable
    // pointers; `slice` checks NULL and alignment.
    unsafe {
        guard(c, fname, allowed, |inst| {
            let vrs = match slice(inst, fname, "the value-reference array", vr, nvr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            match vrs.first() {
                None => Status::Ok,
                Some(v) => inst.error(&format!(
                    "{fname}: this model has no {type_name} variables (value reference {v})"
                )),
            }
        })
    }
}

/// An unsupported function: logs why and returns Error (whatever the state).
///
/// # Safety
/// `c` NULL or an instance of ours.
pub unsafe fn unsupported(c: *mut c_void, fname: &str, why: &str) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            inst.error(&format!("{fname} is not supported: {why}"))
        })
    }
}

/// `GetFMUstate`.
///
/// # Safety
/// `state` NULL or a writable pointer.
pub unsafe fn get_state(c: *mut c_void, fname: &str, state: *mut *mut c_void) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            if state.is_null() {
                return inst.error(&format!("{fname}: the FMUstate pointer is NULL"));
            }
            let existing = *state;
            match inst.save_state(existing) {
                Ok(h) => {
                    *state = h;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// `SetFMUstate`.
///
/// # Safety
/// `c` NULL or an instance of ours.
pub unsafe fn set_state(c: *mut c_void, fname: &str, state: *mut c_void) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            if state.is_null() {
                return inst.error(&format!("{fname}: the FMU state is NULL"));
            }
            let bytes = match inst.state_bytes(fname, state) {
                Ok(b) => b.to_vec(),
                Err(s) => return s,
            };
            match inst.restore(&bytes) {
                Ok(()) => Status::Ok,
                Err(e) => inst.error(&format!("{fname}: {e}")),
            }
        })
    }
}

/// `FreeFMUstate`.
///
/// # Safety
/// `state` NULL or a readable and writable pointer.
pub unsafe fn free_state(c: *mut c_void, fname: &str, state: *mut *mut c_void) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            if state.is_null() {
                return inst.error(&format!("{fname}: the FMUstate pointer is NULL"));
            }
            let st = inst.free_state(fname, *state);
            if st == Status::Ok {
                *state = std::ptr::null_mut();
            }
            st
        })
    }
}

/// `SerializedFMUstateSize`.
///
/// # Safety
/// `size` NULL or writable.
pub unsafe fn state_size(
    c: *mut c_void,
    fname: &str,
    state: *mut c_void,
    size: *mut usize,
) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            if size.is_null() {
                return inst.error(&format!("{fname}: the size pointer is NULL"));
            }
            match inst.state_bytes(fname, state) {
                Ok(b) => {
                    *size = b.len();
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// `SerializeFMUstate`.
///
/// # Safety
/// `buf` NULL or `size` writable bytes.
pub unsafe fn serialize(
    c: *mut c_void,
    fname: &str,
    state: *mut c_void,
    buf: *mut u8,
    size: usize,
) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            let bytes = match inst.state_bytes(fname, state) {
                Ok(b) => b.to_vec(),
                Err(s) => return s,
            };
            if size != bytes.len() {
                return inst.error(&format!(
                    "{fname}: size = {size}, the serialized state has {} bytes",
                    bytes.len()
                ));
            }
            match slice_mut(inst, fname, "the byte array", buf, size) {
                Ok(out) => {
                    out.copy_from_slice(&bytes);
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// `DeSerializeFMUstate`.
///
/// # Safety
/// `bytes` NULL or `size` readable bytes; `state` NULL or writable.
pub unsafe fn deserialize(
    c: *mut c_void,
    fname: &str,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> c_int {
    // SAFETY: this function's contract (`c` NULL or a live instance of ours, every host
    // array NULL or of the given length) is what `guard`, `slice` and `slice_mut` need;
    // they check NULL, alignment and the instance magic, and the out-pointers are
    // checked for NULL before they are written.
    unsafe {
        guard(c, fname, ANY, |inst| {
            if state.is_null() {
                return inst.error(&format!("{fname}: the FMUstate pointer is NULL"));
            }
            let data = match slice(inst, fname, "the byte array", bytes, size) {
                Ok(d) => d.to_vec(),
                Err(s) => return s,
            };
            match inst.import_state(fname, &data) {
                Ok(h) => {
                    *state = h;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// Frees an instance (NULL and foreign pointers are ignored).
///
/// # Safety
/// `c` NULL or an instance of ours, not used afterwards.
pub unsafe fn free_instance(c: *mut c_void) {
    // SAFETY: `c` is NULL or an instantiate result the host has not freed (this
    // function's contract); `instance` checks NULL, alignment and the magic.
    if let Some(inst) = unsafe { crate::ffi::instance(c) } {
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            inst.log(Status::Ok, "freeInstance");
            // SAFETY: the pointer came from Box::into_raw at instantiation.
            let mut b = unsafe { Box::from_raw(inst as *mut Instance) };
            b.invalidate();
            drop(b);
        }));
    }
}
