//! How runs answer signals (Ctrl-C, SIGTERM, any Python signal handler).
//!
//! Python runs its signal handlers only on the main thread, and only when that thread
//! executes Python code or calls `PyErr_CheckSignals`. So a run takes one of two forms:
//!
//! - **Native work** (no Python callback): [`interruptible`] runs it on a worker thread
//!   with the GIL released while the calling thread polls `py.check_signals()` every
//!   [`SIGNAL_POLL`]; a handler's exception cancels the work, which stops within one
//!   outer period, and is raised in place of the result.
//! - **Work with Python callbacks** (a Python controller, a `reference=` or
//!   `disturbance=` callable): [`on_calling_thread`] runs it on the calling thread, the
//!   GIL released between callbacks, so a signal interrupts a callback where it blocks:
//!   at once while it sleeps or spins in Python code (`time.sleep` returns early, the
//!   handler raises there), otherwise at the callback's return — every callback first
//!   runs the pending handlers ([`Signals::check`]) and a handler's exception ends the run.
//!
//! Either way an exception that is not an `Exception` (`KeyboardInterrupt`, the CLI's
//! `Terminated`, `SystemExit`) comes out of the run as itself ([`is_control_flow`]):
//! never a `ControllerError`, a failed batch row or nothing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

use uamkit_core::sim::Cancel;

/// How often the calling thread looks for signals while native work runs.
pub(crate) const SIGNAL_POLL: Duration = Duration::from_millis(10);

/// `e` is a `KeyboardInterrupt`, `SystemExit` or another `BaseException` that is not an
/// `Exception`: raised as itself, never wrapped.
pub(crate) fn is_control_flow(py: Python<'_>, e: &PyErr) -> bool {
    !e.is_instance_of::<PyException>(py)
}

/// The signal state shared by the Python callbacks of one run: the run's cancel flag and
/// the first exception a signal handler raised.
#[derive(Clone, Default)]
pub(crate) struct Signals {
    cancel: Cancel,
    raised: ErrorSlot,
}

impl Signals {
    /// Signal state that cancels the run through `cancel`.
    pub(crate) fn new(cancel: Cancel) -> Self {
        Signals {
            cancel,
            raised: ErrorSlot::default(),
        }
    }

    /// Runs the pending signal handlers (on the main thread; elsewhere nothing is
    /// pending). `true`: the callback may run. `false`: a handler raised (its exception
    /// is kept, the run cancelled) or did so before — the callback must not run.
    pub(crate) fn check(&self, py: Python<'_>) -> bool {
        if self.cancel.is_cancelled() {
            return false;
        }
        match py.check_signals() {
            Ok(()) => true,
            Err(e) => {
                keep(&self.raised, e);
                self.cancel.cancel();
                false
            }
        }
    }

    /// The exception a signal handler raised during the run, if any.
    pub(crate) fn take(&self) -> Option<PyErr> {
        take(&self.raised)
    }
}

/// Runs `work` (which calls Python back) on the calling thread with the GIL released;
/// the callbacks take it as they run. A handler that raised before the start, during a
/// callback's check ([`Signals::check`]) or after the end is raised in place of the
/// result; an exception raised inside a callback is the callback's own (its caller
/// decides; a `KeyboardInterrupt` stays itself, see [`is_control_flow`]).
pub(crate) fn on_calling_thread<T: Send>(
    py: Python<'_>,
    signals: &Signals,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    py.check_signals()?;
    let out = py.detach(work);
    if let Some(e) = signals.take() {
        return Err(e);
    }
    py.check_signals()?;
    Ok(out)
}

/// The one way native work runs from Python: `work` runs on a worker thread with the
/// GIL released while this (the calling, usually main) thread polls
/// `py.check_signals()` every [`SIGNAL_POLL`]. When a signal handler raises
/// (`KeyboardInterrupt` on Ctrl-C, whatever a SIGTERM handler raises), `cancel` is set,
/// the work stops at its next check (one outer period) and the handler's exception is
/// returned after the worker has finished, in place of the work's result. `work` must
/// not call Python (use [`on_calling_thread`] for that).
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &Cancel,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    py.check_signals()?;
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        let caller = std::thread::current();
        let done = &done;
        let worker = s.spawn(move || {
            // Marks the end even if `work` panics (the guard runs while unwinding).
            struct Done<'a>(&'a AtomicBool, std::thread::Thread);
            impl Drop for Done<'_> {
                fn drop(&mut self) {
                    self.0.store(true, Ordering::Release);
                    self.1.unpark();
                }
            }
            let _done = Done(done, caller);
            work()
        });
        let mut raised: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                if !done.load(Ordering::Acquire) {
                    std::thread::park_timeout(SIGNAL_POLL);
                }
                done.load(Ordering::Acquire)
            });
            if finished {
                break;
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.cancel();
                    raised = Some(e);
                }
            }
        }
        // Joined without the GIL: the worker may still hold or want it.
        let out = py.detach(|| worker.join());
        let out = out.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        if raised.is_none() {
            // A signal during the last poll period.
            if let Err(e) = py.check_signals() {
                raised = Some(e);
            }
        }
        match raised {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

/// Where a callable leaves its exception (shared with the caller, who raises it).
pub(crate) type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// Keeps `e` in `slot` unless an earlier exception is there.
pub(crate) fn keep(slot: &ErrorSlot, e: PyErr) {
    if let Ok(mut s) = slot.lock() {
        s.get_or_insert(e);
    }
}

/// The first exception left in `slot`, if any.
pub(crate) fn take(slot: &ErrorSlot) -> Option<PyErr> {
    slot.lock().ok().and_then(|mut s| s.take())
}
