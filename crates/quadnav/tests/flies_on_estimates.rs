//! Flying on estimates (`[sensors]`, `[wind]`, `[mismatch]`, `sim.actuator_delay`): the shipped
//! mocap scenarios fly within their targets, the metrics report the estimator, ideal scenarios
//! are unchanged, and bad keys are refused by name.

use std::path::{Path, PathBuf};

use quadnav::cli::load_with;
use quadnav::runner::{run_episode, RunOptions};
use quadnav::Scenario;
use quadnav_control::ControllerKind;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}.toml"))
}

fn fly(scn: &Scenario) -> quadnav::runner::Episode {
    run_episode(
        scn,
        &RunOptions {
            controller: ControllerKind::Mpc,
            seed: scn.file.seed,
            randomize_phases: false,
            keep_samples: false,
        },
    )
    .expect("the episode runs")
}

#[test]
fn figure8_on_mocap_and_ekf_tracks_like_the_truth_fed_run() {
    let still = [
        "mismatch.mass=0".to_string(),
        "wind.mean=0".to_string(),
        "wind.turbulence=0".to_string(),
    ];
    let scn = load_with(&scenario("figure8_mocap"), &still).expect("loads");
    let ep = fly(&scn);
    assert!(ep.outcome.is_success(), "{:?}", ep.outcome);
    let m = &ep.metrics;
    // Target: ≤ 0.02 m (the truth-fed run: 0.0074 m).
    assert!(m.rmse_m < 0.02, "RMSE {}", m.rmse_m);
    let est = m.estimation_rmse_m.expect("an estimate was flown");
    assert!(est < 2e-3, "estimation RMSE {est}");
    let e = m.estimation.expect("estimator statistics");
    assert!(e.fused > 2900, "fused {}", e.fused);
    assert!((6.0..13.0).contains(&e.nees_mean), "NEES {}", e.nees_mean);
    assert!(m.mismatch.is_none());
}

#[test]
fn figure8_with_mismatch_and_wind_stays_within_five_centimetres() {
    let scn = Scenario::load(&scenario("figure8_mocap")).expect("loads");
    let ep = fly(&scn);
    assert!(ep.outcome.is_success(), "{:?}", ep.outcome);
    assert!(ep.metrics.rmse_m < 0.05, "RMSE {}", ep.metrics.rmse_m);
    let mm = ep.metrics.mismatch.expect("mismatch reported");
    assert!((mm.mass - 0.1).abs() < 1e-12);
    // Without the disturbance estimate the heavier plant and the wind leave an offset the
    // shipped scenario's estimate (controller.mpc.disturbance_tau = 0.5) removes.
    let plain = load_with(
        &scenario("figure8_mocap"),
        &["controller.mpc.disturbance_tau=0".into()],
    )
    .expect("loads");
    let without = fly(&plain).metrics.rmse_m;
    assert!(
        without > 2.0 * ep.metrics.rmse_m,
        "{without} vs {}",
        ep.metrics.rmse_m
    );
    assert!(without < 0.05, "{without}");
}

#[test]
fn the_corridor_on_estimates_reaches_the_goal_without_contact() {
    let scn = Scenario::load(&scenario("corridor_mocap")).expect("loads");
    let ep = fly(&scn);
    assert!(
        matches!(ep.outcome, quadnav::Outcome::ReachedGoal { .. }),
        "{:?}",
        ep.outcome
    );
    assert_eq!(ep.metrics.collisions, 0);
    assert!(ep.metrics.estimation_rmse_m.expect("estimated") < 3e-3);
}

#[test]
fn ideal_sensing_reports_no_estimator_and_the_same_numbers() {
    let scn = Scenario::load(&scenario("figure8")).expect("loads");
    let ep = fly(&scn);
    assert!(ep.metrics.estimation.is_none() && ep.metrics.estimation_rmse_m.is_none());
    // The shipped figure-8's published RMSE (README): 0.0074 m.
    assert!(
        (ep.metrics.rmse_m - 0.0074).abs() < 5e-4,
        "{}",
        ep.metrics.rmse_m
    );
}

#[test]
fn actuator_delay_is_absorbed_up_to_a_limit() {
    let run = |d: &str| {
        let scn =
            load_with(&scenario("figure8"), &[format!("sim.actuator_delay={d}")]).expect("loads");
        fly(&scn)
    };
    let (base, late, later) = (run("0"), run("0.02"), run("0.05"));
    // 20 ms (5 plant steps) is absorbed by the attitude loop; 50 ms makes it unstable.
    assert!(late.outcome.is_success());
    assert!(late.metrics.rmse_m < 1.1 * base.metrics.rmse_m);
    assert!(late.metrics.rmse_m != base.metrics.rmse_m);
    assert!(!later.outcome.is_success(), "{:?}", later.outcome);
}

#[test]
fn bad_sensing_keys_are_refused_by_name() {
    for (set, key) in [
        ("sensors.imu.rate_hz=500", "sensors.imu.rate_hz"),
        ("sensors.noise_scale=-1", "sensors.noise_scale"),
        ("wind.turbulence=-0.5", "wind.turbulence"),
        ("mismatch.mass=7", "mismatch.mass"),
        ("sim.actuator_delay=3", "sim.actuator_delay"),
        ("sensors.source=\"gps\"", "gps"),
    ] {
        let e = load_with(&scenario("figure8_mocap"), &[set.to_string()]).expect_err(set);
        let message = format!("{e:#}");
        assert!(message.contains(key), "{set}: {message}");
    }
}
