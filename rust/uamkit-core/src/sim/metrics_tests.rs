//! The study metrics of SPEC §6b through the closed loop: the chatter and saturation sums
//! see every inner step of the window (checked against the inner-rate record), and the
//! window changes the metrics only, never the run.

use super::*;
use crate::metrics::{diff, rmse3, Summary};
use crate::plant::{ActuatorConfig, RotorConfig};

fn recorded(sc: &Scenario) -> Log {
    simulate_opts(
        sc,
        &SimOptions {
            record_inputs: true,
            ..Default::default()
        },
    )
    .unwrap()
}

/// `(variation per second, RMS of the first difference)` of the torque rows of
/// `inner_input` (`[f, τx, τy, τz]` per step) for the steps starting at `t ≥ from`, with
/// steps of `h` s.
fn chatter_by_hand(log: &Log, from: f64, h: f64) -> ([f64; 3], [f64; 3]) {
    let rows: Vec<&[f64]> = log
        .inner_t
        .iter()
        .zip(log.inner_input.chunks_exact(4))
        .filter(|(t, _)| **t >= from - 1e-9)
        .map(|(_, u)| &u[1..])
        .collect();
    let span = rows.len() as f64 * h;
    let mut tv = [0.0; 3];
    let mut sq = [0.0; 3];
    for w in rows.windows(2) {
        for i in 0..3 {
            let d = w[1][i] - w[0][i];
            tv[i] += d.abs();
            sq[i] += d * d;
        }
    }
    let n = (rows.len() - 1) as f64;
    (tv.map(|v| v / span), sq.map(|s| (s / n).sqrt()))
}

fn close3(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 1e-9 * y.abs().max(1e-12))
}

#[test]
fn chatter_is_measured_at_every_inner_step_of_the_window() {
    // Sensed (noisy measurements, ideal actuators: applied torque = commanded torque).
    let mut sc = Scenario::builtin("paper-attitude-s1-mocap").unwrap();
    sc.duration = 1.0;
    assert_eq!(sc.plant.actuators, ActuatorConfig::Ideal);
    for from in [0.0, 0.3] {
        sc.metrics.from = from;
        let log = recorded(&sc);
        let s = Summary::of(&log);
        let (tv, rms) = chatter_by_hand(&log, from, sc.rates.inner_dt);
        assert!(
            close3(s.torque_variation, tv),
            "{:?} vs {tv:?}",
            s.torque_variation
        );
        assert!(
            close3(s.torque_diff_rms, rms),
            "{:?} vs {rms:?}",
            s.torque_diff_rms
        );
        assert!(s.torque_variation.iter().all(|v| *v > 0.0), "{s:?}");
        assert_eq!(
            log.inner_stats.steps(),
            ((1.0 - from) / 1e-3).round() as u64
        );
        // The logged rows see one inner step in ten: their chatter is not this one.
        assert_ne!(s.torque_variation, tv.map(|v| v / 10.0));
        assert_eq!(s.saturation_fraction, 0.0);
    }
}

#[test]
fn saturation_counts_the_inner_steps_at_a_rotor_limit() {
    // Rotors of at most 12 N: saturated in the start-up climb and in bursts after it.
    let mut sc = Scenario::builtin("paper-attitude-s1").unwrap();
    sc.duration = 2.0;
    sc.plant.actuators = ActuatorConfig::Rotors(RotorConfig {
        thrust_max: 12.0,
        ..Default::default()
    });
    let mut seen = Vec::new();
    for from in [0.0, 0.5] {
        sc.metrics.from = from;
        let log = recorded(&sc);
        let s = Summary::of(&log);
        let flags: Vec<bool> = log
            .inner_t
            .iter()
            .zip(&log.inner_saturated)
            .filter(|(t, _)| **t >= from - 1e-9)
            .map(|(_, f)| *f == 1.0)
            .collect();
        let fraction = flags.iter().filter(|f| **f).count() as f64 / flags.len() as f64;
        let mut longest = 0usize;
        let mut run = 0usize;
        for f in &flags {
            run = if *f { run + 1 } else { 0 };
            longest = longest.max(run);
        }
        assert_eq!(s.saturation_fraction, fraction, "from {from}");
        assert!(
            (s.saturation_longest - longest as f64 * 1e-3).abs() < 1e-12,
            "from {from}: {} vs {longest} steps",
            s.saturation_longest
        );
        seen.push((fraction, longest));
    }
    // Saturated in more than one run but not everywhere, and the window changes what is
    // counted.
    assert!(seen[0].0 > 0.0 && seen[0].0 < 1.0, "{seen:?}");
    assert!((seen[0].1 as f64) < seen[0].0 * 2000.0, "{seen:?}");
    assert_ne!(seen[0], seen[1]);
}

#[test]
fn the_window_changes_the_metrics_not_the_run() {
    let mut sc = Scenario::builtin("paper-attitude-s1").unwrap();
    sc.duration = 5.0;
    let whole = simulate(&sc).unwrap();
    sc.metrics.from = 2.0;
    let late = simulate(&sc).unwrap();
    // The same rows, bit for bit.
    assert_eq!(whole.columns(), late.columns());
    let (a, b) = (Summary::of(&whole), Summary::of(&late));
    // Without a window: every row (the paper's metric).
    assert_eq!(a.position_rmse, rmse3(&diff(&whole.x, &whole.x_ref)));
    // With one: the rows from t = 2 s on.
    let k0 = whole.t.iter().position(|t| *t >= 2.0).unwrap();
    assert_eq!(whole.t[k0], 2.0);
    let e = diff(&whole.x[3 * k0..], &whole.x_ref[3 * k0..]);
    assert_eq!(b.position_rmse, rmse3(&e));
    assert!(b.position_rmse[2] < a.position_rmse[2], "{a:?} {b:?}");
    // Settling times are measured from t = 0 either way.
    assert_eq!(a.position_settling, b.position_settling);
    assert_eq!(a.estimate_settling, b.estimate_settling);
    // The bindings' and the batch's paths take the scenario's window too.
    let batch = crate::sim::run_batch(std::slice::from_ref(&sc));
    assert_eq!(Summary::of(batch[0].as_ref().unwrap()), b);
}
