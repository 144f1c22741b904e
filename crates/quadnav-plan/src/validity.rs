//! State validity: the planners' only view of the world (OMPL's validity checker). The paper's
//! obstacle model: the static obstacles' axis-aligned bounding boxes inflated by the drone radius
//! plus a margin, and the planning bounds. Point and segment checks are exact (slab method, no
//! sampling) and counted.

use std::cell::Cell;

use nalgebra::Vector3;
use quadnav_core::aabb::SegmentProbe;
use quadnav_core::bvh::BoxIndex;
use quadnav_core::{Aabb, World};

/// Answers "may the drone's centre be here / move along this segment?".
pub trait Validity {
    /// The planning bounds; nothing outside them is valid.
    fn bounds(&self) -> Aabb;
    /// True when `p` is inside the bounds and outside every inflated obstacle (faces count as free).
    fn point_valid(&self, p: &Vector3<f64>) -> bool;
    /// True when the whole closed segment a→b is valid (exact test).
    fn segment_valid(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> bool;
    /// True when no inflated obstacle touches the closed box `region` (used to build occupancy grids).
    fn region_free(&self, region: &Aabb) -> bool;
    /// Why `p` is invalid, in words, or `None` when it is valid.
    fn why_invalid(&self, p: &Vector3<f64>) -> Option<String>;
    /// Distance from `p` to the nearest inflated obstacle (0 inside), m; infinite with no obstacles.
    fn clearance(&self, p: &Vector3<f64>) -> f64;
    /// Number of point, segment and region checks answered so far.
    fn checks(&self) -> u64;
    /// The obstacles as boxes, when this checker's obstacles are exactly boxes (then
    /// `region_free(r)` ⇔ no box intersects the closed `r`): lets the occupancy grid rasterise
    /// each box into the cells it covers instead of testing every cell against every box.
    fn occupied_boxes(&self) -> Option<Vec<Aabb>> {
        None
    }
    /// Boxes that hold every obstacle's inflated region (a superset of the occupied space), when
    /// known: the occupancy grid then tests only the cells inside them, each with
    /// [`Validity::region_free`] and [`Validity::point_valid`].
    fn obstacle_bounds(&self) -> Option<Vec<Aabb>> {
        None
    }
}

/// Why `p` cannot be planned at before any obstacle is asked: not finite, or outside `bounds`.
fn outside(bounds: &Aabb, p: &Vector3<f64>) -> Option<String> {
    if !p.iter().all(|v| v.is_finite()) {
        Some("is not finite".into())
    } else if !bounds.contains(p) {
        Some(format!(
            "is outside the planning bounds [{:?}, {:?}]",
            bounds.min, bounds.max
        ))
    } else {
        None
    }
}

/// A named obstacle box.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedBox {
    /// Obstacle name (as in the world).
    pub name: String,
    /// The inflated box, m.
    pub aabb: Aabb,
}

/// [`Validity`] against inflated axis-aligned boxes (the paper's method), with a BVH over them so
/// that a check costs about the same with 10 boxes as with 1000. Not `Sync`: the check counter is
/// a `Cell`; build one per planning thread.
#[derive(Debug, Clone)]
pub struct BoxValidity {
    bounds: Aabb,
    boxes: Vec<NamedBox>,
    index: BoxIndex,
    inflation: f64,
    checks: Cell<u64>,
}

impl BoxValidity {
    /// From already-inflated boxes; `inflation` (m) is only reported in messages.
    pub fn new(bounds: Aabb, boxes: Vec<NamedBox>, inflation: f64) -> Self {
        let index = BoxIndex::new(boxes.iter().map(|b| b.aabb).collect());
        Self {
            bounds,
            boxes,
            index,
            inflation,
            checks: Cell::new(0),
        }
    }

    /// One box round each whole static obstacle (all parts of a compound, see
    /// [`quadnav_core::group_of`]) inflated by `inflation` (m), named after the compound.
    pub fn from_world_grouped(world: &World, bounds: Aabb, inflation: f64) -> Self {
        let mut boxes: Vec<NamedBox> = Vec::new();
        let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
        for (i, aabb) in world.static_aabbs(inflation) {
            let group = quadnav_core::group_of(&world.obstacles()[i].name);
            match index.get(group) {
                Some(&j) => boxes[j].aabb = boxes[j].aabb.union(&aabb),
                None => {
                    index.insert(group, boxes.len());
                    boxes.push(NamedBox {
                        name: group.to_string(),
                        aabb,
                    });
                }
            }
        }
        Self::new(bounds, boxes, inflation)
    }

    /// The static obstacles of `world` (`World::static_aabbs`) inflated by `inflation` (m), within
    /// the planning `bounds`. Moving obstacles are left to the local planner.
    pub fn from_world(world: &World, bounds: Aabb, inflation: f64) -> Self {
        let boxes = world
            .static_aabbs(inflation)
            .into_iter()
            .map(|(i, aabb)| NamedBox {
                name: world.obstacles()[i].name.clone(),
                aabb,
            })
            .collect();
        Self::new(bounds, boxes, inflation)
    }

    /// The inflated boxes.
    pub fn boxes(&self) -> &[NamedBox] {
        &self.boxes
    }

    /// Inflation applied to the raw boxes, m.
    pub fn inflation(&self) -> f64 {
        self.inflation
    }

    fn count(&self) {
        self.checks.set(self.checks.get() + 1);
    }
}

impl Validity for BoxValidity {
    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn point_valid(&self, p: &Vector3<f64>) -> bool {
        self.count();
        self.bounds.contains(p) && !self.index.strictly_inside_any(p)
    }

    fn segment_valid(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        self.count();
        let boxes = self.index.boxes();
        // The slab test's inverses are worked out at the first box near the segment: most short
        // segments have none.
        let mut probe = None;
        // The bounds are convex: both ends inside means the segment is inside.
        self.bounds.contains(a)
            && self.bounds.contains(b)
            && !self.index.any_near_segment(a, b, |i| {
                boxes[i].hit_by(probe.get_or_insert_with(|| SegmentProbe::new(a, b)))
            })
    }

    fn region_free(&self, region: &Aabb) -> bool {
        self.count();
        let boxes = self.index.boxes();
        !self.index.any_in(region, |i| boxes[i].intersects(region))
    }

    fn why_invalid(&self, p: &Vector3<f64>) -> Option<String> {
        if let Some(why) = outside(&self.bounds, p) {
            return Some(why);
        }
        self.boxes
            .iter()
            .find(|b| b.aabb.contains_strict(p))
            .map(|b| {
                format!(
                    "is inside obstacle `{}` inflated by {:.3} m (drone radius + margin)",
                    b.name, self.inflation
                )
            })
    }

    fn clearance(&self, p: &Vector3<f64>) -> f64 {
        self.index.nearest(p).map_or(f64::INFINITY, |(_, d)| d)
    }

    fn checks(&self) -> u64 {
        self.checks.get()
    }

    fn occupied_boxes(&self) -> Option<Vec<Aabb>> {
        Some(self.boxes.iter().map(|b| b.aabb).collect())
    }
}

/// Longest piece of a segment whose bounding box gathers candidates for the exact check, m.
const EXACT_PIECE: f64 = 1.0;

/// [`Validity`] against the static obstacles' real shapes (rotated boxes, cylinders, spheres,
/// each URDF part), inflated by a sphere of radius `inflation`: a point is valid when it is at
/// least `inflation` from every shape, a segment when every point of it is (exact distances,
/// parry's GJK), a region free when it is farther than `inflation` from every shape. The paper's
/// AABB model is over-conservative for rotated or round obstacles ("axis-aligned bounding boxes
/// cause paths to be over-conservative"); this one is not. Candidates come from the world's BVH.
pub struct ExactValidity<'w> {
    world: &'w World,
    bounds: Aabb,
    inflation: f64,
    checks: Cell<u64>,
}

impl<'w> ExactValidity<'w> {
    /// The static obstacles of `world`, inflated by `inflation` (m), within the planning `bounds`.
    pub fn new(world: &'w World, bounds: Aabb, inflation: f64) -> Self {
        Self {
            world,
            bounds,
            inflation,
            checks: Cell::new(0),
        }
    }

    fn count(&self) {
        self.checks.set(self.checks.get() + 1);
    }

    fn around(&self, lo: [f64; 3], hi: [f64; 3]) -> Aabb {
        Aabb::new(lo, hi).inflated(self.inflation)
    }

    /// True when some obstacle is closer than the inflation to `p` (or as close, when `closed`).
    fn point_blocked(&self, p: &Vector3<f64>) -> Option<usize> {
        // The lowest-index blocking obstacle, whatever the traversal order.
        let mut hit: Option<usize> = None;
        self.world
            .any_fixed_near(&self.around((*p).into(), (*p).into()), |i| {
                if hit.is_none_or(|h| i < h)
                    && self.world.point_distance(i, 0.0, p) < self.inflation
                {
                    hit = Some(i);
                }
                false
            });
        hit
    }
}

impl Validity for ExactValidity<'_> {
    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn point_valid(&self, p: &Vector3<f64>) -> bool {
        self.count();
        self.bounds.contains(p) && self.point_blocked(p).is_none()
    }

    fn segment_valid(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        self.count();
        if !(self.bounds.contains(a) && self.bounds.contains(b)) {
            return false;
        }
        // Candidates piece by piece, so a long diagonal segment does not ask every obstacle in
        // its bounding box; each candidate is measured against the whole segment.
        let pieces = ((b - a).norm() / EXACT_PIECE).ceil().clamp(1.0, 256.0) as usize;
        !(0..pieces).any(|k| {
            let p = a + (b - a) * (k as f64 / pieces as f64);
            let q = a + (b - a) * ((k + 1) as f64 / pieces as f64);
            let lo = [p.x.min(q.x), p.y.min(q.y), p.z.min(q.z)];
            let hi = [p.x.max(q.x), p.y.max(q.y), p.z.max(q.z)];
            // A shape the collision library cannot measure counts as blocking (safe side).
            self.world.any_fixed_near(&self.around(lo, hi), |i| {
                self.world
                    .segment_distance(i, 0.0, a, b)
                    .map_or(true, |d| d < self.inflation)
            })
        })
    }

    fn region_free(&self, region: &Aabb) -> bool {
        self.count();
        !self
            .world
            .any_fixed_near(&region.inflated(self.inflation), |i| {
                self.world
                    .region_distance(i, 0.0, region)
                    .map_or(true, |d| d <= self.inflation)
            })
    }

    fn why_invalid(&self, p: &Vector3<f64>) -> Option<String> {
        if let Some(why) = outside(&self.bounds, p) {
            return Some(why);
        }
        self.point_blocked(p).map(|i| {
            format!(
                "is within {:.3} m (drone radius + margin) of obstacle `{}`",
                self.inflation,
                self.world.obstacles()[i].name
            )
        })
    }

    fn clearance(&self, p: &Vector3<f64>) -> f64 {
        // Grow a cube until the nearest shape found is inside it.
        let extent = self.bounds.union(&self.world.bounds());
        let extent = self
            .world
            .fixed_extent()
            .map_or(extent, |e| extent.union(&e));
        let far = extent.distance_to_point(p) + extent.size().norm() + self.inflation;
        let mut h = 1.0_f64;
        loop {
            let mut best = f64::INFINITY;
            self.world
                .any_fixed_near(&self.around((*p).into(), (*p).into()).inflated(h), |i| {
                    best = best.min(self.world.point_distance(i, 0.0, p));
                    false
                });
            if best <= h || h >= far {
                return (best - self.inflation).max(0.0);
            }
            h *= 2.0;
        }
    }

    fn checks(&self) -> u64 {
        self.checks.get()
    }

    fn obstacle_bounds(&self) -> Option<Vec<Aabb>> {
        Some(
            self.world
                .static_aabbs(self.inflation)
                .into_iter()
                .map(|(_, b)| b)
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_are_exact_counted_and_bounded() {
        let bounds = Aabb::new([0.0, 0.0, 0.0], [4.0, 4.0, 4.0]);
        let b = NamedBox {
            name: "table".into(),
            aabb: Aabb::new([1.0, 1.0, 0.0], [2.0, 2.0, 1.0]),
        };
        let v = BoxValidity::new(bounds, vec![b], 0.16);
        let p = |x, y, z| Vector3::new(x, y, z);
        assert!(!v.segment_valid(&p(0.5, 1.5, 0.5), &p(2.5, 1.5, 0.5)));
        // Passes 1 mm beside the corner: valid (no sampling could be that fine by accident).
        assert!(v.segment_valid(&p(1.0, 3.001, 0.5), &p(3.001, 1.0, 0.5)));
        assert!(!v.segment_valid(&p(3.0, 3.0, 3.0), &p(3.0, 3.0, 4.5)));
        assert!(!v.point_valid(&p(-0.1, 1.0, 1.0)));
        assert_eq!(v.checks(), 4);
        let why = v.why_invalid(&p(1.5, 1.5, 0.5)).expect("inside");
        assert!(why.contains("`table`") && why.contains("0.160"), "{why}");
        assert_eq!(v.clearance(&p(3.0, 1.5, 0.5)), 1.0);
    }
}
