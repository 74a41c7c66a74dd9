//! Lane-parallel plant steps: several steppers advanced by one RK4 step together, their
//! states in the lanes of [`Lanes<N>`], with results equal bit for bit to
//! [`Stepper::step`] of each.
//!
//! What runs in lanes: the stage states, the rigid-body right-hand side
//! ([`crate::plant::rhs`], the same generic code as the scalar path) and the RK4
//! combination. What stays scalar per lane: the loads (any [`Loads`], at the lane's own
//! stage times, with the left limit at the end of the step), the arm's mass terms (each
//! plant's own cache, shared table and recorder, called in the scalar path's order), the
//! quaternion renormalisation, the ideal-attitude hold and the divergence check. A step
//! that cannot share lanes — a torque-actuated arm, an event strictly inside the step
//! (the step is split there), an invalid interval — is taken by [`Stepper::step`], and so
//! is a lane group that would have one member. Lanes may be at different times.
//!
//! The lane width comes from [`Width`] (at run time, [`Width::detect`]); the lane code is
//! compiled three times, plain and inside `#[target_feature(enable = "avx2")]` /
//! `"avx512f"` functions, and the widest the CPU has is called.

use std::sync::Arc;

use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};

use super::{check_divergence, Stepper};
use crate::arm::MAX_MASSES;
use crate::clock::prev_float;
use crate::integrate::{rk4_step_to, Dynamics};
#[cfg(target_arch = "x86_64")]
use crate::lanes::x86;
use crate::lanes::{LaneVec, Lanes, Width};
use crate::plant::rhs::{self, Body, Rigid};
use crate::plant::{ArmTable, Input, Loads, MassTerms, State, Structure};
use crate::Result;

/// One plant step of a batch: what [`Stepper::step`] takes, and where its result goes.
pub struct LaneJob<'a> {
    /// The stepper to advance.
    pub stepper: &'a mut Stepper,
    /// Start of the step, s.
    pub t0: f64,
    /// End of the step, s.
    pub t1: f64,
    /// The input held over the step.
    pub input: Input,
    /// The loads, evaluated at the stage times.
    pub loads: &'a mut dyn Loads,
    /// The step's result (set by [`step_lanes`]).
    pub result: Result<()>,
}

impl std::fmt::Debug for LaneJob<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LaneJob")
            .field("t0", &self.t0)
            .field("t1", &self.t1)
            .field("input", &self.input)
            .field("result", &self.result)
            .finish_non_exhaustive()
    }
}

impl<'a> LaneJob<'a> {
    /// The step of `stepper` from `t0` to `t1` (s) with `input` held and `loads`.
    pub fn new(
        stepper: &'a mut Stepper,
        t0: f64,
        t1: f64,
        input: Input,
        loads: &'a mut dyn Loads,
    ) -> Self {
        LaneJob {
            stepper,
            t0,
            t1,
            input,
            loads,
            result: Ok(()),
        }
    }
}

impl Stepper {
    /// The structure of this stepper's equations if its step from `t0` to `t1` (s) can
    /// run in lanes: a prescribed arm, a valid interval, no event strictly inside.
    fn lane_structure(&self, t0: f64, t1: f64) -> Option<Structure> {
        let valid = t0.is_finite() && t1.is_finite() && t1 > t0;
        (valid && self.joints.is_none() && self.events.inside(t0, t1).is_empty())
            .then(|| self.plant.structure())
    }
}

/// Advances every job by its step, equal bit for bit to `job.stepper.step(t0, t1,
/// &input, loads)` for each (module docs); jobs that can share lanes run in groups of
/// `width` lanes (the remainder in narrower groups). Each job's `result` is set; a failed
/// step leaves its stepper unchanged, as [`Stepper::step`] does.
pub fn step_lanes(jobs: &mut [LaneJob<'_>], width: Width) {
    if width == Width::Scalar {
        jobs.iter_mut().for_each(step_alone);
        return;
    }
    // The common case, every job of one structure: consecutive groups, no index lists.
    let first = jobs
        .first()
        .and_then(|j| j.stepper.lane_structure(j.t0, j.t1));
    if let Some(st) = first {
        if jobs[1..]
            .iter()
            .all(|j| j.stepper.lane_structure(j.t0, j.t1) == Some(st))
        {
            let mut rest = jobs;
            while !rest.is_empty() {
                let n = group_size(width, rest.len());
                let (now, later) = std::mem::take(&mut rest).split_at_mut(n);
                match now.len() {
                    8 => run_group::<8>(st, pick_all(now)),
                    4 => run_group::<4>(st, pick_all(now)),
                    2 => run_group::<2>(st, pick_all(now)),
                    _ => step_alone(&mut now[0]),
                }
                rest = later;
            }
            return;
        }
    }
    // Groups by structure, in first-seen order; the others step alone.
    let mut groups: Vec<(Structure, Vec<usize>)> = Vec::new();
    for (i, job) in jobs.iter_mut().enumerate() {
        match job.stepper.lane_structure(job.t0, job.t1) {
            Some(st) => match groups.iter_mut().find(|g| g.0 == st) {
                Some(g) => g.1.push(i),
                None => groups.push((st, vec![i])),
            },
            None => step_alone(job),
        }
    }
    for (st, members) in groups {
        let mut rest = &members[..];
        while !rest.is_empty() {
            let (now, later) = rest.split_at(group_size(width, rest.len()));
            match now.len() {
                8 => run_group::<8>(st, pick(jobs, now)),
                4 => run_group::<4>(st, pick(jobs, now)),
                2 => run_group::<2>(st, pick(jobs, now)),
                _ => step_alone(&mut jobs[now[0]]),
            }
            rest = later;
        }
    }
}

/// [`step_lanes`], then each job's result moved, in the jobs' order, into `results`
/// (cleared first; the jobs' own left `Ok`): for drivers that keep the results after the
/// jobs (and their borrows) are gone.
pub fn step_lanes_into(jobs: &mut [LaneJob<'_>], width: Width, results: &mut Vec<Result<()>>) {
    step_lanes(jobs, width);
    results.clear();
    results.extend(
        jobs.iter_mut()
            .map(|j| std::mem::replace(&mut j.result, Ok(()))),
    );
}

/// The size of the next lane group of `width` from `left` jobs: the widest of 8, 4, 2
/// that fits both, else 1 (a job alone).
fn group_size(width: Width, left: usize) -> usize {
    [8, 4, 2]
        .into_iter()
        .find(|&n| n <= width.lanes() && n <= left)
        .unwrap_or(1)
}

/// The `N` jobs of `now` (`now.len() == N`) as a group.
fn pick_all<'j, 'a, const N: usize>(now: &'j mut [LaneJob<'a>]) -> [&'j mut LaneJob<'a>; N] {
    let mut it = now.iter_mut();
    std::array::from_fn(|_| it.next().expect("N jobs"))
}

/// The jobs `members` (ascending indices into `jobs`, `N` of them) as a group.
fn pick<'j, 'a, const N: usize>(
    jobs: &'j mut [LaneJob<'a>],
    members: &[usize],
) -> [&'j mut LaneJob<'a>; N] {
    // One pass over their range.
    let (first, last) = (members[0], members[members.len() - 1]);
    let mut picked = jobs[first..=last]
        .iter_mut()
        .enumerate()
        .filter(|(i, _)| members.contains(&(first + i)))
        .map(|(_, j)| j);
    std::array::from_fn(|_| picked.next().expect("N distinct members"))
}

/// The scalar step of one job.
fn step_alone(job: &mut LaneJob<'_>) {
    job.result = job
        .stepper
        .step(job.t0, job.t1, &job.input, &mut *job.loads);
}

/// Runs `group` with the widest code the CPU runs: on x86-64 the lanes in one register
/// value (`lanes::x86`) inside a function compiled for the feature, elsewhere (and 8
/// lanes without AVX-512) [`Lanes<N>`].
fn run_group<const N: usize>(st: Structure, mut group: [&mut LaneJob<'_>; N]) {
    #[cfg(target_arch = "x86_64")]
    {
        let detected = Width::detect();
        if let Ok(g) = <&mut [&mut LaneJob<'_>; 8]>::try_from(&mut group[..]) {
            #[cfg(uamkit_avx512)]
            if detected == Width::X8 {
                // SAFETY: the CPU has AVX-512F (detected at run time).
                unsafe { step_group_avx512(st, g) };
                return;
            }
            if detected.lanes() >= 4 {
                // SAFETY: the CPU has AVX2 (detected at run time).
                unsafe { step_group_avx2::<8, Lanes<8>>(st, g) };
                return;
            }
        } else if let Ok(g) = <&mut [&mut LaneJob<'_>; 4]>::try_from(&mut group[..]) {
            if detected.lanes() >= 4 {
                // SAFETY: the CPU has AVX2 (detected at run time).
                unsafe { step_group_avx2::<4, x86::F64x4>(st, g) };
                return;
            }
        } else if let Ok(g) = <&mut [&mut LaneJob<'_>; 2]>::try_from(&mut group[..]) {
            step_group::<2, x86::F64x2>(st, g);
            return;
        }
    }
    step_group::<N, Lanes<N>>(st, &mut group);
}

/// [`step_group`] compiled for AVX2 (`V`: [`x86::F64x4`], or [`Lanes`] that LLVM
/// vectorises).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn step_group_avx2<const N: usize, V: LaneVec<N>>(
    st: Structure,
    group: &mut [&mut LaneJob<'_>; N],
) {
    step_group::<N, V>(st, group);
}

/// [`step_group`] of 8 lanes in AVX-512 registers.
#[cfg(all(target_arch = "x86_64", uamkit_avx512))]
#[target_feature(enable = "avx512f")]
unsafe fn step_group_avx512(st: Structure, group: &mut [&mut LaneJob<'_>; 8]) {
    step_group::<8, x86::F64x8>(st, group);
}

/// One RK4 step of the `N` jobs of `group` (all of structure `st`, each able to run in
/// lanes) in lanes `V`, then each lane's renormalisation, hold and divergence check as
/// in [`Stepper::step`].
///
/// Always inlined in optimised builds, with everything it calls (the lane code must be
/// compiled inside the caller's `#[target_feature]` function); not inlined in debug
/// builds, where one unoptimised frame of the whole inlined step (a stack slot per
/// temporary) would overflow a worker thread's stack — so are the other large pieces
/// (`accelerations`, `compose`, the mass terms' finish).
#[cfg_attr(debug_assertions, inline(never))]
#[cfg_attr(not(debug_assertions), inline(always))]
fn step_group<const N: usize, V: LaneVec<N>>(st: Structure, group: &mut [&mut LaneJob<'_>; N]) {
    #[cfg(test)]
    tests::GROUPS.with(|g| g.borrow_mut().push(N));
    #[cfg(test)]
    tests::KERNELS.with(|g| g.borrow_mut().push(std::any::type_name::<V>()));
    // Each lane's numbers in one pass over the jobs (`HEAD` per lane: t0, t1, thrust,
    // torque, gravity, J_b column by column, payload and body mass; then the state),
    // then into lanes.
    const HEAD: usize = 18;
    let mut per_lane = [[0.0; HEAD + 13]; N];
    let mut payload = [false; N];
    for (l, j) in group.iter().enumerate() {
        let p = &j.stepper.plant;
        payload[l] = p.payload_held(j.t0);
        let row = &mut per_lane[l];
        row[..6].copy_from_slice(&[
            j.t0,
            j.t1,
            j.input.thrust,
            j.input.torque[0],
            j.input.torque[1],
            j.input.torque[2],
        ]);
        row[6] = p.config().gravity;
        row[7..16].copy_from_slice(p.j_b().as_slice());
        row[16] = if payload[l] { p.payload().mass } else { 0.0 };
        row[17] = p.config().body_mass;
        row[HEAD..].copy_from_slice(j.stepper.state.to_vector().as_slice());
    }
    let col = |k: usize| -> [f64; N] { std::array::from_fn(|l| per_lane[l][k]) };
    let lanes = |k: usize| V::from_array(col(k));
    let (t0, t1, t_end, thrust) = (lanes(0), lanes(1), col(1), lanes(2));
    let torque = Vector3::new(lanes(3), lanes(4), lanes(5));
    let gravity = lanes(6);
    let j_b = Matrix3::from_fn(|r, c| lanes(7 + 3 * c + r));
    let (payload_mass, body_mass) = (col(16), col(17));
    let y0 = SVector::<V, 13>::from_fn(|i, _| lanes(HEAD + i));
    // One arm table shared by every lane: the terms are made in lanes from its sums.
    let table = group[0].stepper.plant.shared_table().cloned().filter(|t| {
        group.iter().all(|j| {
            j.stepper
                .plant
                .shared_table()
                .is_some_and(|u| Arc::ptr_eq(t, u))
        })
    });
    let link_masses = group[0].stepper.plant.arm().link_masses();
    let mut links = [0.0; MAX_MASSES];
    links[..link_masses.len()].copy_from_slice(link_masses);
    let n_links = link_masses.len();
    let hint = *group[0].stepper.plant.table_hint_mut();
    let (y, hint) = {
        let mut sys = LaneRhs {
            group: &mut *group,
            st,
            gravity,
            j_b: &j_b,
            thrust,
            torque,
            t_end,
            payload,
            terms: MassTerms::from_flat(|_| V::zero()),
            keys: [None; N],
            table,
            hint,
            links,
            n_links,
            payload_mass,
            body_mass,
        };
        (rk4_step_to(&mut sys, t0, t1, &y0), sys.hint)
    };
    *group[0].stepper.plant.table_hint_mut() = hint;
    let y = by_lane(&y);
    for (l, job) in group.iter_mut().enumerate() {
        let yl = SVector::<f64, 13>::from(y[l]);
        let s = job.stepper.with_hold(State::from_vector(&yl));
        job.result = check_divergence(job.t1, &s, &job.stepper.bounds);
        if job.result.is_ok() {
            job.stepper.state = s;
        }
    }
}

/// The lanes of `y` as one 13-vector per lane (lane `l`'s state is `out[l]`).
#[inline(always)]
fn by_lane<const N: usize, V: LaneVec<N>>(y: &SVector<V, 13>) -> [[f64; 13]; N] {
    let mut out = [[0.0; 13]; N];
    for i in 0..13 {
        let a = y[i].to_array();
        for l in 0..N {
            out[l][i] = a[l];
        }
    }
    out
}

/// The lanes' plant as a [`Dynamics`] system for one step (inputs held, payload phases
/// fixed); the mass terms of each lane gathered when its stage time changes.
struct LaneRhs<'g, 's, 'x, const N: usize, V> {
    group: &'g mut [&'s mut LaneJob<'x>; N],
    st: Structure,
    gravity: V,
    j_b: &'g Matrix3<V>,
    thrust: V,
    torque: Vector3<V>,
    /// Each lane's end of the step, s.
    t_end: [f64; N],
    payload: [bool; N],
    terms: MassTerms<V>,
    /// The time (bits) whose terms each lane of `terms` holds.
    keys: [Option<u64>; N],
    /// The arm table every lane's plant reads, and where to look in it next.
    table: Option<Arc<ArmTable>>,
    hint: usize,
    /// The link masses (kg; the first `n_links`), the same for every lane of a table.
    links: [f64; MAX_MASSES],
    n_links: usize,
    /// Payload mass held over the step (kg, 0 when not held) and body mass, per lane.
    payload_mass: [f64; N],
    body_mass: [f64; N],
}

impl<const N: usize, V: LaneVec<N>> LaneRhs<'_, '_, '_, N, V> {
    /// Each lane's terms at its time `t[l]` from its own plant (cache, table or
    /// kinematics, as the scalar path), put into the lanes when a lane's time changed.
    #[cfg_attr(debug_assertions, inline(never))]
    #[cfg_attr(not(debug_assertions), inline(always))]
    fn gather_terms(&mut self, t: &[f64; N]) {
        if (0..N).all(|l| self.keys[l] == Some(t[l].to_bits())) {
            return;
        }
        let flat: [[f64; MassTerms::FLAT]; N] = std::array::from_fn(|l| {
            self.group[l]
                .stepper
                .plant
                .mass_terms_ref(t[l], self.payload[l])
                .flat()
        });
        self.terms = MassTerms::from_flat(|k| V::from_array(std::array::from_fn(|l| flat[l][k])));
        self.keys = t.map(|x| Some(x.to_bits()));
    }

    /// The terms of every lane at the common time `t` made in lanes from the shared
    /// table's sums; `false` (nothing done) when the lanes' times differ or the table
    /// does not hold `t`.
    #[cfg_attr(debug_assertions, inline(never))]
    #[cfg_attr(not(debug_assertions), inline(always))]
    fn shared_terms(&mut self, t: &[f64; N]) -> bool {
        let key = t[0].to_bits();
        if t.iter().any(|x| x.to_bits() != key) {
            return false;
        }
        if self.keys.iter().all(|k| *k == Some(key)) {
            return true;
        }
        let Some(table) = &self.table else {
            return false;
        };
        // The first time of a step is its start, the previous step's end: the entry
        // just before the hint (`ArmTable::get` tries the hint and the one after it).
        if self.keys[0].is_none() {
            self.hint = self.hint.saturating_sub(1);
        }
        let Some(sums) = table.get(t[0], &mut self.hint) else {
            return false;
        };
        self.terms.set_from_shared_sums(
            sums,
            &self.links[..self.n_links],
            self.payload_mass,
            self.body_mass,
            self.j_b,
        );
        self.keys = [Some(key); N];
        true
    }
}

impl<const N: usize, V: LaneVec<N>> Dynamics<13, V> for LaneRhs<'_, '_, '_, N, V> {
    #[cfg_attr(debug_assertions, inline(never))]
    #[cfg_attr(not(debug_assertions), inline(always))]
    fn rhs(&mut self, t: V, y: &SVector<V, 13>) -> SVector<V, 13> {
        let t = t.to_array();
        let ya = by_lane(y);
        let mut loads = [[0.0; N]; 6];
        for l in 0..N {
            // The stage state as the scalar path builds it (not renormalised).
            let v = |i: usize| ya[l][i];
            let s = State {
                x: Vector3::new(v(0), v(1), v(2)),
                v: Vector3::new(v(3), v(4), v(5)),
                q: UnitQuaternion::new_unchecked(Quaternion::new(v(6), v(7), v(8), v(9))),
                omega: Vector3::new(v(10), v(11), v(12)),
            };
            // The left limit at the end of the step (`LeftLimit` of the scalar step).
            let tl = t[l];
            let tq = if tl >= self.t_end[l] {
                prev_float(self.t_end[l])
            } else {
                tl
            };
            let (f, tau) = self.group[l].loads.loads(tq, &s);
            for i in 0..3 {
                loads[i][l] = f[i];
                loads[3 + i][l] = tau[i];
            }
        }
        let f_ext = Vector3::from_fn(|i, _| V::from_array(loads[i]));
        let tau_ext = Vector3::from_fn(|i, _| V::from_array(loads[3 + i]));
        if !self.shared_terms(&t) {
            self.gather_terms(&t);
        }
        let s = Rigid::from_vector(y);
        let body = Body {
            gravity: self.gravity,
            j_b: self.j_b,
        };
        let (xdd, wd) = rhs::accelerations(
            self.st,
            body,
            &self.terms,
            &s,
            self.thrust,
            &self.torque,
            &f_ext,
            &tau_ext,
        );
        rhs::compose(&s, &xdd, &wd, self.st.ideal_attitude)
    }
}

#[cfg(all(test, feature = "scenario"))]
mod tests;
