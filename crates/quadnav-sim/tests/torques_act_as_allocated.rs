use nalgebra::Vector3;
use quadnav_core::{State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};

const G: f64 = 9.8;

fn plant() -> (Plant, Vehicle) {
    let v = Vehicle::cf2x();
    (
        Plant::new(
            v.clone(),
            G,
            PlantConfig::default(),
            State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        ),
        v,
    )
}

#[test]
fn pure_yaw_command_spins_counter_clockwise_when_rotors_1_and_3_speed_up() {
    let (mut p, v) = plant();
    let h = v.hover_rpm(G);
    // Rotors 1 and 3 react with +km·rpm² (SPEC §3): positive yaw torque, yaw angle grows.
    let cmd = [h * 0.95, h * 1.05, h * 0.95, h * 1.05];
    for _ in 0..48 {
        p.step(&cmd);
    }
    let s = p.state();
    assert!(s.omega_body.z > 0.1, "{}", s.omega_body.z);
    assert!(s.rpy().z > 0.0);
    assert!(
        s.omega_body.x.abs() < 1e-9 && s.omega_body.y.abs() < 1e-9,
        "yaw only: {:?}",
        s.omega_body
    );
    // The opposite pair spins it the other way.
    let (mut p, _) = plant();
    for _ in 0..48 {
        p.step(&[h * 1.05, h * 0.95, h * 1.05, h * 0.95]);
    }
    assert!(p.state().omega_body.z < -0.1);
}

#[test]
fn roll_and_pitch_torques_accelerate_the_body_as_the_allocation_says() {
    let (mut p, v) = plant();
    let h = v.hover_rpm(G);
    let cmd = [h * 0.99, h * 0.98, h * 1.01, h * 1.02];
    let (_, tau) = v.wrench_from_rpm(&cmd);
    p.step(&cmd);
    let dt = p.dt();
    let expect = tau.component_div(&v.inertia_vec()) * dt;
    let got = p.state().omega_body;
    // Over one step ω stays small, so ω × Jω is negligible: ω ≈ J⁻¹ τ dt.
    assert!(
        (got - expect).norm() < 1e-3 * expect.norm(),
        "{got} vs {expect}"
    );
    assert!(
        tau.x > 0.0 && got.x > 0.0,
        "rotors 2,3 faster: positive roll torque"
    );
}
