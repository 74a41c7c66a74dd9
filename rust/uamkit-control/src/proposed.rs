//! The paper's proposed controller (SPEC §5a): sliding-mode position loop with a
//! saturated robust term and attitude decoupling; command-filtered adaptive attitude
//! loop with a disturbance observer (DOB).

use crate::catalogue::{Rule, Tune};
use crate::filter::AttitudeReference;
use crate::math::{decoupled_attitude, exp, Vec3};
use crate::{
    sgn, Controller, DerivativeForm, Estimates, Measured, Nominal, OuterCommand, RefPoint, Result,
};

crate::gains! {
    /// Gains and switches of [`Proposed`] (defaults: paper §IV-A, SPEC §5a). Tuning
    /// ranges: one decade either side of the paper's gains, the DOB bound from 0 (linear).
    pub struct ProposedGains {
        /// `Λ` diagonal, 1/s.
        lambda: vector = [3.0; 3], "1/s", Rule::Positive, Tune::log(0.3, 30.0);
        /// `β`, m/s².
        beta: float = 1.5, "m/s²", Rule::NonNegative, Tune::log(0.05, 15.0);
        /// `ρ1`.
        rho1: float = 0.6, "", Rule::Positive, Tune::log(0.06, 6.0);
        /// `ε`.
        epsilon: float = 0.1, "", Rule::Positive, Tune::log(0.01, 1.0);
        /// `k1, k3, k5`: angle-error gains (roll, pitch, yaw), 1/s.
        k_angle: vector = [6.0; 3], "1/s", Rule::Positive, Tune::log(0.6, 60.0);
        /// `k2, k4, k6`: rate-error gains (roll, pitch, yaw), N·m·s/rad.
        k_rate: vector = [6.0; 3], "N·m·s/rad", Rule::Positive, Tune::log(0.6, 60.0);
        /// `ξ`: adaptation rate of `Δ̂_c`.
        xi: float = 0.02, "", Rule::NonNegative, Tune::log(0.002, 0.2);
        /// `ν`: DOB smoothing constant.
        nu: float = 0.01, "", Rule::Positive, Tune::log(0.001, 0.1);
        /// `ρ_L`: robust term on the filtered error, rad/s.
        rho_l: float = 0.001, "rad/s", Rule::NonNegative, Tune::log(0.0001, 0.01);
        /// `ρ_a`: DOB bound, N·m.
        rho_a: float = 0.4, "N·m", Rule::NonNegative, Tune::linear(0.0, 1.0);
        /// `α`: command-filter time constant, s.
        alpha: float = 0.01, "s", Rule::Positive, Tune::log(0.002, 0.05);
        /// `τ_d`: dirty-derivative time constant for `Φ̇_r`, s.
        tau_d: float = 0.05, "s", Rule::Positive, Tune::log(0.01, 0.25);
        /// Step order of the `Φ̇_r` dirty derivative (default: output first, SPEC §5a).
        derivative_form: (choice DerivativeForm) = DerivativeForm::OutputFirst, "",
            Rule::Any, Tune::OPTION;
        /// Command filter on (off: `ω_r = ω_rf`, `ω̇_r = 0`).
        filter: switch = true, "", Rule::Any, Tune::OPTION;
        /// Disturbance observer on (off: `f̂ = 0`).
        dob: switch = true, "", Rule::Any, Tune::OPTION;
        /// Adaptive law on (off: `Δ̂` frozen at 0).
        adaptive: switch = true, "", Rule::Any, Tune::OPTION;
    }
}

/// The proposed controller of the paper (SPEC §5a).
#[derive(Debug, Clone)]
pub struct Proposed {
    gains: ProposedGains,
    nominal: Nominal,
    /// Last attitude reference and its rate (from the outer update).
    reference: AttitudeReference,
    /// Command-filter states `ω_r` (None before the first inner update).
    omega_r: Option<Vec3>,
    /// Adaptive estimates `Δ̂_c`.
    delta_hat: Vec3,
    /// Last DOB output `f̂`.
    f_hat: Vec3,
}

impl Proposed {
    /// A controller with the given gains for the nominal model.
    pub fn new(gains: ProposedGains, nominal: Nominal) -> Self {
        let reference = AttitudeReference::new(gains.tau_d, gains.derivative_form);
        Proposed {
            gains,
            nominal,
            reference,
            omega_r: None,
            delta_hat: Vec3::zeros(),
            f_hat: Vec3::zeros(),
        }
    }

    /// The gains.
    pub fn gains(&self) -> &ProposedGains {
        &self.gains
    }

    /// Number of values of the internal state ([`Controller::state_len`]):
    /// `[z set, z(3), Φ_r(3), Φ̇_r(3), ω_r set, ω_r(3), Δ̂(3), f̂(3)]`, where a "set" flag
    /// is 1.0 when the optional state exists.
    pub const STATE_LEN: usize = 20;
}

/// The sliding surface of the position loop (SPEC §5a) for the gains `Λ` (1/s, per
/// world axis): `s = δ̇ + Λ δ` (m/s, W) with `δ = x − x_r`, `δ̇ = v − v_r`, and the term
/// `Λ δ̇` (m/s², W) the reaching acceleration subtracts; the baseline's too (SPEC §5b).
pub(crate) fn sliding_surface(lambda: &[f64; 3], meas: &Measured, r: &RefPoint) -> (Vec3, Vec3) {
    let lambda = Vec3::from(*lambda);
    let delta = meas.x - r.pos;
    let delta_dot = meas.v - r.vel;
    let s = delta_dot + lambda.component_mul(&delta);
    (s, lambda.component_mul(&delta_dot))
}

impl Controller for Proposed {
    crate::filter::controller_methods!("proposed"; Self::STATE_LEN;
        reference, omega_r, delta_hat, f_hat);

    fn outer(&mut self, meas: &Measured, r: &RefPoint, dt: f64) -> Result<OuterCommand> {
        let g = &self.gains;
        let (s, lambda_delta_dot) = sliding_surface(&g.lambda, meas, r);
        let sat = (s * (g.rho1 / g.epsilon)).map(|x| x.clamp(-1.0, 1.0));
        let eta = r.acc - lambda_delta_dot - g.beta * sat - (g.rho1 * g.rho1 / g.epsilon) * s;
        let a = eta + Vec3::new(0.0, 0.0, self.nominal.gravity);
        let (norm, att) = decoupled_attitude(&a, r.yaw);
        Ok(self.reference.command(self.nominal.mass * norm, att, dt))
    }

    fn inner(&mut self, meas: &Measured, dt: f64) -> Result<Vec3> {
        let g = &self.gains;
        let m = self.nominal.mass;
        let j = self.nominal.inertia;
        let w = meas.omega;
        let e = meas.euler - self.reference.att;
        let omega_rf = Vec3::from_fn(|i, _| {
            -g.k_angle[i] * e[i] - g.rho_l * sgn(e[i]) + self.reference.rate[i]
        });
        let (omega_r, omega_r_dot) = if g.filter {
            let wr = *self.omega_r.get_or_insert(omega_rf);
            (wr, (omega_rf - wr) / g.alpha)
        } else {
            (omega_rf, Vec3::zeros())
        };
        let chi = w - omega_r;
        let f_hat = if g.dob {
            chi.map(|c| g.rho_a * g.rho_a * c / (g.rho_a * crate::math::abs(c) + g.nu))
        } else {
            Vec3::zeros()
        };
        let gyro = Vec3::new(
            (j.z - j.y) * w.y * w.z,
            (j.x - j.z) * w.x * w.z,
            (j.y - j.x) * w.x * w.y,
        );
        let tau = Vec3::from_fn(|i, _| {
            -g.k_rate[i] * chi[i] - e[i] + gyro[i] + m * self.delta_hat[i] + j[i] * omega_r_dot[i]
                - f_hat[i]
        });
        // Advance the internal state after the output (SPEC §5a).
        if g.filter {
            let decay = exp(-dt / g.alpha);
            self.omega_r = Some(omega_rf + (omega_r - omega_rf) * decay);
        }
        if g.adaptive {
            self.delta_hat -= dt * g.xi * m * chi;
        }
        self.f_hat = f_hat;
        Ok(tau)
    }

    fn estimates(&self) -> Estimates {
        Estimates {
            moment: self.f_hat,
            internal: self.delta_hat,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{assert_thrust_vector, measured, nominal, passing_origin};

    /// Level and at rest at `x` (m, W).
    fn at_rest(x: Vec3) -> Measured {
        measured(x, Vec3::zeros(), Vec3::zeros(), Vec3::zeros())
    }

    #[test]
    fn hover_at_reference_needs_weight_and_level_attitude() {
        let mut c = Proposed::new(ProposedGains::default(), nominal());
        let out = c
            .outer(
                &at_rest(Vec3::new(1.0, 2.0, 3.0)),
                &RefPoint::fixed(Vec3::new(1.0, 2.0, 3.0), 0.0),
                0.01,
            )
            .unwrap();
        assert!((out.thrust - 2.9 * 9.81).abs() < 1e-12);
        assert!(out.attitude.norm() < 1e-15);
        let tau = c.inner(&at_rest(Vec3::new(1.0, 2.0, 3.0)), 0.001).unwrap();
        assert!(tau.norm() < 1e-15);
    }

    #[test]
    fn attitude_reference_reproduces_commanded_acceleration() {
        // R(Φ_r) e3 f/m must equal η + g e3 (attitude decoupling), for nonzero yaw too.
        let mut c = Proposed::new(ProposedGains::default(), nominal());
        let meas = at_rest(Vec3::new(0.3, -0.2, 0.1));
        let r = passing_origin(Vec3::new(0.1, 0.2, 0.0), Vec3::new(0.5, -0.3, 0.2), 0.7);
        let out = c.outer(&meas, &r, 0.01).unwrap();
        let g = ProposedGains::default();
        let lam = Vec3::from(g.lambda);
        let delta = meas.x - r.pos;
        let dd = meas.v - r.vel;
        let s = dd + lam.component_mul(&delta);
        let sat = (s * (g.rho1 / g.epsilon)).map(|x| x.clamp(-1.0, 1.0));
        let eta = r.acc - lam.component_mul(&dd) - g.beta * sat - (g.rho1 * g.rho1 / g.epsilon) * s;
        assert_thrust_vector(&out, (eta + Vec3::new(0.0, 0.0, 9.81)) * 2.9);
    }

    #[test]
    fn switches_change_the_output() {
        let mut meas = at_rest(Vec3::zeros());
        meas.omega = Vec3::new(0.2, -0.1, 0.05);
        meas.euler = Vec3::new(0.05, 0.02, -0.01);
        let r = RefPoint::fixed(Vec3::new(0.2, 0.0, 0.0), 0.0);
        let run = |g: ProposedGains| {
            let mut c = Proposed::new(g, nominal());
            c.outer(&meas, &r, 0.01).unwrap();
            let mut last = Vec3::zeros();
            let mut m = meas;
            for k in 0..5 {
                // A moving attitude makes ω_rf vary, so the command filter matters.
                m.euler.x = meas.euler.x + 0.01 * k as f64;
                last = c.inner(&m, 0.001).unwrap();
            }
            last
        };
        let full = run(ProposedGains::default());
        for off in 0..3 {
            let mut g = ProposedGains::default();
            match off {
                0 => g.filter = false,
                1 => g.dob = false,
                _ => g.adaptive = false,
            }
            assert!((run(g) - full).norm() > 1e-6, "switch {off} had no effect");
        }
    }
}
