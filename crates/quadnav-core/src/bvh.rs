//! A broad phase that scales: a bounding-volume hierarchy (parry's quaternary BVH, `Qbvh`) over a
//! fixed set of boxes, for the point, segment, region and nearest-box queries of planning, of the
//! MPC's obstacle selection and of the simulator's contact checks. Cost per query grows with the
//! boxes near the query, not with the number of boxes; below [`LINEAR_BELOW`] boxes a plain scan
//! is faster and is used instead. Moving obstacles are kept out of it (they are few and move).

use std::cell::RefCell;

use nalgebra::Vector3;
use parry3d_f64::bounding_volume::Aabb as ParryAabb;
use parry3d_f64::math::SIMD_WIDTH;
use parry3d_f64::partitioning::{Qbvh, SimdVisitStatus};

use crate::aabb::Aabb;

/// Box counts below which a linear scan beats the hierarchy.
pub const LINEAR_BELOW: usize = 12;
/// Longest piece of a segment queried at once, as a fraction of the indexed extent's diagonal
/// (long diagonal segments are cut so that each piece's bounding box stays selective).
const SEGMENT_PIECES: f64 = 64.0;

thread_local! {
    /// Traversal stack reused by every query on this thread.
    static STACK: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
}

/// A set of boxes with a BVH over them. Immutable after construction; `Sync`.
#[derive(Debug, Clone)]
pub struct BoxIndex {
    boxes: Vec<Aabb>,
    qbvh: Qbvh<u32>,
    extent: Option<Aabb>,
    piece: f64,
}

fn to_parry(b: &Aabb) -> ParryAabb {
    ParryAabb::new(b.min.into(), b.max.into())
}

impl BoxIndex {
    /// Indexes `boxes` (their order gives the indices the queries report).
    pub fn new(boxes: Vec<Aabb>) -> Self {
        let mut qbvh = Qbvh::new();
        if boxes.len() >= LINEAR_BELOW {
            let data = boxes
                .iter()
                .enumerate()
                .map(|(i, b)| (i as u32, to_parry(b)));
            qbvh.clear_and_rebuild(data, 0.0);
        }
        let extent = boxes.iter().copied().reduce(|a, b| a.union(&b));
        let piece = extent
            .map(|e| (e.size().norm() / SEGMENT_PIECES).max(0.25))
            .unwrap_or(1.0);
        Self {
            boxes,
            qbvh,
            extent,
            piece,
        }
    }

    /// The boxes, in index order.
    pub fn boxes(&self) -> &[Aabb] {
        &self.boxes
    }

    /// Number of boxes.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    /// True with no boxes.
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// The union of all boxes (`None` when empty).
    pub fn extent(&self) -> Option<Aabb> {
        self.extent
    }

    /// Calls `hit(i)` for the boxes whose closed box meets the closed `region` (each once, in no
    /// particular order) until it returns true; returns whether one did.
    pub fn any_in(&self, region: &Aabb, mut hit: impl FnMut(usize) -> bool) -> bool {
        if self.boxes.len() < LINEAR_BELOW {
            return (0..self.boxes.len()).any(|i| self.boxes[i].intersects(region) && hit(i));
        }
        let query = parry3d_f64::bounding_volume::SimdAabb::splat(to_parry(region));
        let mut visit = |bv: &parry3d_f64::bounding_volume::SimdAabb,
                         data: Option<[Option<&u32>; SIMD_WIDTH]>| {
            let mask = bv.intersects(&query);
            if let Some(leaves) = data {
                for (lane, leaf) in leaves.iter().enumerate() {
                    if let Some(&i) = leaf {
                        let i = i as usize;
                        if mask.0[lane]
                            && self.boxes.get(i).is_some_and(|b| b.intersects(region))
                            && hit(i)
                        {
                            return SimdVisitStatus::ExitEarly;
                        }
                    }
                }
            }
            SimdVisitStatus::MaybeContinue(mask)
        };
        let finished = STACK.with(|s| match s.try_borrow_mut() {
            Ok(mut stack) => self
                .qbvh
                .traverse_depth_first_with_stack(&mut visit, &mut stack),
            Err(_) => self
                .qbvh
                .traverse_depth_first_with_stack(&mut visit, &mut Vec::new()),
        });
        !finished
    }

    /// Calls `f(i)` for every box whose closed box meets the closed `region`.
    pub fn for_each_in(&self, region: &Aabb, mut f: impl FnMut(usize)) {
        self.any_in(region, |i| {
            f(i);
            false
        });
    }

    /// Calls `hit(i)` for the boxes near the segment a→b (those meeting the bounding box of one of
    /// its pieces, or every box when there are few; a box may be offered more than once) until it
    /// returns true.
    pub fn any_near_segment(
        &self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        mut hit: impl FnMut(usize) -> bool,
    ) -> bool {
        if self.boxes.len() < LINEAR_BELOW {
            // Few boxes: the exact test on each is cheaper than any prefilter.
            return (0..self.boxes.len()).any(hit);
        }
        let len = (b - a).norm();
        let pieces = (len / self.piece).ceil().clamp(1.0, SEGMENT_PIECES * 4.0) as usize;
        (0..pieces).any(|k| {
            let p = a + (b - a) * (k as f64 / pieces as f64);
            let q = a + (b - a) * ((k + 1) as f64 / pieces as f64);
            let region = Aabb::new(
                [p.x.min(q.x), p.y.min(q.y), p.z.min(q.z)],
                [p.x.max(q.x), p.y.max(q.y), p.z.max(q.z)],
            );
            self.any_in(&region, &mut hit)
        })
    }

    /// The box nearest `p` and its distance (0 inside), m; `None` when empty. Grows a cube around
    /// `p` until it holds a box at most its half-size away, so the cost follows the local density.
    pub fn nearest(&self, p: &Vector3<f64>) -> Option<(usize, f64)> {
        let extent = self.extent?;
        let mut best: Option<(usize, f64)> = None;
        let consider = |i: usize, best: &mut Option<(usize, f64)>| {
            let d = self.boxes[i].distance_to_point(p);
            if best.is_none_or(|(bi, bd)| d < bd || (d == bd && i < bi)) {
                *best = Some((i, d));
            }
        };
        if self.boxes.len() < LINEAR_BELOW {
            (0..self.boxes.len()).for_each(|i| consider(i, &mut best));
            return best;
        }
        let reach = extent.distance_to_point(p) + extent.size().norm();
        let mut r = self.piece.max(extent.distance_to_point(p));
        loop {
            let cube = Aabb::new([p.x - r, p.y - r, p.z - r], [p.x + r, p.y + r, p.z + r]);
            self.for_each_in(&cube, |i| consider(i, &mut best));
            // Boxes outside the cube are farther than r: a best within r is the nearest.
            if best.is_some_and(|(_, d)| d <= r) || r >= reach {
                return best;
            }
            r *= 2.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let c: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-10.0..10.0));
                let h: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(0.05..1.0));
                Aabb::new(
                    [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
                    [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
                )
            })
            .collect()
    }

    #[test]
    fn queries_agree_with_a_linear_scan() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for n in [0, 5, 40, 500] {
            let boxes = random_boxes(n, n as u64);
            let index = BoxIndex::new(boxes.clone());
            for _ in 0..300 {
                let p: Vector3<f64> = Vector3::from_fn(|_, _| rng.gen_range(-12.0..12.0));
                let q: Vector3<f64> = p + Vector3::from_fn(|_, _| rng.gen_range(-6.0..6.0));
                let r = Aabb::new(
                    [p.x.min(q.x), p.y.min(q.y), p.z.min(q.z)],
                    [p.x.max(q.x), p.y.max(q.y), p.z.max(q.z)],
                );
                let mut found = Vec::new();
                index.for_each_in(&r, |i| found.push(i));
                found.sort_unstable();
                let expected: Vec<usize> = (0..n).filter(|&i| boxes[i].intersects(&r)).collect();
                assert_eq!(found, expected, "region, {n} boxes");
                let hit = index.any_near_segment(&p, &q, |i| boxes[i].intersects_segment(&p, &q));
                let expected_hit = boxes.iter().any(|b| b.intersects_segment(&p, &q));
                assert_eq!(hit, expected_hit, "segment, {n} boxes");
                let near = index.nearest(&p).map(|(_, d)| d);
                let expected_near = boxes
                    .iter()
                    .map(|b| b.distance_to_point(&p))
                    .reduce(f64::min);
                assert_eq!(near, expected_near, "nearest, {n} boxes");
            }
        }
    }
}
