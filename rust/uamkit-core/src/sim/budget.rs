//! What a run may allocate, bounded before it starts.
//!
//! The log is allocated up front (one row per `log_dt`, plus one inner record per inner
//! step with `SimOptions::record_inputs`). A long run at a fine step can ask for tens of
//! GB, and a failed allocation aborts the process. [`LogBudget::of`] estimates the bytes
//! from the schedule and the one column table [`COLUMNS`] (so it stays right when columns
//! are added); [`LogBudget::check`] compares them with the limit ([`limit`]: the
//! environment variable [`LIMIT_ENV`] in bytes, else [`DEFAULT_LIMIT`] = 4 GiB) and
//! returns [`Error::Invalid`] on `duration`, naming the duration, the rates and the size.
//!
//! ```
//! use uamkit_core::sim::{budget::LogBudget, Rates, Schedule};
//! let s = Schedule::new(&Rates::default(), 50.0).unwrap();
//! let b = LogBudget::of(&s, false);
//! assert_eq!(b.rows, 5001);
//! assert!(b.check(1 << 30).is_ok());
//! let long = Schedule::new(&Rates::default(), 1e6).unwrap();
//! let e = LogBudget::of(&long, false).check(1 << 30).unwrap_err().to_string();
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

/// The bytes one log row takes: the total width of [`COLUMNS`] × 8.
pub fn row_bytes() -> u64 {
    COLUMNS.iter().map(|c| c.width as u64).sum::<u64>() * 8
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
    /// The estimate for `schedule`, with the inner record when `record_inputs`.
    pub fn of(schedule: &Schedule, record_inputs: bool) -> Self {
        let outer = schedule.outer_steps as u64;
        let rows = outer / schedule.outer_per_log as u64 + 1;
        let inner = if record_inputs {
            outer.saturating_mul(schedule.inner_per_outer as u64)
        } else {
            0
        };
        let bytes = rows
            .saturating_mul(row_bytes())
            .saturating_add(inner.saturating_mul(INNER_WIDTH * 8));
        LogBudget {
            rows,
            inner,
            bytes,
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
                row_bytes(),
                size_words(self.bytes),
            ),
        ))
    }
}

/// Checks the log of a run with `schedule` against [`limit`] (see the module docs).
pub fn check(schedule: &Schedule, record_inputs: bool) -> Result<()> {
    LogBudget::of(schedule, record_inputs).check(limit()?)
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
        assert_eq!(row_bytes() * 6, values as u64 * 8);
    }

    #[test]
    fn estimate_counts_rows_and_inner_records() {
        let s = Schedule::new(&Rates::default(), 2.0).unwrap();
        let b = LogBudget::of(&s, true);
        assert_eq!((b.rows, b.inner), (201, 2000));
        assert_eq!(b.bytes, 201 * row_bytes() + 2000 * 48);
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
        let b = LogBudget::of(&s, true);
        assert_eq!((b.rows, b.inner), (5, 60));
        let opts = crate::sim::SimOptions {
            record_inputs: true,
            ..Default::default()
        };
        let log = crate::sim::simulate_opts(&sc, &opts).unwrap();
        assert_eq!(log.len() as u64, b.rows);
        assert_eq!(log.inner_t.len() as u64, b.inner);
        assert_eq!(b.bytes, 5 * row_bytes() + 60 * 48);
        assert_eq!(LogBudget::of(&s, false).bytes, 5 * row_bytes());
        assert_eq!(LogBudget::of(&s, false).inner, 0);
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
                row_bytes(),
                b.bytes
            )
        );
        let plain = LogBudget::of(&s, false);
        assert_eq!(
            plain.check(plain.bytes - 1).unwrap_err().to_string(),
            format!(
                "invalid value for `duration`: 0.12 (expected a run whose log fits in {} B \
                 (set UAMKIT_MAX_LOG_BYTES in bytes to raise it): 5 rows at rates.log_dt = \
                 0.03 s × {} B = {} B; shorten the run or raise rates.log_dt)",
                plain.bytes - 1,
                row_bytes(),
                plain.bytes
            )
        );
    }

    /// Run in a child process by `the_limit_comes_from_the_environment` (the variable is
    /// process-wide: setting it here would race with the other tests' runs).
    #[test]
    #[ignore = "run by the_limit_comes_from_the_environment in a child process"]
    fn limit_in_a_child_process() {
        let s = Schedule::new(&Rates::default(), 2.0).unwrap();
        println!("LIMIT={:?} CHECK={:?}", limit(), check(&s, false).is_ok());
    }

    #[test]
    fn the_limit_comes_from_the_environment() {
        let child = |value: Option<&str>| {
            let mut cmd = std::process::Command::new(std::env::current_exe().unwrap());
            cmd.args([
                "--exact",
                "sim::budget::tests::limit_in_a_child_process",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ]);
            match value {
                Some(v) => cmd.env(LIMIT_ENV, v),
                None => cmd.env_remove(LIMIT_ENV),
            };
            let out = cmd.output().unwrap();
            assert!(out.status.success(), "{out:?}");
            let text = String::from_utf8(out.stdout).unwrap();
            text.lines()
                .find_map(|l| l.split_once("LIMIT=").map(|(_, r)| r))
                .unwrap_or_else(|| panic!("no LIMIT line in {text}"))
                .to_string()
        };
        let bytes = LogBudget::of(&Schedule::new(&Rates::default(), 2.0).unwrap(), false).bytes;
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
