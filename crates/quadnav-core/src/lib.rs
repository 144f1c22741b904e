//! quadnav's vocabulary: vehicle parameters and rotor layout, state and command types, the world
//! with its collision and clearance queries, and the [`Reference`] trait r(t) that connects
//! planning to control. Every other quadnav crate builds on these types.
//!
//! Conventions (SPEC §2): SI units, world frame x along the corridor, y across, z up, ground at
//! z = 0; body frame x forward, z along thrust; quaternions are nalgebra's `UnitQuaternion`
//! (stored `[x, y, z, w]`, mapping body to world); Euler angles are roll, pitch, yaw with
//! R = Rz(yaw)·Ry(pitch)·Rx(roll).

pub mod aabb;
pub mod bvh;
pub mod error;
pub mod fixtures;
pub mod limits;
pub mod observe;
pub mod path;
pub mod reference;
pub mod state;
pub mod urdf;
pub mod vehicle;
pub mod world;

pub use aabb::Aabb;
pub use error::{ConfigError, CoreError};
pub use observe::{Observation, Sampled, Track, Tracked};
pub use path::Path;
pub use reference::{Figure8, Hover, RefPoint, Reference};
pub use state::{AttitudeTarget, Command, SolveInfo, SolveStatus, State};
pub use vehicle::Vehicle;
pub use world::{group_of, Clearance, Motion, Obstacle, ObstacleId, Shape, World};

/// Re-export so downstream crates use the same nalgebra.
pub use nalgebra;
