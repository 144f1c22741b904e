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
    /// between them (a point check among packed boxes cannot predict them).
    #[inline]
    pub fn contains_strict(&self, p: &Vector3<f64>) -> bool {
        (p.x > self.min[0])
            & (p.x < self.max[0])
            & (p.y > self.min[1])
            & (p.y < self.max[1])
            & (p.z > self.min[2])
            & (p.z < self.max[2])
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
}
