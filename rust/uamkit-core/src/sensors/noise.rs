//! Noise and bias streams (SPEC §10): seeded Gaussian vectors and the inertial-sensor
//! model `y = x + b + n`, `n ~ N(0, σ²/Δt)` per axis, `b ← b + N(0, σ_b² Δt)`, then the
//! optional quantisation and saturation.

use crate::disturbance::{Normal, SplitMix64};
use crate::math::Vec3;

use super::spec::InertialSpec;

/// Mixed into the scenario seed so that the sensor streams never coincide with the
/// Dryden turbulence streams drawn from the same seed.
const SALT: u64 = 0x5E45_0125_D1A6_3C7B;

/// The master generator of a sensor set: hands out one independent seed per stream, in
/// a fixed order, so adding a stream at the end never changes the others.
#[derive(Debug, Clone)]
pub(crate) struct Seeds(SplitMix64);

impl Seeds {
    /// Seeds derived from the scenario's `sensors.seed`.
    pub(crate) fn new(seed: u64) -> Self {
        Seeds(SplitMix64::new(seed ^ SALT))
    }

    /// The seed of the next stream.
    pub(crate) fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
}

/// A stream of independent standard-normal 3-vectors.
#[derive(Debug, Clone)]
pub(crate) struct Gauss3(Normal);

impl Gauss3 {
    pub(crate) fn new(seed: u64) -> Self {
        Gauss3(Normal::new(seed))
    }

    /// `σ · N(0, I₃)`.
    pub(crate) fn scaled(&mut self, sigma: f64) -> Vec3 {
        let n = &mut self.0;
        Vec3::new(sigma * n.sample(), sigma * n.sample(), sigma * n.sample())
    }
}

/// A stream of uniform numbers in (0, 1].
#[derive(Debug, Clone)]
pub(crate) struct Uniform(SplitMix64);

impl Uniform {
    pub(crate) fn new(seed: u64) -> Self {
        Uniform(SplitMix64::new(seed))
    }

    pub(crate) fn sample(&mut self) -> f64 {
        self.0.uniform()
    }
}

/// One three-axis inertial sensor (gyro or accelerometer) sampled every `dt` s: white
/// noise of density `σ` (unit/√Hz, so `σ/√dt` per sample), a random-walk bias of
/// density `σ_b` (unit/√s, so `σ_b √dt` per sample) from `b₀`, then quantisation and
/// saturation. A zero `σ`, `σ_b` or `b` adds nothing (not even `+0.0`), so an ideal
/// sensor returns its input bit for bit.
#[derive(Debug, Clone)]
pub(crate) struct Inertial {
    noise: Gauss3,
    walk: Gauss3,
    /// Per-sample noise standard deviation `σ/√dt`.
    sd_noise: f64,
    /// Per-sample bias increment standard deviation `σ_b √dt`.
    sd_walk: f64,
    bias: Vec3,
    quantization: f64,
    saturation: f64,
}

impl Inertial {
    pub(crate) fn new(spec: &InertialSpec, dt: f64, seeds: &mut Seeds) -> Self {
        Inertial {
            noise: Gauss3::new(seeds.next()),
            walk: Gauss3::new(seeds.next()),
            sd_noise: spec.noise_density / dt.sqrt(),
            sd_walk: spec.bias_walk * dt.sqrt(),
            bias: Vec3::from(spec.bias0),
            quantization: spec.quantization,
            saturation: spec.saturation,
        }
    }

    /// The current bias (units of the sensor).
    pub(crate) fn bias(&self) -> Vec3 {
        self.bias
    }

    /// One sample of the true value `x`; advances the bias walk afterwards.
    pub(crate) fn sample(&mut self, x: &Vec3) -> Vec3 {
        let mut y = *x;
        if self.bias != Vec3::zeros() {
            y += self.bias;
        }
        if self.sd_noise > 0.0 {
            y += self.noise.scaled(self.sd_noise);
        }
        if self.sd_walk > 0.0 {
            self.bias += self.walk.scaled(self.sd_walk);
        }
        if self.quantization > 0.0 {
            let q = self.quantization;
            y = y.map(|c| (c / q).round() * q);
        }
        if self.saturation > 0.0 {
            let s = self.saturation;
            y = y.map(|c| c.clamp(-s, s));
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(bias0: [f64; 3], quantization: f64, saturation: f64) -> InertialSpec {
        InertialSpec {
            noise_density: 0.0,
            bias_walk: 0.0,
            bias0,
            quantization,
            saturation,
            latency: 0.0,
            jitter: 0,
        }
    }

    #[test]
    fn bias_then_quantisation_then_saturation_exactly() {
        // No noise: the output is the hand-computed chain clamp(round((x + b)/q) q, ±s).
        let mut s = Inertial::new(&spec([0.1, -0.2, 0.3], 0.25, 1.0), 1e-3, &mut Seeds::new(7));
        let got = s.sample(&Vec3::new(0.2, 0.3, 0.9));
        // 0.3 → 0.25, 0.1 → 0.0 (round(0.4) = 0), 1.2 → 1.25 → clamped to 1.0
        assert_eq!(got, Vec3::new(0.25, 0.0, 1.0));
        let got = s.sample(&Vec3::new(-3.0, -0.1, 0.0));
        // -2.9 → -3.0 → clamped -1.0; -0.3 → -0.25; 0.3 → 0.25
        assert_eq!(got, Vec3::new(-1.0, -0.25, 0.25));
        assert_eq!(s.bias(), Vec3::new(0.1, -0.2, 0.3)); // no walk: constant
    }

    #[test]
    fn zero_quantisation_and_saturation_leave_the_biased_value() {
        let mut s = Inertial::new(&spec([0.5, 0.0, -0.5], 0.0, 0.0), 1e-3, &mut Seeds::new(1));
        assert_eq!(
            s.sample(&Vec3::new(10.0, 1.0, 2.0)),
            Vec3::new(10.5, 1.0, 1.5)
        );
    }
}
