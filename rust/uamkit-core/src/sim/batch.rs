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

use std::sync::Arc;

use rayon::prelude::*;

use super::{Cancel, Log, Parts, SimOptions};
use crate::plant::ArmTable;
use crate::scenario::Scenario;
use crate::Result;

/// Smallest group of scenarios that shares a table.
pub const MIN_SHARED: usize = 8;

/// How a run of a batch uses the arm table of its group.
enum Share<'a> {
    /// Compute everything.
    No,
    /// Compute everything and record the arm's sums into the table slot.
    Record(&'a mut Option<Arc<ArmTable>>),
    /// Use the group's table.
    Use(&'a Arc<ArmTable>),
}

/// One run of a scenario with its own controller (as [`super::simulate`]); `opts`
/// carries the batch's cancel flag, checked before the run and once per outer period.
fn run_one(sc: &Scenario, share: Share<'_>, opts: &SimOptions) -> Result<Log> {
    opts.cancel.check(0.0)?;
    let v = sc.validated()?;
    let mut parts = Parts::from_validated(&v)?;
    let mut recorder = None;
    match share {
        Share::No => {}
        Share::Record(_) => recorder = Some(parts.plant.record_arm_sums()),
        Share::Use(table) => parts.plant.share_arm_table(Arc::clone(table))?,
    }
    let mut ctrl = v.controller(&parts.nominal);
    let mut log = Log::default();
    let out = parts
        .run_validated(ctrl.as_mut(), None, &v, &opts.for_scenario(sc), &mut log)
        .map(|()| log);
    if let (Share::Record(slot), Some(r)) = (share, recorder) {
        *slot = Some(Arc::new(r.table()));
    }
    out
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
    let opts = SimOptions {
        cancel: cancel.clone(),
        ..SimOptions::default()
    };
    let opts = &opts;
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
        out[lead] = Some(run_one(&scenarios[lead], Share::Record(&mut table), opts));
        let others: Vec<usize> = g.into_iter().filter(|&i| i != lead).collect();
        let logs: Vec<Result<Log>> = others
            .par_iter()
            .map(|&i| match &table {
                Some(t) => run_one(&scenarios[i], Share::Use(t), opts),
                None => run_one(&scenarios[i], Share::No, opts),
            })
            .collect();
        for (i, log) in others.into_iter().zip(logs) {
            out[i] = Some(log);
        }
    }
    let logs: Vec<Result<Log>> = rest
        .par_iter()
        .map(|&i| run_one(&scenarios[i], Share::No, opts))
        .collect();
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
        run_one(&sc, Share::No, &SimOptions::default()).unwrap();
        let seen = crate::checks::take();
        for part in [
            "rates",
            "plant",
            "arm",
            "payload",
            "trajectory",
            "controller",
        ] {
            let n = seen.iter().filter(|s| **s == part).count();
            assert_eq!(n, 1, "{part} validated {n} times: {seen:?}");
        }
    }

    fn s1(duration: f64, overrides: &[(&str, String)]) -> Scenario {
        let mut sc = Scenario::builtin("paper-attitude-s1")
            .unwrap()
            .with_overrides(None, overrides)
            .unwrap();
        sc.duration = duration;
        sc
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
        let mut scs: Vec<Scenario> = (0..10)
            .map(|i| {
                s1(
                    0.3,
                    &[
                        ("payload.mass", format!("{}", 0.2 + 0.1 * f64::from(i))),
                        (
                            "disturbance.force.value[0]",
                            format!("{}", 0.05 * f64::from(i)),
                        ),
                        (
                            "disturbance.torque.value[2]",
                            format!("{}", -0.02 * f64::from(i)),
                        ),
                    ],
                )
            })
            .collect();
        scs.push(s1(0.3, &[("payload.t_grasp", "0.1005".into())]));
        scs.push(s1(0.45, &[]));
        scs.push(s1(0.3, &[("arm.dh[2].a", "0.1".into())]));
        scs.push(s1(0.3, &[("plant.body_mass", "0.2".into())]));
        let batch = run_batch(&scs);
        assert_eq!(batch.len(), scs.len());
        for (i, (sc, r)) in scs.iter().zip(batch).enumerate() {
            match (r, simulate(sc)) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "scenario {i}"),
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "scenario {i}"),
                (a, b) => panic!("scenario {i}: batch {a:?} vs single {b:?}"),
            }
        }
        let g = groups(&scs);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].len(), 13);
        assert_eq!(g[1], vec![12]);
    }
}
