//! The stepper: how the plant state advances over one control step (SPEC §3), for every
//! front end. It owns the plant, its state and the events, and applies the rules
//! that must never differ between the closed loop, `uamkit.Plant` and the FMUs:
//!
//! - a step is split at every event strictly inside it (payload grasp, disturbance steps,
//!   sample knots), and the loads are evaluated so that no RK4 stage sees a jump: a step
//!   ending at a discontinuity sees the left limit there, the next one starts with the
//!   new value;
//! - in ideal-attitude mode the rotation is set to the controller's reference `Φ_r` with
//!   `Ω = 0` and stays frozen inside the RK4 stages and across the step;
//! - after each step the state is checked against the divergence bounds; a diverged
//!   step is not committed (the state stays the last good one).
//!
//! With a torque-actuated arm (`arm.actuation = "torque"`, SPEC §11) the stepper also
//! owns the joint angles and rates (the `13 + 2n` state of [`FloatingState`]) and the
//! joint torque command, held over each step like `(f, τ)`; the same rules apply, with
//! the joint rates also checked against the rate bound.

use nalgebra::{SVector, UnitQuaternion};

use super::clock::{prev_float, Events, SubSteps};
use crate::arm::MAX_JOINTS;
use crate::integrate::{DormandPrince, Stats};
use crate::math::{quat_from_euler, Vec3};
use crate::plant::floating::{
    FloatingInput, FloatingMomentum, FloatingState, FloatingSystem, MAX_DOF, MAX_STATE,
};
use crate::plant::{Input, Loads, Plant, State, StateBounds};
use crate::{Error, Result};

/// Loads seen by the RK4 stages of a step ending at `t_end`: a stage at (or past) the
/// end of the step sees the left limit `t_end⁻`, so a step that ends at a discontinuity
/// never sees the new value, and the next step starts with it.
struct LeftLimit<'a, L: Loads + ?Sized> {
    inner: &'a mut L,
    t_end: f64,
}

impl<L: Loads + ?Sized> Loads for LeftLimit<'_, L> {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        let t = if t >= self.t_end {
            prev_float(self.t_end)
        } else {
            t
        };
        self.inner.loads(t, x)
    }
}

/// Advances `s` from `t0` to `t1` (s) in pieces that end at each event inside and at
/// `t1` (SPEC §3: no RK4 stage sees a discontinuity): `piece(a, b, &s, loads)` steps from
/// `a` to `b` with the loads' left limit at `b`. Where a step splits is decided here only.
fn split_at_events<S, L: Loads + ?Sized>(
    events: &Events,
    t0: f64,
    t1: f64,
    mut s: S,
    loads: &mut L,
    mut piece: impl FnMut(f64, f64, &S, &mut LeftLimit<'_, L>) -> Result<S>,
) -> Result<S> {
    let mut a = t0;
    for &b in events.inside(t0, t1).iter().chain([&t1]) {
        let mut ll = LeftLimit {
            inner: &mut *loads,
            t_end: b,
        };
        s = piece(a, b, &s, &mut ll)?;
        a = b;
    }
    Ok(s)
}

/// The divergence error for state `s` at time `t` (s), if it is out of `bounds`.
pub fn check_divergence(t: f64, s: &State, bounds: &StateBounds) -> Result<()> {
    match s.check(bounds) {
        None => Ok(()),
        Some((variable, value, bound)) => {
            let y = s.to_vector();
            let mut state = [0.0; 13];
            state.copy_from_slice(y.as_slice());
            Err(Error::divergence(t, variable, value, bound, state))
        }
    }
}

/// The divergence error for the joints of `s` at time `t` (s): a joint angle beyond the
/// position bound or a joint rate beyond the rate bound (either not finite).
fn check_joint_divergence(t: f64, s: &FloatingState, bounds: &StateBounds) -> Result<()> {
    for j in 0..s.n {
        for (name, v, bound) in [
            ("theta", s.theta[j], bounds.position),
            ("theta_dot", s.theta_dot[j], bounds.rate),
        ] {
            if !v.is_finite() || v.abs() > bound {
                let y = s.base().to_vector();
                let mut state = [0.0; 13];
                state.copy_from_slice(y.as_slice());
                return Err(Error::divergence(
                    t,
                    format!("{name}[{j}]"),
                    v,
                    bound,
                    state,
                ));
            }
        }
    }
    Ok(())
}

/// The joints of a torque-actuated arm: the full state, the held command and scratch.
#[derive(Debug, Clone)]
struct Joints {
    /// The `13 + 2n` state (its base part mirrored in [`Stepper::state`]).
    state: FloatingState,
    /// The initial joint state (rad, rad/s), restored by [`Stepper::reset`].
    initial: FloatingState,
    /// Commanded joint torques `τ_cmd`, N·m.
    command: [f64; MAX_JOINTS],
    /// Applied joint torques `clamp(τ_cmd, ±τ_max)`, N·m.
    applied: [f64; MAX_JOINTS],
    /// Scratch space of the floating-base equations.
    sys: FloatingSystem,
}

/// The plant, its state and the stepping rules (see the module docs).
#[derive(Debug, Clone)]
pub struct Stepper {
    plant: Plant,
    state: State,
    events: Events,
    bounds: StateBounds,
    /// The attitude held in ideal-attitude mode (`None` until the first reference).
    held: Option<UnitQuaternion<f64>>,
    /// The joints with `arm.actuation = "torque"`.
    joints: Option<Box<Joints>>,
}

impl Stepper {
    /// A stepper for `plant` starting at `initial`, splitting at `events` (to which the
    /// payload grasp time is added) and stopping at `bounds`. Errors if the initial state
    /// is already out of bounds (reported at time `t0`, s).
    pub fn new(
        plant: Plant,
        initial: State,
        events: Vec<f64>,
        t0: f64,
        t_stop: f64,
        bounds: StateBounds,
    ) -> Result<Self> {
        let mut times = events;
        let p = plant.payload();
        if p.mass > 0.0 && p.t_grasp > 0.0 {
            times.push(p.t_grasp);
        }
        check_divergence(t0, &initial, &bounds)?;
        let joints = match plant.floating() {
            None => None,
            Some(fb) => {
                let r = fb.arm().joint_trajectory().eval(t0);
                let n = fb.joint_count();
                let s = FloatingState::new(&initial, &r.q[..n], &r.qd[..n])?;
                check_joint_divergence(t0, &s, &bounds)?;
                Some(Box::new(Joints {
                    state: s,
                    initial: s,
                    command: [0.0; MAX_JOINTS],
                    applied: [0.0; MAX_JOINTS],
                    sys: FloatingSystem::default(),
                }))
            }
        };
        Ok(Stepper {
            plant,
            state: initial,
            events: Events::new(times, t0, t_stop),
            bounds,
            held: None,
            joints,
        })
    }

    /// The current state (the base part of [`Stepper::full_state`] with a
    /// torque-actuated arm).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Starts over from `s`: replaces the state and forgets any held attitude; a
    /// torque-actuated arm restarts from its initial joint state (the reference at the
    /// start time) with zero joint torques.
    pub fn reset(&mut self, s: State) {
        self.state = s;
        self.held = None;
        if let Some(j) = self.joints.as_deref_mut() {
            let init = j.initial;
            j.state = FloatingState {
                x: s.x,
                v: s.v,
                q: s.q,
                omega: s.omega,
                ..init
            };
            j.command = [0.0; MAX_JOINTS];
            j.applied = [0.0; MAX_JOINTS];
        }
    }

    /// Number of torque-actuated joints `n` (0 with a prescribed arm).
    pub fn joint_count(&self) -> usize {
        self.joints.as_ref().map_or(0, |j| j.state.n)
    }

    /// Whether the arm is torque-actuated (the state is `13 + 2n`).
    pub fn actuated(&self) -> bool {
        self.joints.is_some()
    }

    /// The `13 + 2n` state of a torque-actuated arm (`None` with a prescribed arm).
    pub fn full_state(&self) -> Option<&FloatingState> {
        self.joints.as_ref().map(|j| &j.state)
    }

    /// Replaces the `13 + 2n` state of a torque-actuated arm (bit for bit) and forgets
    /// any held attitude. Errors with a prescribed arm, a different joint count, or a
    /// state out of the divergence bounds (reported at `t`, s).
    pub fn set_full_state(&mut self, s: FloatingState, t: f64) -> Result<()> {
        let n = self.joint_count();
        let Some(j) = self.joints.as_deref_mut() else {
            return Err(prescribed_error("a 13 + 2n state"));
        };
        if s.n != n {
            return Err(Error::invalid(
                "state",
                format!("{} entries", s.dimension()),
                format!("{} entries (13 + 2n with n = {n} joints)", 13 + 2 * n),
            ));
        }
        check_divergence(t, &s.base(), &self.bounds)?;
        check_joint_divergence(t, &s, &self.bounds)?;
        j.state = s;
        self.state = s.base();
        self.held = None;
        Ok(())
    }

    /// Sets the joint torque command `τ_cmd` (N·m, one per joint), held over the next
    /// steps until the next call; the drives apply `clamp(τ_cmd, ±τ_max)`. Errors with a
    /// prescribed arm, a wrong length or a non-finite torque (the command is then
    /// unchanged).
    pub fn set_joint_command(&mut self, tau_cmd: &[f64]) -> Result<()> {
        let n = self.joint_count();
        let (Some(j), Some(fb)) = (self.joints.as_deref_mut(), self.plant.floating()) else {
            return Err(prescribed_error("joint torques"));
        };
        if tau_cmd.len() != n {
            return Err(Error::invalid(
                "tau_joint",
                format!("{} torques", tau_cmd.len()),
                format!("{n} torques, one per joint"),
            ));
        }
        if let Some((k, v)) = tau_cmd.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::invalid(
                format!("tau_joint[{k}]"),
                v,
                "a finite torque, N·m",
            ));
        }
        for (k, &c) in tau_cmd.iter().enumerate() {
            j.command[k] = c;
            j.applied[k] = fb.drive(k).apply(c);
        }
        Ok(())
    }

    /// The held joint torque command `τ_cmd`, N·m (empty with a prescribed arm).
    pub fn joint_command(&self) -> &[f64] {
        self.joints
            .as_ref()
            .map_or(&[], |j| &j.command[..j.state.n])
    }

    /// The applied joint torques `clamp(τ_cmd, ±τ_max)`, N·m (empty with a prescribed
    /// arm).
    pub fn joint_torque(&self) -> &[f64] {
        self.joints
            .as_ref()
            .map_or(&[], |j| &j.applied[..j.state.n])
    }

    /// Whether joint `j`'s drive saturates under the held command.
    pub fn joint_saturated(&self, j: usize) -> bool {
        match (self.joints.as_deref(), self.plant.floating()) {
            (Some(js), Some(fb)) if j < js.state.n => fb.drive(j).saturates(js.command[j]),
            _ => false,
        }
    }

    /// Whether joint `j` is beyond one of its soft limits.
    pub fn joint_at_limit(&self, j: usize) -> bool {
        match (self.joints.as_deref(), self.plant.floating()) {
            (Some(js), Some(fb)) if j < js.state.n => fb.drive(j).at_limit(js.state.theta[j]),
            _ => false,
        }
    }

    /// The actuated plant's input for the base input `u` with the held joint torques.
    fn floating_input(&self, u: &Input) -> FloatingInput {
        let mut fi = FloatingInput {
            thrust: u.thrust,
            torque: u.torque,
            ..FloatingInput::default()
        };
        if let Some(j) = self.joints.as_deref() {
            fi.joint_torque = j.applied;
        }
        fi
    }

    /// The `13 + 2n` derivative `[V, V̇, q̇, Ω̇, θ̇, θ̈]` of a torque-actuated arm (zero
    /// beyond `13 + 2n`) at time `t` (s) for the current state, the input `u` and the held
    /// joint torques, with `loads` evaluated at `t`. Errors with a prescribed arm.
    pub fn full_derivative<L: Loads + ?Sized>(
        &mut self,
        t: f64,
        u: &Input,
        loads: &mut L,
    ) -> Result<SVector<f64, MAX_STATE>> {
        let mut fi = self.floating_input(u);
        let (Some(j), Some(fb)) = (self.joints.as_deref_mut(), self.plant.floating()) else {
            return Err(prescribed_error("the 13 + 2n derivative"));
        };
        let (f_ext, tau_ext) = loads.loads(t, &j.state.base());
        fi.force = f_ext;
        fi.ext_torque = tau_ext;
        let held = fb.payload_held(t);
        Ok(fb.derivative(&j.state, &fi, held, &mut j.sys))
    }

    /// Momentum of the whole vehicle at time `t` (s) with a torque-actuated arm (the
    /// payload held from `t_grasp`). Errors with a prescribed arm.
    pub fn full_momentum(&self, t: f64) -> Result<FloatingMomentum> {
        match (self.joints.as_deref(), self.plant.floating()) {
            (Some(j), Some(fb)) => Ok(fb.momentum(&j.state, fb.payload_held(t))),
            _ => Err(prescribed_error("the momentum of the 13 + 2n state")),
        }
    }

    /// The `(6+n) × (6+n)` mass matrix `M` (for `ν = (V (W), Ω (B), θ̇)`, armature
    /// included; the first `6 + n` rows and columns) at time `t` (s) with a
    /// torque-actuated arm. Errors with a prescribed arm.
    pub fn mass_matrix(&mut self, t: f64) -> Result<[[f64; MAX_DOF]; MAX_DOF]> {
        match (self.joints.as_deref_mut(), self.plant.floating()) {
            (Some(j), Some(fb)) => {
                fb.assemble(&j.state, fb.payload_held(t), &mut j.sys);
                Ok(j.sys.mass_matrix())
            }
            _ => Err(prescribed_error("the mass matrix")),
        }
    }

    /// Replaces the state (e.g. restoring a snapshot), bit for bit.
    pub fn set_state(&mut self, s: State) {
        self.state = s;
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, mutably (its mass-term cache).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The events (s).
    pub fn events(&self) -> &Events {
        &self.events
    }

    /// The divergence bounds.
    pub fn bounds(&self) -> &StateBounds {
        &self.bounds
    }

    /// Whether the plant is in ideal-attitude mode.
    pub fn ideal_attitude(&self) -> bool {
        self.plant.config().ideal_attitude
    }

    /// Ideal-attitude mode: sets the attitude to `q(Φ_r)` (ZYX Euler angles, rad) and
    /// `Ω = 0`, held until the next call. Without ideal attitude it does nothing.
    pub fn hold_attitude(&mut self, attitude: &Vec3) {
        if self.ideal_attitude() {
            self.held = Some(quat_from_euler(attitude));
            self.state = self.with_hold(self.state);
        }
    }

    /// `s` with the held attitude (if any) and `Ω = 0`.
    fn with_hold(&self, mut s: State) -> State {
        if let Some(q) = self.held {
            s.q = q;
            s.omega = Vec3::zeros();
        }
        s
    }

    /// `Ẍ` of O (m/s², W) at time `t` (s) for the current state with the input `u` held
    /// and `loads` evaluated at `t`: the translational rows of the plant derivative, for
    /// the accelerometer (SPEC §10). The state is not changed.
    pub fn acceleration<L: Loads + ?Sized>(
        &mut self,
        t: f64,
        u: &Input,
        loads: &mut L,
    ) -> Result<Vec3> {
        if self.joints.is_some() {
            let d = self.full_derivative(t, u, loads)?;
            return Ok(Vec3::new(d[3], d[4], d[5]));
        }
        let s = self.state;
        let (f_ext, tau_ext) = loads.loads(t, &s);
        let d = self.plant.derivative(t, &s, u, &f_ext, &tau_ext)?;
        Ok(Vec3::new(d[3], d[4], d[5]))
    }

    /// `(start, end)` of sub-step `j` of `grid`, s (snapped to the events).
    pub fn substep(&self, grid: &SubSteps, j: u64) -> (f64, f64) {
        grid.bounds(j, &self.events)
    }

    /// `t` snapped to an event within the grid tolerance of a grid of step `h` (s).
    pub fn snap(&self, t: f64, h: f64) -> f64 {
        self.events.snap(t, h)
    }

    /// One step from `t0` to `t1` (s) with the input `u` held and `loads` evaluated at
    /// the RK4 stage times; split at the events inside; then the ideal-attitude hold and
    /// the divergence check at `t1`. On error the state is unchanged.
    pub fn step<L: Loads + ?Sized>(
        &mut self,
        t0: f64,
        t1: f64,
        u: &Input,
        loads: &mut L,
    ) -> Result<()> {
        if self.joints.is_some() {
            return self.step_actuated(t0, t1, u, loads);
        }
        let s = split_at_events(&self.events, t0, t1, self.state, loads, |a, b, s, ll| {
            self.plant.step_to(a, b, s, u, ll)
        })?;
        let s = self.with_hold(s);
        check_divergence(t1, &s, &self.bounds)?;
        self.state = s;
        Ok(())
    }

    /// [`Stepper::step`] with the adaptive Dormand–Prince 5(4) integrator `dp` in place of
    /// RK4 (for accuracy studies: the same splits at the events, left limits of the loads,
    /// ideal-attitude hold and divergence check). Returns the integrator's counters.
    /// Refused with a torque-actuated arm.
    pub fn step_adaptive<L: Loads + ?Sized>(
        &mut self,
        t0: f64,
        t1: f64,
        u: &Input,
        loads: &mut L,
        dp: &DormandPrince,
    ) -> Result<Stats> {
        if self.joints.is_some() {
            return Err(Error::invalid(
                "arm.actuation",
                "\"torque\"",
                "\"prescribed\" for an adaptive step",
            ));
        }
        let mut stats = Stats::default();
        let s = split_at_events(&self.events, t0, t1, self.state, loads, |a, b, s, ll| {
            let (next, st) = self.plant.integrate_adaptive(a, b, s, u, ll, dp)?;
            stats += st;
            Ok(next)
        })?;
        let s = self.with_hold(s);
        check_divergence(t1, &s, &self.bounds)?;
        self.state = s;
        Ok(stats)
    }

    /// [`Stepper::step`] of the `13 + 2n` state of a torque-actuated arm, the joint
    /// torques held (no ideal attitude: the plant refuses it).
    fn step_actuated<L: Loads + ?Sized>(
        &mut self,
        t0: f64,
        t1: f64,
        u: &Input,
        loads: &mut L,
    ) -> Result<()> {
        let fi = self.floating_input(u);
        let (Some(j), Some(fb)) = (self.joints.as_deref_mut(), self.plant.floating()) else {
            return Err(prescribed_error("an actuated step"));
        };
        let s = split_at_events(&self.events, t0, t1, j.state, loads, |a, b, s, ll| {
            fb.step_to(a, b, s, &fi, ll, &mut j.sys)
        })?;
        check_divergence(t1, &s.base(), &self.bounds)?;
        check_joint_divergence(t1, &s, &self.bounds)?;
        j.state = s;
        self.state = s.base();
        Ok(())
    }
}

/// The error of an actuated-arm method on a stepper with a prescribed arm.
fn prescribed_error(what: &str) -> Error {
    Error::invalid(
        "arm.actuation",
        "\"prescribed\"",
        format!("\"torque\" for {what}"),
    )
}

#[cfg(all(test, feature = "scenario"))]
mod tests {
    use super::*;
    use crate::plant::HeldLoads;
    use crate::scenario::Scenario;
    use crate::sim::Setup;

    fn stepper(name: &str) -> Stepper {
        let sc = Scenario::builtin(name).unwrap();
        let setup = Setup::new(&sc).unwrap();
        setup.stepper(sc.duration, StateBounds::default()).unwrap()
    }

    /// Two steppers from `make`: one stepped over [0, 0.021] s in one call, one over
    /// [0, 0.0105] and [0.0105, 0.021] (a grasp at 0.0105 s), both with the input `u`.
    pub(super) fn stepped_whole_and_split(
        make: impl Fn() -> Stepper,
        u: &Input,
    ) -> (Stepper, Stepper) {
        let mut one = make();
        one.step(0.0, 0.021, u, &mut HeldLoads::default()).unwrap();
        let mut two = make();
        for (t0, t1) in [(0.0, 0.0105), (0.0105, 0.021)] {
            two.step(t0, t1, u, &mut HeldLoads::default()).unwrap();
        }
        (one, two)
    }

    #[test]
    fn a_step_across_the_grasp_is_split_there() {
        // Stepping [0, 2 t_g] in one call equals stepping [0, t_g] and [t_g, 2 t_g].
        let mut sc = Scenario::builtin("hover").unwrap();
        sc.payload.mass = 0.5;
        sc.payload.t_grasp = 0.0105;
        let setup = Setup::new(&sc).unwrap();
        let make = || {
            Stepper::new(
                setup.plant.clone(),
                setup.initial,
                vec![],
                0.0,
                1.0,
                StateBounds::default(),
            )
            .unwrap()
        };
        let u = Input {
            thrust: 25.0,
            torque: Vec3::new(0.01, -0.02, 0.0),
        };
        let (one, two) = stepped_whole_and_split(make, &u);
        assert_eq!(one.state(), two.state());
        // Not split, the step would hold the payload over none of it: a different state.
        let mut plant = setup.plant.clone();
        let unsplit = plant
            .step_to(0.0, 0.021, &setup.initial, &u, &mut HeldLoads::default())
            .unwrap();
        assert_ne!(&unsplit, one.state());
    }

    #[test]
    fn a_step_ending_at_a_jump_sees_the_left_limit() {
        struct Jump;
        impl Loads for Jump {
            fn loads(&mut self, t: f64, _x: &State) -> (Vec3, Vec3) {
                let f = if t >= 0.01 { 100.0 } else { 0.0 };
                (Vec3::new(f, 0.0, 0.0), Vec3::zeros())
            }
        }
        let mut st = stepper("hover");
        let u = Input {
            thrust: 0.0,
            torque: Vec3::zeros(),
        };
        st.step(0.0, 0.01, &u, &mut Jump).unwrap();
        // No stage saw the 100 N: the x velocity is exactly zero.
        assert_eq!(st.state().v.x, 0.0);
        st.step(0.01, 0.02, &u, &mut Jump).unwrap();
        assert!(st.state().v.x > 0.0);
    }

    #[test]
    fn the_left_limit_is_just_below_the_end_of_the_step() {
        // The float just below t: nothing lies between it and t.
        for t in [1.0, 0.01, 1e-300, -1.0, -0.01, 123.456] {
            let p = prev_float(t);
            assert!(p < t, "{t}");
            assert_eq!(f64::from_bits(p.to_bits().wrapping_add(1)).max(t), t, "{t}");
            assert!(t - p <= t.abs() * f64::EPSILON, "{t}");
        }
        let p = prev_float(0.0);
        assert!(p < 0.0 && p > -1e-300, "{p}");
        // A step that ends at a jump at t = 0 (a start before 0: an FMU's negative start
        // time) sees the value before it, like any other.
        struct JumpAtZero;
        impl Loads for JumpAtZero {
            fn loads(&mut self, t: f64, _x: &State) -> (Vec3, Vec3) {
                let f = if t >= 0.0 { 100.0 } else { 0.0 };
                (Vec3::new(f, 0.0, 0.0), Vec3::zeros())
            }
        }
        let sc = Scenario::builtin("hover").unwrap();
        let setup = Setup::new(&sc).unwrap();
        let mut st = Stepper::new(
            setup.plant,
            setup.initial,
            vec![],
            -0.01,
            1.0,
            StateBounds::default(),
        )
        .unwrap();
        let u = Input {
            thrust: 0.0,
            torque: Vec3::zeros(),
        };
        st.step(-0.01, 0.0, &u, &mut JumpAtZero).unwrap();
        assert_eq!(st.state().v.x, 0.0);
        st.step(0.0, 0.01, &u, &mut JumpAtZero).unwrap();
        assert!(st.state().v.x > 0.0);
    }

    #[test]
    fn divergence_is_reported_and_not_committed() {
        let mut st = stepper("hover");
        let before = *st.state();
        let u = Input {
            thrust: 1e7,
            torque: Vec3::zeros(),
        };
        match st.step(0.0, 0.01, &u, &mut HeldLoads::default()) {
            Err(Error::Divergence {
                t, variable, state, ..
            }) => {
                assert_eq!(t, 0.01);
                assert_eq!(variable, "V[2]");
                assert!(state[5] > 1e3, "the state at the divergence: {state:?}");
            }
            other => panic!("expected divergence, got {other:?}"),
        }
        assert_eq!(st.state(), &before);
    }

    #[test]
    fn ideal_attitude_holds_the_reference_through_the_step() {
        let mut sc = Scenario::builtin("hover").unwrap();
        sc.plant.ideal_attitude = true;
        let setup = Setup::new(&sc).unwrap();
        let mut st = Stepper::new(
            setup.plant,
            setup.initial,
            vec![],
            0.0,
            1.0,
            StateBounds::default(),
        )
        .unwrap();
        let att = Vec3::new(0.1, -0.05, 0.2);
        st.hold_attitude(&att);
        let u = Input {
            thrust: 20.0,
            torque: Vec3::new(1.0, 1.0, 1.0),
        };
        st.step(0.0, 0.01, &u, &mut HeldLoads::default()).unwrap();
        assert_eq!(st.state().q, quat_from_euler(&att));
        assert_eq!(st.state().omega, Vec3::zeros());
        // Tilted thrust accelerates sideways.
        assert!(st.state().v.xy().norm() > 0.0);
    }
}

#[cfg(all(test, feature = "scenario"))]
mod actuated_tests;

mod lanes;
pub use lanes::{step_lanes, step_lanes_into, LaneJob};
