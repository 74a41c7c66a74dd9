//! Cooperative cancellation of runs: a shared flag that a front end sets (on Ctrl-C,
//! SIGTERM, a timeout) and that the closed loop polls once per outer period, and
//! [`run_batch_cancellable`](super::run_batch_cancellable) before every sample. A
//! cancelled run stops within one outer period of work (a few µs natively) and returns
//! [`Error::Interrupted`] with the simulated time it reached; its log holds every row
//! recorded before.
//!
//! ```
//! use uamkit_core::sim::Cancel;
//! let cancel = Cancel::new();
//! let seen_by_the_run = cancel.clone();
//! assert!(!seen_by_the_run.is_cancelled());
//! cancel.cancel();
//! assert!(seen_by_the_run.is_cancelled());
//! assert!(Cancel::never().check(0.5).is_ok());
//! ```

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::{Error, Result};

/// A cancellation flag shared by clones (`Arc<AtomicBool>`); [`Cancel::never`] (the
/// default) is a token nobody can set, which costs nothing to poll.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Option<Arc<AtomicBool>>);

impl Cancel {
    /// A fresh, unset flag.
    pub fn new() -> Self {
        Cancel(Some(Arc::new(AtomicBool::new(false))))
    }

    /// A token that is never cancelled.
    pub fn never() -> Self {
        Cancel(None)
    }

    /// Sets the flag: every run polling a clone of this token stops at its next check.
    /// A no-op on [`Cancel::never`].
    pub fn cancel(&self) {
        if let Some(flag) = &self.0 {
            flag.store(true, Ordering::Relaxed);
        }
    }

    /// Whether the flag is set.
    pub fn is_cancelled(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// `Err(Error::Interrupted { t })` once the flag is set; `t` is the simulated time
    /// reached, s.
    pub fn check(&self, t: f64) -> Result<()> {
        if self.is_cancelled() {
            Err(Error::Interrupted { t })
        } else {
            Ok(())
        }
    }
}

impl PartialEq for Cancel {
    /// Two tokens are equal when they share one flag (or are both [`Cancel::never`]).
    fn eq(&self, other: &Self) -> bool {
        match (&self.0, &other.0) {
            (None, None) => true,
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag_and_never_is_never_set() {
        let a = Cancel::new();
        let b = a.clone();
        assert_eq!(a, b);
        assert_ne!(a, Cancel::new());
        assert_eq!(Cancel::never(), Cancel::default());
        b.cancel();
        assert!(a.is_cancelled());
        assert_eq!(a.check(1.25), Err(Error::Interrupted { t: 1.25 }));
        let n = Cancel::never();
        n.cancel();
        assert!(!n.is_cancelled());
        assert_eq!(n.check(1.0), Ok(()));
    }
}
