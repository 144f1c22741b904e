//! The DSLPIDControl baseline on the paper's figure-8 (SPEC §5), as the paper's Table I flies it:
//! position-only targets with PyBullet's damping on give RMSE ≈ 0.43 m (gym-pybullet-drones in
//! PyBullet: 0.432 m); with target velocities the error drops to ≈ 0.09 m.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::ControllerKind;
use quadnav_core::{Figure8, Reference, State};
use quadnav_sim::PlantConfig;

fn rmse(kind: ControllerKind, damping: bool) -> f64 {
    let f8 = Figure8::spec();
    let c = controller(kind, empty_world());
    let plant = PlantConfig {
        pybullet_damping: damping,
        ..PlantConfig::default()
    };
    let flight = fly_with(
        c,
        Arc::new(f8),
        State::at_rest(f8.sample(0.0).pos),
        f8.duration(),
        plant,
        |_, _, _| {},
    );
    let r = flight.rmse(f8.hover_time, f8.duration());
    println!("{kind} figure-8, pybullet_damping = {damping}: RMSE {r:.4} m");
    r
}

#[test]
fn position_only_pid_matches_pybullet() {
    let r = rmse(ControllerKind::Pid, true);
    assert!((r - 0.432).abs() < 0.1 * 0.432, "RMSE {r}");
    let r0 = rmse(ControllerKind::Pid, false);
    assert!((r0 - 0.432).abs() < 0.1 * 0.432, "RMSE {r0}");
}

#[test]
fn pid_with_velocity_targets_tracks_closer() {
    let r = rmse(ControllerKind::PidVel, true);
    assert!((0.07..0.11).contains(&r), "RMSE {r}");
    let r0 = rmse(ControllerKind::PidVel, false);
    assert!((0.07..0.11).contains(&r0), "RMSE {r0}");
}
