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
