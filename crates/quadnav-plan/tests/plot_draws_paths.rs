//! `draw_paths` writes a PNG of several planners' raw and smoothed paths in the corridor.
mod common;

use quadnav_plan::{plan_reference, plot::draw_paths, Algorithm, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn plot_draws_paths() {
    let world = common::corridor();
    let results: Vec<_> = [Algorithm::Rrt, Algorithm::RrtStar, Algorithm::Prm, Algorithm::Astar]
        .into_iter()
        .map(|algorithm| {
            let cfg = PlannerConfig { algorithm, ..PlannerConfig::default() };
            plan_reference(&world, &cfg, common::bounds(), common::DRONE_RADIUS, common::start(), common::goal(), &mut ChaCha8Rng::seed_from_u64(1))
                .expect("solvable")
        })
        .collect();
    let entries: Vec<_> = results.iter().map(|r| (r.algorithm.name(), &r.plan.path, &r.smoothed.path)).collect();
    let out = std::env::temp_dir().join("quadnav_plan_paths.png");
    draw_paths(&world, &common::bounds(), &entries, &out).expect("draws");
    let bytes = std::fs::read(&out).expect("written");
    assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"));
}
