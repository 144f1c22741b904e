//! The world's physics, and nothing of the drone's software: the plant, [`wind`], model
//! [`mismatch`], the people's walking ([`crowd`]) and what the [`sensors`] measure (with
//! [`noise`] drawn from the episode seed). The drone's software (perception, estimation,
//! replanning, the loop) is `quadnav-autonomy`; its controllers are `quadnav-control`.
//!
//! The plant: the quadrotor as a full nonlinear 6-DOF rigid body (SPEC §4), integrated with
//! classic RK4 at a fixed step (1/240 s by default). It takes four commanded rotor speeds (RPM,
//! clipped to [0, max RPM]) and knows nothing of controllers or obstacles.
//!
//! Equations of motion (world frame W, body frame B, R = world_from_body):
//! ```text
//! ṗ = v
//! v̇ = (R·[0, 0, T]ᵀ + f_drag) / m − g ẑ − d(v)            T = Σ kf·rpm_i² (+ ground effect)
//! q̇ = ½ q ⊗ [0, ω]                                          ω in body frame
//! ω̇ = J⁻¹ (τ − ω × Jω) − d(ω)                               τ from the allocation of quadnav-core
//! ṙpm_i = (cmd_i − rpm_i) / τ_m                              (motor lag only)
//! ```
//! `d(·)` is the PyBullet-damping switch: (0.04 + 0.04·|x|)·x. The ground is not a support
//! surface: touching it is a collision that the runner reports (as SPEC §7 counts it).

pub mod crowd;
pub mod mismatch;
pub mod noise;
pub mod sensors;
pub mod wind;

pub use crowd::{Crowd, CrowdError, CrowdParams, DroneAgent, PersonSpec, WalkModel, Wall2};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use quadnav_core::vehicle::N_ROTORS;
use quadnav_core::{State, Vehicle};
use serde::{Deserialize, Serialize};

/// PyBullet's default multibody damping as measured in gym-pybullet-drones (SPEC §4):
/// deceleration (LIN + QUAD·|v|)·v, the same law for angular rates.
pub const PYBULLET_DAMPING_LINEAR: f64 = 0.04;
/// See [`PYBULLET_DAMPING_LINEAR`].
pub const PYBULLET_DAMPING_QUADRATIC: f64 = 0.04;

/// Fidelity switches and the integration step. Each switch is off by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantConfig {
    /// Integration step, s (default 1/240, gym-pybullet-drones' physics rate).
    pub dt: f64,
    /// First-order motor lag with the vehicle's `motor_time_constant`.
    pub motor_lag: bool,
    /// Rotor drag of gym-pybullet-drones (`_drag`), coefficients acting along world axes.
    pub drag: bool,
    /// Ground effect of gym-pybullet-drones (`_groundEffect`), per rotor.
    pub ground_effect: bool,
    /// PyBullet's implicit linear and angular damping.
    pub pybullet_damping: bool,
    /// Time from a command to the motors, s (rounded to whole steps; default 0).
    pub actuator_delay: f64,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            dt: 1.0 / 240.0,
            motor_lag: false,
            drag: false,
            ground_effect: false,
            pybullet_damping: false,
            actuator_delay: 0.0,
        }
    }
}

impl PlantConfig {
    /// Whole plant steps of actuator delay.
    pub fn delay_steps(&self) -> usize {
        if self.dt > 0.0 && self.actuator_delay > 0.0 {
            (self.actuator_delay / self.dt).round() as usize
        } else {
            0
        }
    }
}

/// Integrated state: rigid body plus actual rotor speeds.
#[derive(Debug, Clone, Copy)]
struct X {
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: Quaternion<f64>,
    w: Vector3<f64>,
    rpm: [f64; N_ROTORS],
}

impl X {
    fn axpy(&self, h: f64, d: &X) -> X {
        X {
            p: self.p + d.p * h,
            v: self.v + d.v * h,
            q: self.q + d.q * h,
            w: self.w + d.w * h,
            rpm: [0, 1, 2, 3].map(|i| self.rpm[i] + d.rpm[i] * h),
        }
    }
}

/// The simulated vehicle.
#[derive(Debug, Clone)]
pub struct Plant {
    vehicle: Vehicle,
    gravity: f64,
    config: PlantConfig,
    x: X,
    time: f64,
    max_rpm: f64,
    inertia: Vector3<f64>,
    rotors: [Vector3<f64>; N_ROTORS],
    ground_clip: f64,
    /// Air velocity at the drone (wind), m/s.
    air: Vector3<f64>,
    /// Commands on their way to the motors (actuator delay), oldest first.
    queue: std::collections::VecDeque<[f64; N_ROTORS]>,
    /// The command the motors act on now (clipped, after the delay).
    applied: [f64; N_ROTORS],
}

impl Plant {
    /// A plant at `state` with the rotors spinning at hover speed.
    pub fn new(vehicle: Vehicle, gravity: f64, config: PlantConfig, state: State) -> Self {
        let max_rpm = vehicle.max_rpm(gravity);
        // h_clip = 0.25·r_prop·sqrt(15·maxRPM²·kf·c_ge / max_thrust) (gym-pybullet-drones BaseAviary).
        let ground_clip = 0.25
            * vehicle.prop_radius
            * (15.0 * max_rpm * max_rpm * vehicle.kf * vehicle.ground_effect_coeff
                / vehicle.max_thrust(gravity))
            .sqrt();
        let hover = vehicle.hover_rpm(gravity);
        let delay = config.delay_steps();
        Self {
            inertia: vehicle.inertia_vec(),
            rotors: vehicle.rotor_positions_body(),
            vehicle,
            gravity,
            config,
            x: X {
                p: state.pos_world,
                v: state.vel_world,
                q: *state.world_from_body.quaternion(),
                w: state.omega_body,
                rpm: [hover; N_ROTORS],
            },
            time: 0.0,
            max_rpm,
            ground_clip,
            air: Vector3::zeros(),
            queue: std::iter::repeat_n([hover; N_ROTORS], delay).collect(),
            applied: [hover; N_ROTORS],
        }
    }

    /// Sets the air velocity at the drone (wind), m/s; it acts through the rotor drag (on with
    /// `drag`).
    pub fn set_air(&mut self, air: Vector3<f64>) {
        self.air = air;
    }

    /// Maximum rotor speed, RPM.
    pub fn max_rpm(&self) -> f64 {
        self.max_rpm
    }

    /// The specific force (acceleration minus gravity) in the body frame, m/s², at the current
    /// state under the command the motors act on: what an ideal accelerometer measures.
    pub fn specific_force(&self) -> Vector3<f64> {
        let d = self.derivative(&self.x, &self.applied);
        let rot = UnitQuaternion::new_normalize(self.x.q);
        rot.inverse() * (d.v + Vector3::new(0.0, 0.0, self.gravity))
    }

    /// Current rigid-body state.
    pub fn state(&self) -> State {
        State {
            pos_world: self.x.p,
            vel_world: self.x.v,
            world_from_body: UnitQuaternion::new_normalize(self.x.q),
            omega_body: self.x.w,
        }
    }

    /// The attitude quaternion (world_from_body) exactly as the integrator stores it, not
    /// normalised on the way out as [`Plant::state`] does: for inspection only (tests, e.g. that
    /// the projection after every RK4 step keeps it on the unit sphere).
    pub fn integrated_attitude(&self) -> Quaternion<f64> {
        self.x.q
    }

    /// Actual rotor speeds, RPM (equal to the last clipped command without motor lag).
    pub fn rotor_rpm(&self) -> [f64; N_ROTORS] {
        self.x.rpm
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Integration step, s.
    pub fn dt(&self) -> f64 {
        self.config.dt
    }

    /// The vehicle flown.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// Ground-effect clipping height h_clip, m (SPEC §4: ≈ 0.0378 m for cf2x).
    pub fn ground_effect_clip_height(&self) -> f64 {
        self.ground_clip
    }

    /// Clips a command to [0, max RPM]; a non-finite entry becomes 0 (motor off).
    pub fn clip_command(&self, cmd: &[f64; N_ROTORS]) -> [f64; N_ROTORS] {
        cmd.map(|r| {
            if r.is_finite() {
                r.clamp(0.0, self.max_rpm)
            } else {
                0.0
            }
        })
    }

    /// Advances one step `dt` holding the commanded rotor speeds `cmd` (RPM), which reach the
    /// motors after the actuator delay.
    pub fn step(&mut self, cmd: &[f64; N_ROTORS]) {
        self.step_observed(cmd, 1, |_, _| {});
    }

    /// Advances one step `dt` in `substeps` equal RK4 steps, calling `each(plant, h)` after
    /// each (an IMU samples there).
    pub fn step_observed(
        &mut self,
        cmd: &[f64; N_ROTORS],
        substeps: usize,
        mut each: impl FnMut(&Plant, f64),
    ) {
        let cmd = self.clip_command(cmd);
        self.applied = if self.queue.is_empty() {
            cmd
        } else {
            self.queue.push_back(cmd);
            self.queue.pop_front().unwrap_or(cmd)
        };
        let n = substeps.max(1);
        let h = self.config.dt / n as f64;
        for _ in 0..n {
            self.rk4(h);
            each(self, h);
        }
    }

    fn rk4(&mut self, h: f64) {
        let cmd = self.applied;
        if !self.config.motor_lag {
            self.x.rpm = cmd;
        }
        let k1 = self.derivative(&self.x, &cmd);
        let k2 = self.derivative(&self.x.axpy(0.5 * h, &k1), &cmd);
        let k3 = self.derivative(&self.x.axpy(0.5 * h, &k2), &cmd);
        let k4 = self.derivative(&self.x.axpy(h, &k3), &cmd);
        let mut x = self.x;
        x.p += (k1.p + 2.0 * k2.p + 2.0 * k3.p + k4.p) * (h / 6.0);
        x.v += (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v) * (h / 6.0);
        x.q += (k1.q + k2.q * 2.0 + k3.q * 2.0 + k4.q) * (h / 6.0);
        x.w += (k1.w + 2.0 * k2.w + 2.0 * k3.w + k4.w) * (h / 6.0);
        for i in 0..N_ROTORS {
            x.rpm[i] += (k1.rpm[i] + 2.0 * k2.rpm[i] + 2.0 * k3.rpm[i] + k4.rpm[i]) * (h / 6.0);
        }
        // RK4 drifts off the unit sphere by O(h⁵) per step; project back.
        let n = x.q.norm();
        if n > 0.0 {
            x.q /= n;
        }
        self.x = x;
        self.time += h;
    }

    /// Per-rotor thrust (N) at rotor speeds `rpm` and attitude/position `x`, ground effect included.
    fn rotor_thrusts(
        &self,
        x: &X,
        rpm: &[f64; N_ROTORS],
        rot: &UnitQuaternion<f64>,
    ) -> [f64; N_ROTORS] {
        let kf = self.vehicle.kf;
        let mut f = rpm.map(|r| kf * r * r);
        if self.config.ground_effect {
            let (roll, pitch, _) = rot.euler_angles();
            let half_pi = std::f64::consts::FRAC_PI_2;
            if roll.abs() < half_pi && pitch.abs() < half_pi {
                for i in 0..N_ROTORS {
                    let h = (x.p + rot * self.rotors[i]).z.max(self.ground_clip);
                    let ratio = self.vehicle.prop_radius / (4.0 * h);
                    f[i] += kf * rpm[i] * rpm[i] * self.vehicle.ground_effect_coeff * ratio * ratio;
                }
            }
        }
        f
    }

    fn derivative(&self, x: &X, cmd: &[f64; N_ROTORS]) -> X {
        let rot = UnitQuaternion::new_normalize(x.q);
        let rpm = x.rpm;
        let f = self.rotor_thrusts(x, &rpm, &rot);
        let thrust: f64 = f.iter().sum();
        let mut torque = Vector3::zeros();
        for i in 0..N_ROTORS {
            torque += self.rotors[i].cross(&Vector3::new(0.0, 0.0, f[i]));
            torque.z +=
                quadnav_core::vehicle::ROTOR_YAW_SIGNS[i] * self.vehicle.km * rpm[i] * rpm[i];
        }
        let m = self.vehicle.mass;
        let mut force = rot * Vector3::new(0.0, 0.0, thrust);
        if self.config.drag {
            let spin: f64 = rpm
                .iter()
                .map(|r| 2.0 * std::f64::consts::PI * r / 60.0)
                .sum();
            let c = Vector3::new(
                self.vehicle.drag_xy,
                self.vehicle.drag_xy,
                self.vehicle.drag_z,
            );
            force -= c.component_mul(&(x.v - self.air)) * spin;
        }
        let mut acc = force / m - Vector3::new(0.0, 0.0, self.gravity);
        let j = self.inertia;
        let jw = j.component_mul(&x.w);
        let mut wdot = (torque - x.w.cross(&jw)).component_div(&j);
        if self.config.pybullet_damping {
            acc -= damping(&x.v);
            wdot -= damping(&x.w);
        }
        let qdot = x.q * Quaternion::from_parts(0.0, x.w) * 0.5;
        let rpm_dot = if self.config.motor_lag {
            let tau = self.vehicle.motor_time_constant;
            [0, 1, 2, 3].map(|i| (cmd[i] - x.rpm[i]) / tau)
        } else {
            [0.0; N_ROTORS]
        };
        X {
            p: x.v,
            v: acc,
            q: qdot,
            w: wdot,
            rpm: rpm_dot,
        }
    }
}

/// PyBullet-style damping deceleration (LIN + QUAD·|x|)·x.
fn damping(x: &Vector3<f64>) -> Vector3<f64> {
    x * (PYBULLET_DAMPING_LINEAR + PYBULLET_DAMPING_QUADRATIC * x.norm())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_reach_the_motors_after_the_actuator_delay() {
        let v = Vehicle::cf2x();
        let cfg = PlantConfig {
            actuator_delay: 5.0 / 240.0,
            ..PlantConfig::default()
        };
        let mut p = Plant::new(
            v.clone(),
            9.8,
            cfg,
            State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        );
        let hover = v.hover_rpm(9.8);
        let cmd = [hover * 1.1; N_ROTORS];
        for _ in 0..5 {
            p.step(&cmd);
            assert_eq!(p.rotor_rpm(), [hover; N_ROTORS]);
        }
        p.step(&cmd);
        assert_eq!(p.rotor_rpm(), cmd);
    }

    #[test]
    fn wind_acts_through_the_drag_and_the_accelerometer_feels_it() {
        let v = Vehicle::cf2x();
        let cfg = PlantConfig {
            drag: true,
            ..PlantConfig::default()
        };
        let mut p = Plant::new(
            v.clone(),
            9.8,
            cfg,
            State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        );
        let hover = [v.hover_rpm(9.8); N_ROTORS];
        // Hovering: the accelerometer reads +g along body z.
        let f = p.specific_force();
        assert!((f.z - 9.8).abs() < 1e-9 && f.xy().norm() < 1e-12);
        p.set_air(Vector3::new(1.0, 0.0, 0.0));
        assert!(p.specific_force().x > 0.0);
        for _ in 0..240 {
            p.step(&hover);
        }
        // Pushed downwind.
        assert!(p.state().vel_world.x > 0.0 && p.state().pos_world.x > 0.0);
    }
}
