//! Host pointers: the only place raw pointers from the host are turned into Rust
//! references. Every function checks what can be checked (NULL, alignment, a sanity
//! bound on lengths, the instance magic) and documents what it must take on trust (the
//! lengths the host passes, that a non-NULL instance pointer is not freed).

use std::ffi::{c_char, c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::instance::{Instance, Phase, Status, MAX_NVR};

/// The instance behind a host pointer, or None for NULL or a pointer that is not one of
/// ours (magic check; the host must not pass freed or foreign pointers).
///
/// # Safety
/// `ptr` must be NULL or a pointer returned by an instantiate function and not freed.
pub unsafe fn instance<'a>(ptr: *mut c_void) -> Option<&'a mut Instance> {
    if ptr.is_null() || (ptr as usize) % std::mem::align_of::<Instance>() != 0 {
        return None;
    }
    let p = ptr as *mut Instance;
    // SAFETY: `p` is non-NULL and aligned for `Instance`, and by the caller's contract
    // it came from `Box::into_raw` at instantiation and was not freed, so it points to
    // a live `Instance`; the magic check catches pointers of the wrong kind (e.g. an FMU
    // state passed as an instance) and instances already freed while their memory
    // was not yet reused.
    unsafe {
        if !(*p).is_live() {
            return None;
        }
        Some(&mut *p)
    }
}

/// Runs `f` on the instance behind `ptr` with panics caught: a panic is logged, the
/// instance goes to state Error and the call returns Error. NULL or foreign pointers
/// return Error.
///
/// # Safety
/// As for [`instance`].
pub unsafe fn guard(
    ptr: *mut c_void,
    fname: &str,
    allowed: &[Phase],
    f: impl FnOnce(&mut Instance) -> Status,
) -> c_int {
    // SAFETY: `ptr` is NULL or an instantiate result not yet freed (this function's
    // contract); `instance` checks NULL, alignment and the magic.
    let Some(inst) = (unsafe { instance(ptr) }) else {
        return Status::Error.code();
    };
    let raw: *mut Instance = inst;
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `raw` is the live instance just checked; `inst` above is not used
        // again, so this is the only reference while the closure runs (the FMI
        // standard forbids concurrent calls on one instance).
        let inst = unsafe { &mut *raw };
        if let Err(s) = inst.check(fname, allowed) {
            return s;
        }
        f(inst)
    }));
    match result {
        Ok(s) => s.code(),
        Err(payload) => {
            // SAFETY: the closure and its reference were dropped by the unwind, so this
            // is again the only reference to the live instance.
            let inst = unsafe { &mut *raw };
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            inst.phase = Phase::Error;
            inst.log(
                Status::Error,
                &format!("{fname}: internal error, the instance is now unusable (reset or free it): {what}"),
            );
            Status::Error.code()
        }
    }
}

/// Reads a C string argument (None for NULL or invalid UTF-8).
///
/// # Safety
/// `p` must be NULL or a NUL-terminated string.
pub unsafe fn c_str(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: `p` is non-NULL and by this function's contract points to a
    // NUL-terminated string that lives for the call.
    unsafe { std::ffi::CStr::from_ptr(p) }
        .to_str()
        .ok()
        .map(|s| s.to_string())
}

/// The checks every host array gets before it becomes a slice: NULL (for `n > 0`),
/// the length bound [`MAX_NVR`] and alignment for `T`. `Ok(false)` for an empty array.
fn check_array<T>(
    inst: &Instance,
    fname: &str,
    what: &str,
    p: *const T,
    n: usize,
) -> Result<bool, Status> {
    if n == 0 {
        return Ok(false);
    }
    if p.is_null() {
        return Err(inst.error(&format!("{fname}: {what} is NULL")));
    }
    if n > MAX_NVR {
        return Err(inst.error(&format!(
            "{fname}: {n} elements is more than the {MAX_NVR} accepted"
        )));
    }
    if (p as usize) % std::mem::align_of::<T>() != 0 {
        return Err(inst.error(&format!("{fname}: {what} is misaligned")));
    }
    Ok(true)
}

/// A host array as a slice, with null and size checks (`n == 0` gives an empty slice
/// whatever the pointer).
///
/// # Safety
/// For `n > 0`, `p` must point to `n` readable elements.
pub unsafe fn slice<'a, T>(
    inst: &Instance,
    fname: &str,
    what: &str,
    p: *const T,
    n: usize,
) -> Result<&'a [T], Status> {
    if !check_array(inst, fname, what, p, n)? {
        return Ok(&[]);
    }
    // SAFETY: `p` is non-NULL and aligned (checked above), `0 < n <= MAX_NVR`, and by
    // this function's contract `p` has `n` readable elements that the host does not
    // change during the call.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A host output array as a mutable slice, with the same checks as [`slice`].
///
/// # Safety
/// For `n > 0`, `p` must point to `n` writable elements.
pub unsafe fn slice_mut<'a, T>(
    inst: &Instance,
    fname: &str,
    what: &str,
    p: *mut T,
    n: usize,
) -> Result<&'a mut [T], Status> {
    if !check_array(inst, fname, what, p.cast_const(), n)? {
        return Ok(&mut []);
    }
    // SAFETY: `p` is non-NULL and aligned (checked above), `0 < n <= MAX_NVR`, and by
    // this function's contract `p` has `n` writable elements not aliased by any other
    // argument during the call.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The body of `fmi2SetDebugLogging` / `fmi3SetDebugLogging`: reads the category
/// names, then switches logging.
///
/// # Safety
/// For `n > 0`, `categories` must point to `n` pointers, each NULL or a C string.
pub unsafe fn set_debug_logging_call(
    inst: &mut Instance,
    fname: &str,
    on: bool,
    n: usize,
    categories: *const *const c_char,
) -> Status {
    // SAFETY: by this function's contract `categories` is NULL or `n` readable
    // pointers; `slice` checks NULL and alignment.
    let cats = match unsafe { slice(inst, fname, "categories", categories, n) } {
        Ok(c) => c,
        Err(s) => return s,
    };
    let mut names = Vec::with_capacity(cats.len());
    for p in cats {
        // SAFETY: each entry is NULL or a C string (caller's contract).
        match unsafe { c_str(*p) } {
            Some(s) => names.push(s),
            None => return inst.error(&format!("{fname}: a category is NULL or not UTF-8")),
        }
    }
    inst.set_debug_logging(on, &names)
}
