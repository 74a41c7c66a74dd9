//! Named sensor presets. Every value is typical of a real part or system; the sources
//! are given per value (datasheet figures, converted to SI).
//!
//! - IMU (both non-ideal profiles): TDK InvenSense ICM-42688-P datasheet (DS-000347):
//!   gyro rate noise 0.0028 °/s/√Hz = 4.9·10⁻⁵ rad/s/√Hz, full scale ±2000 °/s
//!   (34.9 rad/s), 16 bit (0.061 °/s = 1.07·10⁻³ rad/s per LSB); accelerometer noise
//!   70 µg/√Hz = 6.9·10⁻⁴ m/s²/√Hz, ±16 g (157 m/s²), 16 bit (4.8·10⁻³ m/s² per LSB).
//!   Bias random walks 3·10⁻⁵ rad/s/√s and 1·10⁻³ m/s²/√s are the order of the
//!   "random walk" figures that visual-inertial calibration (Kalibr's IMU noise model)
//!   reports for MEMS IMUs of this class; initial biases are residuals after a start-up
//!   calibration (≈ 0.1 °/s, ≈ 2 mg). The IMU is read with one inner step (1 ms) of
//!   latency.
//! - Motion capture (`mocap-lab`): sub-millimetre to 1 mm position noise at 100 Hz and
//!   ≈ 5 ms end-to-end latency, as vendors of optical systems (Vicon, OptiTrack) quote
//!   and aerial-robotics labs measure; velocity from the filtered position, ≈ 1 cm/s;
//!   1 % of frames lost to occlusion; orientation noise ≈ 0.1° (2·10⁻³ rad). The
//!   attitude is estimated onboard (Mahony, `k_p = 1 /s`, `k_i = 0.1 /s²`, typical of
//!   PX4's `attitude_estimator_q` weights), yaw from the mocap orientation.
//! - GNSS (`gnss-imu`): a single-band receiver with SBAS/DGNSS corrections (u-blox M9
//!   class): 0.3 m position noise per axis, 0.05 m/s velocity accuracy, 10 Hz, ≈ 100 ms
//!   latency (PX4's default `EKF2_GPS_DELAY` is 110 ms), 1 % of fixes lost; yaw from a
//!   magnetometer-aided heading at 50 Hz with ≈ 1° (0.02 rad) noise.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use super::spec::{
    AttitudeMode, AttitudeSpec, EncoderSpec, InertialSpec, PositionSpec, SensorSpec,
};

/// A named preset of every sensor value (see the module docs for the sources).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Profile {
    /// No noise, bias or latency, every stream at the inner rate, attitude `truth+noise`
    /// with σ_R = 0: the controllers see the true state, bit for bit.
    #[default]
    Ideal,
    /// A MEMS IMU (ICM-42688-P class) with motion capture: 1 mm at 100 Hz, 5 ms latency;
    /// attitude estimated (Mahony) with yaw from the mocap.
    MocapLab,
    /// The same IMU with a GNSS receiver: 0.3 m at 10 Hz, 100 ms latency; attitude
    /// estimated with yaw from a magnetometer-aided heading.
    GnssImu,
}

const IDEAL_INERTIAL: InertialSpec = InertialSpec {
    noise_density: 0.0,
    bias_walk: 0.0,
    bias0: [0.0; 3],
    quantization: 0.0,
    saturation: 0.0,
    latency: 0.0,
    jitter: 0,
};

/// ICM-42688-P gyro (see the module docs).
const MEMS_GYRO: InertialSpec = InertialSpec {
    noise_density: 4.9e-5,
    bias_walk: 3.0e-5,
    bias0: [1.7e-3, -1.2e-3, 0.9e-3],
    quantization: 1.07e-3,
    saturation: 34.9,
    latency: 0.001,
    jitter: 0,
};

/// ICM-42688-P accelerometer (see the module docs).
const MEMS_ACCEL: InertialSpec = InertialSpec {
    noise_density: 6.9e-4,
    bias_walk: 1.0e-3,
    bias0: [0.02, -0.015, 0.02],
    quantization: 4.8e-3,
    saturation: 157.0,
    latency: 0.001,
    jitter: 0,
};

impl Profile {
    /// The profile's values.
    pub fn spec(self) -> SensorSpec {
        match self {
            Profile::Ideal => SensorSpec {
                seed: 0,
                gyro: IDEAL_INERTIAL,
                accel: IDEAL_INERTIAL,
                position: PositionSpec {
                    rate: 0.0,
                    sigma_position: 0.0,
                    sigma_velocity: 0.0,
                    dropout: 0.0,
                    latency: 0.0,
                    jitter: 0,
                },
                attitude: AttitudeSpec {
                    mode: AttitudeMode::TruthNoise,
                    rate: 0.0,
                    sigma: 0.0,
                    k_p: 1.0,
                    k_i: 0.1,
                    latency: 0.0,
                    jitter: 0,
                },
                encoders: EncoderSpec::EXACT,
            },
            Profile::MocapLab => SensorSpec {
                seed: 0,
                gyro: MEMS_GYRO,
                accel: MEMS_ACCEL,
                position: PositionSpec {
                    rate: 100.0,
                    sigma_position: 1.0e-3,
                    sigma_velocity: 0.01,
                    dropout: 0.01,
                    latency: 0.005,
                    jitter: 0,
                },
                attitude: AttitudeSpec {
                    mode: AttitudeMode::Estimated,
                    rate: 100.0,
                    sigma: 2.0e-3,
                    k_p: 1.0,
                    k_i: 0.1,
                    latency: 0.005,
                    jitter: 0,
                },
                encoders: EncoderSpec::SERVO,
            },
            Profile::GnssImu => SensorSpec {
                seed: 0,
                gyro: MEMS_GYRO,
                accel: MEMS_ACCEL,
                position: PositionSpec {
                    rate: 10.0,
                    sigma_position: 0.3,
                    sigma_velocity: 0.05,
                    dropout: 0.01,
                    latency: 0.1,
                    jitter: 0,
                },
                attitude: AttitudeSpec {
                    mode: AttitudeMode::Estimated,
                    rate: 50.0,
                    sigma: 0.02,
                    k_p: 1.0,
                    k_i: 0.1,
                    latency: 0.0,
                    jitter: 0,
                },
                encoders: EncoderSpec::SERVO,
            },
        }
    }
}
