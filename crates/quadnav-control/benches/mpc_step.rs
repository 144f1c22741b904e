//! `mpc_step`: one MPC step (reference sampling, half-space update, data update, warm-started
//! solve) on the corridor of SPEC §5 with its 7 obstacles (5 nearest in the QP) and on an empty
//! world, for each backend. The drone follows the reference exactly (state = reference), so
//! every step warm-starts from a relevant plan; the students are observed exactly at every step
//! (position and velocity) and predicted at constant velocity, as in a run with ideal
//! perception. Besides criterion's statistics, a plain timing
//! loop prints the median and p99 over `SAMPLES` consecutive steps.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use quadnav_control::{Backend, Mpc, MpcConfig};
use quadnav_core::{Aabb, Figure8, Observation, RefPoint, Reference, State, Vehicle, World};

/// Steps of the plain timing loop.
const SAMPLES: usize = 2000;

/// Straight line along the corridor at 0.5 m/s, 1 m up (over the tables, between the students).
struct Line;

impl Reference for Line {
    fn sample(&self, t: f64) -> RefPoint {
        let x = (0.5 + 0.5 * t).min(11.5);
        RefPoint {
            pos: Vector3::new(x, 0.0, 1.0),
            vel: Vector3::new(if x < 11.5 { 0.5 } else { 0.0 }, 0.0, 0.0),
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }
    fn duration(&self) -> f64 {
        22.0
    }
}

/// A stepper over a window of the reference, wrapping around.
struct Run {
    mpc: Mpc,
    world: World,
    reference: Box<dyn Reference>,
    t: f64,
    window: (f64, f64),
}

impl Run {
    fn step(&mut self) {
        let observations: Vec<Observation> = self
            .world
            .tracked_indices()
            .iter()
            .enumerate()
            .map(|(id, &i)| {
                let h = 1e-3;
                let pos = self.world.obstacle_position(i, self.t);
                let ahead = self.world.obstacle_position(i, self.t + h);
                Observation {
                    id,
                    stamp: self.t,
                    pos,
                    vel: (ahead - pos) / h,
                    accel_rms: 0.0,
                    pos_std: 0.0,
                    velocity_known: true,
                }
            })
            .collect();
        self.mpc.observe(&observations);
        let r = self.reference.sample(self.t);
        let mut s = State::at_rest(r.pos);
        s.vel_world = r.vel;
        black_box(
            self.mpc
                .step(self.t, &s, self.reference.as_ref())
                .expect("step"),
        );
        self.t += self.mpc.dt();
        if self.t > self.window.1 {
            self.t = self.window.0;
        }
    }
}

fn run(backend: Backend, obstacles: bool) -> Run {
    let cfg = MpcConfig {
        backend,
        ..MpcConfig::default()
    };
    let (world, reference, window): (World, Box<dyn Reference>, _) = if obstacles {
        (
            quadnav_core::fixtures::corridor(),
            Box::new(Line),
            (4.0, 18.0),
        )
    } else {
        let w = World::new(Aabb::new([-3.0; 3], [3.0; 3]), false, 9.8, vec![]).expect("valid");
        (w, Box::new(Figure8::spec()), (1.0, 31.0))
    };
    let mpc = Mpc::new(
        &cfg,
        &Vehicle::cf2x(),
        Arc::new(world.clone()),
        world.tracked(),
        &Default::default(),
    )
    .expect("mpc builds");
    Run {
        mpc,
        world,
        reference,
        t: window.0,
        window,
    }
}

fn backends() -> Vec<Backend> {
    let mut b = vec![Backend::Riccati, Backend::Clarabel];
    if cfg!(feature = "osqp") {
        b.push(Backend::Osqp);
    }
    b
}

fn bench(c: &mut Criterion) {
    for backend in backends() {
        for obstacles in [true, false] {
            let label = format!(
                "mpc_step/{}/{}",
                backend.as_str(),
                if obstacles {
                    "corridor"
                } else {
                    "no_obstacles"
                }
            );
            let mut r = run(backend, obstacles);
            let mut times: Vec<f64> = (0..SAMPLES)
                .map(|_| {
                    let clock = Instant::now();
                    r.step();
                    clock.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            times.sort_by(f64::total_cmp);
            println!(
                "{label}: timing loop over {SAMPLES} steps: median {:.3} ms, p99 {:.3} ms, max {:.3} ms, fallbacks {}",
                times[SAMPLES / 2],
                times[SAMPLES * 99 / 100],
                times[SAMPLES - 1],
                r.mpc.fallbacks()
            );
            c.bench_function(&label, |b| b.iter(|| r.step()));
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
