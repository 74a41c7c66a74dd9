//! The floor of issue 14, timed: `rustc -C opt-level=3 benchmarks/floor/main.rs -o floor`,
//! then `floor [repeats]` prints one JSON line with the median nanoseconds per step over
//! `repeats` runs of 5 000 steps (after one warm-up run) and the final state of a run;
//! with it the mean CPU time per step of this thread over all repeats (from
//! `/proc/thread-self/schedstat`, Linux, updated at scheduler ticks, so only the total over
//! many runs is accurate; `null` elsewhere), which time slices taken by other processes do
//! not inflate.
//! `floor --steps-only` runs one run and prints nothing (for callgrind).
mod quadrotor;

use std::hint::black_box;
use std::time::Instant;

/// CPU time this thread has run, ns (Linux), read from `/proc/thread-self/schedstat`.
fn cpu_ns() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// The median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_default();
    if arg == "--steps-only" {
        black_box(quadrotor::run());
        return;
    }
    let repeats: usize = arg.parse().unwrap_or(201);
    let y = black_box(quadrotor::run());
    let steps = quadrotor::STEPS as f64;
    let mut ns = Vec::with_capacity(repeats);
    let c0 = cpu_ns();
    for _ in 0..repeats {
        let t = Instant::now();
        black_box(quadrotor::run());
        ns.push(t.elapsed().as_secs_f64() * 1e9 / steps);
    }
    let cpu_mean = match (c0, cpu_ns()) {
        (Some(a), Some(b)) => format!("{}", (b - a) / (steps * repeats as f64)),
        _ => "null".to_string(),
    };
    let wall_median = median(&mut ns);
    let state: Vec<String> = y.iter().map(|v| format!("{v:e}")).collect();
    println!(
        "{{\"ns_per_step_median\": {wall_median}, \"ns_per_step_min\": {}, \"cpu_ns_per_step_mean\": {cpu_mean}, \"repeats\": {repeats}, \"steps\": {}, \"dt\": {}, \"final_state\": [{}]}}",
        ns[0],
        quadrotor::STEPS,
        quadrotor::DT,
        state.join(", ")
    );
}
