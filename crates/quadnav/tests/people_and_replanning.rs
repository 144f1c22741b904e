//! Flying among people and around obstacles that appear, through the one episode loop: the
//! blocked corridor is only solved by a replan; the crowd flies with people the drone only
//! observes; a crowd is the same for the same seed; the oracle ablation is refused where the
//! future cannot be known.

mod flights;

use std::path::Path;

use quadnav::{run_episode, Outcome, RunOptions, Scenario};
use quadnav_control::ControllerKind;

fn scenario(path: &str, edit: impl FnOnce(&mut toml::Table)) -> Result<Scenario, String> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path);
    let mut table = Scenario::read_table(&p).map_err(|e| e.to_string())?;
    edit(&mut table);
    Scenario::from_table(&p, table).map_err(|e| e.to_string())
}

fn set(table: &mut toml::Table, section: &str, key: &str, value: toml::Value) {
    let mut t = table;
    for part in section.split('.') {
        t = t
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("a table");
    }
    t.insert(key.into(), value);
}

fn opts(seed: u64) -> RunOptions {
    RunOptions {
        controller: ControllerKind::Mpc,
        seed,
        randomize_phases: true,
        keep_samples: false,
    }
}

#[test]
fn the_blocked_corridor_needs_a_replan() {
    let with = scenario("scenarios/blocked.toml", |_| {}).expect("valid");
    let without = scenario("scenarios/blocked.toml", |t| {
        set(t, "replan", "enabled", toml::Value::Boolean(false))
    })
    .expect("valid");
    for seed in [1, 2, 3] {
        let ep = run_episode(&with, &opts(seed)).expect("runs");
        assert!(
            matches!(ep.outcome, Outcome::ReachedGoal { .. }),
            "seed {seed}: {:?}",
            ep.outcome
        );
        assert!(ep.metrics.replans >= 1, "seed {seed}: no replan");
        let first = &ep.replans[0];
        assert!(
            first.reason.contains("dropped_box") && first.t >= 6.0 && first.applied_at.is_some(),
            "seed {seed}: {first:?}"
        );
        let stuck = run_episode(&without, &opts(seed)).expect("runs");
        assert!(
            !stuck.outcome.is_success(),
            "seed {seed}: reached the goal without replanning"
        );
        assert_eq!(stuck.metrics.replans, 0);
    }
}

#[test]
fn the_crowd_flies_on_observations_and_repeats_per_seed() {
    let scn = scenario("scenarios/crowd.toml", |_| {}).expect("valid");
    let results = flights::fly_seeds(&scn, &[(11, true), (12, true), (11, true)]);
    let (a, b, c) = (&results[0].1, &results[1].1, &results[2].1);
    for (seed, ep) in &results {
        assert_eq!(ep.metrics.prediction, "constant_velocity");
        let moving = ep
            .metrics
            .moving_obstacles
            .as_ref()
            .expect("moving-obstacle metrics");
        assert_eq!(moving.count, 14, "seed {seed}");
        assert_eq!(moving.people, 14, "seed {seed}");
        assert!(moving.min_clearance_m.is_finite(), "seed {seed}");
        assert!(ep.outcome.is_success(), "seed {seed}: {:?}", ep.outcome);
    }
    // Same seed, same numbers; another seed, another crowd.
    // (Timing aside.)
    assert_eq!(a.outcome, c.outcome);
    assert_eq!(a.metrics.rmse_m, c.metrics.rmse_m);
    assert_eq!(a.metrics.path_length_m, c.metrics.path_length_m);
    assert_eq!(a.metrics.moving_obstacles, c.metrics.moving_obstacles);
    assert_eq!(a.metrics.solve_iterations, c.metrics.solve_iterations);
    assert_ne!(a.metrics.rmse_m, b.metrics.rmse_m);
}

#[test]
fn the_oracle_is_refused_for_people_who_react() {
    let e = scenario("scenarios/crowd.toml", |t| {
        set(
            t,
            "world.crowd.generate",
            "reacts",
            toml::Value::Boolean(true),
        );
        set(
            t,
            "controller.prediction",
            "model",
            toml::Value::String("oracle".into()),
        );
    })
    .expect_err("refused");
    assert!(
        e.contains("controller.prediction.model") && e.contains("person_0"),
        "{e}"
    );
    // People who ignore the drone can be foreseen: the same ablation loads.
    scenario("scenarios/crowd.toml", |t| {
        set(
            t,
            "controller.prediction",
            "model",
            toml::Value::String("oracle".into()),
        )
    })
    .expect("valid");
}

#[test]
fn scripted_obstacles_are_moving_obstacles_not_people() {
    // The corridor's two students move by a motion law: they are measured as moving
    // obstacles, and none of them is counted as a person. A fixed obstacle that appears (the
    // blocked corridor's dropped box) is not one of them.
    for path in ["scenarios/corridor.toml", "scenarios/blocked.toml"] {
        let scn = scenario(path, |_| {}).expect("valid");
        let ep = run_episode(&scn, &opts(1)).expect("runs");
        let moving = ep
            .metrics
            .moving_obstacles
            .as_ref()
            .expect("moving obstacles");
        assert_eq!((moving.count, moving.people), (2, 0), "{path}");
        assert!(moving.min_clearance_m.is_finite() && moving.min_clearance_m > 0.0);
    }
}
