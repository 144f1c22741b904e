use nalgebra::Vector3;
use quadnav_core::{State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};

#[test]
fn motors_off_fall_at_g() {
    let g = 9.8;
    let mut plant = Plant::new(
        Vehicle::cf2x(),
        g,
        PlantConfig::default(),
        State::at_rest(Vector3::new(0.0, 0.0, 10.0)),
    );
    for _ in 0..240 {
        plant.step(&[0.0; 4]);
    }
    let s = plant.state();
    // z = 10 − g t²/2 at t = 1 s; RK4 is exact for constant acceleration.
    assert!(
        (s.pos_world.z - (10.0 - 0.5 * g)).abs() < 1e-9,
        "{}",
        s.pos_world.z
    );
    assert!((s.vel_world.z + g).abs() < 1e-9);
    assert!(s.pos_world.xy().norm() < 1e-12);
}

#[test]
fn gravity_is_configurable() {
    let mut plant = Plant::new(
        Vehicle::cf2x(),
        9.81,
        PlantConfig::default(),
        State::at_rest(Vector3::zeros()),
    );
    for _ in 0..240 {
        plant.step(&[0.0; 4]);
    }
    assert!((plant.state().vel_world.z + 9.81).abs() < 1e-9);
}
