//! `computed-torque` (SPEC §11): inverse dynamics on the nominal joint-space model,
//! `τ_cmd = M̂_aa(θ_m) (θ̈_r + K_p e + K_d ė) + n̂(θ_m, θ̇_m) + ĝ`, `e = θ_r − θ_m`.

use super::{command, ArmController, JointInput, ModelTerms, MAX_ARM_JOINTS};
use crate::catalogue::{Rule, Tune};
use crate::Result;

crate::gains! {
    /// Gains of [`ComputedTorque`], scalars applied to every joint: with the true model
    /// every joint error obeys `ë + 2ζω_n ė + ω_n² e = 0`, i.e. `K_p = ω_n²`,
    /// `K_d = 2 ζ ω_n`. Defaults (`docs/controllers.md`): the bandwidth and damping
    /// [`JointPd`](super::JointPd)'s defaults are sized for, `ω_n` = 20 rad/s and `ζ` = 1,
    /// so the two laws are compared at the same closed-loop speed. Tuning ranges:
    /// `ω_n` a decade either side (log), `ζ` 0.3–2 (linear).
    pub struct ComputedTorqueGains {
        /// `ω_n`: natural frequency of the joint error dynamics, rad/s (`K_p = ω_n²`).
        omega_n: float = 20.0, "rad/s", Rule::Positive, Tune::log(2.0, 200.0);
        /// `ζ`: damping ratio of the joint error dynamics (`K_d = 2 ζ ω_n`).
        zeta: float = 1.0, "1", Rule::NonNegative, Tune::linear(0.3, 2.0);
    }
}

/// Computed-torque control on the nominal model (SPEC §11):
/// `τ_cmd = M̂_aa (θ̈_r + K_p e + K_d ė) + n̂ + ĝ`, `e = θ_r − θ_m`, `ė = θ̇_r − θ̇_m`,
/// `K_p = ω_n²`, `K_d = 2 ζ ω_n` ([`ComputedTorqueGains`]); reads
/// [`ModelTerms::Full`]. Stateless.
#[derive(Debug, Clone)]
pub struct ComputedTorque {
    gains: ComputedTorqueGains,
}

impl ComputedTorque {
    /// A controller with the given gains (check them first with
    /// [`ComputedTorqueGains::validate`]).
    pub fn new(gains: ComputedTorqueGains) -> Self {
        ComputedTorque { gains }
    }

    /// The gains.
    pub fn gains(&self) -> &ComputedTorqueGains {
        &self.gains
    }

    /// `K_p = ω_n²`, 1/s².
    pub fn k_p(&self) -> f64 {
        self.gains.omega_n * self.gains.omega_n
    }

    /// `K_d = 2 ζ ω_n`, 1/s.
    pub fn k_d(&self) -> f64 {
        2.0 * self.gains.zeta * self.gains.omega_n
    }
}

impl ArmController for ComputedTorque {
    fn reset(&mut self) {}

    fn model_terms(&self) -> ModelTerms {
        ModelTerms::Full
    }

    fn update(&mut self, input: &JointInput, _dt: f64, tau_cmd: &mut [f64]) -> Result<()> {
        let (meas, reference, model) = (&input.meas, &input.reference, &input.model);
        let (k_p, k_d) = (self.k_p(), self.k_d());
        command(model, tau_cmd, |n, tau_cmd| {
            // The commanded joint acceleration `a = θ̈_r + K_p e + K_d ė`, rad/s².
            let mut a = [0.0; MAX_ARM_JOINTS];
            for (j, a) in a[..n].iter_mut().enumerate() {
                *a = reference.theta_ddot[j]
                    + k_p * (reference.theta[j] - meas.theta[j])
                    + k_d * (reference.theta_dot[j] - meas.theta_dot[j]);
            }
            for (i, tau) in tau_cmd.iter_mut().enumerate() {
                let m_a: f64 = model.inertia[i][..n]
                    .iter()
                    .zip(&a[..n])
                    .map(|(m, a)| m * a)
                    .sum();
                *tau = m_a + model.velocity[i] + model.gravity[i];
            }
        })
    }
}
