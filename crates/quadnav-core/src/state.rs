//! Vehicle state and controller command types shared by the simulator, the controllers and the
//! runner.

use nalgebra::{UnitQuaternion, Vector3};

use crate::vehicle::N_ROTORS;

/// Rigid-body state of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position of the body origin (centre of mass) in the world frame, m.
    pub pos_world: Vector3<f64>,
    /// Velocity in the world frame, m/s.
    pub vel_world: Vector3<f64>,
    /// Attitude: the rotation that maps body-frame vectors to the world frame.
    pub world_from_body: UnitQuaternion<f64>,
    /// Angular rate in the body frame, rad/s.
    pub omega_body: Vector3<f64>,
}

impl State {
    /// At rest at `pos_world`, level, yaw 0.
    pub fn at_rest(pos_world: Vector3<f64>) -> Self {
        Self {
            pos_world,
            vel_world: Vector3::zeros(),
            world_from_body: UnitQuaternion::identity(),
            omega_body: Vector3::zeros(),
        }
    }

    /// Roll, pitch, yaw (rad) with R = Rz(yaw)·Ry(pitch)·Rx(roll), as PyBullet's
    /// `getEulerFromQuaternion` reports them.
    pub fn rpy(&self) -> Vector3<f64> {
        let (r, p, y) = self.world_from_body.euler_angles();
        Vector3::new(r, p, y)
    }

    /// Angular rate in the world frame, rad/s (PyBullet reports this one).
    pub fn omega_world(&self) -> Vector3<f64> {
        self.world_from_body * self.omega_body
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_world.iter().all(|x| x.is_finite())
            && self.vel_world.iter().all(|x| x.is_finite())
            && self.world_from_body.coords.iter().all(|x| x.is_finite())
            && self.omega_body.iter().all(|x| x.is_finite())
    }
}

/// What a controller asks of the attitude loop, for logs and metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeTarget {
    /// Desired roll in the world-yaw-aligned frame, rad.
    pub roll: f64,
    /// Desired pitch, rad.
    pub pitch: f64,
    /// Desired yaw, rad.
    pub yaw: f64,
    /// Desired collective thrust, N.
    pub thrust: f64,
}

/// Outcome of one outer-loop (position controller) solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolveStatus {
    /// Converged.
    Solved,
    /// Stopped at the iteration limit within the looser "almost solved" tolerances; the
    /// controller used that iterate.
    AlmostSolved,
    /// Hit the iteration or time limit; the controller used a fallback.
    MaxIterations,
    /// The solver reported infeasibility; the controller used a fallback.
    Infeasible,
    /// The solver failed for another reason; the controller used a fallback.
    Failed,
    /// No optimisation involved (PID).
    NotApplicable,
}

impl SolveStatus {
    /// True when the solve did not deliver a fresh solution.
    pub fn is_fallback(self) -> bool {
        matches!(self, Self::MaxIterations | Self::Infeasible | Self::Failed)
    }

    /// Short lowercase name used in outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Solved => "solved",
            Self::AlmostSolved => "almost_solved",
            Self::MaxIterations => "max_iterations",
            Self::Infeasible => "infeasible",
            Self::Failed => "failed",
            Self::NotApplicable => "n/a",
        }
    }
}

/// Timing and status of an outer-loop computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveInfo {
    /// Wall time of the controller's outer-loop call, s.
    pub wall_time: f64,
    /// Solver status.
    pub status: SolveStatus,
    /// Solver iterations (0 when not applicable).
    pub iterations: u32,
}

/// A controller's output for one plant step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Commanded rotor speeds, RPM, in the motor order of [`crate::vehicle`].
    pub rpm: [f64; N_ROTORS],
    /// The attitude and thrust target behind `rpm`.
    pub target: AttitudeTarget,
    /// Present when the outer loop ran during this call.
    pub solve: Option<SolveInfo>,
}

impl Command {
    /// True when the rotor speeds, the attitude target and the solve's wall time are all finite.
    pub fn is_finite(&self) -> bool {
        let t = &self.target;
        self.rpm
            .iter()
            .chain(&[t.roll, t.pitch, t.yaw, t.thrust])
            .chain(self.solve.as_ref().map(|s| &s.wall_time))
            .all(|x| x.is_finite())
    }
}
