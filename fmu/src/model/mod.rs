//! The models behind the FMI functions, one file each, every one a thin shell over the
//! core: [`plant`] (the core's [`uamkit_core::sim::Stepper`] over the sub-step grid of a
//! communication step, the torque-actuated arm of SPEC §11 included), [`controller`] (the
//! core's controllers and arm controllers on the core's tick grid,
//! [`uamkit_core::sim::Ticks`]), [`arm`] (the arm both describe with the same
//! parameters), [`trivial`] (exact first-order lags, the per-step cost floor) and
//! [`reference`] (the core's trajectories evaluated at the FMU's time). Each
//! reads its parameters and inputs from, and writes its outputs to, the
//! instance's value array laid out by [`crate::vars`].

pub mod arm;
#[macro_use]
mod kind_enum;
pub mod controller;
pub mod plant;
pub mod reference;
pub mod trivial;

pub use controller::{Ctrl, CtrlCore, CtrlLayout, CtrlRun, CTRL_OUTPUTS};
pub use plant::{PlantLayout, PlantRun};
pub use reference::{ReferenceLayout, ReferenceRun};
pub use trivial::{TrivialLayout, TrivialRun, TRIVIAL_INPUTS, TRIVIAL_OUTPUTS};

use uamkit_core::math::Vec3;

/// Why a step stopped early: the last good time and the reason (logged).
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Time up to which the step succeeded, s.
    pub t_ok: f64,
    /// Human-readable reason.
    pub reason: String,
}

pub(crate) fn v3(values: &[f64], at: usize) -> Vec3 {
    Vec3::new(values[at], values[at + 1], values[at + 2])
}

pub(crate) fn a3(values: &[f64], at: usize) -> [f64; 3] {
    [values[at], values[at + 1], values[at + 2]]
}

pub(crate) fn put3(values: &mut [f64], at: usize, v: &Vec3) {
    values[at..at + 3].copy_from_slice(v.as_slice());
}

pub(crate) fn positive(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "invalid value for `{name}`: {v} (expected a finite number > 0)"
        ))
    }
}

pub(crate) fn finite(name: &str, v: &[f64]) -> Result<(), String> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(format!(
                "invalid value for `{name}[{}]`: {x} (expected a finite number)",
                i + 1
            ));
        }
    }
    Ok(())
}

/// The FMU variable name of a state component as the core names it (`omega[0]` is
/// `omega[1]`; the core names quaternion parts `q[w|x|y|z]`, the FMU `q[1..4]`).
pub fn fmu_state_name(core: &str) -> String {
    let Some((base, rest)) = core.split_once('[') else {
        return core.to_string();
    };
    let idx = rest.trim_end_matches(']');
    let n = match (base, idx) {
        ("q", "w") => 1,
        ("q", "x") => 2,
        ("q", "y") => 3,
        ("q", "z") => 4,
        (_, i) => match i.parse::<usize>() {
            Ok(i) => i + 1,
            Err(_) => return core.to_string(),
        },
    };
    format!("{base}[{n}]")
}
