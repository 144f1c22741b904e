//! A faithful port of gym-pybullet-drones' `DSLPIDControl`
//! (`gym_pybullet_drones/control/DSLPIDControl.py`, SPEC §6): a position PID producing a target
//! force, thrust = that force projected on the current body z, desired attitude from the force
//! direction and the desired yaw, then an attitude PID on the rotation-matrix error whose D term
//! differentiates the Euler angles, a PWM mixer and the PWM → RPM conversion, with every clip of
//! the original. Both loops run at the control rate (48 Hz), the RPMs being held in between, as
//! gym-pybullet-drones does with `ctrl_every_n_steps`.
//!
//! Kept quirks: the D term is (rpy − last_rpy)/dt with no angle wrapping and last_rpy = 0 after
//! a reset; the torque is in PWM units. The original's Euler round trip (`as_euler('XYZ')` then
//! `from_euler('XYZ')`, with its `w,x,y,z` relabelling that cancels out) is the identity and is
//! skipped: the target rotation is used directly.

use std::time::Instant;

use nalgebra::{Matrix3, Rotation3, Vector3};
use quadnav_core::vehicle::N_ROTORS;
use quadnav_core::{AttitudeTarget, Command, Reference, SolveInfo, SolveStatus, State, Vehicle};

use crate::config::PidConfig;
use crate::error::ControlError;
use crate::schedule::Schedule;
use crate::{check_inputs, check_rpm, Controller};

// Gains and clamps of gym_pybullet_drones/control/DSLPIDControl.py (SPEC §6).
/// Position P gains `P_COEFF_FOR`, N/m.
pub const P_COEFF_FOR: [f64; 3] = [0.4, 0.4, 1.25];
/// Position I gains `I_COEFF_FOR`, N/(m·s).
pub const I_COEFF_FOR: [f64; 3] = [0.05, 0.05, 0.05];
/// Position D gains `D_COEFF_FOR`, N/(m/s).
pub const D_COEFF_FOR: [f64; 3] = [0.2, 0.2, 0.5];
/// Attitude P gains `P_COEFF_TOR`, PWM per unit of rotation error.
pub const P_COEFF_TOR: [f64; 3] = [70000.0, 70000.0, 60000.0];
/// Attitude I gains `I_COEFF_TOR`.
pub const I_COEFF_TOR: [f64; 3] = [0.0, 0.0, 500.0];
/// Attitude D gains `D_COEFF_TOR`, PWM per rad/s.
pub const D_COEFF_TOR: [f64; 3] = [20000.0, 20000.0, 12000.0];
/// Clip of the position integral on x and y, m·s.
pub const POS_INTEGRAL_LIMIT_XY: f64 = 2.0;
/// Clip of the position integral on z, m·s.
pub const POS_INTEGRAL_LIMIT_Z: f64 = 0.15;
/// Clip of the attitude integral (yaw), rad·s.
pub const ATT_INTEGRAL_LIMIT: f64 = 1500.0;
/// Clip of the attitude integral on roll and pitch, rad·s.
pub const ATT_INTEGRAL_LIMIT_RP: f64 = 1.0;
/// Clip of the target torques, PWM.
pub const TORQUE_LIMIT: f64 = 3200.0;
/// `PWM2RPM_SCALE`, RPM per PWM.
pub const PWM2RPM_SCALE: f64 = 0.2685;
/// `PWM2RPM_CONST`, RPM.
pub const PWM2RPM_CONST: f64 = 4070.3;
/// `MIN_PWM`.
pub const MIN_PWM: f64 = 20000.0;
/// `MAX_PWM`.
pub const MAX_PWM: f64 = 65535.0;
/// `MIXER_MATRIX` for cf2x: PWM of rotor i = thrust + row_i · (roll, pitch, yaw torque).
pub const MIXER_MATRIX: [[f64; 3]; N_ROTORS] = [
    [-0.5, -0.5, -1.0],
    [-0.5, 0.5, 1.0],
    [0.5, 0.5, -1.0],
    [0.5, -0.5, 1.0],
];

/// Collective thrust T (N) → the PWM of the original: (sqrt(T / (4 kf)) − const) / scale.
pub fn pwm_from_thrust(thrust: f64, kf: f64) -> f64 {
    ((thrust.max(0.0) / (4.0 * kf)).sqrt() - PWM2RPM_CONST) / PWM2RPM_SCALE
}

/// Unskew a (near) skew-symmetric matrix: [M₂₁, M₀₂, M₁₀].
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// The attitude half of DSLPIDControl (`_dslPIDAttitudeControl`).
#[derive(Debug, Clone, Default)]
pub struct DslAttitude {
    last_rpy: Vector3<f64>,
    integral_rpy_e: Vector3<f64>,
}

impl DslAttitude {
    /// Zeroes the integral and the last Euler angles.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Rotor speeds (RPM) for the collective `thrust_pwm`, the current attitude `rot` and Euler
    /// angles `rpy` (rad), and the target attitude `target`; `dt` is the loop period, s.
    pub fn rpm(
        &mut self,
        dt: f64,
        thrust_pwm: f64,
        rot: &Matrix3<f64>,
        rpy: &Vector3<f64>,
        target: &Matrix3<f64>,
    ) -> [f64; N_ROTORS] {
        let rot_e = vee(&(target.transpose() * rot - rot.transpose() * target));
        // target_rpy_rates = 0, as every gym-pybullet-drones example passes.
        let rpy_rates_e = -(rpy - self.last_rpy) / dt;
        self.last_rpy = *rpy;
        self.integral_rpy_e -= rot_e * dt;
        for i in 0..3 {
            let lim = if i < 2 {
                ATT_INTEGRAL_LIMIT_RP
            } else {
                ATT_INTEGRAL_LIMIT
            };
            self.integral_rpy_e[i] = self.integral_rpy_e[i].clamp(-lim, lim);
        }
        let torque: [f64; 3] = std::array::from_fn(|i| {
            (-P_COEFF_TOR[i] * rot_e[i]
                + D_COEFF_TOR[i] * rpy_rates_e[i]
                + I_COEFF_TOR[i] * self.integral_rpy_e[i])
                .clamp(-TORQUE_LIMIT, TORQUE_LIMIT)
        });
        MIXER_MATRIX.map(|row| {
            let pwm = thrust_pwm + row[0] * torque[0] + row[1] * torque[1] + row[2] * torque[2];
            PWM2RPM_SCALE * pwm.clamp(MIN_PWM, MAX_PWM) + PWM2RPM_CONST
        })
    }
}

/// What the baseline is given of the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PidMode {
    /// Target position only (the stock gym-pybullet-drones example).
    Position,
    /// Target position and target velocity.
    PositionVelocity,
}

/// Guards the force-direction normalisations against a zero vector.
const DIRECTION_EPS: f64 = 1e-12;

/// gym-pybullet-drones' DSLPIDControl as a [`Controller`].
#[derive(Debug, Clone)]
pub struct DslPid {
    mode: PidMode,
    name: &'static str,
    kf: f64,
    weight: f64,
    period: f64,
    hover_rpm: f64,
    schedule: Schedule,
    integral_pos_e: Vector3<f64>,
    attitude: DslAttitude,
    rpm: [f64; N_ROTORS],
    target: AttitudeTarget,
}

impl DslPid {
    /// The baseline for `vehicle` under gravity `gravity` (m/s²).
    pub fn new(
        mode: PidMode,
        cfg: &PidConfig,
        vehicle: &Vehicle,
        gravity: f64,
    ) -> Result<Self, ControlError> {
        cfg.validate("controller.pid")?;
        let hover = vehicle.hover_rpm(gravity);
        Ok(Self {
            mode,
            name: match mode {
                PidMode::Position => "pid",
                PidMode::PositionVelocity => "pid-vel",
            },
            kf: vehicle.kf,
            weight: vehicle.weight(gravity),
            period: 1.0 / cfg.rate_hz,
            hover_rpm: hover,
            schedule: Schedule::new(1.0 / cfg.rate_hz),
            integral_pos_e: Vector3::zeros(),
            attitude: DslAttitude::default(),
            rpm: [hover; N_ROTORS],
            target: AttitudeTarget::default(),
        })
    }

    /// `_dslPIDPositionControl`: collective thrust (N) and target rotation (world from body).
    fn position(
        &mut self,
        state: &State,
        rot: &Matrix3<f64>,
        target_pos: &Vector3<f64>,
        target_vel: &Vector3<f64>,
        target_yaw: f64,
    ) -> (f64, Matrix3<f64>) {
        let dt = self.period;
        let pos_e = target_pos - state.pos_world;
        let vel_e = target_vel - state.vel_world;
        self.integral_pos_e += pos_e * dt;
        for i in 0..3 {
            let lim = if i < 2 {
                POS_INTEGRAL_LIMIT_XY
            } else {
                POS_INTEGRAL_LIMIT_Z
            };
            self.integral_pos_e[i] = self.integral_pos_e[i].clamp(-lim, lim);
        }
        let target_thrust = Vector3::from(P_COEFF_FOR).component_mul(&pos_e)
            + Vector3::from(I_COEFF_FOR).component_mul(&self.integral_pos_e)
            + Vector3::from(D_COEFF_FOR).component_mul(&vel_e)
            + Vector3::new(0.0, 0.0, self.weight);
        let scalar_thrust = target_thrust.dot(&rot.column(2)).max(0.0);
        let z = if target_thrust.norm() > DIRECTION_EPS {
            target_thrust.normalize()
        } else {
            Vector3::z()
        };
        let x_c = Vector3::new(target_yaw.cos(), target_yaw.sin(), 0.0);
        let y_raw = z.cross(&x_c);
        let y = if y_raw.norm() > DIRECTION_EPS {
            y_raw.normalize()
        } else {
            Vector3::y()
        };
        let x = y.cross(&z);
        (scalar_thrust, Matrix3::from_columns(&[x, y, z]))
    }
}

impl Controller for DslPid {
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn name(&self) -> &str {
        self.name
    }

    fn reset(&mut self) {
        self.schedule.reset();
        self.integral_pos_e = Vector3::zeros();
        self.attitude.reset();
        self.rpm = [self.hover_rpm; N_ROTORS];
        self.target = AttitudeTarget::default();
    }

    fn control_period(&self) -> f64 {
        self.period
    }

    fn update(
        &mut self,
        t: f64,
        state: &State,
        reference: &dyn Reference,
    ) -> Result<Command, ControlError> {
        check_inputs(t, state)?;
        let solve = if self.schedule.due(t) {
            let clock = Instant::now();
            let r = reference.sample(t);
            if !(r.pos.iter().chain(r.vel.iter()).all(|v| v.is_finite()) && r.yaw.is_finite()) {
                return Err(ControlError::NonFiniteReference { t });
            }
            let target_vel = match self.mode {
                PidMode::Position => Vector3::zeros(),
                PidMode::PositionVelocity => r.vel,
            };
            let rot = state.world_from_body.to_rotation_matrix().into_inner();
            let (thrust, target_rot) = self.position(state, &rot, &r.pos, &target_vel, r.yaw);
            let rpm = self.attitude.rpm(
                self.period,
                pwm_from_thrust(thrust, self.kf),
                &rot,
                &state.rpy(),
                &target_rot,
            );
            check_rpm(&rpm, self.name, t)?;
            self.rpm = rpm;
            let (roll, pitch, yaw) = Rotation3::from_matrix_unchecked(target_rot).euler_angles();
            self.target = AttitudeTarget {
                roll,
                pitch,
                yaw,
                thrust,
            };
            Some(SolveInfo {
                wall_time: clock.elapsed().as_secs_f64(),
                status: SolveStatus::NotApplicable,
                iterations: 0,
            })
        } else {
            None
        };
        Ok(Command {
            rpm: self.rpm,
            target: self.target,
            solve,
        })
    }
}
