//! The `[sensors]` table of a scenario (SPEC §10): a named [`Profile`] and per-field
//! overrides ([`SensorsConfig`]), resolved into plain parameters ([`SensorSpec`]) and
//! validated field by field against the run's inner step.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use super::profiles::Profile;
use super::spec::{
    AttitudeMode, AttitudeSpec, EncoderSpec, InertialSpec, PositionSpec, SensorSpec,
};
use crate::clock::schedule::ratio;
use crate::{Error, Result};

/// Declares the overrides struct `$name` of the resolved parameters `$spec` (one rule for
/// every sensor's table): each field an `Option` of the spec's field of the same name
/// (absent = the profile's value, left out of a written scenario), and `$name::over`.
macro_rules! overrides {
    (
        $(#[doc = $doc:literal])*
        pub struct $name:ident over $spec:ident {
            $(
                $(#[doc = $field_doc:literal])*
                $field:ident: $ty:ty,
            )*
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        #[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
        pub struct $name {
            $(
                $(#[doc = $field_doc])*
                #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
                pub $field: Option<$ty>,
            )*
        }

        impl $name {
            /// The profile's values `p` with the fields given here in their place.
            fn over(&self, p: &$spec) -> $spec {
                $spec {
                    $( $field: self.$field.unwrap_or(p.$field), )*
                }
            }
        }
    };
}

overrides! {
    /// Overrides of an inertial sensor's profile values (absent = the profile's).
    pub struct InertialConfig over InertialSpec {
        /// White-noise density σ: rad/s/√Hz (gyro), m/s²/√Hz (accelerometer); >= 0.
        noise_density: f64,
        /// Bias random-walk density σ_b: rad/s/√s (gyro), m/s²/√s (accelerometer); >= 0.
        bias_walk: f64,
        /// Initial bias b₀ (B): rad/s (gyro), m/s² (accelerometer).
        bias0: [f64; 3],
        /// Quantisation step (units of the sensor); 0 = none.
        quantization: f64,
        /// Saturation limit per axis (units of the sensor); 0 = none.
        saturation: f64,
        /// Latency, s: a multiple of `rates.inner_dt` in [0, 1].
        latency: f64,
        /// Jitter: extra latency, uniform in 0..=jitter inner steps (never reordering).
        jitter: u32,
    }
}

overrides! {
    /// Overrides of the position/velocity source's profile values.
    pub struct PositionConfig over PositionSpec {
        /// Sample rate, Hz (its period a multiple of `rates.inner_dt`); 0 = every inner step.
        rate: f64,
        /// Position noise σ_p per axis, m (W).
        sigma_position: f64,
        /// Velocity noise σ_v per axis, m/s (W).
        sigma_velocity: f64,
        /// Probability that a sample is lost (the last one is held), in [0, 1).
        dropout: f64,
        /// Latency, s: a multiple of `rates.inner_dt` in [0, 1].
        latency: f64,
        /// Jitter: extra latency, uniform in 0..=jitter inner steps (never reordering).
        jitter: u32,
    }
}

overrides! {
    /// Overrides of the attitude source's and estimator's profile values.
    pub struct AttitudeConfig over AttitudeSpec {
        /// `"truth+noise"` (the attitude source) or `"estimated"` (Mahony filter).
        mode: AttitudeMode,
        /// Rate of the attitude source, Hz (its period a multiple of `rates.inner_dt`);
        /// 0 = every inner step.
        rate: f64,
        /// Attitude-source noise σ_R per axis, rad (B).
        sigma: f64,
        /// Mahony proportional gain k_p, 1/s.
        k_p: f64,
        /// Mahony integral (gyro-bias) gain k_i, 1/s².
        k_i: f64,
        /// Latency of the attitude source, s: a multiple of `rates.inner_dt` in [0, 1].
        latency: f64,
        /// Jitter: extra latency, uniform in 0..=jitter inner steps (never reordering).
        jitter: u32,
    }
}

overrides! {
    /// Overrides of the joint encoders' profile values (SPEC §11; used with a
    /// torque-actuated arm).
    pub struct EncoderConfig over EncoderSpec {
        /// Quantisation step, rad, in [0, 1]; 0 = none (default 2π/4096, ideal profile 0).
        quantization: f64,
        /// Latency, s: a multiple of `rates.inner_dt` in [0, 1] (default 0.001, ideal 0).
        latency: f64,
        /// Cut-off of the servo's dirty derivative giving `θ̇_m`, Hz, up to the inner
        /// Nyquist rate; 0 = the true rate (default 100, ideal 0).
        rate_cutoff: f64,
    }
}

impl EncoderConfig {
    /// Whether no field is set (the table is then left out of a written scenario).
    pub fn is_default(&self) -> bool {
        *self == EncoderConfig::default()
    }
}

/// The `[sensors]` table: a profile, a seed and overrides of the profile's values.
/// Present, the controllers see measurements; absent, they see the true state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SensorsConfig {
    /// The preset the fields below override: `ideal`, `mocap-lab` or `gnss-imu`.
    pub profile: Profile,
    /// Seed of the sensor noise, dropout and jitter streams (0 ≤ seed ≤ 2⁶³ − 1).
    pub seed: u64,
    /// Gyro (rad/s, B), at the inner rate.
    pub gyro: InertialConfig,
    /// Accelerometer (specific force at O, m/s², B), at the inner rate.
    pub accel: InertialConfig,
    /// Position/velocity source (W).
    pub position: PositionConfig,
    /// Attitude source and estimator.
    pub attitude: AttitudeConfig,
    /// Joint encoders of a torque-actuated arm (SPEC §11).
    #[cfg_attr(
        feature = "serde",
        serde(skip_serializing_if = "EncoderConfig::is_default")
    )]
    pub encoders: EncoderConfig,
}

impl SensorsConfig {
    /// The profile's values with the given fields in their place (not validated).
    pub fn resolve(&self) -> SensorSpec {
        let p = self.profile.spec();
        SensorSpec {
            seed: self.seed,
            gyro: self.gyro.over(&p.gyro),
            accel: self.accel.over(&p.accel),
            position: self.position.over(&p.position),
            attitude: self.attitude.over(&p.attitude),
            encoders: self.encoders.over(&p.encoders),
        }
    }

    /// Resolves and validates against the inner step `inner_dt` (s); errors name the
    /// field (`{field}.gyro.noise_density`, …), the value and the accepted range.
    pub fn validate(&self, field: &str, inner_dt: f64) -> Result<SensorSpec> {
        if self.seed > i64::MAX as u64 {
            return Err(Error::invalid(
                format!("{field}.seed"),
                self.seed,
                "an integer in [0, 9223372036854775807]",
            ));
        }
        let spec = self.resolve();
        spec.validate(field, inner_dt)?;
        Ok(spec)
    }
}

/// Largest accepted latency, s.
pub const MAX_LATENCY: f64 = 1.0;
/// Largest accepted jitter, inner steps.
pub const MAX_JITTER: u32 = 1000;

/// `x` in `[0, max]` and finite, else the error for `field`.
fn in_range(field: &str, x: f64, max: f64, unit: &str) -> Result<()> {
    if x.is_finite() && (0.0..=max).contains(&x) {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            x,
            format!("a finite value in [0, {max}] {unit}"),
        ))
    }
}

/// The number of inner steps `h` in a latency `d` (s), validated.
pub fn latency_steps(field: &str, d: f64, h: f64) -> Result<u64> {
    let bad = || {
        Error::invalid(
            field,
            d,
            format!("a multiple of rates.inner_dt = {h} s in [0, {MAX_LATENCY}] s"),
        )
    };
    if !(d.is_finite() && (0.0..=MAX_LATENCY).contains(&d)) {
        return Err(bad());
    }
    if d == 0.0 {
        return Ok(0);
    }
    ratio(d, h).map(|n| n as u64).ok_or_else(bad)
}

/// The number of inner steps `h` in the period of a rate (Hz; 0 = every step), validated.
pub fn period_steps(field: &str, rate: f64, h: f64) -> Result<u64> {
    if rate == 0.0 {
        return Ok(1);
    }
    let max = 1.0 / h;
    let bad = || {
        Error::invalid(
            field,
            rate,
            format!(
                "0 (every inner step) or a rate in (0, {max}] Hz whose period is a \
                 multiple of rates.inner_dt = {h} s"
            ),
        )
    };
    if !(rate.is_finite() && rate > 0.0) {
        return Err(bad());
    }
    ratio(1.0 / rate, h).map(|n| n as u64).ok_or_else(bad)
}

fn check_jitter(field: &str, j: u32) -> Result<()> {
    if j <= MAX_JITTER {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            j,
            format!("an integer number of inner steps in [0, {MAX_JITTER}]"),
        ))
    }
}

/// The timing of a stream `field`: its latency (s, see [`latency_steps`]) and jitter
/// (inner steps, at most [`MAX_JITTER`]).
fn check_timing(field: &str, latency: f64, jitter: u32, h: f64) -> Result<()> {
    latency_steps(&format!("{field}.latency"), latency, h)?;
    check_jitter(&format!("{field}.jitter"), jitter)
}

impl InertialSpec {
    fn validate(&self, field: &str, h: f64, unit: &str, max: f64) -> Result<()> {
        in_range(
            &format!("{field}.noise_density"),
            self.noise_density,
            max,
            &format!("{unit}/√Hz"),
        )?;
        in_range(
            &format!("{field}.bias_walk"),
            self.bias_walk,
            max,
            &format!("{unit}/√s"),
        )?;
        for (i, b) in self.bias0.iter().enumerate() {
            if !(b.is_finite() && b.abs() <= max) {
                return Err(Error::invalid(
                    format!("{field}.bias0[{i}]"),
                    b,
                    format!("a finite value in [-{max}, {max}] {unit}"),
                ));
            }
        }
        in_range(
            &format!("{field}.quantization"),
            self.quantization,
            max,
            &format!("{unit} (0 = none)"),
        )?;
        if !(self.saturation.is_finite() && self.saturation >= 0.0) {
            return Err(Error::invalid(
                format!("{field}.saturation"),
                self.saturation,
                format!("0 (none) or a finite limit > 0 {unit}"),
            ));
        }
        check_timing(field, self.latency, self.jitter, h)
    }
}

impl SensorSpec {
    /// Checks every value against its range and the inner step `h` (s).
    pub fn validate(&self, field: &str, h: f64) -> Result<()> {
        crate::checks::note("sensors");
        self.gyro
            .validate(&format!("{field}.gyro"), h, "rad/s", 10.0)?;
        self.accel
            .validate(&format!("{field}.accel"), h, "m/s²", 100.0)?;
        let p = &self.position;
        let f = format!("{field}.position");
        period_steps(&format!("{f}.rate"), p.rate, h)?;
        in_range(&format!("{f}.sigma_position"), p.sigma_position, 100.0, "m")?;
        in_range(
            &format!("{f}.sigma_velocity"),
            p.sigma_velocity,
            100.0,
            "m/s",
        )?;
        if !(p.dropout.is_finite() && (0.0..1.0).contains(&p.dropout)) {
            return Err(Error::invalid(
                format!("{f}.dropout"),
                p.dropout,
                "a probability in [0, 1)",
            ));
        }
        check_timing(&f, p.latency, p.jitter, h)?;
        let a = &self.attitude;
        let f = format!("{field}.attitude");
        period_steps(&format!("{f}.rate"), a.rate, h)?;
        in_range(&format!("{f}.sigma"), a.sigma, 1.0, "rad")?;
        in_range(&format!("{f}.k_p"), a.k_p, 1000.0, "1/s")?;
        in_range(&format!("{f}.k_i"), a.k_i, 1000.0, "1/s²")?;
        check_timing(&f, a.latency, a.jitter, h)?;
        self.encoders.validate(&format!("{field}.encoders"), h)
    }
}
