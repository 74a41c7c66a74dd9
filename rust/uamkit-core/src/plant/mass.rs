//! The arm's mass terms at one instant: everything in the dynamics that depends on time
//! (through the arm's kinematics and the payload) but not on the state — computed once
//! per time point and shared by the RK4 stages.

use crate::arm::ArmKinematics;
use nalgebra::{Matrix3, Vector3};

use super::rhs::{add, cross, dot, mat_add, mat_sub, scale, sub};
use crate::lanes::{LaneVec, Real};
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
pub struct MassTerms<T = f64> {
    /// Total mass `M`, kg.
    pub mass: T,
    /// CoG offset `r`, m.
    pub cog: Vector3<T>,
    /// `ṙ`, m/s.
    pub cog_dot: Vector3<T>,
    /// `r̈`, m/s².
    pub cog_ddot: Vector3<T>,
    /// `J_c`, kg·m².
    pub jc: Matrix3<T>,
    /// `J_c⁻¹`.
    pub jc_inv: Matrix3<T>,
    /// `J̇_c`, kg·m²/s.
    pub jc_dot: Matrix3<T>,
    /// `h`, kg·m²/s.
    pub h: Vector3<T>,
    /// `ḣ`, N·m.
    pub h_dot: Vector3<T>,
    /// `J_arm` about O, kg·m².
    pub j_arm: Matrix3<T>,
    /// `K`, kg·m²/s.
    pub k_arm: Matrix3<T>,
    /// `Σ m_i ρ_i × ρ̈_i`, N·m.
    pub rho_x_rhoddot: Vector3<T>,
}

/// Point-mass moments about O (B axes) of a set of masses `m_i` at `ρ_i` moving with
/// `ρ̇_i`, `ρ̈_i` relative to B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments<T = f64> {
    /// `Σ m_i ρ_i`, kg·m.
    pub s0: Vector3<T>,
    /// `Σ m_i ρ̇_i`, kg·m/s.
    pub s1: Vector3<T>,
    /// `Σ m_i ρ̈_i`, kg·m/s².
    pub s2: Vector3<T>,
    /// `S_pp = Σ m_i ρ_i ρ_iᵀ` as `[xx, yy, zz, xy, xz, yz]`, kg·m².
    pub spp: [T; 6],
    /// `S_dp[r][c] = Σ m_i ρ̇_{i,r} ρ_{i,c}`, kg·m²/s.
    pub sdp: [[T; 3]; 3],
    /// `Σ m_i ρ_i × ρ̇_i`, kg·m²/s.
    pub hv: Vector3<T>,
    /// `Σ m_i ρ_i × ρ̈_i`, N·m.
    pub hd: Vector3<T>,
}

impl Moments<f64> {
    /// No mass.
    pub fn zero() -> Self {
        Moments {
            s0: Vec3::zeros(),
            s1: Vec3::zeros(),
            s2: Vec3::zeros(),
            spp: [0.0; 6],
            sdp: [[0.0; 3]; 3],
            hv: Vec3::zeros(),
            hd: Vec3::zeros(),
        }
    }

    /// Adds a point mass `m` (kg) at `p` (m) moving with `pd` (m/s), `pdd` (m/s²);
    /// nothing for `m = 0`.
    #[inline(always)]
    pub fn add(&mut self, m: f64, p: &Vec3, pd: &Vec3, pdd: &Vec3) {
        if m == 0.0 {
            return;
        }
        self.accumulate(m, p, pd, pdd);
    }
}

impl<T: Real> Moments<T> {
    /// [`Moments::add`] without the test for `m = 0`, for any number type.
    #[inline(always)]
    fn accumulate(&mut self, m: T, p: &Vector3<T>, pd: &Vector3<T>, pdd: &Vector3<T>) {
        let mp = scale(p, m);
        let mpd = scale(pd, m);
        self.s0 = add(&self.s0, &mp);
        self.s1 = add(&self.s1, &mpd);
        self.s2 = add(&self.s2, &scale(pdd, m));
        self.spp[0] += mp[0] * p[0];
        self.spp[1] += mp[1] * p[1];
        self.spp[2] += mp[2] * p[2];
        self.spp[3] += mp[0] * p[1];
        self.spp[4] += mp[0] * p[2];
        self.spp[5] += mp[1] * p[2];
        for (r, row) in self.sdp.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v += mpd[r] * p[c];
            }
        }
        self.hv = add(&self.hv, &cross(&mp, pd));
        self.hd = add(&self.hd, &cross(&mp, pdd));
    }
}

/// The arm's own share of the mass terms at one instant: the moments of the link masses
/// and the kinematics of the payload slot — all that [`MassTerms`] needs from the arm's
/// kinematics. It depends on time and the arm only (not on the payload mass, the body or
/// the state), so runs that share the arm and the time grid can share it (`sim::batch`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSums {
    /// Moments of the link masses, relative to O.
    pub links: Moments,
    /// Payload slot (last DH origin): position (m), velocity (m/s), acceleration (m/s²),
    /// relative to B; `None` for an arm without a payload slot.
    pub payload: Option<[Vec3; 3]>,
}

impl ArmSums {
    /// The sums for the kinematics `kin` and the link masses (kg, one per segment).
    pub fn new(kin: &ArmKinematics, links: &[f64]) -> Self {
        let mut a = ArmSums {
            links: Moments::zero(),
            payload: None,
        };
        for i in 0..kin.masses {
            if i >= links.len() {
                if i == kin.masses - 1 {
                    a.payload = Some([kin.rho[i], kin.rho_dot[i], kin.rho_ddot[i]]);
                }
                continue;
            }
            a.links
                .add(links[i], &kin.rho[i], &kin.rho_dot[i], &kin.rho_ddot[i]);
        }
        a
    }
}

impl MassTerms<f64> {
    /// Terms for the kinematics `kin`, link masses, payload mass at the last slot (0 when
    /// not held), body mass and body inertia `J_b`.
    pub fn new(
        kin: &ArmKinematics,
        links: &[f64],
        payload: f64,
        body_mass: f64,
        j_b: &Mat3,
    ) -> Self {
        Self::from_sums(&ArmSums::new(kin, links), links, payload, body_mass, j_b)
    }

    /// Terms from the arm's sums (see [`ArmSums`]; `links` are the link masses they were
    /// made with, kg), the payload mass at the payload slot (kg, 0 when not held), the body
    /// mass (kg) and `J_b` (kg·m², B). Equal bit for bit to [`MassTerms::new`] on the
    /// kinematics the sums came from.
    pub fn from_sums(
        sums: &ArmSums,
        links: &[f64],
        payload: f64,
        body_mass: f64,
        j_b: &Mat3,
    ) -> Self {
        let mut m = MassTerms::zeroed();
        m.set_from_sums(sums, links, payload, body_mass, j_b);
        m
    }

    /// All terms zero (a placeholder to [`MassTerms::set_from_sums`] into).
    pub fn zeroed() -> Self {
        MassTerms {
            mass: 0.0,
            cog: Vec3::zeros(),
            cog_dot: Vec3::zeros(),
            cog_ddot: Vec3::zeros(),
            jc: Mat3::zeros(),
            jc_inv: Mat3::zeros(),
            jc_dot: Mat3::zeros(),
            h: Vec3::zeros(),
            h_dot: Vec3::zeros(),
            j_arm: Mat3::zeros(),
            k_arm: Mat3::zeros(),
            rho_x_rhoddot: Vec3::zeros(),
        }
    }

    /// [`MassTerms::from_sums`] written into `self` (no copy of the terms or the sums).
    pub fn set_from_sums(
        &mut self,
        sums: &ArmSums,
        links: &[f64],
        payload: f64,
        body_mass: f64,
        j_b: &Mat3,
    ) {
        // Masses summed in the order body, links, payload.
        let mut total = body_mass;
        for &m in links {
            if m != 0.0 {
                total += m;
            }
        }
        let mut mo = sums.links;
        if let Some([p, pd, pdd]) = &sums.payload {
            if payload != 0.0 {
                total += payload;
                mo.add(payload, p, pd, pdd);
            }
        }
        finish(self, &mo, total, j_b);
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

impl MassTerms<f64> {
    /// How many `f64` values the terms hold (the lane stepper's flat layout).
    pub(crate) const FLAT: usize = 64;

    /// The terms as `TERMS` values, in the order of the fields (matrices column-major).
    #[inline(always)]
    pub(crate) fn flat(&self) -> [f64; Self::FLAT] {
        let mut out = [0.0; Self::FLAT];
        let mut k = 0;
        let mut put = |s: &[f64]| {
            out[k..k + s.len()].copy_from_slice(s);
            k += s.len();
        };
        put(&[self.mass]);
        put(self.cog.as_slice());
        put(self.cog_dot.as_slice());
        put(self.cog_ddot.as_slice());
        put(self.jc.as_slice());
        put(self.jc_inv.as_slice());
        put(self.jc_dot.as_slice());
        put(self.h.as_slice());
        put(self.h_dot.as_slice());
        put(self.j_arm.as_slice());
        put(self.k_arm.as_slice());
        put(self.rho_x_rhoddot.as_slice());
        out
    }
}

impl<T: Real> MassTerms<T> {
    /// The terms whose value `k` ([`MassTerms::flat`]'s order) is `f(k)`.
    #[inline(always)]
    pub(crate) fn from_flat(mut f: impl FnMut(usize) -> T) -> Self {
        let v = |f: &mut dyn FnMut(usize) -> T, k: usize| Vector3::new(f(k), f(k + 1), f(k + 2));
        let m = |f: &mut dyn FnMut(usize) -> T, k: usize| Matrix3::from_fn(|r, c| f(k + 3 * c + r));
        MassTerms {
            mass: f(0),
            cog: v(&mut f, 1),
            cog_dot: v(&mut f, 4),
            cog_ddot: v(&mut f, 7),
            jc: m(&mut f, 10),
            jc_inv: m(&mut f, 19),
            jc_dot: m(&mut f, 28),
            h: v(&mut f, 37),
            h_dot: v(&mut f, 40),
            j_arm: m(&mut f, 43),
            k_arm: m(&mut f, 52),
            rho_x_rhoddot: v(&mut f, 61),
        }
    }
}

impl<T: Real> MassTerms<T> {
    /// [`MassTerms::set_from_sums`] of `N` plants at one time point whose arms have the
    /// same sums `sums` (and link masses `links`, kg), in the lanes of `T`: lane `l` with
    /// payload mass `payload[l]` (kg, 0 when not held), body mass `body_mass[l]` (kg) and
    /// lane `l` of `j_b`; equal lane by lane to the scalar terms bit for bit.
    #[cfg_attr(debug_assertions, inline(never))]
    #[cfg_attr(not(debug_assertions), inline(always))]
    pub(crate) fn set_from_shared_sums<const N: usize>(
        &mut self,
        sums: &ArmSums,
        links: &[f64],
        payload: [f64; N],
        body_mass: [f64; N],
        j_b: &Matrix3<T>,
    ) where
        T: LaneVec<N>,
    {
        // Masses summed in the order body, links, payload (as the scalar terms).
        let total = T::from_array(std::array::from_fn(|l| {
            let mut total = body_mass[l];
            for &m in links {
                if m != 0.0 {
                    total += m;
                }
            }
            if sums.payload.is_some() && payload[l] != 0.0 {
                total += payload[l];
            }
            total
        }));
        let mut mo = Moments::splat(&sums.links);
        if let Some([p, pd, pdd]) = &sums.payload {
            if payload.iter().any(|m| *m != 0.0) {
                let v = |x: &Vec3| Vector3::new(T::splat(x.x), T::splat(x.y), T::splat(x.z));
                let mut with = mo;
                with.accumulate(T::from_array(payload), &v(p), &v(pd), &v(pdd));
                let held = payload.map(|m| m != 0.0);
                if held.iter().all(|h| *h) {
                    mo = with;
                } else {
                    // The lanes without a payload keep the links' moments (no `0 · ρ`
                    // added).
                    mo.take_lanes(&with, &held);
                }
            }
        }
        finish(self, &mo, total, j_b);
    }
}

impl<T: Real> Moments<T> {
    /// The scalar moments `m` in every lane.
    #[inline(always)]
    fn splat(m: &Moments) -> Self {
        let v = |x: &Vec3| Vector3::new(T::splat(x.x), T::splat(x.y), T::splat(x.z));
        Moments {
            s0: v(&m.s0),
            s1: v(&m.s1),
            s2: v(&m.s2),
            spp: m.spp.map(T::splat),
            sdp: m.sdp.map(|r| r.map(T::splat)),
            hv: v(&m.hv),
            hd: v(&m.hd),
        }
    }

    /// Takes lane `l` of every moment from `other` where `mask[l]`.
    #[inline(always)]
    fn take_lanes<const N: usize>(&mut self, other: &Self, mask: &[bool; N])
    where
        T: LaneVec<N>,
    {
        let pick = |a: &mut T, b: &T| {
            let (x, y) = (a.to_array(), b.to_array());
            *a = T::from_array(std::array::from_fn(|l| if mask[l] { y[l] } else { x[l] }));
        };
        for i in 0..3 {
            pick(&mut self.s0[i], &other.s0[i]);
            pick(&mut self.s1[i], &other.s1[i]);
            pick(&mut self.s2[i], &other.s2[i]);
            pick(&mut self.hv[i], &other.hv[i]);
            pick(&mut self.hd[i], &other.hd[i]);
            for c in 0..3 {
                pick(&mut self.sdp[i][c], &other.sdp[i][c]);
            }
        }
        for i in 0..6 {
            pick(&mut self.spp[i], &other.spp[i]);
        }
    }
}

/// The terms about the CoG from the moments `mo` about O, the total mass `total` (kg)
/// and `J_b` (kg·m², B), written into `out`: the rest of [`MassTerms::set_from_sums`],
/// for any number type.
#[cfg_attr(debug_assertions, inline(never))]
#[cfg_attr(not(debug_assertions), inline(always))]
fn finish<T: Real>(out: &mut MassTerms<T>, mo: &Moments<T>, total: T, j_b: &Matrix3<T>) {
    let Moments {
        s0,
        s1,
        s2,
        spp,
        sdp,
        hv,
        hd,
    } = *mo;
    let two = T::splat(2.0);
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
        two * (tr_dp - sdp[0][0]),
        two * (tr_dp - sdp[1][1]),
        two * (tr_dp - sdp[2][2]),
        -(sdp[0][1] + sdp[1][0]),
        -(sdp[0][2] + sdp[2][0]),
        -(sdp[1][2] + sdp[2][1]),
    );
    let k_arm = Matrix3::new(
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
    // One division; the CoG and its rates by the reciprocal.
    let inv_total = T::one() / total;
    let (r, rd, rdd) = (
        scale(&s0, inv_total),
        scale(&s1, inv_total),
        scale(&s2, inv_total),
    );
    // Parallel axes: J_c = J_b + J_arm - M(|r|² I - r rᵀ), and its rate.
    // (`0 + r·r` is nalgebra's `norm_squared`, bit for bit.)
    let rr = T::zero() + dot(&r, &r);
    let jc = mat_sub(
        &mat_add(j_b, &j_arm),
        &sym(
            total * (rr - r.x * r.x),
            total * (rr - r.y * r.y),
            total * (rr - r.z * r.z),
            -total * r.x * r.y,
            -total * r.x * r.z,
            -total * r.y * r.z,
        ),
    );
    let rrd = two * dot(&r, &rd);
    let jc_dot = mat_sub(
        &j_arm_dot,
        &sym(
            total * (rrd - two * rd.x * r.x),
            total * (rrd - two * rd.y * r.y),
            total * (rrd - two * rd.z * r.z),
            -total * (rd.x * r.y + r.x * rd.y),
            -total * (rd.x * r.z + r.x * rd.z),
            -total * (rd.y * r.z + r.y * rd.z),
        ),
    );
    // J_c ≥ J_b about any axis (point masses only add inertia), so it is invertible.
    out.jc_inv = sym_inverse(&jc);
    out.mass = total;
    out.cog = r;
    out.cog_dot = rd;
    out.cog_ddot = rdd;
    out.jc = jc;
    out.jc_dot = jc_dot;
    out.h = sub(&hv, &scale(&cross(&r, &rd), total));
    out.h_dot = sub(&hd, &scale(&cross(&r, &rdd), total));
    out.j_arm = j_arm;
    out.k_arm = k_arm;
    out.rho_x_rhoddot = hd;
}

/// The symmetric matrix with diagonal `(xx, yy, zz)` and off-diagonal `xy, xz, yz`.
#[inline(always)]
fn sym<T: Real>(xx: T, yy: T, zz: T, xy: T, xz: T, yz: T) -> Matrix3<T> {
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// Inverse of a symmetric 3×3 matrix by its adjugate (NaN if singular).
#[inline(always)]
fn sym_inverse<T: Real>(m: &Matrix3<T>) -> Matrix3<T> {
    let (a, b, c) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let (d, e, f) = (m[(0, 1)], m[(0, 2)], m[(1, 2)]);
    let c00 = b * c - f * f;
    let c11 = a * c - e * e;
    let c22 = a * b - d * d;
    let c01 = e * f - d * c;
    let c02 = d * f - b * e;
    let c12 = d * e - a * f;
    let det = a * c00 + d * c01 + e * c02;
    // One division, six products (a division costs several products' time).
    let inv = T::one() / det;
    let s = |v: T| (v * inv).nan_where_singular(det);
    sym(s(c00), s(c11), s(c22), s(c01), s(c02), s(c12))
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::arm::reference_tests::{fd5, joint_path, model_and_state, points, reference_points};
    use crate::arm::{ArmConfig, ArmModel, JointState};

    /// Every point mass (the body at O first), by SPEC §3a's definitions relative to the
    /// CoG, from the reference positions alone: `(M, r, J_c)` at the joint path's `s`.
    fn reference_cog_inertia(
        cfg: &ArmConfig,
        js: &JointState,
        s: f64,
        masses: &[f64],
        j_b: &Mat3,
    ) -> (f64, Vec3, Mat3) {
        let p = points(cfg, &joint_path(js, s));
        let total: f64 = masses.iter().sum();
        let r = (1..masses.len())
            .map(|k| masses[k] * p[k - 1])
            .sum::<Vec3>()
            / total;
        let mut jc = *j_b;
        for (k, &m) in masses.iter().enumerate() {
            let d = if k == 0 { -r } else { p[k - 1] - r };
            jc += m * (d.norm_squared() * Mat3::identity() - d * d.transpose());
        }
        (total, r, jc)
    }

    fn close(a: &Mat3, b: &Mat3, tol: f64) -> bool {
        (a - b).norm() <= tol * (1.0 + b.norm())
    }

    fn close3(a: &Vec3, b: &Vec3, tol: f64) -> bool {
        (a - b).norm() <= tol * (1.0 + b.norm())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// `M`, `r` and its derivatives, `J_c`, `J̇_c`, `h`, `ḣ`, `J_arm`, `K` and
        /// `Σ m ρ × ρ̈` equal point-mass sums over the homogeneous-transform reference
        /// (time derivatives by finite differences), for random arms, link masses, payloads,
        /// body masses and inertias.
        #[test]
        fn mass_terms_match_point_mass_sums(
            (cfg, arm, js) in model_and_state(),
            payload in prop_oneof![Just(0.0), 0.0..2.0f64],
            body in 0.5..3.0f64,
            jb in prop::array::uniform3(0.01..0.1f64),
        ) {
            let kin = arm.kinematics_at(&js);
            let j_b = Mat3::from_diagonal(&Vec3::from(jb));
            let mt = MassTerms::new(&kin, arm.link_masses(), payload, body, &j_b);
            // Masses: body, links, then the payload slot.
            let mut masses = vec![body];
            masses.extend_from_slice(&cfg.link_masses);
            masses.push(payload);
            let (p, v, a) = reference_points(&cfg, &js);
            let arm_m = &masses[1..];
            let h = 1e-3;
            let (total, r, jc) = reference_cog_inertia(&cfg, &js, 0.0, &masses, &j_b);
            let (_, rd, rdd) = fd5(|s| {
                let (_, r, _) = reference_cog_inertia(&cfg, &js, s, &masses, &j_b);
                vec![r.x, r.y, r.z]
            }, h);
            let (rd, rdd) = (Vec3::from_column_slice(&rd), Vec3::from_column_slice(&rdd));
            let (_, jcd, _) = fd5(|s| {
                reference_cog_inertia(&cfg, &js, s, &masses, &j_b).2.as_slice().to_vec()
            }, h);
            let jcd = Mat3::from_column_slice(&jcd);
            prop_assert!((mt.mass - total).abs() < 1e-14 * total, "M {} vs {total}", mt.mass);
            prop_assert!(close3(&mt.cog, &r, 1e-13), "r {:?} vs {r:?}", mt.cog);
            prop_assert!(close3(&mt.cog_dot, &rd, 1e-9), "ṙ {:?} vs {rd:?}", mt.cog_dot);
            prop_assert!(close3(&mt.cog_ddot, &rdd, 2e-7), "r̈ {:?} vs {rdd:?}", mt.cog_ddot);
            prop_assert!(close(&mt.jc, &jc, 1e-13), "J_c {} vs {jc}", mt.jc);
            prop_assert!(close(&mt.jc_dot, &jcd, 1e-9), "J̇_c {} vs {jcd}", mt.jc_dot);
            prop_assert!(close(&(mt.jc_inv * jc), &Mat3::identity(), 1e-10));
            // h, ḣ relative to the CoG (the body at O moves with ḋ_b = -ṙ).
            let (mut hv, mut hd) = (body * (-r).cross(&(-rd)), body * (-r).cross(&(-rdd)));
            let (mut j_arm, mut k_arm, mut rxa) = (Mat3::zeros(), Mat3::zeros(), Vec3::zeros());
            for (i, &m) in arm_m.iter().enumerate() {
                let (d, dd, ddd) = (p[i] - r, v[i] - rd, a[i] - rdd);
                hv += m * d.cross(&dd);
                hd += m * d.cross(&ddd);
                j_arm += m * (p[i].norm_squared() * Mat3::identity() - p[i] * p[i].transpose());
                k_arm += m * (p[i].dot(&v[i]) * Mat3::identity() - v[i] * p[i].transpose());
                rxa += m * p[i].cross(&a[i]);
            }
            prop_assert!(close3(&mt.h, &hv, 1e-9), "h {:?} vs {hv:?}", mt.h);
            prop_assert!(close3(&mt.h_dot, &hd, 2e-7), "ḣ {:?} vs {hd:?}", mt.h_dot);
            prop_assert!(close(&mt.j_arm, &j_arm, 1e-13), "J_arm {} vs {j_arm}", mt.j_arm);
            prop_assert!(close(&mt.k_arm, &k_arm, 1e-9), "K {} vs {k_arm}", mt.k_arm);
            prop_assert!(close3(&mt.rho_x_rhoddot, &rxa, 2e-7), "Σρ×ρ̈ {:?} vs {rxa:?}",
                         mt.rho_x_rhoddot);
            let props = mt.properties();
            prop_assert_eq!(
                (props.mass, props.cog, props.cog_dot, props.cog_ddot),
                (mt.mass, mt.cog, mt.cog_dot, mt.cog_ddot)
            );
        }
    }

    #[test]
    fn the_payload_sits_at_the_last_origin() {
        // One row: no link masses, only the payload slot at o_1.
        let cfg = ArmConfig {
            dh: vec![crate::arm::DhRow {
                alpha: 0.4,
                a: 0.2,
                d: -0.1,
                theta: 0.3,
                joint: false,
            }],
            link_masses: vec![],
            joints: crate::arm::JointTrajectoryConfig::Fixed { angles: vec![] },
            ..Default::default()
        };
        let arm = ArmModel::new(&cfg).unwrap();
        let kin = arm.kinematics(0.0);
        let o1 = kin.origins[0];
        let mt = MassTerms::new(&kin, arm.link_masses(), 2.0, 1.0, &Mat3::identity());
        assert!((mt.mass - 3.0).abs() < 1e-15);
        assert!((mt.cog - o1 * 2.0 / 3.0).norm() < 1e-15);
        let jarm = 2.0 * (o1.norm_squared() * Mat3::identity() - o1 * o1.transpose());
        assert!((mt.j_arm - jarm).norm() < 1e-15);
        // Nothing moves: every rate term is zero.
        assert_eq!(
            (mt.h, mt.h_dot, mt.cog_dot),
            (Vec3::zeros(), Vec3::zeros(), Vec3::zeros())
        );
        assert_eq!(mt.jc_dot, Mat3::zeros());
        // Without the payload only the body is left: CoG at O, J_c = J_b.
        let bare = MassTerms::new(&kin, arm.link_masses(), 0.0, 1.0, &Mat3::identity());
        assert_eq!((bare.mass, bare.cog), (1.0, Vec3::zeros()));
        assert!((bare.jc - Mat3::identity()).norm() < 1e-15);
    }

    #[test]
    fn the_flat_layout_holds_every_term_once_in_field_order() {
        let mut k = 0.0;
        let mut next = || {
            k += 1.0;
            k
        };
        let v = |f: &mut dyn FnMut() -> f64| Vec3::new(f(), f(), f());
        let m = |f: &mut dyn FnMut() -> f64| Mat3::from_fn(|_, _| f());
        let mt = MassTerms {
            mass: next(),
            cog: v(&mut next),
            cog_dot: v(&mut next),
            cog_ddot: v(&mut next),
            jc: m(&mut next),
            jc_inv: m(&mut next),
            jc_dot: m(&mut next),
            h: v(&mut next),
            h_dot: v(&mut next),
            j_arm: m(&mut next),
            k_arm: m(&mut next),
            rho_x_rhoddot: v(&mut next),
        };
        let flat = mt.flat();
        // Numbered in field order, matrices column by column (`from_fn` fills columns
        // first): the flat view is 1, 2, …, 64.
        let want: [f64; MassTerms::FLAT] = std::array::from_fn(|i| (i + 1) as f64);
        assert_eq!(flat, want);
        assert_eq!(MassTerms::from_flat(|i| flat[i]), mt);
    }

    #[test]
    fn symmetric_inverse_matches_general() {
        let m = sym(0.05, 0.06, 0.04, 0.003, -0.002, 0.001);
        let inv = sym_inverse(&m);
        assert!((inv * m - Mat3::identity()).norm() < 1e-13);
        assert!((inv - m.try_inverse().unwrap()).norm() < 1e-9);
        assert!(sym_inverse(&Mat3::zeros()).iter().all(|v| v.is_nan()));
        // Singular but not zero (some cofactors nonzero: a plain division would give ±inf),
        // and non-finite: NaN everywhere, so a bad inertia cannot pass for a finite one.
        let singular = sym(1.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        assert!(sym_inverse(&singular).iter().all(|v| v.is_nan()));
        let rank_one = sym(1.0, 1.0, 1.0, 1.0, 1.0, 1.0);
        assert!(sym_inverse(&rank_one).iter().all(|v| v.is_nan()));
        let infinite = sym(f64::INFINITY, 1.0, 1.0, 0.0, 0.0, 0.0);
        assert!(sym_inverse(&infinite).iter().all(|v| v.is_nan()));
    }
}
