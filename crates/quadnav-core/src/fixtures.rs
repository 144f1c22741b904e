//! The SPEC §5 corridor built in code, for benches and tests of crates that cannot read scenario
//! files (sim, plan, control). `quadnav`'s tests check it equals `scenarios/corridor.toml`.

use crate::{Aabb, Motion, Obstacle, Shape, World};

/// The two corridor walls: boxes 12 × 0.1 × 2.5 m centred at y = ±1.55.
pub fn corridor_walls() -> Vec<Obstacle> {
    let wall = Shape::Box {
        size: [12.0, 0.1, 2.5],
    };
    vec![
        Obstacle::fixed("wall_left", wall, [6.0, 1.55, 1.25]),
        Obstacle::fixed("wall_right", wall, [6.0, -1.55, 1.25]),
    ]
}

/// The corridor world: walls, the three tables and the two students at 0.6 m/s, ground on,
/// g = 9.8 m/s², flight bounds as in `scenarios/corridor.toml`.
pub fn corridor() -> World {
    let table = Shape::Box {
        size: [1.2, 0.8, 0.75],
    };
    let mut obs = corridor_walls();
    for (i, c) in [[3.0, -0.5], [6.0, 0.5], [9.0, 0.0]].iter().enumerate() {
        obs.push(Obstacle::fixed(
            format!("table_{}", i + 1),
            table,
            [c[0], c[1], 0.375],
        ));
    }
    for (i, (x, s0)) in [(4.5, 0.7), (7.5, 3.7)].iter().enumerate() {
        obs.push(Obstacle {
            spawn_at: None,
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
        Aabb::new([-0.5, -1.5, 0.0], [12.5, 1.5, 3.0]),
        true,
        9.8,
        obs,
    )
    .unwrap_or_else(|e| unreachable!("the built-in corridor is valid: {e}"))
}
