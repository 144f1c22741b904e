//! After shortcut + smoothing, RRT's delivered path is within 5% of grid A* + shortcut in length
//! (median over seeds), on the corridor and the partition corridor.
mod common;

use quadnav_core::World;
use quadnav_plan::{plan_reference, Algorithm, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SEEDS: u64 = 11;
const TOLERANCE: f64 = 1.05;

fn median_ratio(world: &World) -> f64 {
    let run = |algorithm, seed| {
        let cfg = PlannerConfig {
            algorithm,
            ..PlannerConfig::default()
        };
        plan_reference(
            world,
            &cfg,
            common::bounds(),
            common::DRONE_RADIUS,
            common::start(),
            common::goal(),
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
        .expect("solvable")
    };
    let astar = run(Algorithm::Astar, 0).shortcut.length();
    let mut r: Vec<f64> = (0..SEEDS)
        .map(|s| run(Algorithm::Rrt, s).smoothed.path.length() / astar)
        .collect();
    r.sort_by(f64::total_cmp);
    r[r.len() / 2]
}

#[test]
fn smoothed_rrt_is_near_astar_length() {
    for (name, world) in [
        ("corridor", common::corridor()),
        ("partition", common::partition_corridor()),
    ] {
        let m = median_ratio(&world);
        eprintln!("{name}: median length ratio {m:.4}");
        assert!(m <= TOLERANCE, "{name}: {m}");
    }
}
