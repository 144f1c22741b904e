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

/// Times grid A* halves its resolution and searches again when the grid holds no path.
const REFINEMENTS: usize = 2;
/// Cells around the start or goal searched for a free, visible cell to join the grid.
const ATTACH_RINGS: usize = 3;

/// Result of a graph search.
pub(crate) enum Search {
    /// Node sequence from source to target.
    Found {
        /// Node ids, source to target.
        path: Vec<usize>,
        /// Each node's parent in the search (`usize::MAX`: none), for drawing what was explored.
        parent: Vec<usize>,
    },
    /// Stopped with this status.
    Failed(PlanStatus),
}

impl Search {
    /// The path from the search's root (the node without a parent) to `target` through
    /// `parent` links.
    pub(crate) fn found(parent: Vec<usize>, target: usize) -> Self {
        let mut path = vec![target];
        let mut k = target;
        while parent[k] != usize::MAX {
            k = parent[k];
            path.push(k);
        }
        path.reverse();
        Search::Found { path, parent }
    }
}

/// A* from `source` to `target` over `n` nodes; `neighbours(i, out)` lists (j, edge length),
/// `edge_ok(i, j)` says whether that edge may be used (asked only of an edge that would lower
/// j's cost, so closed and no-better neighbours cost no check), `pos(i)` gives positions for the
/// heuristic. Expansions count against the clock's budget.
#[allow(clippy::too_many_arguments)]
pub(crate) fn astar(
    n: usize,
    source: usize,
    target: usize,
    mut neighbours: impl FnMut(usize, &mut Vec<(usize, f64)>),
    mut edge_ok: impl FnMut(usize, usize) -> bool,
    pos: impl Fn(usize) -> Vector3<f64>,
    clock: &Clock,
    expansions: &mut u64,
) -> Search {
    let goal = pos(target);
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    // Costs are ≥ 0, so their IEEE bits order like the values. Among equal f the deepest node
    // (largest g) goes first, which keeps A* from fanning out over equal-cost grid paths; then the
    // index.
    let mut open = BinaryHeap::new();
    g[source] = 0.0;
    open.push(Reverse((
        (pos(source) - goal).norm().to_bits(),
        u64::MAX,
        source,
    )));
    let mut buf = Vec::new();
    while let Some(Reverse((_, _, i))) = open.pop() {
        if closed[i] {
            continue;
        }
        if i == target {
            return Search::found(parent, target);
        }
        if let Some(status) = clock.over(*expansions) {
            return Search::Failed(status);
        }
        *expansions += 1;
        closed[i] = true;
        neighbours(i, &mut buf);
        for &(j, len) in &buf {
            let cand = g[i] + len;
            if !closed[j] && cand < g[j] && edge_ok(i, j) {
                g[j] = cand;
                parent[j] = i;
                open.push(Reverse((
                    (cand + (pos(j) - goal).norm()).to_bits(),
                    u64::MAX - cand.to_bits(),
                    j,
                )));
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
        let mut expansions = 0;
        let mut resolution = self.resolution;
        let mut last = PlanStatus::Exhausted;
        // A passage narrower than a cell can hide every cell centre: when the grid holds no path,
        // search again on a grid twice as fine (at most `REFINEMENTS` times, within the cell cap
        // and the shared budget).
        for level in 0..=REFINEMENTS {
            if level > 0 {
                resolution *= 0.5;
                let cells: f64 = (0..3)
                    .map(|k| {
                        ((problem.bounds.max[k] - problem.bounds.min[k]) / resolution)
                            .floor()
                            .max(1.0)
                    })
                    .product();
                if cells > crate::grid::MAX_CELLS as f64 {
                    break;
                }
            }
            let built = OccupancyGrid::build_until(&problem.bounds, resolution, validity, &|| {
                clock.timed_out()
            });
            let built = match built {
                // A refined grid over the work caps: the search ends as it stood (no path), it is
                // not the user's resolution that is wrong.
                Err(PlanError::Config(_)) if level > 0 => break,
                other => other?,
            };
            let Some(grid) = built else {
                return Ok(clock.finish(
                    PlanStatus::Timeout,
                    Vec::new(),
                    expansions,
                    expansions,
                    validity,
                ));
            };
            let (Some(s), Some(t)) = (
                grid.attach(&problem.start, ATTACH_RINGS, validity),
                grid.attach(&problem.goal, ATTACH_RINGS, validity),
            ) else {
                last = PlanStatus::Exhausted;
                continue;
            };
            let search = astar(
                grid.len(),
                s,
                t,
                |i, out| grid.neighbours(i, out),
                |i, j| !grid.is_blocked(j) && grid.edge_valid(i, j, validity),
                |i| grid.center(i),
                &clock,
                &mut expansions,
            );
            match search {
                Search::Found {
                    path: cells,
                    parent,
                } => {
                    let mut pts = vec![problem.start];
                    pts.extend(cells.iter().map(|&c| grid.center(c)));
                    pts.push(problem.goal);
                    let explored = parent
                        .iter()
                        .enumerate()
                        .filter(|(_, &p)| p != usize::MAX)
                        .map(|(i, &p)| [grid.center(i).into(), grid.center(p).into()]);
                    return Ok(clock
                        .finish(
                            PlanStatus::Exact,
                            drop_collinear(pts),
                            expansions,
                            expansions,
                            validity,
                        )
                        .with_tree(explored));
                }
                Search::Failed(PlanStatus::Exhausted) => last = PlanStatus::Exhausted,
                Search::Failed(status) => {
                    return Ok(clock.finish(status, Vec::new(), expansions, expansions, validity))
                }
            }
        }
        Ok(clock.finish(last, Vec::new(), expansions, expansions, validity))
    }
}
