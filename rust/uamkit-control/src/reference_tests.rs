//! The controllers against a second implementation of their formulas, written in the test
//! from SPEC §5a (proposed), §5b (baseline) and the module docs of the SE(3) and PID
//! controllers (SPEC §5c), not from the code: scalar per-axis loops, `std`'s functions,
//! nalgebra's own Euler angles. Random gains (a different value per axis), random nominal
//! models, references and measurement sequences over several outer and inner updates; every
//! output and estimate must agree to 1e-10 (relative). Then the math helpers against
//! identities, and every gain limit at and beyond it with the exact message.

use super::*;
use crate::math::{
    abs, asin, atan2, euler_from_matrix, euler_from_quat, euler_rate_to_body, exp, hypot,
    psi_matrix, quat_from_euler, rem_euclid, rot_x, rot_z, sin_cos, skew, sqrt, tan, wrap_angle,
    Mat3,
};
use nalgebra::{Quaternion, Rotation3};
use std::f64::consts::{FRAC_PI_2, PI};
use std::format;
use std::string::{String, ToString};
use std::vec::Vec;

/// SplitMix64: deterministic pseudo-random numbers (no dev-dependency needed).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    /// Log-uniform in `[lo, hi)` (`lo > 0`).
    fn log(&mut self, lo: f64, hi: f64) -> f64 {
        self.range(lo.ln(), hi.ln()).exp()
    }
    fn arr(&mut self, lo: f64, hi: f64) -> [f64; 3] {
        [self.log(lo, hi), self.log(lo, hi), self.log(lo, hi)]
    }
    fn vec(&mut self, a: f64) -> Vec3 {
        Vec3::new(self.range(-a, a), self.range(-a, a), self.range(-a, a))
    }
    fn coin(&mut self) -> bool {
        self.next_u64() & 1 == 1
    }
}

/// `|a - b| ≤ tol (1 + |b|)`.
fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

fn assert_vec(got: &Vec3, want: &[f64; 3], what: &str) {
    for i in 0..3 {
        assert!(
            close(got[i], want[i], 1e-10),
            "{what}[{i}]: {} vs {} (reference)",
            got[i],
            want[i]
        );
    }
}

fn random_nominal(r: &mut Rng) -> Nominal {
    Nominal {
        mass: r.range(1.0, 5.0),
        inertia: Vec3::new(
            r.range(0.01, 0.03),
            r.range(0.03, 0.05),
            r.range(0.05, 0.08),
        ),
        gravity: r.range(9.0, 10.0),
    }
}

/// Random ZYX Euler angles `(φ, θ, ψ)`, each uniform in `[-max_i, max_i)` (rad).
fn random_euler(r: &mut Rng, max: [f64; 3]) -> Vec3 {
    Vec3::new(
        r.range(-max[0], max[0]),
        r.range(-max[1], max[1]),
        r.range(-max[2], max[2]),
    )
}

/// A random measurement: near-level attitude (tilt up to ~0.4 rad), any yaw.
fn random_meas(r: &mut Rng, t: f64) -> Measured {
    let e = random_euler(r, [0.4, 0.4, PI]);
    Measured::new(t, r.vec(1.0), r.vec(1.0), quat_from_euler(&e), r.vec(1.0))
}

fn random_ref(r: &mut Rng) -> RefPoint {
    RefPoint {
        pos: r.vec(1.0),
        vel: r.vec(0.5),
        acc: r.vec(0.5),
        yaw: r.range(-PI, PI),
    }
}

fn form(r: &mut Rng) -> DerivativeForm {
    if r.coin() {
        DerivativeForm::OutputFirst
    } else {
        DerivativeForm::AdvanceFirst
    }
}

/// The dirty derivative of SPEC §5a: `z_0 = x_0`; output first `(x - z_k)/τ` then
/// `z_{k+1} = z_k + (1 - e^{-Δt/τ})(x - z_k)`; advance first reads after the update.
#[derive(Clone, Copy)]
struct RefDirty {
    tau: f64,
    advance_first: bool,
    z: Option<[f64; 3]>,
}

impl RefDirty {
    fn new(tau: f64, f: DerivativeForm) -> Self {
        RefDirty {
            tau,
            advance_first: f == DerivativeForm::AdvanceFirst,
            z: None,
        }
    }
    fn step(&mut self, x: [f64; 3], dt: f64) -> [f64; 3] {
        let z = self.z.unwrap_or(x);
        let a = 1.0 - (-dt / self.tau).exp();
        let mut next = [0.0; 3];
        let mut out = [0.0; 3];
        for i in 0..3 {
            next[i] = z[i] + a * (x[i] - z[i]);
            out[i] = if self.advance_first {
                (x[i] - next[i]) / self.tau
            } else {
                (x[i] - z[i]) / self.tau
            };
        }
        self.z = Some(next);
        out
    }
}

fn sign(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.signum()
    }
}

fn norm3(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn cross3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `(f, Φ_r)` of the attitude-decoupling map of SPEC §5a for the specific thrust `a`:
/// `f = m |a|`, `Θ_r = Ψ(ψ) a/|a|`, `φ_r = asin Θ_2`, `θ_r = atan2(Θ_1, Θ_3)`.
fn decouple(m: f64, a: &[f64; 3], yaw: f64) -> (f64, [f64; 3]) {
    let n = norm3(a);
    let (s, c) = yaw.sin_cos();
    let th = [
        (c * a[0] + s * a[1]) / n,
        (s * a[0] - c * a[1]) / n,
        a[2] / n,
    ];
    (m * n, [th[1].asin(), th[0].atan2(th[2]), yaw])
}

/// One step of a controller and its reference: the outputs to compare.
struct Outputs {
    thrust: f64,
    att: [f64; 3],
    att_rate: [f64; 3],
    torques: Vec<[f64; 3]>,
    moment: [f64; 3],
    internal: [f64; 3],
}

impl Outputs {
    /// The outer update's `(thrust, attitude, attitude rate)`, the inner updates' torques
    /// and the estimates `(moment, internal)` after them.
    fn new(
        (thrust, att, att_rate): (f64, [f64; 3], [f64; 3]),
        torques: Vec<[f64; 3]>,
        (moment, internal): ([f64; 3], [f64; 3]),
    ) -> Self {
        Outputs {
            thrust,
            att,
            att_rate,
            torques,
            moment,
            internal,
        }
    }
}

/// A reference implementation: one outer update at `(meas, ref, dt_o)`, then one inner
/// update per measurement of the slice at `dt_i`.
type Reference<'a> = dyn FnMut(&Measured, &RefPoint, &[Measured], f64, f64) -> Outputs + 'a;

/// Runs `ticks` outer updates of `c`, each followed by 4 inner updates at random
/// measurements, and compares every output with `reference`, which gets the same inputs.
fn compare<C: Controller>(
    rng: &mut Rng,
    c: &mut C,
    reference: &mut Reference<'_>,
    ticks: usize,
    what: &str,
) {
    let (dt_o, dt_i) = (rng.range(0.005, 0.02), rng.range(0.0005, 0.002));
    for k in 0..ticks {
        let m = random_meas(rng, 0.01 * k as f64);
        let mut r = random_ref(rng);
        if k % 3 == 1 {
            // Reference at the measured yaw: a zero yaw error (sgn(0) = 0).
            r.yaw = m.euler.z;
        }
        let inner: Vec<Measured> = (0..4)
            .map(|j| {
                let mut mi = random_meas(rng, 0.01 * k as f64 + 0.001 * j as f64);
                if j == 2 {
                    mi.euler.z = r.yaw;
                }
                mi
            })
            .collect();
        let want = reference(&m, &r, &inner, dt_o, dt_i);
        let o = c.outer(&m, &r, dt_o).unwrap();
        let tag = format!("{what} tick {k}");
        assert!(
            close(o.thrust, want.thrust, 1e-10),
            "{tag} thrust {} vs {}",
            o.thrust,
            want.thrust
        );
        assert_vec(&o.attitude, &want.att, &format!("{tag} attitude"));
        assert_vec(&o.attitude_rate, &want.att_rate, &format!("{tag} rate"));
        for (j, (mi, w)) in inner.iter().zip(&want.torques).enumerate() {
            let tau = c.inner(mi, dt_i).unwrap();
            assert_vec(&tau, w, &format!("{tag} torque {j}"));
        }
        let e = c.estimates();
        assert_vec(&e.moment, &want.moment, &format!("{tag} moment estimate"));
        assert_vec(
            &e.internal,
            &want.internal,
            &format!("{tag} internal estimate"),
        );
    }
}

fn random_proposed_gains(r: &mut Rng) -> ProposedGains {
    ProposedGains {
        lambda: r.arr(0.5, 10.0),
        beta: r.range(0.0, 3.0),
        rho1: r.log(0.1, 2.0),
        epsilon: r.log(0.05, 1.0),
        k_angle: r.arr(1.0, 20.0),
        k_rate: r.arr(1.0, 20.0),
        xi: r.log(0.005, 0.5),
        nu: r.log(0.005, 0.1),
        rho_l: r.log(0.001, 0.05),
        rho_a: r.range(0.1, 1.0),
        alpha: r.log(0.005, 0.05),
        tau_d: r.log(0.01, 0.2),
        derivative_form: form(r),
        filter: r.coin(),
        dob: r.coin(),
        adaptive: r.coin(),
    }
}

#[test]
fn proposed_matches_spec_5a() {
    let mut rng = Rng(1);
    for case in 0..48 {
        let mut g = random_proposed_gains(&mut rng);
        if case < 8 {
            // Every switch on and off, in both derivative forms, is covered first.
            g.filter = case & 1 == 1;
            g.dob = case & 2 == 2;
            g.adaptive = case & 4 == 4;
        }
        let nom = random_nominal(&mut rng);
        let mut c = Proposed::new(g.clone(), nom);
        let mut dirty = RefDirty::new(g.tau_d, g.derivative_form);
        let (mut att_r, mut rate_r) = ([0.0; 3], [0.0; 3]);
        let mut omega_r: Option<[f64; 3]> = None;
        let mut dhat = [0.0; 3];
        let mut fhat = [0.0; 3];
        let mut reference = |m: &Measured,
                             r: &RefPoint,
                             inner: &[Measured],
                             dt_o: f64,
                             dt_i: f64| {
            let mut a = [0.0; 3];
            for i in 0..3 {
                let d = m.x[i] - r.pos[i];
                let dd = m.v[i] - r.vel[i];
                let s = dd + g.lambda[i] * d;
                let sat = (g.rho1 * s / g.epsilon).clamp(-1.0, 1.0);
                a[i] = r.acc[i] - g.lambda[i] * dd - g.beta * sat - g.rho1 * g.rho1 / g.epsilon * s;
            }
            a[2] += nom.gravity;
            let (thrust, att) = decouple(nom.mass, &a, r.yaw);
            let rate = dirty.step(att, dt_o);
            (att_r, rate_r) = (att, rate);
            let mut torques = Vec::new();
            for mi in inner {
                let (w, jj) = (mi.omega, nom.inertia);
                let mut tau = [0.0; 3];
                let mut wr_next = [0.0; 3];
                let mut chi = [0.0; 3];
                for i in 0..3 {
                    let e = mi.euler[i] - att_r[i];
                    let wrf = -g.k_angle[i] * e - g.rho_l * sign(e) + rate_r[i];
                    let (wr, wr_dot) = if g.filter {
                        let wr = omega_r.map_or(wrf, |o| o[i]);
                        (wr, (wrf - wr) / g.alpha)
                    } else {
                        (wrf, 0.0)
                    };
                    chi[i] = w[i] - wr;
                    let f = if g.dob {
                        g.rho_a * g.rho_a * chi[i] / (g.rho_a * chi[i].abs() + g.nu)
                    } else {
                        0.0
                    };
                    let gyro = match i {
                        0 => (jj[2] - jj[1]) * w[1] * w[2],
                        1 => (jj[0] - jj[2]) * w[0] * w[2],
                        _ => (jj[1] - jj[0]) * w[0] * w[1],
                    };
                    tau[i] =
                        -g.k_rate[i] * chi[i] - e + gyro + nom.mass * dhat[i] + jj[i] * wr_dot - f;
                    fhat[i] = f;
                    wr_next[i] = wrf + (wr - wrf) * (-dt_i / g.alpha).exp();
                }
                if g.filter {
                    omega_r = Some(wr_next);
                }
                if g.adaptive {
                    for i in 0..3 {
                        dhat[i] -= dt_i * g.xi * nom.mass * chi[i];
                    }
                }
                torques.push(tau);
            }
            Outputs::new((thrust, att, rate), torques, (fhat, dhat))
        };
        compare(
            &mut rng,
            &mut c,
            &mut reference,
            6,
            &format!("proposed {case}"),
        );
    }
}

fn random_baseline_gains(r: &mut Rng) -> BaselineGains {
    BaselineGains {
        lambda: r.arr(0.5, 10.0),
        rho1: r.log(0.1, 2.0),
        epsilon: r.log(0.05, 1.0),
        lambda_att: r.arr(1.0, 20.0),
        k_att: r.arr(1.0, 20.0),
        xi: r.log(0.005, 0.5),
        tau_d: r.log(0.01, 0.2),
        derivative_form: form(r),
    }
}

#[test]
fn baseline_matches_spec_5b() {
    let mut rng = Rng(2);
    for case in 0..32 {
        let g = random_baseline_gains(&mut rng);
        let nom = random_nominal(&mut rng);
        let mut c = Baseline::new(g.clone(), nom);
        let mut dirty = RefDirty::new(g.tau_d, g.derivative_form);
        let (mut att0, mut rate0) = ([0.0; 3], [0.0; 3]);
        let mut dhat = [0.0; 3];
        let mut tauhat = [0.0; 3];
        let mut reference =
            |m: &Measured, r: &RefPoint, inner: &[Measured], dt_o: f64, dt_i: f64| {
                let (mass, grav) = (nom.mass, nom.gravity);
                let mut a0 = [0.0; 3];
                let mut s = [0.0; 3];
                for i in 0..3 {
                    let d = m.x[i] - r.pos[i];
                    let dd = m.v[i] - r.vel[i];
                    s[i] = dd + g.lambda[i] * d;
                    a0[i] = r.acc[i] - g.lambda[i] * dd - g.rho1 * g.rho1 / g.epsilon * s[i];
                }
                let t = [a0[0] - dhat[0], a0[1] - dhat[1], a0[2] - dhat[2] + grav];
                let thrust = mass * norm3(&t);
                let (sp, cp) = r.yaw.sin_cos();
                let att = [
                    (a0[0] * sp - a0[1] * cp) / grav,
                    (a0[0] * cp + a0[1] * sp) / grav,
                    r.yaw,
                ];
                let rate = dirty.step(att, dt_o);
                for i in 0..3 {
                    dhat[i] += dt_o * g.xi * mass * s[i];
                }
                (att0, rate0) = (att, rate);
                let mut torques = Vec::new();
                for mi in inner {
                    let w = [mi.omega.x, mi.omega.y, mi.omega.z];
                    let j = nom.inertia;
                    let jw = [j[0] * w[0], j[1] * w[1], j[2] * w[2]];
                    let gyro = cross3(&w, &jw);
                    let mut tau = [0.0; 3];
                    let mut s_att = [0.0; 3];
                    for i in 0..3 {
                        let e = mi.euler[i] - att0[i];
                        let e_dot = w[i] - rate0[i];
                        s_att[i] = e_dot + g.lambda_att[i] * e;
                        tau[i] = -j[i] * g.lambda_att[i] * e_dot + gyro[i]
                            - tauhat[i]
                            - g.k_att[i] * s_att[i];
                    }
                    for i in 0..3 {
                        tauhat[i] += dt_i * g.xi * mass * mass * s_att[i];
                    }
                    torques.push(tau);
                }
                Outputs::new((thrust, att, rate), torques, (tauhat, dhat))
            };
        compare(
            &mut rng,
            &mut c,
            &mut reference,
            6,
            &format!("baseline {case}"),
        );
    }
}

/// `R e3` of a unit quaternion `[w, x, y, z]`, by the textbook formula.
fn z_axis(q: &Quaternion<f64>) -> [f64; 3] {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    [
        2.0 * (x * z + w * y),
        2.0 * (y * z - w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]
}

/// Body rates of ZYX Euler rates, `E(Φ) Φ̇` (SPEC §1 conventions; checked against finite
/// differences in `euler_rate_map_matches_finite_differences_everywhere`).
fn euler_rates_to_body(e: &[f64; 3], d: &[f64; 3]) -> [f64; 3] {
    let (sp, cp) = e[0].sin_cos();
    let (st, ct) = e[1].sin_cos();
    [
        d[0] - st * d[2],
        cp * d[1] + sp * ct * d[2],
        -sp * d[1] + cp * ct * d[2],
    ]
}

/// Random SE(3) gains, with or without the rate feedforward.
fn random_se3_gains(r: &mut Rng, rate_feedforward: bool) -> Se3Gains {
    Se3Gains {
        k_x: r.log(2.0, 100.0),
        k_v: r.log(1.5, 50.0),
        k_r: r.arr(2.0, 50.0),
        k_omega: r.arr(0.1, 5.0),
        tau_d: r.log(0.01, 0.2),
        derivative_form: form(r),
        rate_feedforward,
    }
}

#[test]
fn se3_matches_its_module_docs() {
    let mut rng = Rng(3);
    for case in 0..32 {
        let g = random_se3_gains(&mut rng, case % 2 == 0);
        let nom = random_nominal(&mut rng);
        let mut c = Se3::new(g.clone(), nom);
        let mut dirty = RefDirty::new(g.tau_d, g.derivative_form);
        let mut r_d = Mat3::identity();
        let mut omega_d = [0.0; 3];
        let mut reference =
            |m: &Measured, r: &RefPoint, inner: &[Measured], dt_o: f64, _dt_i: f64| {
                let mut f = [0.0; 3];
                for i in 0..3 {
                    let grav = if i == 2 { nom.gravity } else { 0.0 };
                    f[i] = -g.k_x * (m.x[i] - r.pos[i]) - g.k_v * (m.v[i] - r.vel[i])
                        + nom.mass * (grav + r.acc[i]);
                }
                let zb = z_axis(m.q.quaternion());
                let thrust = f[0] * zb[0] + f[1] * zb[1] + f[2] * zb[2];
                let n = norm3(&f);
                let b3 = [f[0] / n, f[1] / n, f[2] / n];
                let b1d = [r.yaw.cos(), r.yaw.sin(), 0.0];
                let c2 = cross3(&b3, &b1d);
                let n2 = norm3(&c2);
                let b2 = [c2[0] / n2, c2[1] / n2, c2[2] / n2];
                let b1 = cross3(&b2, &b3);
                r_d = Mat3::new(
                    b1[0], b2[0], b3[0], b1[1], b2[1], b3[1], b1[2], b2[2], b3[2],
                );
                let (roll, pitch, yaw) = Rotation3::from_matrix_unchecked(r_d).euler_angles();
                let att = [roll, pitch, yaw];
                let rate = dirty.step(att, dt_o);
                omega_d = if g.rate_feedforward {
                    euler_rates_to_body(&att, &rate)
                } else {
                    [0.0; 3]
                };
                let mut torques = Vec::new();
                for mi in inner {
                    let rot = mi.q.to_rotation_matrix().into_inner();
                    let d = r_d.transpose() * rot - rot.transpose() * r_d;
                    let e_r = [0.5 * d[(2, 1)], 0.5 * d[(0, 2)], 0.5 * d[(1, 0)]];
                    let wd = rot.transpose() * r_d * Vec3::from(omega_d);
                    let w = [mi.omega.x, mi.omega.y, mi.omega.z];
                    let j = nom.inertia;
                    let gyro = cross3(&w, &[j[0] * w[0], j[1] * w[1], j[2] * w[2]]);
                    let mut tau = [0.0; 3];
                    for i in 0..3 {
                        tau[i] = -g.k_r[i] * e_r[i] - g.k_omega[i] * (w[i] - wd[i]) + gyro[i];
                    }
                    torques.push(tau);
                }
                Outputs::new((thrust, att, rate), torques, ([0.0; 3], [0.0; 3]))
            };
        compare(&mut rng, &mut c, &mut reference, 6, &format!("se3 {case}"));
        // The desired attitude is a rotation whose third axis is the force direction.
        let rd = *c.desired_attitude();
        assert!((rd.transpose() * rd - Mat3::identity()).norm() < 1e-12);
        assert!((rd - r_d).norm() < 1e-12);
    }
}

/// `a` wrapped into `(-π, π]` by the textbook formula.
fn wrap(a: f64) -> f64 {
    let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

#[test]
fn pid_matches_its_module_docs() {
    let mut rng = Rng(4);
    for case in 0..48 {
        // Small limits so that every clamp is sometimes active and sometimes not.
        let g = PidGains {
            pos_p: rng.arr(0.5, 5.0),
            vel_p: rng.arr(1.0, 10.0),
            vel_i: rng.arr(0.5, 20.0),
            vel_d: rng.arr(0.01, 0.5),
            vel_i_max: rng.arr(0.01, 0.2),
            vel_d_tau: rng.log(0.01, 0.2),
            vel_max_xy: rng.log(0.3, 3.0),
            vel_max_z: rng.log(0.3, 3.0),
            tilt_max: rng.range(0.05, 1.4),
            thrust_min: rng.range(0.3, 0.99),
            thrust_max: rng.range(1.01, 1.5),
            att_p: rng.arr(2.0, 20.0),
            rate_max: rng.arr(0.5, 5.0),
            rate_p: rng.arr(10.0, 80.0),
            rate_i: rng.arr(50.0, 800.0),
            rate_d: rng.arr(0.01, 0.5),
            rate_i_max: rng.arr(0.001, 0.05),
            rate_d_tau: rng.log(0.002, 0.02),
            tau_d: rng.log(0.01, 0.2),
            derivative_form: form(&mut rng),
        };
        g.validate().unwrap();
        let nom = random_nominal(&mut rng);
        let mut c = Pid::new(g.clone(), nom);
        let mut dirty = RefDirty::new(g.tau_d, g.derivative_form);
        let mut vel_dirty = RefDirty::new(g.vel_d_tau, DerivativeForm::OutputFirst);
        let mut rate_dirty = RefDirty::new(g.rate_d_tau, DerivativeForm::OutputFirst);
        let (mut att_r, mut rate_r) = ([0.0; 3], [0.0; 3]);
        let mut iv = [0.0; 3];
        let mut ir = [0.0; 3];
        let mut reference =
            |m: &Measured, r: &RefPoint, inner: &[Measured], dt_o: f64, dt_i: f64| {
                let grav = nom.gravity;
                let mut v_sp = [0.0; 3];
                for i in 0..3 {
                    v_sp[i] = r.vel[i] + g.pos_p[i] * (r.pos[i] - m.x[i]);
                }
                let h = (v_sp[0] * v_sp[0] + v_sp[1] * v_sp[1]).sqrt();
                if h > g.vel_max_xy {
                    v_sp[0] *= g.vel_max_xy / h;
                    v_sp[1] *= g.vel_max_xy / h;
                }
                v_sp[2] = v_sp[2].clamp(-g.vel_max_z, g.vel_max_z);
                let a_m = vel_dirty.step([m.v.x, m.v.y, m.v.z], dt_o);
                let mut a = [0.0; 3];
                let mut e_v = [0.0; 3];
                for i in 0..3 {
                    e_v[i] = v_sp[i] - m.v[i];
                    a[i] =
                        r.acc[i] + g.vel_p[i] * e_v[i] + iv[i] - g.vel_d[i] * (a_m[i] - r.acc[i]);
                }
                a[2] += grav;
                let a_max = g.thrust_max * grav;
                a[2] = a[2].clamp(g.thrust_min * grav, a_max);
                let h_max = (a[2] * g.tilt_max.tan()).min((a_max * a_max - a[2] * a[2]).sqrt());
                let h = (a[0] * a[0] + a[1] * a[1]).sqrt();
                if h > h_max {
                    a[0] *= h_max / h;
                    a[1] *= h_max / h;
                }
                let (thrust, att) = decouple(nom.mass, &a, r.yaw);
                let rate = dirty.step(att, dt_o);
                for i in 0..3 {
                    iv[i] =
                        (iv[i] + dt_o * g.vel_i[i] * e_v[i]).clamp(-g.vel_i_max[i], g.vel_i_max[i]);
                }
                (att_r, rate_r) = (att, rate);
                let mut torques = Vec::new();
                for mi in inner {
                    let mut e = [0.0; 3];
                    let mut sp = [0.0; 3];
                    for i in 0..3 {
                        e[i] = att_r[i] - mi.euler[i];
                    }
                    e[2] = wrap(e[2]);
                    for i in 0..3 {
                        sp[i] = rate_r[i] + g.att_p[i] * e[i];
                    }
                    let phi = [mi.euler.x, mi.euler.y, mi.euler.z];
                    let mut w_sp = euler_rates_to_body(&phi, &sp);
                    let w_dot = rate_dirty.step([mi.omega.x, mi.omega.y, mi.omega.z], dt_i);
                    let j = nom.inertia;
                    let mut tau = [0.0; 3];
                    for i in 0..3 {
                        w_sp[i] = w_sp[i].clamp(-g.rate_max[i], g.rate_max[i]);
                        let e_w = w_sp[i] - mi.omega[i];
                        tau[i] = j[i] * (g.rate_p[i] * e_w - g.rate_d[i] * w_dot[i]) + ir[i];
                        ir[i] = (ir[i] + dt_i * j[i] * g.rate_i[i] * e_w)
                            .clamp(-g.rate_i_max[i], g.rate_i_max[i]);
                    }
                    torques.push(tau);
                }
                Outputs::new(
                    (thrust, att, rate),
                    torques,
                    ([-ir[0], -ir[1], -ir[2]], [-iv[0], -iv[1], -iv[2]]),
                )
            };
        compare(&mut rng, &mut c, &mut reference, 8, &format!("pid {case}"));
    }
}

#[test]
fn controllers_through_a_mutable_reference_are_the_controllers() {
    // `impl Controller for &mut C` forwards every method: a run through the reference
    // equals a run of a second controller used directly, snapshots included.
    let mut rng = Rng(5);
    let nom = random_nominal(&mut rng);
    let mut direct = Proposed::new(ProposedGains::default(), nom);
    let mut inner = Proposed::new(ProposedGains::default(), nom);
    let mut by_ref: &mut Proposed = &mut inner;
    assert_eq!(Controller::name(&by_ref), "proposed");
    assert_eq!(Controller::state_len(&by_ref), Proposed::STATE_LEN);
    let mut snap = [0.0; Proposed::STATE_LEN];
    for k in 0..4 {
        let m = random_meas(&mut rng, 0.01 * k as f64);
        let r = random_ref(&mut rng);
        assert_eq!(
            Controller::outer(&mut by_ref, &m, &r, 0.01).unwrap(),
            direct.outer(&m, &r, 0.01).unwrap()
        );
        assert_eq!(
            Controller::inner(&mut by_ref, &m, 0.001).unwrap(),
            direct.inner(&m, 0.001).unwrap()
        );
        assert_eq!(Controller::estimates(&by_ref), direct.estimates());
        if k == 1 {
            Controller::save_state(&by_ref, &mut snap);
        }
    }
    assert_ne!(direct.estimates(), Estimates::default());
    // Restored through the reference, the controller continues from tick 1.
    Controller::restore_state(&mut by_ref, &snap).unwrap();
    let mut again = [0.0; Proposed::STATE_LEN];
    Controller::save_state(&by_ref, &mut again);
    assert_eq!(again, snap);
    assert_eq!(
        Controller::restore_state(&mut by_ref, &snap[..3]),
        Err(Error::StateLength {
            expected: Proposed::STATE_LEN,
            got: 3
        })
    );
    Controller::reset(&mut by_ref);
    assert_eq!(Controller::estimates(&by_ref), Estimates::default());
    let mut fresh = [1.0; Proposed::STATE_LEN];
    Controller::save_state(&by_ref, &mut fresh);
    assert_eq!(fresh, [0.0; Proposed::STATE_LEN]);
}

#[test]
fn a_fixed_reference_is_motionless() {
    let r = RefPoint::fixed(Vec3::new(1.0, -2.0, 3.0), 0.4);
    assert_eq!(
        r,
        RefPoint {
            pos: Vec3::new(1.0, -2.0, 3.0),
            vel: Vec3::zeros(),
            acc: Vec3::zeros(),
            yaw: 0.4
        }
    );
}

#[test]
fn sgn_is_the_sign_with_zero_at_zero() {
    assert_eq!(sgn(0.0), 0.0);
    assert_eq!(sgn(-0.0), 0.0);
    for x in [1e-300, 0.5, 3.0, f64::INFINITY] {
        assert_eq!(sgn(x), 1.0);
        assert_eq!(sgn(-x), -1.0);
    }
}

#[test]
fn option_and_vector_slots_round_trip() {
    let mut buf = [7.0; 5];
    put_option(&mut buf, Some(Vec3::new(0.0, -1.5, 2.0)));
    assert_eq!(buf, [1.0, 0.0, -1.5, 2.0, 7.0]);
    assert_eq!(get_option(&buf), Some(Vec3::new(0.0, -1.5, 2.0)));
    put_option(&mut buf, None);
    assert_eq!(buf, [0.0, 0.0, 0.0, 0.0, 7.0]);
    assert_eq!(get_option(&buf), None);
    put3(&mut buf[1..], &Vec3::new(4.0, 5.0, 6.0));
    assert_eq!(buf, [0.0, 4.0, 5.0, 6.0, 7.0]);
    assert_eq!(get3(&buf[1..]), Vec3::new(4.0, 5.0, 6.0));
}

// ---------------------------------------------------------------------------------------
// Math helpers against identities and std.

#[test]
fn scalar_functions_agree_with_std() {
    let mut rng = Rng(6);
    for _ in 0..200 {
        let x = rng.range(-10.0, 10.0);
        let y = rng.range(-10.0, 10.0);
        let (s, c) = sin_cos(x);
        assert!(close(s, x.sin(), 1e-15) && close(c, x.cos(), 1e-15), "{x}");
        assert!(close(atan2(y, x), y.atan2(x), 1e-15), "{y} {x}");
        let u = rng.range(-1.0, 1.0);
        assert!(close(asin(u), u.asin(), 1e-15), "{u}");
        assert!(close(tan(u), u.tan(), 1e-15), "{u}");
        assert!(close(exp(u * 3.0), (u * 3.0).exp(), 1e-15), "{u}");
        assert!(close(sqrt(x.abs()), x.abs().sqrt(), 1e-15), "{x}");
        assert!(close(hypot(x, y), x.hypot(y), 1e-15), "{x} {y}");
        assert_eq!(abs(x), x.abs());
        let b = rng.range(0.1, 7.0);
        assert_eq!(rem_euclid(x, b), x.rem_euclid(b), "{x} {b}");
    }
    assert!(sqrt(-1.0).is_nan() && asin(1.5).is_nan());
}

#[test]
fn euler_angles_round_trip_away_from_gimbal_lock() {
    let mut rng = Rng(7);
    for _ in 0..300 {
        let e = random_euler(&mut rng, [3.1, 1.5, 3.1]);
        let q = quat_from_euler(&e);
        // R = Rz(ψ) Ry(θ) Rx(φ) from axis-angle rotations, and RᵀR = I.
        let want = Rotation3::from_axis_angle(&Vec3::z_axis(), e.z)
            * Rotation3::from_axis_angle(&Vec3::y_axis(), e.y)
            * Rotation3::from_axis_angle(&Vec3::x_axis(), e.x);
        let r = q.to_rotation_matrix().into_inner();
        assert!((r - want.matrix()).norm() < 1e-12, "{e:?}");
        assert!((r.transpose() * r - Mat3::identity()).norm() < 1e-12);
        assert!((euler_from_quat(q.quaternion()) - e).norm() < 1e-9, "{e:?}");
        assert!((euler_from_matrix(&r) - e).norm() < 1e-9, "{e:?}");
        // The same angles from the quaternion with the opposite sign (same rotation).
        let neg = Quaternion::new(-q.w, -q.i, -q.j, -q.k);
        assert!((euler_from_quat(&neg) - e).norm() < 1e-9, "{e:?}");
        // q ⊗ q⁻¹ = 1.
        let one = q * q.inverse();
        assert!((one.quaternion() - Quaternion::identity()).norm() < 1e-15);
        // R e3 = Ψ(ψ) Θ with Θ = (cφ sθ, sφ, cφ cθ) (SPEC §5a).
        let theta = Vec3::new(e.x.cos() * e.y.sin(), e.x.sin(), e.x.cos() * e.y.cos());
        assert!(
            (r * Vec3::z() - psi_matrix(e.z) * theta).norm() < 1e-12,
            "{e:?}"
        );
        // The elementary rotations.
        let rx = Rotation3::from_axis_angle(&Vec3::x_axis(), e.x);
        let rz = Rotation3::from_axis_angle(&Vec3::z_axis(), e.z);
        assert!((rot_x(e.x) - rx.matrix()).norm() < 1e-15);
        assert!((rot_z(e.z) - rz.matrix()).norm() < 1e-15);
    }
    // At the poles θ = ±π/2 comes from the clamped asin, never NaN.
    for s in [1.0, -1.0] {
        let q = UnitQuaternion::from_axis_angle(&Vec3::y_axis(), s * FRAC_PI_2);
        let e = euler_from_quat(q.quaternion());
        assert!((e.y - s * FRAC_PI_2).abs() < 1e-7, "{e:?}");
        // A quaternion a hair off unit norm pushes 2(wy - zx) beyond 1.
        let big = Quaternion::new(q.w * (1.0 + 1e-9), 0.0, q.j * (1.0 + 1e-9), 0.0);
        assert_eq!(euler_from_quat(&big).y, s * FRAC_PI_2);
        let m = Mat3::new(
            0.0,
            0.0,
            s * (1.0 + 1e-12),
            0.0,
            1.0,
            0.0,
            -s * (1.0 + 1e-12),
            0.0,
            0.0,
        );
        assert_eq!(euler_from_matrix(&m).y, s * FRAC_PI_2);
    }
}

#[test]
fn skew_matrices_are_cross_products() {
    let mut rng = Rng(8);
    for _ in 0..50 {
        let (a, b) = (rng.vec(2.0), rng.vec(2.0));
        let s = skew(&a);
        assert!((s * b - a.cross(&b)).norm() < 1e-14);
        assert_eq!(s.transpose(), -s);
    }
}

#[test]
fn euler_rate_map_matches_finite_differences_everywhere() {
    // Ω = vee(Rᵀ Ṙ) by central differences of R(Φ(t)), Φ(t) = Φ0 + t Φ̇, at random
    // points (the crate's own test looks at one).
    let mut rng = Rng(9);
    for _ in 0..50 {
        let e0 = random_euler(&mut rng, [3.0, 1.4, 3.0]);
        let de = rng.vec(2.0);
        let h = 1e-6;
        let r = |t: f64| {
            Rotation3::from_euler_angles(e0.x + t * de.x, e0.y + t * de.y, e0.z + t * de.z)
                .into_inner()
        };
        let w = r(0.0).transpose() * ((r(h) - r(-h)) / (2.0 * h));
        let fd = Vec3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        let got = euler_rate_to_body(&e0, &de);
        assert!((got - fd).norm() < 1e-7, "{got:?} vs {fd:?}");
        let want = euler_rates_to_body(&[e0.x, e0.y, e0.z], &[de.x, de.y, de.z]);
        assert!((got - Vec3::from(want)).norm() < 1e-14);
    }
}

#[test]
fn wrapped_angles_are_in_the_half_open_interval() {
    let mut rng = Rng(10);
    for _ in 0..500 {
        let a = rng.range(-30.0, 30.0);
        let w = wrap_angle(a);
        assert!(w > -PI && w <= PI, "{a} -> {w}");
        let turns = (a - w) / (2.0 * PI);
        assert!((turns - turns.round()).abs() < 1e-12, "{a} -> {w}");
        assert!(close(w, wrap(a), 1e-12));
    }
    for k in -3..=3 {
        let a = PI + 2.0 * PI * k as f64;
        assert!((wrap_angle(a) - PI).abs() < 1e-12, "{a}");
        assert!(wrap_angle(a) > 0.0);
    }
    assert_eq!(wrap_angle(0.0), 0.0);
    // On its own range (-π, π] the wrap moves no angle by a turn, not even at the ends:
    // the float just above -π stays there (to rounding), π stays π.
    let above_minus_pi = f64::from_bits((-PI).to_bits() - 1);
    assert!(above_minus_pi > -PI);
    for a in [
        above_minus_pi,
        -3.0,
        -1e-20,
        0.0,
        1e-20,
        2.5,
        f64::from_bits(PI.to_bits() - 1),
        PI,
    ] {
        assert!(
            (wrap_angle(a) - a).abs() < 1e-15,
            "{a} -> {}",
            wrap_angle(a)
        );
    }
    for _ in 0..500 {
        let a = rng.range(-PI, PI);
        assert!(
            (wrap_angle(a) - a).abs() < 1e-15,
            "{a} -> {}",
            wrap_angle(a)
        );
    }
}

// ---------------------------------------------------------------------------------------
// Validation: every limit at and beyond it, with the exact message.

#[derive(Clone, Copy)]
enum Range {
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
}

type Setter<G> = fn(&mut G, f64);

fn message(field: &str, index: Option<u8>, value: f64, expected: &str) -> String {
    let idx = index.map_or(String::new(), |i| format!("[{i}]"));
    format!("invalid value for `controller.{field}{idx}`: {value} (expected {expected})")
}

/// Each gain of `cases` alone set to values at and beyond its limit: the validation
/// accepts exactly the allowed ones and names the gain, its index and value otherwise.
fn check_limits<G: Clone + Default>(
    validate: fn(&G) -> Result<()>,
    cases: &[(&'static str, Option<u8>, Range, Setter<G>)],
) {
    assert_eq!(validate(&G::default()), Ok(()));
    for &(field, index, range, set) in cases {
        let (bad, good, expected): (&[f64], &[f64], &str) = match range {
            Range::Positive => (
                &[
                    0.0,
                    -0.0,
                    -1e-300,
                    -2.0,
                    f64::NAN,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ],
                &[1e-300, 0.25],
                "a finite number > 0",
            ),
            Range::NonNegative => (
                &[-1e-300, -2.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
                &[0.0, -0.0, 1e-300, 0.25],
                "a finite number >= 0",
            ),
        };
        for &v in bad {
            let mut g = G::default();
            set(&mut g, v);
            let e = validate(&g).expect_err(field);
            assert_eq!(e.to_string(), message(field, index, v, expected), "{field}");
            match e {
                Error::InvalidGain {
                    field: f,
                    index: i,
                    value,
                    ..
                } => {
                    assert_eq!((f, i), (field, index));
                    assert_eq!(value.to_bits(), v.to_bits());
                }
                other => panic!("{field}: {other:?}"),
            }
        }
        for &v in good {
            let mut g = G::default();
            set(&mut g, v);
            assert_eq!(validate(&g), Ok(()), "{field} = {v}");
        }
    }
}

macro_rules! axes {
    ($g:ty, $field:ident, $range:expr) => {
        [
            (
                stringify!($field),
                Some(0u8),
                $range,
                (|g: &mut $g, v| g.$field[0] = v) as Setter<$g>,
            ),
            (
                stringify!($field),
                Some(1),
                $range,
                (|g: &mut $g, v| g.$field[1] = v) as Setter<$g>,
            ),
            (
                stringify!($field),
                Some(2),
                $range,
                (|g: &mut $g, v| g.$field[2] = v) as Setter<$g>,
            ),
        ]
    };
}

macro_rules! scalar {
    ($g:ty, $field:ident, $range:expr) => {
        [(
            stringify!($field),
            None,
            $range,
            (|g: &mut $g, v| g.$field = v) as Setter<$g>,
        )]
    };
}

/// The cases of [`check_limits`] for the gains `$g`: every element of the listed vector
/// gains, then the listed scalar gains, each with its range (`P` or `N`).
macro_rules! limits {
    ($g:ty; vectors: $($v:ident $vr:ident),*; scalars: $($s:ident $sr:ident),* $(;)?) => {{
        #[allow(unused_imports)] // (a list may use one of the two)
        use Range::{NonNegative as N, Positive as P};
        let cases: Vec<(&'static str, Option<u8>, Range, Setter<$g>)> =
            [$(&axes!($g, $v, $vr)[..],)* $(&scalar!($g, $s, $sr)[..],)*].concat();
        cases
    }};
}

#[test]
fn proposed_gain_limits() {
    let cases = limits!(ProposedGains; vectors: lambda P, k_angle P, k_rate P;
        scalars: beta N, rho1 P, epsilon P, xi N, nu P, rho_l N, rho_a N, alpha P, tau_d P);
    check_limits(ProposedGains::validate, &cases);
}

#[test]
fn baseline_gain_limits() {
    let cases = limits!(BaselineGains; vectors: lambda P, lambda_att P, k_att P;
        scalars: rho1 P, epsilon P, xi N, tau_d P);
    check_limits(BaselineGains::validate, &cases);
}

#[test]
fn se3_gain_limits() {
    let cases = limits!(Se3Gains; vectors: k_r P, k_omega P; scalars: k_x P, k_v P, tau_d P);
    check_limits(Se3Gains::validate, &cases);
}

#[test]
fn pid_gain_limits() {
    type G = PidGains;
    let cases = limits!(G;
        vectors: pos_p P, vel_p P, vel_i N, vel_d N, vel_i_max N, att_p P, rate_max P, rate_p P,
            rate_i N, rate_d N, rate_i_max N;
        scalars: vel_d_tau P, vel_max_xy P, vel_max_z P, rate_d_tau P, tau_d P);
    check_limits(G::validate, &cases);
    // The limits with their own ranges: tilt in (0, π/2), T_min in (0, 1), T_max > 1.
    let tilt = "a tilt in (0, π/2) rad";
    let t_min = "a fraction of the hover thrust in (0, 1)";
    let t_max = "a finite multiple of the hover thrust > 1";
    let below_half_pi = f64::from_bits(FRAC_PI_2.to_bits() - 1);
    let cases: [(Setter<G>, &str, f64, Option<&str>); 17] = [
        (
            |g, v| g.tilt_max = v,
            "tilt_max",
            0.0,
            Some("a finite number > 0"),
        ),
        (|g, v| g.tilt_max = v, "tilt_max", 1e-300, None),
        (|g, v| g.tilt_max = v, "tilt_max", below_half_pi, None),
        (|g, v| g.tilt_max = v, "tilt_max", FRAC_PI_2, Some(tilt)),
        (|g, v| g.tilt_max = v, "tilt_max", 2.0, Some(tilt)),
        (
            |g, v| g.thrust_min = v,
            "thrust_min",
            0.0,
            Some("a finite number > 0"),
        ),
        (|g, v| g.thrust_min = v, "thrust_min", 1e-300, None),
        (
            |g, v| g.thrust_min = v,
            "thrust_min",
            1.0 - f64::EPSILON / 2.0,
            None,
        ),
        (|g, v| g.thrust_min = v, "thrust_min", 1.0, Some(t_min)),
        (|g, v| g.thrust_min = v, "thrust_min", 1.5, Some(t_min)),
        (|g, v| g.thrust_max = v, "thrust_max", 1.0, Some(t_max)),
        (
            |g, v| g.thrust_max = v,
            "thrust_max",
            1.0 + f64::EPSILON,
            None,
        ),
        (|g, v| g.thrust_max = v, "thrust_max", 1e300, None),
        (|g, v| g.thrust_max = v, "thrust_max", 0.5, Some(t_max)),
        (
            |g, v| g.thrust_max = v,
            "thrust_max",
            f64::INFINITY,
            Some(t_max),
        ),
        (|g, v| g.thrust_max = v, "thrust_max", f64::NAN, Some(t_max)),
        (|g, v| g.thrust_max = v, "thrust_max", -2.0, Some(t_max)),
    ];
    for (set, field, v, expected) in cases {
        let mut g = G::default();
        set(&mut g, v);
        match expected {
            None => assert_eq!(g.validate(), Ok(()), "{field} = {v}"),
            Some(exp) => assert_eq!(
                g.validate().unwrap_err().to_string(),
                message(field, None, v, exp),
                "{field} = {v}"
            ),
        }
    }
}

// ---------------------------------------------------------------------------------------
// SE(3): the degenerate desired frames of the module docs.

/// An SE(3) controller with unit gains for a unit mass in free space (`g = 0`): the
/// desired force is exactly `Ẍ_d` when the measurement is at the reference.
fn se3_free_space() -> Se3 {
    let nom = Nominal {
        mass: 1.0,
        inertia: Vec3::new(0.02, 0.03, 0.04),
        gravity: 0.0,
    };
    Se3::new(Se3Gains::default(), nom)
}

fn se3_force(c: &mut Se3, force: Vec3, yaw: f64) -> OuterCommand {
    let m = Measured::new(
        0.0,
        Vec3::zeros(),
        Vec3::zeros(),
        UnitQuaternion::identity(),
        Vec3::zeros(),
    );
    let r = RefPoint {
        pos: Vec3::zeros(),
        vel: Vec3::zeros(),
        acc: force,
        yaw,
    };
    c.outer(&m, &r, 0.01).unwrap()
}

#[test]
fn se3_without_a_force_keeps_the_thrust_axis() {
    let mut c = se3_free_space();
    se3_force(&mut c, Vec3::new(0.3, -0.2, 1.0), 0.4);
    let before = *c.desired_attitude();
    // |F| = 0 (free fall commanded): b3d is the previous one; the heading is the new one.
    let out = se3_force(&mut c, Vec3::zeros(), -0.9);
    let rd = *c.desired_attitude();
    assert_eq!(out.thrust, 0.0);
    assert_eq!(rd.column(2), before.column(2));
    assert!((rd.transpose() * rd - Mat3::identity()).norm() < 1e-12);
    let b1d = Vec3::new((-0.9f64).cos(), (-0.9f64).sin(), 0.0);
    assert!(rd.column(1).dot(&b1d).abs() < 1e-12);
    // The same at |F| = 1e-9 (the threshold of "no force"), not beyond it.
    se3_force(&mut c, Vec3::new(0.3, -0.2, 1.0), 0.4);
    let before = *c.desired_attitude();
    se3_force(&mut c, Vec3::new(0.0, 0.0, 1e-9), 0.4);
    assert_eq!(c.desired_attitude().column(2), before.column(2));
    se3_force(&mut c, Vec3::new(0.0, 0.0, 2e-9), 0.4);
    assert_eq!(c.desired_attitude().column(2), Vec3::z());
}

#[test]
fn se3_with_the_force_along_the_heading_keeps_the_second_axis() {
    let is_rotation = |rd: &Mat3| {
        (rd.transpose() * rd - Mat3::identity()).norm() < 1e-14
            && (rd.determinant() - 1.0).abs() < 1e-14
    };
    let mut c = se3_free_space();
    // Level at yaw 0: b2d = e2. Then a horizontal force along the heading e1 (90° tilt):
    // b3d × b1d = 0, b2d stays e2 and b1d = b2d × b3d = -e3.
    se3_force(&mut c, Vec3::z(), 0.0);
    se3_force(&mut c, Vec3::x(), 0.0);
    let rd = *c.desired_attitude();
    assert!((rd - Mat3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0)).norm() < 1e-15);
    // From a level frame at yaw 0.5, b2d = (-sin 0.5, cos 0.5, 0) is kept, made ⊥ the new
    // b3d, while |b3d × b1d| ≤ 1e-9: F = (1, 0, 1e-9) gives exactly 1e-9; twice that is
    // the regular case, b2d = e2 exactly.
    se3_force(&mut c, Vec3::z(), 0.5);
    let b2_prev = c.desired_attitude().column(1).into_owned();
    assert!((b2_prev - Vec3::new(-(0.5f64.sin()), 0.5f64.cos(), 0.0)).norm() < 1e-15);
    let f = Vec3::new(1.0, 0.0, 1e-9);
    se3_force(&mut c, f, 0.0);
    let rd = *c.desired_attitude();
    let b3 = f.normalize();
    let want = (b2_prev - b3 * b2_prev.dot(&b3)).normalize();
    assert!((rd.column(1) - want).norm() < 1e-15, "{}", rd.column(1));
    assert!(rd.column(1).z > 1e-10, "the kept axis, not the regular e2");
    assert!(is_rotation(&rd), "{rd}");
    se3_force(&mut c, Vec3::new(1.0, 0.0, 2e-9), 0.0);
    assert_eq!(c.desired_attitude().column(1), Vec3::y());
    // The previous b2d along the new b3d as well (level at yaw 0, then F along e2 with the
    // heading e2): b2d = b3d × b1_prev = e2 × e1 = -e3, R_d = [e1, -e3, e2].
    se3_force(&mut c, Vec3::z(), 0.0);
    se3_force(&mut c, Vec3::y(), std::f64::consts::FRAC_PI_2);
    let rd = *c.desired_attitude();
    let want = Mat3::from_columns(&[Vec3::x(), -Vec3::z(), Vec3::y()]);
    assert!((rd - want).norm() < 1e-15, "{rd}");
    assert!(is_rotation(&rd), "{rd}");
}

// ---------------------------------------------------------------------------------------
// Construction: names, gains, the SE(3) gain rule.

/// The controller `new` builds from `g` on `nom` keeps `g` (read by `gains`) and is
/// called `name`.
fn assert_keeps<G: PartialEq + core::fmt::Debug + Clone, C: Controller>(
    new: fn(G, Nominal) -> C,
    gains: fn(&C) -> &G,
    g: G,
    nom: Nominal,
    name: &str,
) {
    let c = new(g.clone(), nom);
    assert_eq!((gains(&c), c.name()), (&g, name));
}

#[test]
fn controllers_keep_their_gains_and_names() {
    let mut rng = Rng(11);
    let nom = random_nominal(&mut rng);
    let g = random_proposed_gains(&mut rng);
    assert_keeps(Proposed::new, Proposed::gains, g, nom, "proposed");
    assert_keeps(
        Baseline::new,
        Baseline::gains,
        BaselineGains {
            lambda: rng.arr(0.5, 10.0),
            xi: 0.3,
            ..Default::default()
        },
        nom,
        "baseline",
    );
    assert_keeps(
        Se3::new,
        Se3::gains,
        Se3Gains {
            k_r: rng.arr(2.0, 50.0),
            rate_feedforward: false,
            ..Default::default()
        },
        nom,
        "se3",
    );
    assert_keeps(
        Pid::new,
        Pid::gains,
        PidGains {
            rate_p: rng.arr(10.0, 80.0),
            tilt_max: 0.3,
            ..Default::default()
        },
        nom,
        "pid",
    );
}

#[test]
fn se3_gain_rule_for_any_vehicle() {
    // k_x = m ω_x², k_v = 2 ζ_x m ω_x; ω_R = n ω_x, k_R,i = J_i ω_R², k_Ω,i = 2 ζ_R J_i ω_R.
    let mut rng = Rng(12);
    for _ in 0..20 {
        let (m, w, zx, n, zr) = (
            rng.range(0.5, 5.0),
            rng.range(1.0, 6.0),
            rng.range(0.3, 2.0),
            rng.range(3.0, 15.0),
            rng.range(0.3, 2.0),
        );
        let j = rng.arr(0.01, 0.1);
        let g = Se3Gains::from_rule(m, j, w, zx, n, zr);
        assert!(close(g.k_x, m * w.powi(2), 1e-14));
        assert!(close(g.k_v, 2.0 * zx * m * w, 1e-14));
        for i in 0..3 {
            assert!(close(g.k_r[i], j[i] * (n * w).powi(2), 1e-14));
            assert!(close(g.k_omega[i], 2.0 * zr * j[i] * n * w, 1e-14));
        }
        assert_eq!(
            (g.tau_d, g.derivative_form, g.rate_feedforward),
            (0.05, DerivativeForm::OutputFirst, true)
        );
    }
}

#[test]
fn reset_returns_every_controller_to_its_initial_state() {
    // After a run, reset() leaves the state a fresh controller has, and the next run is
    // the fresh controller's bit for bit.
    let mut rng = Rng(13);
    let nom = random_nominal(&mut rng);
    let make = || -> [std::boxed::Box<dyn Controller>; 4] {
        [
            std::boxed::Box::new(Proposed::new(ProposedGains::default(), nom)),
            std::boxed::Box::new(Baseline::new(BaselineGains::default(), nom)),
            std::boxed::Box::new(Se3::new(Se3Gains::default(), nom)),
            std::boxed::Box::new(Pid::new(PidGains::default(), nom)),
        ]
    };
    let inputs: Vec<(Measured, RefPoint)> = (0..5)
        .map(|k| (random_meas(&mut rng, 0.01 * k as f64), random_ref(&mut rng)))
        .collect();
    let run = |c: &mut dyn Controller| -> Vec<u64> {
        let mut bits = Vec::new();
        for (m, r) in &inputs {
            let o = c.outer(m, r, 0.01).unwrap();
            let tau = c.inner(m, 0.001).unwrap();
            let e = c.estimates();
            bits.push(o.thrust.to_bits());
            for v in [o.attitude, o.attitude_rate, tau, e.moment, e.internal] {
                bits.extend(v.iter().map(|x| x.to_bits()));
            }
        }
        bits
    };
    for (mut c, mut fresh) in make().into_iter().zip(make()) {
        let n = c.state_len();
        let mut initial = std::vec![f64::NAN; n];
        fresh.save_state(&mut initial);
        let first = run(c.as_mut());
        let mut after = std::vec![f64::NAN; n];
        c.save_state(&mut after);
        assert_ne!(after, initial, "{}", c.name());
        c.reset();
        c.save_state(&mut after);
        assert_eq!(after, initial, "{}", c.name());
        assert_eq!(c.estimates(), Estimates::default(), "{}", c.name());
        assert_eq!(run(c.as_mut()), first, "{}", c.name());
        assert_eq!(run(fresh.as_mut()), first, "{}", c.name());
    }
}
