//! The 3-D occupancy grid of SPEC §6, built from the inflated boxes over the planning bounds.
//! A cell is occupied when its closed box touches an inflated obstacle, so a free cell's centre is
//! valid and the straight segment between the centres of two 26-adjacent free cells is valid too
//! (it stays inside the union of the two closed cells).

use nalgebra::Vector3;
use quadnav_core::Aabb;

use crate::error::PlanError;
use crate::validity::Validity;

/// Largest number of cells a grid may have (keeps memory bounded for bad resolutions).
pub const MAX_CELLS: usize = 50_000_000;

/// A regular grid of cubic cells over the planning bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    origin: Vector3<f64>,
    resolution: f64,
    dims: [usize; 3],
    occupied: Vec<bool>,
}

impl OccupancyGrid {
    /// Cells of edge `resolution` (m) from `bounds.min`, as many as fit inside `bounds` (at least
    /// one per axis), each marked occupied when `!validity.region_free(cell)`.
    pub fn build(
        bounds: &Aabb,
        resolution: f64,
        validity: &dyn Validity,
    ) -> Result<Self, PlanError> {
        crate::error::positive("planner.grid.resolution", resolution)?;
        let dims = [0, 1, 2]
            .map(|i| (((bounds.max[i] - bounds.min[i]) / resolution).floor() as usize).max(1));
        let cells = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .filter(|&c| c <= MAX_CELLS);
        let Some(cells) = cells else {
            return Err(PlanError::config(
                "planner.grid.resolution",
                format!("gives {dims:?} cells, more than {MAX_CELLS}; use a coarser resolution"),
            ));
        };
        let mut g = Self {
            origin: Vector3::from(bounds.min),
            resolution,
            dims,
            occupied: vec![false; cells],
        };
        for idx in 0..cells {
            let c = g.coords(idx);
            let lo = g.origin + Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64) * resolution;
            let hi = lo + Vector3::repeat(resolution);
            g.occupied[idx] = !validity.region_free(&Aabb::new(lo.into(), hi.into()));
        }
        Ok(g)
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

    /// True when cell `idx` is occupied.
    pub fn is_occupied(&self, idx: usize) -> bool {
        self.occupied[idx]
    }

    /// True when `p` lies in a free cell (then `p` is valid).
    pub fn is_free_at(&self, p: &Vector3<f64>) -> bool {
        !self.occupied[self.index(self.cell_of(p))]
    }

    /// The up to 26 neighbours of cell `idx` with their step lengths, m.
    pub fn neighbours(&self, idx: usize, out: &mut Vec<(usize, f64)>) {
        out.clear();
        let c = self.coords(idx);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    if dx == 0 && dy == 0 && dz == 0 {
                        continue;
                    }
                    let n = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                    if (0..3).any(|i| n[i] < 0 || n[i] >= self.dims[i] as i64) {
                        continue;
                    }
                    let len = ((dx * dx + dy * dy + dz * dz) as f64).sqrt() * self.resolution;
                    out.push((self.index(n.map(|v| v as usize)), len));
                }
            }
        }
    }

    /// The free cell, within `rings` cells of `p`'s cell, whose centre is nearest `p` among those
    /// reachable from `p` by a valid segment: how a start or goal joins the grid.
    pub fn attach(&self, p: &Vector3<f64>, rings: usize, validity: &dyn Validity) -> Option<usize> {
        let c = self.cell_of(p);
        let mut best: Option<(f64, usize)> = None;
        let lo = |i: usize| c[i].saturating_sub(rings);
        let hi = |i: usize| (c[i] + rings).min(self.dims[i] - 1);
        for z in lo(2)..=hi(2) {
            for y in lo(1)..=hi(1) {
                for x in lo(0)..=hi(0) {
                    let idx = self.index([x, y, z]);
                    if self.occupied[idx] {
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
            if !g.is_occupied(idx) {
                assert!(v.point_valid(&g.center(idx)));
            }
        }
        // The cell [1.1, 1.2] touches the box's face at 1.13: occupied.
        assert!(g.is_occupied(g.index([11, 0, 0])));
        assert!(!g.is_occupied(g.index([12, 0, 0])));
    }
}
