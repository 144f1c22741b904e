//! The paper's cascade as one [`Controller`]: the MPC at its rate (48 Hz) gives thrust deviation
//! u1 and world-frame roll/pitch, and the heading reference is updated ([`YawMode`]: fixed, along
//! the path, or looking ahead; rate-limited); every call (240 Hz) the attitude loop rotates the
//! tilt into the frame of the desired heading (so that the thrust points where the MPC asked
//! whatever the yaw), adds the hover thrust m·g (tilt-compensated, see `AttitudeConfig`) and turns
//! them into rotor speeds. Between MPC steps the last MPC command is held.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Vector3;
use quadnav_core::vehicle::N_ROTORS;
use quadnav_core::{
    AttitudeTarget, Command, Observation, Reference, SolveInfo, State, Tracked, Vehicle, World,
};

use crate::attitude::{desired_rotation, world_to_yaw_frame, AttitudeLoop};
use crate::config::ReactiveConfig;
use crate::config::{ControllerConfig, YawMode};
use crate::error::ControlError;
use crate::mpc::Mpc;
use crate::reactive;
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
    /// Last MPC command [u1, φ, θ] (N, rad, rad), world frame.
    u: [f64; 3],
    yaw_ref: f64,
    /// Rate of the heading reference over the last MPC period, rad/s.
    yaw_rate: f64,
    yaw: YawMode,
    look_ahead: f64,
    yaw_rate_max: f64,
    /// The heading reference has been set once (the first step jumps to it).
    yaw_set: bool,
    reactive: ReactiveConfig,
    radius: f64,
    gravity: f64,
    tilt_max: f64,
    tilt_mapping: crate::config::TiltMapping,
    mass: f64,
    activations: usize,
    disturbance_tau: f64,
    /// Estimated unmodelled acceleration, m/s² (world).
    disturbance: Vector3<f64>,
    /// Velocity and the model's acceleration of the applied input at the last MPC tick.
    last_tick: Option<(Vector3<f64>, Vector3<f64>)>,
}

/// Below this reference speed (m/s) or look-ahead distance (m) the heading is held.
const YAW_HOLD: f64 = 0.05;

/// `a` moved by the multiple of 2π that brings it nearest to `b`.
fn unwrap_near(a: f64, b: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a + ((b - a) / tau).round() * tau
}

impl MpcCascade {
    /// The model's acceleration for input `u`, m/s² (world): a = (g·θ, −g·φ, u1/m).
    fn model_acceleration(&self, u: &[f64; 3]) -> Vector3<f64> {
        Vector3::new(self.gravity * u[2], -self.gravity * u[1], u[0] / self.mass)
    }

    /// Updates the disturbance estimate from the velocity change since the last MPC tick (one
    /// control period earlier) and shifts the MPC's input to cancel it: the tilts within
    /// `tilt_max`, the thrust up to what the motors give (the attitude loop's mixer clips it).
    fn cancel_disturbance(&mut self, state: &State) {
        let v = state.vel_world;
        if let Some((v0, a0)) = self.last_tick {
            let residual = (v - v0) / self.period - a0;
            if residual.iter().all(|x| x.is_finite()) {
                let alpha = (self.period / self.disturbance_tau).min(1.0);
                self.disturbance += (residual - self.disturbance) * alpha;
            }
        }
        let d = self.disturbance;
        let g = self.gravity;
        let tilt = self.tilt_max;
        self.u[0] -= self.mass * d.z;
        self.u[1] = (self.u[1] + d.y / g).clamp(-tilt, tilt);
        self.u[2] = (self.u[2] - d.x / g).clamp(-tilt, tilt);
        let applied = self.model_acceleration(&self.u);
        self.last_tick = Some((v, applied));
    }

    /// Builds the cascade (the QP is set up here, once) for the static obstacles of `world`
    /// and the observed ones of `tracked` (see [`Mpc::new`]).
    pub fn new(
        cfg: &ControllerConfig,
        vehicle: &Vehicle,
        world: Arc<World>,
        tracked: Vec<Tracked>,
    ) -> Result<Self, ControlError> {
        cfg.validate()?;
        let gravity = world.gravity();
        let mpc = Mpc::new(&cfg.mpc, vehicle, world, tracked, &cfg.prediction)?;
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
            yaw_rate: 0.0,
            yaw: cfg.yaw,
            look_ahead: cfg.yaw_look_ahead,
            yaw_rate_max: cfg.yaw_rate_max,
            yaw_set: false,
            reactive: cfg.reactive.clone(),
            radius: vehicle.collision_radius,
            gravity,
            tilt_max: cfg.mpc.tilt_max,
            tilt_mapping: cfg.mpc.tilt_mapping,
            mass: vehicle.mass,
            activations: 0,
            disturbance_tau: cfg.mpc.disturbance_tau,
            disturbance: Vector3::zeros(),
            last_tick: None,
        })
    }

    /// The heading to fly at `t` (rad): the mode's target, unwrapped next to the previous
    /// heading and moved towards it at most `yaw_rate_max`·period.
    fn heading(&self, t: f64, reference: &dyn Reference) -> f64 {
        let r = reference.sample(t);
        let target = match self.yaw {
            YawMode::Fixed => Some(r.yaw),
            YawMode::Path => {
                let v = r.vel.xy();
                (v.norm() > YAW_HOLD).then(|| v.y.atan2(v.x))
            }
            YawMode::LookAhead => {
                let d = (reference.sample(t + self.look_ahead).pos - r.pos).xy();
                (d.norm() > YAW_HOLD).then(|| d.y.atan2(d.x))
            }
        };
        let Some(target) = target.filter(|y| y.is_finite()) else {
            return self.yaw_ref;
        };
        if !self.yaw_set {
            return target;
        }
        let target = unwrap_near(target, self.yaw_ref);
        let step = self.yaw_rate_max * self.period;
        self.yaw_ref + (target - self.yaw_ref).clamp(-step, step)
    }

    /// The MPC inside (plan, half-spaces, fallback count).
    pub fn mpc(&self) -> &Mpc {
        &self.mpc
    }

    /// MPC ticks at which the reactive safety layer replaced the command, since the last reset.
    pub fn reactive_activations(&self) -> usize {
        self.activations
    }
}

impl MpcCascade {
    /// The reactive layer (see [`crate::reactive`]): replaces the horizontal command when ORCA
    /// finds the MPC's planned velocity unsafe.
    fn react(&mut self, t: f64, state: &State) {
        let k = (self.reactive.look_ahead / self.period).round() as usize;
        let preferred = self.mpc.planned_velocity(k.max(1));
        let r = reactive::safe_velocity(
            &self.reactive,
            t,
            state,
            self.radius,
            &preferred,
            self.mpc.predictor(),
            self.mpc.predicted_path(),
            self.period,
        );
        if !r.active {
            return;
        }
        let mut a = (r.safe_velocity - Vector3::new(state.vel_world.x, state.vel_world.y, 0.0))
            / self.reactive.response_time;
        let a_max = self.gravity * self.tilt_max.tan();
        if a.norm() > a_max {
            a *= a_max / a.norm();
        }
        // The MPC's model: v̇x = g·θ, v̇y = −g·φ.
        self.u[2] = (a.x / self.gravity).clamp(-self.tilt_max, self.tilt_max);
        self.u[1] = (-a.y / self.gravity).clamp(-self.tilt_max, self.tilt_max);
        self.activations += 1;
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
        self.yaw_rate = 0.0;
        self.yaw_set = false;
        self.activations = 0;
        self.disturbance = Vector3::zeros();
        self.last_tick = None;
    }

    fn observe(&mut self, observations: &[Observation]) {
        self.mpc.observe(observations);
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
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
            if !reference.sample(t).yaw.is_finite() {
                return Err(ControlError::NonFiniteReference { t });
            }
            self.u = out.u;
            if self.disturbance_tau > 0.0 {
                self.cancel_disturbance(state);
            }
            if self.reactive.enabled {
                self.react(t, state);
                let applied = self.model_acceleration(&self.u);
                if let Some(tick) = &mut self.last_tick {
                    tick.1 = applied;
                }
            }
            let heading = self.heading(t, reference);
            self.yaw_rate = if self.yaw_set {
                (heading - self.yaw_ref) / self.period
            } else {
                0.0
            };
            self.yaw_ref = heading;
            self.yaw_set = true;
            Some(SolveInfo {
                wall_time: clock.elapsed().as_secs_f64(),
                status: out.status,
                iterations: out.iterations,
            })
        } else {
            None
        };
        let rot = state.world_from_body.to_rotation_matrix().into_inner();
        // The desired attitude is Rz(ψ_ref)·Ry(θ_b)·Rx(φ_b): its thrust axis points along the
        // world-frame tilt (φ, θ) when that tilt is expressed in the ψ_ref frame.
        let (roll, pitch) = match self.tilt_mapping {
            crate::config::TiltMapping::SmallAngle => {
                world_to_yaw_frame(self.u[1], self.u[2], self.yaw_ref)
            }
            crate::config::TiltMapping::Exact => {
                // The model's accelerations, in the heading frame: a_x' = g·θ', a_y' = −g·φ'.
                let (r, p) = world_to_yaw_frame(self.u[1], self.u[2], self.yaw_ref);
                let g = self.gravity;
                let (ax, ay) = (g * p, -g * r);
                let az = (g + self.u[0] / self.mass).max(0.1 * g);
                ((-ay).atan2((ax * ax + az * az).sqrt()), ax.atan2(az))
            }
        };
        let target = desired_rotation(roll, pitch, self.yaw_ref);
        let thrust = self
            .attitude
            .collective_thrust(self.weight + self.u[0], &rot);
        let rpm: [f64; N_ROTORS] = self
            .attitude
            .rpm(state, &rot, &target, thrust, self.yaw_rate);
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
}
