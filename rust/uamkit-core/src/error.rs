//! The crate's single error type.

use thiserror::Error;

/// Every fallible operation of `uamkit-core` returns this error.
///
/// Non-exhaustive: new kinds may be added, so matches outside this crate need a
/// wildcard arm.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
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
    /// The simulation diverged: a state component became non-finite or left its bound.
    /// Build it with [`Error::divergence`].
    #[error("simulation diverged at t = {t:.4} s: {variable} = {value:e} (bound {bound:e})")]
    Divergence {
        /// Simulation time at which the diverged state was found, s.
        t: f64,
        /// Name of the offending state component, e.g. `omega[1]`, `X[2]`, `q[w]`.
        variable: String,
        /// Its value (unit of the component: m, m/s, 1 or rad/s); may be non-finite.
        value: f64,
        /// The bound it broke (|value| > bound, or non-finite), same unit.
        bound: f64,
        /// The full state at the divergence, `[X (m, W), V (m/s, W), q (w, x, y, z),
        /// Ω (rad/s, B)]` (boxed to keep `Result<T>` small: clippy `result_large_err`).
        state: Box<[f64; 13]>,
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
    /// The run was cancelled (Ctrl-C, SIGTERM, a [`crate::sim::Cancel`] token) at the
    /// simulated time `t`, s.
    #[error("interrupted at t = {t:.4} s")]
    Interrupted {
        /// Simulated time reached when the cancellation was seen, s.
        t: f64,
    },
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

    /// Builds an [`Error::Divergence`]: at time `t` (s) the state component `variable`
    /// had `value`, beyond `bound` (or non-finite); `state` is the full state
    /// `[X, V, q (w, x, y, z), Ω]`.
    pub fn divergence(
        t: f64,
        variable: impl Into<String>,
        value: f64,
        bound: f64,
        state: [f64; 13],
    ) -> Self {
        Error::Divergence {
            t,
            variable: variable.into(),
            value,
            bound,
            state: Box::new(state),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn divergence_message_formats_the_numbers_as_before() {
        let mut state = [0.0; 13];
        state[11] = 1234.5;
        let e = Error::divergence(1.23456, "omega[1]", 1234.5, 1e3, state);
        // The text the string-carrying variant printed: `{t:.4}`, `{value:e}`, `{bound:e}`.
        assert_eq!(
            e.to_string(),
            "simulation diverged at t = 1.2346 s: omega[1] = 1.2345e3 (bound 1e3)"
        );
        let nan = Error::divergence(0.5, "X[0]", f64::NAN, 1e4, [f64::NAN; 13]);
        assert_eq!(
            nan.to_string(),
            "simulation diverged at t = 0.5000 s: X[0] = NaN (bound 1e4)"
        );
        let inf = Error::divergence(2.0, "V[2]", f64::NEG_INFINITY, 1e3, [0.0; 13]);
        assert_eq!(
            inf.to_string(),
            "simulation diverged at t = 2.0000 s: V[2] = -inf (bound 1e3)"
        );
        match e {
            Error::Divergence {
                t,
                variable,
                value,
                bound,
                state: s,
            } => {
                assert_eq!(
                    (t, variable.as_str(), value, bound),
                    (1.23456, "omega[1]", 1234.5, 1e3)
                );
                assert_eq!(*s, state);
            }
            other => panic!("expected Divergence, got {other:?}"),
        }
    }
}
