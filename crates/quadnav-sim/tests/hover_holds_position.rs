use nalgebra::Vector3;
use quadnav_core::{State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};

#[test]
fn hover_rpm_holds_position_for_ten_seconds() {
    let v = Vehicle::cf2x();
    let g = 9.8;
    let start = Vector3::new(1.0, 2.0, 1.0);
    let mut plant = Plant::new(v.clone(), g, PlantConfig::default(), State::at_rest(start));
    let hover = [v.hover_rpm(g); 4];
    for _ in 0..2400 {
        plant.step(&hover);
    }
    let drift = (plant.state().pos_world - start).norm();
    assert!(drift < 1e-3, "drift {drift} m");
    assert!((plant.time() - 10.0).abs() < 1e-9);
}
