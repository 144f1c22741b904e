//! quadnav's controllers. Every one implements [`Controller`], so the closed loop and the
//! metrics treat them alike:
//!
//! - [`MpcCascade`]: the paper's MPC (§III-B, SPEC §6) on the linear [p, v] model with soft
//!   obstacle half-spaces, solved at 48 Hz by the stage-structured interior point
//!   [`qp::riccati`] (default) or a general [`qp::QpBackend`] (clarabel; OSQP with the `osqp`
//!   feature), over an attitude loop at 240 Hz;
//! - [`DslPid`]: a port of gym-pybullet-drones' DSLPIDControl, the paper's baseline, in two modes
//!   ([`PidMode::Position`] as the stock example flies it, [`PidMode::PositionVelocity`]).
//!
//! Build them from a scenario's `[controller]` table with [`build_controller`].
//!
//! ```
//! use std::sync::Arc;
//! use quadnav_control::{build_controller, ControllerConfig, ControllerKind};
//! use quadnav_core::{nalgebra::Vector3, Aabb, Hover, State, Vehicle, World};
//!
//! let world = Arc::new(World::new(Aabb::new([-2.0; 3], [2.0; 3]), false, 9.8, vec![]).unwrap());
//! let vehicle = Vehicle::cf2x();
//! let mut c = build_controller(ControllerKind::Mpc, &ControllerConfig::default(), &vehicle, world, vec![]).unwrap();
//! let hover = Hover { pos: Vector3::new(0.0, 0.0, 1.0), duration: 1.0 };
//! let cmd = c.update(0.0, &State::at_rest(hover.pos), &hover).unwrap();
//! assert!(cmd.solve.is_some() && cmd.rpm.iter().all(|r| r.is_finite()));
//! ```

pub mod attitude;
pub mod cascade;
pub mod config;
pub mod dsl_attitude;
pub mod dslpid;
pub mod error;
pub mod mpc;
pub mod qp;
pub mod reactive;
mod schedule;

use std::str::FromStr;
use std::sync::Arc;

use quadnav_core::{Command, Observation, Reference, State, Tracked, Vehicle, World};
use serde::{Deserialize, Serialize};

pub use cascade::MpcCascade;
pub use config::ReactiveConfig;
pub use config::{
    AttitudeConfig, AttitudeLaw, Backend, ControllerConfig, MpcConfig, PidConfig, PredictionConfig,
    PredictionModel, TerminalCost, TiltMapping, YawMode,
};
pub use dslpid::{DslPid, PidMode};
pub use error::ControlError;
pub use mpc::Mpc;

/// A closed-loop controller, called once per plant step.
pub trait Controller: Send {
    /// Short name used in outputs (`mpc-riccati`, `mpc-clarabel`, `mpc-osqp`, `pid`, `pid-vel`).
    fn name(&self) -> &str;
    /// Forgets all internal state (integrators, plans, schedules).
    fn reset(&mut self);
    /// Takes in obstacle observations (ids index the tracked list the controller was built
    /// with); call it before `update` whenever new ones arrive. Controllers that do not avoid
    /// obstacles ignore them.
    fn observe(&mut self, observations: &[Observation]) {
        let _ = observations;
    }
    /// Outer (position) loop period, s (1/48 for all shipped controllers); the runner samples
    /// metrics at this rate.
    fn control_period(&self) -> f64;
    /// Called once per plant step (1/240 s) with the measured state; the outer loop runs inside
    /// whenever its period has elapsed (the returned `Command.solve` is `Some` then), the attitude
    /// loop (if any) every call. Errors on non-finite input; never returns NaN RPMs.
    fn update(
        &mut self,
        t: f64,
        state: &State,
        reference: &dyn Reference,
    ) -> Result<Command, ControlError>;
    /// The controller as `Any`, so that recorders and tests reach a concrete controller's own
    /// inspection methods (the MPC's plan, half-spaces and problem: [`mpc_of`]) without the
    /// trait knowing any of them.
    fn as_any(&self) -> &dyn std::any::Any;
}

/// The MPC inside `controller`, when it is the MPC cascade.
pub fn mpc_of(controller: &dyn Controller) -> Option<&Mpc> {
    controller
        .as_any()
        .downcast_ref::<MpcCascade>()
        .map(MpcCascade::mpc)
}

/// MPC ticks at which the MPC cascade's reactive safety layer replaced the command since the last
/// reset (0 for other controllers).
pub fn reactive_activations(controller: &dyn Controller) -> usize {
    controller
        .as_any()
        .downcast_ref::<MpcCascade>()
        .map_or(0, MpcCascade::reactive_activations)
}

/// Which controller to fly. Names: `mpc`, `pid`, `pid-vel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ControllerKind {
    /// The MPC cascade.
    #[serde(rename = "mpc")]
    Mpc,
    /// DSLPIDControl given the target position only.
    #[serde(rename = "pid")]
    Pid,
    /// DSLPIDControl given target position and velocity.
    #[serde(rename = "pid-vel")]
    PidVel,
}

impl ControllerKind {
    /// Every kind, in output order.
    pub const ALL: [ControllerKind; 3] = [Self::Mpc, Self::Pid, Self::PidVel];

    /// The name as written in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Mpc => "mpc",
            Self::Pid => "pid",
            Self::PidVel => "pid-vel",
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ControllerKind {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| {
                ControlError::invalid(
                    "controller",
                    format!("unknown controller `{s}` (expected mpc, pid or pid-vel)"),
                )
            })
    }
}

/// Builds the controller `kind` with settings `cfg` for `vehicle` in `world`: gravity and, for
/// the MPC, the static obstacles come from the world; the obstacles of `tracked` (moving or
/// appearing ones, usually `world.tracked()`) only through [`Controller::observe`].
pub fn build_controller(
    kind: ControllerKind,
    cfg: &ControllerConfig,
    vehicle: &Vehicle,
    world: Arc<World>,
    tracked: Vec<Tracked>,
) -> Result<Box<dyn Controller>, ControlError> {
    cfg.validate()?;
    let g = world.gravity();
    Ok(match kind {
        ControllerKind::Mpc => Box::new(MpcCascade::new(cfg, vehicle, world, tracked)?),
        ControllerKind::Pid => Box::new(DslPid::new(PidMode::Position, &cfg.pid, vehicle, g)?),
        ControllerKind::PidVel => Box::new(DslPid::new(
            PidMode::PositionVelocity,
            &cfg.pid,
            vehicle,
            g,
        )?),
    })
}

/// Rejects a non-finite time or state.
pub(crate) fn check_inputs(t: f64, state: &State) -> Result<(), ControlError> {
    if t.is_finite() && state.is_finite() {
        Ok(())
    } else {
        Err(ControlError::NonFiniteState { t })
    }
}

/// Rejects non-finite rotor speeds.
pub(crate) fn check_rpm(rpm: &[f64], name: &str, t: f64) -> Result<(), ControlError> {
    if rpm.iter().all(|r| r.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFiniteCommand {
            controller: name.to_string(),
            t,
        })
    }
}
