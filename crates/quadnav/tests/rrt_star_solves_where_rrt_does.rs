//! RRT* finds a first path wherever RRT does: on a volume packed with 300 boxes, where RRT needs
//! ~10,000 samples, RRT* samples past its refinement budget until its first path instead of
//! giving up at it (it used to solve 3 of these 20 seeds).

use quadnav::Scenario;
use quadnav_plan::Algorithm;

fn packed() -> Scenario {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/cluttered.toml");
    let mut table = Scenario::read_table(&path).expect("reads");
    table["world"]["random_boxes"]["count"] = toml::Value::Integer(300);
    Scenario::from_table(&path, table).expect("valid")
}

#[test]
fn rrt_star_solves_every_seed_rrt_solves() {
    let scn = packed();
    let world = scn.world.static_view().expect("static view");
    let mut late_first_paths = 0;
    for seed in 0..20 {
        let mut cfg = scn.file.planner.clone();
        cfg.algorithm = Algorithm::Rrt;
        let rrt = scn.plan(&world, &cfg, seed).expect("RRT solves");
        cfg.algorithm = Algorithm::RrtStar;
        let star = scn.plan(&world, &cfg, seed).unwrap_or_else(|e| {
            panic!(
                "seed {seed}: RRT solved in {} iterations, RRT*: {e}",
                rrt.plan.stats.iterations
            )
        });
        late_first_paths += usize::from(star.plan.stats.iterations > cfg.rrt_star.iterations);
    }
    // The packed volume does need the samples past the budget.
    assert!(late_first_paths > 0);
}
