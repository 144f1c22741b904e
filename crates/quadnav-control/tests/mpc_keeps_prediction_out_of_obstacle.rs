//! Obstacles on the reference: the MPC's predicted positions stay outside the obstacles
//! inflated by the drone's radius (up to the soft constraints' slack), and the flown drone never
//! touches them — for a static cylinder standing on a straight-line reference and for a box
//! crossing it.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::{Backend, Controller, ControllerConfig, MpcCascade};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Motion, Obstacle, RefPoint, Reference, Shape, State, Vehicle, World};
use quadnav_sim::{Plant, PlantConfig};

/// Straight line from `a` at `speed` m/s along +x, held at its end.
struct Line {
    a: Vector3<f64>,
    speed: f64,
    length: f64,
}

impl Reference for Line {
    fn sample(&self, t: f64) -> RefPoint {
        let s = (self.speed * t).clamp(0.0, self.length);
        let moving = s > 0.0 && s < self.length;
        RefPoint {
            pos: self.a + Vector3::x() * s,
            vel: if moving {
                Vector3::x() * self.speed
            } else {
                Vector3::zeros()
            },
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }
    fn duration(&self) -> f64 {
        self.length / self.speed
    }
}

/// First horizon step whose position the first input can move appreciably.
const FIRST_FREE_STEP: usize = 3;

/// Flies the MPC along the line through `world`; returns (closest predicted point from step
/// [`FIRST_FREE_STEP`] on, and from step 1 on, as distance minus the inflation radius; closest
/// flown clearance of the drone's body; final x).
fn fly_past(world: Arc<World>, backend: Backend) -> (f64, f64, f64, f64) {
    let vehicle = Vehicle::cf2x();
    let mut cfg = ControllerConfig::default();
    cfg.mpc.backend = backend;
    let mut mpc = MpcCascade::new(&cfg, &vehicle, world.clone()).expect("builds");
    let line = Line {
        a: Vector3::new(0.0, 0.0, 1.0),
        speed: 0.5,
        length: 4.0,
    };
    let mut plant = Plant::new(
        vehicle.clone(),
        G,
        PlantConfig::default(),
        State::at_rest(line.a),
    );
    let mut worst_pred = f64::INFINITY;
    let mut worst_any = f64::INFINITY;
    let mut worst_flown = f64::INFINITY;
    let dt_mpc = mpc.mpc().dt();
    for i in 0..(12.0 / DT) as usize {
        let t = i as f64 * DT;
        let s = plant.state();
        let cmd = mpc.update(t, &s, &line).expect("update");
        if cmd.solve.is_some() {
            let inflate = mpc.mpc().inflation();
            for (k, p) in mpc.mpc().predicted_path().iter().enumerate().skip(1) {
                for o in 0..world.obstacles().len() {
                    let d = world.point_distance(o, t + k as f64 * dt_mpc, p) - inflate;
                    // p_1 is fixed by the measured state and p_2 barely moves with u_0: only
                    // the later steps are the plan's to keep clear.
                    if k >= FIRST_FREE_STEP {
                        worst_pred = worst_pred.min(d);
                    }
                    worst_any = worst_any.min(d);
                }
            }
        }
        plant.step(&cmd.rpm);
        let after = plant.state();
        assert!(
            world
                .contact(t + DT, &after, &vehicle)
                .expect("supported")
                .is_none(),
            "collision at t = {t}: {:?}",
            after.pos_world
        );
        if let Some(c) = world
            .clearance(t + DT, &after, &vehicle)
            .expect("supported")
        {
            worst_flown = worst_flown.min(c.distance);
        }
    }
    (
        worst_pred,
        worst_any,
        worst_flown,
        plant.state().pos_world.x,
    )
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
