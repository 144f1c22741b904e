//! Lazy PRM checks an edge only when its search reaches a node through it, yet returns the path
//! eager PRM (every edge checked when joined) returns: the shortest in the roadmap of valid
//! edges. On the partition corridor, whose walls block many edges, for several seeds: the same
//! path, with far fewer validity checks.
mod common;

use quadnav_plan::{planner_for, Algorithm, PlannerConfig, Validity};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn lazy_prm_finds_the_eager_path_with_fewer_checks() {
    let world = common::partition_corridor();
    let mut cfg = PlannerConfig::default();
    let (mut lazy_checks, mut eager_checks) = (0, 0);
    for seed in 0..8 {
        let mut plans = Vec::new();
        for lazy in [true, false] {
            cfg.prm.lazy = lazy;
            let v = common::validity(&world);
            let plan = planner_for(Algorithm::Prm, &cfg)
                .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(seed))
                .expect("valid problem");
            assert!(plan.status.is_solved(), "seed {seed}, lazy {lazy}");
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
    assert!(
        2 * lazy_checks < eager_checks,
        "lazy {lazy_checks} vs eager {eager_checks} checks"
    );
}
