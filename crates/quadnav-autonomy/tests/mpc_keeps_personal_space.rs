//! `controller.mpc.personal_space`: a person standing (slowly shuffling) 0.45 m beside a
//! straight-line reference. Without personal space the drone flies the line, its body about
//! 0.14 m from the person; with 0.45 m it swings out and keeps about half a metre, then returns
//! to the line and reaches its end. A pillar in the same place gets no personal space (the room
//! is for observed obstacles, i.e. people), so the flight past it does not change; the static
//! margin is the reverse (a wider berth of the pillar, none of the person). A person's rows are
//! kept while the personal-space row is within the MPC's 1 m far test.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::{ControllerConfig, ControllerKind};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, Shape, State, World};
use quadnav_sim::PlantConfig;

/// The reference: x = 0 to 4 m at 0.5 m/s, z = 0.9 m, held at its end.
const SPEED: f64 = 0.5;
const LENGTH: f64 = 4.0;

fn person() -> Obstacle {
    shuffling_person([2.0, 0.45, 0.9], [2.1, 0.45, 0.9])
}

fn pillar() -> Obstacle {
    pillar_at(0.45)
}

/// The pillar with its axis `y` m beside the line.
fn pillar_at(y: f64) -> Obstacle {
    Obstacle::fixed(
        "pillar",
        Shape::Cylinder {
            radius: 0.25,
            height: 1.8,
        },
        [2.0, y, 0.9],
    )
}

/// Flies the line past `obstacle` with `personal_space`; returns (closest clearance of the
/// drone's body, final position).
fn fly(obstacle: Obstacle, personal_space: f64) -> (f64, Vector3<f64>) {
    fly_with(obstacle, personal_space, 0.0)
}

/// [`fly`] with `static_margin` too.
fn fly_with(obstacle: Obstacle, personal_space: f64, static_margin: f64) -> (f64, Vector3<f64>) {
    let world = Arc::new(
        World::new(
            Aabb::new([-1.0, -3.0, 0.0], [6.0, 3.0, 3.0]),
            false,
            G,
            vec![obstacle],
        )
        .expect("valid"),
    );
    let mut cfg = ControllerConfig::default();
    cfg.mpc.personal_space = personal_space;
    cfg.mpc.static_margin = static_margin;
    let vehicle = quadnav_core::Vehicle::cf2x();
    let mut closest = f64::INFINITY;
    let flight = fly_in(
        &world,
        controller_with(ControllerKind::Mpc, &cfg, world.clone()),
        Arc::new(Line {
            a: Vector3::new(0.0, 0.0, 0.9),
            speed: SPEED,
            length: LENGTH,
        }),
        State::at_rest(Vector3::new(0.0, 0.0, 0.9)),
        12.0,
        PlantConfig::default(),
        |tick| {
            if let Some(c) = world
                .clearance(tick.t, tick.state, &vehicle)
                .expect("supported")
            {
                closest = closest.min(c.distance);
            }
        },
    );
    let last = flight
        .states
        .last()
        .map_or(Vector3::zeros(), |(_, s)| s.pos_world);
    (closest, last)
}

#[test]
fn the_drone_keeps_its_distance_from_a_person_and_still_arrives() {
    let (near, end_near) = fly(person(), 0.0);
    let (kept, end_kept) = fly(person(), 0.45);
    println!("person: clearance {near:.3} m without personal space, {kept:.3} m with 0.45 m; ends {end_near:?} / {end_kept:?}");
    assert!(
        near > 0.0 && near < 0.25,
        "without personal space the drone should fly the line past the person ({near} m)"
    );
    assert!(
        kept > 0.4,
        "with 0.45 m of personal space the drone should keep about half a metre ({kept} m)"
    );
    for end in [end_near, end_kept] {
        assert!(
            (end - Vector3::new(LENGTH, 0.0, 0.9)).norm() < 0.1,
            "did not reach the end of the line: {end:?}"
        );
    }
}

#[test]
fn a_pillar_gets_no_personal_space() {
    let (without, _) = fly(pillar(), 0.0);
    let (with, _) = fly(pillar(), 0.45);
    println!("pillar: clearance {without:.4} m without, {with:.4} m with personal space");
    assert!(
        (with - without).abs() < 1e-9,
        "personal space changed the flight past a static pillar: {without} vs {with}"
    );
}

/// `controller.mpc.static_margin` is the other way round: it moves the pillar's plane out by the
/// margin and leaves the person's where it was. The pillar here stands 5 cm from the line, so the
/// drone has to swing out round it with or without the margin.
#[test]
fn the_static_margin_widens_the_berth_of_a_pillar_not_of_a_person() {
    let (pillar0, _) = fly_with(pillar_at(0.3), 0.0, 0.0);
    let (pillar1, end) = fly_with(pillar_at(0.3), 0.0, 0.1);
    let (person0, _) = fly_with(person(), 0.0, 0.0);
    let (person1, _) = fly_with(person(), 0.0, 0.1);
    println!("static margin 0 → 0.1 m: pillar clearance {pillar0:.4} → {pillar1:.4} m, person {person0:.4} → {person1:.4} m");
    assert!(
        pillar1 > pillar0 + 0.08 && pillar1 < pillar0 + 0.12,
        "the pillar's clearance should grow by about the margin: {pillar0} → {pillar1}"
    );
    assert!(
        (person1 - person0).abs() < 1e-9,
        "the static margin changed the flight past a person: {person0} vs {person1}"
    );
    assert!(
        (end - Vector3::new(LENGTH, 0.0, 0.9)).norm() < 0.1,
        "did not reach the end of the line: {end:?}"
    );
}

/// Soft rows per stage of the MPC's second step (a plan exists, so far half-spaces are left out)
/// for a drone hovering `clear` m beyond the inflated surface of a person observed standing
/// straight ahead of it, with `personal_space`.
fn rows_per_stage(clear: f64, personal_space: f64) -> Vec<usize> {
    let cfg = quadnav_control::MpcConfig {
        personal_space,
        ..Default::default()
    };
    // The person's axis at x = 2; the drone on the x axis, `clear` beyond 0.25 m + inflation.
    let x = 2.0 - 0.25 - default_inflation() - clear;
    mpc_problem_near(
        person(),
        &cfg,
        Vector3::new(x, 0.45, 0.9),
        Vector3::new(2.0, 0.45, 0.9),
        Vector3::zeros(),
    )
    .states
    .iter()
    .map(|st| st.soft.len())
    .collect()
}

#[test]
fn a_personal_space_row_stays_while_it_is_within_the_far_test() {
    // 1.2 m beyond the person's half-space: past the 1 m far test of the first row, but 0.75 m
    // from its personal-space row (0.45 m further out), so both rows are kept at every step.
    assert!(rows_per_stage(1.2, 0.45).iter().all(|&n| n == 2));
    // Without personal space the first row alone is tested and left out.
    assert!(rows_per_stage(1.2, 0.0).iter().all(|&n| n == 0));
    // More than 1 m beyond the personal-space row too: both left out.
    assert!(rows_per_stage(1.6, 0.45).iter().all(|&n| n == 0));
}
