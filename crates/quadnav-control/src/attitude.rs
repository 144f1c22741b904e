//! The attitude loop under the MPC (240 Hz): desired roll/pitch (world-yaw frame, rotated here
//! by the measured yaw), desired yaw and collective thrust → body torques → rotor speeds.
//! Two laws: a torque-space PD(+I) on the rotation-matrix error followed by the vehicle's mixer
//! (default), or DSLPIDControl's attitude law with its PWM mixer ([`crate::dslpid`]).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use quadnav_core::vehicle::N_ROTORS;
use quadnav_core::{State, Vehicle};

use crate::config::{AttitudeConfig, AttitudeLaw};
use crate::dsl_attitude::{pwm_from_thrust, vee, DslAttitude};

/// Clip of the torque law's attitude-error integral, rad·s.
const TORQUE_INTEGRAL_LIMIT: f64 = 0.5;
/// Tilt compensation never divides by less than this cos φ cos θ (≈ 60° tilt).
const MIN_TILT_COS: f64 = 0.5;

/// Rotates world-frame roll/pitch commands (rad; the MPC's φ, θ with yaw ≈ 0: desired
/// acceleration g·(θ, −φ)) into the frame yawed by `yaw` (rad). Returns (roll, pitch) there.
pub fn world_to_yaw_frame(roll_world: f64, pitch_world: f64, yaw: f64) -> (f64, f64) {
    let (s, c) = yaw.sin_cos();
    (
        c * roll_world + s * pitch_world,
        -s * roll_world + c * pitch_world,
    )
}

/// Desired attitude from roll, pitch, yaw (rad), R = Rz(yaw)·Ry(pitch)·Rx(roll) (the convention
/// of `State::rpy`).
pub fn desired_rotation(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
        .to_rotation_matrix()
        .into_inner()
}

/// Torque-space attitude PD(+I): τ = J·(−kp∘e_R − kd∘ω − ki∘∫e_R) + ω × Jω with
/// e_R = ½ vee(R_dᵀR − RᵀR_d) (Lee et al. 2010), then [`Vehicle::rpm_from_wrench`].
#[derive(Debug, Clone)]
pub struct TorqueAttitude {
    kp: Vector3<f64>,
    kd: Vector3<f64>,
    ki: Vector3<f64>,
    inertia: Vector3<f64>,
    integral: Vector3<f64>,
}

impl TorqueAttitude {
    /// Body torque (N·m) to turn `rot` into `target` given the body rate `omega_body` (rad/s)
    /// and the desired body rate `omega_desired` (rad/s; the damping acts on the rate error, so
    /// that a turning target is followed without lag).
    pub fn torque(
        &mut self,
        dt: f64,
        rot: &Matrix3<f64>,
        target: &Matrix3<f64>,
        omega_body: &Vector3<f64>,
        omega_desired: &Vector3<f64>,
    ) -> Vector3<f64> {
        let e = 0.5 * vee(&(target.transpose() * rot - rot.transpose() * target));
        self.integral = (self.integral + e * dt)
            .map(|v| v.clamp(-TORQUE_INTEGRAL_LIMIT, TORQUE_INTEGRAL_LIMIT));
        let acc = -self.kp.component_mul(&e)
            - self.kd.component_mul(&(omega_body - omega_desired))
            - self.ki.component_mul(&self.integral);
        let jw = self.inertia.component_mul(omega_body);
        self.inertia.component_mul(&acc) + omega_body.cross(&jw)
    }
}

/// The attitude loop of the cascade.
#[derive(Debug, Clone)]
pub struct AttitudeLoop {
    law: Law,
    dt: f64,
    tilt_compensation: bool,
    vehicle: Vehicle,
    /// The vehicle's mixer, computed once.
    mixer: quadnav_core::vehicle::Mixer,
}

#[derive(Debug, Clone)]
enum Law {
    Torque(TorqueAttitude),
    Dsl(DslAttitude),
}

impl AttitudeLoop {
    /// The loop of `cfg` for `vehicle` under gravity `gravity` (m/s²).
    pub fn new(cfg: &AttitudeConfig, vehicle: &Vehicle, gravity: f64) -> Self {
        let law = match cfg.law {
            AttitudeLaw::Torque => Law::Torque(TorqueAttitude {
                kp: cfg.kp.into(),
                kd: cfg.kd.into(),
                ki: cfg.ki.into(),
                inertia: vehicle.inertia_vec(),
                integral: Vector3::zeros(),
            }),
            AttitudeLaw::Dsl => Law::Dsl(DslAttitude::default()),
        };
        Self {
            law,
            dt: 1.0 / cfg.rate_hz,
            tilt_compensation: cfg.tilt_compensation,
            vehicle: vehicle.clone(),
            mixer: vehicle.mixer(gravity),
        }
    }

    /// Zeroes integrators and memories.
    pub fn reset(&mut self) {
        match &mut self.law {
            Law::Torque(t) => t.integral = Vector3::zeros(),
            Law::Dsl(d) => d.reset(),
        }
    }

    /// Collective thrust (N) the loop commands for the vertical force `vertical` (N, m·g + u1):
    /// divided by the measured cos φ cos θ when tilt compensation is on.
    pub fn collective_thrust(&self, vertical: f64, rot: &Matrix3<f64>) -> f64 {
        if self.tilt_compensation {
            vertical / rot[(2, 2)].max(MIN_TILT_COS)
        } else {
            vertical
        }
    }

    /// Rotor speeds (RPM, desaturated by the mixer) for collective `thrust` (N) and attitude
    /// `target`, turning about world z at `yaw_rate` (rad/s; the torque law's feed-forward, the
    /// DSL law ignores it).
    pub fn rpm(
        &mut self,
        state: &State,
        rot: &Matrix3<f64>,
        target: &Matrix3<f64>,
        thrust: f64,
        yaw_rate: f64,
    ) -> [f64; N_ROTORS] {
        match &mut self.law {
            Law::Torque(law) => {
                let omega_d = rot.transpose() * Vector3::new(0.0, 0.0, yaw_rate);
                let tau = law.torque(self.dt, rot, target, &state.omega_body, &omega_d);
                self.mixer.rpm(thrust, &tau)
            }
            Law::Dsl(law) => law.rpm(
                self.dt,
                pwm_from_thrust(thrust, self.vehicle.kf),
                rot,
                &state.rpy(),
                target,
            ),
        }
    }
}
