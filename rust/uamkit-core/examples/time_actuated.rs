//! Runs `sim::simulate` of `paper-attitude-s1-actuated` (the torque-actuated arm, 50 s,
//! 50 000 inner steps) N times (default 20) and prints the time per run; used for
//! instruction counts of the actuated inner step
//! (`valgrind --tool=callgrind target/release/examples/time_actuated 1`, BENCHMARKS.md).
//! `cargo run --release -p uamkit-core --example time_actuated [-- N]`
fn main() {
    let sc = uamkit_core::scenario::Scenario::builtin("paper-attitude-s1-actuated").unwrap();
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(uamkit_core::sim::simulate(&sc).unwrap());
    }
    println!(
        "{:.2} ms per scenario",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
}
