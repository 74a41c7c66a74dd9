//! The multi-rate schedule (SPEC §6): the step sizes of the loop, which ticks run the
//! outer controller, and one controller update with its output checks. The closed loop
//! and the controller FMU both run their controllers through these functions.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::control::{Controller, Measured, OuterCommand};
use crate::math::Vec3;
use crate::trajectory::RefPoint;
use crate::{Error, Result};

/// Step sizes of the multi-rate loop, s.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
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
/// [`RATIO_TOL`](super::RATIO_TOL)), else `None`.
pub fn ratio(x: f64, base: f64) -> Option<usize> {
    let r = x / base;
    let n = r.round();
    ((r - n).abs() < super::RATIO_TOL * n.max(1.0) && (1.0..1e15).contains(&n))
        .then_some(n as usize)
}

/// The largest number of inner steps a run may have.
pub const MAX_INNER_STEPS: f64 = 1e9;

impl Rates {
    /// Checks the step sizes and, with `duration` (s), the run length; errors name the
    /// field (`rates.inner_dt`, …, `duration`), the value and the accepted range.
    pub fn validate(&self, duration: Option<f64>) -> Result<()> {
        crate::checks::note("rates");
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
pub(crate) fn at_time(e: impl Into<Error>, t: f64) -> Error {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use nalgebra::UnitQuaternion;

    fn rates(inner_dt: f64, outer_dt: f64, log_dt: f64) -> Rates {
        Rates {
            inner_dt,
            outer_dt,
            log_dt,
        }
    }

    /// The full message of `r`'s error (which must be one).
    fn msg(r: Result<()>) -> String {
        r.expect_err("expected an error").to_string()
    }

    #[test]
    fn ratio_accepts_positive_integer_multiples_within_the_relative_tolerance() {
        assert_eq!(ratio(0.01, 0.001), Some(10));
        assert_eq!(ratio(1.0, 1.0), Some(1));
        // Relative tolerance 1e-9 × n: 3 ± 2e-9 is 3, 3 ± 4e-9 is not.
        assert_eq!(ratio(3.0 + 2e-9, 1.0), Some(3));
        assert_eq!(ratio(3.0 - 2e-9, 1.0), Some(3));
        assert_eq!(ratio(3.0 + 4e-9, 1.0), None);
        assert_eq!(ratio(3.0 - 4e-9, 1.0), None);
        // Not a multiple, although it rounds to one.
        assert_eq!(ratio(3.4, 1.0), None);
        assert_eq!(ratio(0.0105, 0.001), None);
        // Zero and negative multiples, and multiples of 1e15 and more, are not accepted.
        assert_eq!(ratio(0.0, 1.0), None);
        assert_eq!(ratio(0.2, 1.0), None);
        assert_eq!(ratio(-2.0, 1.0), None);
        assert_eq!(ratio(1e15, 1.0), None);
        assert_eq!(ratio(1e15 - 1.0, 1.0), Some(999_999_999_999_999));
    }

    #[test]
    fn each_step_size_at_and_beyond_its_limit() {
        assert_eq!(rates(0.1, 0.1, 0.1).validate(None), Ok(()));
        let above = f64::from_bits(0.1f64.to_bits() + 1);
        for v in [0.0, -0.001, above, f64::NAN, f64::INFINITY] {
            assert_eq!(
                msg(rates(v, 0.1, 0.1).validate(None)),
                format!("invalid value for `rates.inner_dt`: {v} (expected a step in (0, 0.1] s)")
            );
        }
        assert_eq!(rates(0.001, 0.002, 0.002).validate(None), Ok(()));
        for v in [0.0, -0.002, 0.0015, f64::NAN, f64::INFINITY] {
            assert_eq!(
                msg(rates(0.001, v, 0.002).validate(None)),
                format!(
                    "invalid value for `rates.outer_dt`: {v} (expected a positive integer \
                     multiple of rates.inner_dt = 0.001)"
                )
            );
        }
        for v in [0.0, -0.004, 0.003, f64::NAN, f64::INFINITY] {
            assert_eq!(
                msg(rates(0.001, 0.002, v).validate(None)),
                format!(
                    "invalid value for `rates.log_dt`: {v} (expected a positive integer \
                     multiple of rates.outer_dt = 0.002)"
                )
            );
        }
    }

    #[test]
    fn the_duration_at_and_beyond_its_limits() {
        let r = Rates::default();
        assert_eq!(r.validate(Some(0.01)), Ok(()));
        for d in [0.0, -0.0, -0.01, f64::NAN, f64::INFINITY] {
            assert_eq!(
                msg(r.validate(Some(d))),
                format!("invalid value for `duration`: {d} (expected a finite time > 0 s)")
            );
        }
        assert_eq!(
            msg(r.validate(Some(0.015))),
            "invalid value for `duration`: 0.015 (expected a positive integer multiple of \
             rates.log_dt = 0.01)"
        );
        // Steps of 2^-4 s make the step count exact: 1e9 steps is the limit.
        let r = rates(0.0625, 0.0625, 0.0625);
        assert_eq!(r.validate(Some(0.0625 * 1e9)), Ok(()));
        assert_eq!(
            msg(r.validate(Some(0.0625 * (1e9 + 1.0)))),
            "invalid value for `duration`: 62500000.0625 (expected at most 1e9 inner steps)"
        );
    }

    #[test]
    fn the_schedule_counts_ticks() {
        let r = rates(0.002, 0.01, 0.03);
        let s = Schedule::new(&r, 0.6).unwrap();
        assert_eq!(
            (s.inner_per_outer, s.outer_per_log, s.outer_steps),
            (5, 3, 60)
        );
        assert_eq!(s.outer_time(0), 0.0);
        assert_eq!(s.outer_time(7), 7.0 * 0.01);
        let logged: Vec<usize> = (0..=10).filter(|&k| s.logs(k)).collect();
        assert_eq!(logged, [0, 3, 6, 9]);
        assert_eq!(
            Schedule::new(&r, 0.61).unwrap_err().to_string(),
            "invalid value for `duration`: 0.61 (expected a positive integer multiple of \
             rates.log_dt = 0.03)"
        );
    }

    /// A controller returning fixed outputs or errors.
    struct Fixed {
        cmd: uamkit_control::Result<OuterCommand>,
        torque: uamkit_control::Result<Vec3>,
    }

    impl Controller for Fixed {
        fn name(&self) -> &str {
            "fixed"
        }
        fn reset(&mut self) {}
        fn outer(
            &mut self,
            _: &Measured,
            _: &RefPoint,
            _: f64,
        ) -> uamkit_control::Result<OuterCommand> {
            self.cmd
        }
        fn inner(&mut self, _: &Measured, _: f64) -> uamkit_control::Result<Vec3> {
            self.torque
        }
    }

    #[test]
    fn controller_updates_pass_finite_outputs_and_name_the_time_of_failures() {
        let m = Measured::new(
            1.25,
            Vec3::zeros(),
            Vec3::zeros(),
            UnitQuaternion::identity(),
            Vec3::zeros(),
        );
        let r = RefPoint::fixed(Vec3::zeros(), 0.0);
        let good = OuterCommand {
            thrust: 9.0,
            attitude: Vec3::new(0.1, -0.2, 0.3),
            attitude_rate: Vec3::new(0.0, 1.0, 0.0),
        };
        let mut c = Fixed {
            cmd: Ok(good),
            torque: Ok(Vec3::new(0.5, 0.0, -0.5)),
        };
        assert_eq!(outer_update(&mut c, &m, &r, 0.01), Ok(good));
        assert_eq!(
            inner_update(&mut c, &m, 0.001),
            Ok(Vec3::new(0.5, 0.0, -0.5))
        );
        // Each non-finite part of a command is an error at the update's time.
        for bad in [
            OuterCommand {
                thrust: f64::NAN,
                ..good
            },
            OuterCommand {
                attitude: Vec3::new(0.0, f64::INFINITY, 0.0),
                ..good
            },
            OuterCommand {
                attitude_rate: Vec3::new(0.0, 0.0, f64::NAN),
                ..good
            },
        ] {
            c.cmd = Ok(bad);
            match outer_update(&mut c, &m, &r, 0.01) {
                Err(Error::Controller { t, message }) => {
                    assert_eq!(t, 1.25);
                    assert!(message.starts_with("non-finite outer command"), "{message}");
                }
                other => panic!("{other:?}"),
            }
        }
        c.torque = Ok(Vec3::new(0.0, f64::NAN, 0.0));
        assert_eq!(
            inner_update(&mut c, &m, 0.001).unwrap_err().to_string(),
            "controller error at t = 1.2500 s: non-finite torque [[0.0, NaN, 0.0]]"
        );
        // A controller's own runtime error (t = NaN from the control crate) takes the time;
        // other errors pass unchanged.
        c.cmd = Err(uamkit_control::Error::External);
        let e = outer_update(&mut c, &m, &r, 0.01).unwrap_err();
        assert!(
            matches!(e, Error::Controller { t, .. } if t == 1.25),
            "{e:?}"
        );
        c.torque = Err(uamkit_control::Error::External);
        let e = inner_update(&mut c, &m, 0.001).unwrap_err();
        assert!(
            matches!(e, Error::Controller { t, .. } if t == 1.25),
            "{e:?}"
        );
        c.torque = Err(uamkit_control::Error::invalid_gain("k", None, -1.0, "> 0"));
        assert_eq!(
            inner_update(&mut c, &m, 0.001),
            Err(Error::invalid("controller.k", -1.0, "> 0"))
        );
    }
}
