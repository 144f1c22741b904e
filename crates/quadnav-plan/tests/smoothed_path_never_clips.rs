//! The smoother never hands on a clipping path. A constructed case where the naive PCHIP curve
//! cuts into a box beside a diagonal segment is repaired by subdivision; on the corridor, every
//! seed's delivered path is valid sample to sample.
mod common;

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Path};
use quadnav_plan::{
    plan_reference, smooth_safe, BoxValidity, NamedBox, Pchip, PlannerConfig, SmoothingOutcome,
    Validity,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SPACING: f64 = 0.02;
const ROUNDS: usize = 6;

fn delivered_is_valid(path: &Path, v: &dyn Validity) -> bool {
    path.points
        .windows(2)
        .all(|w| v.segment_valid(&w[0], &w[1]))
}

#[test]
fn naive_pchip_clips_but_delivered_path_does_not() {
    // A box just below-right of the diagonal (0,0)→(2,2); the path enters the diagonal heading
    // +x and leaves it heading +y, so PCHIP bows toward the box.
    let b = Aabb::new([1.1, 0.3, 0.0], [1.6, 0.9, 2.0]);
    let v = BoxValidity::new(
        Aabb::new([-3.0, -3.0, 0.0], [5.0, 5.0, 2.0]),
        vec![NamedBox {
            name: "box".into(),
            aabb: b,
        }],
        0.0,
    );
    let raw = Path::new(vec![
        Vector3::new(-2.0, 0.0, 1.0),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(2.0, 2.0, 1.0),
        Vector3::new(2.0, 4.0, 1.0),
    ]);
    assert!(delivered_is_valid(&raw, &v), "the raw path is valid");
    // The naive curve clips.
    let naive = Pchip::new(&raw.points).expect("distinct points");
    let clips = (0..=1000)
        .any(|j| b.contains_strict(&naive.eval(naive.chord_length() * j as f64 / 1000.0)));
    assert!(clips, "the naive PCHIP curve enters the box");
    let s = smooth_safe(&raw, &v, true, SPACING, ROUNDS).expect("smoothable");
    assert!(s.naive_clipped);
    assert!(s.naive_clipping_intervals >= 1);
    assert_eq!(s.outcome, SmoothingOutcome::Subdivided);
    assert!(s.midpoints_inserted >= 1);
    assert!(delivered_is_valid(&s.path, &v));
    assert_eq!(s.path.points[0], raw.points[0]);
    assert_eq!(s.path.points.last(), raw.points.last());
}

#[test]
fn zero_rounds_fall_back_to_straight_segments() {
    let b = Aabb::new([1.1, 0.3, 0.0], [1.6, 0.9, 2.0]);
    let v = BoxValidity::new(
        Aabb::new([-3.0, -3.0, 0.0], [5.0, 5.0, 2.0]),
        vec![NamedBox {
            name: "box".into(),
            aabb: b,
        }],
        0.0,
    );
    let raw = Path::new(vec![
        Vector3::new(-2.0, 0.0, 1.0),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(2.0, 2.0, 1.0),
        Vector3::new(2.0, 4.0, 1.0),
    ]);
    let s = smooth_safe(&raw, &v, true, SPACING, 0).expect("smoothable");
    assert_eq!(s.outcome, SmoothingOutcome::StraightFallback);
    assert!(delivered_is_valid(&s.path, &v));
}

#[test]
fn corridor_paths_are_delivered_without_clipping() {
    let world = common::corridor();
    let v = common::validity(&world);
    for shortcut in [true, false] {
        let cfg = PlannerConfig {
            shortcut,
            ..PlannerConfig::default()
        };
        let mut clipped = 0;
        for seed in 0..30 {
            let r = plan_reference(
                &world,
                &cfg,
                common::bounds(),
                common::DRONE_RADIUS,
                common::start(),
                common::goal(),
                &mut ChaCha8Rng::seed_from_u64(seed),
            )
            .expect("corridor is solvable");
            assert!(delivered_is_valid(&r.smoothed.path, &v), "seed {seed}");
            assert!(r.min_clearance_inflated >= 0.0);
            assert!(
                r.min_clearance >= r.inflation - 1e-9,
                "seed {seed}: clearance {}",
                r.min_clearance
            );
            clipped += usize::from(r.smoothed.naive_clipped);
        }
        eprintln!("shortcut {shortcut}: naive PCHIP clipped on {clipped} of 30 corridor seeds");
    }
}
