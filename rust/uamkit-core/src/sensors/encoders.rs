//! The joint encoders of the torque-actuated arm (SPEC §11): what the arm controller sees
//! of the joints, `θ_m` (rad) and `θ̇_m` (rad/s).
//!
//! Without `[sensors]` they are exact (`θ_m = θ`, `θ̇_m = θ̇`). With `[sensors]`
//! ([`EncoderSpec`], `[sensors.encoders]`): each inner tick the angle is quantised to the
//! encoder's step `q` (`q·round(θ/q)`, default `2π/4096`, a 12-bit magnetic encoder) and
//! delivered after the latency (whole inner steps, the other streams' delay line, no
//! jitter); the rate is the servo's own dirty derivative of the delivered angle, a
//! first-order low-pass of the backward difference with cut-off `f_c`:
//! `θ̇_m ← a θ̇_m + (1 - a) (θ_m - θ_m,prev) / h`, `a = τ / (τ + h)`, `τ = 1 / (2π f_c)`,
//! started at the true rate (the servo ran before the run starts). `f_c = 0` reads the
//! true rate (the `ideal` profile, with `q = 0` and no latency: exact, bit for bit).

use super::delay::DelayLine;
use crate::arm::MAX_JOINTS;
use crate::control::arm::JointMeasured;
use crate::plant::floating::FloatingState;
use crate::{Error, Result};

/// Resolved encoder parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderSpec {
    /// Quantisation step `q`, rad; 0 = none.
    pub quantization: f64,
    /// Latency, s (a multiple of the inner step).
    pub latency: f64,
    /// Cut-off `f_c` of the servo's dirty derivative, Hz; 0 = the true rate.
    pub rate_cutoff: f64,
}

impl EncoderSpec {
    /// A 12-bit encoder (`2π/4096` rad), one inner step (1 ms) of bus latency and a
    /// 100 Hz velocity filter (see docs/model.md).
    pub const SERVO: EncoderSpec = EncoderSpec {
        quantization: std::f64::consts::TAU / 4096.0,
        latency: 0.001,
        rate_cutoff: 100.0,
    };
    /// Exact encoders: no quantisation, no latency, the true rate.
    pub const EXACT: EncoderSpec = EncoderSpec {
        quantization: 0.0,
        latency: 0.0,
        rate_cutoff: 0.0,
    };

    /// Checks every value (`field`: `sensors.encoders`) against the inner step `h` (s).
    pub fn validate(&self, field: &str, h: f64) -> Result<()> {
        if !(self.quantization.is_finite() && (0.0..=1.0).contains(&self.quantization)) {
            return Err(Error::invalid(
                format!("{field}.quantization"),
                self.quantization,
                "a finite step in [0, 1] rad (0: none)",
            ));
        }
        super::latency_steps(&format!("{field}.latency"), self.latency, h)?;
        let nyquist = 0.5 / h;
        if !(self.rate_cutoff.is_finite() && (0.0..=nyquist).contains(&self.rate_cutoff)) {
            return Err(Error::invalid(
                format!("{field}.rate_cutoff"),
                self.rate_cutoff,
                format!("a cut-off in [0, {nyquist}] Hz (0: the true rate)"),
            ));
        }
        Ok(())
    }
}

/// The encoders of `n` joints (see the module docs).
#[derive(Debug, Clone)]
pub struct Encoders {
    /// `None`: exact.
    model: Option<Model>,
}

#[derive(Debug, Clone)]
struct Model {
    spec: EncoderSpec,
    h: f64,
    t0: f64,
    line: DelayLine<[f64; MAX_JOINTS]>,
    /// Filter coefficient `a` (0 with `f_c = 0`).
    a: f64,
    /// The last delivered angle and the rate estimate (`None` before the first tick).
    last: Option<([f64; MAX_JOINTS], [f64; MAX_JOINTS])>,
}

impl Encoders {
    /// Exact encoders (no `[sensors]`).
    pub fn exact() -> Self {
        Encoders { model: None }
    }

    /// Encoders of `spec` sampled every inner step `h` (s) from `t0` (s); validates.
    pub fn new(spec: &EncoderSpec, h: f64, t0: f64) -> Result<Self> {
        spec.validate("sensors.encoders", h)?;
        Self::from_validated(spec, h, t0)
    }

    /// [`Encoders::new`] of a spec already validated against `h` (the encoders of a
    /// [`super::Sensors`], whose spec was validated when it was made).
    pub(crate) fn from_validated(spec: &EncoderSpec, h: f64, t0: f64) -> Result<Self> {
        let steps = super::latency_steps("sensors.encoders.latency", spec.latency, h)?;
        let a = if spec.rate_cutoff > 0.0 {
            let tau = 1.0 / (std::f64::consts::TAU * spec.rate_cutoff);
            tau / (tau + h)
        } else {
            0.0
        };
        Ok(Encoders {
            model: Some(Model {
                spec: *spec,
                h,
                t0,
                line: DelayLine::new(steps, 0, 1, 0),
                a,
                last: None,
            }),
        })
    }

    /// The reading at the inner tick `t` (s) of the joints of `s`; called once per inner
    /// step, in order.
    pub fn measure(&mut self, t: f64, s: &FloatingState) -> JointMeasured {
        let Some(m) = self.model.as_mut() else {
            return JointMeasured {
                theta: s.theta,
                theta_dot: s.theta_dot,
            };
        };
        let n = s.n;
        let tick = ((t - m.t0) / m.h).round().max(0.0) as u64;
        let q = m.spec.quantization;
        let mut sample = s.theta;
        if q > 0.0 {
            for v in sample.iter_mut().take(n) {
                *v = q * (*v / q).round();
            }
        }
        m.line.push(tick, sample);
        let theta = m.line.deliver(tick).1.unwrap_or(sample);
        let rate = match (m.last, m.spec.rate_cutoff > 0.0) {
            (_, false) => s.theta_dot,
            (None, true) => s.theta_dot,
            (Some((prev, r)), true) => {
                let mut out = [0.0; MAX_JOINTS];
                for j in 0..n {
                    out[j] = m.a * r[j] + (1.0 - m.a) * (theta[j] - prev[j]) / m.h;
                }
                out
            }
        };
        m.last = Some((theta, rate));
        JointMeasured {
            theta,
            theta_dot: rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::State;

    fn joints(theta: f64, rate: f64) -> FloatingState {
        FloatingState::new(&State::default(), &[theta, -theta], &[rate, -rate]).unwrap()
    }

    #[test]
    fn exact_encoders_read_the_state() {
        let mut e = Encoders::exact();
        let s = joints(0.123456789, 0.5);
        let m = e.measure(0.0, &s);
        assert_eq!((m.theta, m.theta_dot), (s.theta, s.theta_dot));
        // The ideal profile's spec is exact too, bit for bit.
        let mut e = Encoders::new(&EncoderSpec::EXACT, 0.001, 0.0).unwrap();
        let m = e.measure(0.0, &s);
        assert_eq!((m.theta, m.theta_dot), (s.theta, s.theta_dot));
    }

    #[test]
    fn angles_are_quantised_delayed_and_the_rate_is_the_filtered_difference() {
        let h = 0.001;
        let spec = EncoderSpec {
            quantization: 0.01,
            latency: 0.002,
            rate_cutoff: 50.0,
        };
        let mut e = Encoders::new(&spec, h, 0.0).unwrap();
        // A ramp at 2 rad/s: θ(t) = 0.1 + 2 t.
        let theta = |k: usize| 0.1 + 2.0 * k as f64 * h;
        let mut out = Vec::new();
        for k in 0..400 {
            out.push(e.measure(k as f64 * h, &joints(theta(k), 2.0)));
        }
        // Quantised to 0.01 and two ticks late (the first sample held until then).
        let qz = |v: f64| 0.01 * (v / 0.01).round();
        assert_eq!(out[0].theta[0], qz(theta(0)));
        assert_eq!(out[10].theta[0], qz(theta(8)));
        assert_eq!(out[10].theta[1], qz(-theta(8)));
        // Rate: starts at the true rate, and settles near it (quantisation ripple).
        assert_eq!(out[0].theta_dot[0], 2.0);
        let late: f64 = out[300..].iter().map(|m| m.theta_dot[0]).sum::<f64>() / 100.0;
        assert!((late - 2.0).abs() < 0.05, "{late}");
        assert!(out[300..].iter().any(|m| m.theta_dot[0] != 2.0));
    }

    #[test]
    fn bad_encoder_values_name_the_field() {
        let bad = |spec: EncoderSpec| Encoders::new(&spec, 0.001, 0.0).unwrap_err().to_string();
        let e = bad(EncoderSpec {
            quantization: -1.0,
            ..EncoderSpec::SERVO
        });
        assert!(e.contains("sensors.encoders.quantization"), "{e}");
        let e = bad(EncoderSpec {
            latency: 0.0015,
            ..EncoderSpec::SERVO
        });
        assert!(e.contains("sensors.encoders.latency"), "{e}");
        let e = bad(EncoderSpec {
            rate_cutoff: 600.0,
            ..EncoderSpec::SERVO
        });
        assert!(
            e.contains("sensors.encoders.rate_cutoff") && e.contains("500"),
            "{e}"
        );
    }
}
