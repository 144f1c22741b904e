//! With the goal walled off, every planner ends with a failure status within its budget (no
//! hang), and `plan_reference` reports `PlanError::NoPath`.
mod common;

use std::time::Instant;

use quadnav_plan::{
    plan_reference, planner_for, Algorithm, Budget, PlanError, PlanProblem, PlannerConfig,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const TIME_LIMIT: f64 = 1.0;
/// Slack for the last iteration and for building grids before the clock is read, s.
const SLACK: f64 = 0.5;

#[test]
fn unreachable_goal_fails_within_budget() {
    let world = common::blocked_corridor();
    let v = common::validity(&world);
    let cfg = PlannerConfig::default();
    let problem = PlanProblem {
        budget: Budget {
            max_iterations: 20_000,
            time_limit: TIME_LIMIT,
        },
        ..common::problem()
    };
    for alg in Algorithm::ALL {
        let t0 = Instant::now();
        let plan = planner_for(alg, &cfg)
            .plan(&problem, &v, &mut ChaCha8Rng::seed_from_u64(3))
            .expect("valid problem");
        let wall = t0.elapsed().as_secs_f64();
        assert!(
            !plan.status.is_solved(),
            "{}: {:?}",
            alg.name(),
            plan.status
        );
        assert!(plan.path.is_empty());
        assert!(wall < TIME_LIMIT + SLACK, "{} took {wall} s", alg.name());
        eprintln!(
            "{}: {:?} after {} iterations, {:.3} s",
            alg.name(),
            plan.status,
            plan.stats.iterations,
            plan.stats.time_s
        );
    }
}

#[test]
fn wall_time_budget_stops_a_long_search() {
    let world = common::blocked_corridor();
    let v = common::validity(&world);
    let problem = PlanProblem {
        budget: Budget {
            max_iterations: u64::MAX,
            time_limit: 0.2,
        },
        ..common::problem()
    };
    let plan = planner_for(Algorithm::Rrt, &PlannerConfig::default())
        .plan(&problem, &v, &mut ChaCha8Rng::seed_from_u64(3))
        .expect("valid problem");
    assert_eq!(plan.status, quadnav_plan::PlanStatus::Timeout);
    assert!(plan.stats.time_s < 0.2 + SLACK);
}

#[test]
fn plan_reference_reports_no_path() {
    let world = common::blocked_corridor();
    let cfg = PlannerConfig {
        max_iterations: 20_000,
        time_limit: TIME_LIMIT,
        ..PlannerConfig::default()
    };
    let err = plan_reference(
        &world,
        &cfg,
        common::bounds(),
        common::DRONE_RADIUS,
        common::start(),
        common::goal(),
        &mut ChaCha8Rng::seed_from_u64(0),
    )
    .expect_err("no path");
    assert!(matches!(err, PlanError::NoPath { .. }), "{err}");
    assert!(err.to_string().contains("rrt"), "{err}");
}
