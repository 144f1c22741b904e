//! RRT (SPEC §6) solves the corridor and the partition corridor: an exact, valid path from the
//! start to the goal within its step.
mod common;

use quadnav_plan::{Algorithm, PlanStatus, PlannerConfig, Validity};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn check(world: &quadnav_core::World, seeds: u64) {
    let cfg = PlannerConfig::default();
    let planner = quadnav_plan::planner_for(Algorithm::Rrt, &cfg);
    let v = common::validity(world);
    for seed in 0..seeds {
        let plan = planner
            .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(seed))
            .expect("valid problem");
        assert_eq!(plan.status, PlanStatus::Exact, "seed {seed}");
        let p = &plan.path.points;
        assert_eq!(p[0], common::start());
        assert_eq!(*p.last().expect("non-empty"), common::goal());
        for w in p.windows(2) {
            assert!(v.segment_valid(&w[0], &w[1]), "seed {seed}: invalid edge");
            assert!((w[1] - w[0]).norm() <= cfg.rrt.step + cfg.rrt.goal_tolerance + 1e-12);
        }
    }
}

#[test]
fn rrt_solves_corridor() {
    check(&common::corridor(), 20);
}

#[test]
fn rrt_solves_partition_corridor() {
    check(&common::partition_corridor(), 10);
}
