//! A test-only record of which configuration parts were validated, so that tests can
//! assert a run validates each part of its scenario once (issue 23). Outside `cfg(test)`
//! [`note`] compiles to nothing.

#[cfg(test)]
thread_local! {
    static SEEN: std::cell::RefCell<Vec<&'static str>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Records that `part` (`"plant"`, `"rates"`, …) was validated on this thread (tests only).
#[inline(always)]
pub(crate) fn note(part: &'static str) {
    #[cfg(test)]
    SEEN.with(|s| s.borrow_mut().push(part));
    #[cfg(not(test))]
    let _ = part;
}

/// The parts validated on this thread since the last call, in order, and forgets them.
#[cfg(test)]
pub(crate) fn take() -> Vec<&'static str> {
    SEEN.with(|s| std::mem::take(&mut *s.borrow_mut()))
}

/// The parts that every run validates, whatever its scenario holds (the optional
/// actuators, disturbance and sensors aside).
#[cfg(test)]
pub(crate) const RUN_PARTS: &[&str] = &[
    "rates",
    "plant",
    "arm",
    "payload",
    "trajectory",
    "controller",
];

/// Asserts that each of `parts` was validated exactly once on this thread since the
/// last [`take`], and forgets the record.
#[cfg(test)]
pub(crate) fn assert_each_once(parts: &[&str]) {
    let seen = take();
    for part in parts {
        let n = seen.iter().filter(|s| *s == part).count();
        assert_eq!(n, 1, "{part} validated {n} times: {seen:?}");
    }
}
