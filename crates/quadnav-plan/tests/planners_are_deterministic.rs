//! Every planner draws its randomness from the passed ChaCha8Rng only: the same seed gives the
//! same path, through the whole `plan_reference` pipeline too.
mod common;

use quadnav_plan::{plan_reference, planner_for, Algorithm, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn planners_are_deterministic() {
    let world = common::corridor();
    let v = common::validity(&world);
    let cfg = PlannerConfig::default();
    for alg in Algorithm::ALL {
        let p = planner_for(alg, &cfg);
        let a = p
            .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(7))
            .expect("valid");
        let b = p
            .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(7))
            .expect("valid");
        assert_eq!(a.path, b.path, "{}", alg.name());
        assert_eq!(a.stats.iterations, b.stats.iterations, "{}", alg.name());
    }
    let rrt = planner_for(Algorithm::Rrt, &cfg);
    let a = rrt
        .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(1))
        .expect("valid");
    let b = rrt
        .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(2))
        .expect("valid");
    assert_ne!(a.path, b.path, "different seeds explore differently");
}

#[test]
fn plans_on_a_threads_spare_trees_equal_plans_on_new_ones() {
    // The RRTs reuse the trees of the thread's earlier plans: a plan after others (whose trees
    // split their indices) equals the same plan in a new thread.
    let world = common::partition_corridor();
    let cfg = PlannerConfig::default();
    for alg in [Algorithm::Rrt, Algorithm::RrtConnect] {
        let plan = |seed: u64| {
            let v = common::validity(&world);
            planner_for(alg, &cfg)
                .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(seed))
                .expect("valid")
        };
        // This thread's spares: trees past one index leaf (128 nodes), small enough to be kept.
        let warm = plan(100);
        assert!(
            (300..=3000).contains(&warm.stats.nodes),
            "{} grew {} nodes",
            alg.name(),
            warm.stats.nodes
        );
        let fresh: Vec<_> = std::thread::scope(|s| {
            (0..6)
                .map(|seed| s.spawn(move || plan(seed)).join().expect("no panic"))
                .collect()
        });
        for (seed, f) in fresh.iter().enumerate() {
            let again = plan(seed as u64);
            assert_eq!(again.path, f.path, "{} seed {seed}", alg.name());
            assert_eq!(again.stats.iterations, f.stats.iterations);
            assert_eq!(again.stats.validity_checks, f.stats.validity_checks);
            assert_eq!(again.tree, f.tree, "{} seed {seed}", alg.name());
        }
    }
}

#[test]
fn plan_reference_is_deterministic() {
    let world = common::partition_corridor();
    let cfg = PlannerConfig::default();
    let run = || {
        plan_reference(
            &world,
            &cfg,
            common::bounds(),
            common::DRONE_RADIUS,
            common::start(),
            common::goal(),
            &mut ChaCha8Rng::seed_from_u64(42),
        )
        .expect("solvable")
    };
    let (a, b) = (run(), run());
    assert_eq!(a.smoothed.path, b.smoothed.path);
    assert_eq!(a.reference, b.reference);
}
