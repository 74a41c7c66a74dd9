//! Times `sim::simulate` of `paper-attitude-s1` (N runs, default 20); used for
//! profiling (`valgrind --tool=callgrind target/release/examples/time_scenario 1`).
//! `cargo run --release -p uamkit-core --example time_scenario [-- N]`
fn main() {
    let sc = uamkit_core::scenario::Scenario::builtin("paper-attitude-s1").unwrap();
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
