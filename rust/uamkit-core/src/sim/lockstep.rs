//! Many closed-loop runs in lock step: each run's loop ([`Run`]) up to its next plant
//! step, then all those steps together in SIMD lanes
//! ([`step_lanes`](super::step_lanes)), then each run on. Controllers, sensors,
//! references, loads and logs stay scalar per run; the logs equal each run's alone bit
//! for bit (the same loop, and lane steps equal to scalar ones). Runs may differ in
//! anything — rates, durations, events, structure: steps that cannot share lanes are
//! taken alone (`step_lanes`'s rules), finished runs drop out.

use super::run::{Pending, Run};
use super::{step_lanes_into, LaneJob, LoadModel, Reference};
use crate::lanes::Width;
use crate::Result;

/// `run` to its end by itself (the loop of [`super::run_loop`]).
fn run_alone<R: Reference + ?Sized, L: LoadModel>(run: &mut Run<'_, '_, '_, R, L>) -> Result<()> {
    while let Some(p) = run.next_step()? {
        let result = run.stepper.step(p.t_a, p.t_b, &p.u, &mut *run.loads);
        run.after_step(&p, result)?;
    }
    Ok(())
}

/// Runs every run of `runs` to its end in lock step with plant steps in lanes of
/// `width`; the result of each (as [`super::run_loop`]'s) in input order.
pub(crate) fn run_lockstep<R: Reference + ?Sized, L: LoadModel>(
    runs: &mut [Run<'_, '_, '_, R, L>],
    width: Width,
) -> Vec<Result<()>> {
    let n = runs.len();
    if width == Width::Scalar || n == 1 {
        // One run after another, as `run_loop`: nothing to share lanes with.
        return runs.iter_mut().map(run_alone).collect();
    }
    let mut results: Vec<Option<Result<()>>> = (0..n).map(|_| None).collect();
    let mut pending: Vec<Option<Pending>> = vec![None; n];
    let mut step_results: Vec<Result<()>> = Vec::with_capacity(n);
    loop {
        for (i, run) in runs.iter_mut().enumerate() {
            if results[i].is_some() {
                continue;
            }
            match run.next_step() {
                Ok(Some(p)) => pending[i] = Some(p),
                Ok(None) => results[i] = Some(Ok(())),
                Err(e) => results[i] = Some(Err(e)),
            }
        }
        if pending.iter().all(Option::is_none) {
            break;
        }
        {
            // Sized once: `collect` of a filter would grow it step by step.
            let mut jobs: Vec<LaneJob<'_>> = Vec::with_capacity(n);
            jobs.extend(runs.iter_mut().zip(&pending).filter_map(|(run, p)| {
                p.map(|p| LaneJob::new(&mut *run.stepper, p.t_a, p.t_b, p.u, &mut *run.loads))
            }));
            step_lanes_into(&mut jobs, width, &mut step_results);
        }
        let mut outcomes = step_results.drain(..);
        for (i, run) in runs.iter_mut().enumerate() {
            let Some(p) = pending[i].take() else {
                continue;
            };
            let r = outcomes.next().expect("one result per job");
            if let Err(e) = run.after_step(&p, r) {
                results[i] = Some(Err(e));
            }
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every run ended"))
        .collect()
}
