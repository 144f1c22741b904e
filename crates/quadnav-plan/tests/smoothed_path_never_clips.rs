//! The smoother never hands on a clipping path. A constructed case where the naive PCHIP curve
//! cuts into a box beside a diagonal segment is repaired by subdivision; on the corridor, every
//! seed's delivered path is clear of every obstacle along every segment.
//!
//! "Clear" is judged here against the obstacles' geometry itself, not by the validity checker
//! the smoother was given (a smoother trusting a broken checker would pass that): every segment
//! of the delivered polyline stays inside the planning bounds and its least L∞ distance to each
//! obstacle box, worked out exactly below, is at least the inflation (drone radius + margin).
//! That is the planners' obstacle model (a point is blocked strictly inside the box grown by the
//! inflation on every side), and it implies the drone's sphere clears the real box by the margin.
mod common;

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Motion, Path, Shape, World};
use quadnav_plan::{
    plan_reference, smooth_safe, BoxValidity, NamedBox, Pchip, PlannerConfig, SmoothingOutcome,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SPACING: f64 = 0.02;
const ROUNDS: usize = 6;
/// Rounding allowance of the exact distances below, m (the one the corridor's clearance uses).
const TOL: f64 = 1e-9;

/// The least, over the segment a→b, of the L∞ signed distance to `bx` (negative inside):
/// d(p) = maxᵢ(|pᵢ − cᵢ| − hᵢ) with c the centre and h the half sizes. Along p = a + t(b − a) it
/// is the largest of six lines in t, so its least value on [0, 1] is at an end or where two of
/// the lines cross: all of them are tried.
fn least_linf_distance(a: &Vector3<f64>, b: &Vector3<f64>, bx: &Aabb) -> f64 {
    let c: [f64; 3] = std::array::from_fn(|i| 0.5 * (bx.min[i] + bx.max[i]));
    let h: [f64; 3] = std::array::from_fn(|i| 0.5 * (bx.max[i] - bx.min[i]));
    let d = b - a;
    let at = |t: f64| {
        let p = a + d * t;
        (0..3)
            .map(|i| (p[i] - c[i]).abs() - h[i])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // Line (k, m): value k + m·t, for ±(pᵢ − cᵢ) − hᵢ.
    let lines: Vec<(f64, f64)> = (0..3)
        .flat_map(|i| [1.0, -1.0].map(|s| (s * (a[i] - c[i]) - h[i], s * d[i])))
        .collect();
    let mut least = at(0.0).min(at(1.0));
    for (i, l) in lines.iter().enumerate() {
        for m in &lines[i + 1..] {
            if l.1 != m.1 {
                let t = (m.0 - l.0) / (l.1 - m.1);
                if t > 0.0 && t < 1.0 {
                    least = least.min(at(t));
                }
            }
        }
    }
    least
}

/// `Ok` when every segment of `path` lies in `bounds` and keeps an L∞ distance of at least
/// `inflation` (− [`TOL`]) from every box of `boxes` (raw, not inflated); else the first
/// offending segment.
fn clear_of(
    path: &Path,
    boxes: &[(String, Aabb)],
    inflation: f64,
    bounds: &Aabb,
) -> Result<(), String> {
    for (j, p) in path.points.iter().enumerate() {
        if !(0..3).all(|i| p[i] >= bounds.min[i] && p[i] <= bounds.max[i]) {
            return Err(format!("point {j} {p:?} is outside the bounds {bounds:?}"));
        }
    }
    for (j, w) in path.points.windows(2).enumerate() {
        for (name, bx) in boxes {
            let d = least_linf_distance(&w[0], &w[1], bx);
            if d < inflation - TOL {
                return Err(format!(
                    "segment {j} {:?} → {:?} comes within {d} m of `{name}` (needs {inflation} m)",
                    w[0], w[1]
                ));
            }
        }
    }
    Ok(())
}

/// The static obstacles of `world` as boxes, from their shapes and positions (the fixtures' are
/// axis-aligned boxes; anything else would need another reference).
fn static_boxes(world: &World) -> Vec<(String, Aabb)> {
    world
        .obstacles()
        .iter()
        .filter(|o| o.is_static())
        .map(|o| {
            let (Shape::Box { size }, Motion::Fixed { position }) = (o.shape, &o.motion) else {
                panic!("`{}`: the reference handles fixed boxes only", o.name);
            };
            assert_eq!(
                o.rpy, [0.0; 3],
                "`{}`: the reference handles axis-aligned boxes",
                o.name
            );
            let min = std::array::from_fn(|i| position[i] - 0.5 * size[i]);
            let max = std::array::from_fn(|i| position[i] + 0.5 * size[i]);
            (o.name.clone(), Aabb::new(min, max))
        })
        .collect()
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
    let boxes = [("box".to_string(), b)];
    let bounds = Aabb::new([-3.0, -3.0, 0.0], [5.0, 5.0, 2.0]);
    assert_eq!(
        clear_of(&raw, &boxes, 0.0, &bounds),
        Ok(()),
        "the raw path is clear"
    );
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
    assert_eq!(clear_of(&s.path, &boxes, 0.0, &bounds), Ok(()));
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
    let bounds = Aabb::new([-3.0, -3.0, 0.0], [5.0, 5.0, 2.0]);
    assert_eq!(
        clear_of(&s.path, &[("box".to_string(), b)], 0.0, &bounds),
        Ok(())
    );
}

#[test]
fn corridor_paths_are_delivered_without_clipping() {
    let world = common::corridor();
    let boxes = static_boxes(&world);
    assert_eq!(boxes.len(), 5, "walls and tables");
    let inflation = common::DRONE_RADIUS + PlannerConfig::default().margin;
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
            if let Err(e) = clear_of(&r.smoothed.path, &boxes, inflation, &common::bounds()) {
                panic!("seed {seed}, shortcut {shortcut}: {e}");
            }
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
