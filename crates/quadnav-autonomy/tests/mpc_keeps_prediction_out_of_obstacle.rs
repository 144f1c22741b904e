//! Obstacles on the reference: the MPC's predicted positions stay outside the obstacles
//! inflated by the drone's radius (up to the soft constraints' slack), and the flown drone never
//! touches them (the episode loop ends a flight at the first contact) — for a static cylinder
//! standing on a straight-line reference and for a box crossing it, which the MPC only observes
//! and predicts at constant velocity.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::{Backend, ControllerConfig, ControllerKind};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Motion, Obstacle, Shape, State, Vehicle, World};
use quadnav_sim::PlantConfig;

/// First horizon step whose position the first input can move appreciably.
const FIRST_FREE_STEP: usize = 3;

/// Flies the MPC along the line through `world`; returns (closest predicted point from step
/// [`FIRST_FREE_STEP`] on, and from step 1 on, as distance minus the inflation radius; closest
/// flown clearance of the drone's body; final x).
fn fly_past(world: Arc<World>, backend: Backend) -> (f64, f64, f64, f64) {
    let vehicle = Vehicle::cf2x();
    let mut cfg = ControllerConfig::default();
    cfg.mpc.backend = backend;
    let line = Line {
        a: Vector3::new(0.0, 0.0, 1.0),
        speed: 0.5,
        length: 4.0,
    };
    let mut worst_pred = f64::INFINITY;
    let mut worst_any = f64::INFINITY;
    let mut worst_flown = f64::INFINITY;
    let flight = fly_in(
        &world,
        controller_with(ControllerKind::Mpc, &cfg, world.clone()),
        Arc::new(line),
        State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        12.0,
        PlantConfig::default(),
        |tick| {
            let t = tick.t;
            let Some(mpc) = quadnav_control::mpc_of(tick.autonomy.controller()) else {
                return;
            };
            if tick.cmd.solve.is_some() {
                let inflate = mpc.inflation();
                for (k, p) in mpc.predicted_path().iter().enumerate().skip(1) {
                    for o in 0..world.obstacles().len() {
                        let d = world.point_distance(o, t + k as f64 * mpc.dt(), p) - inflate;
                        // p_1 is fixed by the measured state and p_2 barely moves with u_0:
                        // only the later steps are the plan's to keep clear.
                        if k >= FIRST_FREE_STEP {
                            worst_pred = worst_pred.min(d);
                        }
                        worst_any = worst_any.min(d);
                    }
                }
            }
            if let Some(c) = world.clearance(t, tick.state, &vehicle).expect("supported") {
                worst_flown = worst_flown.min(c.distance);
            }
        },
    );
    let last = flight.states.last().map_or(0.0, |(_, s)| s.pos_world.x);
    (worst_pred, worst_any, worst_flown, last)
}

fn backends() -> Vec<Backend> {
    let mut b = vec![Backend::Riccati, Backend::Clarabel];
    if cfg!(feature = "osqp") {
        b.push(Backend::Osqp);
    }
    b
}

fn open_world(obstacles: Vec<Obstacle>) -> Arc<World> {
    Arc::new(
        World::new(
            Aabb::new([-1.0, -3.0, 0.0], [6.0, 3.0, 3.0]),
            false,
            G,
            obstacles,
        )
        .expect("valid"),
    )
}

/// The plan keeps its margin (to the solver's slack) from step 3 on, and never enters the
/// obstacle inflated by the drone's bounding radius alone.
fn check(pred: f64, any: f64) {
    let margin = ControllerConfig::default().mpc.obstacle_margin;
    assert!(
        pred > -0.2 * margin,
        "predicted path enters the inflated obstacle by {pred} m"
    );
    assert!(
        any > -margin,
        "predicted path enters the drone-radius-inflated obstacle ({any} m)"
    );
}

#[test]
fn static_cylinder_on_the_line() {
    let cyl = Obstacle::fixed(
        "pillar",
        Shape::Cylinder {
            radius: 0.25,
            height: 3.0,
        },
        [2.0, 0.05, 1.5],
    );
    for backend in backends() {
        let (pred, any, flown, x) = fly_past(open_world(vec![cyl.clone()]), backend);
        println!("static, {backend:?}: predicted margin {pred:.4} m (k ≥ 3), {any:.4} m (k ≥ 1), flown clearance {flown:.4} m, final x {x:.3} m");
        check(pred, any);
        assert!(flown > 0.0);
        assert!(x > 3.5, "did not get past the pillar (x = {x})");
    }
}

#[test]
fn moving_box_crossing_the_line() {
    let crossing = Obstacle {
        spawn_at: None,
        name: "cart".into(),
        shape: Shape::Box {
            size: [0.4, 0.4, 2.0],
        },
        rpy: [0.0; 3],
        motion: Motion::PingPong {
            from: [2.0, -1.5, 1.0],
            to: [2.0, 1.5, 1.0],
            speed: 0.6,
            s0: 5.1,
        },
    };
    for backend in backends() {
        let (pred, any, flown, x) = fly_past(open_world(vec![crossing.clone()]), backend);
        println!("moving, {backend:?}: predicted margin {pred:.4} m (k ≥ 3), {any:.4} m (k ≥ 1), flown clearance {flown:.4} m, final x {x:.3} m");
        check(pred, any);
        assert!(flown > 0.0);
        assert!(x > 3.5, "did not get past the crossing box (x = {x})");
    }
}
