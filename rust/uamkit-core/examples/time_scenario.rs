//! Times `sim::simulate` of a shipped scenario (N runs, default 20; the scenario default
//! `paper-attitude-s1`, or e.g. `paper-attitude-s1-actuated`, the torque-actuated arm)
//! and prints the time per run; used for profiling and the instruction counts of
//! BENCHMARKS.md (`valgrind --tool=callgrind target/release/examples/time_scenario 1`).
//! `cargo run --release -p uamkit-core --example time_scenario [-- N [SCENARIO]]`
fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(20);
    let name = args.next().unwrap_or_else(|| "paper-attitude-s1".into());
    let sc = uamkit_core::scenario::Scenario::builtin(&name).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(uamkit_core::sim::simulate(&sc).unwrap());
    }
    println!(
        "{:.2} ms per scenario",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
}
