//! The floor of issue 14 under criterion (`cargo bench -p uamkit-core --bench floor`): a
//! std-only RK4 of a bare 12-state quadrotor with a PD controller
//! (`benchmarks/floor/quadrotor.rs`, nothing of uamkit), 5 000 steps at 0.01 s per
//! iteration — the per-step cost a plant of this kind cannot beat, against which
//! `sim/paper-attitude-s1` of the `core` bench is read (`BENCHMARKS.md`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

#[path = "../../../benchmarks/floor/quadrotor.rs"]
#[allow(dead_code)]
mod quadrotor;

fn bench_floor(c: &mut Criterion) {
    let mut g = c.benchmark_group("floor");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("quadrotor-rk4-pd/5000-steps", |b| {
        b.iter(|| black_box(quadrotor::run()))
    });
    g.finish();
}

/// The floor converges to its target (a wrong model or controller would not).
fn check() {
    let y = quadrotor::run();
    for i in 0..3 {
        assert!(
            (y[i] - quadrotor::TARGET[i]).abs() < 1e-6,
            "floor state {y:?}"
        );
    }
}

fn benches(c: &mut Criterion) {
    check();
    bench_floor(c);
}

criterion_group!(floor, benches);
criterion_main!(floor);
