//! The sensor set: every stream of SPEC §10 behind one call per inner step,
//! [`Sensors::measure`], shared by the closed loop, `uamkit.Sensors` and (later) the
//! plant FMU.

use nalgebra::UnitQuaternion;

use super::config::{latency_steps, period_steps};
use super::delay::DelayLine;
use super::estimator::{AttitudeEstimator, EstimatorInput, Mahony};
use super::noise::{Gauss3, Inertial, Seeds, Uniform};
use super::spec::{AttitudeMode, SensorSpec};
use crate::control::Measured;
use crate::math::Vec3;
use crate::plant::State;
use crate::{Error, Result};

/// What the sensors deliver at one inner tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// What the controllers see: position and velocity (W) from the position source,
    /// attitude from the attitude source or the estimator, body rates from the gyro (less
    /// the estimator's bias estimate in `estimated` mode).
    pub measured: Measured,
    /// The gyro sample delivered now, rad/s (B).
    pub gyro: Vec3,
    /// The accelerometer sample delivered now: specific force at O, m/s² (B).
    pub accel: Vec3,
}

/// The delay line of stream `name` (latency `d` s, `jitter` steps, sampled every
/// `period` inner steps of `h` s), with the next seed.
fn delay_line<T: Copy>(
    name: &str,
    d: f64,
    jitter: u32,
    period: u64,
    h: f64,
    seeds: &mut Seeds,
) -> Result<DelayLine<T>> {
    let steps = latency_steps(&format!("sensors.{name}.latency"), d, h)?;
    Ok(DelayLine::new(
        steps,
        u64::from(jitter),
        period,
        seeds.next(),
    ))
}

/// The streams of SPEC §10 for one run. Call [`Sensors::measure`] once per inner step
/// (at `t0 + n h`, `n = 0, 1, …`, in order; a second call at the same tick returns the
/// same reading). Every buffer is sized here, so measuring never allocates.
#[derive(Debug)]
pub struct Sensors {
    spec: SensorSpec,
    h: f64,
    t0: f64,
    gravity: f64,
    pos_period: u64,
    att_period: u64,
    next: u64,
    last: Option<Reading>,
    gyro: Inertial,
    accel: Inertial,
    pos_noise: Gauss3,
    vel_noise: Gauss3,
    dropout: Uniform,
    att_noise: Gauss3,
    gyro_line: DelayLine<Vec3>,
    accel_line: DelayLine<Vec3>,
    pos_line: DelayLine<(Vec3, Vec3)>,
    att_line: DelayLine<UnitQuaternion<f64>>,
    estimator: Option<Box<dyn AttitudeEstimator>>,
}

impl Sensors {
    /// The streams of `spec` for inner step `h` (s) from time `t0` (s), with gravity `g`
    /// (m/s², for the specific force); validates `spec` (errors name `sensors.…`). In
    /// `estimated` mode the estimator is a [`Mahony`] filter with the spec's gains.
    pub fn new(spec: &SensorSpec, h: f64, t0: f64, gravity: f64) -> Result<Self> {
        spec.validate("sensors", h)?;
        Self::from_validated(spec, h, t0, gravity)
    }

    /// [`Sensors::new`] of a spec already validated against `h` (a run validates its
    /// scenario once).
    pub(crate) fn from_validated(spec: &SensorSpec, h: f64, t0: f64, gravity: f64) -> Result<Self> {
        let pos_period = period_steps("sensors.position.rate", spec.position.rate, h)?;
        let att_period = period_steps("sensors.attitude.rate", spec.attitude.rate, h)?;
        let mut seeds = Seeds::new(spec.seed);
        // The order of the streams below is fixed: it defines the seeded series.
        let gyro = Inertial::new(&spec.gyro, h, &mut seeds);
        let accel = Inertial::new(&spec.accel, h, &mut seeds);
        let pos_noise = Gauss3::new(seeds.next());
        let vel_noise = Gauss3::new(seeds.next());
        let dropout = Uniform::new(seeds.next());
        let att_noise = Gauss3::new(seeds.next());
        let (g, a) = (&spec.gyro, &spec.accel);
        let gyro_line = delay_line("gyro", g.latency, g.jitter, 1, h, &mut seeds)?;
        let accel_line = delay_line("accel", a.latency, a.jitter, 1, h, &mut seeds)?;
        let (p, a) = (&spec.position, &spec.attitude);
        let pos_line = delay_line("position", p.latency, p.jitter, pos_period, h, &mut seeds)?;
        let att_line = delay_line("attitude", a.latency, a.jitter, att_period, h, &mut seeds)?;
        let estimator: Option<Box<dyn AttitudeEstimator>> = match spec.attitude.mode {
            AttitudeMode::TruthNoise => None,
            AttitudeMode::Estimated => Some(Box::new(Mahony::new(
                spec.attitude.k_p,
                spec.attitude.k_i,
                UnitQuaternion::identity(),
            ))),
        };
        Ok(Sensors {
            spec: *spec,
            h,
            t0,
            gravity,
            pos_period,
            att_period,
            next: 0,
            last: None,
            gyro,
            accel,
            pos_noise,
            vel_noise,
            dropout,
            att_noise,
            gyro_line,
            accel_line,
            pos_line,
            att_line,
            estimator,
        })
    }

    /// The same streams with another attitude estimator (in `estimated` mode; it is
    /// reset to the true attitude at the first tick).
    pub fn with_estimator(mut self, estimator: Box<dyn AttitudeEstimator>) -> Self {
        if self.estimator.is_some() {
            self.estimator = Some(estimator);
        }
        self
    }

    /// The resolved parameters.
    pub fn spec(&self) -> &SensorSpec {
        &self.spec
    }

    /// The inner step, s.
    pub fn step(&self) -> f64 {
        self.h
    }

    /// The current gyro and accelerometer biases `(b_g in rad/s, b_a in m/s²)`, B.
    pub fn biases(&self) -> (Vec3, Vec3) {
        (self.gyro.bias(), self.accel.bias())
    }

    /// The reading at tick `t` (s, `t0 + n h`) of the true state `s` with the true
    /// acceleration `xdd` (`Ẍ` of O, m/s², W; for the accelerometer, typically
    /// [`Stepper::acceleration`](crate::sim::Stepper::acceleration) with the input
    /// held over the step that ends at `t`). Samples every stream due at this tick,
    /// then delivers what its latency lets through.
    pub fn measure(&mut self, t: f64, s: &State, xdd: &Vec3) -> Result<Reading> {
        let r = (t - self.t0) / self.h;
        let n = r.round();
        let expected = self.t0 + self.next as f64 * self.h;
        let repeat = self.last.filter(|_| n + 1.0 == self.next as f64);
        if let Some(last) = repeat {
            return Ok(last);
        }
        // A tick is a grid time up to the grid's one tolerance (an event-snapped time is
        // within GRID_TOL·h of its grid point; the factor 2 absorbs the division's round-off).
        let on_grid = (r - n).abs() <= 2.0 * crate::clock::GRID_TOL;
        if !(r.is_finite() && n == self.next as f64 && on_grid) {
            return Err(Error::invalid(
                "sensors.measure t",
                t,
                format!(
                    "the next sensor tick {expected} s (t0 + n·inner_dt, one call per inner step)"
                ),
            ));
        }
        let n = self.next;
        // Sample.
        self.gyro_line.push(n, self.gyro.sample(&s.omega));
        let f =
            s.q.inverse_transform_vector(&(xdd + self.gravity * Vec3::z()));
        self.accel_line.push(n, self.accel.sample(&f));
        let p = &self.spec.position;
        if n % self.pos_period == 0 {
            let lost = p.dropout > 0.0 && self.dropout.sample() <= p.dropout && n > 0;
            if !lost {
                let mut x = s.x;
                if p.sigma_position > 0.0 {
                    x += self.pos_noise.scaled(p.sigma_position);
                }
                let mut v = s.v;
                if p.sigma_velocity > 0.0 {
                    v += self.vel_noise.scaled(p.sigma_velocity);
                }
                self.pos_line.push(n, (x, v));
            }
        }
        if n % self.att_period == 0 {
            let sigma = self.spec.attitude.sigma;
            let q = if sigma > 0.0 {
                s.q * UnitQuaternion::from_scaled_axis(self.att_noise.scaled(sigma))
            } else {
                s.q
            };
            self.att_line.push(n, q);
        }
        // Deliver (every line has had its first sample pushed at tick 0).
        let (_, gyro) = self.gyro_line.deliver(n);
        let (_, accel) = self.accel_line.deliver(n);
        let (_, pv) = self.pos_line.deliver(n);
        let (fresh, att) = self.att_line.deliver(n);
        let (gyro, accel) = (gyro.unwrap_or(s.omega), accel.unwrap_or(f));
        let (x, v) = pv.unwrap_or((s.x, s.v));
        let att = att.unwrap_or(s.q);
        let (q, omega) = match self.estimator.as_mut() {
            None => (att, gyro),
            Some(est) if n == 0 => {
                est.reset(s.q);
                (s.q, gyro)
            }
            Some(est) => {
                let input = EstimatorInput {
                    gyro,
                    accel,
                    attitude: fresh.then_some(att),
                };
                let e = est.update(self.h, &input);
                (e.q, e.omega)
            }
        };
        let reading = Reading {
            measured: State { x, v, q, omega }.measured(t),
            gyro,
            accel,
        };
        self.next += 1;
        self.last = Some(reading);
        Ok(reading)
    }
}
