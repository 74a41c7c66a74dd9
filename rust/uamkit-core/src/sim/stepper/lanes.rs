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
use crate::integrate::{rk4_step_to_inlined, Dynamics};
use crate::lanes::{Lanes, Width};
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
    // Groups by structure, in first-seen order; the others step alone.
    let mut groups: Vec<(Structure, Vec<usize>)> = Vec::new();
    for (i, job) in jobs.iter_mut().enumerate() {
        match job.stepper.lane_structure(job.t0, job.t1) {
            Some(st) if width != Width::Scalar => match groups.iter_mut().find(|g| g.0 == st) {
                Some(g) => g.1.push(i),
                None => groups.push((st, vec![i])),
            },
            _ => step_alone(job),
        }
    }
    for (st, members) in groups {
        let mut rest = &members[..];
        while !rest.is_empty() {
            let n = [8, 4, 2, 1]
                .into_iter()
                .find(|&n| n <= width.lanes() && n <= rest.len())
                .unwrap_or(1);
            let (now, later) = rest.split_at(n);
            match n {
                8 => dispatch::<8>(st, jobs, now),
                4 => dispatch::<4>(st, jobs, now),
                2 => dispatch::<2>(st, jobs, now),
                _ => step_alone(&mut jobs[now[0]]),
            }
            rest = later;
        }
    }
}

/// The scalar step of one job.
fn step_alone(job: &mut LaneJob<'_>) {
    job.result = job
        .stepper
        .step(job.t0, job.t1, &job.input, &mut *job.loads);
}

/// Runs the group `members` (indices into `jobs`, `N` of them) with the widest code the
/// CPU runs.
fn dispatch<const N: usize>(st: Structure, jobs: &mut [LaneJob<'_>], members: &[usize]) {
    // `members` ascend: pick them in one pass over their range.
    let (first, last) = (members[0], members[members.len() - 1]);
    let mut picked = jobs[first..=last]
        .iter_mut()
        .enumerate()
        .filter(|(i, _)| members.contains(&(first + i)))
        .map(|(_, j)| j);
    let group: [&mut LaneJob<'_>; N] =
        std::array::from_fn(|_| picked.next().expect("N distinct members"));
    #[cfg(target_arch = "x86_64")]
    {
        #[cfg(uamkit_avx512)]
        if N == 8 && Width::detect() == Width::X8 {
            // SAFETY: the CPU has AVX-512F (detected at run time).
            unsafe { step_group_avx512::<N>(st, group) };
            return;
        }
        if N >= 4 && Width::detect().lanes() >= 4 {
            // SAFETY: the CPU has AVX2 (detected at run time).
            unsafe { step_group_avx2::<N>(st, group) };
            return;
        }
    }
    step_group::<N>(st, group);
}

/// [`step_group`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn step_group_avx2<const N: usize>(st: Structure, group: [&mut LaneJob<'_>; N]) {
    step_group::<N>(st, group);
}

/// [`step_group`] compiled for AVX-512F.
#[cfg(all(target_arch = "x86_64", uamkit_avx512))]
#[target_feature(enable = "avx512f")]
unsafe fn step_group_avx512<const N: usize>(st: Structure, group: [&mut LaneJob<'_>; N]) {
    step_group::<N>(st, group);
}

/// One RK4 step of the `N` jobs of `group` (all of structure `st`, each able to run in
/// lanes) in `Lanes<N>`, then each lane's renormalisation, hold and divergence check as
/// in [`Stepper::step`].
#[inline(always)]
fn step_group<const N: usize>(st: Structure, mut group: [&mut LaneJob<'_>; N]) {
    let lanes = |f: &dyn Fn(&LaneJob<'_>) -> f64| -> Lanes<N> {
        Lanes(std::array::from_fn(|l| f(&*group[l])))
    };
    let t0 = lanes(&|j| j.t0);
    let t1 = lanes(&|j| j.t1);
    let thrust = lanes(&|j| j.input.thrust);
    let torque = Vector3::from_fn(|i, _| lanes(&|j| j.input.torque[i]));
    let gravity = lanes(&|j| j.stepper.plant.config().gravity);
    let j_b = Matrix3::from_fn(|r, c| lanes(&|j| j.stepper.plant.j_b()[(r, c)]));
    let states: [SVector<f64, 13>; N] = std::array::from_fn(|l| group[l].stepper.state.to_vector());
    let y0 = SVector::<Lanes<N>, 13>::from_fn(|i, _| Lanes(std::array::from_fn(|l| states[l][i])));
    let payload: [bool; N] =
        std::array::from_fn(|l| group[l].stepper.plant.payload_held(group[l].t0));
    // One arm table shared by every lane: the terms are made in lanes from its sums.
    let table = group[0].stepper.plant.shared_table().cloned().filter(|t| {
        group.iter().all(|j| {
            j.stepper
                .plant
                .shared_table()
                .is_some_and(|u| Arc::ptr_eq(t, u))
        })
    });
    let plant0 = &group[0].stepper.plant;
    let link_masses = plant0.arm().link_masses();
    let mut links = [0.0; MAX_MASSES];
    links[..link_masses.len()].copy_from_slice(link_masses);
    let n_links = link_masses.len();
    let payload_mass: [f64; N] = std::array::from_fn(|l| {
        let p = &group[l].stepper.plant;
        if payload[l] {
            p.payload().mass
        } else {
            0.0
        }
    });
    let body_mass: [f64; N] = std::array::from_fn(|l| group[l].stepper.plant.config().body_mass);
    let y = {
        let mut sys = LaneRhs {
            group: &mut group,
            st,
            gravity,
            j_b: &j_b,
            thrust,
            torque,
            payload,
            terms: MassTerms::zeroed_lanes(),
            keys: [None; N],
            table,
            hint: 0,
            links,
            n_links,
            payload_mass,
            body_mass,
        };
        rk4_step_to_inlined(&mut sys, t0, t1, &y0)
    };
    for (l, job) in group.into_iter().enumerate() {
        let yl = SVector::<f64, 13>::from_fn(|i, _| y[i].0[l]);
        let s = job.stepper.with_hold(State::from_vector(&yl));
        job.result = check_divergence(job.t1, &s, &job.stepper.bounds);
        if job.result.is_ok() {
            job.stepper.state = s;
        }
    }
}

/// The lanes' plant as a [`Dynamics`] system for one step (inputs held, payload phases
/// fixed); the mass terms of each lane gathered when its stage time changes.
struct LaneRhs<'g, 's, 'x, const N: usize> {
    group: &'g mut [&'s mut LaneJob<'x>; N],
    st: Structure,
    gravity: Lanes<N>,
    j_b: &'g Matrix3<Lanes<N>>,
    thrust: Lanes<N>,
    torque: Vector3<Lanes<N>>,
    payload: [bool; N],
    terms: MassTerms<Lanes<N>>,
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

impl<const N: usize> LaneRhs<'_, '_, '_, N> {
    /// Each lane's terms at its time from its own plant (cache, table or kinematics, as
    /// the scalar path), copied into its lane.
    #[inline(always)]
    fn gather_terms(&mut self, t: &Lanes<N>) {
        for l in 0..N {
            let tl = t.0[l];
            let key = tl.to_bits();
            if self.keys[l] != Some(key) {
                let mt = self.group[l]
                    .stepper
                    .plant
                    .mass_terms_ref(tl, self.payload[l]);
                self.terms.set_lane(l, mt);
                self.keys[l] = Some(key);
            }
        }
    }

    /// The terms of every lane at the common time `t` made in lanes from the shared
    /// table's sums; `false` (nothing done) when the lanes' times differ or the table
    /// does not hold `t`.
    #[inline(always)]
    fn shared_terms(&mut self, t: &Lanes<N>) -> bool {
        let key = t.0[0].to_bits();
        if t.0.iter().any(|x| x.to_bits() != key) {
            return false;
        }
        if self.keys.iter().all(|k| *k == Some(key)) {
            return true;
        }
        let Some(table) = &self.table else {
            return false;
        };
        let Some(sums) = table.get(t.0[0], &mut self.hint) else {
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

impl<const N: usize> Dynamics<13, Lanes<N>> for LaneRhs<'_, '_, '_, N> {
    #[inline(always)]
    fn rhs(&mut self, t: Lanes<N>, y: &SVector<Lanes<N>, 13>) -> SVector<Lanes<N>, 13> {
        let zero = Lanes([0.0; N]);
        let mut f_ext = Vector3::from_element(zero);
        let mut tau_ext = Vector3::from_element(zero);
        for l in 0..N {
            let job = &mut *self.group[l];
            // The stage state as the scalar path builds it (not renormalised).
            let v = |i: usize| y[i].0[l];
            let s = State {
                x: Vector3::new(v(0), v(1), v(2)),
                v: Vector3::new(v(3), v(4), v(5)),
                q: UnitQuaternion::new_unchecked(Quaternion::new(v(6), v(7), v(8), v(9))),
                omega: Vector3::new(v(10), v(11), v(12)),
            };
            let tl = t.0[l];
            // The left limit at the end of the step (`LeftLimit` of the scalar step).
            let tq = if tl >= job.t1 { prev_float(job.t1) } else { tl };
            let (f, tau) = job.loads.loads(tq, &s);
            for i in 0..3 {
                f_ext[i].0[l] = f[i];
                tau_ext[i].0[l] = tau[i];
            }
        }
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
