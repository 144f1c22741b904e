use nalgebra::Vector3;
use proptest::prelude::*;
use quadnav_core::{State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};

#[test]
fn quaternion_stays_unit_over_a_million_steps() {
    let v = Vehicle::cf2x();
    let mut s = State::at_rest(Vector3::zeros());
    s.omega_body = Vector3::new(3.0, -2.0, 5.0);
    let mut p = Plant::new(v.clone(), 9.8, PlantConfig::default(), s);
    let h = v.hover_rpm(9.8);
    // Equal rotor speeds: no torque, so the body tumbles freely (ω × Jω) for 4167 s.
    let cmd = [h; 4];
    // The integrator's own quaternion (`state()` normalises on the way out, so it cannot show
    // drift): RK4 leaves the unit sphere by O(h⁵) a step and the plant projects back after every
    // step, so the stored norm stays within 1e-12 of 1 at every one of the million steps.
    let mut worst = (0.0f64, 0usize);
    for i in 0..1_000_000 {
        p.step(&cmd);
        let off = (p.integrated_attitude().norm() - 1.0).abs();
        if off.is_nan() || off > worst.0 {
            worst = (off, i + 1);
        }
    }
    assert!(
        worst.0 < 1e-12,
        "stored |q| is {:e} off 1 after step {}",
        worst.0,
        worst.1
    );
    let st = p.state();
    assert!(st.omega_body.iter().all(|w| w.is_finite()));
    // What the integrator must also get right is the torque-free motion itself: angular
    // momentum in the world frame and rotational energy stay.
    let j = v.inertia_vec();
    let l0 = s.world_from_body * j.component_mul(&s.omega_body);
    let e0 = s.omega_body.dot(&j.component_mul(&s.omega_body));
    let l1 = st.world_from_body * j.component_mul(&st.omega_body);
    let e1 = st.omega_body.dot(&j.component_mul(&st.omega_body));
    assert!(
        (l1 - l0).norm() < 1e-6 * l0.norm(),
        "momentum drift {}",
        (l1 - l0).norm() / l0.norm()
    );
    assert!(
        (e1 - e0).abs() < 1e-6 * e0,
        "energy drift {}",
        (e1 - e0).abs() / e0
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn quaternion_norm_is_one_for_any_spin(wx in -20.0..20.0f64, wy in -20.0..20.0f64, wz in -20.0..20.0f64,
                                           r in prop::array::uniform4(14000.0..15000.0f64)) {
        let mut s = State::at_rest(Vector3::zeros());
        s.omega_body = Vector3::new(wx, wy, wz);
        let mut p = Plant::new(Vehicle::cf2x(), 9.8, PlantConfig::default(), s);
        // The stored quaternion, after every step (`state()` would normalise it).
        for i in 0..500 {
            p.step(&r);
            let n = p.integrated_attitude().norm();
            prop_assert!((n - 1.0).abs() < 1e-12, "stored |q| = {} after step {}", n, i + 1);
        }
    }
}
