//! Batches of runs ([`run_batch`]): many scenarios in parallel (rayon), sharing the
//! prescribed arm's time-only terms between runs that cannot differ in them.
//!
//! The arm's kinematics and point-mass sums ([`ArmSums`](crate::plant::ArmSums)) depend
//! only on the `[arm]` table and the time; scenarios with equal `[arm]` and equal
//! `[rates]` evaluate them at the same time points. For each such group of at least
//! [`MIN_SHARED`] scenarios (and at least four per worker thread), the longest run is made
//! first with a recorder on its plant; the table it leaves ([`ArmTable`], read-only,
//! `Arc`-shared) then serves every other run of the group in parallel, which computes
//! only what depends on its own payload, body and state. A run that needs a time the
//! table does not hold (another event time, a longer duration) computes it; with or
//! without the table every result is the same bit for bit as [`simulate`]'s.
//! Tables live only while their group runs (one at a time), so the extra memory is one
//! table (about 33 MB for 50 s at 1 kHz), not one per sample.
//!
//! With lanes ([`run_batch_with`] and a [`Width`] other than [`Width::Scalar`]) each
//! rayon task runs a chunk of `width` samples in lock step (`sim::lockstep`): every
//! sample's loop up to its next plant step, then those steps together in SIMD lanes
//! ([`step_lanes`](super::step_lanes); the arm's terms made in lanes from the group's
//! table), with the same logs. [`run_batch`] uses [`Width::batch_default`] (lanes of 4 or
//! 8 where the CPU has them).

use std::sync::Arc;

use rayon::prelude::*;

use super::lockstep::run_lockstep;
use super::run::Run;
use super::{Cancel, Log, Parts, Prepared, SimOptions};
use crate::control::arm::ArmController;
use crate::control::Controller;
use crate::disturbance::Disturbance;
use crate::lanes::Width;
use crate::plant::ArmTable;
use crate::scenario::{Scenario, Validated};
use crate::trajectory::Trajectory;
use crate::Result;

/// Smallest group of scenarios that shares a table.
pub const MIN_SHARED: usize = 8;

/// One run of a scenario with its own controller (as [`super::simulate`]), recording
/// the arm's sums into `record` if given (the lead run of a group); `opts` carries the
/// batch's cancel flag, checked before the run and once per outer period.
fn run_one(
    sc: &Scenario,
    record: Option<&mut Option<Arc<ArmTable>>>,
    opts: &SimOptions,
) -> Result<Log> {
    opts.cancel.check(0.0)?;
    let v = sc.validated()?;
    let mut parts = Parts::from_validated(&v)?;
    let recorder = record.is_some().then(|| parts.plant.record_arm_sums());
    let mut ctrl = v.controller(&parts.nominal);
    let mut log = Log::default();
    let out = parts
        .run_validated(ctrl.as_mut(), None, &v, &opts.for_scenario(sc), &mut log)
        .map(|()| log);
    if let (Some(slot), Some(r)) = (record, recorder) {
        *slot = Some(Arc::new(r.table()));
    }
    out
}

/// One sample of a lane chunk: everything its run borrows.
struct Item<'s> {
    v: Validated<'s>,
    prepared: Prepared<Trajectory, Disturbance>,
    ctrl: Box<dyn Controller>,
    opts: SimOptions,
    log: Log,
    /// Index in the chunk.
    slot: usize,
}

/// The sample `sc` of a chunk ready to run (as [`run_one`] prepares it), reading
/// `table` if given.
fn prepare<'s>(
    sc: &'s Scenario,
    table: Option<&Arc<ArmTable>>,
    opts: &SimOptions,
    slot: usize,
) -> Result<Item<'s>> {
    opts.cancel.check(0.0)?;
    let v = sc.validated()?;
    let mut parts = Parts::from_validated(&v)?;
    if let Some(t) = table {
        parts.plant.share_arm_table(Arc::clone(t))?;
    }
    let ctrl = v.controller(&parts.nominal);
    let opts = opts.for_scenario(sc);
    let prepared = parts.prepare(v.schedule(), sc.duration, &opts, Some(&v))?;
    Ok(Item {
        v,
        prepared,
        ctrl,
        opts,
        log: Log::default(),
        slot,
    })
}

/// What the chunks of one batch share: its scenarios, the options of every run and the
/// lane width of the plant steps.
struct Batch<'a> {
    scenarios: &'a [Scenario],
    opts: &'a SimOptions,
    width: Width,
}

impl Batch<'_> {
    /// The scenarios `chunk` (indices into the batch's) run together, their plant steps
    /// in lanes ([`run_lockstep`]), reading `table` if given; each result equal to
    /// [`run_one`]'s bit for bit, in `chunk`'s order.
    fn run_chunk(&self, chunk: &[usize], table: Option<&Arc<ArmTable>>) -> Vec<Result<Log>> {
        let Batch {
            scenarios,
            opts,
            width,
        } = *self;
        let mut out: Vec<Option<Result<Log>>> = chunk.iter().map(|_| None).collect();
        let mut items = Vec::with_capacity(chunk.len());
        for (slot, &i) in chunk.iter().enumerate() {
            match prepare(&scenarios[i], table, opts, slot) {
                Ok(it) => items.push(it),
                Err(e) => out[slot] = Some(Err(e)),
            }
        }
        let mut runs = Vec::with_capacity(items.len());
        let mut slots = Vec::with_capacity(items.len());
        for (k, it) in items.iter_mut().enumerate() {
            let p = &mut it.prepared;
            let arm = p
                .own_arm
                .as_mut()
                .map(|a| &mut **a as &mut dyn ArmController);
            match Run::start(
                &mut p.stepper,
                &mut p.actuators,
                &mut p.reference,
                &mut p.loads,
                it.ctrl.as_mut(),
                arm,
                it.v.schedule(),
                &it.opts,
                p.sensors.as_mut(),
                &mut it.log,
            ) {
                Ok(run) => {
                    runs.push(run);
                    slots.push(k);
                }
                Err(e) => out[it.slot] = Some(Err(e)),
            }
        }
        let results = run_lockstep(&mut runs, width);
        drop(runs);
        for (k, r) in slots.into_iter().zip(results) {
            let it = &mut items[k];
            out[it.slot] = Some(r.map(|()| std::mem::take(&mut it.log)));
        }
        out.into_iter()
            .map(|r| r.expect("every sample ran"))
            .collect()
    }

    /// The scenarios `indices` in chunks of one lane group, run in parallel (rayon),
    /// each by [`Batch::run_chunk`]; the results in order.
    fn run_chunks(&self, indices: &[usize], table: Option<&Arc<ArmTable>>) -> Vec<Result<Log>> {
        indices
            .par_chunks(self.width.lanes().max(1))
            .map(|c| self.run_chunk(c, table))
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect()
    }
}

/// Indices of the scenarios grouped by equal `[arm]` and `[rates]`, in first-seen order.
fn groups(scenarios: &[Scenario]) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (i, sc) in scenarios.iter().enumerate() {
        let same = |g: &&mut Vec<usize>| {
            let first = &scenarios[g[0]];
            first.arm == sc.arm && first.rates == sc.rates
        };
        match out.iter_mut().find(same) {
            Some(g) => g.push(i),
            None => out.push(vec![i]),
        }
    }
    out
}

/// Runs many scenarios in parallel (rayon, on the current thread pool), each with its
/// own controller; results in input order, equal bit for bit to [`super::simulate`] of
/// each. Groups of scenarios with the same arm and rates share the arm's time-only terms
/// (see the module docs).
pub fn run_batch(scenarios: &[Scenario]) -> Vec<Result<Log>> {
    run_batch_cancellable(scenarios, &Cancel::never())
}

/// [`run_batch`] that stops when `cancel` is set: every sample not finished by then is
/// `Err(Error::Interrupted)` (checked before each sample and once per outer period).
pub fn run_batch_cancellable(scenarios: &[Scenario], cancel: &Cancel) -> Vec<Result<Log>> {
    run_batch_with(scenarios, cancel, Width::batch_default())
}

/// [`run_batch_cancellable`] with plant steps in lanes of `width` ([`Width::Scalar`]:
/// every sample by itself, as before the lanes); the results do not depend on it.
pub fn run_batch_with(scenarios: &[Scenario], cancel: &Cancel, width: Width) -> Vec<Result<Log>> {
    let opts = SimOptions {
        cancel: cancel.clone(),
        ..SimOptions::default()
    };
    let opts = &opts;
    let batch = Batch {
        scenarios,
        opts,
        width,
    };
    let mut out: Vec<Option<Result<Log>>> = scenarios.iter().map(|_| None).collect();
    let big = MIN_SHARED.max(4 * rayon::current_num_threads());
    let mut rest = Vec::new();
    for g in groups(scenarios) {
        if g.len() < big {
            rest.extend(g);
            continue;
        }
        // The longest run records (first of the longest, for determinism).
        let lead = g
            .iter()
            .copied()
            .reduce(|a, b| {
                if scenarios[b].duration > scenarios[a].duration {
                    b
                } else {
                    a
                }
            })
            .expect("non-empty group");
        let mut table = None;
        out[lead] = Some(run_one(&scenarios[lead], Some(&mut table), opts));
        let others: Vec<usize> = g.into_iter().filter(|&i| i != lead).collect();
        let logs = batch.run_chunks(&others, table.as_ref());
        for (i, log) in others.into_iter().zip(logs) {
            out[i] = Some(log);
        }
    }
    let logs = batch.run_chunks(&rest, None);
    for (i, log) in rest.into_iter().zip(logs) {
        out[i] = Some(log);
    }
    out.into_iter()
        .map(|r| r.expect("every scenario ran"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::plant::{HeldLoads, Input, Plant, StateBounds};
    use crate::sim::{simulate, Setup, Stepper};
    use crate::Error;

    #[test]
    fn one_run_of_a_batch_validates_its_scenario_once() {
        // run_one on this thread (the counter is per thread; rayon's workers are others).
        let sc = s1(0.1, &[]);
        crate::checks::take();
        run_one(&sc, None, &SimOptions::default()).unwrap();
        crate::checks::assert_each_once(crate::checks::RUN_PARTS);
    }

    fn s1(duration: f64, overrides: &[(&str, String)]) -> Scenario {
        let mut sc = Scenario::builtin("paper-attitude-s1")
            .unwrap()
            .with_overrides(None, overrides)
            .unwrap();
        sc.duration = duration;
        sc
    }

    /// `n` samples [`s1`] of `duration`, sample `i` with the overrides `values(i)` (each
    /// value written as `{}` formats it).
    fn s1_samples<I: IntoIterator<Item = (&'static str, f64)>>(
        n: u32,
        duration: f64,
        values: impl Fn(f64) -> I,
    ) -> Vec<Scenario> {
        (0..n)
            .map(|i| {
                let overrides: Vec<(&str, String)> = values(f64::from(i))
                    .into_iter()
                    .map(|(path, v)| (path, format!("{v}")))
                    .collect();
                s1(duration, &overrides)
            })
            .collect()
    }

    /// Each of `batch` is the single run at its index (the same log, or an error with the
    /// same message); `what(i)` names sample `i` in a failure.
    fn assert_single_runs(
        batch: &[Result<Log>],
        single: &[Result<Log>],
        what: impl Fn(usize) -> String,
    ) {
        assert_eq!(batch.len(), single.len());
        for (i, (r, want)) in batch.iter().zip(single).enumerate() {
            match (r, want) {
                (Ok(a), Ok(b)) => assert!(a == b, "{}: logs differ", what(i)),
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{}", what(i)),
                (a, b) => panic!("{}: batch {a:?} vs single {b:?}", what(i)),
            }
        }
    }

    /// `steps` inner steps of 1 ms from 0 with a fixed input; the stepper at the end.
    fn stepped(plant: Plant, sc: &Scenario, steps: u32) -> Stepper {
        let setup = Setup::new(sc).unwrap();
        let mut st = Stepper::new(
            plant,
            setup.initial,
            vec![],
            0.0,
            sc.duration,
            StateBounds::default(),
        )
        .unwrap();
        let u = Input {
            thrust: 30.0,
            torque: Vec3::new(0.01, -0.02, 0.003),
        };
        let mut loads = HeldLoads {
            force: Vec3::new(0.5, 0.3, -0.2),
            torque: Vec3::new(0.25, 0.25, 0.1),
        };
        for j in 0..steps {
            let (a, b) = (f64::from(j) * 1e-3, f64::from(j + 1) * 1e-3);
            st.step(a, b, &u, &mut loads).unwrap();
        }
        st
    }

    #[test]
    fn a_shared_table_replaces_the_arm_evaluations_bit_for_bit() {
        let sc = s1(0.2, &[]);
        let mut recording = Setup::new(&sc).unwrap().plant;
        let recorder = recording.record_arm_sums();
        let first = stepped(recording, &sc, 200);
        // Step start, midpoint and end of 200 steps, each once: 401 time points.
        assert_eq!(first.plant().arm_evaluations(), 401);
        let table = Arc::new(recorder.table());
        assert_eq!(table.len(), 401);
        assert!(table.bytes() >= 401 * std::mem::size_of::<crate::plant::ArmSums>());
        // Another payload: the same state with the table as without, and no arm evaluated.
        let other = s1(0.2, &[("payload.mass", "0.4".into())]);
        let mut shared = Setup::new(&other).unwrap().plant;
        shared.share_arm_table(Arc::clone(&table)).unwrap();
        let with = stepped(shared, &other, 200);
        let without = stepped(Setup::new(&other).unwrap().plant, &other, 200);
        assert_eq!(with.state(), without.state());
        assert_ne!(with.state(), first.state());
        assert_eq!(with.plant().arm_evaluations(), 0);
        assert_eq!(without.plant().arm_evaluations(), 401);
        // Past the table's end the plant computes the arm itself.
        let longer = s1(0.3, &[("payload.mass", "0.4".into())]);
        let mut shared = Setup::new(&longer).unwrap().plant;
        shared.share_arm_table(table).unwrap();
        let st = stepped(shared, &longer, 300);
        assert_eq!(st.plant().arm_evaluations(), 200);
        let alone = stepped(Setup::new(&longer).unwrap().plant, &longer, 300);
        assert_eq!(st.state(), alone.state());
    }

    #[test]
    fn a_table_of_another_arm_is_refused() {
        let sc = s1(0.1, &[]);
        let mut p = Setup::new(&sc).unwrap().plant;
        let table = Arc::new(p.record_arm_sums().table());
        let bent = s1(0.1, &[("arm.dh[1].a", "0.07".into())]);
        let mut q = Setup::new(&bent).unwrap().plant;
        match q.share_arm_table(table) {
            Err(Error::Invalid {
                field,
                value,
                expected,
            }) => {
                assert_eq!(field, "arm");
                assert_eq!(value, "a shared arm table recorded with another arm");
                assert_eq!(
                    expected,
                    "a table recorded by a plant with the same [arm] (Plant::record_arm_sums)"
                );
            }
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn batches_that_share_tables_equal_single_runs() {
        // One group of 12 (payloads, disturbances, a grasp inside a step, a longer
        // run that records), one sample with another arm, one that diverges.
        let mut scs = s1_samples(10, 0.3, |i| {
            [
                ("payload.mass", 0.2 + 0.1 * i),
                ("disturbance.force.value[0]", 0.05 * i),
                ("disturbance.torque.value[2]", -0.02 * i),
            ]
        });
        scs.push(s1(0.3, &[("payload.t_grasp", "0.1005".into())]));
        scs.push(s1(0.45, &[]));
        scs.push(s1(0.3, &[("arm.dh[2].a", "0.1".into())]));
        scs.push(s1(0.3, &[("plant.body_mass", "0.2".into())]));
        let single: Vec<Result<Log>> = scs.iter().map(simulate).collect();
        assert_single_runs(&run_batch(&scs), &single, |i| format!("scenario {i}"));
        let g = groups(&scs);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].len(), 13);
        assert_eq!(g[1], vec![12]);
    }

    /// Every shipped scenario with every controller it accepts, 0.6 s each, with the
    /// grasp and a gust moved inside the run (events inside a step).
    fn every_scenario_and_controller() -> Vec<Scenario> {
        let mut out = Vec::new();
        for name in Scenario::builtin_names() {
            for ctrl in crate::control::ControllerConfig::NAMES {
                let Ok(mut sc) = Scenario::builtin(name).unwrap().with_controller(ctrl) else {
                    continue;
                };
                sc.duration = 0.6;
                if sc.payload.mass > 0.0 && sc.payload.t_grasp > 0.0 {
                    sc.payload.t_grasp = 0.3005;
                }
                if let Some(g) = sc.disturbance.wind.as_mut().and_then(|w| w.gust.as_mut()) {
                    g.t0 = 0.2;
                    g.duration = 0.25;
                }
                out.push(sc);
            }
        }
        out
    }

    #[test]
    fn lane_batches_of_every_scenario_and_controller_equal_single_runs() {
        let scs = every_scenario_and_controller();
        assert!(scs.len() >= 40, "{} samples", scs.len());
        let single: Vec<Result<Log>> = scs.iter().map(simulate).collect();
        // Lanes that do not divide the batch, mixed structures in one chunk, the
        // actuated arm stepping alone, the scalar batch.
        for width in [Width::X8, Width::X4, Width::X2, Width::Scalar] {
            let batch = run_batch_with(&scs, &Cancel::never(), width);
            assert_single_runs(&batch, &single, |i| {
                format!("{width:?}: {} / {}", scs[i].name, scs[i].controller.name())
            });
        }
    }

    #[test]
    fn a_lane_batch_of_one_group_shares_the_table_and_equals_single_runs() {
        // 19 samples of one arm and rates (a table, remainder lanes), payloads and loads
        // differing per sample, one diverging.
        let mut scs = s1_samples(18, 0.25, |i| {
            [
                ("payload.mass", 0.1 + 0.05 * i),
                ("disturbance.force.value[1]", 0.03 * i),
            ]
        });
        scs.push(s1(0.25, &[("plant.body_mass", "0.2".into())]));
        let single: Vec<Result<Log>> = scs.iter().map(simulate).collect();
        let batch = run_batch_with(&scs, &Cancel::never(), Width::X8);
        assert_single_runs(&batch, &single, |i| format!("scenario {i}"));
    }
}
