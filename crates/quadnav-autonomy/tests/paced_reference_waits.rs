//! `[pacing]`: a cart rolls slowly (0.2 m/s) ahead of the drone down a corridor too narrow to
//! pass it, while the reference runs at 0.5 m/s. On the clock, the reference runs on through the
//! cart and the drone, held behind it, falls ever further behind; paced, the reference waits
//! within reach of the drone (its delay grows instead), so that a drone released later is not
//! sent racing after a reference metres ahead.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_autonomy::pacing::PacingConfig;
use quadnav_control::{ControllerConfig, ControllerKind};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Motion, Obstacle, Shape, State, World};
use quadnav_sim::PlantConfig;

fn corridor() -> Arc<World> {
    let wall = |name: &str, y: f64| {
        Obstacle::fixed(
            name,
            Shape::Box {
                size: [30.0, 0.2, 3.0],
            },
            [10.0, y, 1.5],
        )
    };
    let cart = Obstacle {
        spawn_at: None,
        name: "cart".into(),
        shape: Shape::Box {
            size: [0.4, 0.9, 2.0],
        },
        rpy: [0.0; 3],
        motion: Motion::PingPong {
            from: [1.2, 0.0, 1.0],
            to: [30.0, 0.0, 1.0],
            speed: 0.2,
            s0: 0.0,
        },
    };
    Arc::new(
        World::new(
            Aabb::new([-2.0, -1.0, 0.0], [30.0, 1.0, 3.0]),
            false,
            G,
            vec![wall("wall_s", -0.6), wall("wall_n", 0.6), cart],
        )
        .expect("valid"),
    )
}

/// Flies behind the cart for 9 s; returns (largest lag behind the flown reference over the
/// last 4 s, its final lag, the pacing delay at the end).
fn fly(pacing: &PacingConfig) -> (f64, f64, f64) {
    let world = corridor();
    let cfg = ControllerConfig::default();
    let mut last_delay = 0.0;
    let flight = fly_paced(
        &world,
        controller_with(ControllerKind::Mpc, &cfg, world.clone()),
        Arc::new(Line {
            a: Vector3::new(0.0, 0.0, 1.0),
            speed: 0.5,
            length: 6.0,
        }),
        State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        9.0,
        PlantConfig::default(),
        pacing,
        |tick| last_delay = tick.autonomy.pacing_delay(),
    );
    let end = flight
        .samples
        .last()
        .map_or(f64::NAN, |s| (s.1 - s.2).norm());
    (flight.max_error(5.0, 9.0), end, last_delay)
}

#[test]
fn the_paced_reference_waits_behind_a_slow_cart() {
    let (clock_max, clock_end, clock_delay) = fly(&PacingConfig::default());
    let paced = PacingConfig {
        enabled: true,
        ..PacingConfig::default()
    };
    let (paced_max, paced_end, delay) = fly(&paced);
    println!(
        "on the clock: lag {clock_end:.3} m at the end (max {clock_max:.3}); paced: {paced_end:.3} m (max {paced_max:.3}), delay {delay:.2} s"
    );
    assert_eq!(clock_delay, 0.0);
    assert!(
        clock_end > 1.2,
        "on the clock the reference should run on past the cart ({clock_end} m)"
    );
    assert!(
        paced_max < paced.stop_lag + 0.15,
        "the paced reference should wait within reach ({paced_max} m)"
    );
    assert!(
        delay > 2.0,
        "the delay should grow while held back ({delay} s)"
    );
}
