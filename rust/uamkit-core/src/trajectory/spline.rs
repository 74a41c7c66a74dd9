//! Piecewise-polynomial interpolation shared by the position references
//! ([`super::TrajectoryConfig`]) and the joint trajectories ([`crate::arm`]).
//!
//! A [`Piecewise`] holds `dim` channels over knots `t_0 < t_1 < … < t_{n-1}` (s): on
//! segment `i` (`t_i ≤ t ≤ t_{i+1}`) channel `c` is the polynomial
//! `Σ_k c_k τ^k`, `τ = t - t_i`, of degree ≤ 5, with analytic first and second
//! derivatives. Outside `[t_0, t_{n-1}]` the first/last value is held with zero rate and
//! zero acceleration. Units are those of the data (m, rad, …) per s and s².
//!
//! Constructors (all coefficients are computed once; [`Piecewise::eval`] never allocates):
//! - [`Piecewise::natural_cubic`]: the natural cubic spline (C2, zero second derivative at
//!   both ends);
//! - [`Piecewise::quintic_hermite`]: quintic segments matching given values, rates and
//!   accelerations at every knot (C2);
//! - [`Piecewise::min_jerk`]: minimum-jerk segments, zero rate and acceleration at every knot;
//! - [`Piecewise::quintic_fd`]: quintic segments through the samples with finite-difference
//!   rates and accelerations (C2, exact for quadratics on interior segments).

use crate::{Error, Result};

/// A piecewise polynomial of degree ≤ 5 in `dim` channels (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Piecewise {
    knots: Vec<f64>,
    dim: usize,
    /// `coef[seg * dim + c]` = `[c_0 … c_5]` of channel `c` on segment `seg`.
    coef: Vec<[f64; 6]>,
    /// Values at the last knot (held after it).
    last: Vec<f64>,
}

/// Checks that `t` holds at least 2 finite, strictly increasing times (s); errors name
/// `field` (or `field[i]` for the offending entry).
pub fn check_knots(field: &str, t: &[f64]) -> Result<()> {
    if t.len() < 2 {
        return Err(Error::invalid(
            field,
            format!("{} samples", t.len()),
            "at least 2 samples",
        ));
    }
    for (i, &x) in t.iter().enumerate() {
        if !x.is_finite() {
            return Err(Error::invalid(
                format!("{field}[{i}]"),
                x,
                "a finite time, s",
            ));
        }
        if i > 0 && x <= t[i - 1] {
            return Err(Error::invalid(
                format!("{field}[{i}]"),
                x,
                format!(
                    "a time > {field}[{}] = {} s (strictly increasing)",
                    i - 1,
                    t[i - 1]
                ),
            ));
        }
    }
    Ok(())
}

/// Index of the segment `[t_i, t_{i+1}]` containing `x` (clamped to the first/last one).
#[inline]
pub(crate) fn segment(knots: &[f64], x: f64) -> usize {
    let n = knots.len();
    knots.partition_point(|&k| k <= x).clamp(1, n - 1) - 1
}

/// Coefficients `[c_0 … c_5]` of the quintic on `[0, h]` with value, rate and
/// acceleration `(p0, v0, a0)` at 0 and `(p1, v1, a1)` at `h`.
pub fn quintic_coefficients(
    (p0, v0, a0): (f64, f64, f64),
    (p1, v1, a1): (f64, f64, f64),
    h: f64,
) -> [f64; 6] {
    let d = p1 - p0;
    let (h2, h3) = (h * h, h * h * h);
    [
        p0,
        v0,
        0.5 * a0,
        (20.0 * d - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h2) / (2.0 * h3),
        (-30.0 * d + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h2) / (2.0 * h3 * h),
        (12.0 * d - 6.0 * (v1 + v0) * h + (a1 - a0) * h2) / (2.0 * h3 * h2),
    ]
}

/// Solves by the Thomas algorithm the tridiagonal system of the knot values `x_1 …
/// x_{n-2}` of channel `c` (`x[i * dim + c]`, `n` = `cp.len()` knots; `x_0 = x_{n-1} = 0`
/// as `x` holds them) whose row `i` is `row(i) = (lower, diag, upper, rhs)`:
/// `lower x_{i-1} + diag x_i + upper x_{i+1} = rhs`. The system must be strictly
/// diagonally dominant (no pivoting); `cp` and `dp` are scratch of length `n`, their
/// entry 0 zero.
pub(crate) fn solve_tridiagonal(
    row: impl Fn(usize) -> (f64, f64, f64, f64),
    x: &mut [f64],
    dim: usize,
    c: usize,
    cp: &mut [f64],
    dp: &mut [f64],
) {
    let n = cp.len();
    // Forward sweep over the unknowns x_1 … x_{n-2} (cp, dp indexed by knot).
    for i in 1..n - 1 {
        let (lower, diag, upper, rhs) = row(i);
        let denom = diag - lower * cp[i - 1];
        cp[i] = upper / denom;
        dp[i] = (rhs - lower * dp[i - 1]) / denom;
    }
    // Back substitution (x_{n-1} stays as it is).
    for i in (1..n - 1).rev() {
        x[i * dim + c] = dp[i] - cp[i] * x[(i + 1) * dim + c];
    }
}

impl Piecewise {
    fn assert_shape(knots: &[f64], values: &[f64], dim: usize) {
        assert!(dim >= 1, "at least one channel");
        assert!(knots.len() >= 2, "at least two knots");
        assert_eq!(
            values.len(),
            knots.len() * dim,
            "values must be n_knots × dim"
        );
    }

    /// The natural cubic spline through `values` at `knots`.
    ///
    /// `values[i * dim + c]` is channel `c` at knot `i`. The knots must satisfy
    /// [`check_knots`] (at least 2, strictly increasing); panics on a shape mismatch.
    pub fn natural_cubic(knots: &[f64], values: &[f64], dim: usize) -> Piecewise {
        Self::assert_shape(knots, values, dim);
        let n = knots.len();
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let mut coef = Vec::with_capacity((n - 1) * dim);
        // Second derivatives M_i per channel: M_0 = M_{n-1} = 0 and, for 0 < i < n-1,
        // h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1})
        // (tridiagonal, strictly diagonally dominant: Thomas algorithm).
        let mut m = vec![0.0; n * dim];
        let mut cp = vec![0.0; n];
        let mut dp = vec![0.0; n];
        for c in 0..dim {
            let y = |i: usize| values[i * dim + c];
            let row = |i: usize| {
                let rhs = 6.0 * ((y(i + 1) - y(i)) / h[i] - (y(i) - y(i - 1)) / h[i - 1]);
                (h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i], rhs)
            };
            solve_tridiagonal(row, &mut m, dim, c, &mut cp, &mut dp);
        }
        for i in 0..n - 1 {
            for c in 0..dim {
                let (y0, y1) = (values[i * dim + c], values[(i + 1) * dim + c]);
                let (m0, m1) = (m[i * dim + c], m[(i + 1) * dim + c]);
                let hi = h[i];
                coef.push([
                    y0,
                    (y1 - y0) / hi - hi * (2.0 * m0 + m1) / 6.0,
                    0.5 * m0,
                    (m1 - m0) / (6.0 * hi),
                    0.0,
                    0.0,
                ]);
            }
        }
        Piecewise {
            knots: knots.to_vec(),
            dim,
            coef,
            last: values[(n - 1) * dim..].to_vec(),
        }
    }

    /// Quintic segments with the given values `p`, rates `v` and accelerations `a` at
    /// every knot (each laid out like `values` of [`Piecewise::natural_cubic`]).
    pub fn quintic_hermite(knots: &[f64], p: &[f64], v: &[f64], a: &[f64], dim: usize) -> Self {
        Self::assert_shape(knots, p, dim);
        assert_eq!(v.len(), p.len(), "rates must be n_knots × dim");
        assert_eq!(a.len(), p.len(), "accelerations must be n_knots × dim");
        let n = knots.len();
        let mut coef = Vec::with_capacity((n - 1) * dim);
        for i in 0..n - 1 {
            let h = knots[i + 1] - knots[i];
            for c in 0..dim {
                let (j0, j1) = (i * dim + c, (i + 1) * dim + c);
                coef.push(quintic_coefficients(
                    (p[j0], v[j0], a[j0]),
                    (p[j1], v[j1], a[j1]),
                    h,
                ));
            }
        }
        Piecewise {
            knots: knots.to_vec(),
            dim,
            coef,
            last: p[(n - 1) * dim..].to_vec(),
        }
    }

    /// Minimum-jerk segments through `values`: on each segment of length `T` the blend
    /// `p_i + (p_{i+1} - p_i)(10 s³ - 15 s⁴ + 6 s⁵)`, `s = τ/T`, so the rate and the
    /// acceleration are zero at every knot.
    pub fn min_jerk(knots: &[f64], values: &[f64], dim: usize) -> Self {
        let zeros = vec![0.0; values.len()];
        Self::quintic_hermite(knots, values, &zeros, &zeros, dim)
    }

    /// Quintic segments through `values` with rates and accelerations estimated at the
    /// knots by finite differences (C2 overall). With `h_i = t_{i+1} - t_i` and secant
    /// slopes `d_i = (y_{i+1} - y_i)/h_i`:
    /// - interior rates `v_i = (h_i d_{i-1} + h_{i-1} d_i)/(h_{i-1} + h_i)` (the three-point
    ///   derivative on a non-uniform grid) and accelerations
    ///   `a_i = 2 (d_i - d_{i-1})/(h_{i-1} + h_i)` (the second divided difference); both are
    ///   exact for quadratics, so interior segments reproduce quadratic data exactly;
    /// - end knots: zero curvature, `a_0 = a_{n-1} = 0`, with the matching secant rates
    ///   `v_0 = d_0`, `v_{n-1} = d_{n-2}` (linear data is reproduced exactly).
    pub fn quintic_fd(knots: &[f64], values: &[f64], dim: usize) -> Self {
        Self::assert_shape(knots, values, dim);
        let n = knots.len();
        let mut v = vec![0.0; values.len()];
        let mut a = vec![0.0; values.len()];
        for c in 0..dim {
            let y = |i: usize| values[i * dim + c];
            let h = |i: usize| knots[i + 1] - knots[i];
            let d = |i: usize| (y(i + 1) - y(i)) / h(i);
            v[c] = d(0);
            v[(n - 1) * dim + c] = d(n - 2);
            for i in 1..n - 1 {
                let (h0, h1) = (h(i - 1), h(i));
                v[i * dim + c] = (h1 * d(i - 1) + h0 * d(i)) / (h0 + h1);
                a[i * dim + c] = 2.0 * (d(i) - d(i - 1)) / (h0 + h1);
            }
        }
        Self::quintic_hermite(knots, values, &v, &a, dim)
    }

    /// Number of channels.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The knots, s.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Evaluates every channel at `t` (s): values into `pos`, first derivatives into `vel`
    /// and second derivatives into `acc` (each at least `dim` long; only the first `dim`
    /// entries are written). Before the first knot and after the last one, the end value
    /// is held with zero derivatives. Does not allocate.
    pub fn eval(&self, t: f64, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        let d = self.dim;
        let n = self.knots.len();
        if t > self.knots[n - 1] {
            pos[..d].copy_from_slice(&self.last);
            vel[..d].fill(0.0);
            acc[..d].fill(0.0);
            return;
        }
        if t < self.knots[0] || t.is_nan() {
            // Before the first knot (NaN included, so the output stays finite).
            for c in 0..d {
                pos[c] = self.coef[c][0];
            }
            vel[..d].fill(0.0);
            acc[..d].fill(0.0);
            return;
        }
        let seg = segment(&self.knots, t);
        let tau = t - self.knots[seg];
        for c in 0..d {
            let k = &self.coef[seg * d + c];
            pos[c] = k[0] + tau * (k[1] + tau * (k[2] + tau * (k[3] + tau * (k[4] + tau * k[5]))));
            vel[c] = k[1]
                + tau * (2.0 * k[2] + tau * (3.0 * k[3] + tau * (4.0 * k[4] + tau * 5.0 * k[5])));
            acc[c] = 2.0 * k[2] + tau * (6.0 * k[3] + tau * (12.0 * k[4] + tau * 20.0 * k[5]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval1(pw: &Piecewise, t: f64) -> (f64, f64, f64) {
        let (mut p, mut v, mut a) = ([0.0], [0.0], [0.0]);
        pw.eval(t, &mut p, &mut v, &mut a);
        (p[0], v[0], a[0])
    }

    #[test]
    fn quintic_coefficients_match_the_boundary_data() {
        let (p0, p1, h) = ((1.0, -2.0, 0.5), (3.0, 0.7, -1.5), 1.7);
        let c = quintic_coefficients(p0, p1, h);
        let at = |x: f64| {
            let p: f64 = (0..6).map(|k| c[k] * x.powi(k as i32)).sum();
            let v: f64 = (1..6).map(|k| k as f64 * c[k] * x.powi(k as i32 - 1)).sum();
            let a: f64 = (2..6)
                .map(|k| (k * (k - 1)) as f64 * c[k] * x.powi(k as i32 - 2))
                .sum();
            (p, v, a)
        };
        let (a0, a1) = (at(0.0), at(h));
        for (got, want) in [(a0, p0), (a1, p1)] {
            assert!((got.0 - want.0).abs() < 1e-12, "{got:?} vs {want:?}");
            assert!((got.1 - want.1).abs() < 1e-12, "{got:?} vs {want:?}");
            assert!((got.2 - want.2).abs() < 1e-12, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn natural_cubic_reproduces_lines_and_is_c2() {
        let t = [0.0, 0.3, 1.0, 1.2, 3.0];
        let y: Vec<f64> = t.iter().map(|x| 2.0 - 0.5 * x).collect();
        let pw = Piecewise::natural_cubic(&t, &y, 1);
        for &x in &[0.1, 0.9, 1.1, 2.5] {
            let (p, v, a) = eval1(&pw, x);
            assert!((p - (2.0 - 0.5 * x)).abs() < 1e-14);
            assert!((v + 0.5).abs() < 1e-14);
            assert!(a.abs() < 1e-13);
        }
        let y: Vec<f64> = t.iter().map(|x| (2.0 * x).sin()).collect();
        let pw = Piecewise::natural_cubic(&t, &y, 1);
        for &k in &t[1..4] {
            let (l, r) = (eval1(&pw, k - 1e-12), eval1(&pw, k + 1e-12));
            assert!((l.0 - r.0).abs() < 1e-10 && (l.1 - r.1).abs() < 1e-10);
            assert!((l.2 - r.2).abs() < 1e-9, "{l:?} {r:?}");
        }
        assert!(eval1(&pw, 0.0).2.abs() < 1e-14 && eval1(&pw, 3.0).2.abs() < 1e-12);
    }

    #[test]
    fn quintic_fd_is_exact_for_quadratics_inside() {
        // Non-uniform knots; on interior segments the FD rates/accelerations are exact.
        let t = [0.0, 0.4, 1.0, 1.9, 2.5, 4.0];
        let f = |x: f64| 1.0 + 2.0 * x - 0.75 * x * x;
        let y: Vec<f64> = t.iter().map(|&x| f(x)).collect();
        let pw = Piecewise::quintic_fd(&t, &y, 1);
        for &x in &[0.4, 0.5, 1.3, 2.2, 2.5] {
            let (p, v, a) = eval1(&pw, x);
            assert!((p - f(x)).abs() < 1e-12, "x={x}");
            assert!((v - (2.0 - 1.5 * x)).abs() < 1e-12, "x={x}");
            assert!((a + 1.5).abs() < 1e-11, "x={x}: {a}");
        }
        // Zero-curvature ends with secant rates.
        let (_, v0, a0) = eval1(&pw, 0.0);
        assert!((v0 - (y[1] - y[0]) / 0.4).abs() < 1e-12 && a0 == 0.0);
    }

    #[test]
    fn segments_and_knot_checks() {
        let k = [0.0, 1.0, 2.0];
        assert_eq!(segment(&k, -1.0), 0);
        assert_eq!(segment(&k, 0.0), 0);
        assert_eq!(segment(&k, 1.0), 1);
        assert_eq!(segment(&k, 2.0), 1);
        assert_eq!(segment(&k, 9.0), 1);
        assert!(check_knots("t", &[0.0, 1.0]).is_ok());
        let e = check_knots("a.t", &[0.0, 1.0, 0.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.t[2]") && e.contains("0.5"), "{e}");
    }

    #[test]
    #[should_panic(expected = "at least one channel")]
    fn no_channels_is_refused() {
        Piecewise::natural_cubic(&[0.0, 1.0], &[], 0);
    }

    #[test]
    #[should_panic(expected = "at least two knots")]
    fn one_knot_is_refused() {
        Piecewise::min_jerk(&[0.0], &[1.0], 1);
    }

    #[test]
    #[should_panic(expected = "values must be n_knots × dim")]
    fn values_of_the_wrong_length_are_refused() {
        Piecewise::quintic_fd(&[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0, 4.0], 2);
    }

    /// Every channel of a `dim`-channel curve at `t`.
    fn eval_all(pw: &Piecewise, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let d = pw.dim();
        let (mut p, mut v, mut a) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
        pw.eval(t, &mut p, &mut v, &mut a);
        (p, v, a)
    }

    /// Value, rate and acceleration continuous across every interior knot (one-sided
    /// evaluations `1e-12` s either side), in every channel.
    fn assert_c2(pw: &Piecewise) {
        let k = pw.knots();
        for &x in &k[1..k.len() - 1] {
            let (l, r) = (eval_all(pw, x - 1e-12), eval_all(pw, x + 1e-12));
            for c in 0..pw.dim() {
                assert!((l.0[c] - r.0[c]).abs() < 1e-9, "C0 at {x}, channel {c}");
                assert!(
                    (l.1[c] - r.1[c]).abs() < 1e-8,
                    "C1 at {x}, channel {c}: {l:?} {r:?}"
                );
                assert!(
                    (l.2[c] - r.2[c]).abs() < 1e-7,
                    "C2 at {x}, channel {c}: {l:?} {r:?}"
                );
            }
        }
    }

    /// Non-uniform knots and three unrelated channels, laid out `values[i * 3 + c]`.
    fn three_channels() -> (Vec<f64>, Vec<f64>) {
        let t = vec![-1.0, -0.2, 0.5, 1.7, 2.0, 3.6];
        let values = t
            .iter()
            .flat_map(|&x: &f64| [(1.3 * x).sin(), 0.5 * x * x - x, (0.7 * x).exp()])
            .collect();
        (t, values)
    }

    #[test]
    fn natural_cubic_in_three_channels_interpolates_and_is_c2() {
        let (t, y) = three_channels();
        let pw = Piecewise::natural_cubic(&t, &y, 3);
        assert_eq!(pw.dim(), 3);
        assert_eq!(pw.knots(), &t[..]);
        for (i, &x) in t.iter().enumerate() {
            let (p, _, a) = eval_all(&pw, x);
            for c in 0..3 {
                assert!((p[c] - y[3 * i + c]).abs() < 1e-12, "knot {i}, channel {c}");
            }
            // Natural ends: zero second derivative at the first and last knot.
            if i == 0 || i == t.len() - 1 {
                assert!(a.iter().all(|a| a.abs() < 1e-12), "knot {i}: {a:?}");
            }
        }
        assert_c2(&pw);
        // Each channel is the spline of that channel alone.
        for c in 0..3 {
            let yc: Vec<f64> = (0..t.len()).map(|i| y[3 * i + c]).collect();
            let one = Piecewise::natural_cubic(&t, &yc, 1);
            for &x in &[-0.9, 0.0, 0.5, 1.0, 1.9, 3.0] {
                let (all, single) = (eval_all(&pw, x), eval1(&one, x));
                assert!((all.0[c] - single.0).abs() < 1e-12, "x={x}, c={c}");
                assert!((all.1[c] - single.1).abs() < 1e-12, "x={x}, c={c}");
                assert!((all.2[c] - single.2).abs() < 1e-12, "x={x}, c={c}");
            }
        }
        // At the last knot the curve still moves (its left-hand rate); only after it is
        // the end value held with zero rate.
        let end = *t.last().unwrap();
        let (at, before) = (eval_all(&pw, end), eval_all(&pw, end - 1e-12));
        for c in 0..3 {
            assert!(at.1[c].abs() > 1e-3, "channel {c}: {at:?}");
            assert!((at.1[c] - before.1[c]).abs() < 1e-8);
        }
        let after = eval_all(&pw, end + 1e-9);
        assert_eq!(after.0, y[15..].to_vec());
        assert_eq!((after.1, after.2), (vec![0.0; 3], vec![0.0; 3]));
        // Before the first knot: the first value, at rest.
        let before = eval_all(&pw, -1.5);
        assert_eq!(before.0, y[..3].to_vec());
        assert_eq!((before.1, before.2), (vec![0.0; 3], vec![0.0; 3]));
    }

    #[test]
    fn natural_cubic_on_two_knots_is_the_chord() {
        let pw = Piecewise::natural_cubic(&[1.0, 3.0], &[2.0, -1.0, 5.0, 0.0], 2);
        let (p, v, a) = eval_all(&pw, 1.5);
        assert!(
            (p[0] - 2.75).abs() < 1e-15 && (p[1] - (-0.75)).abs() < 1e-15,
            "{p:?}"
        );
        assert!(
            (v[0] - 1.5).abs() < 1e-15 && (v[1] - 0.5).abs() < 1e-15,
            "{v:?}"
        );
        assert_eq!(a, vec![0.0, 0.0]);
    }

    #[test]
    fn quintic_hermite_matches_the_data_at_every_knot_in_every_channel() {
        let t = [0.0, 0.5, 1.7, 2.0];
        let p = [1.0, -1.0, 2.0, 0.5, -0.5, 3.0, 0.0, 1.0];
        let v = [0.3, 2.0, -1.0, 0.0, 1.5, -0.7, 0.2, 0.4];
        let a = [0.0, -2.0, 4.0, 1.0, -3.0, 0.5, 2.5, -1.0];
        let pw = Piecewise::quintic_hermite(&t, &p, &v, &a, 2);
        for (i, &x) in t.iter().enumerate() {
            // Approach each knot from inside each segment it bounds.
            let sides: &[f64] = match i {
                0 => &[0.0],
                3 => &[-1e-12],
                _ => &[-1e-12, 0.0],
            };
            for &dx in sides {
                let got = eval_all(&pw, x + dx);
                for c in 0..2 {
                    let j = 2 * i + c;
                    assert!((got.0[c] - p[j]).abs() < 1e-9, "p at knot {i}{dx:+}, c={c}");
                    assert!((got.1[c] - v[j]).abs() < 1e-8, "v at knot {i}{dx:+}, c={c}");
                    assert!((got.2[c] - a[j]).abs() < 1e-7, "a at knot {i}{dx:+}, c={c}");
                }
            }
        }
        assert_c2(&pw);
        let after = eval_all(&pw, 2.5);
        assert_eq!(after.0, vec![0.0, 1.0]);
        assert_eq!((after.1, after.2), (vec![0.0; 2], vec![0.0; 2]));
    }

    #[test]
    fn min_jerk_stops_at_every_knot_in_every_channel() {
        let t = [0.0, 2.0, 2.5];
        let y = [0.0, 1.0, 4.0, -2.0, 5.0, 5.0];
        let pw = Piecewise::min_jerk(&t, &y, 2);
        for (i, &x) in t.iter().enumerate() {
            let (p, v, a) = eval_all(&pw, x);
            assert_eq!(p, vec![y[2 * i], y[2 * i + 1]], "knot {i}");
            assert!(
                v.iter().chain(&a).all(|z| z.abs() < 1e-12),
                "knot {i}: {v:?} {a:?}"
            );
        }
        // Midpoint of a segment: half way, at 1.875 times the mean rate.
        let (p, v, _) = eval_all(&pw, 1.0);
        assert!(
            (p[0] - 2.0).abs() < 1e-12 && (p[1] - (-0.5)).abs() < 1e-12,
            "{p:?}"
        );
        assert!((v[0] - 1.875 * 2.0).abs() < 1e-12 && (v[1] - 1.875 * -1.5).abs() < 1e-12);
    }

    #[test]
    fn quintic_fd_in_two_channels_reproduces_lines_and_interior_quadratics() {
        // Channel 0 linear (exact everywhere), channel 1 quadratic (exact on interior
        // segments); the ends have zero curvature and the secant rates.
        let t = [0.0, 0.4, 1.0, 1.9, 2.5, 4.0];
        let lin = |x: f64| 3.0 - 2.0 * x;
        let quad = |x: f64| 1.0 + 2.0 * x - 0.75 * x * x;
        let y: Vec<f64> = t.iter().flat_map(|&x| [lin(x), quad(x)]).collect();
        let pw = Piecewise::quintic_fd(&t, &y, 2);
        for &x in &[0.0, 0.1, 0.4, 0.9, 1.5, 2.2, 3.0, 3.9, 4.0] {
            let (p, v, a) = eval_all(&pw, x);
            assert!((p[0] - lin(x)).abs() < 1e-12, "x={x}");
            assert!((v[0] + 2.0).abs() < 1e-12, "x={x}: {v:?}");
            assert!(a[0].abs() < 1e-11, "x={x}: {a:?}");
        }
        for &x in &[0.4, 0.5, 1.3, 2.2, 2.5] {
            let (p, v, a) = eval_all(&pw, x);
            assert!((p[1] - quad(x)).abs() < 1e-12, "x={x}");
            assert!((v[1] - (2.0 - 1.5 * x)).abs() < 1e-12, "x={x}");
            assert!((a[1] + 1.5).abs() < 1e-11, "x={x}: {a:?}");
        }
        let (_, v0, a0) = eval_all(&pw, 0.0);
        let (_, v1, a1) = eval_all(&pw, 4.0);
        assert!(
            (v0[1] - (quad(0.4) - quad(0.0)) / 0.4).abs() < 1e-12,
            "{v0:?}"
        );
        assert!(
            (v1[1] - (quad(4.0) - quad(2.5)) / 1.5).abs() < 1e-12,
            "{v1:?}"
        );
        assert!(
            a0.iter().chain(&a1).all(|a| a.abs() < 1e-12),
            "{a0:?} {a1:?}"
        );
        assert_c2(&pw);
        for (i, &x) in t.iter().enumerate() {
            let (p, _, _) = eval_all(&pw, x);
            assert!((p[1] - y[2 * i + 1]).abs() < 1e-12, "knot {i}");
        }
    }
}
