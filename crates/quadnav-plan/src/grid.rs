//! The 3-D occupancy grid of SPEC §6, built from the inflated obstacles over the planning
//! bounds. Each cell is one of three kinds:
//! - *clear*: its closed box touches no inflated obstacle, so its centre is valid and the straight
//!   segment between the centres of two 26-adjacent clear cells is valid too (it stays inside the
//!   union of the two closed cells);
//! - *partial*: it touches an obstacle but its centre is valid — usable, with every edge to or
//!   from it checked exactly ([`OccupancyGrid::edge_needs_check`]);
//! - *blocked*: its centre is invalid.
//!
//! Treating partial cells as usable (the paper's grid marks them occupied) makes grid A* find
//! passages whose free width is as small as one cell, at the cost of exact checks near obstacles
//! only.

use nalgebra::Vector3;
use quadnav_core::Aabb;

use crate::error::PlanError;
use crate::validity::Validity;

/// Largest number of cells a grid may have: with A*'s per-cell cost, parent and flags this
/// keeps a search under ~200 MB.
pub const MAX_CELLS: usize = 8_000_000;
/// Most cell tests the rasterisation of all obstacles may make (each obstacle tests the cells
/// its inflated box covers, plus a one-cell shell): a work cap checked before building.
pub const MAX_RASTER_CELLS: u64 = 400_000_000;
/// Obstacles rasterised between two looks at the clock.
const CLOCK_EVERY_BOXES: usize = 16;
/// Cells tested per look at the clock when every cell is asked (no obstacle boxes known).
const CLOCK_EVERY_CELLS: usize = 4096;

/// The boxes touching each partial cell: `list[cell]` indexes `lists` (`NO_LIST` for none).
#[derive(Debug, Clone, PartialEq)]
struct Touching {
    boxes: Vec<Aabb>,
    list: Vec<u32>,
    lists: Vec<Vec<u32>>,
}

const NO_LIST: u32 = u32::MAX;

/// Inclusive cell-index ranges along x, y and z.
type CellRanges = [(usize, usize); 3];

/// A regular grid of cubic cells over the planning bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    origin: Vector3<f64>,
    resolution: f64,
    dims: [usize; 3],
    /// The cell's closed box touches an inflated obstacle.
    occupied: Vec<bool>,
    /// The cell's centre is invalid (a subset of `occupied`).
    blocked: Vec<bool>,
    /// For partial cells, when the obstacles are known boxes: the boxes touching the cell, so
    /// that an edge check tests those few boxes instead of asking the validity checker.
    touching: Option<Touching>,
}

impl OccupancyGrid {
    /// Cells of edge `resolution` (m) from `bounds.min`, as many as fit inside `bounds` (at least
    /// one per axis), each marked occupied when `!validity.region_free(cell)`. Errors when the
    /// grid would exceed [`MAX_CELLS`] or the rasterisation [`MAX_RASTER_CELLS`].
    pub fn build(
        bounds: &Aabb,
        resolution: f64,
        validity: &dyn Validity,
    ) -> Result<Self, PlanError> {
        Self::build_until(bounds, resolution, validity, &|| false)?
            .ok_or_else(|| PlanError::Path("grid building was stopped".into()))
    }

    /// As [`OccupancyGrid::build`], giving up (`Ok(None)`) as soon as `stop()` is true; it is
    /// asked every few obstacles or cells. With obstacle boxes known
    /// ([`Validity::occupied_boxes`]) each box marks only the cells it can touch, so the cost is
    /// proportional to the covered cells, not cells × obstacles.
    pub fn build_until(
        bounds: &Aabb,
        resolution: f64,
        validity: &dyn Validity,
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<Self>, PlanError> {
        crate::error::positive("planner.grid.resolution", resolution)?;
        let dims = [0, 1, 2].map(|i| {
            let n = ((bounds.max[i] - bounds.min[i]) / resolution).floor();
            // Saturating: an absurd count fails the cell cap below instead of wrapping.
            if n.is_finite() && n < usize::MAX as f64 {
                (n as usize).max(1)
            } else {
                usize::MAX
            }
        });
        let cells = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .filter(|&c| c <= MAX_CELLS);
        let Some(cells) = cells else {
            return Err(PlanError::config(
                "planner.grid.resolution",
                format!(
                    "{resolution} m gives {dims:?} cells over the planning bounds, more than {MAX_CELLS}; use a coarser resolution"
                ),
            ));
        };
        let mut g = Self {
            origin: Vector3::from(bounds.min),
            resolution,
            dims,
            occupied: Vec::new(),
            blocked: Vec::new(),
            touching: None,
        };
        let cell_box = |g: &Self, c: [usize; 3]| {
            let lo = g.origin + Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64) * resolution;
            let hi = lo + Vector3::repeat(resolution);
            Aabb::new(lo.into(), hi.into())
        };
        match validity.occupied_boxes() {
            Some(boxes) => {
                let ranges = g.candidate_ranges(&boxes)?;
                g.occupied = vec![false; cells];
                g.blocked = vec![false; cells];
                let mut touching = Touching {
                    boxes: ranges.iter().map(|(b, _)| **b).collect(),
                    list: vec![NO_LIST; cells],
                    lists: Vec::new(),
                };
                for (k, (b, r)) in ranges.iter().enumerate() {
                    if k % CLOCK_EVERY_BOXES == 0 && stop() {
                        return Ok(None);
                    }
                    for z in r[2].0..=r[2].1 {
                        for y in r[1].0..=r[1].1 {
                            for x in r[0].0..=r[0].1 {
                                let idx = g.index([x, y, z]);
                                if g.blocked[idx] {
                                    continue;
                                }
                                let cell = cell_box(&g, [x, y, z]);
                                if b.intersects(&cell) {
                                    g.occupied[idx] = true;
                                    // A box holding the centre touches the cell, so every invalid
                                    // centre is found here: no point check is needed afterwards.
                                    // The waypoint A* uses (`center`), not the box midpoint,
                                    // which can differ by one ulp.
                                    g.blocked[idx] = b.contains_strict(&g.center(idx));
                                    if !g.blocked[idx] {
                                        if touching.list[idx] == NO_LIST {
                                            touching.list[idx] = touching.lists.len() as u32;
                                            touching.lists.push(Vec::new());
                                        }
                                        if let Some(l) =
                                            touching.lists.get_mut(touching.list[idx] as usize)
                                        {
                                            l.push(k as u32);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
                g.touching = Some(touching);
            }
            None => {
                g.occupied = vec![false; cells];
                g.blocked = vec![false; cells];
                // Cells to ask about: those inside some obstacle's bounds when the checker knows
                // them (cost ∝ covered cells), else every cell.
                let bounds = validity.obstacle_bounds();
                let regions = match &bounds {
                    Some(b) => Some(g.candidate_ranges(b)?),
                    None => None,
                };
                let mut asked = vec![false; if regions.is_some() { cells } else { 0 }];
                let mut n_asked = 0usize;
                let ask = |g: &mut Self, idx: usize| {
                    let c = g.coords(idx);
                    g.occupied[idx] = !validity.region_free(&cell_box(g, c));
                    // Touching cells whose centre is still valid stay usable (partial).
                    g.blocked[idx] = g.occupied[idx] && !validity.point_valid(&g.center(idx));
                };
                match &regions {
                    Some(rs) => {
                        for (k, (_, r)) in rs.iter().enumerate() {
                            if k % CLOCK_EVERY_BOXES == 0 && stop() {
                                return Ok(None);
                            }
                            for z in r[2].0..=r[2].1 {
                                for y in r[1].0..=r[1].1 {
                                    for x in r[0].0..=r[0].1 {
                                        let idx = g.index([x, y, z]);
                                        if !asked[idx] {
                                            asked[idx] = true;
                                            ask(&mut g, idx);
                                            n_asked += 1;
                                            if n_asked % CLOCK_EVERY_CELLS == 0 && stop() {
                                                return Ok(None);
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                    None => {
                        for idx in 0..cells {
                            if idx % CLOCK_EVERY_CELLS == 0 && stop() {
                                return Ok(None);
                            }
                            ask(&mut g, idx);
                        }
                    }
                }
            }
        }
        Ok(Some(g))
    }

    /// For each box meeting the grid, the cells it can touch along each axis, one cell wider on
    /// each side than the exact index arithmetic says (rounding can only add cells to test,
    /// never drop one). Errors when testing them all would exceed [`MAX_RASTER_CELLS`].
    fn candidate_ranges<'b>(
        &self,
        boxes: &'b [Aabb],
    ) -> Result<Vec<(&'b Aabb, CellRanges)>, PlanError> {
        let ranges: Vec<(&Aabb, CellRanges)> = boxes
            .iter()
            .filter_map(|b| {
                let r = [0, 1, 2].map(|i| self.index_range(b.min[i], b.max[i], i));
                r.iter()
                    .all(Option::is_some)
                    .then(|| (b, r.map(|x| x.unwrap_or((0, 0)))))
            })
            .collect();
        let work: u64 = ranges
            .iter()
            .map(|(_, r)| {
                r.iter()
                    .map(|(lo, hi)| (hi - lo + 1) as u64)
                    .product::<u64>()
            })
            .fold(0u64, u64::saturating_add);
        if work > MAX_RASTER_CELLS {
            return Err(PlanError::config(
                "planner.grid.resolution",
                format!(
                    "{} m: the {} obstacles cover {work} cells, more than {MAX_RASTER_CELLS} to test; use a coarser resolution",
                    self.resolution,
                    boxes.len()
                ),
            ));
        }
        Ok(ranges)
    }

    /// Cells along axis `i` whose closed extent may touch [lo, hi] (m), widened by one cell,
    /// clamped to the grid; `None` when the interval misses the grid.
    fn index_range(&self, lo: f64, hi: f64, i: usize) -> Option<(usize, usize)> {
        let n = self.dims[i] as f64;
        let a = ((lo - self.origin[i]) / self.resolution).floor() - 1.0;
        let b = ((hi - self.origin[i]) / self.resolution).floor() + 1.0;
        if !(a.is_finite() && b.is_finite()) || b < 0.0 || a > n - 1.0 {
            return None;
        }
        Some((a.max(0.0) as usize, b.min(n - 1.0) as usize))
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Cell edge, m.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.occupied.len()
    }

    /// True when the grid has no cells (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.occupied.is_empty()
    }

    /// Linear index of cell coordinates.
    pub fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Cell coordinates of a linear index.
    pub fn coords(&self, idx: usize) -> [usize; 3] {
        let x = idx % self.dims[0];
        let y = (idx / self.dims[0]) % self.dims[1];
        [x, y, idx / (self.dims[0] * self.dims[1])]
    }

    /// The cell holding `p` (clamped onto the grid).
    pub fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|i| {
            let f = ((p[i] - self.origin[i]) / self.resolution).floor();
            (f.max(0.0) as usize).min(self.dims[i] - 1)
        })
    }

    /// Centre of cell `idx`, m.
    pub fn center(&self, idx: usize) -> Vector3<f64> {
        let c = self.coords(idx);
        self.origin
            + Vector3::new(c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5)
                * self.resolution
    }

    /// True when cell `idx`'s closed box touches an inflated obstacle (partial or blocked).
    pub fn is_occupied(&self, idx: usize) -> bool {
        self.occupied[idx]
    }

    /// True when cell `idx`'s centre is invalid: the search never enters it.
    pub fn is_blocked(&self, idx: usize) -> bool {
        self.blocked[idx]
    }

    /// True when the edge between the centres of neighbouring cells `i` and `j` must be checked
    /// exactly (one of them touches an obstacle); edges between clear cells are valid.
    pub fn edge_needs_check(&self, i: usize, j: usize) -> bool {
        self.occupied[i] || self.occupied[j]
    }

    /// True when the straight edge between the centres of the neighbouring, unblocked cells `i`
    /// and `j` is valid: free for two clear cells, else an exact test — against the few boxes
    /// touching the two cells when the grid knows them, else by `validity`.
    pub fn edge_valid(&self, i: usize, j: usize, validity: &dyn Validity) -> bool {
        if !self.edge_needs_check(i, j) {
            return true;
        }
        let (a, b) = (self.center(i), self.center(j));
        match &self.touching {
            Some(t) => [i, j].iter().all(|&c| {
                t.lists.get(t.list[c] as usize).is_none_or(|list| {
                    list.iter().all(|&k| {
                        t.boxes
                            .get(k as usize)
                            .is_none_or(|bx| !bx.intersects_segment(&a, &b))
                    })
                })
            }),
            None => validity.segment_valid(&a, &b),
        }
    }

    /// True when `p` lies inside the cells (the grid covers whole cells only, so a strip at the
    /// far side of the bounds may be left out).
    fn covers(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| {
            p[i] >= self.origin[i] && p[i] <= self.origin[i] + self.dims[i] as f64 * self.resolution
        })
    }

    /// True when `p` lies in a clear cell (then `p` is valid without a check).
    pub fn is_free_at(&self, p: &Vector3<f64>) -> bool {
        self.covers(p) && !self.occupied[self.index(self.cell_of(p))]
    }

    /// True when `p` lies in a cell that is not blocked (then `p` may be valid: check it).
    pub fn may_be_free_at(&self, p: &Vector3<f64>) -> bool {
        !self.covers(p) || !self.blocked[self.index(self.cell_of(p))]
    }

    /// The up to 26 neighbours of cell `idx` with their step lengths, m (in z, y, x order; the
    /// offsets that leave the grid skipped).
    pub fn neighbours(&self, idx: usize, out: &mut Vec<(usize, f64)>) {
        out.clear();
        let c = self.coords(idx);
        // Step lengths by the number of axes moved along.
        let lens = [0.0, 1.0, 2.0, 3.0].map(|d2: f64| d2.sqrt() * self.resolution);
        // Per axis, the offsets that stay on the grid: no bounds test per neighbour.
        let lo = |i: usize| if c[i] == 0 { 0 } else { -1 };
        let hi = |i: usize| if c[i] + 1 >= self.dims[i] { 0 } else { 1 };
        let (sy, sz) = (
            self.dims[0] as isize,
            (self.dims[0] * self.dims[1]) as isize,
        );
        for dz in lo(2)..=hi(2) {
            for dy in lo(1)..=hi(1) {
                for dx in lo(0)..=hi(0) {
                    if dx == 0 && dy == 0 && dz == 0 {
                        continue;
                    }
                    let j = idx as isize + dx + dy * sy + dz * sz;
                    let len = lens[(dx * dx + dy * dy + dz * dz) as usize];
                    out.push((j as usize, len));
                }
            }
        }
    }

    /// The unblocked cell, within `rings` cells of `p`'s cell, whose centre is nearest `p` among
    /// those reachable from `p` by a valid segment: how a start or goal joins the grid.
    pub fn attach(&self, p: &Vector3<f64>, rings: usize, validity: &dyn Validity) -> Option<usize> {
        let c = self.cell_of(p);
        let mut best: Option<(f64, usize)> = None;
        let lo = |i: usize| c[i].saturating_sub(rings);
        let hi = |i: usize| (c[i] + rings).min(self.dims[i] - 1);
        for z in lo(2)..=hi(2) {
            for y in lo(1)..=hi(1) {
                for x in lo(0)..=hi(0) {
                    let idx = self.index([x, y, z]);
                    if self.blocked[idx] {
                        continue;
                    }
                    let d = (self.center(idx) - p).norm();
                    if best.is_none_or(|(bd, _)| d < bd)
                        && validity.segment_valid(p, &self.center(idx))
                    {
                        best = Some((d, idx));
                    }
                }
            }
        }
        best.map(|(_, i)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validity::{BoxValidity, NamedBox};

    #[test]
    fn free_cells_centres_are_valid_and_indices_round_trip() {
        let bounds = Aabb::new([0.0, 0.0, 0.0], [2.0, 1.0, 1.0]);
        let b = NamedBox {
            name: "b".into(),
            aabb: Aabb::new([0.8, 0.0, 0.0], [1.13, 0.6, 1.0]),
        };
        let v = BoxValidity::new(bounds, vec![b], 0.0);
        let g = OccupancyGrid::build(&bounds, 0.1, &v).expect("small grid");
        assert_eq!(g.dims(), [20, 10, 10]);
        for idx in 0..g.len() {
            assert_eq!(g.index(g.coords(idx)), idx);
            assert_eq!(g.is_blocked(idx), !v.point_valid(&g.center(idx)));
            assert!(!g.is_blocked(idx) || g.is_occupied(idx));
        }
        // The cell [1.1, 1.2] touches the box's face at 1.13 (occupied) but its centre 1.15 is
        // outside the box: partial, usable with checked edges.
        assert!(g.is_occupied(g.index([11, 0, 0])));
        assert!(!g.is_blocked(g.index([11, 0, 0])));
        assert!(g.is_blocked(g.index([10, 0, 0])));
        assert!(!g.is_occupied(g.index([12, 0, 0])));
    }

    #[test]
    fn neighbours_are_the_cells_one_step_away_on_the_grid() {
        let bounds = Aabb::new([0.0, 0.0, 0.0], [0.65, 0.55, 0.45]);
        let v = BoxValidity::new(bounds, vec![], 0.0);
        let g = OccupancyGrid::build(&bounds, 0.1, &v).expect("small grid");
        assert_eq!(g.dims(), [6, 5, 4]);
        let mut out = Vec::new();
        for idx in 0..g.len() {
            g.neighbours(idx, &mut out);
            let c = g.coords(idx).map(|v| v as i64);
            // Brute force: every other cell within one step on each axis, in index order.
            let mut want = Vec::new();
            for j in 0..g.len() {
                let d = g.coords(j).map(|v| v as i64);
                let steps: Vec<i64> = (0..3).map(|i| (d[i] - c[i]).abs()).collect();
                if j != idx && steps.iter().all(|&s| s <= 1) {
                    let n = steps.iter().sum::<i64>() as f64;
                    want.push((j, n.sqrt() * 0.1));
                }
            }
            assert_eq!(out, want, "cell {c:?}");
        }
        g.neighbours(g.index([0, 0, 0]), &mut out);
        assert_eq!(out.len(), 7);
        g.neighbours(g.index([2, 2, 2]), &mut out);
        assert_eq!(out.len(), 26);
    }

    /// Hides the boxes, so the grid asks every cell.
    struct CellByCell(BoxValidity);

    impl Validity for CellByCell {
        fn bounds(&self) -> Aabb {
            self.0.bounds()
        }
        fn point_valid(&self, p: &Vector3<f64>) -> bool {
            self.0.point_valid(p)
        }
        fn segment_valid(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
            self.0.segment_valid(a, b)
        }
        fn region_free(&self, region: &Aabb) -> bool {
            self.0.region_free(region)
        }
        fn why_invalid(&self, p: &Vector3<f64>) -> Option<String> {
            self.0.why_invalid(p)
        }
        fn clearance(&self, p: &Vector3<f64>) -> f64 {
            self.0.clearance(p)
        }
        fn checks(&self) -> u64 {
            self.0.checks()
        }
    }

    #[test]
    fn rasterised_grid_equals_the_cell_by_cell_grid() {
        use rand::{Rng, SeedableRng};
        let bounds = Aabb::new([-0.3, 0.1, 0.0], [4.0, 3.0, 2.0]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Boxes at random and on exact cell boundaries, some sticking out of the bounds.
        let mut boxes: Vec<NamedBox> = (0..40)
            .map(|i| {
                let c: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-1.0..5.0));
                let h: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(0.01..0.6));
                NamedBox {
                    name: format!("b{i}"),
                    aabb: Aabb::new(
                        [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
                        [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
                    ),
                }
            })
            .collect();
        boxes.push(NamedBox {
            name: "aligned".into(),
            aabb: Aabb::new([-0.1, 0.3, 0.2], [0.5, 0.7, 0.6]),
        });
        for res in [0.1, 0.07, 0.25] {
            let fast = BoxValidity::new(bounds, boxes.clone(), 0.0);
            let slow = CellByCell(BoxValidity::new(bounds, boxes.clone(), 0.0));
            let a = OccupancyGrid::build(&bounds, res, &fast).expect("grid");
            let b = OccupancyGrid::build(&bounds, res, &slow).expect("grid");
            assert_eq!(a.dims(), b.dims());
            let diff: Vec<usize> = (0..a.len())
                .filter(|&i| {
                    a.is_occupied(i) != b.is_occupied(i) || a.is_blocked(i) != b.is_blocked(i)
                })
                .collect();
            assert!(
                diff.is_empty(),
                "resolution {res}: {} cells differ, first {:?} (raster {}, per cell {})",
                diff.len(),
                a.coords(diff[0]),
                a.is_occupied(diff[0]),
                b.is_occupied(diff[0])
            );
            assert!((0..a.len()).any(|i| a.is_occupied(i)));
            assert!((0..a.len()).any(|i| !a.is_occupied(i)));
        }
    }

    #[test]
    fn oversized_grids_are_refused_before_allocating() {
        let bounds = Aabb::new([-1e4; 3], [1e4; 3]);
        let v = BoxValidity::new(bounds, Vec::new(), 0.0);
        let e = OccupancyGrid::build(&bounds, 1e-3, &v).unwrap_err();
        assert!(e.to_string().contains("planner.grid.resolution"), "{e}");
    }
}
