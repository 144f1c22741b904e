//! Lazy PRM where the checks go through the grid broad phase (more boxes than a plain scan is
//! kept for): the same path as eager PRM seed by seed. And every planner (lazy and eager PRM
//! included) under iteration budgets too tight to finish: never more iterations than the budget,
//! a valid path or a clean `IterationLimit`.
mod common;

use quadnav_plan::Validity;
use quadnav_plan::{planner_for, Algorithm, Budget, PlanProblem, PlanStatus, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn lazy_prm_matches_eager_prm_through_the_grid() {
    let world = common::pillared_partition_corridor();
    let v = common::validity(&world);
    assert!(
        v.boxes().len() >= quadnav_core::bvh::LINEAR_BELOW,
        "{} boxes: the grid would not be used",
        v.boxes().len()
    );
    let (lazy_checks, eager_checks) = common::lazy_and_eager_prm_agree(&world, 0..6);
    assert!(
        lazy_checks < eager_checks,
        "lazy {lazy_checks} vs eager {eager_checks} checks"
    );
}

#[test]
fn every_planner_stops_at_tight_iteration_budgets() {
    let world = common::pillared_partition_corridor();
    let v = common::validity(&world);
    let mut cfg = PlannerConfig::default();
    let mut stopped = 0;
    let variants = Algorithm::ALL
        .into_iter()
        .map(|alg| (alg, false))
        .chain([(Algorithm::Prm, true)]);
    for (alg, eager) in variants {
        cfg.prm.lazy = !eager;
        for max_iterations in [1, 2, 10, 50, 200, 1000, 3000] {
            let problem = PlanProblem {
                budget: Budget {
                    max_iterations,
                    time_limit: 10.0,
                },
                ..common::problem()
            };
            for seed in 0..3 {
                let plan = planner_for(alg, &cfg)
                    .plan(&problem, &v, &mut ChaCha8Rng::seed_from_u64(seed))
                    .expect("valid problem");
                let what = format!(
                    "{}{}, budget {max_iterations}, seed {seed}",
                    alg.name(),
                    if eager { " (eager)" } else { "" }
                );
                assert!(
                    plan.stats.iterations <= max_iterations,
                    "{what}: {} iterations",
                    plan.stats.iterations
                );
                if plan.status.is_solved() {
                    for w in plan.path.points.windows(2) {
                        assert!(v.segment_valid(&w[0], &w[1]), "{what}");
                    }
                } else {
                    assert_eq!(plan.status, PlanStatus::IterationLimit, "{what}");
                    assert!(plan.path.is_empty(), "{what}");
                    stopped += 1;
                }
            }
        }
    }
    // Budgets of 1, 2 and 10 iterations cannot be enough for any planner here.
    assert!(
        stopped >= 6 * 3 * 3,
        "only {stopped} attempts stopped at the budget"
    );
}
