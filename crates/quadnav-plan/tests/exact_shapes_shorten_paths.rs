//! Planning against the obstacles' real shapes (`planner.obstacles = "exact"`): a thin beam
//! turned 31° runs alongside the straight line from start to goal, 0.45 m from it; its bounding
//! box covers that line, so the paper's AABB model sends the path around the box, while the exact
//! model flies straight past the beam. Every sample of every delivered path keeps at least the
//! inflation (drone radius + margin) from the real shapes.

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, Shape, World};
use quadnav_plan::{plan_reference, Algorithm, ObstacleModel, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const RADIUS: f64 = 0.06;

fn world() -> World {
    // The line start → goal has direction (5, 3); the beam lies along it, 0.5 m to its left.
    let yaw = 0.6f64.atan();
    let normal = Vector3::new(-0.6, 1.0, 0.0).normalize();
    let c = Vector3::new(3.0, 0.0, 1.0) + normal * 0.5;
    let mut beam = Obstacle::fixed(
        "beam",
        Shape::Box {
            size: [3.0, 0.1, 2.0],
        },
        [c.x, c.y, c.z],
    );
    beam.rpy = [0.0, 0.0, yaw];
    let pillar = Obstacle::fixed(
        "pillar",
        Shape::Cylinder {
            radius: 0.3,
            height: 2.0,
        },
        [1.0, 1.5, 1.0],
    );
    World::new(
        Aabb::new([0.0, -2.5, 0.0], [6.0, 2.5, 2.0]),
        true,
        9.8,
        vec![beam, pillar],
    )
    .expect("valid world")
}

#[test]
fn exact_shapes_give_shorter_valid_paths() {
    let w = world();
    let bounds = Aabb::new([0.0, -2.5, 0.3], [6.0, 2.5, 1.7]);
    let start = Vector3::new(0.5, -1.5, 1.0);
    let goal = Vector3::new(5.5, 1.5, 1.0);
    let mut lengths = Vec::new();
    for model in [ObstacleModel::Aabb, ObstacleModel::Exact] {
        let mut median = Vec::new();
        for alg in [Algorithm::RrtConnect, Algorithm::Astar, Algorithm::Prm] {
            let mut cfg = PlannerConfig {
                obstacles: model,
                ..PlannerConfig::default()
            };
            cfg.algorithm = alg;
            for seed in 0..5 {
                let r = plan_reference(
                    &w,
                    &cfg,
                    bounds,
                    RADIUS,
                    start,
                    goal,
                    &mut ChaCha8Rng::seed_from_u64(seed),
                )
                .unwrap_or_else(|e| panic!("{model:?} {alg:?}: {e}"));
                let inflation = RADIUS + cfg.margin;
                // Every delivered sample keeps the inflation from the real shapes.
                for p in &r.smoothed.path.points {
                    for i in 0..w.obstacles().len() {
                        let d = w.point_distance(i, 0.0, p);
                        assert!(
                            d >= inflation - 1e-9,
                            "{model:?} {alg:?}: {d} m from obstacle {i}"
                        );
                    }
                }
                median.push(r.smoothed.path.length());
            }
        }
        median.sort_by(f64::total_cmp);
        lengths.push(median[median.len() / 2]);
    }
    let (aabb, exact) = (lengths[0], lengths[1]);
    eprintln!("median delivered length: AABB model {aabb:.2} m, exact shapes {exact:.2} m");
    assert!(
        exact < aabb - 0.3,
        "exact shapes should shorten the path: AABB {aabb:.2} m, exact {exact:.2} m"
    );
}
