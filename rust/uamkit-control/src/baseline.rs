//! The baseline "\[23\]" (SPEC §5b) — our documented reconstruction: the paper publishes
//! no equations for it. An adaptive sliding-mode cascade without attitude decoupling
//! (near-hover attitude map that ignores the disturbance estimate), without a command
//! filter, and with an adaptive lumped-moment estimate instead of the DOB.

use crate::catalogue::{Rule, Tune};
use crate::filter::AttitudeReference;
use crate::math::{sin_cos, Vec3};
use crate::proposed::sliding_surface;
use crate::{
    Controller, DerivativeForm, Estimates, Measured, Nominal, OuterCommand, RefPoint, Result,
};

crate::gains! {
    /// Gains of [`Baseline`] — the proposed controller's, as the paper states (tuning
    /// ranges: those of the proposed controller's shared gains).
    pub struct BaselineGains {
        /// `Λ` diagonal, 1/s.
        lambda: vector = [3.0; 3], "1/s", Rule::Positive, Tune::log(0.3, 30.0);
        /// `ρ1`.
        rho1: float = 0.6, "", Rule::Positive, Tune::log(0.06, 6.0);
        /// `ε`.
        epsilon: float = 0.1, "", Rule::Positive, Tune::log(0.01, 1.0);
        /// `Λ_Φ` diagonal (= k1), 1/s.
        lambda_att: vector = [6.0; 3], "1/s", Rule::Positive, Tune::log(0.6, 60.0);
        /// `K_Φ` diagonal (= k2), N·m·s/rad.
        k_att: vector = [6.0; 3], "N·m·s/rad", Rule::Positive, Tune::log(0.6, 60.0);
        /// `ξ`: adaptation rate.
        xi: float = 0.02, "", Rule::NonNegative, Tune::log(0.002, 0.2);
        /// `τ_d`: dirty-derivative time constant, s.
        tau_d: float = 0.05, "s", Rule::Positive, Tune::log(0.01, 0.25);
        /// Step order of the `Φ̇_r` dirty derivative (default: output first, SPEC §5a).
        derivative_form: (choice DerivativeForm) = DerivativeForm::OutputFirst, "",
            Rule::Any, Tune::OPTION;
    }
}

/// The reconstructed baseline controller (SPEC §5b).
#[derive(Debug, Clone)]
pub struct Baseline {
    gains: BaselineGains,
    nominal: Nominal,
    /// `Φ_0` and `Φ̇_0` of the last outer update.
    reference: AttitudeReference,
    /// Lumped position-disturbance estimate `d̂`, m/s² (W).
    d_hat: Vec3,
    /// Lumped moment estimate `τ̂`, N·m (B).
    tau_hat: Vec3,
}

impl Baseline {
    /// A controller with the given gains for the nominal model.
    pub fn new(gains: BaselineGains, nominal: Nominal) -> Self {
        let reference = AttitudeReference::new(gains.tau_d, gains.derivative_form);
        Baseline {
            gains,
            nominal,
            reference,
            d_hat: Vec3::zeros(),
            tau_hat: Vec3::zeros(),
        }
    }
}

impl Baseline {
    /// Number of values of the internal state ([`Controller::state_len`]):
    /// `[z set, z(3), Φ_0(3), Φ̇_0(3), d̂(3), τ̂(3)]`.
    pub const STATE_LEN: usize = 16;

    /// The gains.
    pub fn gains(&self) -> &BaselineGains {
        &self.gains
    }
}

impl Controller for Baseline {
    crate::filter::controller_methods!("baseline"; Self::STATE_LEN; reference, d_hat, tau_hat);

    fn outer(&mut self, meas: &Measured, r: &RefPoint, dt: f64) -> Result<OuterCommand> {
        let g = &self.gains;
        let m = self.nominal.mass;
        let grav = self.nominal.gravity;
        let (s, lambda_delta_dot) = sliding_surface(&g.lambda, meas, r);
        let a0 = r.acc - lambda_delta_dot - (g.rho1 * g.rho1 / g.epsilon) * s;
        let thrust = m * (a0 - self.d_hat + Vec3::new(0.0, 0.0, grav)).norm();
        let (sp, cp) = sin_cos(r.yaw);
        let att = Vec3::new(
            (a0.x * sp - a0.y * cp) / grav,
            (a0.x * cp + a0.y * sp) / grav,
            r.yaw,
        );
        self.d_hat += dt * g.xi * m * s;
        Ok(self.reference.command(thrust, att, dt))
    }

    fn inner(&mut self, meas: &Measured, dt: f64) -> Result<Vec3> {
        let g = &self.gains;
        let m = self.nominal.mass;
        let j = self.nominal.inertia;
        let lam = Vec3::from(g.lambda_att);
        let k = Vec3::from(g.k_att);
        let e = meas.euler - self.reference.att;
        let e_dot = meas.omega - self.reference.rate;
        let s_att = e_dot + lam.component_mul(&e);
        let jw = j.component_mul(&meas.omega);
        let tau = j.component_mul(&(-lam.component_mul(&e_dot))) + meas.omega.cross(&jw)
            - self.tau_hat
            - k.component_mul(&s_att);
        self.tau_hat += dt * g.xi * m * m * s_att;
        Ok(tau)
    }

    fn estimates(&self) -> Estimates {
        Estimates {
            moment: self.tau_hat,
            internal: self.d_hat,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{measured, nominal};

    #[test]
    fn level_hover_and_adaptation_sign() {
        let nominal = nominal();
        let mut c = Baseline::new(BaselineGains::default(), nominal);
        let mut meas = measured(Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
        let out = c
            .outer(&meas, &RefPoint::fixed(Vec3::zeros(), 0.0), 0.01)
            .unwrap();
        assert!((out.thrust - 2.9 * 9.81).abs() < 1e-12);
        assert_eq!(c.inner(&meas, 0.001).unwrap(), Vec3::zeros());
        // A persistent positive roll error grows τ̂_1 and lowers the roll torque.
        meas.euler.x = 0.1;
        let t1 = c.inner(&meas, 0.001).unwrap();
        let t2 = c.inner(&meas, 0.001).unwrap();
        assert!(c.estimates().moment.x > 0.0);
        assert!(t2.x < t1.x);
        let mut d = Baseline::new(BaselineGains::default(), nominal);
        let mut s = [0.0; Baseline::STATE_LEN];
        c.save_state(&mut s);
        d.restore_state(&s).unwrap();
        let mut s2 = [1.0; Baseline::STATE_LEN];
        d.save_state(&mut s2);
        assert_eq!(s, s2);
        assert_eq!(
            d.inner(&meas, 0.001).unwrap(),
            c.inner(&meas, 0.001).unwrap()
        );
    }
}
