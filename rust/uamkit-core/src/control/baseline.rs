//! The baseline "\[23\]" (SPEC §5b) — our documented reconstruction: the paper publishes
//! no equations for it. An adaptive sliding-mode cascade without attitude decoupling
//! (near-hover attitude map that ignores the disturbance estimate), without a command
//! filter, and with an adaptive lumped-moment estimate instead of the DOB.

use serde::{Deserialize, Serialize};

use super::{
    check_non_negative, check_positive, Controller, DirtyDerivative, Estimates, Measured, Nominal,
    OuterCommand,
};
use crate::math::Vec3;
use crate::trajectory::RefPoint;
use crate::Result;

/// Gains of [`Baseline`] — the proposed controller's, as the paper states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaselineGains {
    /// `Λ` diagonal, 1/s.
    pub lambda: [f64; 3],
    /// `ρ1`.
    pub rho1: f64,
    /// `ε`.
    pub epsilon: f64,
    /// `Λ_Φ` diagonal (= k1), 1/s.
    pub lambda_att: [f64; 3],
    /// `K_Φ` diagonal (= k2), N·m·s/rad.
    pub k_att: [f64; 3],
    /// `ξ`: adaptation rate.
    pub xi: f64,
    /// `τ_d`: dirty-derivative time constant, s.
    pub tau_d: f64,
}

impl Default for BaselineGains {
    fn default() -> Self {
        BaselineGains {
            lambda: [3.0; 3],
            rho1: 0.6,
            epsilon: 0.1,
            lambda_att: [6.0; 3],
            k_att: [6.0; 3],
            xi: 0.02,
            tau_d: 0.05,
        }
    }
}

impl BaselineGains {
    /// Checks every gain; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        for i in 0..3 {
            check_positive(&format!("{field}.lambda[{i}]"), self.lambda[i])?;
            check_positive(&format!("{field}.lambda_att[{i}]"), self.lambda_att[i])?;
            check_positive(&format!("{field}.k_att[{i}]"), self.k_att[i])?;
        }
        check_positive(&format!("{field}.rho1"), self.rho1)?;
        check_positive(&format!("{field}.epsilon"), self.epsilon)?;
        check_non_negative(&format!("{field}.xi"), self.xi)?;
        check_positive(&format!("{field}.tau_d"), self.tau_d)
    }
}

/// The reconstructed baseline controller (SPEC §5b).
#[derive(Debug, Clone)]
pub struct Baseline {
    gains: BaselineGains,
    nominal: Nominal,
    deriv: DirtyDerivative,
    att_ref: Vec3,
    att_ref_rate: Vec3,
    /// Lumped position-disturbance estimate `d̂`, m/s² (W).
    d_hat: Vec3,
    /// Lumped moment estimate `τ̂`, N·m (B).
    tau_hat: Vec3,
}

impl Baseline {
    /// A controller with the given gains for the nominal model.
    pub fn new(gains: BaselineGains, nominal: Nominal) -> Self {
        let deriv = DirtyDerivative::new(gains.tau_d);
        Baseline {
            gains,
            nominal,
            deriv,
            att_ref: Vec3::zeros(),
            att_ref_rate: Vec3::zeros(),
            d_hat: Vec3::zeros(),
            tau_hat: Vec3::zeros(),
        }
    }
}

impl Baseline {
    /// Number of values in [`Baseline::internal_state`].
    pub const STATE_LEN: usize = 16;

    /// The whole internal state as numbers, for snapshots (e.g. FMU state
    /// serialisation): `[z set, z(3), Φ_0(3), Φ̇_0(3), d̂(3), τ̂(3)]`.
    pub fn internal_state(&self) -> [f64; Self::STATE_LEN] {
        let mut out = [0.0; Self::STATE_LEN];
        super::proposed::put_option(&mut out[0..4], self.deriv.state());
        out[4..7].copy_from_slice(self.att_ref.as_slice());
        out[7..10].copy_from_slice(self.att_ref_rate.as_slice());
        out[10..13].copy_from_slice(self.d_hat.as_slice());
        out[13..16].copy_from_slice(self.tau_hat.as_slice());
        out
    }

    /// Restores a state returned by [`Baseline::internal_state`].
    pub fn set_internal_state(&mut self, s: &[f64; Self::STATE_LEN]) {
        self.deriv.set_state(super::proposed::get_option(&s[0..4]));
        self.att_ref = Vec3::new(s[4], s[5], s[6]);
        self.att_ref_rate = Vec3::new(s[7], s[8], s[9]);
        self.d_hat = Vec3::new(s[10], s[11], s[12]);
        self.tau_hat = Vec3::new(s[13], s[14], s[15]);
    }
}

impl Controller for Baseline {
    fn name(&self) -> &str {
        "baseline"
    }

    fn reset(&mut self) {
        self.deriv.reset();
        self.att_ref = Vec3::zeros();
        self.att_ref_rate = Vec3::zeros();
        self.d_hat = Vec3::zeros();
        self.tau_hat = Vec3::zeros();
    }

    fn outer(&mut self, meas: &Measured, r: &RefPoint, dt: f64) -> Result<OuterCommand> {
        let g = &self.gains;
        let m = self.nominal.mass;
        let grav = self.nominal.gravity;
        let lambda = Vec3::from(g.lambda);
        let delta = meas.x - r.pos;
        let delta_dot = meas.v - r.vel;
        let s = delta_dot + lambda.component_mul(&delta);
        let a0 = r.acc - lambda.component_mul(&delta_dot) - (g.rho1 * g.rho1 / g.epsilon) * s;
        let thrust = m * (a0 - self.d_hat + Vec3::new(0.0, 0.0, grav)).norm();
        let (sp, cp) = r.yaw.sin_cos();
        let att = Vec3::new(
            (a0.x * sp - a0.y * cp) / grav,
            (a0.x * cp + a0.y * sp) / grav,
            r.yaw,
        );
        let rate = self.deriv.update(&att, dt);
        self.d_hat += dt * g.xi * m * s;
        self.att_ref = att;
        self.att_ref_rate = rate;
        Ok(OuterCommand {
            thrust,
            attitude: att,
            attitude_rate: rate,
        })
    }

    fn inner(&mut self, meas: &Measured, dt: f64) -> Result<Vec3> {
        let g = &self.gains;
        let m = self.nominal.mass;
        let j = self.nominal.inertia;
        let lam = Vec3::from(g.lambda_att);
        let k = Vec3::from(g.k_att);
        let e = meas.euler - self.att_ref;
        let e_dot = meas.omega - self.att_ref_rate;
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
    use crate::math::quat_from_euler;

    #[test]
    fn level_hover_and_adaptation_sign() {
        let nominal = Nominal {
            mass: 2.9,
            inertia: Vec3::new(0.0211, 0.0219, 0.0366),
            gravity: 9.81,
        };
        let mut c = Baseline::new(BaselineGains::default(), nominal);
        let mut meas = Measured {
            t: 0.0,
            x: Vec3::zeros(),
            v: Vec3::zeros(),
            q: quat_from_euler(&Vec3::zeros()),
            euler: Vec3::zeros(),
            omega: Vec3::zeros(),
        };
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
        d.set_internal_state(&c.internal_state());
        assert_eq!(d.internal_state(), c.internal_state());
        assert_eq!(
            d.inner(&meas, 0.001).unwrap(),
            c.inner(&meas, 0.001).unwrap()
        );
    }
}
