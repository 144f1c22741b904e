//! Faster flight: the figure-8 at 2 m/s mean speed (period 3.049 s; the paper's is 0.91 m/s).
//! The default tilt bound (0.5 rad) cannot produce the ~8.5 m/s² the curve needs; with 0.8 rad
//! the exact tilt map (`controller.mpc.tilt_mapping = "exact"`) removes the small-angle model's
//! error.

use std::path::Path;

use quadnav::cli::load_with;
use quadnav::runner::{run_episode, RunOptions};
use quadnav_control::ControllerKind;

fn rmse(sets: &[&str]) -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/figure8.toml");
    let mut all = vec!["reference.period=3.049".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let scn = load_with(&path, &all).expect("loads");
    let ep = run_episode(
        &scn,
        &RunOptions {
            controller: ControllerKind::Mpc,
            seed: scn.file.seed,
            randomize_phases: false,
            keep_samples: false,
        },
    )
    .expect("runs");
    assert!(ep.outcome.is_success(), "{sets:?}: {:?}", ep.outcome);
    ep.metrics.rmse_m
}

#[test]
fn the_exact_tilt_map_tracks_a_two_metre_per_second_figure8() {
    let bounded = rmse(&[]);
    let small = rmse(&["controller.mpc.tilt_max=0.8"]);
    let exact = rmse(&[
        "controller.mpc.tilt_max=0.8",
        "controller.mpc.tilt_mapping=\"exact\"",
    ]);
    assert!(exact < 0.04, "exact {exact}");
    assert!(exact < 0.8 * small, "exact {exact} vs small-angle {small}");
    assert!(small < bounded, "tilt 0.8 {small} vs 0.5 {bounded}");
}
