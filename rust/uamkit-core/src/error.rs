//! The crate's single error type.

use thiserror::Error;

/// Every fallible operation of `uamkit-core` returns this error.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A configuration value is out of its accepted range.
    #[error("invalid value for `{field}`: {value} (expected {expected})")]
    Invalid {
        /// Dotted path of the offending field, e.g. `plant.body_mass`.
        field: String,
        /// The value that was given, formatted.
        value: String,
        /// The accepted range or set, in words.
        expected: String,
    },
    /// A scenario or configuration file could not be parsed.
    #[error("cannot parse scenario: {0}")]
    Parse(String),
    /// An unknown built-in name (scenario, controller, ...).
    #[error("unknown {kind} `{name}` (known: {known})")]
    Unknown {
        /// What kind of thing was looked up.
        kind: String,
        /// The name that was asked for.
        name: String,
        /// Comma-separated list of accepted names.
        known: String,
    },
    /// The simulation diverged: a state became non-finite or left its bound.
    #[error("simulation diverged at t = {t:.4} s: {state} = {value} (bound {bound})")]
    Divergence {
        /// Simulation time, s.
        t: f64,
        /// Name of the offending state component, e.g. `omega[1]`.
        state: String,
        /// Its value, formatted.
        value: String,
        /// The bound it broke, formatted.
        bound: String,
    },
    /// A user-supplied controller failed.
    #[error("controller error at t = {t:.4} s: {message}")]
    Controller {
        /// Simulation time, s.
        t: f64,
        /// What went wrong.
        message: String,
    },
    /// A numerical failure (singular matrix, step size underflow, ...).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// File input/output.
    #[error("i/o error on `{path}`: {message}")]
    Io {
        /// The file concerned.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

/// Shorthand for `std::result::Result<T, Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Builds an [`Error::Invalid`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}
