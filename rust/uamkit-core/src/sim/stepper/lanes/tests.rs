use super::*;
use crate::disturbance::Disturbance;
use crate::math::Vec3;
use crate::plant::StateBounds;
use crate::scenario::Scenario;
use crate::sim::Setup;
use crate::Error;

/// A stepper and the disturbance of scenario `sc`, its initial state nudged by `k`.
fn vehicle(sc: &Scenario, k: usize) -> (Stepper, Disturbance) {
    let setup = Setup::new(sc).unwrap();
    let mut initial = setup.initial;
    initial.x.x += 0.01 * k as f64;
    initial.v.y -= 0.003 * k as f64;
    initial.omega.z += 0.02 * k as f64;
    let st = Stepper::new(
        setup.plant,
        initial,
        setup.disturbance.breakpoints(),
        0.0,
        sc.duration,
        StateBounds::default(),
    )
    .unwrap();
    (st, setup.disturbance)
}

/// The input of vehicle `k` at step `j`: near hover, different per vehicle and step.
fn input(st: &Stepper, k: usize, j: usize) -> Input {
    let m = st.plant().total_mass() * st.plant().config().gravity;
    let a = (0.37 * j as f64 + 1.3 * k as f64).sin();
    Input {
        thrust: m * (1.0 + 0.05 * a),
        torque: Vec3::new(0.01 * a, -0.02 * a * a, 0.003 * (k as f64 - 2.0)),
    }
}

/// The [`input`]s of `vehicles` (vehicle `k` at index `k`) at step `j`.
fn inputs_at(vehicles: &[(Stepper, Disturbance)], j: usize) -> Vec<Input> {
    vehicles
        .iter()
        .enumerate()
        .map(|(k, (st, _))| input(st, k, j))
        .collect()
}

/// The arm table recorded by vehicle 0 of `sc` over its first `steps` steps of 1 ms from 0
/// (its [`input`]s, no loads held).
fn recorded_table(sc: &Scenario, steps: usize) -> std::sync::Arc<crate::plant::ArmTable> {
    let mut rec = vehicle(sc, 0).0;
    let recorder = rec.plant_mut().record_arm_sums();
    let mut loads = crate::plant::HeldLoads::default();
    for j in 0..steps {
        let u = input(&rec, 0, j);
        rec.step(j as f64 * 1e-3, (j + 1) as f64 * 1e-3, &u, &mut loads)
            .unwrap();
    }
    std::sync::Arc::new(recorder.table())
}

/// `steps` steps of 1 ms (with a shorter one at the start for vehicle `k % 3 == 1`, so
/// the lanes' times differ) of each vehicle alone and of all together in lanes of
/// `width`; the states after every step and the results must be equal bit for bit.
fn compare(scenarios: &[Scenario], steps: usize, width: Width) {
    compare_with(scenarios, steps, width, None);
}

/// [`compare`] with every plant reading `table` (if given).
fn compare_with(
    scenarios: &[Scenario],
    steps: usize,
    width: Width,
    table: Option<&std::sync::Arc<crate::plant::ArmTable>>,
) {
    let mut alone: Vec<(Stepper, Disturbance)> = scenarios
        .iter()
        .enumerate()
        .map(|(k, sc)| {
            let mut v = vehicle(sc, k);
            if let Some(t) = table {
                v.0.plant_mut()
                    .share_arm_table(std::sync::Arc::clone(t))
                    .unwrap();
            }
            v
        })
        .collect();
    let mut lanes = alone.clone();
    let t = |k: usize, j: usize| {
        let off = if k % 3 == 1 { 4e-4 } else { 0.0 };
        if j == 0 {
            0.0
        } else {
            off + j as f64 * 1e-3
        }
    };
    for j in 0..steps {
        let mut want = Vec::new();
        for (k, (st, d)) in alone.iter_mut().enumerate() {
            let u = input(st, k, j);
            want.push(st.step(t(k, j), t(k, j + 1), &u, d));
        }
        let inputs = inputs_at(&lanes, j);
        let mut jobs: Vec<LaneJob<'_>> = lanes
            .iter_mut()
            .enumerate()
            .map(|(k, (st, d))| LaneJob::new(st, t(k, j), t(k, j + 1), inputs[k], d))
            .collect();
        step_lanes(&mut jobs, width);
        for (k, (job, w)) in jobs.iter().zip(&want).enumerate() {
            assert_eq!(
                format!("{:?}", job.result),
                format!("{w:?}"),
                "vehicle {k} step {j}"
            );
        }
        drop(jobs);
        for (k, ((a, _), (b, _))) in alone.iter().zip(&lanes).enumerate() {
            let (ya, yb) = (a.state().to_vector(), b.state().to_vector());
            for i in 0..13 {
                assert_eq!(
                    ya[i].to_bits(),
                    yb[i].to_bits(),
                    "{width:?}: vehicle {k} ({}) step {j} state {i}",
                    scenarios[k].name
                );
            }
            if let (Some(fa), Some(fb)) = (a.full_state(), b.full_state()) {
                assert_eq!(fa, fb);
            }
        }
    }
}

fn shipped() -> Vec<Scenario> {
    Scenario::builtin_names()
        .into_iter()
        .map(|n| Scenario::builtin(n).unwrap())
        .collect()
}

#[test]
fn every_shipped_scenario_steps_in_lanes_as_alone() {
    // Each scenario as a group of 7 (a remainder at every width), in every width.
    for sc in shipped() {
        let group = vec![sc; 7];
        for width in [Width::X2, Width::X4, Width::X8] {
            compare(&group, 40, width);
        }
    }
}

#[test]
fn lanes_reading_one_arm_table_make_their_terms_in_lanes_as_alone() {
    // Payloads held and not (a grasp inside the run), bodies differing; vehicles
    // 1, 4, 7 at other times (their terms gathered per lane); the table ends before the
    // run does (the last steps computed by each plant).
    let base = Scenario::builtin("paper-attitude-s1").unwrap();
    let table = recorded_table(&base, 30);
    let group: Vec<Scenario> = (0..9)
        .map(|i| {
            let mut sc = base.clone();
            sc.payload.mass = 0.2 * i as f64;
            sc.payload.t_grasp = if i % 2 == 0 { 0.0 } else { 0.0155 };
            sc.plant.body_mass = 1.5 + 0.05 * i as f64;
            sc
        })
        .collect();
    for width in [Width::X2, Width::X4, Width::X8] {
        compare_with(&group, 40, width, Some(&table));
    }
}

#[test]
fn mixed_structures_share_lanes_only_with_their_own() {
    // Through-CoG, at-body-origin, ideal attitude and a torque-actuated arm interleaved:
    // each structure is its own lane group, the actuated arm steps alone.
    let mut all = shipped();
    let mut ideal = Scenario::builtin("hover").unwrap();
    ideal.plant.ideal_attitude = true;
    all.push(ideal.clone());
    all.push(ideal);
    let mut grasp = Scenario::builtin("waypoints-grasp").unwrap();
    grasp.payload.t_grasp = 0.0105;
    grasp.payload.mass = 0.3;
    all.push(grasp);
    compare(&all, 30, Width::X8);
    compare(&all, 30, Width::X4);
}

#[test]
fn a_step_with_an_event_inside_is_split_and_other_lanes_go_on() {
    // The grasp at 10.5 ms falls inside the 11th step of one vehicle only.
    let base = Scenario::builtin("paper-attitude-s1").unwrap();
    let mut grasp = base.clone();
    grasp.payload.mass = 0.4;
    grasp.payload.t_grasp = 0.0105;
    let group = vec![base.clone(), grasp, base.clone(), base];
    compare(&group, 20, Width::X4);
}

#[test]
fn a_diverging_lane_is_reported_and_not_committed_alone() {
    let sc = Scenario::builtin("hover").unwrap();
    let mut a = vehicle(&sc, 0);
    let mut b = vehicle(&sc, 1);
    let before = (*a.0.state(), *b.0.state());
    let huge = Input {
        thrust: 1e7,
        torque: Vec3::zeros(),
    };
    let fine = input(&b.0, 1, 0);
    let mut jobs = vec![
        LaneJob::new(&mut a.0, 0.0, 0.01, huge, &mut a.1),
        LaneJob::new(&mut b.0, 0.0, 0.01, fine, &mut b.1),
    ];
    step_lanes(&mut jobs, Width::X2);
    assert!(
        matches!(&jobs[0].result, Err(Error::Divergence { variable, .. }) if variable == "V[2]"),
        "{:?}",
        jobs[0].result
    );
    assert!(jobs[1].result.is_ok());
    drop(jobs);
    assert_eq!(a.0.state(), &before.0);
    assert_ne!(b.0.state(), &before.1);
}

#[test]
fn an_invalid_interval_is_the_scalar_error() {
    let sc = Scenario::builtin("hover").unwrap();
    let mut a = vehicle(&sc, 0);
    let mut b = vehicle(&sc, 1);
    let u = input(&a.0, 0, 0);
    let mut jobs = vec![
        LaneJob::new(&mut a.0, 0.01, 0.01, u, &mut a.1),
        LaneJob::new(&mut b.0, 0.0, 0.01, u, &mut b.1),
    ];
    step_lanes(&mut jobs, Width::X2);
    let e = jobs[0].result.as_ref().unwrap_err().to_string();
    assert!(e.contains("t1 > t0"), "{e}");
    assert!(jobs[1].result.is_ok());
}

thread_local! {
    /// The sizes of the lane groups `step_group` ran on this thread, in order.
    pub(super) static GROUPS: std::cell::RefCell<Vec<usize>> =
        const { std::cell::RefCell::new(Vec::new()) };
    /// The lane vector type of each of those groups.
    pub(super) static KERNELS: std::cell::RefCell<Vec<&'static str>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// The lane groups one `step_lanes` of `scenarios` (each vehicle `k` of its own) at
/// `width` runs, in order; every job's step must succeed.
fn group_sizes(scenarios: &[Scenario], width: Width) -> Vec<usize> {
    let mut vs: Vec<(Stepper, Disturbance)> = scenarios
        .iter()
        .enumerate()
        .map(|(k, sc)| vehicle(sc, k))
        .collect();
    let inputs: Vec<Input> = vs
        .iter()
        .enumerate()
        .map(|(k, (st, _))| input(st, k, 0))
        .collect();
    let mut jobs: Vec<LaneJob<'_>> = vs
        .iter_mut()
        .zip(&inputs)
        .map(|((st, d), u)| LaneJob::new(st, 0.0, 1e-3, *u, d))
        .collect();
    GROUPS.with(|g| g.borrow_mut().clear());
    KERNELS.with(|g| g.borrow_mut().clear());
    step_lanes(&mut jobs, width);
    assert!(jobs.iter().all(|j| j.result.is_ok()));
    GROUPS.with(|g| g.take())
}

#[test]
fn each_group_runs_the_widest_register_lanes_the_cpu_has() {
    let sc = Scenario::builtin("paper-attitude-s1").unwrap();
    let sizes = group_sizes(&vec![sc; 15], Width::X8);
    assert_eq!(sizes, [8, 4, 2]);
    let kernels = KERNELS.with(|g| g.take());
    let name = |k: &str| k.rsplit("::").next().unwrap().to_string();
    let got: Vec<String> = kernels.iter().map(|k| name(k)).collect();
    #[cfg(target_arch = "x86_64")]
    {
        let wide = Width::detect().lanes();
        // 8 lanes without AVX-512: the portable lanes (in AVX2 code where it exists).
        let eight = if cfg!(uamkit_avx512) && wide == 8 {
            "F64x8"
        } else {
            "Lanes<8>"
        };
        let four = if wide >= 4 { "F64x4" } else { "Lanes<4>" };
        assert_eq!(got, [eight, four, "F64x2"], "{kernels:?}");
    }
    #[cfg(not(target_arch = "x86_64"))]
    assert_eq!(got, ["Lanes<8>", "Lanes<4>", "Lanes<2>"], "{kernels:?}");
}

#[test]
fn jobs_go_in_the_widest_groups_that_fit_and_the_last_one_alone() {
    let sc = Scenario::builtin("paper-attitude-s1").unwrap();
    let n = |k: usize| vec![sc.clone(); k];
    assert_eq!(group_sizes(&n(8), Width::X8), [8]);
    assert_eq!(group_sizes(&n(9), Width::X8), [8]);
    assert_eq!(group_sizes(&n(7), Width::X8), [4, 2]);
    assert_eq!(group_sizes(&n(15), Width::X8), [8, 4, 2]);
    assert_eq!(group_sizes(&n(7), Width::X4), [4, 2]);
    assert_eq!(group_sizes(&n(7), Width::X2), [2, 2, 2]);
    assert_eq!(group_sizes(&n(3), Width::X2), [2]);
    assert!(group_sizes(&n(1), Width::X8).is_empty());
    assert!(group_sizes(&n(7), Width::Scalar).is_empty());
    // Mixed structures: each its own groups, in first-seen order; a structure with one
    // job steps alone.
    let mut ideal = Scenario::builtin("hover").unwrap();
    ideal.plant.ideal_attitude = true;
    let mixed = vec![
        sc.clone(),
        ideal.clone(),
        sc.clone(),
        ideal.clone(),
        sc.clone(),
        ideal,
        sc.clone(),
        sc.clone(),
    ];
    // 5 of one structure (4 + 1 alone), 3 of the other (2 + 1 alone).
    assert_eq!(group_sizes(&mixed, Width::X8), [4, 2]);
    // Every job of a structure of its own: no group at all (the one-structure shortcut
    // is not taken when the others all differ from the first), and each steps as alone.
    let distinct = [sc.clone(), ideal_of(&sc)];
    assert!(group_sizes(&distinct, Width::X8).is_empty());
    assert!(group_sizes(&distinct, Width::X2).is_empty());
    compare(&distinct, 5, Width::X2);
}

/// `sc` with the ideal attitude loop: a lane structure other than `sc`'s.
fn ideal_of(sc: &Scenario) -> Scenario {
    let mut s = sc.clone();
    s.plant.ideal_attitude = true;
    s
}

/// Loads that read every component of the state they are given (and the time), so
/// that a lane handed a wrong stage state gets other loads.
struct StateLoads;

impl Loads for StateLoads {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        let q = x.q.quaternion();
        let f = Vec3::new(
            0.1 * x.x.x - 0.2 * x.v.z + 0.05 * q.w,
            0.1 * x.x.y + 0.3 * x.omega.x - 0.05 * q.i + t,
            0.1 * x.x.z - 0.1 * x.v.x + 0.07 * q.j,
        );
        let tau = Vec3::new(
            0.01 * x.omega.y - 0.02 * q.k,
            0.01 * x.omega.z + 0.002 * x.v.y,
            -0.01 * x.omega.x,
        );
        (f, tau)
    }
}

#[test]
fn every_lane_sees_its_own_stage_state_and_time() {
    // Loads of the whole state, lanes at different times and states, every width.
    let sc = Scenario::builtin("paper-attitude-s1").unwrap();
    for width in [Width::X2, Width::X4, Width::X8] {
        let mut alone: Vec<Stepper> = (0..width.lanes()).map(|k| vehicle(&sc, k).0).collect();
        let mut lanes = alone.clone();
        for j in 0..5 {
            let t = |k: usize| (j as f64 + 0.1 * k as f64) * 1e-3;
            let mut want = Vec::new();
            for (k, st) in alone.iter_mut().enumerate() {
                let u = input(st, k, j);
                st.step(t(k), t(k) + 1e-3, &u, &mut StateLoads).unwrap();
                want.push(st.state().to_vector().map(f64::to_bits));
            }
            let inputs: Vec<Input> = lanes
                .iter()
                .enumerate()
                .map(|(k, st)| input(st, k, j))
                .collect();
            let mut loads: Vec<StateLoads> = (0..lanes.len()).map(|_| StateLoads).collect();
            let mut jobs: Vec<LaneJob<'_>> = lanes
                .iter_mut()
                .zip(loads.iter_mut())
                .enumerate()
                .map(|(k, (st, l))| LaneJob::new(st, t(k), t(k) + 1e-3, inputs[k], l))
                .collect();
            GROUPS.with(|g| g.borrow_mut().clear());
            step_lanes(&mut jobs, width);
            assert_eq!(GROUPS.with(|g| g.take()), [width.lanes()]);
            drop(jobs);
            for (k, st) in lanes.iter().enumerate() {
                assert_eq!(
                    st.state().to_vector().map(f64::to_bits),
                    want[k],
                    "{width:?} lane {k} step {j}"
                );
            }
        }
    }
}

#[test]
fn lanes_on_a_shared_table_leave_the_first_plant_s_hint_past_the_step_end() {
    let base = Scenario::builtin("paper-attitude-s1").unwrap();
    let table = recorded_table(&base, 10);
    let mut vs: Vec<(Stepper, Disturbance)> = (0..4).map(|k| vehicle(&base, k)).collect();
    for (st, _) in &mut vs {
        st.plant_mut()
            .share_arm_table(std::sync::Arc::clone(&table))
            .unwrap();
    }
    for j in 0..3 {
        let (a, b) = (j as f64 * 1e-3, (j + 1) as f64 * 1e-3);
        let inputs = inputs_at(&vs, j);
        let mut jobs: Vec<LaneJob<'_>> = vs
            .iter_mut()
            .zip(&inputs)
            .map(|((st, d), u)| LaneJob::new(st, a, b, *u, d))
            .collect();
        step_lanes(&mut jobs, Width::X4);
        assert!(jobs.iter().all(|j| j.result.is_ok()));
        drop(jobs);
        // Past this step's end, where the next step starts (as a scalar plant's hint).
        let mut want = 0;
        assert!(table.get(b, &mut want).is_some());
        assert_eq!(*vs[0].0.plant_mut().table_hint_mut(), want, "step {j}");
    }
}
