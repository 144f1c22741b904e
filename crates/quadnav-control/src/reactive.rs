//! The drone's reactive safety layer (`[controller.reactive]`), between the MPC and the attitude
//! loop: at every MPC tick it takes the velocity the MPC plans `look_ahead` seconds ahead as the
//! preferred velocity and runs ORCA (van den Berg et al., "Reciprocal n-Body Collision
//! Avoidance", 2011, through the `dodgy_2d` port of RVO2) in the horizontal plane against the
//! observed obstacles whose height band overlaps the drone's, extrapolated at their observed
//! velocity. The people are given no share of the avoidance (they may ignore the drone), so the
//! drone takes all of it. When the safe velocity differs from the preferred one, the horizontal
//! part of the MPC's command is replaced by the tilt that reaches the safe velocity within
//! `response_time` (within the tilt limit); the vertical thrust stays the MPC's. Static
//! obstacles are left to the MPC's half-spaces.

use std::borrow::Cow;

use crate::config::ReactiveConfig;
use crate::mpc::Predictor;
use dodgy_2d::{Agent, AvoidanceOptions, Vec2};
use nalgebra::Vector3;
use quadnav_core::{Shape, State};

/// A safe velocity this close to the preferred one (m/s) leaves the MPC's command alone.
const ACTIVATION: f64 = 0.05;
/// The people's share of avoiding the drone (they are assumed not to help).
const PEOPLE_SHARE: f32 = 1e-3;
/// Observed obstacles farther than this (m) are not considered.
const NEIGHBOUR_RANGE: f64 = 6.0;

/// The layer's decision at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reaction {
    /// Horizontal velocity the drone should fly, m/s.
    pub safe_velocity: Vector3<f64>,
    /// True when it differs from the MPC's (the command was replaced).
    pub active: bool,
}

/// The safe horizontal velocity for the drone at `state` (collision radius `radius`, m),
/// preferring `preferred` (m/s), among the obstacles `predictor` observes, at time `t`, given
/// the MPC's plan `plan` (positions p_0 … p_N, `period` apart).
#[allow(clippy::too_many_arguments)]
pub fn safe_velocity(
    cfg: &ReactiveConfig,
    t: f64,
    state: &State,
    radius: f64,
    preferred: &Vector3<f64>,
    predictor: &Predictor,
    plan: &[Vector3<f64>],
    period: f64,
) -> Reaction {
    let p = state.pos_world;
    let calm = Reaction {
        safe_velocity: Vector3::new(preferred.x, preferred.y, 0.0),
        active: false,
    };
    let steps = ((cfg.time_horizon / period.max(1e-3)).ceil() as usize).min(plan.len());
    let conflict = (0..predictor.len()).any(|j| {
        let Some(o) = predictor.last(j) else {
            return false;
        };
        let he = predictor.tracked()[j].silhouette.half_extents();
        let r = he.x.max(he.y) + radius;
        plan.iter().take(steps).enumerate().any(|(k, pk)| {
            let tau = (t + k as f64 * period - o.stamp).clamp(0.0, 3.0);
            let c = o.pos + o.vel * tau;
            (c.z - pk.z).abs() <= he.z + radius && (c - pk).xy().norm() < r
        })
    });
    if !conflict {
        return calm;
    }
    let mut neighbours: Vec<Cow<'static, Agent>> = Vec::new();
    for (j, tr) in predictor.tracked().iter().enumerate() {
        let Some(o) = predictor.last(j) else {
            continue;
        };
        let c = o.pos + o.vel * (t - o.stamp).clamp(0.0, 1.0);
        let he = tr.silhouette.half_extents();
        let overlaps_in_z = (c.z - p.z).abs() <= he.z + radius;
        let d = c - p;
        if !overlaps_in_z || d.xy().norm() > NEIGHBOUR_RANGE {
            continue;
        }
        let r = match tr.silhouette.shape {
            Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => radius,
            Shape::Box { .. } => he.x.hypot(he.y),
        };
        neighbours.push(Cow::Owned(Agent {
            // Relative to the drone: f32 keeps millimetres there.
            position: Vec2::new(d.x as f32, d.y as f32),
            velocity: Vec2::new(o.vel.x as f32, o.vel.y as f32),
            radius: (r + cfg.margin) as f32,
            avoidance_responsibility: PEOPLE_SHARE,
        }));
    }
    if neighbours.is_empty() {
        return calm;
    }
    let drone = Agent {
        position: Vec2::ZERO,
        velocity: Vec2::new(state.vel_world.x as f32, state.vel_world.y as f32),
        radius: (radius + cfg.margin) as f32,
        avoidance_responsibility: 1.0,
    };
    let v = drone.compute_avoiding_velocity(
        &neighbours,
        &[],
        Vec2::new(preferred.x as f32, preferred.y as f32),
        cfg.max_speed as f32,
        period.max(1e-3) as f32,
        &AvoidanceOptions {
            obstacle_margin: 0.0,
            time_horizon: cfg.time_horizon as f32,
            obstacle_time_horizon: cfg.time_horizon as f32,
        },
    );
    let safe = Vector3::new(f64::from(v.x), f64::from(v.y), 0.0);
    let finite = safe.iter().all(|x| x.is_finite());
    let safe = if finite {
        safe
    } else {
        Vector3::new(preferred.x, preferred.y, 0.0)
    };
    Reaction {
        safe_velocity: safe,
        active: finite && (safe - Vector3::new(preferred.x, preferred.y, 0.0)).norm() > ACTIVATION,
    }
}
