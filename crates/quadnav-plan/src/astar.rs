//! A* search (Hart, Nilsson & Raphael 1968) with the Euclidean heuristic: on the 26-connected
//! occupancy grid ([`GridAstar`]) and, generically, on any graph (used by PRM).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

use crate::error::PlanError;
use crate::grid::OccupancyGrid;
use crate::planner::{Clock, Plan, PlanStatus, Planner};
use crate::problem::PlanProblem;
use crate::validity::Validity;

/// Cells around the start or goal searched for a free, visible cell to join the grid.
const ATTACH_RINGS: usize = 3;

/// Result of a graph search.
pub(crate) enum Search {
    /// Node sequence from source to target.
    Found(Vec<usize>),
    /// Stopped with this status.
    Failed(PlanStatus),
}

/// A* from `source` to `target` over `n` nodes; `neighbours(i, out)` lists (j, edge length),
/// `pos(i)` gives positions for the heuristic. Expansions count against the clock's budget.
pub(crate) fn astar(
    n: usize,
    source: usize,
    target: usize,
    mut neighbours: impl FnMut(usize, &mut Vec<(usize, f64)>),
    pos: impl Fn(usize) -> Vector3<f64>,
    clock: &Clock,
    expansions: &mut u64,
) -> Search {
    let goal = pos(target);
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    // Costs are ≥ 0, so their IEEE bits order like the values; ties break on the index.
    let mut open = BinaryHeap::new();
    g[source] = 0.0;
    open.push(Reverse(((pos(source) - goal).norm().to_bits(), source)));
    let mut buf = Vec::new();
    while let Some(Reverse((_, i))) = open.pop() {
        if closed[i] {
            continue;
        }
        if i == target {
            let mut path = vec![i];
            let mut k = i;
            while parent[k] != usize::MAX {
                k = parent[k];
                path.push(k);
            }
            path.reverse();
            return Search::Found(path);
        }
        if let Some(status) = clock.over(*expansions) {
            return Search::Failed(status);
        }
        *expansions += 1;
        closed[i] = true;
        neighbours(i, &mut buf);
        for &(j, len) in &buf {
            let cand = g[i] + len;
            if !closed[j] && cand < g[j] {
                g[j] = cand;
                parent[j] = i;
                open.push(Reverse(((cand + (pos(j) - goal).norm()).to_bits(), j)));
            }
        }
    }
    Search::Failed(PlanStatus::Exhausted)
}

/// Drops waypoints where the direction does not change (grid paths run in long straight runs).
pub(crate) fn drop_collinear(points: Vec<Vector3<f64>>) -> Vec<Vector3<f64>> {
    const COLLINEAR_TOL: f64 = 1e-9;
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(points.len());
    for p in points {
        if out.len() >= 2 {
            let a = out[out.len() - 2];
            let b = out[out.len() - 1];
            if (b - a).normalize().cross(&(p - b).normalize()).norm() < COLLINEAR_TOL
                && (b - a).dot(&(p - b)) > 0.0
            {
                out.pop();
            }
        }
        out.push(p);
    }
    out
}

/// A* on the 26-connected occupancy grid of SPEC §6. Start and goal join the grid through the
/// nearest visible free cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridAstar {
    /// Cell edge, m.
    pub resolution: f64,
}

impl Planner for GridAstar {
    fn name(&self) -> &'static str {
        "astar"
    }

    fn plan(
        &self,
        problem: &PlanProblem,
        validity: &dyn Validity,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Plan, PlanError> {
        problem.check(validity)?;
        let clock = Clock::start(problem.budget, validity);
        let Some(grid) =
            OccupancyGrid::build_until(&problem.bounds, self.resolution, validity, &|| {
                clock.timed_out()
            })?
        else {
            return Ok(clock.finish(PlanStatus::Timeout, Vec::new(), 0, 0, validity));
        };
        let (Some(s), Some(t)) = (
            grid.attach(&problem.start, ATTACH_RINGS, validity),
            grid.attach(&problem.goal, ATTACH_RINGS, validity),
        ) else {
            return Ok(clock.finish(PlanStatus::Exhausted, Vec::new(), 0, 0, validity));
        };
        let mut expansions = 0;
        let search = astar(
            grid.len(),
            s,
            t,
            |i, out| {
                grid.neighbours(i, out);
                out.retain(|&(j, _)| !grid.is_occupied(j));
            },
            |i| grid.center(i),
            &clock,
            &mut expansions,
        );
        Ok(match search {
            Search::Found(cells) => {
                let mut pts = vec![problem.start];
                pts.extend(cells.iter().map(|&c| grid.center(c)));
                pts.push(problem.goal);
                clock.finish(
                    PlanStatus::Exact,
                    drop_collinear(pts),
                    expansions,
                    expansions,
                    validity,
                )
            }
            Search::Failed(status) => {
                clock.finish(status, Vec::new(), expansions, expansions, validity)
            }
        })
    }
}
