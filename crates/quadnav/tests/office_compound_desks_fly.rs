//! Golden test of `scenarios/office.toml`: L-shaped compound desks (screens and a desk top as
//! convex parts) and a walking person. The MPC (one half-space per nearby part) flies the exact-part
//! plan to the goal with zero collisions on the scenario's seed and 10 derived seeds, and the
//! exact-part plan is clearly shorter than the plan round each desk's bounding box.

use std::path::Path;

use quadnav::{episode_seed, run_episode, Outcome, RunOptions, Scenario};
use quadnav_control::ControllerKind;
use quadnav_plan::ObstacleModel;
use rayon::prelude::*;

fn path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/office.toml")
}

fn office(model: ObstacleModel) -> Scenario {
    let mut file = Scenario::load(&path())
        .expect("office loads")
        .resolved_file();
    file.planner.obstacles = model;
    Scenario::resolve(&path(), file).expect("resolves")
}

#[test]
fn office_is_flown_without_collisions_on_11_seeds() {
    let scn = office(ObstacleModel::Exact);
    assert!(
        scn.world
            .obstacles()
            .iter()
            .any(|o| o.name == "desk_1/screen_short"),
        "compound parts are named desk/part"
    );
    let results: Vec<_> = (0..11u64)
        .into_par_iter()
        .map(|i| {
            let seed = if i == 0 {
                scn.file.seed
            } else {
                episode_seed(scn.file.seed, i)
            };
            let opts = RunOptions {
                controller: ControllerKind::Mpc,
                seed,
                randomize_phases: i > 0,
                keep_samples: false,
            };
            (seed, run_episode(&scn, &opts).expect("episode runs"))
        })
        .collect();
    for (seed, ep) in &results {
        assert!(
            matches!(ep.outcome, Outcome::ReachedGoal { .. }),
            "seed {seed}: {:?}",
            ep.outcome
        );
        assert_eq!(ep.metrics.collisions, 0, "seed {seed}");
        assert_eq!(ep.metrics.solver_fallbacks, 0, "seed {seed}");
    }
}

#[test]
fn exact_parts_give_a_shorter_path_than_bounding_boxes() {
    let length = |model| {
        let scn = office(model);
        let opts = RunOptions {
            controller: ControllerKind::Mpc,
            seed: scn.file.seed,
            randomize_phases: false,
            keep_samples: false,
        };
        let ep = run_episode(&scn, &opts).expect("episode runs");
        assert!(
            matches!(ep.outcome, Outcome::ReachedGoal { .. }),
            "{model:?}"
        );
        assert_eq!(ep.metrics.collisions, 0, "{model:?}");
        ep.plan.expect("planned").smoothed.path.length()
    };
    let exact = length(ObstacleModel::Exact);
    let boxes = length(ObstacleModel::BoundingBox);
    println!("office: exact parts {exact:.2} m, bounding boxes {boxes:.2} m");
    // Start and goal are 11.66 m apart in a straight line, which the exact parts leave free.
    assert!(exact < 11.7, "{exact}");
    assert!(boxes > 1.05 * exact, "{boxes} vs {exact}");
}
