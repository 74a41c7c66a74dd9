//! The multi-rate schedule (SPEC §6): the step sizes of the loop, which ticks run the
//! outer controller, and one controller update with its output checks. The closed loop
//! and the controller FMU both run their controllers through these functions.

#[cfg(feature = "scenario")]
use serde::{Deserialize, Serialize};

use crate::control::{Controller, Measured, OuterCommand};
use crate::math::Vec3;
use crate::trajectory::RefPoint;
use crate::{Error, Result};

/// Step sizes of the multi-rate loop, s.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "scenario", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "scenario", serde(default, deny_unknown_fields))]
pub struct Rates {
    /// Plant and inner (attitude) controller step, s.
    pub inner_dt: f64,
    /// Outer (position) controller period, s; an integer multiple of `inner_dt`.
    pub outer_dt: f64,
    /// Logging period, s; an integer multiple of `outer_dt`.
    pub log_dt: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            inner_dt: 0.001,
            outer_dt: 0.01,
            log_dt: 0.01,
        }
    }
}

/// `x / base` when `x` is a positive integer multiple of `base` (relative tolerance
/// [`RATIO_TOL`](super::clock::RATIO_TOL)), else `None`.
pub fn ratio(x: f64, base: f64) -> Option<usize> {
    let r = x / base;
    let n = r.round();
    ((r - n).abs() < super::clock::RATIO_TOL * n.max(1.0) && (1.0..1e15).contains(&n))
        .then_some(n as usize)
}

/// The largest number of inner steps a run may have.
pub const MAX_INNER_STEPS: f64 = 1e9;

impl Rates {
    /// Checks the step sizes and, with `duration` (s), the run length; errors name the
    /// field (`rates.inner_dt`, …, `duration`), the value and the accepted range.
    pub fn validate(&self, duration: Option<f64>) -> Result<()> {
        let r = self;
        if !(r.inner_dt.is_finite() && r.inner_dt > 0.0 && r.inner_dt <= 0.1) {
            return Err(Error::invalid(
                "rates.inner_dt",
                r.inner_dt,
                "a step in (0, 0.1] s",
            ));
        }
        if !(r.outer_dt.is_finite() && r.outer_dt > 0.0) || ratio(r.outer_dt, r.inner_dt).is_none()
        {
            return Err(Error::invalid(
                "rates.outer_dt",
                r.outer_dt,
                format!(
                    "a positive integer multiple of rates.inner_dt = {}",
                    r.inner_dt
                ),
            ));
        }
        if !(r.log_dt.is_finite() && r.log_dt > 0.0) || ratio(r.log_dt, r.outer_dt).is_none() {
            return Err(Error::invalid(
                "rates.log_dt",
                r.log_dt,
                format!(
                    "a positive integer multiple of rates.outer_dt = {}",
                    r.outer_dt
                ),
            ));
        }
        let Some(duration) = duration else {
            return Ok(());
        };
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::invalid("duration", duration, "a finite time > 0 s"));
        }
        if ratio(duration, r.log_dt).is_none() {
            return Err(Error::invalid(
                "duration",
                duration,
                format!("a positive integer multiple of rates.log_dt = {}", r.log_dt),
            ));
        }
        if duration / r.inner_dt > MAX_INNER_STEPS {
            return Err(Error::invalid(
                "duration",
                duration,
                "at most 1e9 inner steps",
            ));
        }
        Ok(())
    }
}

/// The validated tick counts of a run: outer index `k` at `t_k = k·outer_dt`, inner
/// steps `j = 0 … inner_per_outer-1` inside each outer period, a log row every
/// `outer_per_log` outer ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// The step sizes.
    pub rates: Rates,
    /// Inner steps per outer period.
    pub inner_per_outer: usize,
    /// Outer periods per log row.
    pub outer_per_log: usize,
    /// Outer periods in the run.
    pub outer_steps: usize,
}

impl Schedule {
    /// The schedule of a run of `duration` s (validates the rates).
    pub fn new(rates: &Rates, duration: f64) -> Result<Self> {
        rates.validate(Some(duration))?;
        let n = |x, b| ratio(x, b).unwrap_or(1);
        Ok(Schedule {
            rates: *rates,
            inner_per_outer: n(rates.outer_dt, rates.inner_dt),
            outer_per_log: n(rates.log_dt, rates.outer_dt),
            outer_steps: n(duration, rates.outer_dt),
        })
    }

    /// Time of outer tick `k`, s (before snapping to events).
    pub fn outer_time(&self, k: usize) -> f64 {
        k as f64 * self.rates.outer_dt
    }

    /// Whether outer tick `k` writes a log row.
    pub fn logs(&self, k: usize) -> bool {
        k % self.outer_per_log == 0
    }
}

/// Error of a controller at time `t` (s): a controller error takes the time.
fn at_time(e: impl Into<Error>, t: f64) -> Error {
    match e.into() {
        Error::Controller { message, .. } => Error::Controller { t, message },
        other => other,
    }
}

/// One outer (position) update at `m.t` with the period `dt` (s); a non-finite command is
/// an error naming the time.
pub fn outer_update(
    ctrl: &mut dyn Controller,
    m: &Measured,
    reference: &RefPoint,
    dt: f64,
) -> Result<OuterCommand> {
    let cmd = ctrl.outer(m, reference, dt).map_err(|e| at_time(e, m.t))?;
    if !cmd.thrust.is_finite()
        || !cmd.attitude.iter().all(|a| a.is_finite())
        || !cmd.attitude_rate.iter().all(|a| a.is_finite())
    {
        return Err(Error::Controller {
            t: m.t,
            message: format!(
                "non-finite outer command: thrust {}, attitude {:?}",
                cmd.thrust, cmd.attitude
            ),
        });
    }
    Ok(cmd)
}

/// One inner (attitude) update at `m.t` with the step `dt` (s); non-finite torques are an
/// error naming the time.
pub fn inner_update(ctrl: &mut dyn Controller, m: &Measured, dt: f64) -> Result<Vec3> {
    let torque = ctrl.inner(m, dt).map_err(|e| at_time(e, m.t))?;
    if !torque.iter().all(|v| v.is_finite()) {
        return Err(Error::Controller {
            t: m.t,
            message: format!("non-finite torque {torque:?}"),
        });
    }
    Ok(torque)
}
