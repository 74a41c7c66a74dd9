//! Integrators, generic over a [`Dynamics`] trait (not tied to the plant): fixed-step
//! classical RK4 (allocation-free) and adaptive Dormand–Prince 5(4).

use nalgebra::SVector;

use crate::lanes::Real;
use crate::{Error, Result};

/// A first-order system `ẏ = f(t, y)` of dimension `N` over the number type `T` (`f64`,
/// or [`Lanes`](crate::lanes::Lanes) for several systems at once, one per lane).
///
/// `&mut self` lets an implementation cache work shared by stages at the same time
/// (the plant caches arm kinematics per time point).
pub trait Dynamics<const N: usize, T: Real = f64> {
    /// The derivative `f(t, y)`.
    fn rhs(&mut self, t: T, y: &SVector<T, N>) -> SVector<T, N>;
}

impl<const N: usize, T: Real, F: FnMut(T, &SVector<T, N>) -> SVector<T, N>> Dynamics<N, T> for F {
    fn rhs(&mut self, t: T, y: &SVector<T, N>) -> SVector<T, N> {
        self(t, y)
    }
}

/// One classical RK4 step of size `h` from `(t, y)`.
///
/// ```
/// use nalgebra::SVector;
/// use uamkit_core::integrate::rk4_step;
/// // ẏ = -y from y(0) = 1: one step of 0.1 is within 1e-6 of e^{-0.1}.
/// let mut f = |_t: f64, y: &SVector<f64, 1>| -y;
/// let y = rk4_step(&mut f, 0.0, &SVector::<f64, 1>::new(1.0), 0.1);
/// assert!((y[0] - (-0.1f64).exp()).abs() < 1e-6);
/// ```
#[inline]
pub fn rk4_step<const N: usize, T: Real, D: Dynamics<N, T> + ?Sized>(
    sys: &mut D,
    t: T,
    y: &SVector<T, N>,
    h: T,
) -> SVector<T, N> {
    let half = T::splat(0.5) * h;
    let k1 = sys.rhs(t, y);
    let k2 = sys.rhs(t + half, &stage(y, &k1, half));
    let k3 = sys.rhs(t + half, &stage(y, &k2, half));
    let k4 = sys.rhs(t + h, &stage(y, &k3, h));
    combine(y, &k1, &k2, &k3, &k4, h)
}

/// The stage state `y + k a`, element by element (nalgebra's `y + k * a`, always
/// inlined: out of line the lane code would lose its `#[target_feature]`).
#[inline(always)]
fn stage<const N: usize, T: Real>(y: &SVector<T, N>, k: &SVector<T, N>, a: T) -> SVector<T, N> {
    let mut out = *y;
    for i in 0..N {
        out[i] = y[i] + k[i] * a;
    }
    out
}

/// The RK4 combination `y + (k1 + 2 k2 + 2 k3 + k4) h/6`, in this order.
#[inline(always)]
fn combine<const N: usize, T: Real>(
    y: &SVector<T, N>,
    k1: &SVector<T, N>,
    k2: &SVector<T, N>,
    k3: &SVector<T, N>,
    k4: &SVector<T, N>,
    h: T,
) -> SVector<T, N> {
    let two = T::splat(2.0);
    let sixth = h / T::splat(6.0);
    let mut out = *y;
    for i in 0..N {
        out[i] = y[i] + (k1[i] + k2[i] * two + k3[i] * two + k4[i]) * sixth;
    }
    out
}

/// One classical RK4 step from `(t0, y)` to `t1`: like [`rk4_step`] with `h = t1 - t0`,
/// but the last stage is evaluated exactly at `t1` (so consecutive steps share the time
/// point bit for bit, and events at `t1` are hit exactly). Always inlined: the lane code
/// must compile it inside its caller's `#[target_feature]` function to use the wide
/// registers (and each plant calls it from one place).
#[inline(always)]
pub fn rk4_step_to<const N: usize, T: Real, D: Dynamics<N, T> + ?Sized>(
    sys: &mut D,
    t0: T,
    t1: T,
    y: &SVector<T, N>,
) -> SVector<T, N> {
    let h = t1 - t0;
    let half = T::splat(0.5) * h;
    let k1 = sys.rhs(t0, y);
    let k2 = sys.rhs(t0 + half, &stage(y, &k1, half));
    let k3 = sys.rhs(t0 + half, &stage(y, &k2, half));
    let k4 = sys.rhs(t1, &stage(y, &k3, h));
    combine(y, &k1, &k2, &k3, &k4, h)
}

/// Settings of the adaptive Dormand–Prince 5(4) integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DormandPrince {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: f64,
    /// First trial step, s.
    pub h_initial: f64,
    /// Largest step, s.
    pub h_max: f64,
    /// Smallest step before giving up, s.
    pub h_min: f64,
    /// Most steps before giving up.
    pub max_steps: usize,
}

impl Default for DormandPrince {
    fn default() -> Self {
        DormandPrince {
            rtol: 1e-9,
            atol: 1e-12,
            h_initial: 1e-3,
            h_max: 0.1,
            h_min: 1e-12,
            max_steps: 10_000_000,
        }
    }
}

/// Counters of an adaptive integration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// The counters of two integrations in a row: each the sum.
impl core::ops::AddAssign for Stats {
    fn add_assign(&mut self, other: Stats) {
        self.accepted += other.accepted;
        self.rejected += other.rejected;
        self.evaluations += other.evaluations;
    }
}

impl DormandPrince {
    /// Integrates from `(t0, y0)` to `t1 > t0`, returning `y(t1)` and counters.
    pub fn integrate<const N: usize, D: Dynamics<N> + ?Sized>(
        &self,
        sys: &mut D,
        t0: f64,
        y0: &SVector<f64, N>,
        t1: f64,
    ) -> Result<(SVector<f64, N>, Stats)> {
        const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
        const A: [[f64; 6]; 7] = [
            [0.0; 6],
            [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
            [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
            [
                19372.0 / 6561.0,
                -25360.0 / 2187.0,
                64448.0 / 6561.0,
                -212.0 / 729.0,
                0.0,
                0.0,
            ],
            [
                9017.0 / 3168.0,
                -355.0 / 33.0,
                46732.0 / 5247.0,
                49.0 / 176.0,
                -5103.0 / 18656.0,
                0.0,
            ],
            [
                35.0 / 384.0,
                0.0,
                500.0 / 1113.0,
                125.0 / 192.0,
                -2187.0 / 6784.0,
                11.0 / 84.0,
            ],
        ];
        // 5th-order weights are A[6]; error = y5 - y4.
        const E: [f64; 7] = [
            71.0 / 57600.0,
            0.0,
            -71.0 / 16695.0,
            71.0 / 1920.0,
            -17253.0 / 339200.0,
            22.0 / 525.0,
            -1.0 / 40.0,
        ];
        if t1.is_nan() || t1 <= t0 {
            return Err(Error::invalid("t1", t1, format!("a time > t0 = {t0}")));
        }
        let mut stats = Stats::default();
        let mut t = t0;
        let mut y = *y0;
        let mut h = self.h_initial.min(t1 - t0);
        let mut k = [SVector::<f64, N>::zeros(); 7];
        k[0] = sys.rhs(t, &y);
        stats.evaluations += 1;
        while t < t1 {
            if stats.accepted + stats.rejected >= self.max_steps {
                return Err(Error::Numerical(format!(
                    "Dormand–Prince: more than {} steps",
                    self.max_steps
                )));
            }
            let last = t + h >= t1;
            if last {
                h = t1 - t;
            }
            for s in 1..7 {
                let mut ys = y;
                for (j, kj) in k.iter().enumerate().take(s) {
                    ys += kj * (A[s][j] * h);
                }
                k[s] = sys.rhs(t + C[s] * h, &ys);
            }
            stats.evaluations += 6;
            let y_new = y
                + (0..6).fold(SVector::<f64, N>::zeros(), |acc, j| {
                    acc + k[j] * (A[6][j] * h)
                });
            let err_vec = (0..7).fold(SVector::<f64, N>::zeros(), |acc, j| acc + k[j] * (E[j] * h));
            let mut err = 0.0f64;
            for i in 0..N {
                let sc = self.atol + self.rtol * y[i].abs().max(y_new[i].abs());
                err = err.max((err_vec[i] / sc).abs());
            }
            if !err.is_finite() {
                return Err(Error::Numerical(format!(
                    "Dormand–Prince: non-finite error estimate at t = {t}"
                )));
            }
            if err <= 1.0 {
                t = if last { t1 } else { t + h };
                y = y_new;
                k[0] = k[6]; // FSAL
                stats.accepted += 1;
            } else {
                stats.rejected += 1;
            }
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            h = (h * factor).min(self.h_max);
            if h < self.h_min && t < t1 {
                return Err(Error::Numerical(format!(
                    "Dormand–Prince: step size underflow at t = {t}"
                )));
            }
        }
        Ok((y, stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_add_field_by_field() {
        let mut s = Stats {
            accepted: 3,
            rejected: 2,
            evaluations: 19,
        };
        s += Stats {
            accepted: 5,
            rejected: 7,
            evaluations: 31,
        };
        assert_eq!(
            s,
            Stats {
                accepted: 8,
                rejected: 9,
                evaluations: 50,
            }
        );
    }
    use nalgebra::Vector2;

    /// The default settings with a step budget far above what the problems here need
    /// (at most a few thousand steps), so that a wrong method fails fast instead of
    /// taking 10⁷ steps.
    fn bounded() -> DormandPrince {
        DormandPrince {
            max_steps: 20_000,
            ..Default::default()
        }
    }

    /// Harmonic oscillator ẍ = -x: exact solution (cos t, -sin t).
    fn osc(_t: f64, y: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(y[1], -y[0])
    }

    fn rk4_error(h: f64) -> f64 {
        let mut y = Vector2::new(1.0, 0.0);
        let n = (2.0 / h).round() as usize;
        let mut f = osc;
        for i in 0..n {
            y = rk4_step(&mut f, i as f64 * h, &y, h);
        }
        (y - Vector2::new(2.0f64.cos(), -(2.0f64.sin()))).norm()
    }

    #[test]
    fn rk4_is_fourth_order() {
        let (e1, e2) = (rk4_error(0.02), rk4_error(0.01));
        let ratio = e1 / e2;
        assert!((ratio - 16.0).abs() < 0.5, "ratio {ratio}");
    }

    #[test]
    fn dopri_meets_tolerance() {
        let dp = DormandPrince {
            rtol: 1e-10,
            atol: 1e-12,
            ..bounded()
        };
        let mut f = osc;
        let (y, stats) = dp
            .integrate(&mut f, 0.0, &Vector2::new(1.0, 0.0), 10.0)
            .unwrap();
        assert!((y - Vector2::new(10f64.cos(), -(10f64.sin()))).norm() < 1e-8);
        assert!(stats.accepted > 10 && stats.accepted < 5000, "{stats:?}");
        assert!(dp
            .integrate(&mut f, 1.0, &Vector2::new(1.0, 0.0), 0.5)
            .is_err());
    }

    /// `ẏ = p(t)` with `p` the cubic `1 + t + t² + t³`: `y(t) = t + t²/2 + t³/3 + t⁴/4`.
    fn cubic(t: f64, _y: &SVector<f64, 1>) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(1.0 + t + t * t + t * t * t)
    }

    fn cubic_integral(t: f64) -> f64 {
        t + t * t / 2.0 + t.powi(3) / 3.0 + t.powi(4) / 4.0
    }

    #[test]
    fn rk4_is_simpson_and_exact_for_cubics_in_t() {
        // For ẏ = p(t) RK4 is Simpson's rule, exact for cubics: the stage times must be
        // t, t + h/2 (twice) and t + h.
        let mut f = cubic;
        let (mut y, mut y_to) = (SVector::<f64, 1>::zeros(), SVector::<f64, 1>::zeros());
        let h = 0.25;
        for i in 0..8 {
            let t = -1.0 + i as f64 * h;
            y = rk4_step(&mut f, t, &y, h);
            y_to = rk4_step_to(&mut f, t, t + h, &y_to);
        }
        let want = cubic_integral(1.0) - cubic_integral(-1.0);
        assert!((y[0] - want).abs() < 1e-14, "{} vs {want}", y[0]);
        assert!((y_to[0] - want).abs() < 1e-14, "{} vs {want}", y_to[0]);
        // A quartic is not integrated exactly (the test above is not vacuous).
        let mut q = |t: f64, _y: &SVector<f64, 1>| SVector::<f64, 1>::new(5.0 * t.powi(4));
        let one = rk4_step(&mut q, 0.0, &SVector::<f64, 1>::zeros(), 1.0);
        assert!((one[0] - 1.0).abs() > 1e-3);
    }

    #[test]
    fn rk4_step_to_is_rk4_step_of_t1_minus_t0() {
        // A non-autonomous, y-dependent system: both forms are the same method.
        let mut f = |t: f64, y: &Vector2<f64>| Vector2::new(y[1] * t.cos(), -y[0] + t * t);
        let y0 = Vector2::new(0.3, -1.2);
        for (t0, t1) in [(0.0, 0.1), (2.5, 2.75), (-1.0, -0.5)] {
            let a = rk4_step(&mut f, t0, &y0, t1 - t0);
            let b = rk4_step_to(&mut f, t0, t1, &y0);
            assert!((a - b).norm() < 1e-15, "{a:?} vs {b:?}");
        }
        // The last stage is evaluated at t1 itself, bit for bit.
        let mut last = f64::NAN;
        let mut g = |t: f64, y: &Vector2<f64>| {
            last = t;
            *y
        };
        let (t0, t1) = (0.1, 0.3);
        rk4_step_to(&mut g, t0, t1, &y0);
        assert_eq!(last.to_bits(), t1.to_bits());
    }

    #[test]
    fn rk4_converges_at_fourth_order_on_a_time_varying_system() {
        // ẏ = cos(t) y: y = exp(sin t).
        let err = |h: f64| {
            let mut f = |t: f64, y: &SVector<f64, 1>| y * t.cos();
            let mut y = SVector::<f64, 1>::new(1.0);
            let n = (4.0 / h).round() as usize;
            for i in 0..n {
                y = rk4_step_to(&mut f, i as f64 * h, (i + 1) as f64 * h, &y);
            }
            (y[0] - 4.0f64.sin().exp()).abs()
        };
        let ratio = err(0.04) / err(0.02);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    /// Dormand–Prince with every step accepted (tolerances so loose that the error never
    /// exceeds them) and the step size fixed at `h` (`h_initial = h_max = h_min = h`: a
    /// step at the smallest allowed size is no underflow).
    fn fixed_step(h: f64) -> DormandPrince {
        DormandPrince {
            rtol: 1e30,
            atol: 1e30,
            h_initial: h,
            h_max: h,
            h_min: h,
            ..bounded()
        }
    }

    #[test]
    fn dopri_fixed_step_is_fifth_order() {
        // y = exp(sin t) on [0, 4]: halving the step divides the error by 2⁵.
        let err = |h: f64| {
            let mut f = |t: f64, y: &SVector<f64, 1>| y * t.cos();
            let (y, stats) = fixed_step(h)
                .integrate(&mut f, 0.0, &SVector::<f64, 1>::new(1.0), 4.0)
                .unwrap();
            assert_eq!(stats.rejected, 0);
            assert_eq!(stats.accepted, (4.0 / h).round() as usize);
            assert_eq!(stats.evaluations, 1 + 6 * stats.accepted);
            (y[0] - 4.0f64.sin().exp()).abs()
        };
        let ratio = err(0.0625) / err(0.03125);
        assert!((ratio - 32.0).abs() < 3.0, "ratio {ratio}");
        // The same for a two-dimensional, coupled, time-varying system.
        let err2 = |h: f64| {
            // x = (cos(t²/2), -sin(t²/2)): ẋ = t (x₁, -x₀).
            let mut f = |t: f64, y: &Vector2<f64>| Vector2::new(t * y[1], -t * y[0]);
            let (y, _) = fixed_step(h)
                .integrate(&mut f, 0.0, &Vector2::new(1.0, 0.0), 2.0)
                .unwrap();
            (y - Vector2::new(2.0f64.cos(), -(2.0f64.sin()))).norm()
        };
        let ratio = err2(0.0625) / err2(0.03125);
        assert!((ratio - 32.0).abs() < 3.0, "ratio {ratio}");
    }

    #[test]
    fn dopri_quadrature_is_exact_for_quartics() {
        // For ẏ = p(t) the 5th-order solution is a quadrature rule of degree 4 with the
        // nodes C and the weights b.
        let mut f = |t: f64, _y: &SVector<f64, 1>| SVector::<f64, 1>::new(5.0 * t.powi(4) - 1.0);
        let (y, _) = fixed_step(0.5)
            .integrate(&mut f, -1.0, &SVector::<f64, 1>::new(2.0), 1.5)
            .unwrap();
        let want = 2.0 + (1.5f64.powi(5) - 1.5) - (-1.0 + 1.0);
        assert!((y[0] - want).abs() < 1e-13, "{} vs {want}", y[0]);
    }

    #[test]
    fn dopri_error_estimate_vanishes_for_cubics() {
        // The embedded 4th-order solution is exact for ẏ = cubic in t too, so the error
        // estimate is zero up to rounding: no step is rejected and each step grows by the
        // largest factor, 5, from h_initial = 1e-3 to h_max = 0.1. On [0, 2]: 1e-3, 5e-3,
        // 0.025 (t = 0.031), then 0.1 until the last, shortened step: 3 + 20 steps.
        let dp = bounded();
        let mut f = cubic;
        let (y, stats) = dp
            .integrate(&mut f, 0.0, &SVector::<f64, 1>::zeros(), 2.0)
            .unwrap();
        assert!((y[0] - cubic_integral(2.0)).abs() < 1e-13);
        assert_eq!(
            stats,
            Stats {
                accepted: 23,
                rejected: 0,
                evaluations: 1 + 6 * 23,
            }
        );
        // A first step longer than the interval is cut to it (one step, exact).
        let long = DormandPrince {
            h_initial: 5.0,
            h_max: 5.0,
            ..dp
        };
        let (y, stats) = long
            .integrate(&mut f, -1.0, &SVector::<f64, 1>::zeros(), 1.0)
            .unwrap();
        assert!((y[0] - (cubic_integral(1.0) - cubic_integral(-1.0))).abs() < 1e-14);
        assert_eq!((stats.accepted, stats.rejected), (1, 0));
        // A first step shorter than the interval is h_initial, also for t0 < 0 or t0 > 1.
        for (t0, t1) in [(-1.0, 1.0), (10.0, 12.0)] {
            let first = DormandPrince {
                h_initial: 1.5,
                h_max: 1.5,
                ..dp
            };
            let (y, stats) = first
                .integrate(&mut f, t0, &SVector::<f64, 1>::zeros(), t1)
                .unwrap();
            let want = cubic_integral(t1) - cubic_integral(t0);
            assert!(
                (y[0] - want).abs() < 1e-12 * want.abs(),
                "{} vs {want}",
                y[0]
            );
            // 1.5, then the remaining 0.5.
            assert_eq!((stats.accepted, stats.rejected), (2, 0), "[{t0}, {t1}]");
        }
    }

    #[test]
    fn dopri_rejects_a_first_step_that_is_too_long_and_still_meets_the_tolerance() {
        let dp = DormandPrince {
            rtol: 1e-10,
            atol: 1e-12,
            h_initial: 2.0,
            h_max: 2.0,
            ..bounded()
        };
        let mut f = osc;
        let (y, stats) = dp
            .integrate(&mut f, 0.0, &Vector2::new(1.0, 0.0), 10.0)
            .unwrap();
        assert!(stats.rejected >= 1, "{stats:?}");
        assert_eq!(stats.evaluations, 1 + 6 * (stats.accepted + stats.rejected));
        assert!((y - Vector2::new(10f64.cos(), -(10f64.sin()))).norm() < 1e-8);
    }

    #[test]
    fn dopri_tolerance_is_atol_plus_rtol_times_y() {
        // With |y| = 0.5 (to within 1e-9) a relative tolerance r acts as the absolute
        // tolerance 0.5 r: (atol a, rtol r) takes the steps of (atol a + 0.5 r, rtol 0).
        let run = |atol: f64, rtol: f64| {
            let mut f =
                |t: f64, _y: &SVector<f64, 1>| SVector::<f64, 1>::new(1e-9 * (5.0 * t).cos());
            DormandPrince {
                atol,
                rtol,
                h_initial: 0.1,
                h_max: 1.0,
                ..bounded()
            }
            .integrate(&mut f, 0.0, &SVector::<f64, 1>::new(0.5), 20.0)
            .unwrap()
        };
        let (ya, a) = run(1e-18, 1e-18);
        let (yb, b) = run(1.5e-18, 0.0);
        assert_eq!((a.accepted, a.rejected), (b.accepted, b.rejected));
        assert!((ya - yb).norm() < 1e-15);
        // ... and fewer steps than the relative tolerance alone (the scale is the sum).
        let (_, c) = run(0.0, 1e-18);
        assert!(c.accepted > a.accepted, "{c:?} vs {a:?}");
    }

    #[test]
    fn dopri_gives_up_with_the_reason() {
        let mut f = osc;
        let few = DormandPrince {
            max_steps: 3,
            ..bounded()
        };
        let e = few
            .integrate(&mut f, 0.0, &Vector2::new(1.0, 0.0), 10.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("Dormand–Prince: more than 3 steps"), "{e}");
        // ẏ = y² from y(0) = 1 blows up at t = 1: the step shrinks below h_min first.
        let mut blow = |_t: f64, y: &SVector<f64, 1>| y * y[0];
        let dp = bounded();
        let e = dp
            .integrate(&mut blow, 0.0, &SVector::<f64, 1>::new(1.0), 2.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("Dormand–Prince: step size underflow at t = 0.99"),
            "{e}"
        );
        // An empty or reversed interval names t1.
        let e = dp
            .integrate(&mut f, 1.0, &Vector2::new(1.0, 0.0), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("t1") && e.contains("a time > t0 = 1"), "{e}");
    }
}
