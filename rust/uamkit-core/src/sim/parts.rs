//! The open parts of the loop: the position reference and the external loads are
//! traits, so a Rust user plugs in their own without editing an enum. The scenario's
//! [`Trajectory`] and [`Disturbance`] are just the built-in implementations.

use crate::disturbance::Disturbance;
use crate::math::Vec3;
use crate::plant::{HeldLoads, Loads, State};
use crate::trajectory::{RefPoint, Trajectory};

/// A position reference: `X_d`, `Ẋ_d`, `Ẍ_d` (W) and `ψ_d` at time `t` (s).
pub trait Reference {
    /// The reference at time `t`, s.
    fn at(&mut self, t: f64) -> RefPoint;
}

impl Reference for Trajectory {
    fn at(&mut self, t: f64) -> RefPoint {
        self.eval(t)
    }
}

/// Any `FnMut(t) -> RefPoint` is a reference.
impl<F: FnMut(f64) -> RefPoint> Reference for F {
    fn at(&mut self, t: f64) -> RefPoint {
        self(t)
    }
}

/// External loads for the loop: [`Loads`] (evaluated at the RK4 stage times) plus the
/// times at which they jump, where the loop ends a step (SPEC §3).
pub trait LoadModel: Loads {
    /// Times (s) at which the loads or their slope jump; empty for continuous loads.
    fn events(&self) -> Vec<f64> {
        Vec::new()
    }
}

impl Loads for Disturbance {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        (self.force(t, &x.v), self.torque(t))
    }
}

impl LoadModel for Disturbance {
    fn events(&self) -> Vec<f64> {
        self.breakpoints()
    }
}

impl LoadModel for HeldLoads {}

/// Loads given by a function `(t, state) -> (F_ext in W, N; τ_ext in B, N·m)`, continuous
/// unless events are listed.
#[derive(Debug, Clone)]
pub struct FnLoads<F> {
    f: F,
    events: Vec<f64>,
}

impl<F: FnMut(f64, &State) -> (Vec3, Vec3)> FnLoads<F> {
    /// Loads from `f`, with the times (s) at which they jump.
    pub fn new(f: F, events: Vec<f64>) -> Self {
        FnLoads { f, events }
    }
}

impl<F: FnMut(f64, &State) -> (Vec3, Vec3)> Loads for FnLoads<F> {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        (self.f)(t, x)
    }
}

impl<F: FnMut(f64, &State) -> (Vec3, Vec3)> LoadModel for FnLoads<F> {
    fn events(&self) -> Vec<f64> {
        self.events.clone()
    }
}
