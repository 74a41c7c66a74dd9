//! The prescribed-arm right-hand side (SPEC §3a/§3b), generic over the number type
//! ([`Real`]): one implementation, instantiated for `f64` by [`super::Plant`] and for
//! [`Lanes`](crate::lanes::Lanes) by the lane stepper (`sim::lanes`), so that every lane
//! makes the scalar path's operations in the scalar path's order.
//!
//! Written against nalgebra's generic vector and matrix arithmetic (which makes the same
//! operations for every scalar type); the two formulas nalgebra has only for real
//! fields — the rotation matrix of a quaternion and the quaternion product of `q̇` — are
//! written out here in nalgebra's order (tests check them against nalgebra bit for bit).

use nalgebra::{Matrix3, SVector, Vector3};

use super::{MassTerms, ThrustLine};
use crate::lanes::Real;

/// What the equations branch on; equal for every lane of a lane group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Structure {
    /// Thrust-line model.
    pub thrust_line: ThrustLine,
    /// Ideal-attitude mode (rotation frozen in the stages).
    pub ideal_attitude: bool,
}

/// The body data of the equations: gravity (m/s²) and `J_b` (kg·m², B).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Body<'a, T> {
    pub gravity: T,
    pub j_b: &'a Matrix3<T>,
}

/// The parts `[V, q, Ω]` of a (stage) state the equations read, `q = [w, x, y, z]` as
/// given (not renormalised).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rigid<T> {
    pub v: Vector3<T>,
    pub q: [T; 4],
    pub omega: Vector3<T>,
}

impl<T: Real> Rigid<T> {
    /// The parts of the flat vector `[X, V, q(w,x,y,z), Ω]`.
    #[inline(always)]
    pub fn from_vector(y: &SVector<T, 13>) -> Self {
        Rigid {
            v: Vector3::new(y[3], y[4], y[5]),
            q: [y[6], y[7], y[8], y[9]],
            omega: Vector3::new(y[10], y[11], y[12]),
        }
    }
}

/// The rotation matrix of `q = [w, x, y, z]` (body to world), nalgebra's formula
/// (`Quaternion::to_rotation_matrix`) in its order.
#[inline(always)]
pub(crate) fn rotation<T: Real>(q: &[T; 4]) -> Matrix3<T> {
    let [w, i, j, k] = *q;
    let two = T::splat(2.0);
    let ww = w * w;
    let ii = i * i;
    let jj = j * j;
    let kk = k * k;
    let ij = i * j * two;
    let wk = w * k * two;
    let wj = w * j * two;
    let ik = i * k * two;
    let jk = j * k * two;
    let wi = w * i * two;
    Matrix3::new(
        ww + ii - jj - kk,
        ij - wk,
        wj + ik,
        wk + ij,
        ww - ii + jj - kk,
        jk - wi,
        ik - wj,
        wi + jk,
        ww - ii - jj + kk,
    )
}

/// `m v`, nalgebra's `Matrix3 * Vector3` (its `gemv`: `(m₀ v₀ + m₁ v₁) + m₂ v₂` per row)
/// written out, so that it is inlined into the lane code.
#[inline(always)]
pub(crate) fn mat_vec<T: Real>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    let row = |i: usize| m[(i, 0)] * v[0] + m[(i, 1)] * v[1] + m[(i, 2)] * v[2];
    Vector3::new(row(0), row(1), row(2))
}

/// `mᵀ v`, as `m.transpose() * v`.
#[inline(always)]
pub(crate) fn mat_t_vec<T: Real>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    let row = |i: usize| m[(0, i)] * v[0] + m[(1, i)] * v[1] + m[(2, i)] * v[2];
    Vector3::new(row(0), row(1), row(2))
}

/// `a + b` element by element (inlined).
#[inline(always)]
pub(crate) fn mat_add<T: Real>(a: &Matrix3<T>, b: &Matrix3<T>) -> Matrix3<T> {
    let mut out = *a;
    for i in 0..9 {
        out[i] = a[i] + b[i];
    }
    out
}

/// `a - b` element by element (inlined).
#[inline(always)]
pub(crate) fn mat_sub<T: Real>(a: &Matrix3<T>, b: &Matrix3<T>) -> Matrix3<T> {
    let mut out = *a;
    for i in 0..9 {
        out[i] = a[i] - b[i];
    }
    out
}

// 3-vector arithmetic as nalgebra's (`a + b`, `a - b`, `a * s`, `a.cross(b)`,
// `a.dot(b)`), the same operations in the same order, always inlined: nalgebra's
// generic ones are not always inlined, and out of line they would lose the lanes'
// `#[target_feature]` (every lane operation a call).

/// `a + b`.
#[inline(always)]
pub(crate) fn add<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(a[0] + b[0], a[1] + b[1], a[2] + b[2])
}

/// `a - b`.
#[inline(always)]
pub(crate) fn sub<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(a[0] - b[0], a[1] - b[1], a[2] - b[2])
}

/// `a * s`.
#[inline(always)]
pub(crate) fn scale<T: Real>(a: &Vector3<T>, s: T) -> Vector3<T> {
    Vector3::new(a[0] * s, a[1] * s, a[2] * s)
}

/// `a × b`.
#[inline(always)]
pub(crate) fn cross<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )
}

/// `a · b` (`(a₀b₀ + a₁b₁) + a₂b₂`).
#[inline(always)]
pub(crate) fn dot<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Accelerations `(Ẍ in W, Ω̇ in B)` for the state `s`, thrust `f` (N), torque `τ`
/// (N·m, B), loads and the arm's mass terms `mt` (see [`super::Plant::accelerations`]).
#[allow(clippy::too_many_arguments)]
#[cfg_attr(debug_assertions, inline(never))]
#[cfg_attr(not(debug_assertions), inline(always))]
pub(crate) fn accelerations<T: Real>(
    st: Structure,
    body: Body<'_, T>,
    mt: &MassTerms<T>,
    s: &Rigid<T>,
    thrust: T,
    torque: &Vector3<T>,
    f_ext: &Vector3<T>,
    tau_ext: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
    let big_m = mt.mass;
    // One division per evaluation; the rest multiplies by 1/M.
    let inv_m = T::one() / big_m;
    let g = body.gravity;
    let rot = rotation(&s.q);
    let (zero, one, two) = (T::zero(), T::one(), T::splat(2.0));
    // `e3 * a` for e3 = (0, 0, 1), multiplied out as nalgebra does.
    let e3 = |a: T| Vector3::new(zero * a, zero * a, one * a);
    // The thrust direction +z_B in W (R e3).
    let z_b = Vector3::new(rot[(0, 2)], rot[(1, 2)], rot[(2, 2)]);
    let w = s.omega;
    let (r, rd, rdd) = (mt.cog, mt.cog_dot, mt.cog_ddot);
    if st.ideal_attitude {
        // Rotation frozen: Ω = 0, Ω̇ = 0 within the step; only translation evolves.
        // Ẍ = z_B f/M - e3 g + F/M - R r̈.
        let xdd = sub(
            &add(
                &sub(&scale(&z_b, thrust * inv_m), &e3(g)),
                &scale(f_ext, inv_m),
            ),
            &mat_vec(&rot, &rdd),
        );
        return (xdd, Vector3::new(zero, zero, zero));
    }
    match st.thrust_line {
        ThrustLine::ThroughCog => {
            // Ω̇ = J_c⁻¹ (τ + τ_ext - J̇_c Ω - ḣ - Ω × (J_c Ω + h)).
            let rhs = sub(
                &sub(
                    &sub(&add(torque, tau_ext), &mat_vec(&mt.jc_dot, &w)),
                    &mt.h_dot,
                ),
                &cross(&w, &add(&mat_vec(&mt.jc, &w), &mt.h)),
            );
            let wd = mat_vec(&mt.jc_inv, &rhs);
            let wr = cross(&w, &r);
            // Ẍ = z_B f/M - e3 g + F/M - R (Ω̇×r + Ω×(Ω×r) + 2 Ω×ṙ + r̈).
            let inner = add(
                &add(
                    &add(&cross(&wd, &r), &cross(&w, &wr)),
                    &scale(&cross(&w, &rd), two),
                ),
                &rdd,
            );
            let xdd = sub(
                &add(
                    &sub(&scale(&z_b, thrust * inv_m), &e3(g)),
                    &scale(f_ext, inv_m),
                ),
                &mat_vec(&rot, &inner),
            );
            (xdd, wd)
        }
        ThrustLine::AtBodyOrigin => {
            // Σ m_i b_i and Σ m_i ρ_i × b_i with b_i = Ω×(Ω×ρ_i) + 2Ω×ρ̇_i + ρ̈_i.
            let sum_mb = scale(
                &add(
                    &add(&cross(&w, &cross(&w, &r)), &scale(&cross(&w, &rd), two)),
                    &rdd,
                ),
                big_m,
            );
            let sum_rho_mb = add(
                &add(
                    &cross(&w, &mat_vec(&mt.j_arm, &w)),
                    &scale(&mat_vec(&mt.k_arm, &w), two),
                ),
                &mt.rho_x_rhoddot,
            );
            // z_B f - e3 M g + F - R Σ m b.
            let top = sub(
                &add(&sub(&scale(&z_b, thrust), &e3(big_m * g)), f_ext),
                &mat_vec(&rot, &sum_mb),
            );
            // Rᵀ e3: the third row of R.
            let up_b = Vector3::new(rot[(2, 0)], rot[(2, 1)], rot[(2, 2)]);
            // τ + τ_ext - Ω × J_b Ω - Σ m ρ×b - M r × (Rᵀe3 g).
            let bottom = sub(
                &sub(
                    &sub(&add(torque, tau_ext), &cross(&w, &mat_vec(body.j_b, &w))),
                    &sum_rho_mb,
                ),
                &scale(&cross(&r, &scale(&up_b, g)), big_m),
            );
            let wd = mat_vec(
                &mt.jc_inv,
                &sub(&bottom, &cross(&r, &mat_t_vec(&rot, &top))),
            );
            let xdd = add(&scale(&top, inv_m), &mat_vec(&rot, &cross(&r, &wd)));
            (xdd, wd)
        }
    }
}

/// The 13-vector derivative `[V, Ẍ, q̇, Ω̇]` from the accelerations; `q̇ = q ⊗ (0, Ω) / 2`
/// as nalgebra's quaternion product in its order (zero rotational rows in ideal-attitude
/// mode).
#[cfg_attr(debug_assertions, inline(never))]
#[cfg_attr(not(debug_assertions), inline(always))]
pub(crate) fn compose<T: Real>(
    s: &Rigid<T>,
    xdd: &Vector3<T>,
    wd: &Vector3<T>,
    ideal_attitude: bool,
) -> SVector<T, 13> {
    let zero = T::zero();
    let mut d = [zero; 13];
    d[..3].copy_from_slice(s.v.as_slice());
    d[3..6].copy_from_slice(xdd.as_slice());
    if !ideal_attitude {
        let [qw, qi, qj, qk] = s.q;
        let (ox, oy, oz, ow) = (s.omega[0], s.omega[1], s.omega[2], zero);
        let half = T::splat(0.5);
        d[6] = (qw * ow - qi * ox - qj * oy - qk * oz) * half;
        d[7] = (qw * ox + qi * ow + qj * oz - qk * oy) * half;
        d[8] = (qw * oy - qi * oz + qj * ow + qk * ox) * half;
        d[9] = (qw * oz + qi * oy - qj * ox + qk * ow) * half;
        d[10..].copy_from_slice(wd.as_slice());
    }
    SVector::from(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, UnitQuaternion};

    /// Quaternions of every sign pattern, some far from unit length.
    fn quaternions() -> Vec<[f64; 4]> {
        let mut out = Vec::new();
        let mut x = 0.123_456_789f64;
        for _ in 0..200 {
            let mut q = [0.0; 4];
            for c in &mut q {
                x = (x * 3.987_654_321 + 0.314_159).fract();
                *c = 2.0 * x - 1.0;
            }
            out.push(q);
        }
        out.push([1.0, 0.0, 0.0, 0.0]);
        out.push([0.0, -0.0, 0.0, -1.0]);
        out
    }

    #[test]
    fn the_products_are_nalgebras_bit_for_bit() {
        let qs = quaternions();
        for w in qs.windows(4) {
            let m = Matrix3::from_fn(|r, c| w[r % 4][c] * 1e3 + w[(r + 1) % 4][(c + 1) % 4]);
            let n = Matrix3::from_fn(|r, c| w[(r + 2) % 4][c] - 0.3);
            let v = Vector3::new(w[3][0], w[3][1] * 1e-7, w[3][2] * 1e9);
            let bits = |x: &Vector3<f64>| x.map(f64::to_bits);
            assert_eq!(bits(&mat_vec(&m, &v)), bits(&(m * v)));
            assert_eq!(bits(&mat_t_vec(&m, &v)), bits(&(m.transpose() * v)));
            assert_eq!(mat_add(&m, &n).map(f64::to_bits), (m + n).map(f64::to_bits));
            let u = Vector3::new(w[0][1] * 1e5, -w[1][2], w[2][3] * 1e-4);
            assert_eq!(bits(&add(&u, &v)), bits(&(u + v)));
            assert_eq!(bits(&sub(&u, &v)), bits(&(u - v)));
            assert_eq!(bits(&scale(&u, w[3][3])), bits(&(u * w[3][3])));
            assert_eq!(bits(&cross(&u, &v)), bits(&u.cross(&v)));
            assert_eq!(dot(&u, &v).to_bits(), u.dot(&v).to_bits());
            assert_eq!(mat_sub(&m, &n).map(f64::to_bits), (m - n).map(f64::to_bits));
        }
    }

    #[test]
    fn the_rotation_is_nalgebras_bit_for_bit() {
        for q in quaternions() {
            let nq = UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]));
            let want = nq.to_rotation_matrix().into_inner();
            let got = rotation(&q);
            for i in 0..9 {
                assert_eq!(got[i].to_bits(), want[i].to_bits(), "{q:?} entry {i}");
            }
        }
    }

    #[test]
    fn the_quaternion_rate_is_nalgebras_product_bit_for_bit() {
        for (n, q) in quaternions().into_iter().enumerate() {
            let omega = Vector3::new(q[1] * 3.0, -q[3] * 0.5, (n as f64) - 7.0);
            let nq = Quaternion::new(q[0], q[1], q[2], q[3]);
            let want = nq * Quaternion::from_imag(omega) * 0.5;
            let s = Rigid {
                v: Vector3::zeros(),
                q,
                omega,
            };
            let d = compose(&s, &Vector3::zeros(), &Vector3::zeros(), false);
            for (i, w) in [want.w, want.i, want.j, want.k].into_iter().enumerate() {
                assert_eq!(d[6 + i].to_bits(), w.to_bits(), "{q:?} {omega:?} q̇[{i}]");
            }
        }
    }
}
