//! `NavEnv` steps the same episode as `quadnav run`: with the MPC-residual action and a zero
//! residual, on every shipped scenario (the mocap, crowd and blocked ones included), the true
//! state after each env step equals the run's sample at that control step bit for bit, the
//! observation's own state equals the estimate the run recorded, and both end alike.

use std::sync::Arc;

use quadnav::env::{ActionKind, EnvConfig, NavEnv, ObsLayout};
use quadnav::{run_episode, RunOptions, Scenario};
use quadnav_control::ControllerKind;

#[macro_use]
mod shipped;

fn scenario(stem: &str) -> Arc<Scenario> {
    let path = shipped::root()
        .join("scenarios")
        .join(format!("{stem}.toml"));
    Arc::new(Scenario::load(&path).expect("a shipped scenario loads"))
}

fn env_equals_run(stem: &str) {
    let scn = scenario(stem);
    let seed = scn.file.seed;
    let cfg = EnvConfig {
        action: ActionKind::MpcResidual,
        randomize_phases: false,
        ..EnvConfig::default()
    };
    let mut env = NavEnv::new(scn.clone(), cfg).expect("env builds");
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(seed), &mut obs).expect("reset");
    let run = run_episode(
        &scn,
        &RunOptions {
            controller: ControllerKind::Mpc,
            seed,
            randomize_phases: false,
            keep_samples: true,
        },
    )
    .expect("quadnav run flies it");
    assert!(run.samples.len() > 10, "{stem}: the run has samples");
    let mut k = 0;
    let end = loop {
        let r = env.step(&[0.0; 4], &mut obs).expect("step");
        k += 1;
        if let Some(s) = run.samples.get(k) {
            let state = env.state();
            assert_eq!(
                <[f64; 3]>::from(state.pos_world),
                s.pos,
                "{stem}: true position at control step {k}"
            );
            assert_eq!(
                <[f64; 3]>::from(state.vel_world),
                s.vel,
                "{stem}: true velocity at control step {k}"
            );
            let est = s.est_pos.map(|x| x as f32);
            assert_eq!(
                &obs[ObsLayout::POS],
                &est[..],
                "{stem}: observed position (the drone's estimate) at control step {k}"
            );
        }
        if r.terminated || r.truncated {
            break r;
        }
        assert!(
            k <= run.samples.len() + 1,
            "{stem}: the env outlives the run"
        );
    };
    assert_eq!(
        end.outcome.as_ref(),
        Some(&run.outcome),
        "{stem}: the ending"
    );
    // Both stop at the same plant step: the env within its last step, at the run's end time.
    assert_eq!(env.time(), run.sim_time_s, "{stem}: simulated time reached");
    let expected = (run.sim_time_s * 48.0 - 1e-6).ceil() as usize;
    assert_eq!(k, expected, "{stem}: env steps flown");
}

macro_rules! every {
    ($($name:ident),*) => {$(
        #[test]
        fn $name() {
            env_equals_run(stringify!($name));
        }
    )*};
}

shipped_scenarios!(every);

#[test]
fn every_shipped_scenario_is_listed() {
    shipped::assert_listed();
}
