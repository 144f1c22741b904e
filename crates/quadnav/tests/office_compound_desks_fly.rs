//! Golden test of `scenarios/office.toml`: L-shaped compound desks (screens and a desk top as
//! convex parts) and a walking person. The MPC (one half-space per nearby part) flies the exact-part
//! plan to the goal with zero collisions on the scenario's seed and 10 derived seeds, and the
//! exact-part plan is clearly shorter than the plan round each desk's bounding box.

mod flights;

use std::path::Path;

use quadnav::{episode_seed, Scenario};
use quadnav_plan::ObstacleModel;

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
    let runs: Vec<(u64, bool)> = std::iter::once((scn.file.seed, false))
        .chain((1..11u64).map(|i| (episode_seed(scn.file.seed, i), true)))
        .collect();
    let results = flights::fly_seeds(&scn, &runs);
    flights::assert_reached_without_collisions(&results);
    for (seed, ep) in &results {
        assert_eq!(ep.metrics.solver_fallbacks, 0, "seed {seed}");
    }
}

#[test]
fn exact_parts_give_a_shorter_path_than_bounding_boxes() {
    let length = |model| {
        let scn = office(model);
        let results = flights::fly_seeds(&scn, &[(scn.file.seed, false)]);
        flights::assert_reached_without_collisions(&results);
        let (_, ep) = results.into_iter().next().expect("one episode");
        ep.plan.expect("planned").smoothed.path.length()
    };
    let exact = length(ObstacleModel::Exact);
    let boxes = length(ObstacleModel::BoundingBox);
    println!("office: exact parts {exact:.2} m, bounding boxes {boxes:.2} m");
    // Start and goal are 11.66 m apart in a straight line, which the exact parts leave free.
    assert!(exact < 11.7, "{exact}");
    assert!(boxes > 1.05 * exact, "{boxes} vs {exact}");
}
