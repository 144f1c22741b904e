//! DSLPIDControl's attitude law (gym-pybullet-drones' `DSLPIDControl._dslPIDAttitudeControl`):
//! the attitude PID on the rotation-matrix error with its gains, limits and PWM mixer, and the
//! thrust → PWM and PWM → RPM maps. The baseline (`dslpid`) flies it, and the MPC's attitude loop
//! can use it (`[controller.attitude] law = "dsl"`); it belongs to neither.

use nalgebra::{Matrix3, Vector3};
use quadnav_core::vehicle::N_ROTORS;

// Gains and clamps of gym_pybullet_drones/control/DSLPIDControl.py (SPEC §6).
/// Attitude P gains `P_COEFF_TOR`, PWM per unit of rotation error.
pub const P_COEFF_TOR: [f64; 3] = [70000.0, 70000.0, 60000.0];
/// Attitude I gains `I_COEFF_TOR`.
pub const I_COEFF_TOR: [f64; 3] = [0.0, 0.0, 500.0];
/// Attitude D gains `D_COEFF_TOR`, PWM per rad/s.
pub const D_COEFF_TOR: [f64; 3] = [20000.0, 20000.0, 12000.0];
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
