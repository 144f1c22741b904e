//! `controller.mpc.group_gap`: people closer together than the gap are one obstacle for the
//! MPC. Their half-spaces share the normal of the group's convex hull (out of it through the
//! nearest side when the drone is between them), so the plan passes the group instead of
//! threading the gap between two of them. The rows as written (a pair, a pair wider apart than
//! the gap, a chain of three, a drone inside a triangle of three) and a drone whose reference runs
//! through a gap.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::qp::ocp::SoftHalfSpace;
use quadnav_control::{ControllerConfig, MpcConfig};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, World};

const PERSON_RADIUS: f64 = 0.25;

/// Standing people (shuffling 2 cm/s along +z) at `at`, in that order.
fn people(at: &[[f64; 2]]) -> Vec<quadnav_core::Obstacle> {
    at.iter()
        .enumerate()
        .map(|(i, c)| {
            let mut p = shuffling_person([c[0], c[1], 0.9], [c[0], c[1], 0.95]);
            p.name = format!("person_{i}");
            p
        })
        .collect()
}

/// The first stage's soft rows with `group_gap` for a drone hovering at `here` among standing
/// people at `at` (observed still).
fn first_stage_rows(group_gap: f64, at: &[[f64; 2]], here: Vector3<f64>) -> Vec<SoftHalfSpace> {
    let cfg = MpcConfig {
        group_gap,
        ..Default::default()
    };
    let seen: Vec<_> = at
        .iter()
        .map(|c| (Vector3::new(c[0], c[1], 0.9), Vector3::zeros()))
        .collect();
    let qp = mpc_problem_among(people(at), &cfg, here, &seen);
    qp.states[0].soft.clone()
}

/// Asserts that `row` supports the inflated footprint of one of the people standing at `at`
/// (the rows come in the MPC's slot order, nearest obstacle first).
fn assert_supports_one(row: &SoftHalfSpace, at: &[[f64; 2]]) {
    let support = |c: &[f64; 2]| {
        row.n.dot(&Vector3::new(c[0], c[1], 0.9)) + PERSON_RADIUS + default_inflation()
    };
    assert!(
        at.iter().any(|c| (row.b - support(c)).abs() < 1e-9),
        "{row:?} supports none of {at:?}"
    );
}

#[test]
fn two_people_closer_than_the_gap_share_the_plane_of_their_pair() {
    // 0.5 m between them, edge to edge; the drone straight in front of the gap.
    let pair = [[2.5, -0.5], [2.5, 0.5]];
    let here = Vector3::new(2.5 - PERSON_RADIUS - default_inflation() - 0.5, 0.0, 0.9);
    let plain = first_stage_rows(0.0, &pair, here);
    let apart = first_stage_rows(0.4, &pair, here);
    let grouped = first_stage_rows(0.6, &pair, here);
    assert_eq!(plain.len(), 2, "{plain:?}");
    assert_eq!(grouped.len(), 2, "{grouped:?}");
    // Alone, each plane faces the drone from its person: they open a lane between them.
    assert!(plain[0].n.x < -0.5 && plain[1].n.x < -0.5, "{plain:?}");
    assert!(plain[0].n.y * plain[1].n.y < -0.1, "{plain:?}");
    // Farther apart than the gap: left alone.
    assert_eq!(apart, plain);
    // Grouped: both face −x, the hull's (the segment between them) normal toward the drone,
    // each still supporting its own person, so no lane is left between them.
    for row in &grouped {
        assert!((row.n + Vector3::x()).norm() < 1e-9, "{row:?}");
        assert_supports_one(row, &pair);
    }
    // The drone is off every plane either way.
    for row in plain.iter().chain(&grouped) {
        assert!(row.n.dot(&here) > row.b, "{row:?}");
    }
}

#[test]
fn a_chain_of_people_is_one_group() {
    // Three in a row along y, 0.25 m between neighbours, 1.0 m between the ends; the drone in
    // front of the row, level with the gap between the middle one and the last.
    let row = [[2.5, -0.75], [2.5, 0.0], [2.5, 0.75]];
    let here = Vector3::new(2.5 - PERSON_RADIUS - default_inflation() - 0.2, 0.4, 0.9);
    let plain = first_stage_rows(0.0, &row, here);
    let grouped = first_stage_rows(0.3, &row, here);
    assert_eq!(plain.len(), 3, "{plain:?}");
    assert_eq!(grouped.len(), 3, "{grouped:?}");
    // The first and the last are farther apart than the gap, but each is within it of the
    // middle one: all three face −x, the row's normal (a pair of the first two alone would
    // face the drone from the middle one's centre, tilted toward +y).
    for r in &grouped {
        assert!((r.n + Vector3::x()).norm() < 1e-9, "{r:?}");
        assert_supports_one(r, &row);
    }
    assert!(
        plain.iter().all(|r| (r.n + Vector3::x()).norm() > 0.1),
        "{plain:?}"
    );
}

#[test]
fn between_three_people_the_planes_lead_out_through_the_nearest_side() {
    // A triangle, 0.67–0.7 m between them, edge to edge; the drone inside it, nearest to the
    // side from (2.5, 0.6) to (3.5, 0) (0.27 m, against 0.35 m to the side from (2.5, −0.6) and
    // 0.4 m to the side x = 2.5).
    let three = [[2.5, -0.6], [2.5, 0.6], [3.5, 0.0]];
    let here = Vector3::new(2.9, 0.05, 0.9);
    let plain = first_stage_rows(0.0, &three, here);
    let grouped = first_stage_rows(0.8, &three, here);
    assert_eq!(plain.len(), 3, "{plain:?}");
    assert_eq!(grouped.len(), 3, "{grouped:?}");
    // Alone, every plane is clear of the drone.
    for row in &plain {
        assert!(row.n.dot(&here) > row.b, "{row:?}");
    }
    // Grouped: every plane takes the outward normal of that side, and the drone is on the
    // wrong side of the two people on it (the third's plane lies behind theirs) — the plan is
    // asked to leave the triangle that way.
    let out = Vector3::new(0.6, 1.0, 0.0).normalize();
    for row in &grouped {
        assert!((row.n - out).norm() < 1e-9, "{row:?}");
        assert_supports_one(row, &three);
    }
    let cut = grouped.iter().filter(|r| r.n.dot(&here) < r.b).count();
    assert_eq!(cut, 2, "{grouped:?}");
}

/// What one flight measured.
#[derive(Debug)]
struct Pass {
    /// Farthest the drone got along +x, m.
    reach: f64,
    /// Whether it was ever level with the pair (x within 0.1 m of theirs) between them.
    threaded: bool,
    /// Closest body clearance, m.
    closest: f64,
}

/// A reference along +x at 0.5 m/s from x = 0 through the middle of two people standing at
/// x = 2 with 0.6 m between them (room for the inflated drone), flown 12 s.
fn pass(group_gap: f64) -> Pass {
    let pair = [[2.0, -0.55], [2.0, 0.55]];
    let world = Arc::new(
        World::new(
            Aabb::new([-2.0, -4.0, 0.0], [8.0, 4.0, 3.0]),
            false,
            G,
            people(&pair),
        )
        .expect("valid"),
    );
    let mut cfg = ControllerConfig::default();
    cfg.mpc.group_gap = group_gap;
    let start = Vector3::new(0.0, 0.0, 0.9);
    let mut out = Pass {
        reach: f64::NEG_INFINITY,
        threaded: false,
        closest: f64::INFINITY,
    };
    fly_mpc_along_x(&world, &cfg, start, 0.5, 4.0, 12.0, |tick, c| {
        out.closest = out.closest.min(c);
        let p = tick.state.pos_world;
        out.reach = out.reach.max(p.x);
        out.threaded |= (p.x - 2.0).abs() < 0.1 && p.y.abs() < 0.55;
    });
    out
}

#[test]
fn a_gap_narrower_than_group_gap_is_not_threaded() {
    let plain = pass(0.0);
    let grouped = pass(0.8);
    println!("plain: {plain:?}; grouped: {grouped:?}");
    // Plain planes leave the lane between the two open: the drone flies through it.
    assert!(plain.threaded && plain.reach > 3.5, "{plain:?}");
    assert!(plain.closest > 0.0, "{plain:?}");
    // Grouped: it stops in front of the pair instead, never level with their front (the pair
    // stands for good here; in a crowd people walk on and the group comes apart), and keeps
    // farther from them than when it threads the gap.
    assert!(!grouped.threaded, "{grouped:?}");
    assert!(grouped.reach < 2.0 - PERSON_RADIUS, "{grouped:?}");
    assert!(grouped.closest > plain.closest, "{grouped:?} vs {plain:?}");
}
