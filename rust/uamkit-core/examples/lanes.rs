//! Lane-parallel stepping against the scalar path, in one run (issue 26 items 1 and 5).
//!
//! `cargo run --release -p uamkit-core --example lanes -- [physics|campaign|all] [N]`
//!
//! - `physics`: vehicle physics steps per second on one core: 64 vehicles of
//!   `paper-attitude-s1` (payloads 0.5–1.5 kg, its constant loads, inputs near hover)
//!   stepped 1 ms at a time by `Stepper::step` one after another (scalar) and by
//!   `sim::step_lanes` in lanes of 2, 4 and 8, each plant computing its arm terms itself
//!   and, second, all reading one shared arm table (as the samples of a `run_batch` group
//!   do). The final states are checked equal bit for bit.
//! - `campaign`: the 200-sample paper campaign (paper-attitude-s1 cut to 5 s, payload mass
//!   and constant `F_ext`, `τ_ext` varied) as 200 `simulate` calls one by one and as one
//!   `run_batch` on 1 and on 2 threads, scalar (`Width::Scalar`) and in lanes
//!   (`Width::detect()`);
//!   `N` replaces 200. The logs are checked equal.
//! - `profile-scalar|x2|x4|x8 [N]`: the physics of 64 vehicles on the shared table, `N`
//!   steps (default 200), one width only (for callgrind or perf).
//! - `batch-scalar|lanes [N]`: the campaign's `run_batch` alone, 3 times on 2 threads
//!   (for perf).
use std::sync::Arc;
use std::time::Instant;

use uamkit_core::lanes::Width;
use uamkit_core::math::Vec3;
use uamkit_core::plant::{ArmTable, Input, StateBounds};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{self, Cancel, LaneJob, Setup, Stepper};

/// A deterministic uniform number in `[lo, hi)` from the state `s` (SplitMix64).
fn uniform(s: &mut u64, lo: f64, hi: f64) -> f64 {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
}

/// `n` samples of the paper campaign of `duration` s.
fn campaign(n: usize, duration: f64) -> Vec<Scenario> {
    let base = Scenario::builtin("paper-attitude-s1").unwrap();
    let mut seed = 14;
    (0..n)
        .map(|_| {
            let mut items = vec![(
                "payload.mass".to_string(),
                format!("{}", uniform(&mut seed, 0.5, 1.5)),
            )];
            for i in 0..3 {
                let f = uniform(&mut seed, -1.0, 1.0);
                items.push((format!("disturbance.force.value[{i}]"), format!("{f}")));
            }
            for i in 0..3 {
                let t = uniform(&mut seed, -0.3, 0.3);
                items.push((format!("disturbance.torque.value[{i}]"), format!("{t}")));
            }
            let mut sc = base.with_overrides(None, &items).unwrap();
            sc.duration = duration;
            sc
        })
        .collect()
}

/// One vehicle of the physics benchmark: its stepper, loads and hover thrust.
struct Vehicle {
    stepper: Stepper,
    loads: uamkit_core::disturbance::Disturbance,
    hover: f64,
}

fn fleet(scs: &[Scenario], table: Option<&Arc<ArmTable>>) -> Vec<Vehicle> {
    scs.iter()
        .map(|sc| {
            let mut setup = Setup::new(sc).unwrap();
            if let Some(t) = table {
                setup.plant.share_arm_table(Arc::clone(t)).unwrap();
            }
            let hover = setup.nominal.mass * setup.nominal.gravity;
            let stepper = setup.stepper(sc.duration, StateBounds::default()).unwrap();
            Vehicle {
                stepper,
                loads: setup.disturbance,
                hover,
            }
        })
        .collect()
}

fn input(v: &Vehicle, k: usize, j: usize) -> Input {
    let a = ((j % 97) as f64 * 0.07 + k as f64).sin();
    Input {
        thrust: v.hover * (1.0 + 0.01 * a),
        torque: Vec3::new(1e-3 * a, -1e-3 * a, 2e-4),
    }
}

/// Steps every vehicle `steps` times (1 ms) with `width` (`Width::Scalar`: one after
/// another by `Stepper::step`); physics steps per second.
fn run(vs: &mut [Vehicle], steps: usize, width: Width) -> f64 {
    let t = Instant::now();
    for j in 0..steps {
        let (a, b) = (j as f64 * 1e-3, (j + 1) as f64 * 1e-3);
        if width == Width::Scalar {
            for (k, v) in vs.iter_mut().enumerate() {
                let u = input(v, k, j);
                v.stepper.step(a, b, &u, &mut v.loads).unwrap();
            }
        } else {
            let inputs: Vec<Input> = vs.iter().enumerate().map(|(k, v)| input(v, k, j)).collect();
            let mut jobs: Vec<LaneJob<'_>> = vs
                .iter_mut()
                .zip(inputs)
                .map(|(v, u)| LaneJob::new(&mut v.stepper, a, b, u, &mut v.loads))
                .collect();
            sim::step_lanes(&mut jobs, width);
            assert!(jobs.iter().all(|j| j.result.is_ok()));
        }
    }
    (vs.len() * steps) as f64 / t.elapsed().as_secs_f64()
}

fn physics(rounds: usize) {
    let vehicles = 64;
    let steps = 1000;
    let mut scs = campaign(vehicles, steps as f64 * 1e-3 + 0.01);
    for sc in &mut scs {
        // Constant loads only: no event splits a step.
        sc.disturbance = Scenario::builtin("paper-attitude-s1").unwrap().disturbance;
    }
    // The shared table: one vehicle records the arm's sums on the same time grid.
    let mut rec = fleet(&scs[..1], None);
    let recorder = rec[0].stepper.plant_mut().record_arm_sums();
    run(&mut rec, steps, Width::Scalar);
    let table = Arc::new(recorder.table());
    println!(
        "physics: {vehicles} vehicles x {steps} steps of 1 ms, one core; lanes detected: {:?}",
        Width::detect()
    );
    println!("| arm terms | width | physics steps/s (best of {rounds}) | vs scalar |");
    println!("|---|---|---:|---:|");
    let widths = [Width::Scalar, Width::X2, Width::X4, Width::X8];
    for (what, shared) in [("own", None), ("shared table", Some(&table))] {
        // Rounds interleave the widths, so that the machine's other load hits all alike.
        let mut best = [0.0f64; 4];
        let mut finals: Vec<Vec<[u64; 13]>> = vec![Vec::new(); 4];
        for _ in 0..rounds {
            for (w, &width) in widths.iter().enumerate() {
                let mut vs = fleet(&scs, shared);
                best[w] = best[w].max(run(&mut vs, steps, width));
                finals[w] = vs
                    .iter()
                    .map(|v| v.stepper.state().to_vector().map(f64::to_bits).into())
                    .collect();
            }
        }
        assert!(finals.iter().all(|f| f == &finals[0]), "lane states differ");
        for (w, width) in widths.iter().enumerate() {
            println!(
                "| {what} | {width:?} | {:.0} | {:.2}x |",
                best[w],
                best[w] / best[0]
            );
        }
    }
}

fn campaign_bench(n: usize, rounds: usize) {
    let scs = campaign(n, 5.0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let single = || -> Vec<sim::Log> { scs.iter().map(|sc| sim::simulate(sc).unwrap()).collect() };
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let batch_on = |p: &rayon::ThreadPool, w: Width| -> Vec<sim::Log> {
        p.install(|| sim::run_batch_with(&scs, &Cancel::never(), w))
            .into_iter()
            .map(Result::unwrap)
            .collect()
    };
    let batch = |w: Width| batch_on(&pool, w);
    let want = single();
    assert!(
        batch(Width::detect()) == want,
        "lane batch differs from single runs"
    );
    assert!(
        batch(Width::Scalar) == want,
        "scalar batch differs from single runs"
    );
    let time = |f: &dyn Fn()| {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64()
    };
    // Rounds interleave the five, so that the machine's other load hits all alike.
    let (mut t1, mut ts, mut tl) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let (mut ts1, mut tl1) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        t1 = t1.min(time(&|| drop(single())));
        ts = ts.min(time(&|| drop(batch(Width::Scalar))));
        tl = tl.min(time(&|| drop(batch(Width::detect()))));
        ts1 = ts1.min(time(&|| drop(batch_on(&pool1, Width::Scalar))));
        tl1 = tl1.min(time(&|| drop(batch_on(&pool1, Width::detect()))));
    }
    let steps = (n * 5000) as f64;
    println!("campaign: {n} samples x 5 s (5,000 inner steps each); best of {rounds}");
    println!("| run | wall s | inner steps/s | vs one by one |");
    println!("|---|---:|---:|---:|");
    println!(
        "| one by one (simulate), 1 thread | {t1:.3} | {:.0} | 1.00x |",
        steps / t1
    );
    println!(
        "| run_batch, 1 thread, scalar | {ts1:.3} | {:.0} | {:.2}x |",
        steps / ts1,
        t1 / ts1
    );
    println!(
        "| run_batch, 1 thread, lanes {:?} | {tl1:.3} | {:.0} | {:.2}x |",
        Width::detect(),
        steps / tl1,
        t1 / tl1
    );
    println!(
        "| run_batch, 2 threads, scalar | {ts:.3} | {:.0} | {:.2}x |",
        steps / ts,
        t1 / ts
    );
    println!(
        "| run_batch, 2 threads, lanes {:?} | {tl:.3} | {:.0} | {:.2}x |",
        Width::detect(),
        steps / tl,
        t1 / tl
    );
}

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "all".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(200);
    if what == "physics" || what == "all" {
        physics(5);
    }
    if let Some(w) = what.strip_prefix("profile-") {
        // One width on the shared table, `N` steps (default 200), for callgrind or perf.
        let width = match w {
            "x2" => Width::X2,
            "x4" => Width::X4,
            "x8" => Width::X8,
            _ => Width::Scalar,
        };
        let scs = campaign(64, n as f64 * 1e-3 + 0.01);
        let mut rec = fleet(&scs[..1], None);
        let recorder = rec[0].stepper.plant_mut().record_arm_sums();
        run(&mut rec, n, Width::Scalar);
        let table = Arc::new(recorder.table());
        let mut vs = fleet(&scs, Some(&table));
        println!("{:.0} steps/s", run(&mut vs, n, width));
    }
    if let Some(w) = what.strip_prefix("batch-") {
        // `run_batch_with` of the campaign alone, 3 times on 2 threads, for perf.
        let width = if w == "lanes" {
            Width::detect()
        } else {
            Width::Scalar
        };
        let scs = campaign(n, 5.0);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for _ in 0..3 {
            let t = Instant::now();
            let logs = pool.install(|| sim::run_batch_with(&scs, &Cancel::never(), width));
            assert!(logs.iter().all(Result::is_ok));
            println!("{width:?}: {:.3} s", t.elapsed().as_secs_f64());
        }
    }
    if what == "campaign" || what == "all" {
        campaign_bench(n, 3);
    }
}
