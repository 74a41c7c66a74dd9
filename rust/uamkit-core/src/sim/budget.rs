//! What a run may allocate, bounded before it starts.
//!
//! The log is allocated up front (one row per `log_dt`, plus one inner record per inner
//! step with `SimOptions::record_inputs`). A long run at a fine step can ask for tens of
//! GB, and a failed allocation aborts the process. [`LogBudget::of`] estimates the bytes
//! from the schedule, the joint count of a torque-actuated arm (its per-joint columns,
//! SPEC §11, are `n` wide) and the one column table [`COLUMNS`] (so it stays right when
//! columns are added); [`LogBudget::check`] compares them with the limit ([`limit`]: the
//! environment variable [`LIMIT_ENV`] in bytes, else [`DEFAULT_LIMIT`] = 4 GiB) and
//! returns [`Error::Invalid`] on `duration`, naming the duration, the rates and the size.
//!
//! ```
//! use uamkit_core::sim::{budget::LogBudget, Rates, Schedule};
//! let s = Schedule::new(&Rates::default(), 50.0).unwrap();
//! let b = LogBudget::of(&s, false, 0);
//! assert_eq!(b.rows, 5001);
//! assert!(LogBudget::of(&s, false, 6).bytes > b.bytes);
//! assert!(b.check(1 << 30).is_ok());
//! let long = Schedule::new(&Rates::default(), 1e6).unwrap();
//! let e = LogBudget::of(&long, false, 0).check(1 << 30).unwrap_err().to_string();
//! assert!(e.starts_with("invalid value for `duration`: 1000000 (expected a run"), "{e}");
//! ```

use super::log::COLUMNS;
use crate::clock::schedule::Schedule;
use crate::{Error, Result};

/// The default limit of a run's log, bytes (4 GiB).
pub const DEFAULT_LIMIT: u64 = 4 << 30;
/// The environment variable that overrides [`DEFAULT_LIMIT`]: a positive integer number
/// of bytes.
pub const LIMIT_ENV: &str = "UAMKIT_MAX_LOG_BYTES";
/// `f64` values per inner record: time, `[f, τx, τy, τz]`, the saturation flag.
const INNER_WIDTH: u64 = 6;

/// The bytes one log row takes with `joints` joints (0: a prescribed arm): the total
/// width of [`COLUMNS`] (a per-joint column `joints` wide, [`super::Column::width_for`]) × 8.
pub fn row_bytes(joints: usize) -> u64 {
    COLUMNS
        .iter()
        .map(|c| c.width_for(joints) as u64)
        .sum::<u64>()
        * 8
}

/// The limit in bytes: [`LIMIT_ENV`] if set, else [`DEFAULT_LIMIT`]. A value that is not
/// a positive integer is an error naming the variable.
pub fn limit() -> Result<u64> {
    match std::env::var(LIMIT_ENV) {
        Err(_) => Ok(DEFAULT_LIMIT),
        Ok(text) => match text.trim().parse::<u64>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(Error::invalid(
                LIMIT_ENV,
                format!("{text:?}"),
                "a positive integer number of bytes",
            )),
        },
    }
}

/// The estimated allocation of a run's log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogBudget {
    /// Log rows (one per `log_dt`, both ends included).
    pub rows: u64,
    /// Inner-rate records (0 unless inputs are recorded).
    pub inner: u64,
    /// Total bytes of the log's columns.
    pub bytes: u64,
    /// Joints of a torque-actuated arm (0: prescribed), the width of a per-joint column.
    pub joints: usize,
    /// Duration of the run, s (for the message).
    duration: f64,
    /// The step sizes (for the message).
    schedule: Schedule,
}

/// `n` bytes in GiB/MiB/KiB words.
fn size_words(n: u64) -> String {
    let x = n as f64;
    if x >= (1u64 << 30) as f64 {
        format!("{:.3} GiB", x / (1u64 << 30) as f64)
    } else if x >= (1u64 << 20) as f64 {
        format!("{:.3} MiB", x / (1u64 << 20) as f64)
    } else {
        format!("{n} B")
    }
}

impl LogBudget {
    /// The estimate for `schedule`, with the inner record when `record_inputs`, for an
    /// arm of `joints` torque-actuated joints (0: prescribed, no per-joint columns).
    pub fn of(schedule: &Schedule, record_inputs: bool, joints: usize) -> Self {
        let outer = schedule.outer_steps as u64;
        let rows = outer / schedule.outer_per_log as u64 + 1;
        let inner = if record_inputs {
            outer.saturating_mul(schedule.inner_per_outer as u64)
        } else {
            0
        };
        let bytes = rows
            .saturating_mul(row_bytes(joints))
            .saturating_add(inner.saturating_mul(INNER_WIDTH * 8));
        LogBudget {
            rows,
            inner,
            bytes,
            joints,
            duration: schedule.outer_steps as f64 * schedule.rates.outer_dt,
            schedule: *schedule,
        }
    }

    /// `Ok` if the log fits in `limit` bytes, else [`Error::Invalid`] on `duration`
    /// naming the duration, the rates, the rows and the estimated size.
    pub fn check(&self, limit: u64) -> Result<()> {
        if self.bytes <= limit {
            return Ok(());
        }
        let r = &self.schedule.rates;
        let inner = if self.inner > 0 {
            format!(
                " + {} inner records at rates.inner_dt = {} s × {} B",
                self.inner,
                r.inner_dt,
                INNER_WIDTH * 8
            )
        } else {
            String::new()
        };
        Err(Error::invalid(
            "duration",
            self.duration,
            format!(
                "a run whose log fits in {} (set {LIMIT_ENV} in bytes to raise it): \
                 {} rows at rates.log_dt = {} s × {} B{inner} = {}; shorten the run or \
                 raise rates.log_dt",
                size_words(limit),
                self.rows,
                r.log_dt,
                row_bytes(self.joints),
                size_words(self.bytes),
            ),
        ))
    }
}

/// Checks the log of a run with `schedule` and `joints` torque-actuated joints against
/// [`limit`] (see the module docs).
pub fn check(schedule: &Schedule, record_inputs: bool, joints: usize) -> Result<()> {
    LogBudget::of(schedule, record_inputs, joints).check(limit()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Log, Rates};

    #[test]
    fn row_bytes_is_what_a_recorded_row_takes() {
        // Independent path: run 0.05 s and count the f64s per row the log holds.
        let mut sc = crate::scenario::Scenario::builtin("hover").unwrap();
        sc.duration = 0.05;
        let log = crate::sim::simulate(&sc).unwrap();
        assert_eq!(log.len(), 6);
        let values: usize = log.columns().iter().map(|(_, _, d)| d.len()).sum();
        assert_eq!(row_bytes(0) * 6, values as u64 * 8);
    }

    #[test]
    fn estimate_counts_rows_and_inner_records() {
        let s = Schedule::new(&Rates::default(), 2.0).unwrap();
        let b = LogBudget::of(&s, true, 0);
        assert_eq!((b.rows, b.inner), (201, 2000));
        assert_eq!(b.bytes, 201 * row_bytes(0) + 2000 * 48);
        assert!(b.check(b.bytes).is_ok());
        let e = b.check(b.bytes - 1).unwrap_err();
        let Error::Invalid {
            field,
            value,
            expected,
        } = e
        else {
            panic!("expected Invalid, got {e:?}")
        };
        assert_eq!((field.as_str(), value.as_str()), ("duration", "2"));
        assert!(
            expected.contains("201 rows at rates.log_dt = 0.01 s")
                && expected.contains("+ 2000 inner records at rates.inner_dt = 0.001 s")
                && expected.contains(LIMIT_ENV),
            "{expected}"
        );
    }

    #[test]
    fn sizes_in_words_at_each_unit_boundary() {
        assert_eq!(size_words(0), "0 B");
        assert_eq!(size_words((1 << 20) - 1), "1048575 B");
        assert_eq!(size_words(1 << 20), "1.000 MiB");
        assert_eq!(size_words(3 << 19), "1.500 MiB");
        assert_eq!(size_words((1 << 30) - (1 << 20)), "1023.000 MiB");
        assert_eq!(size_words(1 << 30), "1.000 GiB");
        assert_eq!(size_words(5 << 29), "2.500 GiB");
    }

    #[test]
    fn the_estimate_is_what_a_run_writes_and_the_message_is_exact() {
        // Independent path: a run with a log row every 3 outer periods and the inputs
        // recorded holds exactly the rows and inner records the estimate counts.
        let mut sc = crate::scenario::Scenario::builtin("hover").unwrap();
        sc.rates = Rates {
            inner_dt: 0.002,
            outer_dt: 0.01,
            log_dt: 0.03,
        };
        sc.duration = 0.12;
        let s = sc.schedule().unwrap();
        let b = LogBudget::of(&s, true, 0);
        assert_eq!((b.rows, b.inner), (5, 60));
        let opts = crate::sim::SimOptions {
            record_inputs: true,
            ..Default::default()
        };
        let log = crate::sim::simulate_opts(&sc, &opts).unwrap();
        assert_eq!(log.len() as u64, b.rows);
        assert_eq!(log.inner_t.len() as u64, b.inner);
        assert_eq!(b.bytes, 5 * row_bytes(0) + 60 * 48);
        assert_eq!(LogBudget::of(&s, false, 0).bytes, 5 * row_bytes(0));
        assert_eq!(LogBudget::of(&s, false, 0).inner, 0);
        // At the limit it fits; one byte less is the error, word for word.
        assert_eq!(b.check(b.bytes), Ok(()));
        assert_eq!(
            b.check(b.bytes - 1).unwrap_err().to_string(),
            format!(
                "invalid value for `duration`: 0.12 (expected a run whose log fits in {} B \
                 (set UAMKIT_MAX_LOG_BYTES in bytes to raise it): 5 rows at rates.log_dt = \
                 0.03 s × {} B + 60 inner records at rates.inner_dt = 0.002 s × 48 B = {} B; \
                 shorten the run or raise rates.log_dt)",
                b.bytes - 1,
                row_bytes(0),
                b.bytes
            )
        );
        let plain = LogBudget::of(&s, false, 0);
        assert_eq!(
            plain.check(plain.bytes - 1).unwrap_err().to_string(),
            format!(
                "invalid value for `duration`: 0.12 (expected a run whose log fits in {} B \
                 (set UAMKIT_MAX_LOG_BYTES in bytes to raise it): 5 rows at rates.log_dt = \
                 0.03 s × {} B = {} B; shorten the run or raise rates.log_dt)",
                plain.bytes - 1,
                row_bytes(0),
                plain.bytes
            )
        );
    }

    /// Runs the ignored test `sim::budget::tests::<test>` in a child process of this test
    /// binary with [`LIMIT_ENV`] set to `limit` (unset with None: the variable is
    /// process-wide) and returns what follows `marker` on the line of its output that
    /// holds it.
    fn in_a_child(test: &str, limit: Option<&str>, marker: &str) -> String {
        let mut cmd = std::process::Command::new(std::env::current_exe().unwrap());
        cmd.args([
            "--exact",
            &format!("sim::budget::tests::{test}"),
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ]);
        match limit {
            Some(v) => cmd.env(LIMIT_ENV, v),
            None => cmd.env_remove(LIMIT_ENV),
        };
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        let text = String::from_utf8(out.stdout).unwrap();
        text.lines()
            .find_map(|l| l.split_once(marker).map(|(_, r)| r))
            .unwrap_or_else(|| panic!("no {marker} line in {text}"))
            .to_string()
    }

    /// Run in a child process by `the_limit_comes_from_the_environment` (the variable is
    /// process-wide: setting it here would race with the other tests' runs).
    #[test]
    #[ignore = "run by the_limit_comes_from_the_environment in a child process"]
    fn limit_in_a_child_process() {
        let s = Schedule::new(&Rates::default(), 2.0).unwrap();
        println!(
            "LIMIT={:?} CHECK={:?}",
            limit(),
            check(&s, false, 0).is_ok()
        );
    }

    #[test]
    fn the_limit_comes_from_the_environment() {
        let child = |value: Option<&str>| in_a_child("limit_in_a_child_process", value, "LIMIT=");
        let bytes = LogBudget::of(&Schedule::new(&Rates::default(), 2.0).unwrap(), false, 0).bytes;
        assert_eq!(DEFAULT_LIMIT, 4 * 1024 * 1024 * 1024);
        assert_eq!(child(None), format!("Ok({DEFAULT_LIMIT}) CHECK=true"));
        assert_eq!(child(Some("1")), "Ok(1) CHECK=false");
        assert_eq!(
            child(Some(&format!(" {bytes} "))),
            format!("Ok({bytes}) CHECK=true")
        );
        assert_eq!(
            child(Some(&(bytes - 1).to_string())),
            format!("Ok({}) CHECK=false", bytes - 1)
        );
        for bad in ["0", "-5", "1.5e9", "lots", ""] {
            let e = Error::invalid(
                LIMIT_ENV,
                format!("{bad:?}"),
                "a positive integer number of bytes",
            );
            assert_eq!(child(Some(bad)), format!("Err({e:?}) CHECK=false"));
        }
    }

    /// The shipped torque-actuated scenario, `duration` s long.
    fn actuated(duration: f64) -> crate::scenario::Scenario {
        let mut sc = crate::scenario::Scenario::builtin("hover-reach").unwrap();
        sc.duration = duration;
        sc
    }

    #[test]
    fn an_actuated_row_counts_its_per_joint_columns() {
        // Independent path: the f64s per row a torque-actuated run's log holds.
        let log = crate::sim::simulate(&actuated(0.05)).unwrap();
        let n = log.joints;
        assert!(n > 0);
        assert_eq!(log.len(), 6);
        let values: usize = log.columns().iter().map(|(_, _, d)| d.len()).sum();
        assert_eq!(row_bytes(n) * 6, values as u64 * 8);
        let per_joint = COLUMNS.iter().filter(|c| c.per_joint).count() as u64;
        assert!(per_joint > 0);
        assert_eq!(row_bytes(n), row_bytes(0) + per_joint * n as u64 * 8);
        let s = Schedule::new(&Rates::default(), 0.05).unwrap();
        assert_eq!(LogBudget::of(&s, false, n).bytes, row_bytes(n) * 6);
    }

    /// Run in a child process by `an_actuated_run_just_over_the_limit_is_refused`.
    #[test]
    #[ignore = "run by an_actuated_run_just_over_the_limit_is_refused in a child process"]
    fn actuated_run_in_a_child_process() {
        match crate::sim::simulate(&actuated(0.2)) {
            Ok(log) => println!("RUN=Ok({} rows)", log.len()),
            Err(e) => println!("RUN=Err({e})"),
        }
    }

    #[test]
    fn an_actuated_run_just_over_the_limit_is_refused() {
        let sc = actuated(0.2);
        let n = crate::sim::Setup::new(&sc)
            .unwrap()
            .plant
            .floating()
            .unwrap()
            .joint_count();
        let b = LogBudget::of(&sc.schedule().unwrap(), false, n);
        assert_eq!(b.rows, 21);
        // Without the per-joint columns the estimate would fit under a limit it exceeds.
        assert!(LogBudget::of(&sc.schedule().unwrap(), false, 0).bytes < b.bytes - 1);
        let child = |limit: u64| {
            let limit = limit.to_string();
            in_a_child("actuated_run_in_a_child_process", Some(&limit), "RUN=")
        };
        assert_eq!(child(b.bytes), "Ok(21 rows)");
        assert_eq!(
            child(b.bytes - 1),
            format!(
                "Err(invalid value for `duration`: 0.2 (expected a run whose log fits in {} B \
                 (set UAMKIT_MAX_LOG_BYTES in bytes to raise it): 21 rows at rates.log_dt = \
                 0.01 s × {} B = {} B; shorten the run or raise rates.log_dt))",
                b.bytes - 1,
                row_bytes(n),
                b.bytes
            )
        );
    }

    #[test]
    fn a_run_beyond_the_default_limit_is_rejected_before_allocating() {
        // 1e6 s at 100 Hz: 1e8 rows of several hundred bytes, tens of GB.
        let mut sc = crate::scenario::Scenario::builtin("hover").unwrap();
        sc.duration = 1e6;
        let mut log = Log::default();
        let e = crate::sim::simulate_into(&sc, None, &Default::default(), &mut log).unwrap_err();
        assert!(e.to_string().contains("GiB"), "{e}");
        assert!(matches!(e, Error::Invalid { ref field, .. } if field == "duration"));
        assert_eq!(log.len(), 0);
    }
}
