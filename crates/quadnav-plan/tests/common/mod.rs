//! Shared test worlds: the corridor of SPEC §5 and a partition corridor that forces a zig-zag.
#![allow(dead_code)]

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, Shape, World};
use quadnav_plan::{BoxValidity, Budget, PlanProblem, PlannerConfig};

/// Drone collision radius (cf2x), m.
pub const DRONE_RADIUS: f64 = 0.06;

/// Planning bounds of the corridor scenarios.
pub fn bounds() -> Aabb {
    Aabb::new([0.0, -1.5, 0.2], [12.0, 1.5, 2.3])
}

pub fn start() -> Vector3<f64> {
    Vector3::new(0.5, 0.0, 0.5)
}

pub fn goal() -> Vector3<f64> {
    Vector3::new(11.5, 0.0, 0.5)
}

fn flight_bounds() -> Aabb {
    Aabb::new([0.0, -1.6, 0.0], [12.0, 1.6, 2.5])
}

/// The corridor of SPEC §5: walls, three tables and the two students (moving, ignored by the
/// global planner).
pub fn corridor() -> World {
    quadnav_core::fixtures::corridor()
}

/// Width of the gaps the partitions leave, m.
pub const GAP: f64 = 0.7;

/// Full-height partitions across the corridor at x = 2, 4, 6, 8, 10, each leaving a 0.7 m gap
/// alternately at the left (y > 0) and right wall.
pub fn partition_corridor() -> World {
    let mut obs = quadnav_core::fixtures::corridor_walls();
    let width = 3.0 - GAP;
    for (k, x) in [2.0, 4.0, 6.0, 8.0, 10.0].into_iter().enumerate() {
        let y = if k % 2 == 0 {
            -1.5 + width / 2.0
        } else {
            1.5 - width / 2.0
        };
        obs.push(Obstacle::fixed(
            format!("partition_{}", k + 1),
            Shape::Box {
                size: [0.1, width, 2.5],
            },
            [x, y, 1.25],
        ));
    }
    World::new(flight_bounds(), true, 9.8, obs).expect("partition world is valid")
}

/// The corridor with a full wall across at x = 6: the goal cannot be reached.
pub fn blocked_corridor() -> World {
    let mut obs = quadnav_core::fixtures::corridor_walls();
    obs.push(Obstacle::fixed(
        "barrier",
        Shape::Box {
            size: [0.2, 3.2, 2.5],
        },
        [6.0, 0.0, 1.25],
    ));
    World::new(flight_bounds(), true, 9.8, obs).expect("blocked world is valid")
}

/// The validity checker the default configuration builds for `world`.
pub fn validity(world: &World) -> BoxValidity {
    BoxValidity::from_world(
        world,
        bounds(),
        DRONE_RADIUS + PlannerConfig::default().margin,
    )
}

/// The corridor start-to-goal problem with the default budget.
pub fn problem() -> PlanProblem {
    let cfg = PlannerConfig::default();
    PlanProblem {
        start: start(),
        goal: goal(),
        bounds: bounds(),
        budget: Budget {
            max_iterations: cfg.max_iterations,
            time_limit: cfg.time_limit,
        },
    }
}
