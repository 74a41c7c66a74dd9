//! Geometric tracking control on SE(3) (T. Lee, M. Leok, N. H. McClamroch, "Geometric
//! tracking control of a quadrotor UAV on SE(3)", CDC 2010; SPEC §5c), written for this
//! crate's frames: world W is ENU with z up and gravity `-g e3`, the thrust `f` acts along
//! `+z_B`, so the translational model is `m Ẍ = f R e3 - m g e3 (+ disturbances)` (Lee's
//! NED form with `e3 → -e3`).
//!
//! Outer update (position, at the outer rate), with `e_x = X - X_d`, `e_v = V - Ẋ_d` (W):
//! ```text
//! F    = -k_x e_x - k_v e_v + m (g e3 + Ẍ_d)           desired force, N (W)
//! f    = F · R e3                                     thrust, N (projection on the current z_B)
//! b3d  = F / |F|,   b1d = (cos ψ_d, sin ψ_d, 0)
//! b2d  = b3d × b1d / |b3d × b1d|,   R_d = [b2d × b3d, b2d, b3d]
//! Φ_r  = ZYX Euler angles of R_d,   Φ̇_r = dirty derivative of Φ_r (τ_d)
//! Ω_d  = E(Φ_r) Φ̇_r                                    (body rates of R_d, rad/s, in R_d axes)
//! ```
//! Degenerate desired frames keep the previous `R_d`'s axes: `|F| ≤ 1e-9` N keeps `b3d`;
//! `|b3d × b1d| ≤ 1e-9` (90° tilt towards the heading) keeps `b2d`, made perpendicular to
//! the new `b3d`, so that `R_d` is always a rotation.
//!
//! Inner update (attitude, at the inner rate):
//! ```text
//! e_R = ½ vee(R_dᵀ R - Rᵀ R_d),   e_Ω = Ω - Rᵀ R_d Ω_d
//! τ   = -k_R e_R - k_Ω e_Ω + Ω × J Ω                  N·m (B)
//! ```
//! `Ω_d` comes from the dirty derivative of the Euler angles of `R_d` (`E(Φ)` maps ZYX
//! Euler rates to body rates) and is held between outer updates; with
//! [`Se3Gains::rate_feedforward`] off, `Ω_d = 0`. Lee's angular-acceleration feed-forward
//! `-J(Ω̂ RᵀR_d Ω_d - RᵀR_d Ω̇_d)` is omitted: `Ω̇_d` would be a second dirty derivative of
//! a reference that is updated only at the outer rate (a train of steps at 100 Hz).
//!
//! The gains `k_R`, `k_Ω` are per body axis (diagonal), so that they can scale with the
//! anisotropic inertia; Lee's stability proof is stated for scalar gains, which is the
//! special case of equal entries.
//!
//! **Gain rule** (the defaults, [`Se3Gains::from_rule`]): the position loop is a
//! mass-spring-damper with natural frequency `ω_x` and damping `ζ_x` for the nominal
//! mass, `k_x = m ω_x²`, `k_v = 2 ζ_x m ω_x`; each attitude axis is likewise a second-order
//! loop a factor `n` faster, `ω_R = n ω_x`, `k_R,i = J_i ω_R²`, `k_Ω,i = 2 ζ_R J_i ω_R`.
//! Defaults: `m = 2.9` kg (body + arm + 1 kg payload), `J = J_b = diag(0.0211, 0.0219,
//! 0.0366)` kg·m², `ω_x = 3` rad/s, `ζ_x = 1`, `n = 10` (`ω_R = 30` rad/s), `ζ_R = 1`.
//! The attitude loop is critically damped for `J_b`; in the paper scenarios the arm and
//! payload raise the inertia about the CoG by a factor 1.0–2.1 per axis along the Eq. 48
//! motion, which lowers the damping to no less than ≈ 0.7 (and `ω_R` to ≈ 21 rad/s).
//! The controller has no integral action: a constant external force leaves a position
//! offset `≈ F_ext/k_x` and a constant external moment an attitude offset `≈ τ_ext/k_R`.

use crate::catalogue::{Rule, Tune};
use crate::math::{euler_from_matrix, euler_rate_to_body, sin_cos, Mat3, Vec3};
use crate::{
    Controller, DerivativeForm, DirtyDerivative, Measured, Nominal, OuterCommand, RefPoint, Result,
};

/// Nominal total mass the default gains are scaled to, kg (1.9 kg UAM + 1 kg payload).
pub const RULE_MASS: f64 = 2.9;
/// Nominal body inertia the default attitude gains are scaled to, kg·m² (SPEC §2 `J_b`).
pub const RULE_INERTIA: [f64; 3] = [0.0211, 0.0219, 0.0366];
/// Default position-loop natural frequency `ω_x`, rad/s.
pub const RULE_OMEGA_X: f64 = 3.0;
/// Default position-loop damping ratio `ζ_x`.
pub const RULE_ZETA_X: f64 = 1.0;
/// Default attitude-to-position bandwidth ratio `n` (`ω_R = n ω_x`).
pub const RULE_ATT_FACTOR: f64 = 10.0;
/// Default attitude-loop damping ratio `ζ_R`.
pub const RULE_ZETA_R: f64 = 1.0;

/// SE(3) default attitude bandwidth `ω_R = n ω_x`, rad/s (the gain rule's).
const RULE_W_R: f64 = RULE_ATT_FACTOR * RULE_OMEGA_X;

crate::gains! {
    /// Gains of [`Se3`] (defaults: [`Se3Gains::from_rule`] with the `RULE_*` constants,
    /// written out as constants in the same order of operations). Tuning ranges: about
    /// a decade either side of the defaults (`k_x = 26.1`, `k_v = 17.4`, `k_R ≈ 19–33`,
    /// `k_Ω ≈ 1.3–2.2`).
    pub struct Se3Gains {
        /// Position gain `k_x`, N/m.
        k_x: float = RULE_MASS * RULE_OMEGA_X * RULE_OMEGA_X, "N/m", Rule::Positive,
            Tune::log(2.0, 200.0);
        /// Velocity gain `k_v`, N·s/m.
        k_v: float = 2.0 * RULE_ZETA_X * RULE_MASS * RULE_OMEGA_X, "N·s/m", Rule::Positive,
            Tune::log(1.5, 150.0);
        /// Attitude gains `k_R` per body axis, N·m/rad.
        k_r: vector = [
            RULE_INERTIA[0] * RULE_W_R * RULE_W_R,
            RULE_INERTIA[1] * RULE_W_R * RULE_W_R,
            RULE_INERTIA[2] * RULE_W_R * RULE_W_R,
        ], "N·m/rad", Rule::Positive, Tune::log(2.0, 300.0);
        /// Angular-rate gains `k_Ω` per body axis, N·m·s/rad.
        k_omega: vector = [
            2.0 * RULE_ZETA_R * RULE_INERTIA[0] * RULE_W_R,
            2.0 * RULE_ZETA_R * RULE_INERTIA[1] * RULE_W_R,
            2.0 * RULE_ZETA_R * RULE_INERTIA[2] * RULE_W_R,
        ], "N·m·s/rad", Rule::Positive, Tune::log(0.1, 20.0);
        /// Dirty-derivative time constant for `Φ̇_r` (and hence `Ω_d`), s.
        tau_d: float = 0.05, "s", Rule::Positive, Tune::log(0.01, 0.25);
        /// Step order of the `Φ̇_r` dirty derivative (default: output first, SPEC §5a).
        derivative_form: (choice DerivativeForm) = DerivativeForm::OutputFirst, "",
            Rule::Any, Tune::OPTION;
        /// Use `Ω_d` from the dirty derivative in `e_Ω` (off: `Ω_d = 0`).
        rate_feedforward: switch = true, "", Rule::Any, Tune::OPTION;
    }
}

impl Se3Gains {
    /// Gains from the bandwidth rule of the module docs: mass `mass` (kg), inertia
    /// diagonal `inertia` (kg·m²), position natural frequency `omega_x` (rad/s) and damping
    /// `zeta_x`, attitude loop `att_factor` times faster with damping `zeta_r`;
    /// `tau_d = 0.05` s, rate feed-forward on.
    pub fn from_rule(
        mass: f64,
        inertia: [f64; 3],
        omega_x: f64,
        zeta_x: f64,
        att_factor: f64,
        zeta_r: f64,
    ) -> Self {
        let w_r = att_factor * omega_x;
        Se3Gains {
            k_x: mass * omega_x * omega_x,
            k_v: 2.0 * zeta_x * mass * omega_x,
            k_r: inertia.map(|j| j * w_r * w_r),
            k_omega: inertia.map(|j| 2.0 * zeta_r * j * w_r),
            ..Se3Gains::default()
        }
    }
}

/// The SE(3) attitude and rate errors of Lee et al. (2010), Eq. (10)–(11):
/// `e_R = ½ vee(R_dᵀR - RᵀR_d)` (rad, B) and `e_Ω = Ω - RᵀR_d Ω_d` (rad/s, B), for the
/// attitude `R` and desired attitude `R_d` (body to world), the body rates `Ω` and the
/// desired body rates `Ω_d` (in the desired frame).
#[inline]
pub fn se3_errors(r: &Mat3, r_d: &Mat3, omega: &Vec3, omega_d: &Vec3) -> (Vec3, Vec3) {
    let m = r_d.transpose() * r - r.transpose() * r_d;
    let e_r = 0.5 * Vec3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
    let e_w = omega - r.transpose() * (r_d * omega_d);
    (e_r, e_w)
}

/// The geometric SE(3) tracking controller (module docs; SPEC §5c).
#[derive(Debug, Clone)]
pub struct Se3 {
    gains: Se3Gains,
    nominal: Nominal,
    deriv: DirtyDerivative,
    /// Desired attitude `R_d` of the last outer update (body to world).
    r_d: Mat3,
    /// Desired body rates `Ω_d`, rad/s (R_d axes).
    omega_d: Vec3,
}

impl Se3 {
    /// A controller with the given gains for the nominal model.
    pub fn new(gains: Se3Gains, nominal: Nominal) -> Self {
        let deriv = DirtyDerivative::with_form(gains.tau_d, gains.derivative_form);
        Se3 {
            gains,
            nominal,
            deriv,
            r_d: Mat3::identity(),
            omega_d: Vec3::zeros(),
        }
    }

    /// The gains.
    pub fn gains(&self) -> &Se3Gains {
        &self.gains
    }

    /// The desired attitude `R_d` of the last outer update (identity before the first).
    pub fn desired_attitude(&self) -> &Mat3 {
        &self.r_d
    }

    /// Number of values of the internal state ([`Controller::state_len`]):
    /// `[z set, z(3), R_d (9, column-major), Ω_d(3)]`.
    pub const STATE_LEN: usize = 16;
}

impl Controller for Se3 {
    crate::filter::controller_methods!("se3"; Self::STATE_LEN; deriv, r_d, omega_d);

    fn outer(&mut self, meas: &Measured, r: &RefPoint, dt: f64) -> Result<OuterCommand> {
        let g = &self.gains;
        let m = self.nominal.mass;
        let e3 = Vec3::z();
        let e_x = meas.x - r.pos;
        let e_v = meas.v - r.vel;
        let force = -g.k_x * e_x - g.k_v * e_v + m * (self.nominal.gravity * e3 + r.acc);
        let rot = meas.q.to_rotation_matrix().into_inner();
        let thrust = force.dot(&(rot * e3));
        // Desired frame. Degenerate cases keep the previous R_d's axes: |F| = 0 (free fall
        // commanded) keeps b3d; b3d ∥ b1d (90° tilt towards the heading) keeps b2d, made
        // perpendicular to the new b3d (Gram–Schmidt) so that R_d stays a rotation.
        let norm = force.norm();
        let b3d = if norm > 1e-9 {
            force / norm
        } else {
            self.r_d.column(2).into_owned()
        };
        let (s, c) = sin_cos(r.yaw);
        let cross = b3d.cross(&Vec3::new(c, s, 0.0));
        let n = cross.norm();
        let b2d = if n > 1e-9 {
            cross / n
        } else {
            kept_second_axis(&self.r_d, &b3d)
        };
        let b1d = b2d.cross(&b3d);
        self.r_d = Mat3::from_columns(&[b1d, b2d, b3d]);
        let att = euler_from_matrix(&self.r_d);
        let rate = self.deriv.update(&att, dt);
        self.omega_d = if g.rate_feedforward {
            euler_rate_to_body(&att, &rate)
        } else {
            Vec3::zeros()
        };
        Ok(OuterCommand {
            thrust,
            attitude: att,
            attitude_rate: rate,
        })
    }

    fn inner(&mut self, meas: &Measured, _dt: f64) -> Result<Vec3> {
        let g = &self.gains;
        let j = self.nominal.inertia;
        let w = meas.omega;
        let rot = meas.q.to_rotation_matrix().into_inner();
        let (e_r, e_w) = se3_errors(&rot, &self.r_d, &w, &self.omega_d);
        let k_r = Vec3::from(g.k_r);
        let k_w = Vec3::from(g.k_omega);
        Ok(-k_r.component_mul(&e_r) - k_w.component_mul(&e_w) + w.cross(&j.component_mul(&w)))
    }
}

/// The second axis of the desired frame when `b3d ∥ b1d` (90° tilt towards the heading):
/// the previous `b2d` projected onto the plane ⊥ `b3d` and normalised; if that is
/// along `b3d` too, `b3d × b1` of the previous frame (⊥ `b3d`, since the previous `b1` ⊥
/// the previous `b2`). Either way `[b2d × b3d, b2d, b3d]` is a rotation.
fn kept_second_axis(prev: &Mat3, b3d: &Vec3) -> Vec3 {
    let b2 = prev.column(1).into_owned();
    let p = b2 - b3d * b2.dot(b3d);
    let n = p.norm();
    if n > 1e-9 {
        p / n
    } else {
        let q = b3d.cross(&prev.column(0).into_owned());
        q / q.norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{quat_from_euler, skew};
    use crate::tests::{measured, nominal};
    use nalgebra::Rotation3;

    #[test]
    fn the_default_gains_are_the_gain_rule_bit_for_bit() {
        let rule = Se3Gains::from_rule(
            RULE_MASS,
            RULE_INERTIA,
            RULE_OMEGA_X,
            RULE_ZETA_X,
            RULE_ATT_FACTOR,
            RULE_ZETA_R,
        );
        assert_eq!(Se3Gains::default(), rule);
        let other = Se3Gains::from_rule(2.0, [0.1, 0.2, 0.3], 2.0, 0.7, 5.0, 0.9);
        assert_eq!(other.k_x, 8.0);
        assert!((other.k_omega[2] - 2.0 * 0.9 * 0.3 * 10.0).abs() < 1e-12);
        assert_eq!(other.tau_d, 0.05);
    }

    /// A measurement at rest in velocity (the shared fixture with `v = 0`).
    fn meas_at(x: Vec3, euler: Vec3, omega: Vec3) -> Measured {
        measured(x, Vec3::zeros(), euler, omega)
    }

    #[test]
    fn default_gains_follow_the_rule() {
        let g = Se3Gains::default();
        assert!((g.k_x - 2.9 * 9.0).abs() < 1e-12);
        assert!((g.k_v - 2.0 * 2.9 * 3.0).abs() < 1e-12);
        assert!((g.k_r[0] - 0.0211 * 900.0).abs() < 1e-12);
        assert!((g.k_omega[2] - 2.0 * 0.0366 * 30.0).abs() < 1e-12);
        g.validate().unwrap();
    }

    #[test]
    fn errors_vanish_at_the_desired_state() {
        let r = quat_from_euler(&Vec3::new(0.3, -0.2, 1.4))
            .to_rotation_matrix()
            .into_inner();
        let w = Vec3::new(0.4, -0.1, 0.25);
        let (e_r, e_w) = se3_errors(&r, &r, &w, &w);
        assert!(e_r.norm() < 1e-15 && e_w.norm() < 1e-15, "{e_r:?} {e_w:?}");
    }

    #[test]
    fn attitude_error_matches_hand_computation() {
        // Pure roll φ about x with R_d = I: R_dᵀR - RᵀR_d = Rx(φ) - Rx(-φ) = 2 sin φ S(e1),
        // so e_R = (sin φ, 0, 0) exactly.
        let phi = 0.05;
        let r = Rotation3::from_axis_angle(&Vec3::x_axis(), phi).into_inner();
        let (e_r, _) = se3_errors(&r, &Mat3::identity(), &Vec3::zeros(), &Vec3::zeros());
        assert!(
            (e_r - Vec3::new(phi.sin(), 0.0, 0.0)).norm() < 1e-15,
            "{e_r:?}"
        );
        // Small rotation R = R_d exp(S(δ)): R_dᵀR - RᵀR_d = 2 sin|δ| S(δ/|δ|), so
        // e_R = sin|δ| δ/|δ| = δ (1 - |δ|²/6 + …); here |δ| ≈ 0.0195.
        let delta = Vec3::new(0.01, -0.015, 0.0075);
        let r_d = quat_from_euler(&Vec3::new(0.2, 0.1, -0.7))
            .to_rotation_matrix()
            .into_inner();
        let r = r_d * Rotation3::new(delta).into_inner();
        let (e_r, _) = se3_errors(&r, &r_d, &Vec3::zeros(), &Vec3::zeros());
        let n = delta.norm();
        assert!((e_r - delta * (n.sin() / n)).norm() < 1e-15, "{e_r:?}");
        assert!((e_r - delta).norm() < 0.2 * n * n * n, "{e_r:?}");
        // First order: exp(S(δ)) ≈ I + S(δ) gives e_R = vee(S(δ)) = δ.
        let lin = Mat3::identity() + skew(&delta);
        let (e_lin, _) = se3_errors(&lin, &Mat3::identity(), &Vec3::zeros(), &Vec3::zeros());
        assert!((e_lin - delta).norm() < 1e-15);
        // e_Ω with R = I and R_d rotated by π/2 about z: Ω_d = e1 in R_d is e2 in B.
        let r_d = Rotation3::from_axis_angle(&Vec3::z_axis(), std::f64::consts::FRAC_PI_2);
        let (_, e_w) = se3_errors(
            &Mat3::identity(),
            r_d.matrix(),
            &Vec3::zeros(),
            &Vec3::new(1.0, 0.0, 0.0),
        );
        assert!((e_w - Vec3::new(0.0, -1.0, 0.0)).norm() < 1e-15, "{e_w:?}");
    }

    #[test]
    fn hover_at_reference_needs_weight_and_level_attitude() {
        let mut c = Se3::new(Se3Gains::default(), nominal());
        let p = Vec3::new(1.0, 2.0, 3.0);
        let out = c
            .outer(
                &meas_at(p, Vec3::zeros(), Vec3::zeros()),
                &RefPoint::fixed(p, 0.0),
                0.01,
            )
            .unwrap();
        assert!((out.thrust - 2.9 * 9.81).abs() < 1e-12);
        assert!(out.attitude.norm() < 1e-15);
        assert!(c
            .desired_attitude()
            .relative_eq(&Mat3::identity(), 1e-15, 1e-15));
        let tau = c
            .inner(&meas_at(p, Vec3::zeros(), Vec3::zeros()), 0.001)
            .unwrap();
        assert!(tau.norm() < 1e-15);
    }

    #[test]
    fn desired_frame_points_the_force_and_keeps_the_heading() {
        let mut c = Se3::new(Se3Gains::default(), nominal());
        let r = RefPoint {
            pos: Vec3::new(0.5, -0.3, 0.2),
            vel: Vec3::new(0.1, 0.2, 0.0),
            acc: Vec3::new(0.5, -0.3, 0.2),
            yaw: 0.7,
        };
        let meas = meas_at(Vec3::zeros(), Vec3::new(0.05, -0.02, 0.6), Vec3::zeros());
        let out = c.outer(&meas, &r, 0.01).unwrap();
        let g = Se3Gains::default();
        let want = g.k_x * r.pos + g.k_v * r.vel + 2.9 * (Vec3::new(0.0, 0.0, 9.81) + r.acc);
        let rd = *c.desired_attitude();
        assert!((rd.transpose() * rd - Mat3::identity()).norm() < 1e-12);
        assert!((rd.determinant() - 1.0).abs() < 1e-12);
        assert!((rd.column(2) - want.normalize()).norm() < 1e-12);
        // b2d ⊥ b1d = (cos ψ_d, sin ψ_d, 0) and b1 in the plane of b1d and b3d.
        let b1d = Vec3::new(0.7f64.cos(), 0.7f64.sin(), 0.0);
        assert!(rd.column(1).dot(&b1d).abs() < 1e-12);
        // The reported Euler angles reproduce R_d; thrust is F projected on z_B.
        let back = quat_from_euler(&out.attitude)
            .to_rotation_matrix()
            .into_inner();
        assert!((back - rd).norm() < 1e-12);
        let zb = meas.q * Vec3::z();
        assert!((out.thrust - want.dot(&zb)).abs() < 1e-9);
    }

    #[test]
    fn torque_opposes_attitude_and_rate_errors() {
        let mut c = Se3::new(Se3Gains::default(), nominal());
        let p = Vec3::zeros();
        c.outer(
            &meas_at(p, Vec3::zeros(), Vec3::zeros()),
            &RefPoint::fixed(p, 0.0),
            0.01,
        )
        .unwrap();
        let tau = c
            .inner(
                &meas_at(p, Vec3::new(0.02, -0.03, 0.01), Vec3::zeros()),
                0.001,
            )
            .unwrap();
        assert!(tau.x < 0.0 && tau.y > 0.0 && tau.z < 0.0, "{tau:?}");
        let tau = c
            .inner(&meas_at(p, Vec3::zeros(), Vec3::new(0.0, 0.0, 0.5)), 0.001)
            .unwrap();
        assert!(
            (tau.z + Se3Gains::default().k_omega[2] * 0.5).abs() < 1e-12,
            "{tau:?}"
        );
    }

    #[test]
    fn invalid_gains_name_the_field() {
        let mut g = Se3Gains {
            k_v: -1.0,
            ..Default::default()
        };
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("controller.k_v"), "{e}");
        g.k_v = 1.0;
        g.k_omega[1] = f64::NAN;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("controller.k_omega[1]"), "{e}");
        g.k_omega[1] = 1.0;
        g.tau_d = 0.0;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("controller.tau_d"), "{e}");
    }
}
