//! `controller.mpc.barrier_time` τ: each observed obstacle's half-space nᵀp ≥ b gets a row on the
//! state, nᵀ(v − v_o) ≥ −(nᵀp − b)/τ, so that the plan closes on a person only as fast as its
//! distance allows. A reference runs at 1.5 m/s straight through a person standing on it: with
//! position rows only the drone runs up to the person's plane and brakes at the last moment (1.36
//! m/s toward the person within 0.3 m of it, 0.058 m closest); with τ = 0.5 s it slows as it
//! nears (0.68 m/s, and comes no closer than 0.132 m). Either way it passes untouched. And the
//! rows as written: a person walking at the drone gets a barrier row whose offset carries its
//! velocity, kept beyond the 1 m far test while the barrier can bind there.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::ControllerConfig;
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, World};

const PERSON_X: f64 = 2.5;

/// A person on the line (shuffling 5 cm sideways).
fn person() -> Obstacle {
    shuffling_person([PERSON_X, 0.0, 0.9], [PERSON_X, 0.05, 0.9])
}

/// What one approach measured.
struct Approach {
    /// Fastest closing speed on the person while the body was within 0.3 m of it, m/s.
    closing_near: f64,
    /// Closest body clearance, m.
    closest: f64,
}

fn approach(barrier_time: f64) -> Approach {
    let world = Arc::new(
        World::new(
            Aabb::new([-1.0, -3.0, 0.0], [6.0, 3.0, 3.0]),
            false,
            G,
            vec![person()],
        )
        .expect("valid"),
    );
    let mut cfg = ControllerConfig::default();
    cfg.mpc.barrier_time = barrier_time;
    let mut out = Approach {
        closing_near: 0.0,
        closest: f64::INFINITY,
    };
    fly_mpc_along_x(
        &world,
        &cfg,
        Vector3::new(0.0, 0.0, 0.9),
        1.5,
        4.0,
        6.0,
        |tick, c| {
            out.closest = out.closest.min(c);
            let v = tick.state.vel_world;
            let to_person = world.obstacle_position(0, tick.t) - tick.state.pos_world;
            let d = Vector3::new(to_person.x, to_person.y, 0.0).normalize();
            if c < 0.3 {
                out.closing_near = out.closing_near.max(v.dot(&d));
            }
        },
    );
    out
}

#[test]
fn the_barrier_row_slows_the_drone_as_it_nears_a_person() {
    let plain = approach(0.0);
    let barrier = approach(0.5);
    println!(
        "position rows only: closing {:.3} m/s within 0.3 m, closest {:.3} m; \
         barrier 0.5 s: {:.3} m/s, {:.3} m",
        plain.closing_near, plain.closest, barrier.closing_near, barrier.closest
    );
    for a in [&plain, &barrier] {
        assert!(a.closest > 0.0, "touched the person: {} m", a.closest);
    }
    assert!(
        plain.closing_near > 0.8,
        "without the barrier the drone should run up fast ({} m/s within 0.3 m)",
        plain.closing_near
    );
    // Within 0.3 m of the body the plane is nearer still, so the plan closes at most 0.3 / τ =
    // 0.6 m/s; the flown drone lags its plan (no attitude lag in the MPC's model): 25 % allowed.
    assert!(
        barrier.closing_near < 1.25 * 0.3 / 0.5,
        "the barrier should hold the closing speed near the person to about 0.6 m/s: {} m/s \
         (without it {} m/s)",
        barrier.closing_near,
        plain.closing_near
    );
    assert!(
        barrier.closest > plain.closest,
        "arriving slower, the drone should stop farther off: {} vs {} m",
        barrier.closest,
        plain.closest
    );
}

/// The first stage's soft rows of the MPC's second step (a plan exists) for a drone hovering
/// 1.2 m beyond the inflated surface of a person observed walking straight at it at 1.5 m/s.
fn first_stage_rows(barrier_time: f64) -> Vec<quadnav_control::qp::ocp::SoftHalfSpace> {
    let cfg = quadnav_control::MpcConfig {
        barrier_time,
        ..Default::default()
    };
    let here = Vector3::new(PERSON_X - 0.25 - default_inflation() - 1.2, 0.0, 0.9);
    let qp = mpc_problem_near(
        person(),
        &cfg,
        here,
        Vector3::new(PERSON_X, 0.0, 0.9),
        Vector3::new(-1.5, 0.0, 0.0),
    );
    qp.states[0].soft.clone()
}

#[test]
fn a_person_walking_at_the_drone_gets_a_barrier_row_with_its_velocity() {
    // Without the barrier the person's plane is 1.2 − 1.5·dt ≈ 1.17 m off at stage 1: beyond
    // the far test, left out.
    assert!(first_stage_rows(0.0).is_empty());
    // With τ = 0.5 s the barrier binds out to τ × 1.5 m/s = 0.75 m beyond the 1 m test: the
    // plane and its barrier row are kept.
    let rows = first_stage_rows(0.5);
    assert_eq!(rows.len(), 2, "{rows:?}");
    let (plane, barrier) = (rows[0], rows[1]);
    assert_eq!(plane.nv, Vector3::zeros());
    assert!(
        (plane.n - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-9,
        "{plane:?}"
    );
    // nᵀp + τ nᵀv ≥ b + τ nᵀv_o, with nᵀv_o = 1.5 m/s (the person closes along −n).
    assert_eq!(barrier.n, plane.n);
    assert!((barrier.nv - plane.n * 0.5).norm() < 1e-12, "{barrier:?}");
    assert!(
        (barrier.b - plane.b - 0.5 * 1.5).abs() < 1e-9,
        "offset {} against the plane's {}",
        barrier.b,
        plane.b
    );
}
