//! The MPC never reads a motion law: built for a world with a box crossing its path it ignores
//! the box until it is told where it is, then imposes half-spaces that support the box where it
//! was observed (not where its law would put it).

use std::sync::Arc;

use quadnav_control::{Mpc, MpcConfig, PredictionConfig};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Hover, Motion, Observation, Obstacle, Shape, State, Vehicle, World};

#[test]
fn a_moving_box_counts_only_once_observed() {
    let cart = Obstacle {
        name: "cart".into(),
        shape: Shape::Box {
            size: [0.4, 0.4, 2.0],
        },
        rpy: [0.0; 3],
        motion: Motion::PingPong {
            from: [1.0, -1.0, 1.0],
            to: [1.0, 1.0, 1.0],
            speed: 0.5,
            s0: 1.0,
        },
        spawn_at: None,
    };
    let world = Arc::new(
        World::new(Aabb::new([-2.0; 3], [4.0; 3]), false, 9.8, vec![cart]).expect("valid"),
    );
    let vehicle = Vehicle::cf2x();
    let goal = Hover {
        pos: Vector3::new(2.0, 0.0, 1.0),
        duration: 10.0,
    };
    let cfg = MpcConfig::default();
    let mut mpc = Mpc::new(
        &cfg,
        &vehicle,
        world.clone(),
        world.tracked(),
        &PredictionConfig::default(),
    )
    .expect("builds");
    let s = State::at_rest(Vector3::new(0.0, 0.0, 1.0));
    // The cart's law puts it at (1, 0, 1) at t = 0; unobserved, the plan runs straight through.
    mpc.step(0.0, &s, &goal).expect("step");
    let inside = |mpc: &Mpc, centre: Vector3<f64>| {
        mpc.predicted_path()
            .iter()
            .any(|p| (p.x - centre.x).abs() < 0.2 && (p.y - centre.y).abs() < 0.2)
    };
    assert!(inside(&mpc, Vector3::new(1.0, 0.0, 1.0)));
    assert!(mpc.half_spaces().iter().all(|h| h.obstacle.is_none()));
    // Observed standing at (1, 0.1, 1): the plan goes round it.
    mpc.reset();
    mpc.observe(&[Observation {
        id: 0,
        stamp: 0.0,
        pos: Vector3::new(1.0, 0.1, 1.0),
        vel: Vector3::zeros(),
        accel_rms: 0.0,
        pos_std: 0.0,
        velocity_known: true,
    }]);
    mpc.step(0.0, &s, &goal).expect("step");
    let planes: Vec<_> = mpc
        .half_spaces()
        .iter()
        .filter(|h| h.obstacle.is_some())
        .collect();
    assert!(!planes.is_empty());
    assert_eq!(mpc.obstacle_name(0), "cart");
    // Every plane supports the box where it was observed: all its corners are on the far side.
    for h in planes {
        for corner in 0..8 {
            let d = Vector3::new(
                if corner & 1 == 0 { -0.2 } else { 0.2 },
                if corner & 2 == 0 { -0.2 } else { 0.2 },
                if corner & 4 == 0 { -1.0 } else { 1.0 },
            );
            let c = Vector3::new(1.0, 0.1, 1.0) + d;
            assert!(h.normal.dot(&c) < h.offset, "{h:?} corner {c:?}");
        }
    }
}
