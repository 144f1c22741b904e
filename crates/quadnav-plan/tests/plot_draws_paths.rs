//! `draw_paths` writes a PNG of several planners' raw and smoothed paths, for the corridor and
//! the partition corridor (left in the temp dir for a look).
mod common;

use quadnav_core::World;
use quadnav_plan::plot::{draw_paths, PlotEntry};
use quadnav_plan::{plan_reference, Algorithm, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn draw(world: &World, file: &str) {
    let results: Vec<_> = Algorithm::ALL
        .into_iter()
        .map(|algorithm| {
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
                &mut ChaCha8Rng::seed_from_u64(1),
            )
            .expect("solvable")
        })
        .collect();
    let entries: Vec<_> = results
        .iter()
        .map(|r| PlotEntry {
            label: r.algorithm.name(),
            raw: &r.plan.path,
            shortcut: &r.shortcut,
            smoothed: &r.smoothed.path,
        })
        .collect();
    let out = std::env::temp_dir().join(file);
    draw_paths(world, &common::bounds(), &entries, &out).expect("draws");
    let bytes = std::fs::read(&out).expect("written");
    assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"));
}

#[test]
fn plot_draws_paths() {
    draw(&common::corridor(), "quadnav_plan_corridor.png");
    draw(&common::partition_corridor(), "quadnav_plan_partition.png");
}
