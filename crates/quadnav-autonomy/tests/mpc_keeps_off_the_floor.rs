//! The floor and the flight box are soft state bounds of the MPC (z ≥ floor + r, the world bounds
//! shrunk by r, with their own slack prices): a low flight at 0.25 m under a table top, whose
//! reference dips into the floor on the way, never touches the ground, and no predicted position
//! goes below the floor bound by more than the slack the plan pays for.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::{ControllerConfig, ControllerKind, MpcCascade};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, RefPoint, Reference, Shape, State, Vehicle, World};
use quadnav_sim::PlantConfig;

/// Along x at 0.5 m/s, 0.25 m up, dipping to 2 cm above the floor between x = 2 and 3 m.
struct LowLine;

impl Reference for LowLine {
    fn sample(&self, t: f64) -> RefPoint {
        let x = (0.5 * t).min(4.0);
        let z = if (2.0..3.0).contains(&x) { 0.02 } else { 0.25 };
        RefPoint {
            pos: Vector3::new(x, 0.0, z),
            vel: Vector3::new(if x < 4.0 { 0.5 } else { 0.0 }, 0.0, 0.0),
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }
    fn duration(&self) -> f64 {
        10.0
    }
}

#[test]
fn a_low_flight_under_a_table_never_touches_the_ground() {
    let table_top = Obstacle::fixed(
        "table/top",
        Shape::Box {
            size: [2.0, 1.2, 0.05],
        },
        [2.0, 0.0, 0.475],
    );
    let world = Arc::new(
        World::new(
            Aabb::new([-1.0, -2.0, 0.0], [5.0, 2.0, 2.0]),
            true,
            G,
            vec![table_top],
        )
        .expect("valid"),
    );
    let vehicle = Vehicle::cf2x();
    let floor_bound = MpcCascade::new(
        &ControllerConfig::default(),
        &vehicle,
        world.clone(),
        vec![],
    )
    .expect("builds")
    .mpc()
    .inflation();
    let mut lowest: f64 = f64::INFINITY;
    let mut lowest_plan: f64 = f64::INFINITY;
    let mut bound_active = 0;
    let mut fallbacks = 0;
    // The episode loop ends the flight at the first contact (fly_in asserts it did not).
    let flight = fly_in(
        &world,
        controller(ControllerKind::Mpc, world.clone()),
        Arc::new(LowLine),
        State::at_rest(Vector3::new(0.0, 0.0, 0.25)),
        10.0,
        PlantConfig::default(),
        |tick| {
            lowest = lowest.min(tick.state.pos_world.z);
            let Some(mpc) = quadnav_control::mpc_of(tick.autonomy.controller()) else {
                return;
            };
            if tick.cmd.solve.is_some() {
                lowest_plan = mpc.predicted_path()[1..]
                    .iter()
                    .map(|p| p.z)
                    .fold(lowest_plan, f64::min);
                bound_active += usize::from(mpc.active_bounds() > 0);
                fallbacks = mpc.fallbacks();
            }
        },
    );
    println!(
        "lowest flown z {lowest:.3} m, lowest planned z {lowest_plan:.3} m (floor bound {floor_bound:.3} m), {bound_active} steps with a violated bound row"
    );
    assert_eq!(fallbacks, 0);
    // The reference asks for 2 cm; the plan pays for at most millimetres below the bound.
    assert!(lowest_plan > floor_bound - 0.005, "{lowest_plan}");
    assert!(lowest > floor_bound - 0.02, "{lowest}");
    // ...and it did go down to the bound: the floor row, not the tracking, stopped it (the
    // exact penalty keeps the plan on the bound with no slack to speak of).
    assert!(lowest_plan < floor_bound + 0.005, "{lowest_plan}");
    // Under the table (x in 1..3) it stayed below the top as well.
    assert!(flight.states.last().map_or(0.0, |(_, s)| s.pos_world.x) > 3.5);
}
