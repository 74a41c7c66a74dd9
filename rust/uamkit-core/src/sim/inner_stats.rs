//! The study metrics measured at the inner rate (SPEC §6b): torque chatter and actuator
//! saturation, accumulated by the closed loop step by step (never from the logged rows,
//! which see one inner step in ten).

/// Times this close below the window start `T0` count as inside it, s: grid times such
/// as `k·0.01` land within a few ulps of `T0`, far below any step size.
pub const WINDOW_TOL: f64 = 1e-9;

/// Whether time `t` (s) lies in the metric window that starts at `from` (s): `t ≥ from`,
/// within [`WINDOW_TOL`].
pub fn in_window(t: f64, from: f64) -> bool {
    t >= from - WINDOW_TOL
}

/// Running sums over the inner steps that start in the metric window `t ≥ T0`.
///
/// Each inner step `[t_a, t_b]` with `t_a ≥ T0` adds its duration, the torque `τ` the
/// controller commands for it (N·m, B; before the actuators, so equal to the applied
/// torque with ideal actuators) and whether any actuator limit was active (the rotor
/// thrust limits of `plant.actuators`; ideal actuators never saturate). The first
/// difference `τ_{k+1} - τ_k` is taken between consecutive steps of the window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InnerStats {
    /// Window start `T0`, s.
    from: f64,
    /// Inner steps in the window.
    steps: u64,
    /// Their total duration, s.
    duration: f64,
    /// The commanded torque of the last step in the window, N·m.
    last: Option<[f64; 3]>,
    /// First differences taken.
    diffs: u64,
    /// `Σ |Δτ|` per axis, N·m.
    variation: [f64; 3],
    /// `Σ Δτ²` per axis, (N·m)².
    diff_sq: [f64; 3],
    /// Saturated steps.
    saturated: u64,
    /// Duration of the saturated run in progress, s.
    run: f64,
    /// Longest saturated run so far, s.
    longest: f64,
    /// Inner steps of a torque-actuated arm in the window (SPEC §11).
    joint_steps: u64,
    /// Largest applied joint torque `|τ_j|` in the window, N·m.
    joint_peak: f64,
    /// Inner steps with a joint drive saturated.
    joint_saturated: u64,
}

impl InnerStats {
    /// Empty sums for the window starting at `from` (s).
    pub fn new(from: f64) -> Self {
        InnerStats {
            from,
            ..Default::default()
        }
    }

    /// The window start `T0`, s.
    pub fn from(&self) -> f64 {
        self.from
    }

    /// Adds the inner step `[t_a, t_b]` (s) with commanded torque `torque` (N·m, B);
    /// `saturated`: an actuator limit was active. A step starting before the window
    /// start is ignored.
    pub fn push(&mut self, t_a: f64, t_b: f64, torque: [f64; 3], saturated: bool) {
        if !in_window(t_a, self.from) {
            return;
        }
        let h = t_b - t_a;
        self.steps += 1;
        self.duration += h;
        if let Some(prev) = self.last {
            self.diffs += 1;
            for i in 0..3 {
                let d = torque[i] - prev[i];
                self.variation[i] += d.abs();
                self.diff_sq[i] += d * d;
            }
        }
        self.last = Some(torque);
        if saturated {
            self.saturated += 1;
            self.run += h;
            self.longest = self.longest.max(self.run);
        } else {
            self.run = 0.0;
        }
    }

    /// Adds the joints of a torque-actuated arm over the inner step starting at `t_a`
    /// (s): the largest applied joint torque `peak` (N·m) and whether a joint drive
    /// saturated. A step starting before the window start is ignored.
    pub fn push_joints(&mut self, t_a: f64, peak: f64, saturated: bool) {
        if !in_window(t_a, self.from) {
            return;
        }
        self.joint_steps += 1;
        self.joint_peak = self.joint_peak.max(peak);
        if saturated {
            self.joint_saturated += 1;
        }
    }

    /// Largest applied joint torque over the window's inner steps, N·m; `None` without
    /// a torque-actuated arm (or an empty window).
    pub fn joint_torque_peak(&self) -> Option<f64> {
        (self.joint_steps > 0).then_some(self.joint_peak)
    }

    /// Fraction of the window's inner steps with a joint drive saturated, in [0, 1];
    /// `None` without a torque-actuated arm (or an empty window).
    pub fn joint_saturation_fraction(&self) -> Option<f64> {
        (self.joint_steps > 0).then(|| self.joint_saturated as f64 / self.joint_steps as f64)
    }

    /// Inner steps in the window.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Chatter: total variation of the commanded torque per second,
    /// `Σ_k |τ_{k+1} - τ_k| / T` per axis over the window (`T` its duration), N·m/s;
    /// zero for an empty window.
    pub fn torque_variation(&self) -> [f64; 3] {
        self.variation.map(|v| {
            if self.duration > 0.0 {
                v / self.duration
            } else {
                0.0
            }
        })
    }

    /// RMS of the first difference `τ_{k+1} - τ_k` per axis over the window, N·m; zero
    /// without two steps.
    pub fn torque_diff_rms(&self) -> [f64; 3] {
        self.diff_sq.map(|s| {
            if self.diffs > 0 {
                (s / self.diffs as f64).sqrt()
            } else {
                0.0
            }
        })
    }

    /// Fraction of the window's inner steps in which an actuator limit was active, in
    /// [0, 1]; zero for an empty window.
    pub fn saturation_fraction(&self) -> f64 {
        if self.steps > 0 {
            self.saturated as f64 / self.steps as f64
        } else {
            0.0
        }
    }

    /// The longest run of consecutive saturated inner steps in the window, s.
    pub fn saturation_longest(&self) -> f64 {
        self.longest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-3;

    /// `n` inner steps of `H` from `t0`, step `k` with torque `tau(k)` and saturation
    /// `sat(k)`.
    fn run(
        from: f64,
        t0: f64,
        n: u64,
        tau: impl Fn(u64) -> [f64; 3],
        sat: impl Fn(u64) -> bool,
    ) -> InnerStats {
        let mut s = InnerStats::new(from);
        for k in 0..n {
            let t_a = t0 + k as f64 * H;
            s.push(t_a, t_a + H, tau(k), sat(k));
        }
        s
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * b.abs().max(1.0)
    }

    #[test]
    fn a_square_wave_has_four_amplitudes_per_period_of_variation() {
        // ±A on x with period P = 20 steps (0.02 s) over 1 s: every half period one jump
        // of 2A, so the variation is 2·2A per period, 4A/P per second, less the jump that
        // would come after the last step (none: the run ends on a full period).
        let a = 0.5;
        let tau = |k: u64| {
            let x = if (k / 10) % 2 == 0 { a } else { -a };
            [x, 0.25, -2.0 * x]
        };
        let s = run(0.0, 0.0, 1000, tau, |_| false);
        assert_eq!(s.steps(), 1000);
        // 1000 steps, 99 jumps (the first half period has none before it).
        let jumps = 99.0;
        let tv = s.torque_variation();
        assert!(close(tv[0], jumps * 2.0 * a / 1.0), "{tv:?}");
        assert!(close(tv[1], 0.0), "{tv:?}");
        assert!(close(tv[2], jumps * 4.0 * a / 1.0), "{tv:?}");
        // 999 differences, 99 of them 2A: RMS = 2A·sqrt(99/999).
        let rms = s.torque_diff_rms();
        assert!(close(rms[0], 2.0 * a * (99.0f64 / 999.0).sqrt()), "{rms:?}");
        assert_eq!(rms[1], 0.0);
        assert!(close(rms[2], 4.0 * a * (99.0f64 / 999.0).sqrt()), "{rms:?}");
        // 4A/P = 4·0.5/0.02 = 100 N·m/s on x, less the one jump 2A the run ends before.
        assert!(close(tv[0], 4.0 * a / 0.02 - 2.0 * a), "{tv:?}");
        assert_eq!(s.saturation_fraction(), 0.0);
        assert_eq!(s.saturation_longest(), 0.0);
    }

    #[test]
    fn a_constant_saturated_command_saturates_the_whole_window() {
        let s = run(0.25, 0.0, 1000, |_| [1.0, 2.0, 3.0], |_| true);
        // Steps starting at 0.25 … 0.999: 750 steps, 0.75 s.
        assert_eq!(s.steps(), 750);
        assert_eq!(s.saturation_fraction(), 1.0);
        assert!(close(s.saturation_longest(), 0.75), "{s:?}");
        assert_eq!(s.torque_variation(), [0.0; 3]);
        assert_eq!(s.torque_diff_rms(), [0.0; 3]);
    }

    #[test]
    fn the_longest_saturated_interval_is_the_longest_run() {
        // Saturated on steps 10..30 (20 steps), 50..55 (5), 90..100 (10).
        let sat = |k: u64| (10..30).contains(&k) || (50..55).contains(&k) || k >= 90;
        let s = run(0.0, 0.0, 100, |_| [0.0; 3], sat);
        assert!(close(s.saturation_fraction(), 35.0 / 100.0));
        assert!(close(s.saturation_longest(), 20.0 * H), "{s:?}");
        // From 0.02 s on, the first run is 10 steps long and the last (10) ties it.
        let s = run(0.02, 0.0, 100, |_| [0.0; 3], sat);
        assert_eq!(s.steps(), 80);
        assert!(close(s.saturation_fraction(), 25.0 / 80.0));
        assert!(close(s.saturation_longest(), 10.0 * H), "{s:?}");
    }

    #[test]
    fn the_window_drops_the_transient() {
        // A decaying transient on the first 0.1 s, then a steady ±0.1 alternation: from
        // 0.1 s on only the alternation counts (one jump of 0.2 per step).
        let tau = |k: u64| {
            if k < 100 {
                [50.0 * (-(k as f64) / 10.0).exp(), 0.0, 0.0]
            } else if k % 2 == 0 {
                [0.1, 0.0, 0.0]
            } else {
                [-0.1, 0.0, 0.0]
            }
        };
        let sat = |k: u64| k < 100;
        let whole = run(0.0, 0.0, 1100, tau, sat);
        let late = run(0.1, 0.0, 1100, tau, sat);
        assert_eq!(late.steps(), 1000);
        // 999 jumps of 0.2 over 1 s.
        assert!(close(late.torque_variation()[0], 999.0 * 0.2), "{late:?}");
        assert!(close(late.torque_diff_rms()[0], 0.2), "{late:?}");
        assert_eq!(late.saturation_fraction(), 0.0);
        assert_eq!(late.saturation_longest(), 0.0);
        assert!(whole.torque_variation()[0] > late.torque_variation()[0]);
        assert!(close(whole.saturation_longest(), 0.1), "{whole:?}");
        assert!(close(whole.saturation_fraction(), 100.0 / 1100.0));
    }

    #[test]
    fn an_empty_window_is_all_zero_and_the_edge_is_inside() {
        let s = InnerStats::new(2.0);
        assert_eq!(s.torque_variation(), [0.0; 3]);
        assert_eq!(s.torque_diff_rms(), [0.0; 3]);
        assert_eq!(s.saturation_fraction(), 0.0);
        assert_eq!(s.from(), 2.0);
        // 0.1 + 0.2 is just above 0.3 and 3·0.1 too; a time a few ulps below is inside,
        // one a microsecond below is not.
        assert!(in_window(0.3 - 1e-15, 0.3));
        assert!(in_window(0.3, 0.3));
        assert!(!in_window(0.3 - 1e-6, 0.3));
    }
}
