//! The delay line (SPEC §10 latency): a sample taken at tick `n` is delivered at tick
//! `n + d + j`, `d` the latency and `j` a uniform jitter in `0..=J`, both in whole inner
//! steps; a delivery never overtakes the one before it (`due_n ≥ due_{n-1}`), so
//! samples are never reordered. The ring buffer is sized at setup: nothing allocates
//! per step.

use super::noise::Uniform;

/// A fixed-capacity FIFO of `(due tick, value)` and the value delivered last.
#[derive(Debug, Clone)]
pub(crate) struct DelayLine<T: Copy> {
    ring: Vec<Option<(u64, T)>>,
    head: usize,
    len: usize,
    delay: u64,
    jitter: u64,
    rng: Uniform,
    last_due: u64,
    current: Option<T>,
}

impl<T: Copy> DelayLine<T> {
    /// A line delaying by `delay` ticks plus a jitter of `0..=jitter` ticks, for a
    /// stream sampled at most every `period` ticks (`period ≥ 1`).
    pub(crate) fn new(delay: u64, jitter: u64, period: u64, seed: u64) -> Self {
        // In flight at any tick: the samples of the last `delay + jitter` ticks, plus the
        // one taken now.
        let capacity = ((delay + jitter) / period.max(1) + 2) as usize;
        DelayLine {
            ring: vec![None; capacity],
            head: 0,
            len: 0,
            delay,
            jitter,
            rng: Uniform::new(seed),
            last_due: 0,
            current: None,
        }
    }

    /// Queues `value`, sampled at tick `tick`. The first value ever pushed is also
    /// delivered at once (the stream's prior), so a delayed stream starts with the
    /// sample taken at the start instead of nothing.
    pub(crate) fn push(&mut self, tick: u64, value: T) {
        let j = if self.jitter > 0 {
            // Uniform in 0..=J from (0, 1].
            let u = self.rng.sample();
            ((u * (self.jitter + 1) as f64).ceil() as u64).saturating_sub(1)
        } else {
            0
        };
        let due = (tick + self.delay + j).max(self.last_due);
        self.last_due = due;
        if self.current.is_none() {
            self.current = Some(value);
        }
        if self.len == self.ring.len() {
            // Cannot happen with the capacity above; deliver the oldest rather than lose
            // the newest.
            self.pop();
        }
        let slot = (self.head + self.len) % self.ring.len();
        self.ring[slot] = Some((due, value));
        self.len += 1;
    }

    fn pop(&mut self) -> Option<(u64, T)> {
        if self.len == 0 {
            return None;
        }
        let out = self.ring[self.head].take();
        self.head = (self.head + 1) % self.ring.len();
        self.len -= 1;
        if let Some((_, v)) = out {
            self.current = Some(v);
        }
        out
    }

    /// Delivers every sample due at or before tick `now`; returns whether one was, and
    /// the value delivered last (held between deliveries), if any was ever pushed.
    pub(crate) fn deliver(&mut self, now: u64) -> (bool, Option<T>) {
        let mut fresh = false;
        while self.len > 0 {
            match self.ring[self.head] {
                Some((due, _)) if due <= now => {
                    self.pop();
                    fresh = true;
                }
                _ => break,
            }
        }
        (fresh, self.current)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_arrives_exactly_delay_ticks_later() {
        let mut line = DelayLine::new(3, 0, 1, 1);
        let mut got = Vec::new();
        for n in 0..10u64 {
            line.push(n, n);
            got.push(line.deliver(n).1.unwrap());
        }
        // The prior (sample 0) until tick 3, then sample n - 3.
        assert_eq!(got, [0, 0, 0, 0, 1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn jitter_stays_in_range_and_never_reorders() {
        let (d, jit) = (2u64, 4u64);
        let mut line = DelayLine::new(d, jit, 1, 7);
        let mut last = 0u64;
        let mut lags = std::collections::BTreeSet::new();
        for n in 0..5000u64 {
            line.push(n, n);
            let v = line.deliver(n).1.unwrap();
            assert!(v >= last, "reordered: {v} after {last}");
            last = v;
            if n >= d + jit {
                let lag = n - v;
                assert!((d..=d + jit).contains(&lag), "lag {lag} at {n}");
                lags.insert(lag);
            }
        }
        // Every lag in range occurs.
        assert_eq!(
            lags.into_iter().collect::<Vec<_>>(),
            (d..=d + jit).collect::<Vec<_>>()
        );
    }
}
