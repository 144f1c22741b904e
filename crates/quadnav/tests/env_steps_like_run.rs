//! The step-wise environment (`quadnav::env`, behind the Python package's Gymnasium env): it
//! follows the episode's rules, repeats per seed, and N environments stepped together equal N
//! stepped alone.

use std::path::Path;
use std::sync::Arc;

use quadnav::env::{ActionKind, EnvConfig, NavEnv, ObsLayout, VecNavEnv, VecStep};
use quadnav::Scenario;
use quadnav_autonomy::episode::Outcome;

fn corridor() -> Arc<Scenario> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml");
    Arc::new(Scenario::load(&path).expect("the shipped corridor loads"))
}

fn env(action: ActionKind) -> NavEnv {
    NavEnv::new(
        corridor(),
        EnvConfig {
            action,
            ..EnvConfig::default()
        },
    )
    .expect("env builds")
}

#[test]
fn hovering_on_rpm_actions_runs_to_the_time_limit() {
    let mut e = env(ActionKind::Rpm);
    let mut obs = vec![0.0f32; e.obs_dim()];
    e.reset(Some(3), &mut obs).expect("reset");
    assert_eq!(&obs[ObsLayout::POS], &[0.5, 0.0, 0.5]);
    let limit = e.scenario().file.mission.time_limit;
    let mut steps = 0;
    let end = loop {
        let r = e.step(&[0.0; 4], &mut obs).expect("step");
        steps += 1;
        if r.terminated || r.truncated {
            break r;
        }
    };
    // The students cross the corridor at x = 3.5 and 7.5; a hover at x = 0.5 outlasts them.
    assert!(end.truncated && !end.terminated, "{:?}", end.outcome);
    assert_eq!(steps, (limit * 48.0).round() as usize);
    let p = e.state().pos_world;
    assert!(
        (p.z - 0.5).abs() < 0.1 && p.x.abs() < 1.0,
        "drifted to {p:?}"
    );
    // Stepping an ended episode is refused until reset.
    assert!(e.step(&[0.0; 4], &mut obs).is_err());
}

#[test]
fn full_throttle_on_one_side_crashes_and_is_penalised() {
    let mut e = env(ActionKind::Rpm);
    let mut obs = vec![0.0f32; e.obs_dim()];
    e.reset(Some(1), &mut obs).expect("reset");
    let mut last = None;
    for _ in 0..500 {
        let r = e.step(&[1.0, -1.0, -1.0, 1.0], &mut obs).expect("step");
        if r.terminated {
            last = Some(r);
            break;
        }
    }
    let r = last.expect("a flip ends the episode");
    assert!(matches!(
        r.outcome,
        Some(Outcome::Collision { .. } | Outcome::Diverged { .. })
    ));
    assert_eq!(r.terms.collision, EnvConfig::default().reward.collision);
    assert!(obs.iter().all(|x| x.is_finite()));
}

#[test]
fn the_mpc_with_a_zero_residual_flies_exactly_the_run_of_quadnav_run() {
    let scn = corridor();
    let cfg = EnvConfig {
        action: ActionKind::MpcResidual,
        randomize_phases: false,
        ..EnvConfig::default()
    };
    let mut e = NavEnv::new(scn.clone(), cfg).expect("env");
    let mut obs = vec![0.0f32; e.obs_dim()];
    let seed = scn.file.seed;
    e.reset(Some(seed), &mut obs).expect("reset");
    let run = quadnav::run_episode(
        &scn,
        &quadnav::RunOptions {
            controller: quadnav_control::ControllerKind::Mpc,
            seed,
            randomize_phases: false,
            keep_samples: true,
        },
    )
    .expect("quadnav run");
    let mut progress = 0.0;
    let mut k = 0;
    let end = loop {
        let r = e.step(&[0.0; 4], &mut obs).expect("step");
        k += 1;
        progress += r.terms.progress;
        if let Some(s) = run.samples.get(k) {
            let p = s.pos.map(|x| x as f32);
            assert_eq!(&obs[ObsLayout::POS], &p[..], "step {k}");
        }
        if r.terminated || r.truncated {
            break r;
        }
    };
    assert_eq!(end.outcome.as_ref(), Some(&run.outcome));
    assert!(matches!(run.outcome, Outcome::ReachedGoal { .. }));
    assert_eq!(end.terms.goal, 10.0);
    // The progress terms add up to the distance covered (start to within the tolerance).
    let left = e.goal_distance();
    assert!(
        (progress - (11.0 - left)).abs() < 1e-9,
        "progress {progress}"
    );
}

#[test]
fn a_velocity_action_moves_the_drone_that_way() {
    let mut e = env(ActionKind::Velocity);
    let mut obs = vec![0.0f32; e.obs_dim()];
    e.reset(Some(0), &mut obs).expect("reset");
    for _ in 0..96 {
        let r = e.step(&[0.5, 0.0, 0.0, 0.0], &mut obs).expect("step");
        assert!(!r.terminated, "{:?}", r.outcome);
    }
    let p = e.state().pos_world;
    // 2 s at 0.5 m/s, less the PID's spin-up.
    assert!(p.x > 1.1 && p.x < 1.6, "x = {}", p.x);
    assert!(p.y.abs() < 0.1 && (p.z - 0.5).abs() < 0.1, "{p:?}");
}

#[test]
fn ctbr_holds_rates_and_thrust() {
    let mut e = env(ActionKind::Ctbr);
    let mut obs = vec![0.0f32; e.obs_dim()];
    e.reset(Some(0), &mut obs).expect("reset");
    // Hover thrust, a yaw rate of 0.3 · 3 = 0.9 rad/s for 1 s.
    for _ in 0..48 {
        e.step(&[0.0, 0.0, 0.0, 0.3], &mut obs).expect("step");
    }
    let s = e.state();
    assert!(
        (s.omega_body.z - 0.9).abs() < 0.1,
        "yaw rate {}",
        s.omega_body.z
    );
    assert!(
        (s.pos_world.z - 0.5).abs() < 0.1,
        "height {}",
        s.pos_world.z
    );
}

#[test]
fn the_nearest_obstacles_are_observed_nearest_first() {
    let mut e = env(ActionKind::Rpm);
    let mut obs = vec![0.0f32; e.obs_dim()];
    e.reset(Some(0), &mut obs).expect("reset");
    let slot = |j: usize| &obs[ObsLayout::OBSTACLES + 7 * j..][..7];
    let d: Vec<f32> = (0..4).map(|j| slot(j)[6]).collect();
    assert!(d.windows(2).all(|w| w[0] <= w[1]), "{d:?}");
    // At (0.5, 0, 0.5) the walls are 1.5 m away (their inner faces at |y| = 1.5).
    assert!((d[0] - 1.5).abs() < 1e-4, "{d:?}");
    let off = slot(0);
    let distance = (off[0] * off[0] + off[1] * off[1] + off[2] * off[2]).sqrt();
    assert!((distance - d[0]).abs() < 1e-4);
}

fn run_alone(seed: u64, actions: &[[f32; 4]], cfg: &EnvConfig) -> Vec<(Vec<f32>, f64, bool, bool)> {
    let mut e = NavEnv::new(corridor(), cfg.clone()).expect("env");
    let mut obs = vec![0.0f32; e.obs_dim()];
    e.reset(Some(seed), &mut obs).expect("reset");
    let mut out = vec![(obs.clone(), 0.0, false, false)];
    let mut pending_reset = false;
    for a in actions {
        if pending_reset {
            e.reset(None, &mut obs).expect("reset");
            out.push((obs.clone(), 0.0, false, false));
            pending_reset = false;
            continue;
        }
        let r = e.step(a, &mut obs).expect("step");
        pending_reset = r.terminated || r.truncated;
        out.push((obs.clone(), r.reward, r.terminated, r.truncated));
    }
    out
}

#[test]
fn a_vector_of_envs_equals_the_envs_stepped_alone() {
    // Short episodes, so that autoresets happen: a flip within a second.
    let cfg = EnvConfig {
        action: ActionKind::Rpm,
        ..EnvConfig::default()
    };
    let n = 3;
    let actions: Vec<[f32; 4]> = (0..200)
        .map(|k| {
            let x = ((k * 7919) % 13) as f32 / 6.0 - 1.0;
            [x, -x, 0.5 * x, 0.2]
        })
        .collect();
    let alone: Vec<_> = (0..n)
        .map(|i| run_alone(10 + i as u64, &actions, &cfg))
        .collect();
    assert!(
        alone[0].iter().filter(|s| s.2 || s.3).count() >= 2,
        "the test needs autoresets"
    );
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut v = VecNavEnv::new(corridor(), cfg.clone(), n).expect("vec env");
            let d = v.obs_dim();
            let mut obs = vec![0.0f32; n * d];
            v.reset(Some(10), &mut obs).expect("reset");
            let mut out = VecStep::default();
            for (k, a) in std::iter::once(None)
                .chain(actions.iter().map(Some))
                .enumerate()
            {
                if let Some(a) = a {
                    let all: Vec<f32> = (0..n).flat_map(|_| *a).collect();
                    v.step(&all, &mut obs, &mut out).expect("step");
                }
                for (i, run) in alone.iter().enumerate() {
                    let (o, r, te, tr) = &run[k];
                    assert_eq!(&obs[i * d..(i + 1) * d], &o[..], "env {i} step {k}");
                    if k > 0 {
                        assert_eq!(
                            (out.rewards[i], out.terminated[i], out.truncated[i]),
                            (*r, *te, *tr)
                        );
                    }
                }
            }
        });
    }
}

#[test]
fn bad_settings_and_actions_are_errors() {
    for (cfg, needle) in [
        (
            EnvConfig {
                control_hz: 50.0,
                ..EnvConfig::default()
            },
            "control_hz",
        ),
        (
            EnvConfig {
                nearest: 1000,
                ..EnvConfig::default()
            },
            "nearest",
        ),
        (
            EnvConfig {
                jitter: f64::NAN,
                ..EnvConfig::default()
            },
            "jitter",
        ),
    ] {
        let e = NavEnv::new(corridor(), cfg).err().expect("rejected");
        assert!(e.to_string().contains(needle), "{e}");
    }
    let mut e = env(ActionKind::Rpm);
    let mut obs = vec![0.0f32; e.obs_dim()];
    assert!(e.step(&[0.0; 3], &mut obs).is_err());
    assert!(e.step(&[f32::NAN, 0.0, 0.0, 0.0], &mut obs).is_err());
    assert!(e.step(&[0.0; 4], &mut obs[..3]).is_err());
    assert!("fly".parse::<ActionKind>().is_err());
}

#[test]
fn jitter_moves_the_furniture_per_seed_and_replans() {
    let cfg = EnvConfig {
        jitter: 0.2,
        ..EnvConfig::default()
    };
    let mut e = NavEnv::new(corridor(), cfg).expect("env");
    let mut obs = vec![0.0f32; e.obs_dim()];
    let table = |e: &NavEnv| {
        let w = e.world();
        let i = w
            .obstacles()
            .iter()
            .position(|o| o.name.starts_with("table_1"))
            .expect("table_1");
        w.obstacle_position(i, 0.0)
    };
    e.reset(Some(5), &mut obs).expect("reset");
    let (a, ra) = (table(&e), e.reference().sample(5.0).pos);
    e.reset(Some(6), &mut obs).expect("reset");
    let b = table(&e);
    e.reset(Some(5), &mut obs).expect("reset");
    assert_eq!(table(&e), a);
    assert_eq!(e.reference().sample(5.0).pos, ra);
    assert!((a - b).norm() > 1e-6 && (a - b).norm() < 0.2 * 2f64.sqrt() * 2.0);
}
