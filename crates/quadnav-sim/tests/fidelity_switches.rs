//! Each optional fidelity switch (SPEC §4) changes the dynamics exactly as its formula says, and
//! does nothing when off.

use nalgebra::Vector3;
use quadnav_core::{State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};

const G: f64 = 9.8;

fn with(cfg: PlantConfig, state: State) -> (Plant, Vehicle) {
    let v = Vehicle::cf2x();
    (Plant::new(v.clone(), G, cfg, state), v)
}

#[test]
fn motor_lag_is_first_order_with_the_vehicle_time_constant() {
    let cfg = PlantConfig {
        motor_lag: true,
        ..Default::default()
    };
    let (mut p, v) = with(cfg, State::at_rest(Vector3::new(0.0, 0.0, 5.0)));
    let h = v.hover_rpm(G);
    let target = h + 2000.0;
    let tau = v.motor_time_constant;
    let steps = (tau / p.dt()).round() as usize;
    for _ in 0..steps {
        p.step(&[target; 4]);
    }
    let t = steps as f64 * p.dt();
    let expect = target - 2000.0 * (-t / tau).exp();
    for r in p.rotor_rpm() {
        assert!((r - expect).abs() < 0.5, "{r} vs {expect}");
    }
    // Without lag the rotors follow the command at once.
    let (mut p, _) = with(PlantConfig::default(), State::at_rest(Vector3::zeros()));
    p.step(&[target; 4]);
    assert_eq!(p.rotor_rpm(), [target; 4]);
}

#[test]
fn drag_opposes_world_velocity_with_gym_pybullet_drones_coefficients() {
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, 5.0));
    s.vel_world = Vector3::new(2.0, -1.0, 0.5);
    let cfg = PlantConfig {
        drag: true,
        ..Default::default()
    };
    let (mut p, v) = with(cfg, s);
    let (mut free, _) = with(PlantConfig::default(), s);
    let h = v.hover_rpm(G);
    p.step(&[h; 4]);
    free.step(&[h; 4]);
    let dv = p.state().vel_world - free.state().vel_world;
    let spin = 4.0 * 2.0 * std::f64::consts::PI * h / 60.0;
    let c = Vector3::new(v.drag_xy, v.drag_xy, v.drag_z);
    let expect = -c.component_mul(&s.vel_world) * spin / v.mass * p.dt();
    assert!(
        (dv - expect).norm() < 0.02 * expect.norm(),
        "{dv} vs {expect}"
    );
}

#[test]
fn ground_effect_raises_thrust_near_the_floor_as_its_formula_says() {
    let cfg = PlantConfig {
        ground_effect: true,
        ..Default::default()
    };
    let v = Vehicle::cf2x();
    let h = v.hover_rpm(G);
    for &z in &[0.02, 0.05, 0.1, 0.3] {
        let (mut p, _) = with(cfg, State::at_rest(Vector3::new(0.0, 0.0, z)));
        p.step(&[h; 4]);
        let hz = z.max(p.ground_effect_clip_height());
        let ratio = v.prop_radius / (4.0 * hz);
        let extra = 4.0 * v.kf * h * h * v.ground_effect_coeff * ratio * ratio;
        let expect_acc = extra / v.mass;
        let got_acc = p.state().vel_world.z / p.dt();
        assert!(
            (got_acc - expect_acc).abs() < 0.01 * expect_acc + 1e-6,
            "z {z}: {got_acc} vs {expect_acc}"
        );
    }
    let (p, _) = with(cfg, State::at_rest(Vector3::zeros()));
    assert!(
        (p.ground_effect_clip_height() - 0.0378).abs() < 5e-4,
        "{}",
        p.ground_effect_clip_height()
    );
    // Off: no extra thrust near the floor.
    let (mut p, _) = with(
        PlantConfig::default(),
        State::at_rest(Vector3::new(0.0, 0.0, 0.05)),
    );
    p.step(&[h; 4]);
    assert!(p.state().vel_world.z.abs() < 1e-12);
}

#[test]
fn pybullet_damping_decelerates_linear_and_angular_motion() {
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, 5.0));
    s.vel_world = Vector3::new(1.0, 0.0, 0.0);
    s.omega_body = Vector3::new(0.0, 0.0, 2.0);
    let cfg = PlantConfig {
        pybullet_damping: true,
        ..Default::default()
    };
    let (mut p, v) = with(cfg, s);
    let h = v.hover_rpm(G);
    p.step(&[h; 4]);
    let dt = p.dt();
    let ax = (p.state().vel_world.x - 1.0) / dt;
    assert!((ax + (0.04 + 0.04 * 1.0) * 1.0).abs() < 1e-3, "{ax}");
    let aw = (p.state().omega_body.z - 2.0) / dt;
    assert!((aw + (0.04 + 0.04 * 2.0) * 2.0).abs() < 1e-2, "{aw}");
}
