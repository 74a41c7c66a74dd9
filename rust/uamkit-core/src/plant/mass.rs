//! The arm's mass terms at one instant: everything in the dynamics that depends on time
//! (through the arm's kinematics and the payload) but not on the state — computed once
//! per time point and shared by the RK4 stages.

use crate::arm::ArmKinematics;
use crate::math::{Mat3, Vec3};

/// Mass properties of the whole vehicle at one instant (B axes, relative to O).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Total mass `M`, kg.
    pub mass: f64,
    /// CoG offset `r` from O, m (B).
    pub cog: Vec3,
    /// `ṙ`, m/s (relative to B).
    pub cog_dot: Vec3,
    /// `r̈`, m/s² (relative to B).
    pub cog_ddot: Vec3,
}

/// Time-dependent mass terms of SPEC §3 (B axes). With `ρ_i` the arm's point masses
/// `m_i` relative to O (the body's own mass sits at O and adds nothing to the sums):
///
/// - `J_arm = Σ m_i (|ρ_i|² I - ρ_i ρ_iᵀ)`, `K = Σ m_i (ρ_i·ρ̇_i I - ρ̇_i ρ_iᵀ)`;
/// - about the CoG (parallel axes): `J_c = J_b + J_arm - M(|r|² I - r rᵀ)`,
///   `J̇_c = J̇_arm - M(2 r·ṙ I - ṙ rᵀ - r ṙᵀ)`, `h = Σ m_i ρ_i×ρ̇_i - M r×ṙ`,
///   `ḣ = Σ m_i ρ_i×ρ̈_i - M r×r̈` — the sums over every mass relative to the CoG of
///   SPEC §3a, rewritten about O.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassTerms {
    /// Total mass `M`, kg.
    pub mass: f64,
    /// CoG offset `r`, m.
    pub cog: Vec3,
    /// `ṙ`, m/s.
    pub cog_dot: Vec3,
    /// `r̈`, m/s².
    pub cog_ddot: Vec3,
    /// `J_c`, kg·m².
    pub jc: Mat3,
    /// `J_c⁻¹`.
    pub jc_inv: Mat3,
    /// `J̇_c`, kg·m²/s.
    pub jc_dot: Mat3,
    /// `h`, kg·m²/s.
    pub h: Vec3,
    /// `ḣ`, N·m.
    pub h_dot: Vec3,
    /// `J_arm` about O, kg·m².
    pub j_arm: Mat3,
    /// `K`, kg·m²/s.
    pub k_arm: Mat3,
    /// `Σ m_i ρ_i × ρ̈_i`, N·m.
    pub rho_x_rhoddot: Vec3,
}

impl MassTerms {
    /// Terms for the kinematics `kin`, link masses, payload mass at the last slot (0 when
    /// not held), body mass and body inertia `J_b`.
    pub fn new(
        kin: &ArmKinematics,
        links: &[f64],
        payload: f64,
        body_mass: f64,
        j_b: &Mat3,
    ) -> Self {
        let mut total = body_mass;
        let (mut s0, mut s1, mut s2) = (Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
        // Second moments S_pp = Σ m ρ ρᵀ and S_dp = Σ m ρ̇ ρᵀ give J_arm, J̇_arm and K.
        let mut s_pp = Mat3::zeros();
        let mut s_dp = Mat3::zeros();
        let (mut hv, mut hd) = (Vec3::zeros(), Vec3::zeros());
        let eye = Mat3::identity();
        for i in 0..kin.masses {
            let m = if i < links.len() {
                links[i]
            } else if i == kin.masses - 1 {
                payload
            } else {
                0.0
            };
            if m == 0.0 {
                continue;
            }
            let (p, pd, pdd) = (kin.rho[i], kin.rho_dot[i], kin.rho_ddot[i]);
            total += m;
            let mp = m * p;
            s0 += mp;
            s1 += m * pd;
            s2 += m * pdd;
            s_pp += mp * p.transpose();
            s_dp += (m * pd) * p.transpose();
            hv += mp.cross(&pd);
            hd += mp.cross(&pdd);
        }
        let tr_dp = s_dp.trace();
        let j_arm = eye * s_pp.trace() - s_pp;
        let j_arm_dot = eye * (2.0 * tr_dp) - s_dp - s_dp.transpose();
        let k_arm = eye * tr_dp - s_dp;
        let (r, rd, rdd) = (s0 / total, s1 / total, s2 / total);
        let rrt = r * r.transpose();
        let rdrt = rd * r.transpose();
        let jc = j_b + j_arm - total * (eye * r.norm_squared() - rrt);
        let jc_dot = j_arm_dot - total * (eye * (2.0 * r.dot(&rd)) - rdrt - rdrt.transpose());
        // J_c ≥ J_b about any axis (point masses only add inertia), so it is invertible.
        let jc_inv = jc
            .try_inverse()
            .unwrap_or_else(|| Mat3::from_element(f64::NAN));
        MassTerms {
            mass: total,
            cog: r,
            cog_dot: rd,
            cog_ddot: rdd,
            jc,
            jc_inv,
            jc_dot,
            h: hv - total * r.cross(&rd),
            h_dot: hd - total * r.cross(&rdd),
            j_arm,
            k_arm,
            rho_x_rhoddot: hd,
        }
    }

    /// Mass, CoG and its derivatives.
    pub fn properties(&self) -> MassProperties {
        MassProperties {
            mass: self.mass,
            cog: self.cog,
            cog_dot: self.cog_dot,
            cog_ddot: self.cog_ddot,
        }
    }
}
