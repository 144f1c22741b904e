//! PCHIP (Fritsch–Carlson) never overshoots: between two consecutive waypoints every coordinate
//! of the curve stays within the range of the two waypoints' coordinates; the curve interpolates
//! its knots.
use proptest::prelude::*;
use quadnav_core::nalgebra::Vector3;
use quadnav_plan::Pchip;

fn waypoints() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64), 2..12).prop_map(|v| {
        v.into_iter()
            .map(|(x, y, z)| Vector3::new(x, y, z))
            .collect()
    })
}

proptest! {
    #[test]
    fn pchip_does_not_overshoot(points in waypoints()) {
        let Some(curve) = Pchip::new(&points) else { return Ok(()) };
        let knots = curve.knots().to_vec();
        for k in 0..curve.intervals() {
            for j in 0..=50 {
                let p = curve.eval_in(k, j as f64 / 50.0);
                for axis in 0..3 {
                    let lo = knots[k][axis].min(knots[k + 1][axis]);
                    let hi = knots[k][axis].max(knots[k + 1][axis]);
                    prop_assert!(p[axis] >= lo - 1e-9 && p[axis] <= hi + 1e-9,
                        "interval {k} axis {axis}: {} outside [{lo}, {hi}]", p[axis]);
                }
            }
            prop_assert!((curve.eval_in(k, 0.0) - knots[k]).norm() < 1e-12);
            prop_assert!((curve.eval_in(k, 1.0) - knots[k + 1]).norm() < 1e-9);
        }
    }
}
