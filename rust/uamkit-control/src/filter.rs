//! The dirty derivative of the attitude reference (SPEC §5a, §9.8).

use crate::math::Vec3;

/// Dirty derivative `Φ̇_r = (Φ_r - z)/τ_d` with `z ← z + (1 - e^{-Δt/τ_d})(Φ_r - z)`,
/// `z(0) = Φ_r(0)`. The output uses the current `z`; the state advances after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirtyDerivative {
    tau: f64,
    z: Option<Vec3>,
}

impl DirtyDerivative {
    /// A filter with time constant `tau` (s).
    pub fn new(tau: f64) -> Self {
        DirtyDerivative { tau, z: None }
    }

    /// Forgets the state; the next update re-initialises `z` to its input.
    pub fn reset(&mut self) {
        self.z = None;
    }

    /// The filter state `z` (`None` before the first update), for snapshots.
    pub fn state(&self) -> Option<Vec3> {
        self.z
    }

    /// Restores a state returned by [`DirtyDerivative::state`].
    pub fn set_state(&mut self, z: Option<Vec3>) {
        self.z = z;
    }

    /// Feeds the input `x` (sampled every `dt` s) and returns the derivative estimate.
    pub fn update(&mut self, x: &Vec3, dt: f64) -> Vec3 {
        let z = *self.z.get_or_insert(*x);
        let rate = (x - z) / self.tau;
        let a = 1.0 - crate::math::exp(-dt / self.tau);
        self.z = Some(z + a * (x - z));
        rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_rate_converges() {
        // For a ramp x = c k dt the sampled filter settles at the lag e = c dt / a,
        // a = 1 - exp(-dt/tau), so the rate tends to c dt / (a tau) (≈ 1.10 c here).
        let mut f = DirtyDerivative::new(0.05);
        let dt = 0.01;
        let c = Vec3::new(0.3, -0.2, 0.1);
        let mut rate = Vec3::zeros();
        for k in 0..200 {
            rate = f.update(&(c * (k as f64 * dt)), dt);
        }
        let a = 1.0 - (-dt / 0.05_f64).exp();
        let want = c * dt / (a * 0.05);
        assert!((rate - want).norm() < 1e-9, "{rate:?} vs {want:?}");
        let mut g = DirtyDerivative::new(0.05);
        assert_eq!(g.update(&c, dt), Vec3::zeros());
    }
}
