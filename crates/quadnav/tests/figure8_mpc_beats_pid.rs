//! Golden test: the paper's Table I on the figure-8. The MPC tracks far better than the
//! DSLPIDControl port, which reproduces gym-pybullet-drones' own figure (≈ 0.43 m).

use std::path::Path;

use quadnav::{run_episode, Episode, RunOptions, Scenario};
use quadnav_control::ControllerKind;

fn fly(file: &str, controller: ControllerKind) -> Episode {
    let scn = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(file),
    )
    .expect("scenario loads");
    let opts = RunOptions {
        controller,
        seed: scn.file.seed,
        randomize_phases: false,
        keep_samples: false,
    };
    run_episode(&scn, &opts).expect("episode runs")
}

#[test]
fn mpc_rmse_is_well_below_the_pid_baseline() {
    let mpc = fly("figure8.toml", ControllerKind::Mpc);
    let pid = fly("figure8.toml", ControllerKind::Pid);
    assert!(mpc.outcome.is_success() && pid.outcome.is_success());
    assert_eq!(mpc.metrics.collisions + pid.metrics.collisions, 0);
    assert!(
        mpc.metrics.rmse_m <= 0.02,
        "MPC RMSE {}",
        mpc.metrics.rmse_m
    );
    assert!(
        pid.metrics.rmse_m > 10.0 * mpc.metrics.rmse_m,
        "PID {} vs MPC {}",
        pid.metrics.rmse_m,
        mpc.metrics.rmse_m
    );
    // 30 s at 48 Hz, hover excluded.
    assert!(
        (1430..=1450).contains(&mpc.metrics.steps),
        "{}",
        mpc.metrics.steps
    );
}

#[test]
fn dslpid_port_reproduces_gym_pybullet_drones_with_pybullet_damping() {
    let pid = fly("figure8_pybullet.toml", ControllerKind::Pid);
    // gym-pybullet-drones in PyBullet: 0.432 m; the paper: 0.4296 m. Issue bound: ±10%.
    assert!(
        (pid.metrics.rmse_m - 0.43).abs() <= 0.043,
        "PID RMSE {}",
        pid.metrics.rmse_m
    );
    let vel = fly("figure8_pybullet.toml", ControllerKind::PidVel);
    assert!(
        vel.metrics.rmse_m < 0.12 && vel.metrics.rmse_m > 0.06,
        "pid-vel RMSE {}",
        vel.metrics.rmse_m
    );
}
