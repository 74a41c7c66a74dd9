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

use nalgebra::UnitQuaternion;

use super::clock::{prev_float, Events, SubSteps};
use crate::math::{quat_from_euler, Vec3};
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

/// The plant, its state and the stepping rules (see the module docs).
#[derive(Debug, Clone)]
pub struct Stepper {
    plant: Plant,
    state: State,
    events: Events,
    bounds: StateBounds,
    /// The attitude held in ideal-attitude mode (`None` until the first reference).
    held: Option<UnitQuaternion<f64>>,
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
        Ok(Stepper {
            plant,
            state: initial,
            events: Events::new(times, t0, t_stop),
            bounds,
            held: None,
        })
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Starts over from `s`: replaces the state and forgets any held attitude.
    pub fn reset(&mut self, s: State) {
        self.state = s;
        self.held = None;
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
        let mut s = self.state;
        let mut a = t0;
        for &b in self.events.inside(t0, t1).iter().chain([&t1]) {
            let mut ll = LeftLimit {
                inner: &mut *loads,
                t_end: b,
            };
            s = self.plant.step_to(a, b, &s, u, &mut ll)?;
            a = b;
        }
        let s = self.with_hold(s);
        check_divergence(t1, &s, &self.bounds)?;
        self.state = s;
        Ok(())
    }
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
        Stepper::new(
            setup.plant,
            setup.initial,
            setup.disturbance.breakpoints(),
            0.0,
            sc.duration,
            StateBounds::default(),
        )
        .unwrap()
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
        let mut one = make();
        one.step(0.0, 0.021, &u, &mut HeldLoads::default()).unwrap();
        let mut two = make();
        two.step(0.0, 0.0105, &u, &mut HeldLoads::default())
            .unwrap();
        two.step(0.0105, 0.021, &u, &mut HeldLoads::default())
            .unwrap();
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
