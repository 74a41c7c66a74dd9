//! The controllers' internal state: the dirty derivative of the attitude reference (SPEC
//! §5a, §9.8), the reference it filters, and the bookkeeping methods every controller
//! shares (name, reset, snapshot: [`Snapshot`], [`controller_methods`]).

use crate::math::{Mat3, Vec3};
use crate::{OuterCommand, StateIn, StateOut};

/// The order of output and state update in a [`DirtyDerivative`] step.
///
/// SPEC §5a fixes [`DerivativeForm::OutputFirst`]; the paper does not say which form it
/// used, so the other one is offered for robustness checks of its claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum DerivativeForm {
    /// `Φ̇_k = (Φ_k − z_k)/τ_d`, then `z_{k+1} = z_k + a(Φ_k − z_k)` (SPEC §5a).
    #[default]
    OutputFirst,
    /// `z_{k+1} = z_k + a(Φ_k − z_k)`, then `Φ̇_k = (Φ_k − z_{k+1})/τ_d`: the discrete
    /// form of the filter `τ_d ż = Φ − z` read after its update (smaller by `1 − a`).
    AdvanceFirst,
}

impl crate::catalogue::Choice for DerivativeForm {
    /// The serde names, by discriminant.
    const NAMES: &'static [&'static str] = &["output-first", "advance-first"];

    fn index(self) -> usize {
        self as usize
    }

    fn from_index(index: usize) -> Option<Self> {
        match index {
            0 => Some(DerivativeForm::OutputFirst),
            1 => Some(DerivativeForm::AdvanceFirst),
            _ => None,
        }
    }
}

/// Dirty derivative `Φ̇_r = (Φ_r - z)/τ_d` with `z ← z + a(Φ_r - z)`,
/// `a = 1 - e^{-Δt/τ_d}`, `z(0) = Φ_r(0)`. By default ([`DerivativeForm::OutputFirst`])
/// the output uses the current `z` and the state advances after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirtyDerivative {
    tau: f64,
    form: DerivativeForm,
    z: Option<Vec3>,
}

impl DirtyDerivative {
    /// A filter with time constant `tau` (s), output first (SPEC §5a).
    pub fn new(tau: f64) -> Self {
        DirtyDerivative::with_form(tau, DerivativeForm::OutputFirst)
    }

    /// A filter with time constant `tau` (s) and the given step order.
    pub fn with_form(tau: f64, form: DerivativeForm) -> Self {
        DirtyDerivative { tau, form, z: None }
    }

    /// Forgets the state; the next update re-initialises `z` to its input.
    pub fn reset(&mut self) {
        self.z = None;
    }

    /// The filter state `z` (`None` before the first update), for snapshots.
    pub fn state(&self) -> Option<Vec3> {
        self.z
    }

    /// Restores a state returned by [`DirtyDerivative::state`].
    pub fn set_state(&mut self, z: Option<Vec3>) {
        self.z = z;
    }

    /// Feeds the input `x` (sampled every `dt` s) and returns the derivative estimate.
    pub fn update(&mut self, x: &Vec3, dt: f64) -> Vec3 {
        let z = *self.z.get_or_insert(*x);
        let a = 1.0 - crate::math::exp(-dt / self.tau);
        let next = z + a * (x - z);
        self.z = Some(next);
        match self.form {
            DerivativeForm::OutputFirst => (x - z) / self.tau,
            DerivativeForm::AdvanceFirst => (x - next) / self.tau,
        }
    }
}

/// The attitude reference `Φ_r` (rad) of the last outer update and its dirty derivative
/// `Φ̇_r` (rad/s), kept for the inner loop by the cascades that track Euler angles
/// (baseline, proposed, PID).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AttitudeReference {
    /// The `Φ̇_r` filter.
    pub(crate) deriv: DirtyDerivative,
    /// `Φ_r` of the last outer update, rad (zero before the first).
    pub(crate) att: Vec3,
    /// `Φ̇_r` of the last outer update, rad/s (zero before the first).
    pub(crate) rate: Vec3,
}

impl AttitudeReference {
    /// A reference whose rate is a dirty derivative with time constant `tau` (s).
    pub(crate) fn new(tau: f64, form: DerivativeForm) -> Self {
        AttitudeReference {
            deriv: DirtyDerivative::with_form(tau, form),
            att: Vec3::zeros(),
            rate: Vec3::zeros(),
        }
    }

    /// Feeds the new reference `att` (sampled every `dt` s), keeps it with its rate and
    /// returns the outer command with the collective `thrust` (N).
    pub(crate) fn command(&mut self, thrust: f64, att: Vec3, dt: f64) -> OuterCommand {
        let rate = self.deriv.update(&att, dt);
        self.att = att;
        self.rate = rate;
        OuterCommand {
            thrust,
            attitude: att,
            attitude_rate: rate,
        }
    }
}

/// A part of a controller's internal state, written to and read from a snapshot by the
/// cursors [`StateOut`] and [`StateIn`] (the same values in the same order).
pub(crate) trait Snapshot {
    /// Writes the values.
    fn save(&self, w: &mut StateOut);
    /// Reads what [`Snapshot::save`] wrote.
    fn restore(&mut self, r: &mut StateIn);
}

/// 3 values.
impl Snapshot for Vec3 {
    fn save(&self, w: &mut StateOut) {
        w.vec3(self);
    }
    fn restore(&mut self, r: &mut StateIn) {
        *self = r.vec3();
    }
}

/// `[set, x, y, z]` (all zero when absent).
impl Snapshot for Option<Vec3> {
    fn save(&self, w: &mut StateOut) {
        w.option(*self);
    }
    fn restore(&mut self, r: &mut StateIn) {
        *self = r.option();
    }
}

/// 9 values, column-major.
impl Snapshot for Mat3 {
    fn save(&self, w: &mut StateOut) {
        w.slice(self.as_slice());
    }
    fn restore(&mut self, r: &mut StateIn) {
        *self = Mat3::from_column_slice(r.slice(9));
    }
}

/// The filter state: `[z set, z(3)]`.
impl Snapshot for DirtyDerivative {
    fn save(&self, w: &mut StateOut) {
        self.state().save(w);
    }
    fn restore(&mut self, r: &mut StateIn) {
        self.set_state(r.option());
    }
}

/// `[z set, z(3), Φ_r(3), Φ̇_r(3)]`.
impl Snapshot for AttitudeReference {
    fn save(&self, w: &mut StateOut) {
        self.deriv.save(w);
        self.att.save(w);
        self.rate.save(w);
    }
    fn restore(&mut self, r: &mut StateIn) {
        self.deriv.restore(r);
        self.att.restore(r);
        self.rate.restore(r);
    }
}

/// The bookkeeping methods of a [`Controller`](crate::Controller) impl for a controller
/// built by `Self::new(gains, nominal)` from its fields `gains` and `nominal`: `name`
/// (`$name`), `reset` (back to the state of a new controller with the same gains and
/// model), and the snapshot (`state_len`, `save_state`, `restore_state`) of an internal
/// state of `$len` values made of the listed [`Snapshot`] fields of `self`, in order:
/// saved and restored from one list.
macro_rules! controller_methods {
    ($name:literal; $len:expr; $($($field:ident).+),+ $(,)?) => {
        fn name(&self) -> &str {
            $name
        }

        fn reset(&mut self) {
            *self = Self::new(self.gains.clone(), self.nominal);
        }

        fn state_len(&self) -> usize {
            $len
        }

        fn save_state(&self, out: &mut [f64]) {
            let mut w = $crate::StateOut::new(&mut out[..$len]);
            $($crate::filter::Snapshot::save(&self.$($field).+, &mut w);)+
            debug_assert_eq!(w.len(), $len);
        }

        fn restore_state(&mut self, s: &[f64]) -> $crate::Result<()> {
            $crate::check_state(s, $len)?;
            let mut r = $crate::StateIn::new(s);
            $($crate::filter::Snapshot::restore(&mut self.$($field).+, &mut r);)+
            debug_assert_eq!(r.len(), $len);
            Ok(())
        }
    };
}
pub(crate) use controller_methods;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_rate_converges() {
        // For a ramp x = c k dt the sampled filter settles at the lag e = c dt / a,
        // a = 1 - exp(-dt/tau), so the rate tends to c dt / (a tau) (≈ 1.10 c here).
        let mut f = DirtyDerivative::new(0.05);
        let dt = 0.01;
        let c = Vec3::new(0.3, -0.2, 0.1);
        let mut rate = Vec3::zeros();
        for k in 0..200 {
            rate = f.update(&(c * (k as f64 * dt)), dt);
        }
        let a = 1.0 - (-dt / 0.05_f64).exp();
        let want = c * dt / (a * 0.05);
        assert!((rate - want).norm() < 1e-9, "{rate:?} vs {want:?}");
        let mut g = DirtyDerivative::new(0.05);
        assert_eq!(g.update(&c, dt), Vec3::zeros());
    }

    #[test]
    fn advance_first_is_output_first_times_one_minus_a() {
        // Both forms share the state; the advance-first output is the output-first one
        // read after the update: (x − z − a(x − z))/τ = (1 − a)(x − z)/τ.
        let (tau, dt): (f64, f64) = (0.05, 0.01);
        let a = 1.0 - (-dt / tau).exp();
        let mut f = DirtyDerivative::new(tau);
        let mut g = DirtyDerivative::with_form(tau, DerivativeForm::AdvanceFirst);
        for k in 0..50 {
            let x = Vec3::new((0.1 * k as f64).sin(), 0.02 * k as f64, -1.0);
            let (rf, rg) = (f.update(&x, dt), g.update(&x, dt));
            assert_eq!(f.state(), g.state());
            assert!(
                (rg - rf * (1.0 - a)).norm() <= 1e-12 * (1.0 + rf.norm()),
                "k={k}"
            );
        }
    }
}
