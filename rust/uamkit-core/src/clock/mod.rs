//! The time grid (SPEC §3, §6): grid times come from integer counters, never from
//! accumulated sums; events (the payload grasp, disturbance steps, sample knots) are
//! hit exactly, and one tolerance decides when two times are the same.
//!
//! Every front end (the closed loop, `uamkit.Plant`, the plant and controller FMUs) asks
//! this module where a step starts and ends; [`schedule`] says which ticks update
//! which controller.

pub mod schedule;

/// The largest float below `t` (s): where a model is evaluated "just before" an event at
/// `t` (the state before the event's jump; the stepper and the Model Exchange FMU).
pub fn prev_float(t: f64) -> f64 {
    if t > 0.0 {
        f64::from_bits(t.to_bits() - 1)
    } else if t == 0.0 {
        -f64::MIN_POSITIVE
    } else {
        f64::from_bits(t.to_bits() + 1)
    }
}

/// The one tolerance of the time grid, in units of the step `h`: two times closer than
/// `GRID_TOL·h` are the same grid point (a grid time that close to an event is the event;
/// a remainder that short at the end of an interval is no sub-step of its own). Large
/// enough to absorb a master's accumulated communication times (FMI), small enough never
/// to merge two real grid points.
pub const GRID_TOL: f64 = 1e-6;

/// Tolerance of [`ratio`](schedule::ratio) (rates that must be integer multiples of
/// each other), relative: tighter than [`GRID_TOL`], so that the remainder of any accepted
/// ratio is absorbed by the grid.
pub const RATIO_TOL: f64 = 1e-9;

/// Sorted event times (s) at which a plant step must end: no RK4 stage of a step sees a
/// discontinuity of the loads or of the mass (SPEC §3).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Events {
    times: Vec<f64>,
}

impl Events {
    /// The events among `times` that lie strictly inside `(t_start, t_stop)` (s), sorted
    /// and without duplicates; non-finite times are dropped.
    pub fn new(mut times: Vec<f64>, t_start: f64, t_stop: f64) -> Self {
        times.retain(|t| t.is_finite() && *t > t_start && *t < t_stop);
        times.sort_by(f64::total_cmp);
        times.dedup();
        Events { times }
    }

    /// No events.
    pub fn none() -> Self {
        Events::default()
    }

    /// The event times, s, ascending.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// `t` itself, or the event within `GRID_TOL·h` of it (`h`: the step of the grid `t`
    /// is on, s), so that grid times that should coincide with an event are exactly it.
    pub fn snap(&self, t: f64, h: f64) -> f64 {
        let i = self.times.partition_point(|e| *e < t);
        for j in [i.wrapping_sub(1), i] {
            if let Some(&e) = self.times.get(j) {
                if (t - e).abs() <= GRID_TOL * h {
                    return e;
                }
            }
        }
        t
    }

    /// The events strictly inside `(a, b)`, ascending.
    pub fn inside(&self, a: f64, b: f64) -> &[f64] {
        let lo = self.times.partition_point(|e| *e <= a);
        let hi = self.times.partition_point(|e| *e < b);
        &self.times[lo..hi.max(lo)]
    }
}

/// The sub-steps of `h` (s) that cover `[t0, t_end]`: boundaries at `t0 + j·h` (snapped to
/// the events), the last one exactly at `t_end`; a remainder shorter than `GRID_TOL·h`
/// is absorbed into the last sub-step, a longer one becomes a shorter last sub-step.
///
/// The closed loop covers each outer period with it, the plant FMU each communication
/// step, `uamkit.Plant` each call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubSteps {
    t0: f64,
    t_end: f64,
    h: f64,
    n: u64,
}

impl SubSteps {
    /// The sub-steps of `[t0, t_end]` (empty when `t_end <= t0` or `h` is not > 0).
    pub fn new(t0: f64, t_end: f64, h: f64) -> Self {
        let n = if t_end > t0 && h > 0.0 {
            ((t_end - t0) / h - GRID_TOL).ceil().max(1.0) as u64
        } else {
            0
        };
        SubSteps { t0, t_end, h, n }
    }

    /// Number of sub-steps.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Boundary `j` (0 ..= count), s.
    fn boundary(&self, j: u64, events: &Events) -> f64 {
        if j == 0 {
            self.t0
        } else if j >= self.n {
            self.t_end
        } else {
            events.snap(self.t0 + j as f64 * self.h, self.h)
        }
    }

    /// `(start, end)` of sub-step `j` (0-based, `j < count`), s.
    pub fn bounds(&self, j: u64, events: &Events) -> (f64, f64) {
        (self.boundary(j, events), self.boundary(j + 1, events))
    }
}

/// Ticks `n` at `n·h` (s) of a fixed grid seen from arbitrary times (an FMU master's
/// communication points), each decision within [`GRID_TOL`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ticks {
    /// The tick period, s.
    pub h: f64,
}

impl Ticks {
    /// The first tick at or after `t` (s).
    pub fn first_at_or_after(&self, t: f64) -> u64 {
        (t / self.h - GRID_TOL).ceil().max(0.0) as u64
    }

    /// The last tick at or before `t` (s), if any.
    pub fn last_at_or_before(&self, t: f64) -> Option<u64> {
        let n = (t / self.h + GRID_TOL).floor();
        (n >= 0.0).then_some(n as u64)
    }

    /// The last tick strictly before `t` (s), if any.
    pub fn last_before(&self, t: f64) -> Option<u64> {
        let n = (t / self.h - GRID_TOL).ceil() - 1.0;
        (n >= 0.0).then_some(n as u64)
    }
}

/// A clock for a caller that steps by `dt` at a time (`uamkit.Plant`): `t = anchor + n·dt`
/// with an integer `n`, re-anchored whenever `dt` changes, so that a long run of equal
/// steps never accumulates rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    anchor: f64,
    dt: f64,
    n: u64,
}

impl Clock {
    /// A clock at `t0` (s).
    pub fn new(t0: f64) -> Self {
        Clock {
            anchor: t0,
            dt: 0.0,
            n: 0,
        }
    }

    /// The current time, s.
    pub fn now(&self) -> f64 {
        if self.n == 0 {
            self.anchor
        } else {
            self.anchor + self.n as f64 * self.dt
        }
    }

    /// The time after one more step of `dt` (s), without advancing.
    pub fn peek(&self, dt: f64) -> f64 {
        if dt.to_bits() == self.dt.to_bits() {
            self.anchor + (self.n + 1) as f64 * dt
        } else {
            self.now() + dt
        }
    }

    /// Advances by one step of `dt` (s).
    pub fn advance(&mut self, dt: f64) {
        if dt.to_bits() != self.dt.to_bits() {
            self.anchor = self.now();
            self.dt = dt;
            self.n = 0;
        }
        self.n += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substeps_cover_the_interval_exactly() {
        let ev = Events::none();
        let all = |g: SubSteps| (0..g.count()).map(|j| g.bounds(j, &ev)).collect::<Vec<_>>();
        let steps = all(SubSteps::new(0.3, 0.31, 0.001));
        assert_eq!(steps.len(), 10);
        assert_eq!(steps[0].0, 0.3);
        assert_eq!(steps[9].1, 0.31);
        for w in steps.windows(2) {
            assert_eq!(w[0].1, w[1].0);
        }
        // A remainder: 0.0025 in steps of 0.001 is 0.001, 0.001, 0.0005.
        let steps = all(SubSteps::new(0.0, 0.0025, 0.001));
        assert_eq!(steps.len(), 3);
        assert!((steps[2].1 - steps[2].0 - 0.0005).abs() < 1e-15);
        // A remainder below the tolerance is absorbed.
        let steps = all(SubSteps::new(0.0, 0.002 + 1e-14, 0.001));
        assert_eq!(steps.len(), 2);
        assert_eq!(SubSteps::new(1.0, 1.0, 0.001).count(), 0);
    }

    #[test]
    fn grid_points_snap_to_events_and_events_are_found_inside() {
        let ev = Events::new(vec![5.0, 2.5, f64::NAN, 2.5, 100.0], 0.0, 50.0);
        assert_eq!(ev.times(), &[2.5, 5.0]);
        assert_eq!(ev.snap(2.5 + 1e-12, 0.001), 2.5);
        assert_eq!(ev.snap(5.0 - 1e-12, 0.001), 5.0);
        assert_eq!(ev.snap(5.0 - 1e-8, 0.001), 5.0 - 1e-8);
        assert_eq!(ev.snap(2.6, 0.001), 2.6);
        assert_eq!(ev.inside(2.0, 5.0), &[2.5]);
        assert_eq!(ev.inside(2.5, 5.0), &[] as &[f64]);
        assert_eq!(ev.inside(0.0, 6.0), &[2.5, 5.0]);
        assert_eq!(ev.inside(6.0, 7.0), &[] as &[f64]);
    }

    #[test]
    fn ticks_seen_from_accumulated_times() {
        let ticks = Ticks { h: 0.001 };
        // 0.1 accumulated by a master in 100 steps of 0.001 is not exactly 0.1.
        let t: f64 = (0..100).map(|_| 0.001).sum();
        assert_ne!(t, 0.1);
        assert_eq!(ticks.last_at_or_before(t), Some(100));
        assert_eq!(ticks.first_at_or_after(t), 100);
        assert_eq!(ticks.last_before(t), Some(99));
        assert_eq!(ticks.last_before(0.0), None);
        assert_eq!(ticks.first_at_or_after(0.0005), 1);
    }

    #[test]
    fn the_clock_counts_instead_of_summing() {
        let mut c = Clock::new(0.0);
        let mut sum = 0.0;
        for _ in 0..10_000 {
            c.advance(0.001);
            sum += 0.001;
        }
        assert_eq!(c.now(), 10_000.0 * 0.001);
        assert_ne!(sum, c.now(), "the naive sum drifts; the clock does not");
        c.advance(0.5);
        assert_eq!(c.now(), 10.5);
        assert_eq!(c.peek(0.5), 11.0);
    }
}
