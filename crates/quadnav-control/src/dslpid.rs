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
pub use crate::dsl_attitude::{
    pwm_from_thrust, vee, DslAttitude, ATT_INTEGRAL_LIMIT, ATT_INTEGRAL_LIMIT_RP, D_COEFF_TOR,
    I_COEFF_TOR, MAX_PWM, MIN_PWM, MIXER_MATRIX, PWM2RPM_CONST, PWM2RPM_SCALE, P_COEFF_TOR,
    TORQUE_LIMIT,
};
use crate::error::ControlError;
use crate::schedule::Schedule;
use crate::{check_inputs, check_rpm, Controller};

// Position gains and clamps of gym_pybullet_drones/control/DSLPIDControl.py (SPEC §6); the
// attitude law's are in `dsl_attitude`.
/// Position P gains `P_COEFF_FOR`, N/m.
pub const P_COEFF_FOR: [f64; 3] = [0.4, 0.4, 1.25];
/// Position I gains `I_COEFF_FOR`, N/(m·s).
pub const I_COEFF_FOR: [f64; 3] = [0.05, 0.05, 0.05];
/// Position D gains `D_COEFF_FOR`, N/(m/s).
pub const D_COEFF_FOR: [f64; 3] = [0.2, 0.2, 0.5];
/// Clip of the position integral on x and y, m·s.
pub const POS_INTEGRAL_LIMIT_XY: f64 = 2.0;
/// Clip of the position integral on z, m·s.
pub const POS_INTEGRAL_LIMIT_Z: f64 = 0.15;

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
