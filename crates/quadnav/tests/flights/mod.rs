//! Shared closed-loop checks of the golden tests: fly a scenario's MPC on a list of seeds (in
//! parallel) and require every episode to reach the goal without a collision.
#![allow(dead_code)]

use quadnav::{run_episode, Episode, Outcome, RunOptions, Scenario};
use quadnav_control::ControllerKind;
use rayon::prelude::*;

/// Flies the MPC on `scn` once per `(seed, randomize_phases)`; returns (seed, episode).
pub fn fly_seeds(scn: &Scenario, runs: &[(u64, bool)]) -> Vec<(u64, Episode)> {
    runs.par_iter()
        .map(|&(seed, randomize_phases)| {
            let opts = RunOptions {
                controller: ControllerKind::Mpc,
                seed,
                randomize_phases,
                keep_samples: false,
            };
            (seed, run_episode(scn, &opts).expect("episode runs"))
        })
        .collect()
}

/// Every episode reached the goal with 0 collisions.
pub fn assert_reached_without_collisions(results: &[(u64, Episode)]) {
    for (seed, ep) in results {
        assert!(
            matches!(ep.outcome, Outcome::ReachedGoal { .. }),
            "seed {seed}: {:?}",
            ep.outcome
        );
        assert_eq!(ep.metrics.collisions, 0, "seed {seed}");
    }
}
