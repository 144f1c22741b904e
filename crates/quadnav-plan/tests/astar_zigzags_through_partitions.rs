//! Grid A* finds the zig-zag through the partition corridor, and its path is valid.
mod common;

use quadnav_plan::{GridAstar, PlanStatus, Planner, PlannerConfig, Validity};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn astar_zigzags_through_partitions() {
    let world = common::partition_corridor();
    let v = common::validity(&world);
    let astar = GridAstar {
        resolution: PlannerConfig::default().grid.resolution,
    };
    let plan = astar
        .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(0))
        .expect("valid problem");
    assert_eq!(plan.status, PlanStatus::Exact);
    let p = &plan.path.points;
    assert!(p.windows(2).all(|w| v.segment_valid(&w[0], &w[1])));
    // It passes each partition (x = 2, 4, 6, 8, 10) through its gap, alternately at y > 0 and y < 0.
    for (k, x) in [2.0, 4.0, 6.0, 8.0, 10.0].into_iter().enumerate() {
        let w = p
            .windows(2)
            .find(|w| w[0].x <= x && w[1].x >= x)
            .expect("crosses the partition");
        let f = (x - w[0].x) / (w[1].x - w[0].x);
        let y = w[0].y + f * (w[1].y - w[0].y);
        let gap_side = if k % 2 == 0 { 1.0 } else { -1.0 };
        assert!(
            y * gap_side > 1.5 - common::GAP,
            "partition {k}: crossed at y = {y}"
        );
    }
    // A zig-zag is much longer than the straight line.
    assert!(plan.path.length() > (common::goal() - common::start()).norm() + 2.0);
}
