//! `sim_step`: one plant step plus the drone's collision query against the corridor's obstacles.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use quadnav_core::{Aabb, Motion, Obstacle, Shape, State, Vehicle, World};
use quadnav_sim::{Plant, PlantConfig};
use std::hint::black_box;

fn corridor() -> World {
    let mut obs = vec![
        Obstacle::fixed(
            "wall_left",
            Shape::Box {
                size: [12.0, 0.1, 2.5],
            },
            [6.0, 1.55, 1.25],
        ),
        Obstacle::fixed(
            "wall_right",
            Shape::Box {
                size: [12.0, 0.1, 2.5],
            },
            [6.0, -1.55, 1.25],
        ),
    ];
    for (i, c) in [[3.0, -0.5], [6.0, 0.5], [9.0, 0.0]].iter().enumerate() {
        obs.push(Obstacle::fixed(
            format!("table_{}", i + 1),
            Shape::Box {
                size: [1.2, 0.8, 0.75],
            },
            [c[0], c[1], 0.375],
        ));
    }
    for (i, (x, s0)) in [(4.5, 0.7), (7.5, 3.7)].iter().enumerate() {
        obs.push(Obstacle {
            name: format!("student_{}", i + 1),
            shape: Shape::Cylinder {
                radius: 0.25,
                height: 1.8,
            },
            rpy: [0.0; 3],
            motion: Motion::PingPong {
                from: [*x, -1.1, 0.9],
                to: [*x, 1.1, 0.9],
                speed: 0.6,
                s0: *s0,
            },
        });
    }
    World::new(
        Aabb::new([0.0, -1.5, 0.0], [12.0, 1.5, 2.5]),
        true,
        9.8,
        obs,
    )
    .expect("corridor is valid")
}

fn bench(c: &mut Criterion) {
    let world = corridor();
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
            black_box(world.contact(plant.time(), &st, &v))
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
            black_box(world.contact(plant.time(), &st, &v))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
