//! `joint-pd` (SPEC §11, the default arm controller): joint PD with gravity compensation,
//! `τ_cmd = K_p (θ_r − θ_m) + K_d (θ̇_r − θ̇_m) + ĝ(θ_m, q_m)`.

use super::{command, ArmController, JointInput, ModelTerms};
use crate::catalogue::{Rule, Tune};
use crate::Result;

/// The largest joint-space inertia of the paper arm, kg·m²: joint 1 (about `z1`) with
/// links 2–3 stretched out along `x1` and the paper's 1 kg payload at `o4`
/// (SPEC §2: point masses 0.05, 0.08, 0.09 kg at the midpoints of `o1–o2`, `o2–o3`,
/// `o3–o4`, i.e. 0.03, 0.06 + 0.04 and 0.06 + 0.08 + 0.015 m from the axis; the payload
/// 0.06 + 0.08 + 0.03 m from it). Armature not included.
pub const PAPER_JOINT_INERTIA: f64 =
    0.05 * 0.03 * 0.03 + 0.08 * 0.10 * 0.10 + 0.09 * 0.155 * 0.155 + 1.0 * 0.17 * 0.17;

/// The closed-loop bandwidth the default [`JointPdGains`] are sized for on the joint of
/// inertia [`PAPER_JOINT_INERTIA`], rad/s (≈ 3.2 Hz: fifty times slower than the 1 kHz
/// update, far faster than the paper's Eq. 48 joint motion of 0.01π–0.012π rad/s).
pub const PD_BANDWIDTH: f64 = 20.0;

/// The damping ratio the default [`JointPdGains`] are sized for (critical: no overshoot
/// into joint limits).
pub const PD_DAMPING: f64 = 1.0;

crate::gains! {
    /// Gains of [`JointPd`], scalars applied to every joint. Defaults (`docs/controllers.md`):
    /// `K_p = I ω²`, `K_d = 2 ζ ω I` for the paper arm's largest joint inertia
    /// `I` = [`PAPER_JOINT_INERTIA`] ≈ 0.0319 kg·m², bandwidth `ω` = [`PD_BANDWIDTH`] =
    /// 20 rad/s and damping `ζ` = [`PD_DAMPING`] = 1, rounded: 12.8 N·m/rad and
    /// 1.28 N·m·s/rad. Joints of smaller inertia are then faster and over-damped; a servo's
    /// armature `I_a` (not in `I`) lowers the bandwidth by `√(I/(I + I_a))`. Held over the
    /// update period `dt`, the damping needs `K_d dt / I_jj < 2` on every joint (armature
    /// included): `I_jj > 6.4e-4 kg·m²` at 1 kHz. Tuning ranges: a decade either side (log).
    pub struct JointPdGains {
        /// `K_p`: joint stiffness, N·m/rad (torque per rad of `θ_r − θ_m`).
        k_p: float = 12.8, "N·m/rad", Rule::Positive, Tune::log(1.28, 128.0);
        /// `K_d`: joint damping, N·m·s/rad (torque per rad/s of `θ̇_r − θ̇_m`).
        k_d: float = 1.28, "N·m·s/rad", Rule::NonNegative, Tune::log(0.128, 12.8);
        /// Gravity compensation `ĝ` on (off: the pure PD law, no model terms read).
        gravity_compensation: switch = true, "", Rule::Any, Tune::OPTION;
    }
}

/// Joint PD with gravity compensation (SPEC §11):
/// `τ_cmd,j = K_p (θ_r,j − θ_m,j) + K_d (θ̇_r,j − θ̇_m,j) + ĝ_j`, with `ĝ` the caller's
/// [`JointModel::gravity`] when [`JointPdGains::gravity_compensation`] is on
/// ([`ModelTerms::Gravity`]), else 0 ([`ModelTerms::None`]). Stateless.
#[derive(Debug, Clone)]
pub struct JointPd {
    gains: JointPdGains,
}

impl JointPd {
    /// A controller with the given gains (check them first with
    /// [`JointPdGains::validate`]).
    pub fn new(gains: JointPdGains) -> Self {
        JointPd { gains }
    }

    /// The gains.
    pub fn gains(&self) -> &JointPdGains {
        &self.gains
    }
}

impl ArmController for JointPd {
    fn reset(&mut self) {}

    fn model_terms(&self) -> ModelTerms {
        if self.gains.gravity_compensation {
            ModelTerms::Gravity
        } else {
            ModelTerms::None
        }
    }

    fn update(&mut self, input: &JointInput, _dt: f64, tau_cmd: &mut [f64]) -> Result<()> {
        let (meas, reference, model) = (&input.meas, &input.reference, &input.model);
        let g = &self.gains;
        command(model, tau_cmd, |_, tau_cmd| {
            for (j, tau) in tau_cmd.iter_mut().enumerate() {
                let pd = g.k_p * (reference.theta[j] - meas.theta[j])
                    + g.k_d * (reference.theta_dot[j] - meas.theta_dot[j]);
                *tau = if g.gravity_compensation {
                    pd + model.gravity[j]
                } else {
                    pd
                };
            }
        })
    }
}
