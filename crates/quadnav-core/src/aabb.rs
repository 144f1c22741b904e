//! Axis-aligned bounding boxes: the planners' obstacle model (the paper's method) and the broad
//! phase of the exact collision queries.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A segment a→b prepared for slab tests against many boxes ([`Aabb::hit_by`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentProbe {
    a: [f64; 3],
    inv: [f64; 3],
    /// The segment does not move along this axis (|d| < 1e-15).
    flat: [bool; 3],
}

impl SegmentProbe {
    /// Prepares the segment from `a` to `b` (m).
    #[inline]
    pub fn new(a: &Vector3<f64>, b: &Vector3<f64>) -> Self {
        let d = b - a;
        Self {
            a: [a.x, a.y, a.z],
            inv: [1.0 / d.x, 1.0 / d.y, 1.0 / d.z],
            flat: [d.x.abs() < 1e-15, d.y.abs() < 1e-15, d.z.abs() < 1e-15],
        }
    }
}

/// An axis-aligned box [min, max], m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
}

impl Aabb {
    /// From two corners (min must be ≤ max componentwise).
    pub fn new(min: [f64; 3], max: [f64; 3]) -> Self {
        Self { min, max }
    }

    /// The box grown by `r` on every side (shrunk when negative).
    #[inline]
    pub fn inflated(&self, r: f64) -> Self {
        Self {
            min: self.min.map(|v| v - r),
            max: self.max.map(|v| v + r),
        }
    }

    /// Centre, m.
    pub fn center(&self) -> Vector3<f64> {
        Vector3::new(
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
            0.5 * (self.min[2] + self.max[2]),
        )
    }

    /// Edge lengths, m.
    pub fn size(&self) -> Vector3<f64> {
        Vector3::new(
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        )
    }

    /// True when `p` lies inside or on the box.
    #[inline]
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// True when `p` lies strictly inside the box. All six comparisons are made, without a branch
    /// between them (a point check among packed boxes cannot predict them), two at a time: the
    /// lanes compare `min < p` on x, y and z, and `p < max` on x (as `-max < -p`, a sign flip,
    /// exact), y and z (`validity_warm`, fixed hall of 1000 boxes: 17.4–17.6 → 16.3–16.5 ns per
    /// point check against six scalar comparisons). NaN on either side is outside.
    #[inline]
    pub fn contains_strict(&self, p: &Vector3<f64>) -> bool {
        use wide::{f64x2, CmpLt};
        let (min, max) = (&self.min, &self.max);
        let m = f64x2::new([min[0], min[1]]).cmp_lt(f64x2::new([p.x, p.y]))
            & (f64x2::new([min[2], max[0]]) ^ f64x2::new([0.0, -0.0]))
                .cmp_lt(f64x2::new([p.z, -p.x]))
            & f64x2::new([p.y, p.z]).cmp_lt(f64x2::new([max[1], max[2]]));
        m.move_mask() == 3
    }

    /// Euclidean distance from `p` to the box (0 inside), m.
    #[inline]
    pub fn distance_to_point(&self, p: &Vector3<f64>) -> f64 {
        let mut d2 = 0.0;
        for i in 0..3 {
            let d = (self.min[i] - p[i]).max(0.0).max(p[i] - self.max[i]);
            d2 += d * d;
        }
        d2.sqrt()
    }

    /// True when the two boxes overlap (touching counts).
    #[inline]
    pub fn intersects(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] <= other.max[i] && other.min[i] <= self.max[i])
    }

    /// Exact segment test (slab method): true when the closed segment a→b meets the open box.
    /// Touching a face from outside does not count, so paths may run along an inflated face.
    #[inline]
    pub fn intersects_segment(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        self.hit_by(&SegmentProbe::new(a, b))
    }

    /// [`Aabb::intersects_segment`] with the segment's per-axis inverses computed once, for
    /// testing one segment against many boxes (the same arithmetic, so the same answers).
    #[inline]
    pub fn hit_by(&self, s: &SegmentProbe) -> bool {
        let mut t0: f64 = 0.0;
        let mut t1: f64 = 1.0;
        for i in 0..3 {
            if s.flat[i] {
                if s.a[i] <= self.min[i] || s.a[i] >= self.max[i] {
                    return false;
                }
            } else {
                let inv = s.inv[i];
                let (mut ta, mut tb) = ((self.min[i] - s.a[i]) * inv, (self.max[i] - s.a[i]) * inv);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
                if t0 >= t1 {
                    return false;
                }
            }
        }
        true
    }

    /// Smallest box holding both.
    #[inline]
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: [0, 1, 2].map(|i| self.min[i].min(other.min[i])),
            max: [0, 1, 2].map(|i| self.max[i].max(other.max[i])),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_through_corner_region_is_exact() {
        let b = Aabb::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        let v = |x, y, z| Vector3::new(x, y, z);
        assert!(b.intersects_segment(&v(-1.0, 0.5, 0.5), &v(2.0, 0.5, 0.5)));
        // Diagonal that just cuts the corner.
        assert!(b.intersects_segment(&v(-0.5, 0.6, 0.5), &v(0.6, -0.5, 0.5)));
        // Diagonal that just misses it: the sampled check at both ends sees no collision either.
        assert!(!b.intersects_segment(&v(-0.5, 0.4, 0.5), &v(0.4, -0.5, 0.5)));
        // Segment ending before the box.
        assert!(!b.intersects_segment(&v(-1.0, 0.5, 0.5), &v(-0.1, 0.5, 0.5)));
        // Along a face from outside.
        assert!(!b.intersects_segment(&v(-1.0, 1.0, 0.5), &v(2.0, 1.0, 0.5)));
        assert_eq!(b.distance_to_point(&v(2.0, 0.5, 0.5)), 1.0);
    }

    /// The six comparisons written out, one at a time.
    fn strictly_inside_scalar(b: &Aabb, p: &Vector3<f64>) -> bool {
        (0..3).all(|k| b.min[k] < p[k] && p[k] < b.max[k])
    }

    #[test]
    fn strict_containment_matches_six_comparisons_on_special_values() {
        let special = [
            -f64::INFINITY,
            -1.0,
            -f64::MIN_POSITIVE / 2.0,
            -0.0,
            0.0,
            f64::MIN_POSITIVE / 2.0,
            1.0,
            f64::INFINITY,
            f64::NAN,
        ];
        let mut checked = 0;
        for &lo in &special {
            for &hi in &special {
                for &x in &special {
                    // The value under test on each axis in turn, the others well inside.
                    for axis in 0..3 {
                        let (mut min, mut max) = ([-2.0; 3], [2.0; 3]);
                        min[axis] = lo;
                        max[axis] = hi;
                        let b = Aabb::new(min, max);
                        let mut p = Vector3::new(0.5, 0.5, 0.5);
                        p[axis] = x;
                        assert_eq!(
                            b.contains_strict(&p),
                            strictly_inside_scalar(&b, &p),
                            "box {b:?}, point {p:?}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 9 * 9 * 9 * 3);
        // The face itself is outside; a hair inside is inside, on every face.
        let b = Aabb::new([0.0, 1.0, 2.0], [3.0, 4.0, 5.0]);
        for k in 0..3 {
            for (face, inward) in [(b.min[k], 1.0), (b.max[k], -1.0)] {
                let mut p = Vector3::new(1.5, 2.5, 3.5);
                p[k] = face;
                assert!(!b.contains_strict(&p));
                p[k] = face + inward * 1e-12;
                assert!(b.contains_strict(&p));
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn strict_containment_matches_six_comparisons(
            min in proptest::array::uniform3(-10.0f64..10.0),
            size in proptest::array::uniform3(0.0f64..5.0),
            t in proptest::array::uniform3(-0.1f64..1.1),
        ) {
            let b = Aabb::new(min, [0, 1, 2].map(|k| min[k] + size[k]));
            // Across the box on each axis and a little beyond: inside about 3 times in 5.
            let p = Vector3::from([0, 1, 2].map(|k| min[k] + size[k] * t[k]));
            proptest::prop_assert_eq!(b.contains_strict(&p), strictly_inside_scalar(&b, &p));
            // On a corner and on each face's plane too.
            for k in 0..3 {
                for face in [b.min[k], b.max[k]] {
                    let mut q = p;
                    q[k] = face;
                    proptest::prop_assert_eq!(b.contains_strict(&q), strictly_inside_scalar(&b, &q));
                }
            }
        }
    }
}
