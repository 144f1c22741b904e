//! One env step of `quadnav::env` (the Python package's Gymnasium env without Python): five
//! 240 Hz plant steps with the collision checks, and the observation of the nearest obstacles.

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use quadnav::env::{EnvConfig, NavEnv, VecNavEnv, VecStep};
use quadnav::Scenario;

fn corridor() -> Arc<Scenario> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml");
    Arc::new(Scenario::load(&path).expect("corridor"))
}

fn env_step(c: &mut Criterion) {
    let mut env = NavEnv::new(corridor(), EnvConfig::default()).expect("env");
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(0), &mut obs).expect("reset");
    c.bench_function("env_step_rpm_hover_corridor", |b| {
        b.iter(|| {
            let r = env.step(black_box(&[0.0; 4]), &mut obs).expect("step");
            if r.terminated || r.truncated {
                env.reset(None, &mut obs).expect("reset");
            }
        })
    });
    let mut env = NavEnv::new(
        corridor(),
        EnvConfig {
            nearest: 0,
            ..EnvConfig::default()
        },
    )
    .expect("env");
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(0), &mut obs).expect("reset");
    c.bench_function("env_step_rpm_hover_corridor_no_obstacle_obs", |b| {
        b.iter(|| {
            let r = env.step(black_box(&[0.0; 4]), &mut obs).expect("step");
            if r.terminated || r.truncated {
                env.reset(None, &mut obs).expect("reset");
            }
        })
    });
    let n = 64;
    let mut v = VecNavEnv::new(corridor(), EnvConfig::default(), n).expect("vec");
    let mut obs = vec![0.0f32; n * v.obs_dim()];
    v.reset(Some(0), &mut obs).expect("reset");
    let actions = vec![0.0f32; n * 4];
    let mut out = VecStep::default();
    c.bench_function("vec_env_step_64_rpm_hover_corridor", |b| {
        b.iter(|| {
            v.step(black_box(&actions), &mut obs, &mut out)
                .expect("step")
        })
    });
}

/// `serve`'s request handling without the pipe (what the Python `Controller.step` calls): one
/// 240 Hz request at hover, the MPC's outer loop every fifth.
fn controller_request(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/figure8.toml");
    let scn = Scenario::load(&path).expect("figure8");
    for kind in [
        quadnav_control::ControllerKind::Mpc,
        quadnav_control::ControllerKind::Pid,
    ] {
        let mut server =
            quadnav::serve::Server::new(&scn, kind, 1, scn.file.seed, &mut std::io::sink())
                .expect("server");
        let mut req = quadnav::serve::Request {
            pos: [0.0, 0.0, 1.0],
            quat: [0.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        let mut k = 0u64;
        c.bench_function(&format!("serve_request_figure8_{kind}"), |b| {
            b.iter(|| {
                req.t = k as f64 / 240.0;
                k += 1;
                black_box(server.request(&req).expect("reply"))
            })
        });
    }
}

criterion_group!(benches, env_step, controller_request);
criterion_main!(benches);
