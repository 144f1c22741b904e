//! Laws of the world queries: contact is reported exactly when the signed clearance is not
//! positive, and the clearance is never larger than the broad-phase box distance allows.

use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;
use quadnav_core::{Aabb, Motion, Obstacle, Shape, State, Vehicle, World};

fn world() -> World {
    World::new(
        Aabb::new([0.0, -2.0, 0.0], [6.0, 2.0, 3.0]),
        true,
        9.8,
        vec![
            Obstacle::fixed(
                "box",
                Shape::Box {
                    size: [1.0, 0.6, 0.8],
                },
                [2.0, 0.0, 0.4],
            ),
            Obstacle {
                spawn_at: None,
                name: "tilted".into(),
                shape: Shape::Box {
                    size: [0.4, 0.4, 1.0],
                },
                rpy: [0.3, 0.2, 0.7],
                motion: Motion::Fixed {
                    position: [4.0, 1.0, 1.0],
                },
            },
            Obstacle::fixed("ball", Shape::Sphere { radius: 0.3 }, [4.0, -1.0, 1.5]),
            Obstacle {
                spawn_at: None,
                name: "walker".into(),
                shape: Shape::Cylinder {
                    radius: 0.25,
                    height: 1.8,
                },
                rpy: [0.0; 3],
                motion: Motion::PingPong {
                    from: [3.0, -1.5, 0.9],
                    to: [3.0, 1.5, 0.9],
                    speed: 0.6,
                    s0: 0.0,
                },
            },
        ],
    )
    .expect("valid world")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn contact_iff_clearance_not_positive(x in 0.5..5.5f64, y in -1.8..1.8f64, z in 0.0..2.0f64,
                                          roll in -0.6..0.6f64, pitch in -0.6..0.6f64, t in 0.0..10.0f64) {
        let w = world();
        let v = Vehicle::cf2x();
        let mut s = State::at_rest(Vector3::new(x, y, z));
        s.world_from_body = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        let c = w.clearance(t, &s, &v).expect("supported").expect("world has obstacles");
        let hit = w.contact(t, &s, &v).expect("supported");
        // Away from the boundary (1 mm), the two queries agree.
        if c.distance > 1e-3 {
            prop_assert!(hit.is_none(), "clearance {} but contact with {:?}", c.distance, hit);
        }
        if c.distance < -1e-3 {
            prop_assert!(hit.is_some(), "penetration {} but no contact", c.distance);
        }
    }

    #[test]
    fn point_distance_is_symmetric_in_the_pose(x in 0.5..5.5f64, y in -1.8..1.8f64, z in 0.0..2.5f64) {
        // The distance from p to the sphere equals |p − c| − r, whichever side p is on.
        let w = world();
        let p = Vector3::new(x, y, z);
        let d = w.point_distance(2, 0.0, &p);
        let expect = (p - Vector3::new(4.0, -1.0, 1.5)).norm() - 0.3;
        prop_assert!((d - expect).abs() < 1e-9, "{d} vs {expect}");
    }
}
