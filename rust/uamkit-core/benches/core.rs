//! Criterion benchmarks of the uamkit core hot path (`cargo bench -p uamkit-core`).
//!
//! - `arm/kinematics`: one forward recursion of the paper arm (SPEC §2).
//! - `plant/derivative/<thrust-line>/{cached-kinematics,fresh-kinematics}`: one
//!   `Plant::derivative` (SPEC §3a/§3b); `cached` at a repeated time (the plant's per-time
//!   cache of arm kinematics and mass terms hits, as for RK4 stages 2–3), `fresh` at a new
//!   time per call (cache miss: kinematics and mass terms recomputed).
//! - `plant/rk4-step/<thrust-line>`: one `Plant::step` of 1 ms (4 derivatives; the time
//!   advances per call, so two of the three stage times are new, as in the closed loop).
//! - `control/{proposed,baseline}/{outer,inner}`: one controller update (SPEC §5).
//! - `sim/paper-attitude-s1`: the whole 50 s scenario (5 001 outer and 50 000 inner steps,
//!   with logging), `uamkit_core::sim::simulate`.
//!
//! Inputs are representative of the paper scenario: the state is tilted and rotating, the
//! thrust near hover, the loads those of paper-attitude-s1 (SPEC §4).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use uamkit_core::control::{Baseline, BaselineGains, Controller, Proposed, ProposedGains};
use uamkit_core::math::{quat_from_euler, Vec3};
use uamkit_core::plant::{HeldLoads, Input, Plant, State, ThrustLine};
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::Setup;

/// Inner (plant) step, s.
const H: f64 = 0.001;

fn scenario() -> Scenario {
    Scenario::builtin("paper-attitude-s1").expect("builtin scenario")
}

fn plant(line: ThrustLine) -> Plant {
    let sc = scenario();
    let mut cfg = sc.plant.clone();
    cfg.thrust_line = line;
    Plant::new(&cfg, &sc.arm, &sc.payload).expect("paper plant")
}

/// A tilted, rotating, moving state (m, m/s, rad, rad/s).
fn state() -> State {
    State {
        x: Vec3::new(0.3, -0.2, 1.1),
        v: Vec3::new(0.4, 0.1, -0.05),
        q: quat_from_euler(&Vec3::new(0.05, -0.03, 0.02)),
        omega: Vec3::new(0.2, -0.1, 0.05),
    }
}

fn input() -> Input {
    Input {
        thrust: 2.9 * 9.81,
        torque: Vec3::new(0.01, -0.02, 0.005),
    }
}

fn loads() -> HeldLoads {
    HeldLoads {
        force: Vec3::new(0.5, 0.3, -0.2),
        torque: Vec3::new(0.25, 0.25, 0.10),
    }
}

fn line_name(line: ThrustLine) -> &'static str {
    match line {
        ThrustLine::ThroughCog => "through-cog",
        ThrustLine::AtBodyOrigin => "at-body-origin",
    }
}

fn bench_arm(c: &mut Criterion) {
    let p = plant(ThrustLine::ThroughCog);
    let mut t = 0.0;
    c.bench_function("arm/kinematics", |b| {
        b.iter(|| {
            t += H;
            black_box(p.arm().kinematics(black_box(t)))
        })
    });
}

fn bench_plant(c: &mut Criterion) {
    let s = state();
    let u = input();
    let l = loads();
    for line in [ThrustLine::ThroughCog, ThrustLine::AtBodyOrigin] {
        let name = line_name(line);
        let mut p = plant(line);
        c.bench_function(&format!("plant/derivative/{name}/cached-kinematics"), |b| {
            b.iter(|| {
                black_box(
                    p.derivative(black_box(1.0), black_box(&s), &u, &l.force, &l.torque)
                        .expect("derivative"),
                )
            })
        });
        let mut t = 0.0;
        c.bench_function(&format!("plant/derivative/{name}/fresh-kinematics"), |b| {
            b.iter(|| {
                t += H;
                black_box(
                    p.derivative(black_box(t), black_box(&s), &u, &l.force, &l.torque)
                        .expect("derivative"),
                )
            })
        });
        let mut t = 0.0;
        let mut held = l;
        c.bench_function(&format!("plant/rk4-step/{name}"), |b| {
            b.iter(|| {
                let out = p
                    .step(black_box(t), black_box(&s), &u, &mut held, H)
                    .expect("step");
                t += H;
                black_box(out)
            })
        });
    }
}

fn bench_control(c: &mut Criterion) {
    let sc = scenario();
    let setup = Setup::new(&sc).expect("setup");
    let s = state();
    let meas = s.measured(1.0);
    let reference = setup.trajectory.eval(1.0);
    let ctrls: [(&str, Box<dyn Controller>); 2] = [
        (
            "proposed",
            Box::new(Proposed::new(ProposedGains::default(), setup.nominal)),
        ),
        (
            "baseline",
            Box::new(Baseline::new(BaselineGains::default(), setup.nominal)),
        ),
    ];
    for (name, mut ctrl) in ctrls {
        ctrl.reset();
        c.bench_function(&format!("control/{name}/outer"), |b| {
            b.iter(|| {
                black_box(
                    ctrl.outer(black_box(&meas), black_box(&reference), 0.01)
                        .expect("outer"),
                )
            })
        });
        c.bench_function(&format!("control/{name}/inner"), |b| {
            b.iter(|| black_box(ctrl.inner(black_box(&meas), H).expect("inner")))
        });
    }
}

fn bench_sim(c: &mut Criterion) {
    let sc = scenario();
    let mut g = c.benchmark_group("sim");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    g.bench_function("paper-attitude-s1", |b| {
        b.iter(|| black_box(uamkit_core::sim::simulate(black_box(&sc)).expect("simulate")))
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_arm, bench_plant, bench_control, bench_sim
}
criterion_main!(benches);
