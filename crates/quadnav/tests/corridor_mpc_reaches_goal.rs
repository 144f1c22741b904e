//! Golden test: the MPC flies the paper's corridor to the goal with zero collisions, on the
//! scenario's own seed and on 20 derived seeds (planner randomness and students' phases vary).

mod flights;

use std::path::Path;

use quadnav::{episode_seed, run_episode, Outcome, RunOptions, Scenario};
use quadnav_control::ControllerKind;

fn corridor() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml"))
        .expect("corridor loads")
}

#[test]
fn corridor_with_the_scenario_seed_matches_the_paper() {
    let scn = corridor();
    let opts = RunOptions {
        controller: ControllerKind::Mpc,
        seed: scn.file.seed,
        randomize_phases: false,
        keep_samples: false,
    };
    let ep = run_episode(&scn, &opts).expect("episode runs");
    assert!(
        matches!(ep.outcome, Outcome::ReachedGoal { .. }),
        "{:?}",
        ep.outcome
    );
    assert_eq!(ep.metrics.collisions, 0);
    // The paper reports 0.0566 m on its corridor; the target is 0.05 m.
    assert!(ep.metrics.rmse_m <= 0.05, "RMSE {}", ep.metrics.rmse_m);
    assert!(ep.metrics.min_clearance_m.is_some_and(|c| c > 0.0));
    assert_eq!(ep.metrics.solver_fallbacks, 0);
}

#[test]
fn corridor_reaches_the_goal_without_collisions_on_20_seeds() {
    let scn = corridor();
    let runs: Vec<(u64, bool)> = (0..20u64)
        .map(|i| (episode_seed(scn.file.seed, i), true))
        .collect();
    flights::assert_reached_without_collisions(&flights::fly_seeds(&scn, &runs));
}
