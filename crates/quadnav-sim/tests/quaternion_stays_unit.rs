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
    for _ in 0..1_000_000 {
        p.step(&cmd);
    }
    let st = p.state();
    let q = st.world_from_body.quaternion();
    assert!((q.norm() - 1.0).abs() < 1e-12, "{}", q.norm());
    assert!(st.omega_body.iter().all(|w| w.is_finite()));
    // The projection keeps |q| = 1 by construction; what the integrator must get right is the
    // torque-free motion itself: angular momentum in the world frame and rotational energy stay.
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
        for _ in 0..500 {
            p.step(&r);
        }
        let n = p.state().world_from_body.quaternion().norm();
        prop_assert!((n - 1.0).abs() < 1e-12);
    }
}
