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
