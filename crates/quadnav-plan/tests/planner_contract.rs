//! The generic planner contract, run for every planner on the corridor and the partition
//! corridor: an exact path from the start to the goal whose every segment is valid, honest stats,
//! and a delivered reference through the whole pipeline.
mod common;

use quadnav_core::Reference;
use quadnav_plan::{plan_reference, planner_for, Algorithm, PlanStatus, PlannerConfig, Validity};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn every_planner_meets_the_contract() {
    for world in [common::corridor(), common::partition_corridor()] {
        let v = common::validity(&world);
        for alg in Algorithm::ALL {
            let cfg = PlannerConfig {
                algorithm: alg,
                ..PlannerConfig::default()
            };
            let planner = planner_for(alg, &cfg);
            assert_eq!(planner.name(), alg.name());
            let plan = planner
                .plan(&common::problem(), &v, &mut ChaCha8Rng::seed_from_u64(11))
                .expect("valid problem");
            assert_eq!(plan.status, PlanStatus::Exact, "{}", alg.name());
            let p = &plan.path.points;
            assert_eq!(p[0], common::start(), "{}", alg.name());
            assert_eq!(
                *p.last().expect("non-empty"),
                common::goal(),
                "{}",
                alg.name()
            );
            assert!(
                p.windows(2).all(|w| v.segment_valid(&w[0], &w[1])),
                "{}",
                alg.name()
            );
            assert!(
                plan.stats.iterations > 0 && plan.stats.nodes > 0 && plan.stats.validity_checks > 0,
                "{}",
                alg.name()
            );
            assert!(plan.stats.time_s >= 0.0 && plan.stats.time_s < cfg.time_limit);
            let r = plan_reference(
                &world,
                &cfg,
                common::bounds(),
                common::DRONE_RADIUS,
                common::start(),
                common::goal(),
                &mut ChaCha8Rng::seed_from_u64(11),
            )
            .expect("solvable");
            assert!(
                r.smoothed
                    .path
                    .points
                    .windows(2)
                    .all(|w| v.segment_valid(&w[0], &w[1])),
                "{}",
                alg.name()
            );
            assert!(r.shortcut.length() <= plan.path.length() + 1e-9);
            assert!(r.reference.duration() > 0.0);
            eprintln!(
                "{:12} raw {:6.2} m, shortcut {:6.2} m, smoothed {:6.2} m, {:?}, {} iterations, {:.2} ms",
                alg.name(),
                plan.path.length(),
                r.shortcut.length(),
                r.smoothed.path.length(),
                r.smoothed.outcome,
                plan.stats.iterations,
                plan.stats.time_s * 1e3
            );
        }
    }
}
