//! The BVH broad phase never changes an answer: with 60 fixed obstacles (boxes, cylinders and
//! spheres, some rotated) and 4 moving ones, contact, clearance and the obstacles near a region
//! agree with the same queries asked of one-obstacle worlds (which scan, no BVH), at random drone
//! poses and times.

use nalgebra::{UnitQuaternion, Vector3};
use quadnav_core::{Aabb, Motion, Obstacle, ObstacleId, Shape, State, Vehicle, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn obstacles(rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let mut out = Vec::new();
    for i in 0..64 {
        let shape = match i % 3 {
            0 => Shape::Box {
                size: [0, 1, 2].map(|_| rng.gen_range(0.1..1.2)),
            },
            1 => Shape::Cylinder {
                radius: rng.gen_range(0.05..0.5),
                height: rng.gen_range(0.2..2.5),
            },
            _ => Shape::Sphere {
                radius: rng.gen_range(0.05..0.6),
            },
        };
        let c: [f64; 3] = [
            rng.gen_range(0.0..10.0),
            rng.gen_range(0.0..10.0),
            rng.gen_range(0.0..3.0),
        ];
        let motion = if i >= 60 {
            let to = [rng.gen_range(0.0..10.0), rng.gen_range(0.0..10.0), c[2]];
            Motion::PingPong {
                from: c,
                to,
                speed: rng.gen_range(0.2..1.5),
                s0: rng.gen_range(0.0..5.0),
            }
        } else {
            Motion::Fixed { position: c }
        };
        out.push(Obstacle {
            spawn_at: None,
            name: format!("o{i}"),
            shape,
            rpy: if i % 4 == 0 {
                [0.0, 0.0, rng.gen_range(0.0..3.0)]
            } else {
                [0.0; 3]
            },
            motion,
        });
    }
    out
}

#[test]
fn contact_clearance_and_neighbours_agree_with_one_obstacle_worlds() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let bounds = Aabb::new([-1.0, -1.0, 0.0], [11.0, 11.0, 3.5]);
    let obs = obstacles(&mut rng);
    let world = World::new(bounds, false, 9.8, obs.clone()).expect("valid");
    let singles: Vec<World> = obs
        .iter()
        .map(|o| World::new(bounds, false, 9.8, vec![o.clone()]).expect("valid"))
        .collect();
    let v = Vehicle::cf2x();
    let mut contacts = 0;
    for _ in 0..3000 {
        let t = rng.gen_range(0.0..20.0);
        let mut s = State::at_rest(Vector3::new(
            rng.gen_range(-0.5..10.5),
            rng.gen_range(-0.5..10.5),
            rng.gen_range(0.0..3.2),
        ));
        s.world_from_body = UnitQuaternion::from_euler_angles(
            rng.gen_range(-0.5..0.5),
            rng.gen_range(-0.5..0.5),
            rng.gen_range(-3.0..3.0),
        );
        let hit = world.contact(t, &s, &v).expect("supported");
        let expected = singles
            .iter()
            .position(|w| w.contact(t, &s, &v).expect("supported").is_some())
            .map(ObstacleId::Index);
        assert_eq!(hit, expected, "contact at {:?}, t = {t}", s.pos_world);
        contacts += usize::from(hit.is_some());
        let c = world
            .clearance(t, &s, &v)
            .expect("supported")
            .expect("obstacles");
        let best = singles
            .iter()
            .map(|w| {
                w.clearance(t, &s, &v)
                    .expect("supported")
                    .expect("one obstacle")
                    .distance
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (c.distance - best).abs() < 1e-9,
            "clearance {} vs {best} at {:?}, t = {t}",
            c.distance,
            s.pos_world
        );
        // Obstacles near a region: exactly those whose box at t meets it.
        let r = Aabb::new(
            [
                s.pos_world.x - 0.7,
                s.pos_world.y - 0.4,
                s.pos_world.z - 0.3,
            ],
            [
                s.pos_world.x + 0.5,
                s.pos_world.y + 0.9,
                s.pos_world.z + 0.2,
            ],
        );
        let mut near = Vec::new();
        world.any_obstacle_near(t, &r, |i| {
            near.push(i);
            false
        });
        near.sort_unstable();
        let expected: Vec<usize> = (0..obs.len())
            .filter(|&i| world.obstacle_aabb(i, t).intersects(&r))
            .collect();
        assert_eq!(near, expected);
    }
    // The poses hit obstacles often enough for the contact comparison to mean something.
    assert!(contacts > 100, "{contacts} contacts");
}
