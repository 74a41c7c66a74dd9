//! The trivial FMU (`uamkit_trivial`): exact first-order lags, the floor of a host's
//! per-step cost.

use super::{positive, Stop};
use crate::vars::ModelKind;

/// Number of inputs of the trivial model.
pub const TRIVIAL_INPUTS: usize = 4;
/// Number of outputs (= states) of the trivial model.
pub const TRIVIAL_OUTPUTS: usize = 12;

/// Value layout of the trivial model.
#[derive(Debug, Clone, Copy)]
pub struct TrivialLayout {
    u: usize,
    y: usize,
    tau: usize,
}

impl TrivialLayout {
    /// The layout from the trivial table.
    pub fn new() -> Self {
        let t = ModelKind::Trivial.table();
        TrivialLayout {
            u: t.vr("u"),
            y: t.vr("y"),
            tau: t.vr("tau"),
        }
    }
}

impl Default for TrivialLayout {
    fn default() -> Self {
        Self::new()
    }
}

/// The trivial model while stepping: `y[i]` is a first-order lag of
/// `u[(i mod 4)]` (0-based), `dy/dt = (u - y)/tau`, advanced over a step `h` with the
/// inputs held by the exact zero-order-hold solution `y += (u - y)·(1 - e^(-h/tau))`.
/// `1 - e^(-h/tau)` is computed as `-expm1(-h/tau)` (accurate for `h ≪ tau`) and kept
/// for the next step while the step size does not change, so a step costs one
/// comparison and 12 multiply-adds.
#[derive(Debug, Clone)]
pub struct TrivialRun {
    lay: TrivialLayout,
    tau: f64,
    /// The state (= the outputs).
    pub y: [f64; TRIVIAL_OUTPUTS],
    /// The step size of the cached gain (NaN: none yet).
    gain_step: f64,
    /// `1 - exp(-gain_step / tau)`.
    gain: f64,
}

impl TrivialRun {
    /// Builds the model from the parameters in `values` (validating them); `y = 0`.
    pub fn new(values: &[f64]) -> Result<TrivialRun, String> {
        let lay = TrivialLayout::new();
        let tau = positive("tau", values[lay.tau])?;
        Ok(TrivialRun {
            lay,
            tau,
            y: [0.0; TRIVIAL_OUTPUTS],
            gain_step: f64::NAN,
            gain: 0.0,
        })
    }

    /// Writes the outputs into `values`.
    pub fn write_outputs(&self, values: &mut [f64]) {
        let y = self.lay.y;
        values[y..y + TRIVIAL_OUTPUTS].copy_from_slice(&self.y);
    }

    /// One communication step over `step` s with the inputs in `values` held; writes
    /// the outputs. A non-finite input or result leaves the state unchanged (at `t0`).
    pub fn do_step(&mut self, t0: f64, step: f64, values: &mut [f64]) -> Result<(), Stop> {
        let lay = self.lay;
        let mut u = [0.0; TRIVIAL_INPUTS];
        u.copy_from_slice(&values[lay.u..lay.u + TRIVIAL_INPUTS]);
        if let Some(i) = u.iter().position(|x| !x.is_finite()) {
            return Err(Stop {
                t_ok: t0,
                reason: format!("input `u[{}]` is not finite ({})", i + 1, u[i]),
            });
        }
        if step != self.gain_step {
            self.gain = -(-step / self.tau).exp_m1();
            self.gain_step = step;
        }
        let g = self.gain;
        let mut y = self.y;
        for (i, yi) in y.iter_mut().enumerate() {
            let ui = u[i % TRIVIAL_INPUTS];
            *yi += (ui - *yi) * g;
        }
        if let Some(i) = y.iter().position(|x| !x.is_finite()) {
            return Err(Stop {
                t_ok: t0,
                reason: format!(
                    "output `y[{}]` overflowed ({}) in the step from t = {t0} s",
                    i + 1,
                    y[i]
                ),
            });
        }
        self.y = y;
        self.write_outputs(values);
        Ok(())
    }
}
