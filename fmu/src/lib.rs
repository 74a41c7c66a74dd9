//! # uamkit-fmu
//!
//! The uamkit plant and controllers as FMI 2.0 and FMI 3.0 Co-Simulation FMUs: one
//! `cdylib` (`libuamkit_fmu.so`) exports every function of `fmi2Functions.h` and of
//! `fmi3Functions.h`; the plant also offers Model Exchange ([`me`]). The same
//! binary serves every model — the plant
//! (`uamkit_plant`), the controllers (`uamkit_controller`) and a trivial first-order
//! model (`uamkit_trivial`, the benchmark's reference for the per-step host overhead)
//! — selected by the GUID / instantiation token given at instantiation; the packaging
//! copies it under each model identifier.
//!
//! Design:
//! - [`vars`]: one `const` variable table per model drives everything: value
//!   references, get/set dispatch, the model's value layout, `modelDescription.xml`
//!   ([`describe`]) and the token (a hash of the table).
//! - [`instance`]: the state machine ("illegal call sequence" is logged and returned as
//!   Error), the copied host logger (`%` escaped for printf-style FMI 2 loggers), the
//!   value array and FMU-state snapshots; every entry point runs under `catch_unwind`.
//! - [`model`]: one file per model, each a thin shell over the core: `model/plant.rs`
//!   (the core's `Stepper` over the core's `SubSteps` grid, early termination on
//!   divergence; the torque-actuated arm of SPEC §11), `model/controller.rs` (the core's
//!   controllers and arm controllers on the core's `Ticks` grid), `model/arm.rs` (the
//!   arm both describe) and `model/trivial.rs` (exact first-order lags).
//! - [`snapshot`]: the versioned serialized FMU-state format.
//! - [`ffi`]: the only place host pointers become references (NULL, alignment, length
//!   and magic checks; each `unsafe` block states the invariant it relies on).
//! - [`fmi2`], [`fmi3`]: the C entry points. Those the versions share (life cycle,
//!   typed get/set, FMU state) are generated for both from one definition, the
//!   `shared_entry_points!` macro of `entry.rs`; the unsupported ones from a
//!   `name(arguments) => reason` list (`unsupported_entry_points!`).
//!
//! Besides the FMI functions, the library exports [`uamkit_fmu_describe`], which the
//! Python packaging calls to write `modelDescription.xml` and `documentation/index.html`
//! from the very binary it ships.

pub mod common;
pub mod describe;
mod entry;
pub mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod me;
pub mod model;
pub mod snapshot;
pub mod vars;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_arm;
#[cfg(test)]
mod tests_me;

use std::ffi::{c_char, c_int};

use vars::ModelKind;

/// The model called `name` (`plant`, `controller` or `trivial`; the model identifiers
/// are accepted too).
pub fn model_by_name(name: &str) -> Option<ModelKind> {
    ModelKind::ALL
        .into_iter()
        .find(|k| k.name() == name || k.model_identifier() == name)
}

/// The text of a generated file: `what` 0 = `modelDescription.xml`, 1 =
/// `documentation/index.html`, 2 = the Markdown variable table.
pub fn describe_text(what: i32, fmi_version: u32, model: &str) -> Option<String> {
    let kind = model_by_name(model)?;
    match what {
        0 => describe::model_description(fmi_version, kind),
        1 if matches!(fmi_version, 2 | 3) => Some(describe::documentation_html(fmi_version, kind)),
        2 => Some(describe::markdown_table(kind)),
        _ => None,
    }
}

/// Writes a generated file (see [`describe_text`]) as a NUL-terminated string into
/// `buf` (`len` bytes) and returns the size it needs including the NUL; 0 for
/// unknown arguments. With `buf` NULL or too small nothing is written.
///
/// # Safety
/// `model` NULL or a C string; `buf` NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn uamkit_fmu_describe(
    what: c_int,
    fmi_version: c_int,
    model: *const c_char,
    buf: *mut c_char,
    len: usize,
) -> usize {
    std::panic::catch_unwind(|| {
        // SAFETY: `model` is NULL or a NUL-terminated string (this function's contract);
        // `c_str` copies it.
        let Some(model) = (unsafe { ffi::c_str(model) }) else {
            return 0;
        };
        let Some(text) = describe_text(what, fmi_version.max(0) as u32, &model) else {
            return 0;
        };
        let need = text.len() + 1;
        if !buf.is_null() && len >= need {
            // SAFETY: `buf` has `len >= need` writable bytes.
            unsafe {
                std::ptr::copy_nonoverlapping(text.as_ptr(), buf as *mut u8, text.len());
                *buf.add(text.len()) = 0;
            }
        }
        need
    })
    .unwrap_or(0)
}
