//! The mixers and frames agree with quadnav-core's rotor layout: DSLPIDControl's PWM mixer turns a
//! positive roll/pitch/yaw torque command into a positive body torque of that axis only; the
//! torque law's wrench survives the vehicle's mixer; world-frame roll/pitch rotated by the yaw
//! give the same thrust direction; and the cascade flies to a point while yawed.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::attitude::{desired_rotation, world_to_yaw_frame};
use quadnav_control::dslpid::{MIXER_MATRIX, PWM2RPM_SCALE};
use quadnav_control::ControllerKind;
use quadnav_core::nalgebra::{UnitQuaternion, Vector3};
use quadnav_core::{RefPoint, Reference, State, Vehicle};

#[test]
fn dsl_mixer_columns_are_body_torques() {
    let v = Vehicle::cf2x();
    let hover = v.hover_rpm(G);
    let delta_pwm = 500.0;
    for axis in 0..3 {
        let rpm: [f64; 4] =
            std::array::from_fn(|i| hover + PWM2RPM_SCALE * MIXER_MATRIX[i][axis] * delta_pwm);
        let (_, tau) = v.wrench_from_rpm(&rpm);
        for other in 0..3 {
            if other == axis {
                assert!(tau[axis] > 0.0, "axis {axis}: {tau:?}");
            } else {
                assert!(
                    tau[other].abs() < 1e-12 * tau[axis].abs().max(1e-12) + 1e-15,
                    "axis {axis} leaks into {other}: {tau:?}"
                );
            }
        }
    }
}

#[test]
fn vehicle_mixer_returns_the_wrench() {
    let v = Vehicle::cf2x();
    let tau = Vector3::new(2e-5, -1e-5, 3e-6);
    let rpm = v.rpm_from_wrench(0.3, &tau, G);
    let (t, back) = v.wrench_from_rpm(&rpm);
    assert!((t - 0.3).abs() < 1e-9);
    assert!((back - tau).norm() < 1e-12, "{back:?}");
}

#[test]
fn roll_pitch_rotated_by_yaw_keep_the_thrust_direction() {
    let (phi_w, theta_w) = (0.02, -0.03);
    let world_z = desired_rotation(phi_w, theta_w, 0.0).column(2).into_owned();
    for yaw in [0.0, 0.4, std::f64::consts::FRAC_PI_2, -2.5, 3.1] {
        let (phi, theta) = world_to_yaw_frame(phi_w, theta_w, yaw);
        let z = desired_rotation(phi, theta, yaw).column(2).into_owned();
        assert!(
            (z - world_z).norm() < 2e-3,
            "yaw {yaw}: {z:?} vs {world_z:?}"
        );
    }
    assert_eq!(world_to_yaw_frame(0.1, 0.2, 0.0), (0.1, 0.2));
}

/// Hold a point with a fixed heading.
struct YawedPoint {
    pos: Vector3<f64>,
    yaw: f64,
}

impl Reference for YawedPoint {
    fn sample(&self, _t: f64) -> RefPoint {
        RefPoint {
            yaw: self.yaw,
            ..RefPoint::at_rest(self.pos)
        }
    }
    fn duration(&self) -> f64 {
        10.0
    }
}

#[test]
fn cascade_reaches_a_point_while_yawed() {
    for yaw in [1.2, -2.0] {
        let r = YawedPoint {
            pos: Vector3::new(0.0, 0.0, 1.0),
            yaw,
        };
        let mut start = State::at_rest(r.pos + Vector3::new(0.4, -0.3, 0.0));
        start.world_from_body = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        for kind in ControllerKind::ALL {
            let c = controller(kind, empty_world());
            let f = fly(c, Arc::new(YawedPoint { pos: r.pos, yaw }), start, 8.0);
            let (_, last) = f.states[f.states.len() - 1];
            let err = (last.pos_world - r.pos).norm();
            let yaw_err = (last.rpy().z - yaw).abs();
            assert!(err < 0.05, "{kind} yaw {yaw}: {err} m off");
            assert!(yaw_err < 0.05, "{kind} yaw {yaw}: heading off by {yaw_err}");
        }
    }
}
