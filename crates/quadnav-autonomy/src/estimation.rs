//! The drone's state estimation: the sensors of `quadnav_sim::sensors` (what is measured, with
//! its noise) feeding the error-state EKF of [`crate::ekf`] (what the drone makes of it), and the
//! filter's consistency measured against the truth the simulator knows (NEES).
//!
//! [`Sensing`] is the pipeline an [`crate::Episode`] runs at every IMU sample: the sensors
//! measure the plant, the estimator fuses, and the controllers get [`Sensing::estimate`]. The
//! filter models each sensor with the noise the scenario gives it (its datasheet), scaled by
//! `noise_scale` like the sensors themselves; the flow deck's noise it models at the height it
//! believes, not the true one.

use std::collections::VecDeque;

use nalgebra::Vector3;
use quadnav_core::{CoreError, State};
use quadnav_sim::sensors::{Reading, SensorCounts, Sensors, SensorsConfig};
use serde::Serialize;

use crate::ekf::{Ekf, Estimator, Mat15, Measurement, NoiseModel, Nominal};

/// χ² quantiles (2.5 % and 97.5 %) for 9 degrees of freedom: a consistent filter's NEES of
/// position, velocity and attitude lies between them 95 % of the time.
pub const NEES9_BAND: (f64, f64) = (2.700, 19.023);

/// How well the estimator did over an episode.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EstimationStats {
    /// IMU samples taken.
    pub imu_samples: u64,
    /// Absolute measurements taken (dropped ones excluded).
    pub measurements: u64,
    /// Absolute measurements lost to dropouts and outages.
    pub dropped: u64,
    /// Measurements the filter fused.
    pub fused: u64,
    /// Measurements the NIS gate rejected.
    pub rejected: u64,
    /// NEES evaluations (one per plant step, at the filter's horizon).
    pub nees_samples: u64,
    /// Mean NEES of position, velocity and attitude (9 degrees of freedom: a consistent filter
    /// averages 9).
    pub nees_mean: f64,
    /// Share of the NEES inside the 95 % χ²(9) band [`NEES9_BAND`].
    pub nees_in_band: f64,
    /// Position σ of the filter at the end (square root of the trace's position part / 3), m.
    pub final_pos_std_m: f64,
    /// Gyro bias estimation error at the end, rad/s.
    pub final_gyro_bias_error: f64,
    /// Accelerometer bias estimation error at the end, m/s².
    pub final_accel_bias_error: f64,
}

/// The sensors and the estimator of one episode.
#[derive(Debug, Clone)]
pub struct Sensing {
    sensors: Sensors,
    gravity: f64,
    est: Estimator,
    /// Time of the last IMU sample, s.
    t: f64,
    /// True states at the last `lag + 1` IMU samples (for NEES at the horizon).
    truth: VecDeque<State>,
    nees_samples: u64,
    nees_sum: f64,
    nees_inside: u64,
}

impl Sensing {
    /// The sensing of `cfg` for a drone starting at `state`, a plant step of `dt` s, gravity
    /// `gravity` (m/s²), drawn from `seed`; `None` for ideal sensing.
    pub fn new(
        cfg: &SensorsConfig,
        dt: f64,
        gravity: f64,
        state: &State,
        seed: u64,
    ) -> Result<Option<Self>, CoreError> {
        let Some((sensors, fix)) = Sensors::new(cfg, dt, gravity, state, seed)? else {
            return Ok(None);
        };
        let h = dt / sensors.substeps() as f64;
        let s = cfg.noise_scale;
        let [sp, sv, sa] = cfg.initial_std;
        let mut cov = Mat15::zeros();
        for k in 0..3 {
            cov[(k, k)] = sp * sp;
            cov[(3 + k, 3 + k)] = sv * sv;
            cov[(6 + k, 6 + k)] = sa * sa;
            cov[(9 + k, 9 + k)] = (cfg.imu.gyro_bias_init * s).powi(2).max(1e-12);
            cov[(12 + k, 12 + k)] = (cfg.imu.accel_bias_init * s).powi(2).max(1e-12);
        }
        let x = Nominal {
            p: fix.pos_world,
            v: fix.vel_world,
            q: fix.world_from_body,
            bg: Vector3::zeros(),
            ba: Vector3::zeros(),
        };
        let model = NoiseModel {
            gyro: (cfg.imu.gyro_noise * s).max(1e-9),
            accel: (cfg.imu.accel_noise * s).max(1e-9),
            gyro_bias_walk: (cfg.imu.gyro_bias_walk * s).max(1e-12),
            accel_bias_walk: (cfg.imu.accel_bias_walk * s).max(1e-12),
        };
        let lag = (cfg.latency() / h).round() as usize;
        let est = Estimator::new(Ekf::new(x, cov, model, gravity), lag);
        let mut truth = VecDeque::with_capacity(lag + 2);
        truth.push_back(*state);
        Ok(Some(Self {
            sensors,
            gravity,
            est,
            t: 0.0,
            truth,
            nees_samples: 0,
            nees_sum: 0.0,
            nees_inside: 0,
        }))
    }

    /// IMU samples per plant step.
    pub fn substeps(&self) -> usize {
        self.sensors.substeps()
    }

    /// The true biases (gyro, accelerometer).
    pub fn true_biases(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.sensors.true_biases()
    }

    /// The sensors.
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// The estimator.
    pub fn estimator(&self) -> &Estimator {
        &self.est
    }

    /// The state the controllers get now.
    pub fn estimate(&self) -> State {
        self.est.estimate(self.sensors.substeps()).0
    }

    /// One IMU sample at time `t` (s) of the true `state`, whose body-frame specific force is
    /// `specific_force` (m/s²), after an interval `h` (s); the absolute sensor measures when due.
    pub fn sample(&mut self, t: f64, h: f64, state: &State, specific_force: &Vector3<f64>) {
        let imu = self.sensors.imu(h, state, specific_force);
        let index = self.est.imu(imu);
        self.t = t;
        self.truth.push_back(*state);
        while self.truth.len() > self.est.horizon().abs_diff(index) as usize + 1 {
            self.truth.pop_front();
        }
        if let Some(reading) = self.sensors.absolute(t, state) {
            let m = self.model(reading);
            self.est.measure(index, m);
        }
    }

    /// A reading as the filter takes it: with the noise it models for it.
    fn model(&self, reading: Reading) -> Measurement {
        let cfg = self.sensors.config();
        let s = cfg.noise_scale;
        match reading {
            Reading::Pose(z, q) => {
                let c = cfg.mocap;
                Measurement::Pose {
                    z,
                    std: (c.pos_noise * s).max(1e-9),
                    q,
                    att_std: (c.att_noise * s).max(1e-9),
                }
            }
            Reading::Position(z) => Measurement::Position {
                z,
                std: (cfg.lighthouse.pos_noise * s).max(1e-9),
            },
            Reading::Flow { vel_xy, range } => {
                let f = cfg.flow;
                let h_est = self.est.ekf().x.p.z.max(0.0);
                Measurement::Flow {
                    vel_xy,
                    vel_std: (f.velocity_std(h_est) * s).max(1e-9),
                    range,
                    range_std: (f.range_std(h_est) * s).max(1e-9),
                }
            }
        }
    }

    /// Evaluates the filter's consistency at its horizon (call once per plant step).
    pub fn evaluate(&mut self) {
        let Some(truth) = self.truth.front() else {
            return;
        };
        if let Some(n) = self.est.ekf().nees(truth) {
            self.nees_samples += 1;
            self.nees_sum += n;
            if n >= NEES9_BAND.0 && n <= NEES9_BAND.1 {
                self.nees_inside += 1;
            }
        }
    }

    /// The statistics so far.
    pub fn stats(&self) -> EstimationStats {
        let SensorCounts {
            imu_samples,
            measurements,
            dropped,
        } = self.sensors.counts();
        let ekf = self.est.ekf();
        let (gyro_bias, accel_bias) = self.sensors.true_biases();
        let mut s = EstimationStats {
            imu_samples,
            measurements,
            dropped,
            fused: self.est.fused(),
            rejected: ekf.rejected(),
            nees_samples: self.nees_samples,
            ..EstimationStats::default()
        };
        if s.nees_samples > 0 {
            s.nees_mean = self.nees_sum / s.nees_samples as f64;
            s.nees_in_band = self.nees_inside as f64 / s.nees_samples as f64;
        }
        s.final_pos_std_m = ((ekf.cov[(0, 0)] + ekf.cov[(1, 1)] + ekf.cov[(2, 2)]) / 3.0).sqrt();
        s.final_gyro_bias_error = (ekf.x.bg - gyro_bias).norm();
        s.final_accel_bias_error = (ekf.x.ba - accel_bias).norm();
        s
    }

    /// Gravity the filter assumes, m/s².
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// Time of the last IMU sample, s.
    pub fn time(&self) -> f64 {
        self.t
    }
}
