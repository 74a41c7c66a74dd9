//! Integrators, generic over a [`Dynamics`] trait (not tied to the plant): fixed-step
//! classical RK4 (allocation-free) and adaptive Dormand–Prince 5(4).

use nalgebra::SVector;

use crate::{Error, Result};

/// A first-order system `ẏ = f(t, y)` of dimension `N`.
///
/// `&mut self` lets an implementation cache work shared by stages at the same time
/// (the plant caches arm kinematics per time point).
pub trait Dynamics<const N: usize> {
    /// The derivative `f(t, y)`.
    fn rhs(&mut self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N>;
}

impl<const N: usize, F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>> Dynamics<N> for F {
    fn rhs(&mut self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N> {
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
pub fn rk4_step<const N: usize, D: Dynamics<N> + ?Sized>(
    sys: &mut D,
    t: f64,
    y: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = sys.rhs(t, y);
    let k2 = sys.rhs(t + 0.5 * h, &(y + k1 * (0.5 * h)));
    let k3 = sys.rhs(t + 0.5 * h, &(y + k2 * (0.5 * h)));
    let k4 = sys.rhs(t + h, &(y + k3 * h));
    y + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// One classical RK4 step from `(t0, y)` to `t1`: like [`rk4_step`] with `h = t1 - t0`,
/// but the last stage is evaluated exactly at `t1` (so consecutive steps share the time
/// point bit for bit, and events at `t1` are hit exactly).
#[inline]
pub fn rk4_step_to<const N: usize, D: Dynamics<N> + ?Sized>(
    sys: &mut D,
    t0: f64,
    t1: f64,
    y: &SVector<f64, N>,
) -> SVector<f64, N> {
    let h = t1 - t0;
    let k1 = sys.rhs(t0, y);
    let k2 = sys.rhs(t0 + 0.5 * h, &(y + k1 * (0.5 * h)));
    let k3 = sys.rhs(t0 + 0.5 * h, &(y + k2 * (0.5 * h)));
    let k4 = sys.rhs(t1, &(y + k3 * h));
    y + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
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
    use nalgebra::Vector2;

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
            ..Default::default()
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
}
