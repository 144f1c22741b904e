//! A start or goal inside an (inflated) obstacle, outside the planning bounds or not finite is an
//! error naming what is wrong, before any planning.
mod common;

use quadnav_core::nalgebra::Vector3;
use quadnav_plan::{plan_reference, planner_for, Algorithm, PlanError, PlanProblem, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn err_for(start: Vector3<f64>, goal: Vector3<f64>) -> PlanError {
    plan_reference(
        &common::corridor(),
        &PlannerConfig::default(),
        common::bounds(),
        common::DRONE_RADIUS,
        start,
        goal,
        &mut ChaCha8Rng::seed_from_u64(0),
    )
    .expect_err("must be rejected")
}

#[test]
fn start_inside_a_table_is_rejected() {
    let e = err_for(Vector3::new(3.0, -0.5, 0.5), common::goal());
    assert!(
        matches!(e, PlanError::BadEndpoint { which: "start", .. }),
        "{e}"
    );
    assert!(e.to_string().contains("table_1"), "{e}");
}

#[test]
fn goal_within_the_inflation_of_a_table_is_rejected() {
    // 5 cm above table_3's top (0.75 m): inside its box inflated by 0.06 + 0.1 m.
    let e = err_for(common::start(), Vector3::new(9.0, 0.0, 0.8));
    assert!(e.to_string().starts_with("goal"), "{e}");
    assert!(e.to_string().contains("table_3"), "{e}");
}

#[test]
fn goal_outside_the_bounds_is_rejected() {
    let e = err_for(common::start(), Vector3::new(12.5, 0.0, 0.5));
    assert!(e.to_string().contains("outside the planning bounds"), "{e}");
}

#[test]
fn non_finite_start_is_rejected() {
    let e = err_for(Vector3::new(f64::NAN, 0.0, 0.5), common::goal());
    assert!(e.to_string().contains("not finite"), "{e}");
}

#[test]
fn every_planner_rejects_before_planning() {
    let world = common::corridor();
    let v = common::validity(&world);
    let problem = PlanProblem {
        start: Vector3::new(6.0, 0.5, 0.3),
        ..common::problem()
    };
    for alg in Algorithm::ALL {
        let r = planner_for(alg, &PlannerConfig::default()).plan(
            &problem,
            &v,
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        assert!(
            matches!(r, Err(PlanError::BadEndpoint { which: "start", .. })),
            "{}",
            alg.name()
        );
    }
}

#[test]
fn bad_config_is_rejected_with_its_key() {
    let cfg = PlannerConfig {
        rrt: quadnav_plan::config::RrtConfig {
            step: 0.0,
            ..Default::default()
        },
        ..PlannerConfig::default()
    };
    let e = plan_reference(
        &common::corridor(),
        &cfg,
        common::bounds(),
        common::DRONE_RADIUS,
        common::start(),
        common::goal(),
        &mut ChaCha8Rng::seed_from_u64(0),
    )
    .expect_err("bad step");
    // The workspace's one configuration error: key, value and allowed range, readable apart.
    let quadnav_plan::PlanError::Config(c) = &e else {
        panic!("not a configuration error: {e}");
    };
    assert_eq!(c.key, "planner.rrt.step");
    assert_eq!(c.value.as_deref(), Some("0"));
    assert_eq!(c.allowed.as_deref(), Some("in [0.001, 10000]"));
    assert_eq!(
        e.to_string(),
        "`planner.rrt.step`: must be in [0.001, 10000], got 0"
    );
}

#[test]
fn bounds_whose_extent_overflows_are_rejected_by_every_planner() {
    // Finite corners 2e308 apart (an infinite extent), and exactly f64::MAX apart (a finite
    // extent whose sampling scale overflows): both refused, not a panic in the sampler.
    let world = common::corridor();
    let v = common::validity(&world);
    let half = f64::MAX / 2.0;
    for (lo, hi) in [(-1e308, 1e308), (-half, half)] {
        let problem = PlanProblem {
            bounds: quadnav_core::Aabb::new([lo, -1.0, 0.0], [hi, 1.0, 3.0]),
            ..common::problem()
        };
        for alg in Algorithm::ALL {
            let e = planner_for(alg, &PlannerConfig::default())
                .plan(&problem, &v, &mut ChaCha8Rng::seed_from_u64(0))
                .expect_err("an overflowing extent must be refused");
            assert!(
                e.to_string().contains("finite extent"),
                "{}: {e}",
                alg.name()
            );
        }
    }
}
