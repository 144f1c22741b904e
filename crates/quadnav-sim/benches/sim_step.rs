//! `sim_step`: one plant step plus the drone's collision query against the corridor's obstacles.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use quadnav_core::{State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let world = quadnav_core::fixtures::corridor();
    let v = Vehicle::cf2x();
    let h = v.hover_rpm(9.8);
    let cmd = [h; 4];
    // Drifting down the corridor at 0.5 m/s, 0.5 m up (restarted every 20 s so it stays inside):
    // mostly broad-phase rejections, the students' boxes moving.
    let mut s = State::at_rest(Vector3::new(0.5, 0.0, 0.5));
    s.vel_world = Vector3::new(0.5, 0.0, 0.0);
    let fresh = || Plant::new(v.clone(), 9.8, PlantConfig::default(), s);
    let mut plant = fresh();
    c.bench_function("sim_step", |b| {
        b.iter(|| {
            if plant.time() > 20.0 {
                plant = fresh();
            }
            plant.step(black_box(&cmd));
            let st = plant.state();
            black_box(world.contact(plant.time(), &st, &v).ok())
        })
    });
    // Hovering 5 cm from table_1's side: the exact (GJK) narrow phase runs every step.
    let near = Plant::new(
        v.clone(),
        9.8,
        PlantConfig::default(),
        State::at_rest(Vector3::new(2.35, -0.5, 0.5)),
    );
    let mut plant = near.clone();
    c.bench_function("sim_step_near_obstacle", |b| {
        b.iter(|| {
            if plant.time() > 20.0 {
                plant = near.clone();
            }
            plant.step(black_box(&cmd));
            let st = plant.state();
            black_box(world.contact(plant.time(), &st, &v).ok())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
