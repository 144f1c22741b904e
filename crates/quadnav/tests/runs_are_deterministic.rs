//! Same scenario, same seed, same numbers — whatever the thread count.

use std::path::{Path, PathBuf};

use quadnav::cli::{parse_vary, sweep_rows, SweepRow};
use quadnav::{run_episode, RunOptions, Scenario};
use quadnav_control::ControllerKind;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

/// Everything in a row except wall times.
fn key(r: &SweepRow) -> String {
    format!(
        "{} {} {} {} {:.12} {} {:.12} {:.12} {:.12} {}",
        r.combo,
        r.episode,
        r.seed,
        r.outcome,
        r.rmse_m,
        r.collisions,
        r.min_clearance_m,
        r.time_to_goal_s,
        r.path_length_m,
        r.fallbacks
    )
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let scn = Scenario::load(&scenario("corridor.toml")).expect("loads");
    let opts = RunOptions {
        controller: ControllerKind::Mpc,
        seed: 7,
        randomize_phases: true,
        keep_samples: true,
    };
    let a = run_episode(&scn, &opts).expect("runs");
    let b = run_episode(&scn, &opts).expect("runs");
    assert_eq!(a.outcome, b.outcome);
    assert_eq!(a.samples.len(), b.samples.len());
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.pos, y.pos);
        assert_eq!(x.rpm, y.rpm);
    }
    assert_eq!(a.metrics.rmse_m, b.metrics.rmse_m);
    let other = run_episode(&scn, &RunOptions { seed: 8, ..opts }).expect("runs");
    assert_ne!(
        a.metrics.rmse_m, other.metrics.rmse_m,
        "a different seed should change the plan"
    );
}

#[test]
fn sweeps_do_not_depend_on_the_thread_count() {
    let path = scenario("corridor.toml");
    let vary = vec![parse_vary("planner.rrt.step=0.3,0.6").expect("parses")];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| sweep_rows(&path, 2, &vary, ControllerKind::Mpc, None))
            .expect("sweep runs")
    };
    let (one, labels) = run(1);
    let (many, _) = run(3);
    assert_eq!(labels.len(), 2);
    assert_eq!(one.len(), 4);
    let a: Vec<String> = one.iter().map(key).collect();
    let b: Vec<String> = many.iter().map(key).collect();
    assert_eq!(a, b);
}
