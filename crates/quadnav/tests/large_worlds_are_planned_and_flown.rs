//! Golden test for the large worlds: the forest (320 pillars and boxes in a 30 × 30 m hall) and
//! the warehouse (1152 shelf boxes with narrow cross passages) are solved by every planner on
//! several seeds, and the MPC flies each to its goal with zero collisions.

use std::path::Path;

use quadnav::{episode_seed, run_episode, Outcome, RunOptions, Scenario};
use quadnav_control::ControllerKind;
use quadnav_plan::{Algorithm, BoxValidity, Validity};

fn load(name: &str) -> Scenario {
    Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(format!("{name}.toml")),
    )
    .expect("scenario loads")
}

fn every_planner_solves(name: &str, seeds: u64) {
    let scn = load(name);
    for alg in Algorithm::ALL {
        let mut cfg = scn.file.planner.clone();
        cfg.algorithm = alg;
        for i in 0..seeds {
            let seed = episode_seed(scn.file.seed, i);
            let plan = scn
                .plan(&scn.world, &cfg, seed)
                .unwrap_or_else(|e| panic!("{name}, {}, seed {seed}: {e}", alg.name()));
            let v = BoxValidity::from_world(&scn.world, scn.planning_bounds, plan.inflation);
            let pts = &plan.smoothed.path.points;
            assert!(
                pts.windows(2).all(|w| v.segment_valid(&w[0], &w[1])),
                "{name}, {}, seed {seed}: the delivered path clips",
                alg.name()
            );
        }
    }
}

fn mpc_flies(name: &str) {
    let scn = load(name);
    let opts = RunOptions {
        controller: ControllerKind::Mpc,
        seed: scn.file.seed,
        randomize_phases: false,
        keep_samples: false,
    };
    let ep = run_episode(&scn, &opts).expect("episode runs");
    assert!(
        matches!(ep.outcome, Outcome::ReachedGoal { .. }),
        "{name}: {:?}",
        ep.outcome
    );
    assert_eq!(ep.metrics.collisions, 0, "{name}");
    assert!(
        ep.metrics.min_clearance_m.is_some_and(|c| c > 0.0),
        "{name}"
    );
}

#[test]
fn forest_is_planned_by_every_planner_and_flown() {
    every_planner_solves("forest", 5);
    mpc_flies("forest");
}

#[test]
fn warehouse_is_planned_by_every_planner_and_flown() {
    every_planner_solves("warehouse", 5);
    mpc_flies("warehouse");
}
