//! The crate's single error type: `Copy`, no allocation, `core::error::Error`.

use core::fmt;

/// Every fallible operation of `uamkit-control` returns this error.
///
/// The messages match those uamkit prints for a scenario's `[controller]` table, e.g.
/// ``invalid value for `controller.rho1`: -1 (expected a finite number > 0)``.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A gain or limit is out of its accepted range.
    InvalidGain {
        /// The gain's field name in its gains struct, e.g. `rho1` or `k_rate`.
        field: &'static str,
        /// The array element, for array-valued gains such as `k_rate[1]`.
        index: Option<u8>,
        /// The value that was given.
        value: f64,
        /// The accepted range, in words.
        expected: &'static str,
    },
    /// A gain passes its rule but is larger in magnitude than
    /// [`crate::catalogue::MAX_GAIN`] (its value is printed in exponent form, `2e6`).
    GainTooLarge {
        /// The gain's field name in its gains struct.
        field: &'static str,
        /// The array element, for array-valued gains.
        index: Option<u8>,
        /// The value that was given.
        value: f64,
    },
    /// A state slice given to [`crate::Controller::restore_state`] (or a buffer given to
    /// [`crate::Controller::save_state`]'s callers) has the wrong length.
    StateLength {
        /// Length the controller needs, see [`crate::Controller::state_len`].
        expected: usize,
        /// Length that was given.
        got: usize,
    },
    /// A number that must be finite is not.
    NonFinite {
        /// What the number is, e.g. `controller state`.
        what: &'static str,
        /// Its position, where it is one element of a slice or vector.
        index: Option<usize>,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// An arm controller was given a joint count outside `1..=max`
    /// ([`crate::arm::ArmController::update`]: `max` is the smaller of
    /// [`crate::arm::MAX_ARM_JOINTS`] and the torque buffer's length).
    JointCount {
        /// The joint count that was given ([`crate::arm::JointModel::n`]).
        n: usize,
        /// The largest joint count accepted.
        max: usize,
    },
    /// A user-supplied controller failed; the caller that raised this keeps the details
    /// (e.g. the Python exception of a controller written in Python).
    External,
}

impl Error {
    /// Builds an [`Error::InvalidGain`].
    pub const fn invalid_gain(
        field: &'static str,
        index: Option<u8>,
        value: f64,
        expected: &'static str,
    ) -> Self {
        Error::InvalidGain {
            field,
            index,
            value,
            expected,
        }
    }
}

/// The dotted prefix of gain names in messages (the scenario's `[controller]` table).
pub const FIELD_PREFIX: &str = "controller";

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::InvalidGain {
                field,
                index,
                value,
                expected,
            } => {
                write!(f, "invalid value for `{FIELD_PREFIX}.{field}")?;
                if let Some(i) = index {
                    write!(f, "[{i}]")?;
                }
                write!(f, "`: {value} (expected {expected})")
            }
            Error::GainTooLarge {
                field,
                index,
                value,
            } => {
                write!(f, "invalid value for `{FIELD_PREFIX}.{field}")?;
                if let Some(i) = index {
                    write!(f, "[{i}]")?;
                }
                write!(
                    f,
                    "`: {value:e} (expected {})",
                    crate::catalogue::MAX_GAIN_TEXT
                )
            }
            Error::StateLength { expected, got } => {
                write!(f, "controller state has {got} values, expected {expected}")
            }
            Error::NonFinite { what, index, value } => {
                write!(f, "non-finite {what}")?;
                if let Some(i) = index {
                    write!(f, "[{i}]")?;
                }
                write!(f, ": {value}")
            }
            Error::JointCount { n, max } => {
                write!(f, "arm model has {n} joints, expected 1 to {max}")
            }
            Error::External => f.write_str("the user-supplied controller failed"),
        }
    }
}

impl core::error::Error for Error {}
