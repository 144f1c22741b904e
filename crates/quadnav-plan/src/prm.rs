//! PRM + A* as the paper builds it (SPEC §6): the occupancy grid from the inflated boxes, nodes
//! sampled uniformly in its free cells, edges between nodes closer than δ_PRM whose straight
//! segment is valid (exact check), then A* with the Euclidean heuristic from start to goal.

use kiddo::{KdTree, SquaredEuclidean};
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

use crate::astar::{astar, Search};
use crate::error::PlanError;
use crate::grid::OccupancyGrid;
use crate::planner::{sample_uniform, Clock, Plan, PlanStatus, Planner};
use crate::problem::PlanProblem;
use crate::validity::Validity;

/// Most neighbours each roadmap node tries to join (the nearest within δ_PRM).
const MAX_NEIGHBOURS: std::num::NonZeroUsize = std::num::NonZeroUsize::MIN.saturating_add(31);

/// PRM parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prm {
    /// Roadmap nodes sampled in free space (start and goal come on top).
    pub nodes: usize,
    /// δ_PRM, m.
    pub connect_radius: f64,
    /// Occupancy grid cell edge, m.
    pub resolution: f64,
}

impl Planner for Prm {
    fn name(&self) -> &'static str {
        "prm"
    }

    fn plan(
        &self,
        problem: &PlanProblem,
        validity: &dyn Validity,
        rng: &mut ChaCha8Rng,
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
        let mut pts = vec![problem.start, problem.goal];
        let mut it = 0;
        while pts.len() < self.nodes + 2 {
            if let Some(status) = clock.over(it) {
                return Ok(clock.finish(status, Vec::new(), it, pts.len() as u64, validity));
            }
            it += 1;
            let p = sample_uniform(&problem.bounds, rng);
            if grid.is_free_at(&p) || (grid.may_be_free_at(&p) && validity.point_valid(&p)) {
                pts.push(p);
            }
        }
        // Identical samples (possible in a degenerate region) would be one node twice, and more
        // than a leaf's worth of them would overflow the kd-tree: keep the first of each.
        let mut seen = std::collections::HashSet::with_capacity(pts.len());
        pts.retain(|p| seen.insert([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]));
        let mut kd: KdTree<f64, 3> = KdTree::with_capacity(pts.len());
        for (i, p) in pts.iter().enumerate() {
            kd.add(&[p.x, p.y, p.z], i as u64);
        }
        let r2 = self.connect_radius * self.connect_radius;
        let mut adj: Vec<Vec<(usize, f64)>> = vec![Vec::new(); pts.len()];
        // Every edge test counts against the iteration budget, and no node tests more than its
        // nearest `MAX_NEIGHBOURS` within δ_PRM, so a large radius cannot make the roadmap quadratic.
        for i in 0..pts.len() {
            if let Some(status) = clock.over(it) {
                return Ok(clock.finish(status, Vec::new(), it, pts.len() as u64, validity));
            }
            let p = pts[i];
            for nb in
                kd.nearest_n_within::<SquaredEuclidean>(&[p.x, p.y, p.z], r2, MAX_NEIGHBOURS, true)
            {
                let j = nb.item as usize;
                if j <= i {
                    continue;
                }
                it += 1;
                if validity.segment_valid(&p, &pts[j]) {
                    let d = nb.distance.sqrt();
                    adj[i].push((j, d));
                    adj[j].push((i, d));
                }
            }
        }
        // Sampling iterations and A* expansions share the iteration budget.
        let mut expansions = it;
        let search = astar(
            pts.len(),
            0,
            1,
            |i, out| {
                out.clear();
                out.extend_from_slice(&adj[i]);
            },
            |i| pts[i],
            &clock,
            &mut expansions,
        );
        let nodes = pts.len() as u64;
        Ok(match search {
            Search::Found(ids) => {
                let path: Vec<Vector3<f64>> = ids.iter().map(|&i| pts[i]).collect();
                clock.finish(PlanStatus::Exact, path, expansions, nodes, validity)
            }
            Search::Failed(status) => clock.finish(status, Vec::new(), expansions, nodes, validity),
        })
    }
}
