//! The worlds and queries of the validity benches: 10, 100 and 1000 inflated boxes (0.2–1.2 m,
//! seeded) in a fixed 30 × 30 × 3 m hall or in a hall whose floor grows with the count
//! (constant density), and 4096 random 0.3 m segments (RRT's step) in it.

use std::hint::black_box;
use std::time::Instant;

use quadnav_core::nalgebra::Vector3;
use quadnav_core::Aabb;
use quadnav_plan::{BoxValidity, NamedBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Queries per world.
pub const QUERIES: usize = 4096;

/// The hall for `n` boxes: fixed 30 × 30 m, or 30 × 30 m at 1000 boxes scaled to constant density.
pub fn hall(n: usize, constant_density: bool) -> [f64; 3] {
    let side = if constant_density {
        30.0 * (n as f64 / 1000.0).sqrt()
    } else {
        30.0
    };
    [side, side, 3.0]
}

/// The checker for `n` random boxes in `hall` (seeded by `n`).
pub fn validity(n: usize, hall: [f64; 3]) -> BoxValidity {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let boxes = (0..n)
        .map(|i| {
            let c: [f64; 3] = [0, 1, 2].map(|k| rng.gen_range(0.0..hall[k]));
            let h: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(0.1..0.6));
            NamedBox {
                name: format!("b{i}"),
                aabb: Aabb::new(
                    [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
                    [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
                )
                .inflated(0.16),
            }
        })
        .collect();
    BoxValidity::new(Aabb::new([0.0; 3], hall), boxes, 0.16)
}

/// Random 0.3 m segments in `hall` (the same for every world of that hall).
pub fn queries(hall: [f64; 3]) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    (0..QUERIES)
        .map(|_| {
            let p = Vector3::from_fn(|k, _| rng.gen_range(0.3..hall[k] - 0.3));
            let d = Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0f64)).normalize() * 0.3;
            (p, p + d)
        })
        .collect()
}

/// A query: a segment's two ends (point checks use the first).
pub type Query = (Vector3<f64>, Vector3<f64>);

/// Nanoseconds per check over `passes` passes of `qs` (the timed benches; criterion's
/// `validity_scaling` times its own).
#[allow(dead_code)]
pub fn time(passes: usize, qs: &[Query], check: impl Fn(&Query) -> bool) -> f64 {
    let clock = Instant::now();
    let mut valid = 0u32;
    for _ in 0..passes {
        for q in qs {
            valid += u32::from(check(q));
        }
    }
    black_box(valid);
    clock.elapsed().as_nanos() as f64 / (passes * qs.len()) as f64
}

/// The median of `v` (sorted in place; the upper one of an even count).
#[allow(dead_code)]
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
