//! The paper's cascade as one [`Controller`]: the MPC at its rate (48 Hz) gives thrust deviation
//! u1 and world-frame roll/pitch; every call (240 Hz) the attitude loop rotates them by the
//! measured yaw, adds the hover thrust m·g (tilt-compensated, see `AttitudeConfig`) and turns
//! them into rotor speeds. Between MPC steps the last MPC command is held.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Vector3;
use quadnav_core::vehicle::N_ROTORS;
use quadnav_core::{AttitudeTarget, Command, Reference, SolveInfo, State, Vehicle, World};

use crate::attitude::{desired_rotation, world_to_yaw_frame, AttitudeLoop};
use crate::config::ControllerConfig;
use crate::error::ControlError;
use crate::mpc::Mpc;
use crate::schedule::Schedule;
use crate::{check_inputs, check_rpm, Controller};

/// MPC + attitude PID.
pub struct MpcCascade {
    name: String,
    mpc: Mpc,
    attitude: AttitudeLoop,
    schedule: Schedule,
    period: f64,
    weight: f64,
    /// Last MPC command [u1, φ, θ] (N, rad, rad), world-yaw frame.
    u: [f64; 3],
    yaw_ref: f64,
}

impl MpcCascade {
    /// Builds the cascade (the QP is set up here, once).
    pub fn new(
        cfg: &ControllerConfig,
        vehicle: &Vehicle,
        world: Arc<World>,
    ) -> Result<Self, ControlError> {
        cfg.validate()?;
        let gravity = world.gravity();
        let mpc = Mpc::new(&cfg.mpc, vehicle, world)?;
        let period = mpc.dt();
        Ok(Self {
            name: format!("mpc-{}", mpc.backend_name()),
            mpc,
            attitude: AttitudeLoop::new(&cfg.attitude, vehicle, gravity),
            schedule: Schedule::new(period),
            period,
            weight: vehicle.weight(gravity),
            u: [0.0; 3],
            yaw_ref: 0.0,
        })
    }

    /// The MPC inside (plan, half-spaces, fallback count).
    pub fn mpc(&self) -> &Mpc {
        &self.mpc
    }
}

impl Controller for MpcCascade {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.mpc.reset();
        self.attitude.reset();
        self.schedule.reset();
        self.u = [0.0; 3];
        self.yaw_ref = 0.0;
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
            let out = self.mpc.step(t, state, reference)?;
            let yaw = reference.sample(t).yaw;
            if !yaw.is_finite() {
                return Err(ControlError::NonFiniteReference { t });
            }
            self.u = out.u;
            self.yaw_ref = yaw;
            Some(SolveInfo {
                wall_time: clock.elapsed().as_secs_f64(),
                status: out.status,
                iterations: out.iterations,
            })
        } else {
            None
        };
        let rot = state.world_from_body.to_rotation_matrix().into_inner();
        let (roll, pitch) = world_to_yaw_frame(self.u[1], self.u[2], state.rpy().z);
        let target = desired_rotation(roll, pitch, self.yaw_ref);
        let thrust = self
            .attitude
            .collective_thrust(self.weight + self.u[0], &rot);
        let rpm: [f64; N_ROTORS] = self.attitude.rpm(state, &rot, &target, thrust);
        check_rpm(&rpm, &self.name, t)?;
        Ok(Command {
            rpm,
            target: AttitudeTarget {
                roll: self.u[1],
                pitch: self.u[2],
                yaw: self.yaw_ref,
                thrust,
            },
            solve,
        })
    }

    fn predicted_path(&self) -> Option<&[Vector3<f64>]> {
        Some(self.mpc.predicted_path())
    }

    fn active_half_spaces(&self) -> Option<usize> {
        Some(self.mpc.active_half_spaces())
    }
}
