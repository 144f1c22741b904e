//! A broad phase that scales, in two layers over a fixed set of boxes:
//! - a uniform grid ([`CellGrid`]) for the small queries planning makes by the million (a point,
//!   a short segment, a small region): a query visits the few cells it touches and tests only the
//!   boxes listed there, so its cost follows the local density of boxes, not their number;
//! - parry's quaternary BVH (`Qbvh`) for large regions (the MPC's obstacle selection, the growing
//!   cubes of a nearest-box search), where a grid would visit too many cells.
//!
//! Below [`LINEAR_BELOW`] boxes a plain scan answers segment and large-region queries. Moving obstacles are kept
//! out of it (they are few and move). The grid is written here because no kept crate offers a
//! static uniform grid with early-exit segment and region queries over `f64` boxes (parry's
//! broad phases are BVHs; `kiddo` indexes points, not boxes).

use std::cell::RefCell;

use nalgebra::Vector3;
use parry3d_f64::bounding_volume::Aabb as ParryAabb;
use parry3d_f64::math::SIMD_WIDTH;
use parry3d_f64::partitioning::{Qbvh, SimdVisitStatus};

use crate::aabb::Aabb;

/// Box counts below which a linear scan beats the grid for segments and the BVH for large
/// regions.
pub const LINEAR_BELOW: usize = 12;
/// Regions covering more grid cells than this go to the BVH.
const GRID_REGION_CELLS: usize = 64;
/// At most this many cells, and this many (cell, box) entries, in a grid.
const MAX_CELLS: usize = 1 << 21;
const MAX_ENTRIES: usize = 1 << 23;
/// Grows every query region by this much (m) so that rounding in cutting a segment into pieces
/// can never lose a box the exact segment touches.
const EPS: f64 = 1e-9;

thread_local! {
    /// Traversal stack reused by every query on this thread.
    static STACK: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
}

/// A uniform grid over the boxes' extent: each cell lists the boxes whose closed box meets it.
/// Cells are a little smaller than the median box, capped at [`MAX_CELLS`] cells and
/// [`MAX_ENTRIES`] entries.
#[derive(Debug, Clone)]
struct CellGrid {
    origin: [f64; 3],
    /// 1 / cell edge, 1/m.
    inv: f64,
    /// Cell edge, m.
    cell: f64,
    dims: [usize; 3],
    /// `dims - 1` per axis, as floats (the highest cell coordinate).
    last: [f64; 3],
    /// `start[c]..start[c + 1]` indexes `items` with the boxes of cell `c`.
    start: Vec<u32>,
    items: Vec<u32>,
    /// Each box's lowest cell per axis (reports each box once per region).
    lo: Vec<[u32; 3]>,
}

/// The cell range `[lo, hi]` (inclusive, per axis) a closed box covers.
type CellRange = ([usize; 3], [usize; 3]);

impl CellGrid {
    fn new(boxes: &[Aabb], extent: &Aabb) -> Self {
        let size = extent.size();
        let mut edges: Vec<f64> = boxes
            .iter()
            .map(|b| {
                let s = b.size();
                (s.x + s.y + s.z) / 3.0
            })
            .collect();
        edges.sort_by(f64::total_cmp);
        let median = edges.get(edges.len() / 2).copied().unwrap_or(1.0);
        let floor = (size.norm() / 4096.0).max(1e-3);
        let mut cell = (0.5 * median).max(floor);
        let dims_for =
            |cell: f64| [0, 1, 2].map(|k| ((size[k] / cell).floor() as usize + 1).max(1));
        // An upper bound of the cells each box covers (at most the grid's, per axis).
        let entries_for = |cell: f64, dims: &[usize; 3]| -> usize {
            boxes
                .iter()
                .map(|b| {
                    let s = b.size();
                    (0..3)
                        .map(|k| ((s[k] / cell).floor() as usize + 2).min(dims[k]))
                        .product::<usize>()
                })
                .sum()
        };
        loop {
            let d = dims_for(cell);
            // A single cell always fits (it lists every box once), so the loop ends.
            if d == [1, 1, 1]
                || (d.iter().product::<usize>() <= MAX_CELLS
                    && entries_for(cell, &d) <= MAX_ENTRIES)
            {
                break;
            }
            cell *= 1.5;
        }
        let dims = dims_for(cell);
        let mut grid = Self {
            origin: extent.min,
            inv: 1.0 / cell,
            cell,
            dims,
            last: dims.map(|d| (d - 1) as f64),
            start: Vec::new(),
            items: Vec::new(),
            lo: Vec::with_capacity(boxes.len()),
        };
        // Counting sort into the cells: count, prefix sums, fill.
        let n_cells = dims.iter().product::<usize>();
        let mut count = vec![0u32; n_cells + 1];
        let ranges: Vec<CellRange> = boxes.iter().map(|b| grid.range(b)).collect();
        for (lo, hi) in &ranges {
            grid.lo.push(lo.map(|v| v as u32));
            grid.for_cells(lo, hi, |c, _| {
                count[c + 1] += 1;
                false
            });
        }
        for c in 0..n_cells {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        grid.items = vec![0; count[n_cells] as usize];
        for (i, (lo, hi)) in ranges.iter().enumerate() {
            let items = &mut grid.items;
            let fill = &mut fill;
            let dims = grid.dims;
            for_cells_in(dims, lo, hi, |c, _| {
                items[fill[c] as usize] = i as u32;
                fill[c] += 1;
                false
            });
        }
        grid.start = count;
        grid
    }

    /// The cell of coordinate `x` along `axis` (clamped into the grid; monotone in `x`).
    #[inline(always)]
    fn coord(&self, x: f64, axis: usize) -> usize {
        let v = ((x - self.origin[axis]) * self.inv).clamp(0.0, self.last[axis]);
        // Truncation is the floor for v ≥ 0 (and needs no libm call); NaN goes to cell 0 (`as`
        // saturates; to i64 it is one instruction, to usize a dozen).
        v as i64 as usize
    }

    #[inline(always)]
    fn range(&self, b: &Aabb) -> CellRange {
        (
            [
                self.coord(b.min[0], 0),
                self.coord(b.min[1], 1),
                self.coord(b.min[2], 2),
            ],
            [
                self.coord(b.max[0], 0),
                self.coord(b.max[1], 1),
                self.coord(b.max[2], 2),
            ],
        )
    }

    #[inline]
    fn for_cells(
        &self,
        lo: &[usize; 3],
        hi: &[usize; 3],
        f: impl FnMut(usize, [usize; 3]) -> bool,
    ) -> bool {
        for_cells_in(self.dims, lo, hi, f)
    }

    /// Calls `hit(i)` for each box listed in the cells of `range`, once per box, until it returns
    /// true; returns whether one did.
    #[inline]
    fn any_in_range(&self, (lo, hi): &CellRange, mut hit: impl FnMut(usize) -> bool) -> bool {
        let single = lo == hi;
        self.for_cells(lo, hi, |c, xyz| {
            let (s, e) = (self.start[c] as usize, self.start[c + 1] as usize);
            self.items[s..e].iter().any(|&i| {
                let i = i as usize;
                // Offer a box only in the first cell of the range it is listed in.
                if !single {
                    let blo = self.lo[i];
                    if (blo[0] as usize).max(lo[0]) != xyz[0]
                        || (blo[1] as usize).max(lo[1]) != xyz[1]
                        || (blo[2] as usize).max(lo[2]) != xyz[2]
                    {
                        return false;
                    }
                }
                hit(i)
            })
        })
    }

    /// Calls `hit(i)` for each box listed in the cells of `range` — once per cell it is listed
    /// in — until it returns true; returns whether one did.
    #[inline]
    fn any_listed_in_range(
        &self,
        (lo, hi): &CellRange,
        mut hit: impl FnMut(usize) -> bool,
    ) -> bool {
        self.for_cells(lo, hi, |c, _| {
            let (s, e) = (self.start[c] as usize, self.start[c + 1] as usize);
            self.items[s..e].iter().any(|&i| hit(i as usize))
        })
    }

    /// Number of cells `range` covers.
    #[inline]
    fn cells_in((lo, hi): &CellRange) -> usize {
        // An inverted range (a region with min > max) covers none.
        (0..3).map(|k| (hi[k] + 1).saturating_sub(lo[k])).product()
    }
}

/// Calls `f(c, [x, y, z])` for the linear index and coordinates of each cell in `[lo, hi]` until
/// it returns true.
#[inline]
fn for_cells_in(
    dims: [usize; 3],
    lo: &[usize; 3],
    hi: &[usize; 3],
    mut f: impl FnMut(usize, [usize; 3]) -> bool,
) -> bool {
    // Exclusive ranges: `..=` iterates more slowly (it keeps an exhausted flag).
    for z in lo[2]..hi[2] + 1 {
        for y in lo[1]..hi[1] + 1 {
            let row = (z * dims[1] + y) * dims[0];
            for x in lo[0]..hi[0] + 1 {
                if f(row + x, [x, y, z]) {
                    return true;
                }
            }
        }
    }
    false
}

/// A set of boxes with a uniform grid and a BVH over them. Immutable after construction; `Sync`.
#[derive(Debug, Clone)]
pub struct BoxIndex {
    boxes: Vec<Aabb>,
    /// Below [`LINEAR_BELOW`] boxes, each box grown by [`EPS`] (the few-box segment scan's
    /// bounding-box test), else empty.
    grown: Vec<Aabb>,
    qbvh: Qbvh<u32>,
    grid: Option<CellGrid>,
    extent: Option<Aabb>,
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
        let grid = extent.map(|e| CellGrid::new(&boxes, &e));
        let grown = if boxes.len() < LINEAR_BELOW {
            boxes.iter().map(|b| b.inflated(EPS)).collect()
        } else {
            Vec::new()
        };
        Self {
            boxes,
            grown,
            qbvh,
            grid,
            extent,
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

    /// The grid's cell edge, m (`None` when empty).
    pub fn cell_size(&self) -> Option<f64> {
        self.grid.as_ref().map(|g| g.cell)
    }

    /// Calls `hit(i)` for the boxes whose closed box meets the closed `region` (each once, in no
    /// particular order) until it returns true; returns whether one did.
    pub fn any_in(&self, region: &Aabb, mut hit: impl FnMut(usize) -> bool) -> bool {
        let (Some(grid), Some(extent)) = (&self.grid, &self.extent) else {
            return false;
        };
        if !extent.intersects(region) {
            return false;
        }
        let range = grid.range(region);
        if CellGrid::cells_in(&range) <= GRID_REGION_CELLS {
            return grid.any_in_range(&range, |i| self.boxes[i].intersects(region) && hit(i));
        }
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

    /// The boxes listed in the grid cell of `p` (none when `p` is outside every box's extent).
    #[inline]
    fn cell_items(&self, p: &Vector3<f64>) -> &[u32] {
        let (Some(grid), Some(extent)) = (&self.grid, &self.extent) else {
            return &[];
        };
        if !extent.contains(p) {
            return &[];
        }
        let c = (grid.coord(p.z, 2) * grid.dims[1] + grid.coord(p.y, 1)) * grid.dims[0]
            + grid.coord(p.x, 0);
        &grid.items[grid.start[c] as usize..grid.start[c + 1] as usize]
    }

    /// Calls `hit(i)` for the boxes whose closed box may hold the point `p` (those listed in its
    /// grid cell; the caller tests each exactly) until it returns true; returns whether one did.
    #[inline]
    pub fn any_at_point(&self, p: &Vector3<f64>, mut hit: impl FnMut(usize) -> bool) -> bool {
        self.cell_items(p).iter().any(|&i| hit(i as usize))
    }

    /// True when `p` is strictly inside one of the boxes (on a face is outside). Every box listed
    /// in `p`'s grid cell is tested, without an early exit (and [`Aabb::contains_strict`] without a
    /// branch per comparison): where boxes pack a hall, whether a point is inside each is a coin
    /// toss, and mispredicted branches cost more than testing one box more (`validity_interleaved`,
    /// fixed hall of 1000 boxes: 29.9 ns per check with [`BoxIndex::any_at_point`]'s early exit,
    /// 21.8 ns so).
    #[inline]
    pub fn strictly_inside_any(&self, p: &Vector3<f64>) -> bool {
        self.cell_items(p).iter().fold(false, |inside, &i| {
            inside | self.boxes[i as usize].contains_strict(p)
        })
    }

    /// Calls `f(i)` for every box whose closed box meets the closed `region`.
    pub fn for_each_in(&self, region: &Aabb, mut f: impl FnMut(usize)) {
        self.any_in(region, |i| {
            f(i);
            false
        });
    }

    /// Calls `hit(i)` for the boxes near the segment a→b (those meeting the bounding box of one of
    /// its pieces, each at most a grid cell long; a box may be offered once per piece and grid
    /// cell: weeding out repeats cost more than testing them, 8 % of a check among 1000 boxes)
    /// until it returns true.
    pub fn any_near_segment(
        &self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        mut hit: impl FnMut(usize) -> bool,
    ) -> bool {
        if self.boxes.len() < LINEAR_BELOW {
            // Few boxes: the exact test on each is cheaper than visiting cells (measured with
            // 10 boxes: 56 vs 82 ns), offered only to the boxes that meet the segment's bounding
            // box (up to four comparisons per axis turn most of them away; written as "not
            // apart", so an axis with a NaN end never turns a box away, and on the finite axes
            // the test agrees with the exact one, which skips NaN axes too).
            let apart = |g: &Aabb| {
                (0..3).any(|k| {
                    let (below, above) = (g.min[k], g.max[k]);
                    (a[k] < below && b[k] < below) || (a[k] > above && b[k] > above)
                })
            };
            return (0..self.grown.len()).any(|i| !apart(&self.grown[i]) && hit(i));
        }
        let (Some(grid), Some(extent)) = (&self.grid, &self.extent) else {
            return false;
        };
        let d = b - a;
        let cells2 = d.norm_squared() * grid.inv * grid.inv;
        if !cells2.is_finite() {
            // Nothing to cut: every box is offered (the exact test decides).
            return (0..self.boxes.len()).any(hit);
        }
        // Pieces at most a cell long, so each piece's box covers at most 2 cells per axis
        // (truncation instead of `ceil`, which is a libm call on baseline x86-64; no square root
        // for the usual segment shorter than a cell).
        let pieces = if cells2 <= 1.0 {
            1
        } else {
            (cells2.sqrt() as usize + 1).min(65536)
        };
        let step = 1.0 / pieces as f64;
        let mut p = *a;
        for k in 0..pieces {
            let q = if k + 1 == pieces {
                *b
            } else {
                a + d * ((k + 1) as f64 * step)
            };
            let region = Aabb::new(
                [p.x.min(q.x) - EPS, p.y.min(q.y) - EPS, p.z.min(q.z) - EPS],
                [p.x.max(q.x) + EPS, p.y.max(q.y) + EPS, p.z.max(q.z) + EPS],
            );
            // A box that misses the piece's box misses the piece.
            if extent.intersects(&region)
                && grid.any_listed_in_range(&grid.range(&region), |i| {
                    self.boxes[i].intersects(&region) && hit(i)
                })
            {
                return true;
            }
            p = q;
        }
        false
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
        let start = self.cell_size().unwrap_or(1.0);
        let mut r = start.max(extent.distance_to_point(p));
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

    /// Boxes on a lattice whose faces fall on the grid's cell boundaries, queried exactly on
    /// those boundaries: touching boxes and regions must still be found, each once.
    #[test]
    fn boundaries_and_touching_boxes_are_found_once() {
        let boxes: Vec<Aabb> = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (x, y) = (2.0 * i as f64, 2.0 * j as f64);
                Aabb::new([x, y, 0.0], [x + 1.0, y + 1.0, 1.0])
            })
            .collect();
        let index = BoxIndex::new(boxes.clone());
        // Half the median box edge: the 0.5 m query lattice below lies on the cell boundaries.
        assert_eq!(index.cell_size(), Some(0.5));
        for x in 0..16 {
            for y in 0..16 {
                for z in 0..3 {
                    let p = Vector3::new(x as f64 * 0.5, y as f64 * 0.5, z as f64 * 0.5);
                    let r = Aabb::new(p.into(), (p + Vector3::new(0.5, 0.5, 0.25)).into());
                    let mut found = Vec::new();
                    index.for_each_in(&r, |i| found.push(i));
                    found.sort_unstable();
                    let expected: Vec<usize> = (0..boxes.len())
                        .filter(|&i| boxes[i].intersects(&r))
                        .collect();
                    assert_eq!(found, expected, "region at {p:?}");
                    let mut at = Vec::new();
                    index.any_at_point(&p, |i| {
                        at.push(i);
                        false
                    });
                    for i in (0..boxes.len()).filter(|&i| boxes[i].contains(&p)) {
                        assert!(at.contains(&i), "point {p:?} misses box {i}");
                    }
                    // On a face is outside; half a cell in is inside.
                    let inside = |p: &Vector3<f64>| boxes.iter().any(|b| b.contains_strict(p));
                    assert_eq!(index.strictly_inside_any(&p), inside(&p), "point {p:?}");
                    let c = p + Vector3::new(0.25, 0.25, 0.25);
                    assert_eq!(index.strictly_inside_any(&c), inside(&c), "point {c:?}");
                    // Along a face: touching does not count, crossing does.
                    let q = p + Vector3::new(0.7, 0.3, 0.0);
                    let hit =
                        index.any_near_segment(&p, &q, |i| boxes[i].intersects_segment(&p, &q));
                    let expected_hit = boxes.iter().any(|b| b.intersects_segment(&p, &q));
                    assert_eq!(hit, expected_hit, "segment {p:?} → {q:?}");
                }
            }
        }
    }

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

    /// More boxes than the entry cap allows at any cell size below one cell: the sizing loop
    /// must still end (with one cell), and the queries still answer.
    #[test]
    fn a_grid_too_large_for_the_caps_ends_as_one_cell() {
        let n = (MAX_ENTRIES / 8) + 1;
        let boxes = vec![Aabb::new([0.0; 3], [1.0; 3]); n];
        let index = BoxIndex::new(boxes);
        assert!(index.any_at_point(&Vector3::new(0.5, 0.5, 0.5), |_| true));
        // An inverted region across cells covers none (and does not underflow).
        let index = BoxIndex::new(vec![
            Aabb::new([0.0; 3], [1.0; 3]),
            Aabb::new([3.0; 3], [4.0; 3]),
        ]);
        let inverted = Aabb::new([2.5; 3], [1.5; 3]);
        let grid = index.grid.as_ref().expect("grid");
        assert_eq!(CellGrid::cells_in(&grid.range(&inverted)), 0);
    }

    /// A segment more than 65 536 cells long is cut into 65 536 pieces, each then spanning
    /// several cells: still the exact answer. 20 boxes of 2 mm in a 1 m cluster (the finest grid
    /// the caps allow), segments 2 km long aimed through a box or past it.
    #[test]
    fn segments_longer_than_the_piece_cap_stay_exact() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let boxes: Vec<Aabb> = (0..20)
            .map(|_| {
                let c: Vector3<f64> = Vector3::from_fn(|_, _| rng.gen_range(0.0..1.0));
                Aabb::new(c.add_scalar(-0.001).into(), c.add_scalar(0.001).into())
            })
            .collect();
        let index = BoxIndex::new(boxes.clone());
        let cell = index.cell_size().expect("20 boxes get a grid");
        let mut hits = 0;
        for i in 0..40 {
            let through = if i % 2 == 0 {
                boxes[i % boxes.len()].center()
            } else {
                Vector3::from_fn(|_, _| rng.gen_range(0.0..1.0))
            };
            let dir = Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)).normalize();
            let (a, b) = (through - dir * 1000.0, through + dir * 1000.0);
            assert!((b - a).norm() / cell > 65536.0, "cell {cell} m");
            let hit = index.any_near_segment(&a, &b, |k| boxes[k].intersects_segment(&a, &b));
            let expected = boxes.iter().any(|bx| bx.intersects_segment(&a, &b));
            assert_eq!(hit, expected, "segment {i}");
            if i % 2 == 0 {
                assert!(hit, "segment {i} is aimed through a box");
            }
            hits += usize::from(hit);
        }
        // Some random segments miss every box (the test sees both answers).
        assert!(hits < 40, "{hits} hits");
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
                let mut at = Vec::new();
                index.any_at_point(&p, |i| {
                    at.push(i);
                    false
                });
                at.retain(|&i| boxes[i].contains(&p));
                at.sort_unstable();
                let expected_at: Vec<usize> = (0..n).filter(|&i| boxes[i].contains(&p)).collect();
                assert_eq!(at, expected_at, "point, {n} boxes");
                let inside = boxes.iter().any(|b| b.contains_strict(&p));
                assert_eq!(index.strictly_inside_any(&p), inside, "inside, {n} boxes");
                // A small region (the grid's path) and a short segment (RRT's step).
                let s = p + (q - p) * 0.05;
                let small = Aabb::new(
                    [p.x.min(s.x), p.y.min(s.y), p.z.min(s.z)],
                    [p.x.max(s.x), p.y.max(s.y), p.z.max(s.z)],
                );
                let mut found = Vec::new();
                index.for_each_in(&small, |i| found.push(i));
                found.sort_unstable();
                let expected: Vec<usize> =
                    (0..n).filter(|&i| boxes[i].intersects(&small)).collect();
                assert_eq!(found, expected, "small region, {n} boxes");
                let hit = index.any_near_segment(&p, &s, |i| boxes[i].intersects_segment(&p, &s));
                let expected_hit = boxes.iter().any(|b| b.intersects_segment(&p, &s));
                assert_eq!(hit, expected_hit, "short segment, {n} boxes");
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
