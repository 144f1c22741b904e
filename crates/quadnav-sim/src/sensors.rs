//! What the drone measures of itself (`[sensors]` of a scenario; the true state by default): the
//! sensors' measurement models. The estimator that turns the measurements into the state the
//! controllers fly on is the drone's software (`quadnav-autonomy`'s `estimation`).
//!
//! With `source = "mocap" | "lighthouse" | "flow"`, an IMU (gyro + accelerometer: white noise,
//! bias random walk, saturation) samples the plant at `imu.rate_hz` (a multiple of the plant
//! rate: the plant is integrated in that many sub-steps) and one absolute sensor measures at its
//! own rate with its noise, latency and dropouts. Every noise is drawn from the episode seed
//! (stream [`SENSOR_STREAM`]);
//! `noise_scale` multiplies every standard deviation (sensors and the filter's model of them
//! alike), for robustness sweeps.
//!
//! Default values (typical of a Crazyflie 2.1 and its decks):
//!
//! | key | default | unit | source |
//! |---|---|---|---|
//! | `imu.rate_hz` | 960 | Hz | BMI088 sampled at ~1 kHz by the Crazyflie firmware; a multiple of 240 here |
//! | `imu.gyro_noise` | 2.44e-4 | rad/s/√Hz | BMI088 datasheet: 0.014 °/s/√Hz |
//! | `imu.accel_noise` | 1.72e-3 | m/s²/√Hz | BMI088 datasheet: 175 µg/√Hz |
//! | `imu.gyro_bias_walk` | 1.94e-5 | rad/s²/√Hz | EuRoC MAV dataset's ADIS16448 (Kalibr `imu.yaml`) |
//! | `imu.accel_bias_walk` | 3.0e-3 | m/s³/√Hz | same |
//! | `imu.gyro_bias_init` | 0.005 | rad/s | σ of the turn-on bias (after the firmware's gyro calibration) |
//! | `imu.accel_bias_init` | 0.05 | m/s² | σ of the turn-on bias |
//! | `imu.gyro_range` | 34.9 | rad/s | ±2000 °/s (the Crazyflie's setting) |
//! | `imu.accel_range` | 235.4 | m/s² | ±24 g (the Crazyflie's setting) |
//! | `mocap.rate_hz`, `pos_noise`, `att_noise`, `latency` | 100, 0.001, 0.002, 0.010 | Hz, m, rad, s | Vicon/OptiTrack-class tracking over a radio link |
//! | `lighthouse.rate_hz`, `pos_noise`, `latency` | 50, 0.003, 0.005 | Hz, m, s | Bitcraze Lighthouse deck (V2 base stations sweep at ~50 Hz) |
//! | `lighthouse.dropout_rate`, `dropout_mean` | 0, 0.5 | 1/s, s | occlusions: Poisson starts, exponential lengths |
//! | `flow.rate_hz`, `velocity_noise_per_m`, `latency` | 100, 0.10, 0 | Hz, (m/s)/m, s | PMW3901 flow: noise grows with height |
//! | `flow.range_std_a`, `range_std_b` | 0.0025, 0.2 | m | VL53L1x: σ = a(1 + e^{c(d − 2.5 m)}), c = ln(b/a)/1.5 m, as in the Crazyflie's `zranger2` |

use nalgebra::{UnitQuaternion, Vector3};
use quadnav_core::{CoreError, State};
use serde::{Deserialize, Serialize};

use crate::noise::Normal;

/// Seed stream of the sensor noise (after [`crate::noise::STREAM_BASE`]).
pub const SENSOR_STREAM: u64 = 5;

/// Where the drone's state comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The plant's true state (ideal sensing; the default).
    #[default]
    Truth,
    /// IMU + motion capture (position and attitude) + EKF.
    Mocap,
    /// IMU + Lighthouse-like position + EKF.
    Lighthouse,
    /// IMU + flow deck (body velocity and height) + EKF: x and y drift.
    Flow,
}

impl Source {
    /// The TOML name.
    pub fn as_str(self) -> &'static str {
        match self {
            Source::Truth => "truth",
            Source::Mocap => "mocap",
            Source::Lighthouse => "lighthouse",
            Source::Flow => "flow",
        }
    }
}

/// `[sensors.imu]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuConfig {
    /// Sample rate, Hz (a multiple of the plant rate).
    pub rate_hz: f64,
    /// Gyro white noise, rad/s/√Hz.
    pub gyro_noise: f64,
    /// Accelerometer white noise, m/s²/√Hz.
    pub accel_noise: f64,
    /// Gyro bias random walk, rad/s²/√Hz.
    pub gyro_bias_walk: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accel_bias_walk: f64,
    /// σ of the initial gyro bias, rad/s.
    pub gyro_bias_init: f64,
    /// σ of the initial accelerometer bias, m/s².
    pub accel_bias_init: f64,
    /// Gyro saturation, rad/s.
    pub gyro_range: f64,
    /// Accelerometer saturation, m/s².
    pub accel_range: f64,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            rate_hz: 960.0,
            gyro_noise: 2.44e-4,
            accel_noise: 1.72e-3,
            gyro_bias_walk: 1.94e-5,
            accel_bias_walk: 3.0e-3,
            gyro_bias_init: 0.005,
            accel_bias_init: 0.05,
            gyro_range: 34.9,
            accel_range: 235.4,
        }
    }
}

/// `[sensors.mocap]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MocapConfig {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Position noise σ per axis, m.
    pub pos_noise: f64,
    /// Attitude noise σ per axis, rad.
    pub att_noise: f64,
    /// Time from capture to the drone, s.
    pub latency: f64,
}

impl Default for MocapConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            pos_noise: 0.001,
            att_noise: 0.002,
            latency: 0.010,
        }
    }
}

/// `[sensors.lighthouse]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LighthouseConfig {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Position noise σ per axis, m.
    pub pos_noise: f64,
    /// Latency, s.
    pub latency: f64,
    /// Dropouts starting per second (Poisson), 1/s.
    pub dropout_rate: f64,
    /// Mean dropout length (exponential), s.
    pub dropout_mean: f64,
}

impl Default for LighthouseConfig {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            pos_noise: 0.003,
            latency: 0.005,
            dropout_rate: 0.0,
            dropout_mean: 0.5,
        }
    }
}

/// `[sensors.flow]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlowConfig {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Velocity noise σ per metre of height, (m/s)/m.
    pub velocity_noise_per_m: f64,
    /// Range noise scale a, m: σ(d) = a(1 + e^{c(d − 2.5 m)}) (σ(2.5 m) = 2a).
    pub range_std_a: f64,
    /// Range noise scale b, m: c = ln(b/a)/1.5 m (σ(4 m) = a + b).
    pub range_std_b: f64,
    /// Latency, s.
    pub latency: f64,
}

impl Default for FlowConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            velocity_noise_per_m: 0.10,
            range_std_a: 0.0025,
            range_std_b: 0.2,
            latency: 0.0,
        }
    }
}

impl FlowConfig {
    /// Range noise σ at distance `d` (m): a (1 + e^{c (d − 2.5)}), c = ln(b/a)/1.5.
    pub fn range_std(&self, d: f64) -> f64 {
        let c = (self.range_std_b / self.range_std_a).ln() / 1.5;
        self.range_std_a * (1.0 + (c * (d - 2.5)).exp())
    }

    /// Velocity noise σ at height `h` (m), at least 1 mm/s.
    pub fn velocity_std(&self, h: f64) -> f64 {
        (self.velocity_noise_per_m * h.max(0.0)).max(1e-3)
    }
}

/// `[sensors]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorsConfig {
    /// Where the state comes from (default `truth`).
    pub source: Source,
    /// Multiplies every noise σ (sensors and the filter's model of them), default 1.
    pub noise_scale: f64,
    /// Outages of the absolute sensor: `[start, length]` pairs, s.
    pub outages: Vec<[f64; 2]>,
    /// IMU.
    pub imu: ImuConfig,
    /// Motion capture.
    pub mocap: MocapConfig,
    /// Lighthouse-like positioning.
    pub lighthouse: LighthouseConfig,
    /// Flow deck.
    pub flow: FlowConfig,
    /// σ of the filter's initial position, velocity and attitude errors (m, m/s, rad).
    pub initial_std: [f64; 3],
}

impl Default for SensorsConfig {
    fn default() -> Self {
        Self {
            source: Source::Truth,
            noise_scale: 1.0,
            outages: Vec::new(),
            imu: ImuConfig::default(),
            mocap: MocapConfig::default(),
            lighthouse: LighthouseConfig::default(),
            flow: FlowConfig::default(),
            initial_std: [0.01, 0.01, 0.01],
        }
    }
}

impl SensorsConfig {
    /// True when the controllers fly on an estimate.
    pub fn is_estimated(&self) -> bool {
        self.source != Source::Truth
    }

    /// IMU sub-steps per plant step of `dt` s; errors unless the IMU rate is a multiple of the
    /// plant rate.
    pub fn substeps(&self, dt: f64) -> Result<usize, CoreError> {
        if !self.is_estimated() {
            return Ok(1);
        }
        let n = self.imu.rate_hz * dt;
        let k = n.round();
        if k < 1.0 || (n - k).abs() > 1e-6 * n.max(1.0) {
            return Err(CoreError::invalid(
                "sensors.imu.rate_hz",
                format!(
                    "{} Hz is not a multiple of the plant rate {:.6} Hz (1/sim.dt)",
                    self.imu.rate_hz,
                    1.0 / dt
                ),
            ));
        }
        Ok(k as usize)
    }

    /// Checks every value; errors name `sensors.<key>`.
    pub fn validate(&self) -> Result<(), CoreError> {
        let check = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            quadnav_core::limits::in_range(&format!("sensors.{key}"), v, lo, hi, unit).map(|_| ())
        };
        check("noise_scale", self.noise_scale, 0.0, 1000.0, "")?;
        let i = &self.imu;
        check("imu.rate_hz", i.rate_hz, 1.0, 20_000.0, "Hz")?;
        check("imu.gyro_noise", i.gyro_noise, 0.0, 1.0, "rad/s/√Hz")?;
        check("imu.accel_noise", i.accel_noise, 0.0, 10.0, "m/s²/√Hz")?;
        check(
            "imu.gyro_bias_walk",
            i.gyro_bias_walk,
            0.0,
            1.0,
            "rad/s²/√Hz",
        )?;
        check(
            "imu.accel_bias_walk",
            i.accel_bias_walk,
            0.0,
            10.0,
            "m/s³/√Hz",
        )?;
        check("imu.gyro_bias_init", i.gyro_bias_init, 0.0, 1.0, "rad/s")?;
        check("imu.accel_bias_init", i.accel_bias_init, 0.0, 10.0, "m/s²")?;
        check("imu.gyro_range", i.gyro_range, 0.1, 1000.0, "rad/s")?;
        check("imu.accel_range", i.accel_range, 1.0, 10_000.0, "m/s²")?;
        let m = &self.mocap;
        check("mocap.rate_hz", m.rate_hz, 0.1, 10_000.0, "Hz")?;
        check("mocap.pos_noise", m.pos_noise, 1e-6, 10.0, "m")?;
        check("mocap.att_noise", m.att_noise, 1e-6, 3.0, "rad")?;
        check("mocap.latency", m.latency, 0.0, 1.0, "s")?;
        let l = &self.lighthouse;
        check("lighthouse.rate_hz", l.rate_hz, 0.1, 10_000.0, "Hz")?;
        check("lighthouse.pos_noise", l.pos_noise, 1e-6, 10.0, "m")?;
        check("lighthouse.latency", l.latency, 0.0, 1.0, "s")?;
        check("lighthouse.dropout_rate", l.dropout_rate, 0.0, 100.0, "1/s")?;
        check("lighthouse.dropout_mean", l.dropout_mean, 1e-3, 100.0, "s")?;
        let f = &self.flow;
        check("flow.rate_hz", f.rate_hz, 0.1, 10_000.0, "Hz")?;
        check(
            "flow.velocity_noise_per_m",
            f.velocity_noise_per_m,
            0.0,
            10.0,
            "(m/s)/m",
        )?;
        check("flow.range_std_a", f.range_std_a, 1e-6, 10.0, "m")?;
        check("flow.range_std_b", f.range_std_b, 1e-6, 100.0, "m")?;
        check("flow.latency", f.latency, 0.0, 1.0, "s")?;
        for (k, v) in self.initial_std.iter().enumerate() {
            check(&format!("initial_std[{k}]"), *v, 1e-6, 10.0, "")?;
        }
        if self.outages.len() > 10_000 {
            return Err(CoreError::invalid(
                "sensors.outages",
                "more than 10 000 outages",
            ));
        }
        for (k, o) in self.outages.iter().enumerate() {
            check(&format!("outages[{k}][0]"), o[0], 0.0, 1e6, "s")?;
            check(&format!("outages[{k}][1]"), o[1], 0.0, 1e6, "s")?;
        }
        Ok(())
    }

    /// Latency of the absolute sensor, s (0 for the true state).
    pub fn latency(&self) -> f64 {
        match self.source {
            Source::Truth => 0.0,
            Source::Mocap => self.mocap.latency,
            Source::Lighthouse => self.lighthouse.latency,
            Source::Flow => self.flow.latency,
        }
    }

    /// Rate of the absolute sensor, Hz (0 for the true state).
    pub fn rate(&self) -> f64 {
        match self.source {
            Source::Truth => 0.0,
            Source::Mocap => self.mocap.rate_hz,
            Source::Lighthouse => self.lighthouse.rate_hz,
            Source::Flow => self.flow.rate_hz,
        }
    }
}

/// One IMU sample: body-frame angular rate (rad/s) and specific force (m/s²), each averaged
/// over the `dt` (s) that ends at the sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Gyro, rad/s.
    pub gyro: Vector3<f64>,
    /// Accelerometer, m/s².
    pub accel: Vector3<f64>,
    /// Interval it covers, s.
    pub dt: f64,
}

/// What the absolute sensor read at one IMU sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// Lighthouse-like position, m.
    Position(Vector3<f64>),
    /// Motion capture: position (m) and attitude (world_from_body).
    Pose(Vector3<f64>, UnitQuaternion<f64>),
    /// Flow deck: body-frame horizontal velocity (m/s) and range to the floor (m).
    Flow {
        /// Body-frame x, y velocity, m/s.
        vel_xy: [f64; 2],
        /// Range, m.
        range: f64,
    },
}

/// The drone's first fix of its state: the truth with the errors of `[sensors] initial_std`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialFix {
    /// Position, m (world).
    pub pos_world: Vector3<f64>,
    /// Velocity, m/s (world).
    pub vel_world: Vector3<f64>,
    /// Attitude.
    pub world_from_body: UnitQuaternion<f64>,
}

/// Counts of what the sensors produced over an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorCounts {
    /// IMU samples taken.
    pub imu_samples: u64,
    /// Absolute measurements taken (dropped ones excluded).
    pub measurements: u64,
    /// Absolute measurements lost to dropouts and outages.
    pub dropped: u64,
}

/// The sensors of one episode: an IMU with drifting biases and one absolute sensor, measuring the
/// true state of the plant.
#[derive(Debug, Clone)]
pub struct Sensors {
    cfg: SensorsConfig,
    scale: f64,
    substeps: usize,
    noise: Normal,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    next_measure: f64,
    dropout_until: f64,
    /// True angular rate and specific force at the previous sample (the IMU reports the mean
    /// over each interval, as its internal filter does).
    last: (Vector3<f64>, Vector3<f64>),
    counts: SensorCounts,
}

impl Sensors {
    /// The sensors of `cfg` on a drone starting at `state`, a plant step of `dt` s, gravity
    /// `gravity` (m/s²), drawn from `seed`, with the drone's first fix of its state; `None` for
    /// ideal sensing.
    pub fn new(
        cfg: &SensorsConfig,
        dt: f64,
        gravity: f64,
        state: &State,
        seed: u64,
    ) -> Result<Option<(Self, InitialFix)>, CoreError> {
        cfg.validate()?;
        if !cfg.is_estimated() {
            return Ok(None);
        }
        let substeps = cfg.substeps(dt)?;
        let s = cfg.noise_scale;
        let mut noise = Normal::from_seed(seed, SENSOR_STREAM);
        let gyro_bias = noise.vector(cfg.imu.gyro_bias_init * s);
        let accel_bias = noise.vector(cfg.imu.accel_bias_init * s);
        let [sp, sv, sa] = cfg.initial_std;
        let fix = InitialFix {
            pos_world: state.pos_world + noise.vector(sp),
            vel_world: state.vel_world + noise.vector(sv),
            world_from_body: state.world_from_body
                * UnitQuaternion::from_scaled_axis(noise.vector(sa)),
        };
        Ok(Some((
            Self {
                cfg: cfg.clone(),
                scale: s,
                substeps,
                noise,
                gyro_bias,
                accel_bias,
                next_measure: 0.0,
                dropout_until: -1.0,
                last: (
                    state.omega_body,
                    state.world_from_body.inverse() * Vector3::new(0.0, 0.0, gravity),
                ),
                counts: SensorCounts::default(),
            },
            fix,
        )))
    }

    /// The configuration.
    pub fn config(&self) -> &SensorsConfig {
        &self.cfg
    }

    /// IMU samples per plant step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// The true biases (gyro, accelerometer).
    pub fn true_biases(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.gyro_bias, self.accel_bias)
    }

    /// What the sensors produced so far.
    pub fn counts(&self) -> SensorCounts {
        self.counts
    }

    /// One IMU sample of the true `state`, whose body-frame specific force is `specific_force`
    /// (m/s²), after an interval `h` (s).
    pub fn imu(&mut self, h: f64, state: &State, specific_force: &Vector3<f64>) -> ImuSample {
        let imu = self.cfg.imu;
        let s = self.scale;
        let rt = h.max(1e-9).sqrt();
        self.gyro_bias += self.noise.vector(imu.gyro_bias_walk * s * rt);
        self.accel_bias += self.noise.vector(imu.accel_bias_walk * s * rt);
        // Trapezoidal mean of the true signals over the interval.
        let omega = (state.omega_body + self.last.0) * 0.5;
        let force = (specific_force + self.last.1) * 0.5;
        self.last = (state.omega_body, *specific_force);
        let gyro = (omega + self.gyro_bias + self.noise.vector(imu.gyro_noise * s / rt))
            .map(|v| v.clamp(-imu.gyro_range, imu.gyro_range));
        let accel = (force + self.accel_bias + self.noise.vector(imu.accel_noise * s / rt))
            .map(|v| v.clamp(-imu.accel_range, imu.accel_range));
        self.counts.imu_samples += 1;
        ImuSample { gyro, accel, dt: h }
    }

    /// The absolute sensor's reading of the true `state` at `t` (s), when one is due and not
    /// lost; call after [`Sensors::imu`] of the same sample.
    pub fn absolute(&mut self, t: f64, state: &State) -> Option<Reading> {
        if t + 1e-9 < self.next_measure {
            return None;
        }
        self.next_measure += 1.0 / self.cfg.rate();
        if self.next_measure <= t {
            self.next_measure = t + 1.0 / self.cfg.rate();
        }
        if self.lost(t) {
            self.counts.dropped += 1;
            return None;
        }
        let s = self.scale;
        let reading = match self.cfg.source {
            Source::Truth => return None,
            Source::Mocap => {
                let c = self.cfg.mocap;
                let (ps, qs) = ((c.pos_noise * s).max(1e-9), (c.att_noise * s).max(1e-9));
                Reading::Pose(
                    state.pos_world + self.noise.vector(ps),
                    state.world_from_body * UnitQuaternion::from_scaled_axis(self.noise.vector(qs)),
                )
            }
            Source::Lighthouse => {
                let ps = (self.cfg.lighthouse.pos_noise * s).max(1e-9);
                Reading::Position(state.pos_world + self.noise.vector(ps))
            }
            Source::Flow => {
                let f = self.cfg.flow;
                let r = state.world_from_body.to_rotation_matrix().into_inner();
                let vb = r.transpose() * state.vel_world;
                let h = state.pos_world.z.max(0.0);
                let range = h / r[(2, 2)].max(0.1);
                let vs = (f.velocity_std(h) * s).max(1e-9);
                let rs = (f.range_std(range) * s).max(1e-9);
                Reading::Flow {
                    vel_xy: [
                        vb.x + vs * self.noise.standard(),
                        vb.y + vs * self.noise.standard(),
                    ],
                    range: range + rs * self.noise.standard(),
                }
            }
        };
        self.counts.measurements += 1;
        Some(reading)
    }

    fn lost(&mut self, t: f64) -> bool {
        if self
            .cfg
            .outages
            .iter()
            .any(|o| t >= o[0] && t < o[0] + o[1])
        {
            return true;
        }
        if self.cfg.source == Source::Lighthouse && self.cfg.lighthouse.dropout_rate > 0.0 {
            if t < self.dropout_until {
                return true;
            }
            let l = self.cfg.lighthouse;
            let p = 1.0 - (-l.dropout_rate / l.rate_hz).exp();
            if self.noise.uniform() < p {
                let len = -l.dropout_mean * (1.0 - self.noise.uniform()).ln();
                self.dropout_until = t + len;
                return true;
            }
        }
        false
    }
}
