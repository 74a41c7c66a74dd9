//! The floor of issue 14, timed: `rustc -C opt-level=3 benchmarks/floor/main.rs -o floor`,
//! then `floor [repeats]` prints one JSON line with the median nanoseconds per step over
//! `repeats` runs of 5 000 steps (after one warm-up run) and the final state of a run.
//! `floor --steps-only` runs one run and prints nothing (for callgrind).
mod quadrotor;

use std::hint::black_box;
use std::time::Instant;

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_default();
    if arg == "--steps-only" {
        black_box(quadrotor::run());
        return;
    }
    let repeats: usize = arg.parse().unwrap_or(201);
    let y = black_box(quadrotor::run());
    let mut ns: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            black_box(quadrotor::run());
            t.elapsed().as_secs_f64() * 1e9 / quadrotor::STEPS as f64
        })
        .collect();
    ns.sort_by(f64::total_cmp);
    let state: Vec<String> = y.iter().map(|v| format!("{v:e}")).collect();
    println!(
        "{{\"ns_per_step_median\": {}, \"ns_per_step_min\": {}, \"repeats\": {repeats}, \"steps\": {}, \"dt\": {}, \"final_state\": [{}]}}",
        ns[ns.len() / 2],
        ns[0],
        quadrotor::STEPS,
        quadrotor::DT,
        state.join(", ")
    );
}
