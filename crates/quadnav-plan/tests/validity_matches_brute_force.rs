//! The planners' checks through the BVH give the answers of a plain scan: `BoxValidity` against
//! 80 boxes compared with testing every box, and `ExactValidity` against 60 shapes compared with
//! one-shape checkers (which have no hierarchy to walk), for random points, short and long
//! segments, and grid-cell regions.

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, Shape, World};
use quadnav_plan::{BoxValidity, ExactValidity, NamedBox, Validity};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const BOUNDS: Aabb = Aabb {
    min: [0.0, 0.0, 0.0],
    max: [10.0, 10.0, 3.0],
};

fn random_point(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(
        rng.gen_range(0.0..10.0),
        rng.gen_range(0.0..10.0),
        rng.gen_range(0.0..3.0),
    )
}

fn inside(p: &Vector3<f64>) -> bool {
    BOUNDS.contains(p)
}

#[test]
fn box_validity_agrees_with_testing_every_box() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let boxes: Vec<NamedBox> = (0..80)
        .map(|i| {
            let c = random_point(&mut rng);
            let h = Vector3::from_fn(|_, _| rng.gen_range(0.05..0.8));
            NamedBox {
                name: format!("b{i}"),
                aabb: Aabb::new((c - h).into(), (c + h).into()),
            }
        })
        .collect();
    let v = BoxValidity::new(BOUNDS, boxes.clone(), 0.0);
    for _ in 0..5000 {
        let a = random_point(&mut rng);
        let len = if rng.gen::<bool>() { 0.3 } else { 6.0 };
        let b = a + Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0f64)).normalize() * len;
        let point = inside(&a) && boxes.iter().all(|x| !x.aabb.contains_strict(&a));
        assert_eq!(v.point_valid(&a), point);
        let seg =
            inside(&a) && inside(&b) && boxes.iter().all(|x| !x.aabb.intersects_segment(&a, &b));
        assert_eq!(v.segment_valid(&a, &b), seg, "{a:?} -> {b:?}");
        let cell = Aabb::new(a.into(), (a + Vector3::repeat(0.1)).into());
        assert_eq!(
            v.region_free(&cell),
            boxes.iter().all(|x| !x.aabb.intersects(&cell))
        );
        let near = boxes
            .iter()
            .map(|x| x.aabb.distance_to_point(&a))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(v.clearance(&a), near);
    }
}

#[test]
fn exact_validity_agrees_with_one_shape_checkers() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let obstacles: Vec<Obstacle> = (0..60)
        .map(|i| {
            let c = random_point(&mut rng);
            let shape = match i % 3 {
                0 => Shape::Box {
                    size: [0, 1, 2].map(|_| rng.gen_range(0.1..1.2)),
                },
                1 => Shape::Cylinder {
                    radius: rng.gen_range(0.05..0.5),
                    height: rng.gen_range(0.2..2.5),
                },
                _ => Shape::Sphere {
                    radius: rng.gen_range(0.05..0.6),
                },
            };
            let mut o = Obstacle::fixed(format!("o{i}"), shape, c.into());
            if i % 4 == 0 {
                o.rpy = [0.0, 0.0, rng.gen_range(0.0..3.0)];
            }
            o
        })
        .collect();
    let r = 0.16;
    let world = World::new(BOUNDS, false, 9.8, obstacles.clone()).expect("valid");
    let singles: Vec<World> = obstacles
        .iter()
        .map(|o| World::new(BOUNDS, false, 9.8, vec![o.clone()]).expect("valid"))
        .collect();
    let v = ExactValidity::new(&world, BOUNDS, r);
    let each: Vec<ExactValidity> = singles
        .iter()
        .map(|w| ExactValidity::new(w, BOUNDS, r))
        .collect();
    let mut blocked_segments = 0;
    for _ in 0..1500 {
        let a = random_point(&mut rng);
        let len = if rng.gen::<bool>() { 0.3 } else { 5.0 };
        let b = a + Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0f64)).normalize() * len;
        assert_eq!(
            v.point_valid(&a),
            each.iter().all(|e| e.point_valid(&a)),
            "{a:?}"
        );
        let seg = each.iter().all(|e| e.segment_valid(&a, &b));
        blocked_segments += usize::from(!seg);
        assert_eq!(v.segment_valid(&a, &b), seg, "{a:?} -> {b:?}");
        let cell = Aabb::new(a.into(), (a + Vector3::repeat(0.1)).into());
        assert_eq!(
            v.region_free(&cell),
            each.iter().all(|e| e.region_free(&cell))
        );
        let near = each
            .iter()
            .map(|e| e.clearance(&a))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (v.clearance(&a) - near).abs() < 1e-9,
            "{} vs {near}",
            v.clearance(&a)
        );
    }
    assert!(
        blocked_segments > 100,
        "{blocked_segments} blocked segments"
    );
}
