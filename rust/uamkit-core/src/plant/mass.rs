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
        // Second moments S_pp = Σ m ρ ρᵀ (symmetric: 6 entries) and S_dp = Σ m ρ̇ ρᵀ give
        // J_arm, J̇_arm and K; written out in scalars (this runs twice per RK4 step).
        let mut spp = [0.0f64; 6]; // xx, yy, zz, xy, xz, yz
        let mut sdp = [[0.0f64; 3]; 3]; // sdp[i][j] = Σ m ρ̇_i ρ_j
        let (mut hv, mut hd) = (Vec3::zeros(), Vec3::zeros());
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
            let mpd = m * pd;
            s0 += mp;
            s1 += mpd;
            s2 += m * pdd;
            spp[0] += mp.x * p.x;
            spp[1] += mp.y * p.y;
            spp[2] += mp.z * p.z;
            spp[3] += mp.x * p.y;
            spp[4] += mp.x * p.z;
            spp[5] += mp.y * p.z;
            for (r, row) in sdp.iter_mut().enumerate() {
                for (c, v) in row.iter_mut().enumerate() {
                    *v += mpd[r] * p[c];
                }
            }
            hv += mp.cross(&pd);
            hd += mp.cross(&pdd);
        }
        let tr_pp = spp[0] + spp[1] + spp[2];
        let j_arm = sym(
            tr_pp - spp[0],
            tr_pp - spp[1],
            tr_pp - spp[2],
            -spp[3],
            -spp[4],
            -spp[5],
        );
        let tr_dp = sdp[0][0] + sdp[1][1] + sdp[2][2];
        // J̇_arm = 2 tr(S_dp) I - S_dp - S_dpᵀ (symmetric), K = tr(S_dp) I - S_dp.
        let j_arm_dot = sym(
            2.0 * (tr_dp - sdp[0][0]),
            2.0 * (tr_dp - sdp[1][1]),
            2.0 * (tr_dp - sdp[2][2]),
            -(sdp[0][1] + sdp[1][0]),
            -(sdp[0][2] + sdp[2][0]),
            -(sdp[1][2] + sdp[2][1]),
        );
        let k_arm = Mat3::new(
            tr_dp - sdp[0][0],
            -sdp[0][1],
            -sdp[0][2],
            -sdp[1][0],
            tr_dp - sdp[1][1],
            -sdp[1][2],
            -sdp[2][0],
            -sdp[2][1],
            tr_dp - sdp[2][2],
        );
        let (r, rd, rdd) = (s0 / total, s1 / total, s2 / total);
        // Parallel axes: J_c = J_b + J_arm - M(|r|² I - r rᵀ), and its rate.
        let rr = r.norm_squared();
        let jc = j_b + j_arm
            - sym(
                total * (rr - r.x * r.x),
                total * (rr - r.y * r.y),
                total * (rr - r.z * r.z),
                -total * r.x * r.y,
                -total * r.x * r.z,
                -total * r.y * r.z,
            );
        let rrd = 2.0 * r.dot(&rd);
        let jc_dot = j_arm_dot
            - sym(
                total * (rrd - 2.0 * rd.x * r.x),
                total * (rrd - 2.0 * rd.y * r.y),
                total * (rrd - 2.0 * rd.z * r.z),
                -total * (rd.x * r.y + r.x * rd.y),
                -total * (rd.x * r.z + r.x * rd.z),
                -total * (rd.y * r.z + r.y * rd.z),
            );
        // J_c ≥ J_b about any axis (point masses only add inertia), so it is invertible.
        let jc_inv = sym_inverse(&jc);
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

/// The symmetric matrix with diagonal `(xx, yy, zz)` and off-diagonal `xy, xz, yz`.
#[inline]
fn sym(xx: f64, yy: f64, zz: f64, xy: f64, xz: f64, yz: f64) -> Mat3 {
    Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// Inverse of a symmetric 3×3 matrix by its adjugate (NaN if singular).
#[inline]
fn sym_inverse(m: &Mat3) -> Mat3 {
    let (a, b, c) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let (d, e, f) = (m[(0, 1)], m[(0, 2)], m[(1, 2)]);
    let c00 = b * c - f * f;
    let c11 = a * c - e * e;
    let c22 = a * b - d * d;
    let c01 = e * f - d * c;
    let c02 = d * f - b * e;
    let c12 = d * e - a * f;
    let det = a * c00 + d * c01 + e * c02;
    if det == 0.0 || !det.is_finite() {
        return Mat3::from_element(f64::NAN);
    }
    sym(c00, c11, c22, c01, c02, c12) / det
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_inverse_matches_general() {
        let m = sym(0.05, 0.06, 0.04, 0.003, -0.002, 0.001);
        let inv = sym_inverse(&m);
        assert!((inv * m - Mat3::identity()).norm() < 1e-13);
        assert!((inv - m.try_inverse().unwrap()).norm() < 1e-9);
        assert!(sym_inverse(&Mat3::zeros()).iter().all(|v| v.is_nan()));
    }
}
