//! Fixed workloads for instruction counts under callgrind (wall time on a shared VM is
//! not repeatable; instruction counts are). Not a criterion bench:
//!
//! ```text
//! cargo bench -p uamkit-core --bench workload --no-run
//! valgrind --tool=callgrind target/release/deps/workload-<hash> single 1
//! valgrind --tool=callgrind target/release/deps/workload-<hash> campaign 100
//! ```
//!
//! - `single N`: N runs of paper-attitude-s1 shortened to 5 s, one after another
//!   (`sim::simulate`), each a new sample (payload mass and disturbance varied as below);
//! - `campaign N`: the same N samples as one `sim::run_batch` (rayon; callgrind runs the
//!   threads one at a time, so the count is the total work of the batch).
//!
//! Samples: payload mass in [0.5, 1.5] kg, `F_ext` components in [-1, 1] N, `tau_ext`
//! components in [-0.3, 0.3] N·m, from a fixed linear congruential sequence. Prints the
//! wall time and the number of inner steps, so `instructions / steps` is per inner step.

use std::hint::black_box;
use std::time::Instant;

use uamkit_core::scenario::Scenario;

/// Simulated time per sample, s.
const DURATION: f64 = 5.0;

/// The `n` samples (deterministic).
fn samples(n: usize) -> Vec<Scenario> {
    let mut base = Scenario::builtin("paper-attitude-s1").expect("builtin scenario");
    base.duration = DURATION;
    let mut state: u64 = 14;
    let mut uniform = |lo: f64, hi: f64| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    (0..n)
        .map(|_| {
            let mut items = vec![(
                "payload.mass".to_string(),
                format!("{:?}", uniform(0.5, 1.5)),
            )];
            for i in 0..3 {
                let f = uniform(-1.0, 1.0);
                items.push((format!("disturbance.force.value[{i}]"), format!("{f:?}")));
            }
            for i in 0..3 {
                let t = uniform(-0.3, 0.3);
                items.push((format!("disturbance.torque.value[{i}]"), format!("{t:?}")));
            }
            base.with_overrides(None, &items).expect("sample")
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let what = args.first().map_or("single", String::as_str);
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let scs = samples(n);
    let t = Instant::now();
    match what {
        "single" => {
            for sc in &scs {
                black_box(uamkit_core::sim::simulate(sc).expect("simulate"));
            }
        }
        "campaign" => {
            for r in uamkit_core::sim::run_batch(&scs) {
                black_box(r.expect("simulate"));
            }
        }
        other => panic!("unknown workload {other:?} (single | campaign)"),
    }
    let steps = n as f64 * DURATION / 1e-3;
    println!(
        "{what} {n}: {:.3} s, {steps} inner steps, {:.3} µs per step",
        t.elapsed().as_secs_f64(),
        t.elapsed().as_secs_f64() * 1e6 / steps
    );
}
