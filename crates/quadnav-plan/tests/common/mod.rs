//! Shared test worlds: the corridor of SPEC §5 and a partition corridor that forces a zig-zag.
#![allow(dead_code)]

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, Shape, World};
use quadnav_plan::{
    planner_for, Algorithm, BoxValidity, Budget, PlanProblem, PlannerConfig, Validity,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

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

/// The partition corridor with 12 pillars (0.2 m square, full height), two in each compartment:
/// more boxes than `quadnav_core::bvh::LINEAR_BELOW`, so checks go through the grid broad phase.
pub fn pillared_partition_corridor() -> World {
    let mut obs = partition_corridor().obstacles().to_vec();
    for i in 0..12 {
        // 0.4 m either side of each compartment's middle (0.6 m from the partitions), one near
        // each side wall.
        let x = 1.0 + 2.0 * (i / 2) as f64 + if i % 2 == 0 { -0.4 } else { 0.4 };
        let y = if i % 2 == 0 { 0.9 } else { -0.9 };
        obs.push(Obstacle::fixed(
            format!("pillar_{i}"),
            Shape::Box {
                size: [0.2, 0.2, 2.5],
            },
            [x, y, 1.25],
        ));
    }
    World::new(flight_bounds(), true, 9.8, obs).expect("pillared world is valid")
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

/// Plans the corridor problem in `world` with lazy and with eager PRM for each seed, checks that
/// both solve with valid edges and give the same path; returns the validity checks summed over
/// the seeds, (lazy, eager).
pub fn lazy_and_eager_prm_agree(world: &World, seeds: std::ops::Range<u64>) -> (u64, u64) {
    let mut cfg = PlannerConfig::default();
    let v = validity(world);
    let (mut lazy_checks, mut eager_checks) = (0, 0);
    for seed in seeds {
        let mut plans = Vec::new();
        for lazy in [true, false] {
            cfg.prm.lazy = lazy;
            let plan = planner_for(Algorithm::Prm, &cfg)
                .plan(&problem(), &v, &mut ChaCha8Rng::seed_from_u64(seed))
                .expect("valid problem");
            assert!(
                plan.status.is_solved(),
                "seed {seed}, lazy {lazy}: {:?}",
                plan.status
            );
            // Every delivered edge is valid, whichever way it was found.
            for w in plan.path.points.windows(2) {
                assert!(v.segment_valid(&w[0], &w[1]), "seed {seed}, lazy {lazy}");
            }
            plans.push(plan);
        }
        assert_eq!(plans[0].path, plans[1].path, "seed {seed}");
        lazy_checks += plans[0].stats.validity_checks;
        eager_checks += plans[1].stats.validity_checks;
    }
    (lazy_checks, eager_checks)
}
