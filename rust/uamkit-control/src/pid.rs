//! A PX4-style cascaded P/PID controller (SPEC §5c): position P → velocity PID → thrust
//! vector → attitude reference at the outer rate; attitude P on the ZYX angles → body-rate
//! PID at the inner rate. Frames: positions and velocities in W (ENU, z up, gravity
//! `-g e3`), body rates and torques in B, thrust along `+z_B`.
//!
//! Outer update (period `Δt_o`), per axis unless stated:
//! ```text
//! v_sp  = Ẋ_d + K_pos (X_d - X)                 clamp |v_sp,xy| ≤ v_max,xy, |v_sp,z| ≤ v_max,z  (m/s)
//! e_v   = v_sp - V
//! a_m   = dirty derivative of V (τ_vd)           measured acceleration, m/s²
//! a_sp  = Ẍ_d + K_vp e_v + I_v - K_vd (a_m - Ẍ_d)  (D on the measurement; Ẍ_d is analytic)
//! a     = a_sp + g e3, then limits:              a_z ∈ [T_min g, T_max g],
//!         |a_xy| ≤ min(a_z tan θ_max, sqrt((T_max g)² - a_z²))  (vertical has priority)
//! f     = m |a|,  Θ_r = Ψ(ψ_d) a/|a|,  φ_r = asin Θ_r,2, θ_r = atan2(Θ_r,1, Θ_r,3), ψ_r = ψ_d
//! Φ̇_r   = dirty derivative of Φ_r (τ_d)
//! I_v   ← clamp(I_v + Δt_o K_vi e_v, ±I_v,max)   (after the output: anti-windup clamp)
//! ```
//! The map from `a` to `(f, Φ_r)` is the attitude-decoupling map of the proposed
//! controller (SPEC §5a, `Ψ`), so that `f R(Φ_r) e3 = m a` exactly.
//!
//! Inner update (period `Δt_i`), with the last `Φ_r`, `Φ̇_r`:
//! ```text
//! e_Φ   = Φ_r - Φ                                 (yaw wrapped into (-π, π])
//! Ω_sp  = E(Φ) (Φ̇_r + K_att e_Φ)                  clamp |Ω_sp,i| ≤ Ω_max,i   (rad/s, B)
//! e_Ω   = Ω_sp - Ω
//! Ω̇_m   = dirty derivative of Ω (τ_rd)            (D on the measurement)
//! τ     = J ⊙ (K_rp e_Ω - K_rd Ω̇_m) + I_r           N·m (B)
//! I_r   ← clamp(I_r + Δt_i J ⊙ K_ri e_Ω, ±I_r,max)
//! ```
//! `E(Φ)` maps ZYX Euler rates to body rates. The rate-loop gains are scaled by the nominal
//! inertia `J = J_b`, so `K_rp` is a bandwidth (1/s) as in PX4's normalised rate loop.
//!
//! **Gain rule** (defaults): nested loops about 3× apart in bandwidth. Rate loop
//! `K_rp = 40` 1/s with `K_ri = K_rp²/4 = 400` 1/s² (PI critically damped for `J_b`; the
//! arm and payload raise the inertia about the CoG by up to 2.1×, giving ζ ≥ 0.7); attitude
//! `K_att = 10` 1/s (closed attitude loop `(s + 20)²` for `J_b`); velocity `K_vp = 4` 1/s,
//! `K_vi = 2` 1/s², position `K_pos = 1.5` 1/s (translational poles at -1.76 ± 1.80j and
//! -0.47 rad/s with perfect attitude). Small derivative gains (`K_vd = 0.1`, `K_rd = 0.1`),
//! PX4-like limits (45° tilt, 5 m/s horizontal and 2 m/s vertical speed, ~220°/s rates,
//! thrust 0.2–2 × hover). Integrator clamps: 2 m/s² per axis for the velocity loop; 1 N·m
//! per axis for the rate loop, ≈ 30 % of the optional X-quad's largest roll moment
//! (2 × 10 N × 0.225/√2 m ≈ 3.2 N·m), like PX4's `MC_*R_INT_LIM = 0.3`. The
//! `AtBodyOrigin` plant with the 1 kg payload needs ≈ 1.9 N·m of static moment, more than
//! that clamp: the rate P term then carries the rest as a steady attitude error (raise
//! `rate_i_max` to ≈ 2.5 N·m to absorb it).

use crate::catalogue::{Rule, Tune};
use crate::filter::AttitudeReference;
use crate::math::{decoupled_attitude, euler_rate_to_body, hypot, sqrt, tan, wrap_angle, Vec3};
use crate::{
    Controller, DerivativeForm, DirtyDerivative, Estimates, Measured, Nominal, OuterCommand,
    RefPoint, Result,
};

crate::gains! {
    /// Gains and limits of [`Pid`] (defaults: the gain rule of the module docs). The loop
    /// gains are tuned; the speed, tilt, thrust, rate and integrator limits describe the
    /// vehicle and are not tuned by default.
    pub struct PidGains {
        /// `K_pos`: position P gain per W axis, 1/s (m/s of velocity setpoint per m of error).
        pos_p: vector = [1.5; 3], "1/s", Rule::Positive, Tune::log(0.15, 15.0);
        /// `K_vp`: velocity P gain per W axis, 1/s (m/s² per m/s).
        vel_p: vector = [4.0; 3], "1/s", Rule::Positive, Tune::log(0.4, 40.0);
        /// `K_vi`: velocity I gain per W axis, 1/s² (m/s² per m/s·s).
        vel_i: vector = [2.0; 3], "1/s²", Rule::NonNegative, Tune::log(0.2, 20.0);
        /// `K_vd`: velocity D gain per W axis, dimensionless (m/s² per m/s²), on the measured
        /// acceleration minus the reference acceleration.
        vel_d: vector = [0.1; 3], "1", Rule::NonNegative, Tune::log(0.01, 1.0);
        /// `I_v,max`: clamp of the velocity integrator term per W axis, m/s².
        vel_i_max: vector = [2.0; 3], "m/s²", Rule::NonNegative, Tune::log(0.2, 20.0).fixed();
        /// `τ_vd`: time constant of the velocity dirty derivative, s.
        vel_d_tau: float = 0.05, "s", Rule::Positive, Tune::log(0.005, 0.5);
        /// `v_max,xy`: limit of the horizontal speed setpoint, m/s.
        vel_max_xy: float = 5.0, "m/s", Rule::Positive, Tune::log(0.5, 50.0).fixed();
        /// `v_max,z`: limit of the vertical speed setpoint, m/s.
        vel_max_z: float = 2.0, "m/s", Rule::Positive, Tune::log(0.2, 20.0).fixed();
        /// `θ_max`: tilt limit of the thrust vector from `+z_W`, rad (in (0, π/2)).
        tilt_max: float = core::f64::consts::FRAC_PI_4, "rad",
            Rule::PositiveBelow {
                max: core::f64::consts::FRAC_PI_2,
                expected: "a tilt in (0, π/2) rad",
            },
            Tune::linear(0.1, 1.5).fixed();
        /// `T_min`: minimum vertical thrust component, in units of the hover thrust `m g`.
        thrust_min: float = 0.2, "1",
            Rule::PositiveBelow {
                max: 1.0,
                expected: "a fraction of the hover thrust in (0, 1)",
            },
            Tune::linear(0.0, 0.9).fixed();
        /// `T_max`: maximum total thrust, in units of the hover thrust `m g` (> 1).
        thrust_max: float = 2.0, "1",
            Rule::Above {
                min: 1.0,
                expected: "a finite multiple of the hover thrust > 1",
            },
            Tune::linear(1.1, 4.0).fixed();
        /// `K_att`: attitude P gain per Euler angle (roll, pitch, yaw), 1/s.
        att_p: vector = [10.0; 3], "1/s", Rule::Positive, Tune::log(1.0, 100.0);
        /// `Ω_max`: body-rate setpoint limit per body axis, rad/s.
        rate_max: vector = [3.8, 3.8, 3.5], "rad/s", Rule::Positive,
            Tune::log(0.4, 40.0).fixed();
        /// `K_rp`: body-rate P gain per body axis, 1/s (scaled by `J_i`: N·m per rad/s is
        /// `J_i K_rp`).
        rate_p: vector = [40.0; 3], "1/s", Rule::Positive, Tune::log(4.0, 400.0);
        /// `K_ri`: body-rate I gain per body axis, 1/s² (scaled by `J_i`).
        rate_i: vector = [400.0; 3], "1/s²", Rule::NonNegative, Tune::log(40.0, 4000.0);
        /// `K_rd`: body-rate D gain per body axis, dimensionless (scaled by `J_i`), on the
        /// measured angular acceleration.
        rate_d: vector = [0.1; 3], "1", Rule::NonNegative, Tune::log(0.01, 1.0);
        /// `I_r,max`: clamp of the rate integrator term per body axis, N·m (see the module
        /// docs for the `AtBodyOrigin` plant).
        rate_i_max: vector = [1.0; 3], "N·m", Rule::NonNegative, Tune::log(0.1, 10.0).fixed();
        /// `τ_rd`: time constant of the body-rate dirty derivative, s.
        rate_d_tau: float = 0.005, "s", Rule::Positive, Tune::log(0.0005, 0.05);
        /// `τ_d`: dirty-derivative time constant for `Φ̇_r`, s.
        tau_d: float = 0.05, "s", Rule::Positive, Tune::log(0.01, 0.25);
        /// Step order of the `Φ̇_r` dirty derivative (default: output first, SPEC §5a).
        derivative_form: (choice DerivativeForm) = DerivativeForm::OutputFirst, "",
            Rule::Any, Tune::OPTION;
    }
}

/// The PX4-style cascade (module docs; SPEC §5c).
#[derive(Debug, Clone)]
pub struct Pid {
    gains: PidGains,
    nominal: Nominal,
    /// `Φ_r`, `Φ̇_r` and the `Φ̇_r` filter.
    reference: AttitudeReference,
    /// Measured-acceleration filter (velocity D term).
    vel_deriv: DirtyDerivative,
    /// Measured angular-acceleration filter (rate D term).
    rate_deriv: DirtyDerivative,
    /// Velocity integrator term `I_v`, m/s² (W).
    vel_int: Vec3,
    /// Rate integrator term `I_r`, N·m (B).
    rate_int: Vec3,
}

impl Pid {
    /// A controller with the given gains and limits for the nominal model.
    pub fn new(gains: PidGains, nominal: Nominal) -> Self {
        Pid {
            reference: AttitudeReference::new(gains.tau_d, gains.derivative_form),
            vel_deriv: DirtyDerivative::new(gains.vel_d_tau),
            rate_deriv: DirtyDerivative::new(gains.rate_d_tau),
            gains,
            nominal,
            vel_int: Vec3::zeros(),
            rate_int: Vec3::zeros(),
        }
    }

    /// The gains and limits.
    pub fn gains(&self) -> &PidGains {
        &self.gains
    }

    /// Number of values of the internal state ([`Controller::state_len`]): the three
    /// filters `[set, z(3)]` (`Φ̇_r`, velocity, rate), then `Φ_r(3), Φ̇_r(3), I_v(3), I_r(3)`.
    pub const STATE_LEN: usize = 24;

    /// The body-rate PID of the inner update alone (module docs, from `e_Ω` on): the
    /// torque `τ` (N·m, B) that drives the measured rates `omega` (rad/s, B) to the set
    /// point `omega_sp` (rad/s, B; not clamped here), advancing the rate filter and
    /// integrator by `dt` s. The inner update calls it with its attitude loop's `Ω_sp`;
    /// a "collective thrust + body rates" command (`uamkit.envs`) calls it directly.
    pub fn rate_torque(&mut self, omega_sp: &Vec3, omega: &Vec3, dt: f64) -> Vec3 {
        let g = &self.gains;
        let j = self.nominal.inertia;
        let e_w = omega_sp - omega;
        let omega_dot = self.rate_deriv.update(omega, dt);
        let tau = j.component_mul(
            &(Vec3::from(g.rate_p).component_mul(&e_w)
                - Vec3::from(g.rate_d).component_mul(&omega_dot)),
        ) + self.rate_int;
        self.rate_int = clamp3(
            self.rate_int + dt * j.component_mul(&Vec3::from(g.rate_i).component_mul(&e_w)),
            &g.rate_i_max,
        );
        tau
    }

    /// The thrust-vector limits of the module docs applied to the specific-thrust vector
    /// `a = a_sp + g e3` (m/s², W).
    fn limit_thrust_vector(&self, mut a: Vec3) -> Vec3 {
        let g = &self.gains;
        let grav = self.nominal.gravity;
        let a_max = g.thrust_max * grav;
        a.z = a.z.clamp(g.thrust_min * grav, a_max);
        let h_max = (a.z * tan(g.tilt_max)).min(sqrt((a_max * a_max - a.z * a.z).max(0.0)));
        let h = hypot(a.x, a.y);
        if h > h_max {
            let k = h_max / h;
            a.x *= k;
            a.y *= k;
        }
        a
    }
}

/// `v` with its horizontal part limited to norm `xy` and its vertical part to `±z`.
#[inline]
fn clamp_velocity(mut v: Vec3, xy: f64, z: f64) -> Vec3 {
    let h = hypot(v.x, v.y);
    if h > xy {
        v.x *= xy / h;
        v.y *= xy / h;
    }
    v.z = v.z.clamp(-z, z);
    v
}

/// Component-wise clamp of `v` to `±lim`.
#[inline]
fn clamp3(v: Vec3, lim: &[f64; 3]) -> Vec3 {
    Vec3::from_fn(|i, _| v[i].clamp(-lim[i], lim[i]))
}

impl Controller for Pid {
    crate::filter::controller_methods!("pid"; Self::STATE_LEN;
        reference.deriv, vel_deriv, rate_deriv, reference.att, reference.rate, vel_int, rate_int);

    fn outer(&mut self, meas: &Measured, r: &RefPoint, dt: f64) -> Result<OuterCommand> {
        let g = &self.gains;
        let v_sp = clamp_velocity(
            r.vel + Vec3::from(g.pos_p).component_mul(&(r.pos - meas.x)),
            g.vel_max_xy,
            g.vel_max_z,
        );
        let e_v = v_sp - meas.v;
        let acc_meas = self.vel_deriv.update(&meas.v, dt);
        let a_sp = r.acc + Vec3::from(g.vel_p).component_mul(&e_v) + self.vel_int
            - Vec3::from(g.vel_d).component_mul(&(acc_meas - r.acc));
        let a = self.limit_thrust_vector(a_sp + Vec3::new(0.0, 0.0, self.nominal.gravity));
        let (norm, att) = decoupled_attitude(&a, r.yaw);
        // Advance the integrator after the output, then clamp it (anti-windup).
        let g = &self.gains;
        self.vel_int = clamp3(
            self.vel_int + dt * Vec3::from(g.vel_i).component_mul(&e_v),
            &g.vel_i_max,
        );
        Ok(self.reference.command(self.nominal.mass * norm, att, dt))
    }

    fn inner(&mut self, meas: &Measured, dt: f64) -> Result<Vec3> {
        let g = &self.gains;
        let mut e_att = self.reference.att - meas.euler;
        e_att.z = wrap_angle(e_att.z);
        let euler_rate_sp = self.reference.rate + Vec3::from(g.att_p).component_mul(&e_att);
        let omega_sp = clamp3(euler_rate_to_body(&meas.euler, &euler_rate_sp), &g.rate_max);
        Ok(self.rate_torque(&omega_sp, &meas.omega, dt))
    }

    /// `moment = -I_r` (N·m, B): at a steady state the rate integrator cancels the
    /// external (and internal) moment. `internal = -I_v` (m/s², W): the lumped
    /// translational disturbance acceleration the velocity integrator cancels.
    fn estimates(&self) -> Estimates {
        Estimates {
            moment: -self.rate_int,
            internal: -self.vel_int,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{assert_thrust_vector, measured, nominal, passing_origin};

    #[test]
    fn hover_at_reference_needs_weight_and_level_attitude() {
        let mut c = Pid::new(PidGains::default(), nominal());
        let p = Vec3::new(1.0, 2.0, 3.0);
        let m = measured(p, Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
        let out = c.outer(&m, &RefPoint::fixed(p, 0.0), 0.01).unwrap();
        assert!((out.thrust - 2.9 * 9.81).abs() < 1e-12);
        assert!(out.attitude.norm() < 1e-15);
        assert!(c.inner(&m, 0.001).unwrap().norm() < 1e-15);
        assert_eq!(c.estimates(), Estimates::default());
    }

    #[test]
    fn thrust_vector_reproduces_commanded_acceleration_within_limits() {
        // f R(Φ_r) e3 = m (a_sp + g e3) when no limit is active, for nonzero yaw.
        let mut c = Pid::new(PidGains::default(), nominal());
        let m = measured(
            Vec3::new(0.1, -0.2, 0.05),
            Vec3::new(0.05, 0.0, -0.02),
            Vec3::zeros(),
            Vec3::zeros(),
        );
        let r = passing_origin(Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.3, -0.2, 0.1), 0.6);
        let out = c.outer(&m, &r, 0.01).unwrap();
        let g = PidGains::default();
        let v_sp = r.vel + Vec3::from(g.pos_p).component_mul(&(r.pos - m.x));
        // First update: the measured-acceleration filter returns 0.
        let a_sp = r.acc
            + Vec3::from(g.vel_p).component_mul(&(v_sp - m.v))
            + Vec3::from(g.vel_d).component_mul(&r.acc);
        assert_thrust_vector(&out, 2.9 * (a_sp + Vec3::new(0.0, 0.0, 9.81)));
    }

    #[test]
    fn tilt_and_thrust_limits_hold() {
        let c = Pid::new(PidGains::default(), nominal());
        let g = 9.81;
        // A huge sideways demand is cut to the tilt limit, keeping the vertical part.
        let a = c.limit_thrust_vector(Vec3::new(50.0, 20.0, g));
        assert!((a.x.hypot(a.y) / a.z - 1.0).abs() < 1e-12 && (a.z - g).abs() < 1e-12);
        assert!((a.y / a.x - 0.4).abs() < 1e-12);
        // A large climb demand is cut to T_max, leaving nothing for the horizontal.
        let a = c.limit_thrust_vector(Vec3::new(1.0, 0.0, 100.0));
        assert!((a - Vec3::new(0.0, 0.0, 2.0 * g)).norm() < 1e-12, "{a:?}");
        // A free-fall demand keeps the minimum vertical thrust.
        let a = c.limit_thrust_vector(Vec3::new(0.0, 0.0, -5.0));
        assert!((a.z - 0.2 * g).abs() < 1e-12);
        let v = clamp_velocity(Vec3::new(6.0, 8.0, -3.0), 5.0, 2.0);
        assert!((v - Vec3::new(3.0, 4.0, -2.0)).norm() < 1e-12);
    }

    #[test]
    fn a_vertical_demand_beyond_the_thrust_limit_stays_vertical() {
        // At a_z = T_max g the horizontal budget is 0 and there is no horizontal demand:
        // nothing is scaled (no 0/0).
        let c = Pid::new(PidGains::default(), nominal());
        let a = c.limit_thrust_vector(Vec3::new(0.0, 0.0, 100.0));
        assert_eq!(a, Vec3::new(0.0, 0.0, 2.0 * 9.81));
        // A horizontal demand exactly at the tilt limit is kept as it is.
        let a = c.limit_thrust_vector(Vec3::new(0.6 * 9.81, 0.8 * 9.81, 9.81));
        assert!(
            (a - Vec3::new(0.6 * 9.81, 0.8 * 9.81, 9.81)).norm() < 1e-12,
            "{a:?}"
        );
        // A zero horizontal speed limit holds the horizontal setpoint at 0, not NaN.
        let v = clamp_velocity(Vec3::new(0.0, 0.0, 1.0), 0.0, 0.5);
        assert_eq!(v, Vec3::new(0.0, 0.0, 0.5));
        let v = clamp_velocity(Vec3::new(3.0, 4.0, -0.2), 5.0, 0.5);
        assert_eq!(v, Vec3::new(3.0, 4.0, -0.2));
    }

    #[test]
    fn integrators_are_clamped() {
        // A constant altitude error (level attitude reference) and a constant attitude
        // error wind the integrators up to their clamps.
        let mut c = Pid::new(PidGains::default(), nominal());
        let m = measured(
            Vec3::new(0.0, 0.0, -0.5),
            Vec3::zeros(),
            Vec3::new(0.3, -0.3, 0.0),
            Vec3::zeros(),
        );
        let r = RefPoint::fixed(Vec3::zeros(), 0.0);
        for _ in 0..10_000 {
            let out = c.outer(&m, &r, 0.01).unwrap();
            assert!(out.attitude.norm() < 1e-15);
            c.inner(&m, 0.001).unwrap();
        }
        let g = PidGains::default();
        let e = c.estimates();
        // Climb demand: I_v,z saturates at +I_v,max (estimate -I_v,max).
        assert!((e.internal.z + g.vel_i_max[2]).abs() < 1e-12, "{e:?}");
        assert!(e.internal.x == 0.0 && e.internal.y == 0.0, "{e:?}");
        // Roll too high, pitch too low: I_r,x → -max, I_r,y → +max.
        assert!((e.moment.x - g.rate_i_max[0]).abs() < 1e-12, "{e:?}");
        assert!((e.moment.y + g.rate_i_max[1]).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn rate_loop_signs_and_yaw_wrap() {
        let mut c = Pid::new(PidGains::default(), nominal());
        let r = RefPoint::fixed(Vec3::zeros(), 3.1);
        let m0 = measured(
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::new(0.0, 0.0, -3.1),
            Vec3::zeros(),
        );
        c.outer(&m0, &r, 0.01).unwrap();
        // ψ_r - ψ = 6.2 rad wraps to -0.083 rad: turn the short way (negative yaw torque).
        let tau = c.inner(&m0, 0.001).unwrap();
        assert!(
            tau.z < 0.0 && tau.z > -0.0366 * 40.0 * 10.0 * 0.1,
            "{tau:?}"
        );
        let m1 = measured(
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::new(0.02, -0.03, 3.1),
            Vec3::zeros(),
        );
        let tau = c.inner(&m1, 0.001).unwrap();
        assert!(tau.x < 0.0 && tau.y > 0.0, "{tau:?}");
    }

    #[test]
    fn invalid_gains_name_the_field() {
        type Set = fn(&mut PidGains);
        let cases: [(&str, Set); 6] = [
            ("controller.vel_i[2]", |g| g.vel_i[2] = -1.0),
            ("controller.rate_p[0]", |g| g.rate_p[0] = 0.0),
            ("controller.tilt_max", |g| g.tilt_max = 2.0),
            ("controller.thrust_min", |g| g.thrust_min = 1.5),
            ("controller.thrust_max", |g| g.thrust_max = 0.9),
            ("controller.rate_i_max[1]", |g| {
                g.rate_i_max[1] = f64::INFINITY
            }),
        ];
        for (field, set) in cases {
            let mut g = PidGains::default();
            set(&mut g);
            let e = g.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        PidGains::default().validate().unwrap();
    }
}
