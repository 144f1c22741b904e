//! The drone's state estimator: an error-state Kalman filter (ESKF) on position, velocity,
//! attitude, gyro bias and accelerometer bias, predicted with every IMU sample and corrected by
//! the absolute sensors (motion capture, Lighthouse-like position, flow deck), as flight stacks
//! do (PX4's EKF2, the Crazyflie's error-state EKF).
//!
//! The equations are those of Solà, *Quaternion kinematics for the error-state Kalman filter*
//! (2017), §5 and §6 (local/right attitude error, true = nominal ⊕ δx with
//! q = q̂ ⊗ Exp(δθ)):
//!
//! ```text
//! nominal:   p ← p + v h + ½ a h²,   v ← v + a h,   q ← q ⊗ Exp((ω_m − b_g) h),
//!            a = R_mid (a_m − b_a) + g (R_mid: the attitude half-way through the sample),
//!            biases constant
//! error:     F = ∂δx⁺/∂δx:  δp ← δp + δv h;  δv ← δv − R [a_m − b_a]× δθ h − R δb_a h;
//!            δθ ← Exp((ω_m − b_g) h)ᵀ δθ − δb_g h;   P ← F P Fᵀ + Q
//! update:    K = P Hᵀ (H P Hᵀ + R)⁻¹,  δx = K y,  P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ (Joseph),
//!            inject δx into the nominal state, reset P ← G P Gᵀ with G_θθ = I − [½ δθ]×.
//! ```
//!
//! Measurements that arrive late (motion capture's latency) are fused exactly: the filter runs
//! on a *delayed horizon* (the newest time all measurements have arrived for), and the estimate
//! the controllers get is the horizon's state predicted forward through the IMU samples since
//! (PX4 EKF2's output predictor, without its complementary correction). The covariance is the
//! horizon's.
//!
//! Written here with nalgebra's fixed-size matrices: no well-kept Rust crate offers an ESKF for
//! this state (the `eskf` crate is unmaintained since 2020 and has no accelerometer bias).

use std::collections::VecDeque;

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use quadnav_core::State;
pub use quadnav_sim::sensors::ImuSample;

/// Error-state dimension: δp, δv, δθ, δb_g, δb_a.
pub const N: usize = 15;
/// 15 × 15 matrix.
pub type Mat15 = SMatrix<f64, N, N>;
/// Error-state vector.
pub type Vec15 = SVector<f64, N>;

/// Innovations whose normalised squared size (NIS) exceeds this are rejected as outliers.
pub const NIS_GATE: f64 = 100.0;

const P: usize = 0;
const V: usize = 3;
const TH: usize = 6;
const BG: usize = 9;
const BA: usize = 12;

/// The filter's noise model: continuous-time densities, as IMU datasheets give them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseModel {
    /// Gyro white noise, rad/s/√Hz.
    pub gyro: f64,
    /// Accelerometer white noise, m/s²/√Hz.
    pub accel: f64,
    /// Gyro bias random walk, rad/s²/√Hz.
    pub gyro_bias_walk: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accel_bias_walk: f64,
}

/// The nominal state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nominal {
    /// Position, m (world).
    pub p: Vector3<f64>,
    /// Velocity, m/s (world).
    pub v: Vector3<f64>,
    /// world_from_body.
    pub q: UnitQuaternion<f64>,
    /// Gyro bias, rad/s.
    pub bg: Vector3<f64>,
    /// Accelerometer bias, m/s².
    pub ba: Vector3<f64>,
}

impl Nominal {
    /// Propagates the nominal state through one IMU sample under gravity `g` (m/s², +z up).
    fn predict(&mut self, s: &ImuSample, g: f64) -> (Vector3<f64>, Vector3<f64>) {
        let h = s.dt;
        let w = s.gyro - self.bg;
        let f = s.accel - self.ba;
        // The sample is the mean over the interval: rotate it with the mid-interval attitude.
        let half = UnitQuaternion::from_scaled_axis(w * (0.5 * h));
        let a = (self.q * half) * f - Vector3::new(0.0, 0.0, g);
        self.p += self.v * h + a * (0.5 * h * h);
        self.v += a * h;
        self.q *= half * half;
        (w, f)
    }
}

/// The error-state Kalman filter at one time.
#[derive(Debug, Clone)]
pub struct Ekf {
    /// Nominal state.
    pub x: Nominal,
    /// Error-state covariance.
    pub cov: Mat15,
    noise: NoiseModel,
    gravity: f64,
    rejected: u64,
}

/// The error-state transition F of one IMU sample: identity but for its blocks
/// F_pv = h·I, F_vθ = −R[f]×h, F_vba = −R h, F_θθ = Exp(ω h)ᵀ, F_θbg = −h·I.
struct Jacobian {
    h: f64,
    v_th: Matrix3<f64>,
    v_ba: Matrix3<f64>,
    th_th: Matrix3<f64>,
}

impl Jacobian {
    /// F·m.
    fn left_mul(&self, m: &Mat15) -> Mat15 {
        let mut out = *m;
        let rows = |i: usize| m.fixed_rows::<3>(i);
        out.fixed_rows_mut::<3>(P)
            .copy_from(&(rows(P) + rows(V) * self.h));
        out.fixed_rows_mut::<3>(V)
            .copy_from(&(rows(V) + self.v_th * rows(TH) + self.v_ba * rows(BA)));
        out.fixed_rows_mut::<3>(TH)
            .copy_from(&(self.th_th * rows(TH) - rows(BG) * self.h));
        out
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl Ekf {
    /// A filter at `x` with covariance `cov`.
    pub fn new(x: Nominal, cov: Mat15, noise: NoiseModel, gravity: f64) -> Self {
        Self {
            x,
            cov,
            noise,
            gravity,
            rejected: 0,
        }
    }

    /// Measurements rejected by the NIS gate so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Prediction with one IMU sample.
    pub fn predict(&mut self, s: &ImuSample) {
        let h = s.dt;
        let r = self.x.q.to_rotation_matrix().into_inner();
        let (w, f) = self.x.predict(s, self.gravity);
        let jac = Jacobian {
            h,
            v_th: -r * skew(&f) * h,
            v_ba: -r * h,
            th_th: UnitQuaternion::from_scaled_axis(w * h)
                .to_rotation_matrix()
                .into_inner()
                .transpose(),
        };
        // F P Fᵀ = (F (F P)ᵀ)ᵀ for symmetric P, F applied block-row-wise (5× fewer operations
        // than the dense products).
        self.cov = jac
            .left_mul(&jac.left_mul(&self.cov).transpose())
            .transpose();
        let n = &self.noise;
        for k in 0..3 {
            self.cov[(V + k, V + k)] += n.accel * n.accel * h;
            self.cov[(TH + k, TH + k)] += n.gyro * n.gyro * h;
            self.cov[(BG + k, BG + k)] += n.gyro_bias_walk * n.gyro_bias_walk * h;
            self.cov[(BA + k, BA + k)] += n.accel_bias_walk * n.accel_bias_walk * h;
        }
    }

    /// Fuses the innovation `y` of a measurement with Jacobian `hx` and noise covariance `r`;
    /// false (and nothing changes) when it fails the NIS gate or the innovation covariance is
    /// singular.
    pub fn update<const M: usize>(
        &mut self,
        y: &SVector<f64, M>,
        hx: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
    ) -> bool {
        let pht = self.cov * hx.transpose();
        let s = hx * pht + r;
        let Some(chol) = s.cholesky() else {
            self.rejected += 1;
            return false;
        };
        let nis = y.dot(&chol.solve(y));
        if !nis.is_finite() || nis > NIS_GATE {
            self.rejected += 1;
            return false;
        }
        let k = pht * chol.inverse();
        let dx: Vec15 = k * y;
        // Joseph form (I − KH) P (I − KH)ᵀ + K R Kᵀ, expanded: P − K(HP) − (HP)ᵀKᵀ + K S Kᵀ.
        let kph = k * pht.transpose();
        self.cov = self.cov - kph - kph.transpose() + k * s * k.transpose();
        self.inject(&dx);
        true
    }

    fn inject(&mut self, dx: &Vec15) {
        let dth: Vector3<f64> = dx.fixed_rows::<3>(TH).into_owned();
        self.x.p += dx.fixed_rows::<3>(P);
        self.x.v += dx.fixed_rows::<3>(V);
        self.x.q *= UnitQuaternion::from_scaled_axis(dth);
        self.x.bg += dx.fixed_rows::<3>(BG);
        self.x.ba += dx.fixed_rows::<3>(BA);
        // Reset G P Gᵀ, G the identity but G_θθ = I − [½δθ]×: only the θ rows and columns.
        let g = Matrix3::identity() - skew(&(dth * 0.5));
        let rows = g * self.cov.fixed_rows::<3>(TH);
        self.cov.fixed_rows_mut::<3>(TH).copy_from(&rows);
        let cols = self.cov.fixed_columns::<3>(TH) * g.transpose();
        self.cov.fixed_columns_mut::<3>(TH).copy_from(&cols);
        self.cov = (self.cov + self.cov.transpose()) * 0.5;
    }

    /// Fuses a position measurement `z` (m, world) with per-axis standard deviation `std`.
    pub fn fuse_position(&mut self, z: &Vector3<f64>, std: f64) -> bool {
        let mut hx = SMatrix::<f64, 3, N>::zeros();
        hx.fixed_view_mut::<3, 3>(0, P)
            .copy_from(&Matrix3::identity());
        let r = Matrix3::identity() * (std * std);
        self.update(&(z - self.x.p), &hx, &r)
    }

    /// Fuses an attitude measurement `q` (world_from_body) with per-axis standard deviation
    /// `std` (rad, in the body frame).
    pub fn fuse_attitude(&mut self, q: &UnitQuaternion<f64>, std: f64) -> bool {
        let y = (self.x.q.inverse() * q).scaled_axis();
        let mut hx = SMatrix::<f64, 3, N>::zeros();
        hx.fixed_view_mut::<3, 3>(0, TH)
            .copy_from(&Matrix3::identity());
        let r = Matrix3::identity() * (std * std);
        self.update(&y, &hx, &r)
    }

    /// Fuses a flow-deck measurement: the body-frame horizontal velocity `vel_xy` (m/s,
    /// standard deviation `vel_std`) and the range to the floor `range` (m, `range_std`),
    /// modelled as the height over cos(tilt).
    pub fn fuse_flow(
        &mut self,
        vel_xy: [f64; 2],
        vel_std: f64,
        range: f64,
        range_std: f64,
    ) -> bool {
        let rt = self.x.q.to_rotation_matrix().into_inner().transpose();
        let vb = rt * self.x.v;
        let r33 = self.x.q.to_rotation_matrix().into_inner()[(2, 2)].max(0.1);
        let y =
            SVector::<f64, 3>::new(vel_xy[0] - vb.x, vel_xy[1] - vb.y, range - self.x.p.z / r33);
        let mut hx = SMatrix::<f64, 3, N>::zeros();
        let dv = rt;
        let dth = skew(&vb);
        for c in 0..3 {
            for row in 0..2 {
                hx[(row, V + c)] = dv[(row, c)];
                hx[(row, TH + c)] = dth[(row, c)];
            }
        }
        hx[(2, P + 2)] = 1.0 / r33;
        let r = SMatrix::<f64, 3, 3>::from_diagonal(&Vector3::new(
            vel_std * vel_std,
            vel_std * vel_std,
            range_std * range_std,
        ));
        self.update(&y, &hx, &r)
    }

    /// Normalised estimation error squared of position, velocity and attitude against the
    /// true `state` (9 degrees of freedom), or `None` if the covariance block is singular.
    pub fn nees(&self, state: &State) -> Option<f64> {
        let mut e = SVector::<f64, 9>::zeros();
        e.fixed_rows_mut::<3>(0)
            .copy_from(&(state.pos_world - self.x.p));
        e.fixed_rows_mut::<3>(3)
            .copy_from(&(state.vel_world - self.x.v));
        e.fixed_rows_mut::<3>(6)
            .copy_from(&(self.x.q.inverse() * state.world_from_body).scaled_axis());
        let p9: SMatrix<f64, 9, 9> = self.cov.fixed_view::<9, 9>(0, 0).into_owned();
        let chol = p9.cholesky()?;
        Some(e.dot(&chol.solve(&e)))
    }
}

/// A measurement of an absolute sensor, taken at one IMU sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurement {
    /// Position, m, with its standard deviation.
    Position {
        /// Measured position.
        z: Vector3<f64>,
        /// Per-axis σ, m.
        std: f64,
    },
    /// Motion capture: position and attitude.
    Pose {
        /// Measured position.
        z: Vector3<f64>,
        /// Per-axis σ, m.
        std: f64,
        /// Measured attitude.
        q: UnitQuaternion<f64>,
        /// Per-axis σ, rad.
        att_std: f64,
    },
    /// Flow deck: body horizontal velocity and range.
    Flow {
        /// Body-frame x, y velocity, m/s.
        vel_xy: [f64; 2],
        /// Its σ, m/s.
        vel_std: f64,
        /// Range to the floor, m.
        range: f64,
        /// Its σ, m.
        range_std: f64,
    },
}

/// The filter on a delayed horizon plus its output predictor.
#[derive(Debug, Clone)]
pub struct Estimator {
    ekf: Ekf,
    lag: usize,
    /// IMU samples newer than the horizon (at most `lag`).
    recent: VecDeque<ImuSample>,
    /// Measurements not fused yet, with the index of the IMU sample they were taken at.
    pending: VecDeque<(u64, Measurement)>,
    /// Index of the last IMU sample the horizon has been predicted with.
    horizon: u64,
    /// Index of the newest IMU sample.
    newest: u64,
    fused: u64,
    /// The newest gyro samples (at most [`GYRO_KEPT`]), oldest first.
    gyro: VecDeque<Vector3<f64>>,
}

/// Gyro samples kept for the rate the controllers get.
pub const GYRO_KEPT: usize = 64;

impl Estimator {
    /// An estimator starting from `ekf` whose measurements arrive `lag` IMU samples late.
    pub fn new(ekf: Ekf, lag: usize) -> Self {
        Self {
            ekf,
            lag,
            recent: VecDeque::with_capacity(lag + 1),
            pending: VecDeque::new(),
            horizon: 0,
            newest: 0,
            fused: 0,
            gyro: VecDeque::with_capacity(GYRO_KEPT),
        }
    }

    /// The filter at the horizon.
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }

    /// Measurements fused so far.
    pub fn fused(&self) -> u64 {
        self.fused
    }

    /// IMU sample index the horizon stands at (0: the initial state).
    pub fn horizon(&self) -> u64 {
        self.horizon
    }

    /// Takes the next IMU sample (its index is returned).
    pub fn imu(&mut self, s: ImuSample) -> u64 {
        self.newest += 1;
        if self.gyro.len() == GYRO_KEPT {
            self.gyro.pop_front();
        }
        self.gyro.push_back(s.gyro);
        self.recent.push_back(s);
        while self.recent.len() > self.lag {
            let Some(old) = self.recent.pop_front() else {
                break;
            };
            self.ekf.predict(&old);
            self.horizon += 1;
            self.fuse_due();
        }
        self.newest
    }

    /// Queues a measurement taken at IMU sample `index` (it is fused once the horizon gets
    /// there; one taken before the horizon is fused at once).
    pub fn measure(&mut self, index: u64, m: Measurement) {
        self.pending.push_back((index, m));
        self.fuse_due();
    }

    fn fuse_due(&mut self) {
        while let Some(&(i, m)) = self.pending.front() {
            if i > self.horizon {
                break;
            }
            self.pending.pop_front();
            let ok = match m {
                Measurement::Position { z, std } => self.ekf.fuse_position(&z, std),
                Measurement::Pose { z, std, q, att_std } => {
                    let a = self.ekf.fuse_position(&z, std);
                    let b = self.ekf.fuse_attitude(&q, att_std);
                    a || b
                }
                Measurement::Flow {
                    vel_xy,
                    vel_std,
                    range,
                    range_std,
                } => self.ekf.fuse_flow(vel_xy, vel_std, range, range_std),
            };
            if ok {
                self.fused += 1;
            }
        }
    }

    /// The current estimate: the horizon's nominal state predicted through the recent IMU
    /// samples; the angular rate is the mean bias-corrected gyro over the last `last` samples
    /// (at most [`GYRO_KEPT`]).
    pub fn estimate(&self, last: usize) -> (State, Nominal) {
        let mut x = self.ekf.x;
        for s in &self.recent {
            x.predict(s, self.ekf.gravity);
        }
        let n = last.clamp(1, GYRO_KEPT).min(self.gyro.len());
        let gyro = if n == 0 {
            x.bg
        } else {
            self.gyro.iter().rev().take(n).sum::<Vector3<f64>>() / n as f64
        };
        (
            State {
                pos_world: x.p,
                vel_world: x.v,
                world_from_body: x.q,
                omega_body: gyro - x.bg,
            },
            x,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise() -> NoiseModel {
        NoiseModel {
            gyro: 2.4e-4,
            accel: 1.7e-3,
            gyro_bias_walk: 2e-5,
            accel_bias_walk: 3e-3,
        }
    }

    fn start(cov: f64) -> Ekf {
        Ekf::new(
            Nominal {
                p: Vector3::zeros(),
                v: Vector3::zeros(),
                q: UnitQuaternion::identity(),
                bg: Vector3::zeros(),
                ba: Vector3::zeros(),
            },
            Mat15::identity() * cov,
            noise(),
            9.8,
        )
    }

    #[test]
    fn a_level_hover_with_exact_imu_stays_put() {
        let mut e = start(1e-4);
        let s = ImuSample {
            gyro: Vector3::zeros(),
            accel: Vector3::new(0.0, 0.0, 9.8),
            dt: 1e-3,
        };
        for _ in 0..1000 {
            e.predict(&s);
        }
        assert!(e.x.p.norm() < 1e-12 && e.x.v.norm() < 1e-12);
        // Uncertainty grows without measurements...
        assert!(e.cov[(0, 0)] > 1e-4);
        // ...and shrinks with one.
        let before = e.cov[(0, 0)];
        assert!(e.fuse_position(&Vector3::new(0.001, 0.0, 0.0), 1e-3));
        assert!(e.cov[(0, 0)] < before);
        assert!(e.x.p.x > 0.0);
    }

    #[test]
    fn the_blockwise_propagation_equals_the_dense_product() {
        let jac = Jacobian {
            h: 1e-3,
            v_th: Matrix3::new(0.1, -0.2, 0.3, 0.4, 0.5, -0.6, 0.7, 0.8, 0.9),
            v_ba: Matrix3::new(-1e-3, 2e-4, 0.0, 0.0, -1e-3, 3e-4, 1e-4, 0.0, -1e-3),
            th_th: UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.02, 0.03))
                .to_rotation_matrix()
                .into_inner(),
        };
        let f = jac.left_mul(&Mat15::identity());
        let a = Mat15::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.5);
        let p = a * a.transpose() + Mat15::identity();
        let dense = f * p * f.transpose();
        let blocks = jac.left_mul(&jac.left_mul(&p).transpose()).transpose();
        assert!(
            (dense - blocks).amax() < 1e-12,
            "{}",
            (dense - blocks).amax()
        );
        assert_eq!(f[(0, 3)], 1e-3);
        assert_eq!(f[(6, 9)], -1e-3);
    }

    #[test]
    fn the_gate_rejects_an_outlier() {
        let mut e = start(1e-6);
        assert!(!e.fuse_position(&Vector3::new(5.0, 0.0, 0.0), 1e-3));
        assert_eq!(e.rejected(), 1);
        assert_eq!(e.x.p, Vector3::zeros());
    }

    #[test]
    fn the_rate_is_the_gyro_mean_with_or_without_latency() {
        for lag in [0, 5] {
            let mut est = Estimator::new(start(1e-6), lag);
            for k in 0..8 {
                est.imu(ImuSample {
                    gyro: Vector3::new(k as f64, 0.0, 0.0),
                    accel: Vector3::new(0.0, 0.0, 9.8),
                    dt: 1e-3,
                });
            }
            // Mean of the last four samples: (4 + 5 + 6 + 7) / 4.
            let (s, _) = est.estimate(4);
            assert!(
                (s.omega_body.x - 5.5).abs() < 1e-12,
                "lag {lag}: {}",
                s.omega_body.x
            );
        }
    }

    #[test]
    fn late_measurements_are_fused_at_their_time() {
        // Constant velocity 1 m/s along x (specific force cancels gravity); the position
        // measurement taken at sample 10 arrives with a lag of 5 samples.
        let mut ekf = start(1e-6);
        ekf.x.v = Vector3::new(1.0, 0.0, 0.0);
        let mut est = Estimator::new(ekf, 5);
        let s = ImuSample {
            gyro: Vector3::zeros(),
            accel: Vector3::new(0.0, 0.0, 9.8),
            dt: 0.01,
        };
        for _ in 0..10 {
            est.imu(s);
        }
        assert_eq!(est.horizon(), 5);
        // The truth at sample 10 is x = 0.1; measure exactly that.
        est.measure(
            10,
            Measurement::Position {
                z: Vector3::new(0.1, 0.0, 0.0),
                std: 1e-3,
            },
        );
        assert_eq!(est.fused(), 0);
        for _ in 0..5 {
            est.imu(s);
        }
        assert_eq!(est.fused(), 1);
        let (now, _) = est.estimate(1);
        assert!((now.pos_world.x - 0.15).abs() < 1e-9, "{}", now.pos_world.x);
    }
}
