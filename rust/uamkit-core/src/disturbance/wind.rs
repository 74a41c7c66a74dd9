//! Wind (SPEC §4): a mean wind, Dryden turbulence (MIL-F-8785C, low altitude) and a
//! 1-cosine gust, all velocities in the world frame W (ENU, m/s), turned into a force on O
//! by the linear drag `F = c_d (v_wind(t) - V)` (N, W).
//!
//! **Turbulence axes.** The Dryden components are laid out along a fixed triad in W:
//! `u` along the horizontal direction of the mean wind (`+x` if the mean wind has no
//! horizontal part), `w` along `+z` (up; the standard's `w` is positive down in body
//! axes, which only flips a zero-mean sign), `v = ẑ × û`, lateral (to the left of `û`).
//!
//! **Generation.** The three components are produced once, at build time, on a fixed
//! grid `t_k = k·dt` covering `[0, duration + dt]`, by the exact discretisation of the
//! standard's shaping filters driven by continuous white noise, started from their
//! stationary distribution; the noise comes from this module's own SplitMix64 generator
//! and the Box–Muller transform (seeded: the same seed always gives the same series, on
//! every platform and dependency version). Between grid points the series is linearly
//! interpolated (continuous in `t`); before 0 and after the grid it is held.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::trajectory::{check_finite, check_finite3};
use crate::{Error, Result};

/// Feet per metre conversion: 1 ft = 0.3048 m exactly.
pub const FOOT: f64 = 0.3048;

/// Largest number of turbulence grid points per build (3 components each, 24 bytes).
pub const MAX_TURBULENCE_SAMPLES: usize = 10_000_000;

/// Wind, as data (TOML `[disturbance.wind]`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct WindConfig {
    /// Mean wind velocity, m/s (W).
    #[cfg_attr(feature = "serde", serde(default))]
    pub mean: [f64; 3],
    /// Linear drag coefficient `c_d`, N·s/m (`F = c_d (v_wind - V)`); default 0.3.
    #[cfg_attr(feature = "serde", serde(default = "WindConfig::default_drag"))]
    pub drag_coefficient: f64,
    /// Dryden turbulence (none by default).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub dryden: Option<DrydenConfig>,
    /// 1-cosine gust (none by default).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub gust: Option<GustConfig>,
}

impl Default for WindConfig {
    fn default() -> Self {
        WindConfig {
            mean: [0.0; 3],
            drag_coefficient: Self::default_drag(),
            dryden: None,
            gust: None,
        }
    }
}

impl WindConfig {
    /// SPEC §4 default drag coefficient, N·s/m.
    pub const DEFAULT_DRAG: f64 = 0.3;

    fn default_drag() -> f64 {
        Self::DEFAULT_DRAG
    }

    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        check_finite3(&format!("{field}.mean"), &self.mean)?;
        let cd = self.drag_coefficient;
        if !(cd.is_finite() && cd >= 0.0) {
            return Err(Error::invalid(
                format!("{field}.drag_coefficient"),
                cd,
                "a finite drag coefficient >= 0 N·s/m",
            ));
        }
        if let Some(d) = &self.dryden {
            d.validate(&format!("{field}.dryden"))?;
        }
        if let Some(g) = &self.gust {
            g.validate(&format!("{field}.gust"))?;
        }
        Ok(())
    }

    /// Builds the wind, generating the turbulence over `[0, duration]` s (validates first;
    /// `field` names this configuration in error messages).
    pub fn build_for(&self, field: &str, duration: f64) -> Result<Wind> {
        self.validate(field)?;
        self.build_validated(field, duration)
    }

    /// [`WindConfig::build_for`] of a configuration already validated.
    pub(crate) fn build_validated(&self, field: &str, duration: f64) -> Result<Wind> {
        let mean = Vec3::from(self.mean);
        let turbulence = match &self.dryden {
            Some(d) => Some(Turbulence::generate(
                d,
                &mean,
                duration,
                &format!("{field}.dryden"),
            )?),
            None => None,
        };
        Ok(Wind {
            mean,
            drag: self.drag_coefficient,
            turbulence,
            gust: self.gust,
        })
    }
}

/// Dryden turbulence parameters (MIL-F-8785C low-altitude model, TOML
/// `[disturbance.wind.dryden]`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DrydenConfig {
    /// Altitude `h` above ground, m; the low-altitude model's range 10–1000 ft
    /// (3.048–304.8 m).
    pub altitude: f64,
    /// Wind speed at 20 ft (6.096 m), `W20`, m/s (≥ 0); sets `σ_w = 0.1 W20`.
    pub w20: f64,
    /// Airspeed `V`, m/s (> 0): the frozen-field speed that turns the standard's spatial
    /// scales into time scales (`T = L/V`).
    pub airspeed: f64,
    /// Seed of the white-noise generator (0 ≤ seed ≤ 2⁶³ - 1, so it fits a TOML integer).
    #[cfg_attr(feature = "serde", serde(default))]
    pub seed: u64,
    /// Grid step of the generated series, s (default 0.001).
    #[cfg_attr(feature = "serde", serde(default = "DrydenConfig::default_dt"))]
    pub dt: f64,
}

/// Intensities and length scales of the Dryden model at one altitude (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrydenScales {
    /// `σ_u, σ_v, σ_w`, m/s.
    pub sigma: [f64; 3],
    /// `L_u, L_v, L_w`, m.
    pub length: [f64; 3],
}

impl DrydenConfig {
    /// Default grid step, s.
    pub const DEFAULT_DT: f64 = 0.001;

    #[cfg(feature = "serde")]
    fn default_dt() -> f64 {
        Self::DEFAULT_DT
    }

    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        let (lo, hi) = (10.0 * FOOT, 1000.0 * FOOT);
        if !(self.altitude.is_finite() && self.altitude >= lo && self.altitude <= hi) {
            return Err(Error::invalid(
                format!("{field}.altitude"),
                self.altitude,
                format!("an altitude in [{lo}, {hi}] m (10–1000 ft, MIL-F-8785C low altitude)"),
            ));
        }
        if !(self.w20.is_finite() && self.w20 >= 0.0) {
            return Err(Error::invalid(
                format!("{field}.w20"),
                self.w20,
                "a finite wind speed >= 0 m/s",
            ));
        }
        if !(self.airspeed.is_finite() && self.airspeed > 0.0) {
            return Err(Error::invalid(
                format!("{field}.airspeed"),
                self.airspeed,
                "a finite airspeed > 0 m/s",
            ));
        }
        if self.seed > i64::MAX as u64 {
            return Err(Error::invalid(
                format!("{field}.seed"),
                self.seed,
                format!("an integer in [0, {}]", i64::MAX),
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 1.0) {
            return Err(Error::invalid(
                format!("{field}.dt"),
                self.dt,
                "a grid step in (0, 1] s",
            ));
        }
        Ok(())
    }

    /// MIL-F-8785C low-altitude intensities and scales. With `h` in ft:
    /// `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2` (ft), `σ_w = 0.1 W20`,
    /// `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`; lengths are converted back to m
    /// (the σ relations are dimensionless ratios, so σ is in the unit of `W20`, m/s).
    pub fn scales(&self) -> DrydenScales {
        let h_ft = self.altitude / FOOT;
        let d = 0.177 + 0.000823 * h_ft;
        let l_uv = h_ft / d.powf(1.2) * FOOT;
        let sigma_w = 0.1 * self.w20;
        let sigma_uv = sigma_w / d.powf(0.4);
        DrydenScales {
            sigma: [sigma_uv, sigma_uv, sigma_w],
            length: [l_uv, l_uv, self.altitude],
        }
    }
}

/// A 1-cosine gust (TOML `[disturbance.wind.gust]`):
/// `v = A/2 (1 - cos(2π (t - t0)/duration))` for `t0 ≤ t ≤ t0 + duration`, zero otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GustConfig {
    /// Start time, s.
    pub t0: f64,
    /// Length of the gust, s (> 0).
    pub duration: f64,
    /// Peak gust velocity `A`, m/s (W), reached at `t0 + duration/2`.
    pub amplitude: [f64; 3],
}

impl GustConfig {
    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        check_finite(&format!("{field}.t0"), self.t0)?;
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(Error::invalid(
                format!("{field}.duration"),
                self.duration,
                "a finite duration > 0 s",
            ));
        }
        check_finite3(&format!("{field}.amplitude"), &self.amplitude)
    }

    /// Gust velocity at `t` (s), m/s (W).
    pub fn eval(&self, t: f64) -> Vec3 {
        let s = (t - self.t0) / self.duration;
        if (0.0..=1.0).contains(&s) {
            0.5 * (1.0 - (2.0 * std::f64::consts::PI * s).cos()) * Vec3::from(self.amplitude)
        } else {
            Vec3::zeros()
        }
    }
}

/// Evaluable wind, built by [`WindConfig::build_for`].
#[derive(Debug, Clone)]
pub struct Wind {
    mean: Vec3,
    drag: f64,
    turbulence: Option<Turbulence>,
    gust: Option<GustConfig>,
}

impl Wind {
    /// Wind velocity `v_wind(t)` = mean + turbulence + gust at `t` (s), m/s (W).
    pub fn velocity(&self, t: f64) -> Vec3 {
        let mut v = self.mean + self.turbulence(t);
        if let Some(g) = &self.gust {
            v += g.eval(t);
        }
        v
    }

    /// Dryden turbulence velocity at `t` (s), m/s (W); zero without turbulence.
    pub fn turbulence(&self, t: f64) -> Vec3 {
        self.turbulence
            .as_ref()
            .map_or_else(Vec3::zeros, |tb| tb.eval(t))
    }

    /// Drag force `c_d (v_wind(t) - velocity)`, N (W), for the vehicle velocity
    /// `velocity` (m/s, W).
    pub fn drag_force(&self, t: f64, velocity: &Vec3) -> Vec3 {
        self.drag * (self.velocity(t) - velocity)
    }
}

/// The generated turbulence series, W frame.
#[derive(Debug, Clone)]
struct Turbulence {
    dt: f64,
    samples: Vec<[f64; 3]>,
}

impl Turbulence {
    /// The number of grid points covering `[0, duration]` s with step `dt` s, one point
    /// beyond each end (`ceil(duration / dt) + 2`), or the error naming `{field}.dt` when
    /// that exceeds [`MAX_TURBULENCE_SAMPLES`].
    fn grid_len(duration: f64, dt: f64, field: &str) -> Result<usize> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::invalid("duration", duration, "a finite time > 0 s"));
        }
        let steps = (duration / dt).ceil();
        if steps + 2.0 > MAX_TURBULENCE_SAMPLES as f64 {
            return Err(Error::invalid(
                format!("{field}.dt"),
                dt,
                format!(
                    "a grid step giving at most {MAX_TURBULENCE_SAMPLES} points over \
                     duration = {duration} s"
                ),
            ));
        }
        Ok(steps as usize + 2)
    }

    fn generate(cfg: &DrydenConfig, mean: &Vec3, duration: f64, field: &str) -> Result<Self> {
        let n = Self::grid_len(duration, cfg.dt, field)?;
        let sc = cfg.scales();
        let v = cfg.airspeed;
        let mut seeds = SplitMix64::new(cfg.seed);
        let mut nu = Normal::new(seeds.next_u64());
        let mut nv = Normal::new(seeds.next_u64());
        let mut nw = Normal::new(seeds.next_u64());
        let mut fu = FirstOrder::new(sc.sigma[0], sc.length[0] / v, cfg.dt, &mut nu);
        let mut fv = SecondOrder::new(sc.sigma[1], sc.length[1] / v, cfg.dt, &mut nv);
        let mut fw = SecondOrder::new(sc.sigma[2], sc.length[2] / v, cfg.dt, &mut nw);
        let [eu, ev, ew] = axes(mean);
        let mut samples = Vec::with_capacity(n);
        for k in 0..n {
            if k > 0 {
                fu.step(&mut nu);
                fv.step(&mut nv);
                fw.step(&mut nw);
            }
            let x = fu.output() * eu + fv.output() * ev + fw.output() * ew;
            samples.push([x.x, x.y, x.z]);
        }
        Ok(Turbulence {
            dt: cfg.dt,
            samples,
        })
    }

    /// Linear interpolation on the grid; held before 0 and after the last point.
    fn eval(&self, t: f64) -> Vec3 {
        let last = self.samples.len() - 1;
        let x = t / self.dt;
        if x.is_nan() || x <= 0.0 {
            return Vec3::from(self.samples[0]);
        }
        if x >= last as f64 {
            return Vec3::from(self.samples[last]);
        }
        let k = x.floor() as usize;
        let f = x - k as f64;
        let (a, b) = (Vec3::from(self.samples[k]), Vec3::from(self.samples[k + 1]));
        a + f * (b - a)
    }
}

/// The turbulence triad `[û, v̂, ŵ]` in W for a mean wind (see the module docs).
fn axes(mean: &Vec3) -> [Vec3; 3] {
    let horiz = Vec3::new(mean.x, mean.y, 0.0);
    let eu = if horiz.norm() > 1e-12 {
        horiz.normalize()
    } else {
        Vec3::x()
    };
    let ew = Vec3::z();
    [eu, ew.cross(&eu), ew]
}

/// The Dryden `u` filter `σ √(2L/(πV)) / (1 + (L/V) s)`: a first-order Gauss–Markov
/// process with variance `σ²` and autocorrelation `exp(-V τ / L)`, discretised exactly:
/// `x ← a x + σ √(1 - a²) n`, `a = exp(-dt/T)`, `T = L/V`.
#[derive(Debug, Clone)]
struct FirstOrder {
    x: f64,
    a: f64,
    gain: f64,
}

impl FirstOrder {
    fn new(sigma: f64, t: f64, dt: f64, n: &mut Normal) -> Self {
        let a = (-dt / t).exp();
        FirstOrder {
            x: sigma * n.sample(),
            a,
            gain: sigma * (-(-2.0 * dt / t).exp_m1()).sqrt(),
        }
    }

    fn step(&mut self, n: &mut Normal) {
        self.x = self.a * self.x + self.gain * n.sample();
    }

    fn output(&self) -> f64 {
        self.x
    }
}

/// The Dryden `v`/`w` filter `σ √(L/(πV)) (1 + √3 (L/V) s) / (1 + (L/V) s)²`, variance
/// `σ²`, autocorrelation `σ² e^{-ξ}(1 - ξ/2)`, `ξ = Vτ/L`.
///
/// Realisation: with `p = V/L = 1/T`, `G(s) = (p² + √3 p s)/(s + p)²` in controllable
/// canonical form `ẋ = A x + B √q η`, `y = C x`, `A = [[0, 1], [-p², -2p]]`, `B = [0, 1]ᵀ`,
/// `C = [p², √3 p]`, and white noise `η` of intensity `q = σ² T` (so that `Var y = q p = σ²`).
/// Exact discretisation: `Φ = e^{A dt} = e^{-p dt}(I + N dt)`, `N = A + pI` (nilpotent);
/// process-noise covariance `Q = q ∫₀^dt e^{Aτ} B Bᵀ e^{Aᵀτ} dτ` with
/// `e^{Aτ} B = e^{-pτ} [τ, 1 - pτ]ᵀ`, integrated by composite Simpson (the integrand is
/// smooth), sampled through its Cholesky factor. Start: the stationary covariance
/// `P = diag(q/(4p³), q/(4p))`.
#[derive(Debug, Clone)]
struct SecondOrder {
    x: [f64; 2],
    phi: [[f64; 2]; 2],
    chol: [[f64; 2]; 2],
    c: [f64; 2],
}

impl SecondOrder {
    fn new(sigma: f64, t: f64, dt: f64, n: &mut Normal) -> Self {
        let p = 1.0 / t;
        let q = sigma * sigma * t;
        let e = (-p * dt).exp();
        let phi = [
            [e * (1.0 + p * dt), e * dt],
            [-e * p * p * dt, e * (1.0 - p * dt)],
        ];
        let qm = Self::noise_covariance(p, q, dt);
        let l11 = qm[0][0].sqrt();
        let l21 = if l11 > 0.0 { qm[1][0] / l11 } else { 0.0 };
        let l22 = (qm[1][1] - l21 * l21).max(0.0).sqrt();
        let x = [
            (q / (4.0 * p * p * p)).sqrt() * n.sample(),
            (q / (4.0 * p)).sqrt() * n.sample(),
        ];
        SecondOrder {
            x,
            phi,
            chol: [[l11, 0.0], [l21, l22]],
            c: [p * p, 3f64.sqrt() * p],
        }
    }

    /// `Q = q ∫₀^dt e^{-2pτ} g gᵀ dτ`, `g = [τ, 1 - pτ]`, composite Simpson.
    fn noise_covariance(p: f64, q: f64, dt: f64) -> [[f64; 2]; 2] {
        const N: usize = 128;
        let h = dt / N as f64;
        let mut acc = [0.0; 3];
        for i in 0..=N {
            let tau = i as f64 * h;
            let w = if i == 0 || i == N {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let e = (-2.0 * p * tau).exp() * w;
            let g = [tau, 1.0 - p * tau];
            acc[0] += e * g[0] * g[0];
            acc[1] += e * g[0] * g[1];
            acc[2] += e * g[1] * g[1];
        }
        let s = q * h / 3.0;
        [[s * acc[0], s * acc[1]], [s * acc[1], s * acc[2]]]
    }

    fn step(&mut self, n: &mut Normal) {
        let (n1, n2) = (n.sample(), n.sample());
        let [x1, x2] = self.x;
        let (f, l) = (&self.phi, &self.chol);
        self.x = [
            f[0][0] * x1 + f[0][1] * x2 + l[0][0] * n1,
            f[1][0] * x1 + f[1][1] * x2 + l[1][0] * n1 + l[1][1] * n2,
        ];
    }

    fn output(&self) -> f64 {
        self.c[0] * self.x[0] + self.c[1] * self.x[1]
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): the crate's own generator, so seeded series
/// never change with a dependency version.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1] (53 random bits).
    pub(crate) fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }
}

/// Standard normal samples by the Box–Muller transform (pairs; the second is kept).
#[derive(Debug, Clone)]
pub(crate) struct Normal {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Normal {
    pub(crate) fn new(seed: u64) -> Self {
        Normal {
            rng: SplitMix64::new(seed),
            spare: None,
        }
    }

    pub(crate) fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = (-2.0 * self.rng.uniform().ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * self.rng.uniform()).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dryden(seed: u64) -> DrydenConfig {
        DrydenConfig {
            altitude: 5.0,
            w20: 10.0,
            airspeed: 20.0,
            seed,
            dt: 0.01,
        }
    }

    fn turbulence(cfg: &DrydenConfig, mean: [f64; 3], duration: f64) -> Turbulence {
        Turbulence::generate(cfg, &Vec3::from(mean), duration, "w").unwrap()
    }

    fn column(tb: &Turbulence, axis: usize) -> Vec<f64> {
        tb.samples.iter().map(|s| s[axis]).collect()
    }

    /// Sample standard deviation and normalised autocorrelation at `lag` samples.
    fn stats(x: &[f64], lag: usize) -> (f64, f64) {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
        let cov = x
            .iter()
            .zip(&x[lag..])
            .map(|(a, b)| (a - m) * (b - m))
            .sum::<f64>()
            / (x.len() - lag) as f64;
        (var.sqrt(), cov / var)
    }

    #[test]
    fn splitmix_and_normals_are_the_reference_ones() {
        // Published SplitMix64 outputs for seed 0.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
        let mut n = Normal::new(7);
        let xs: Vec<f64> = (0..200_000).map(|_| n.sample()).collect();
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / xs.len() as f64;
        assert!(
            m.abs() < 0.01 && (v - 1.0).abs() < 0.01,
            "mean {m}, var {v}"
        );
        let mut u = SplitMix64::new(3);
        assert!((0..10_000)
            .map(|_| u.uniform())
            .all(|x| x > 0.0 && x <= 1.0));
    }

    #[test]
    fn scales_follow_mil_f_8785c() {
        // h = 100 ft: L_u = 100 / 0.2593^1.2 ft = 505.17 ft = 153.976 m, σ_u/σ_w = 1.71585.
        let d = DrydenConfig {
            altitude: 30.48,
            w20: 5.0,
            airspeed: 10.0,
            seed: 0,
            dt: 0.001,
        }
        .scales();
        assert!((d.length[0] - 153.975_613_279).abs() < 1e-6, "{d:?}");
        assert_eq!(d.length[0], d.length[1]);
        assert!((d.length[2] - 30.48).abs() < 1e-12);
        assert!((d.sigma[2] - 0.5).abs() < 1e-15);
        assert!((d.sigma[0] - 0.5 * 1.715_848_712_971).abs() < 1e-9, "{d:?}");
        assert_eq!(d.sigma[0], d.sigma[1]);
    }

    #[test]
    fn same_seed_same_series_other_seed_other_series() {
        let a = turbulence(&dryden(42), [3.0, 1.0, 0.0], 20.0);
        let b = turbulence(&dryden(42), [3.0, 1.0, 0.0], 20.0);
        assert_eq!(a.samples, b.samples);
        let c = turbulence(&dryden(43), [3.0, 1.0, 0.0], 20.0);
        let differ = a
            .samples
            .iter()
            .zip(&c.samples)
            .filter(|(x, y)| x != y)
            .count();
        assert_eq!(differ, a.samples.len());
        // A longer horizon extends the series without changing its start.
        let long = turbulence(&dryden(42), [3.0, 1.0, 0.0], 40.0);
        assert_eq!(&long.samples[..a.samples.len()], &a.samples[..]);
        assert_eq!(a.samples.len(), 2002);
    }

    #[test]
    fn u_has_the_standard_deviation_and_correlation_of_the_standard() {
        // Mean wind along +x: u is the x component.
        for seed in [1, 2, 3] {
            let cfg = dryden(seed);
            let sc = cfg.scales();
            let tb = turbulence(&cfg, [5.0, 0.0, 0.0], 4000.0);
            let t_u = sc.length[0] / cfg.airspeed;
            let lag = (t_u / cfg.dt).round() as usize;
            let (sd, rho) = stats(&column(&tb, 0), lag);
            let want = (-cfg.airspeed * lag as f64 * cfg.dt / sc.length[0]).exp();
            assert!(
                (sd / sc.sigma[0] - 1.0).abs() < 0.1,
                "seed {seed}: σ_u {sd} vs {}",
                sc.sigma[0]
            );
            assert!(
                (rho - want).abs() < 0.05,
                "seed {seed}: ρ_u {rho} vs {want}"
            );
            // Half a time constant: exp(-1/2).
            let (_, rho2) = stats(&column(&tb, 0), lag / 2);
            assert!((rho2 - (-0.5f64).exp()).abs() < 0.05, "seed {seed}: {rho2}");
        }
    }

    #[test]
    fn v_and_w_have_the_dryden_second_order_statistics() {
        let cfg = dryden(11);
        let sc = cfg.scales();
        let tb = turbulence(&cfg, [5.0, 0.0, 0.0], 4000.0);
        // v is lateral (+y for a wind along +x), w vertical.
        for (axis, comp) in [(1, 1), (2, 2)] {
            let t_c = sc.length[comp] / cfg.airspeed;
            let x = column(&tb, axis);
            let lag = (t_c / cfg.dt).round() as usize;
            let (sd, rho) = stats(&x, lag);
            let xi = cfg.airspeed * lag as f64 * cfg.dt / sc.length[comp];
            let want = (-xi).exp() * (1.0 - xi / 2.0);
            assert!(
                (sd / sc.sigma[comp] - 1.0).abs() < 0.1,
                "axis {axis}: σ {sd}"
            );
            assert!((rho - want).abs() < 0.05, "axis {axis}: ρ {rho} vs {want}");
            // Zero crossing of the correlation at ξ = 2.
            let (_, rho0) = stats(&x, 2 * lag);
            assert!(rho0.abs() < 0.05, "axis {axis}: ρ(2T) = {rho0}");
        }
    }

    #[test]
    fn discrete_noise_keeps_the_stationary_covariance() {
        // Q = P - Φ P Φᵀ for the stationary P (checked where p dt is not tiny).
        let (sigma, t, dt) = (1.3, 0.4, 0.2);
        let mut n = Normal::new(0);
        let f = SecondOrder::new(sigma, t, dt, &mut n);
        let p = 1.0 / t;
        let q = sigma * sigma * t;
        let pm = [q / (4.0 * p * p * p), q / (4.0 * p)];
        let phi = f.phi;
        let l = f.chol;
        let qm = [
            [l[0][0] * l[0][0], l[0][0] * l[1][0]],
            [l[0][0] * l[1][0], l[1][0] * l[1][0] + l[1][1] * l[1][1]],
        ];
        for i in 0..2 {
            for j in 0..2 {
                let fpf = phi[i][0] * pm[0] * phi[j][0] + phi[i][1] * pm[1] * phi[j][1];
                let want = if i == j { pm[i] } else { 0.0 } - fpf;
                assert!((qm[i][j] - want).abs() < 1e-9 * pm[i].max(pm[j]), "{i}{j}");
            }
        }
        // Output variance of the stationary state is σ².
        let var = f.c[0] * f.c[0] * pm[0] + f.c[1] * f.c[1] * pm[1];
        assert!((var - sigma * sigma).abs() < 1e-12);
    }

    #[test]
    fn axes_follow_the_mean_wind() {
        // Same seed: the (u, v, w) sequences are identical, only the triad turns.
        let x = turbulence(&dryden(5), [4.0, 0.0, 1.0], 5.0);
        let y = turbulence(&dryden(5), [0.0, 2.0, 0.0], 5.0);
        let zero = turbulence(&dryden(5), [0.0, 0.0, 3.0], 5.0);
        let diag = turbulence(&dryden(5), [1.0, 1.0, 0.0], 5.0);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        for k in (0..x.samples.len()).step_by(97) {
            let [u, v, w] = x.samples[k];
            assert_eq!(zero.samples[k], [u, v, w]);
            let [a, b, c] = y.samples[k];
            assert!((a + v).abs() < 1e-15 && (b - u).abs() < 1e-15 && c == w);
            let d = diag.samples[k];
            let want = [r * (u - v), r * (u + v), w];
            for i in 0..3 {
                assert!((d[i] - want[i]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn interpolation_is_linear_and_held_outside() {
        let cfg = dryden(9);
        let tb = turbulence(&cfg, [0.0; 3], 1.0);
        let (a, b) = (Vec3::from(tb.samples[10]), Vec3::from(tb.samples[11]));
        assert_eq!(tb.eval(0.1), a);
        assert!((tb.eval(0.1025) - (0.75 * a + 0.25 * b)).norm() < 1e-12);
        assert_eq!(tb.eval(-1.0), Vec3::from(tb.samples[0]));
        assert_eq!(tb.eval(f64::NAN), Vec3::from(tb.samples[0]));
        let last = Vec3::from(*tb.samples.last().unwrap());
        assert_eq!(tb.eval(1e9), last);
        // The grid covers [0, duration + dt].
        assert!(tb.samples.len() as f64 * cfg.dt > 1.0 + cfg.dt);
    }

    #[test]
    fn gust_shape_is_one_minus_cosine() {
        let g = GustConfig {
            t0: 2.0,
            duration: 4.0,
            amplitude: [3.0, -1.0, 0.5],
        };
        let amp = Vec3::new(3.0, -1.0, 0.5);
        assert_eq!(g.eval(1.999), Vec3::zeros());
        assert_eq!(g.eval(2.0), Vec3::zeros());
        assert!((g.eval(4.0) - amp).norm() < 1e-15);
        assert!((g.eval(3.0) - 0.5 * amp).norm() < 1e-15);
        assert!((g.eval(5.0) - 0.5 * amp).norm() < 1e-15);
        let t = 2.7;
        let want = 0.5 * (1.0 - (2.0 * std::f64::consts::PI * 0.7 / 4.0).cos()) * amp;
        assert!((g.eval(t) - want).norm() < 1e-15);
        assert!(g.eval(6.0).norm() < 1e-15);
        assert_eq!(g.eval(6.001), Vec3::zeros());
    }

    #[test]
    fn drag_force_is_exact() {
        let w = WindConfig {
            mean: [2.0, -1.0, 0.0],
            drag_coefficient: 0.4,
            dryden: None,
            gust: Some(GustConfig {
                t0: 1.0,
                duration: 2.0,
                amplitude: [0.0, 0.0, 1.0],
            }),
        }
        .build_for("wind", 10.0)
        .unwrap();
        let vel = Vec3::new(0.5, 0.5, 0.2);
        // Before the gust: 0.4 ((2, -1, 0) - (0.5, 0.5, 0.2)) = (0.6, -0.6, -0.08).
        assert!((w.drag_force(0.5, &vel) - Vec3::new(0.6, -0.6, -0.08)).norm() < 1e-15);
        // At the gust peak v_wind.z = 1: 0.4 (1 - 0.2) = 0.32.
        assert!((w.drag_force(2.0, &vel) - Vec3::new(0.6, -0.6, 0.32)).norm() < 1e-15);
        // A vehicle moving with the air feels nothing.
        assert_eq!(w.drag_force(0.5, &Vec3::new(2.0, -1.0, 0.0)), Vec3::zeros());
    }

    #[test]
    fn validation_names_the_field() {
        let bad = |d: DrydenConfig| match d.validate("disturbance.wind.dryden") {
            Err(Error::Invalid { field, value, .. }) => (field, value),
            other => panic!("expected invalid, got {other:?}"),
        };
        let ok = dryden(0);
        assert!(ok.validate("d").is_ok());
        assert_eq!(
            bad(DrydenConfig {
                altitude: 2.0,
                ..ok
            }),
            ("disturbance.wind.dryden.altitude".into(), "2".into())
        );
        assert_eq!(
            bad(DrydenConfig {
                altitude: 400.0,
                ..ok
            })
            .0,
            "disturbance.wind.dryden.altitude"
        );
        assert_eq!(
            bad(DrydenConfig {
                airspeed: 0.0,
                ..ok
            }),
            ("disturbance.wind.dryden.airspeed".into(), "0".into())
        );
        assert_eq!(
            bad(DrydenConfig { w20: -1.0, ..ok }).0,
            "disturbance.wind.dryden.w20"
        );
        assert_eq!(
            bad(DrydenConfig { dt: f64::NAN, ..ok }),
            ("disturbance.wind.dryden.dt".into(), "NaN".into())
        );
        assert_eq!(
            bad(DrydenConfig {
                seed: u64::MAX,
                ..ok
            })
            .0,
            "disturbance.wind.dryden.seed"
        );
        let w = WindConfig {
            drag_coefficient: -0.1,
            ..Default::default()
        };
        let e = w.validate("disturbance.wind").unwrap_err().to_string();
        assert!(
            e.contains("disturbance.wind.drag_coefficient") && e.contains("-0.1"),
            "{e}"
        );
        let w = WindConfig {
            gust: Some(GustConfig {
                t0: 0.0,
                duration: 0.0,
                amplitude: [1.0; 3],
            }),
            ..Default::default()
        };
        let e = w.validate("disturbance.wind").unwrap_err().to_string();
        assert!(e.contains("disturbance.wind.gust.duration"), "{e}");
        // Too fine a grid for the horizon.
        let w = WindConfig {
            dryden: Some(DrydenConfig { dt: 1e-6, ..ok }),
            ..Default::default()
        };
        let e = w
            .build_for("disturbance.wind", 100.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("disturbance.wind.dryden.dt"), "{e}");
    }

    #[test]
    fn validation_limits_are_exact() {
        let ok = dryden(0);
        let valid = |d: DrydenConfig| d.validate("d").is_ok();
        let (lo, hi) = (10.0 * FOOT, 1000.0 * FOOT);
        assert!(valid(DrydenConfig { altitude: lo, ..ok }));
        assert!(valid(DrydenConfig { altitude: hi, ..ok }));
        for altitude in [lo.next_down(), hi.next_up(), f64::INFINITY, f64::NAN] {
            assert!(!valid(DrydenConfig { altitude, ..ok }), "{altitude}");
        }
        assert_eq!(
            DrydenConfig {
                altitude: 2.0,
                ..ok
            }
            .validate("w.dryden")
            .unwrap_err()
            .to_string(),
            "invalid value for `w.dryden.altitude`: 2 (expected an altitude in \
             [3.048, 304.8] m (10–1000 ft, MIL-F-8785C low altitude))"
        );
        assert!(valid(DrydenConfig { w20: 0.0, ..ok }));
        for w20 in [-1e-300, f64::INFINITY, f64::NAN] {
            assert!(!valid(DrydenConfig { w20, ..ok }), "{w20}");
        }
        assert!(valid(DrydenConfig {
            airspeed: f64::MIN_POSITIVE,
            ..ok
        }));
        for airspeed in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert!(!valid(DrydenConfig { airspeed, ..ok }), "{airspeed}");
        }
        let max = i64::MAX as u64;
        assert!(valid(DrydenConfig { seed: max, ..ok }));
        assert_eq!(
            DrydenConfig {
                seed: max + 1,
                ..ok
            }
            .validate("w.dryden")
            .unwrap_err()
            .to_string(),
            "invalid value for `w.dryden.seed`: 9223372036854775808 (expected an integer \
             in [0, 9223372036854775807])"
        );
        assert!(valid(DrydenConfig { dt: 1.0, ..ok }));
        assert!(valid(DrydenConfig {
            dt: f64::MIN_POSITIVE,
            ..ok
        }));
        for dt in [0.0, -0.5, 1.0f64.next_up(), 2.0, f64::INFINITY] {
            assert!(!valid(DrydenConfig { dt, ..ok }), "{dt}");
        }
        // Wind: drag coefficient >= 0 and finite.
        let drag = |c: f64| {
            WindConfig {
                drag_coefficient: c,
                ..Default::default()
            }
            .validate("w")
        };
        assert!(drag(0.0).is_ok());
        for c in [f64::INFINITY, f64::NAN, -1e-300] {
            assert!(drag(c).is_err(), "{c}");
        }
        // Gust: finite start, finite duration > 0, finite amplitude.
        let gust = |t0: f64, duration: f64, amplitude: [f64; 3]| {
            GustConfig {
                t0,
                duration,
                amplitude,
            }
            .validate("w.gust")
        };
        assert!(gust(-5.0, f64::MIN_POSITIVE, [1.0; 3]).is_ok());
        let named = |r: Result<()>| match r {
            Err(Error::Invalid { field, .. }) => field,
            other => panic!("expected invalid, got {other:?}"),
        };
        assert_eq!(named(gust(0.0, f64::INFINITY, [1.0; 3])), "w.gust.duration");
        assert_eq!(named(gust(0.0, -1.0, [1.0; 3])), "w.gust.duration");
        assert_eq!(named(gust(f64::NAN, 1.0, [1.0; 3])), "w.gust.t0");
        assert_eq!(
            named(gust(0.0, 1.0, [1.0, 1.0, f64::NAN])),
            "w.gust.amplitude[2]"
        );
        // The wind checks its gust and its turbulence.
        let w = WindConfig {
            gust: Some(GustConfig {
                t0: f64::INFINITY,
                duration: 1.0,
                amplitude: [0.0; 3],
            }),
            ..Default::default()
        };
        assert_eq!(named(w.validate("w")), "w.gust.t0");
        let w = WindConfig {
            dryden: Some(DrydenConfig { w20: -1.0, ..ok }),
            ..Default::default()
        };
        assert_eq!(named(w.validate("w")), "w.dryden.w20");
    }

    #[test]
    fn generation_needs_a_positive_duration_and_a_bounded_grid() {
        let cfg = DrydenConfig {
            dt: 1.0,
            ..dryden(1)
        };
        let mean = Vec3::new(1.0, 0.0, 0.0);
        for (duration, value) in [
            (0.0, "0"),
            (-1.0, "-1"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
        ] {
            match Turbulence::generate(&cfg, &mean, duration, "w.dryden") {
                Err(Error::Invalid {
                    field, value: v, ..
                }) => {
                    assert_eq!((field.as_str(), v.as_str()), ("duration", value));
                }
                other => panic!("duration {duration}: {other:?}"),
            }
        }
        // One step beyond the largest grid (MAX + 1 points).
        let over = (MAX_TURBULENCE_SAMPLES - 1) as f64;
        match Turbulence::generate(&cfg, &mean, over, "w.dryden") {
            Err(Error::Invalid { field, value, .. }) => {
                assert_eq!((field.as_str(), value.as_str()), ("w.dryden.dt", "1"));
            }
            other => panic!("{other:?}"),
        }
        // The smallest durations: two grid points (0 and dt) plus the one after.
        let tb = Turbulence::generate(&cfg, &mean, 1e-9, "w.dryden").unwrap();
        assert_eq!(tb.samples.len(), 3);
        let tb = Turbulence::generate(&cfg, &mean, 1.0, "w.dryden").unwrap();
        assert_eq!(tb.samples.len(), 3);
        let tb = Turbulence::generate(&cfg, &mean, 1.5, "w.dryden").unwrap();
        assert_eq!(tb.samples.len(), 4);
    }

    /// The grid cap at and beyond its limit, without generating the series: with dt = 1 s
    /// a duration of MAX − 2 s gives exactly MAX points (accepted), one more second gives
    /// MAX + 1 (refused, naming `{field}.dt`, its value and the limit); a duration just
    /// above a whole number of steps adds one point (ceil).
    #[test]
    fn grid_len_at_and_beyond_the_cap() {
        let max = MAX_TURBULENCE_SAMPLES;
        let at = (max - 2) as f64;
        assert_eq!(Turbulence::grid_len(at, 1.0, "w.dryden").unwrap(), max);
        assert_eq!(Turbulence::grid_len(at - 1.0, 1.0, "w").unwrap(), max - 1);
        assert_eq!(Turbulence::grid_len(at * 2.0, 2.0, "w").unwrap(), max);
        match Turbulence::grid_len(at + 1.0, 1.0, "w.dryden") {
            Err(e @ Error::Invalid { .. }) => assert_eq!(
                e.to_string(),
                format!(
                    "invalid value for `w.dryden.dt`: 1 (expected a grid step giving at \
                     most {max} points over duration = {} s)",
                    at + 1.0
                )
            ),
            other => panic!("{other:?}"),
        }
        assert_eq!(Turbulence::grid_len(10.0, 4.0, "w").unwrap(), 5);
        assert_eq!(Turbulence::grid_len(8.0, 4.0, "w").unwrap(), 4);
        assert_eq!(Turbulence::grid_len(8.5, 4.0, "w").unwrap(), 5);
    }

    /// The series is the three filters' outputs laid out on the documented triad: `u`
    /// along the horizontal mean wind, `v = ẑ × û`, `w = ẑ`, each filter driven by its own
    /// normal stream (seeded in the order u, v, w from the configuration's seed), the first
    /// sample being the filters' stationary start.
    #[test]
    fn generation_lays_the_filters_on_the_triad() {
        let cfg = dryden(77);
        let sc = cfg.scales();
        // Mean wind (3, 4, 2): û = (0.6, 0.8, 0), v̂ = (-0.8, 0.6, 0).
        let tb = turbulence(&cfg, [3.0, 4.0, 2.0], 3.0);
        let mut seeds = SplitMix64::new(77);
        let mut nu = Normal::new(seeds.next_u64());
        let mut nv = Normal::new(seeds.next_u64());
        let mut nw = Normal::new(seeds.next_u64());
        let t = |i: usize| sc.length[i] / cfg.airspeed;
        let mut fu = FirstOrder::new(sc.sigma[0], t(0), cfg.dt, &mut nu);
        let mut fv = SecondOrder::new(sc.sigma[1], t(1), cfg.dt, &mut nv);
        let mut fw = SecondOrder::new(sc.sigma[2], t(2), cfg.dt, &mut nw);
        assert_eq!(tb.samples.len(), 302);
        for (k, s) in tb.samples.iter().enumerate() {
            if k > 0 {
                fu.step(&mut nu);
                fv.step(&mut nv);
                fw.step(&mut nw);
            }
            let (u, v, w) = (fu.output(), fv.output(), fw.output());
            let want = [0.6 * u - 0.8 * v, 0.8 * u + 0.6 * v, w];
            for i in 0..3 {
                assert!(
                    (s[i] - want[i]).abs() < 1e-14,
                    "k={k}, axis {i}: {s:?} vs {want:?}"
                );
            }
        }
        // A vertical-only mean wind has no horizontal direction: û = +x.
        assert_eq!(
            axes(&Vec3::new(0.0, 0.0, -3.0)),
            [Vec3::x(), Vec3::y(), Vec3::z()]
        );
        // Horizontal speeds up to 1e-12 m/s count as none; above it they set û.
        assert_eq!(axes(&Vec3::new(0.0, 1e-12, 0.0))[0], Vec3::x());
        assert_eq!(axes(&Vec3::new(0.0, 2e-12, 0.0))[0], Vec3::y());
        assert_eq!(axes(&Vec3::new(0.0, -2e-12, 5.0))[1], Vec3::x());
    }

    /// The `u` filter is the exact first-order discretisation of the module docs:
    /// `x_0 = σ n_0`, `x_k = a x_{k-1} + σ √(1 - a²) n_k`, `a = exp(-dt/T)`.
    #[test]
    fn first_order_is_the_exact_gauss_markov_recursion() {
        let (sigma, t, dt) = (1.7, 0.8, 0.05);
        let mut n = Normal::new(99);
        let mut draws = Normal::new(99);
        let mut f = FirstOrder::new(sigma, t, dt, &mut n);
        let a = (-dt / t).exp();
        let mut x = sigma * draws.sample();
        assert_eq!(f.output(), x);
        for k in 1..200 {
            f.step(&mut n);
            x = a * x + sigma * (1.0 - a * a).sqrt() * draws.sample();
            assert!(
                (f.output() - x).abs() < 1e-12,
                "k={k}: {} vs {x}",
                f.output()
            );
        }
        // Without noise it decays by a per step: that is the pole -1/T.
        let mut quiet = FirstOrder {
            x: 2.0,
            a: f.a,
            gain: 0.0,
        };
        quiet.step(&mut n);
        assert!((quiet.output() - 2.0 * (-dt / t).exp()).abs() < 1e-15);
    }

    /// The `v`/`w` filter: `Φ = e^{A dt}` (checked against the power series of the
    /// matrix exponential), the state advanced by `x ← Φ x + L η` with the Cholesky factor
    /// of `Q` and two fresh normals per step, the output `y = C x`, `C = [p², √3 p]`, and
    /// the DC gain of `G(s) = (p² + √3 p s)/(s + p)²` equal to 1 (a constant state input
    /// `B u` settles at `y = u`).
    #[test]
    fn second_order_is_the_documented_realisation() {
        let (sigma, t, dt) = (0.9, 0.3, 0.07);
        let p = 1.0 / t;
        let mut n = Normal::new(5);
        let mut draws = Normal::new(5);
        let mut f = SecondOrder::new(sigma, t, dt, &mut n);
        // e^{A dt} by its power series.
        let a = [[0.0, dt], [-p * p * dt, -2.0 * p * dt]];
        let mut term = [[1.0, 0.0], [0.0, 1.0]];
        let mut exp = term;
        for k in 1..40 {
            let mut next = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    next[i][j] = (term[i][0] * a[0][j] + term[i][1] * a[1][j]) / k as f64;
                }
            }
            term = next;
            for i in 0..2 {
                for j in 0..2 {
                    exp[i][j] += term[i][j];
                }
            }
        }
        for i in 0..2 {
            for j in 0..2 {
                assert!((f.phi[i][j] - exp[i][j]).abs() < 1e-14, "Φ[{i}][{j}]");
            }
        }
        assert!((f.c[0] - p * p).abs() < 1e-12 && (f.c[1] - 3f64.sqrt() * p).abs() < 1e-12);
        // Stationary start: x_0 = (√(q/4p³) n_0, √(q/4p) n_1), q = σ² T.
        let q = sigma * sigma * t;
        let mut x = [
            (q / (4.0 * p * p * p)).sqrt() * draws.sample(),
            (q / (4.0 * p)).sqrt() * draws.sample(),
        ];
        assert_eq!(f.x, x);
        let (phi, l) = (f.phi, f.chol);
        for k in 1..100 {
            f.step(&mut n);
            let (e1, e2) = (draws.sample(), draws.sample());
            x = [
                phi[0][0] * x[0] + phi[0][1] * x[1] + l[0][0] * e1,
                phi[1][0] * x[0] + phi[1][1] * x[1] + l[1][0] * e1 + l[1][1] * e2,
            ];
            for i in 0..2 {
                assert!((f.x[i] - x[i]).abs() < 1e-12, "k={k}, x{i}");
            }
            let y = p * p * x[0] + 3f64.sqrt() * p * x[1];
            assert!(
                (f.output() - y).abs() < 1e-12,
                "k={k}: {} vs {y}",
                f.output()
            );
        }
        // DC gain: with B u held, the state settles at x = -A⁻¹ B u = (u/p², 0).
        let still = SecondOrder {
            x: [0.25 / (p * p), 0.0],
            ..f.clone()
        };
        assert!((still.output() - 0.25).abs() < 1e-15);
    }

    #[test]
    fn uniform_carries_53_bits_and_normals_come_in_box_muller_pairs() {
        let two53 = (1u64 << 53) as f64;
        let (mut u, mut bits) = (SplitMix64::new(2024), SplitMix64::new(2024));
        for _ in 0..1000 {
            let x = u.uniform();
            // x = (k + 1) / 2⁵³ with k the top 53 bits of the next output.
            assert_eq!(x * two53, (bits.next_u64() >> 11) as f64 + 1.0);
        }
        let mut n = Normal::new(31);
        let mut r = SplitMix64::new(31);
        for _ in 0..500 {
            let (z1, z2) = (n.sample(), n.sample());
            let (u1, u2) = (r.uniform(), r.uniform());
            let rad = (-2.0 * u1.ln()).sqrt();
            let ang = 2.0 * std::f64::consts::PI * u2;
            assert!((z1 - rad * ang.cos()).abs() < 1e-15, "{z1}");
            assert!((z2 - rad * ang.sin()).abs() < 1e-15, "{z2}");
        }
    }

    #[test]
    fn velocity_is_mean_plus_turbulence_plus_gust() {
        let gust = GustConfig {
            t0: 1.0,
            duration: 2.0,
            amplitude: [0.0, 2.0, 0.0],
        };
        let w = WindConfig {
            mean: [4.0, -1.0, 0.5],
            drag_coefficient: 0.2,
            dryden: Some(dryden(8)),
            gust: Some(gust),
        }
        .build_for("w", 5.0)
        .unwrap();
        let direct = turbulence(&dryden(8), [4.0, -1.0, 0.5], 5.0);
        let mean = Vec3::new(4.0, -1.0, 0.5);
        for &t in &[0.0, 0.5, 1.7, 2.0, 3.33, 4.0] {
            let turb = w.turbulence(t);
            assert_eq!(turb, direct.eval(t), "t={t}");
            assert!(turb.norm() > 0.0);
            let want = mean + turb + gust.eval(t);
            assert!((w.velocity(t) - want).norm() < 1e-14, "t={t}");
            let vel = Vec3::new(1.0, 2.0, 3.0);
            assert!((w.drag_force(t, &vel) - 0.2 * (want - vel)).norm() < 1e-14);
        }
    }

    #[cfg(feature = "scenario")]
    #[test]
    fn toml_defaults_are_the_documented_ones() {
        let w: WindConfig = toml::from_str(
            "mean = [1.0, 0.0, 0.0]\n[dryden]\naltitude = 10.0\nw20 = 5.0\nairspeed = 3.0\n",
        )
        .unwrap();
        assert_eq!(w.drag_coefficient, WindConfig::DEFAULT_DRAG);
        assert_eq!(WindConfig::DEFAULT_DRAG, 0.3);
        let d = w.dryden.unwrap();
        assert_eq!((d.dt, d.seed), (0.001, 0));
        assert_eq!(DrydenConfig::DEFAULT_DT, 0.001);
        assert_eq!(WindConfig::default().drag_coefficient, 0.3);
    }
}
