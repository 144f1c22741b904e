//! PRM + A* (SPEC §6): nodes sampled in free space (each sample checked exactly; the paper
//! filters them through its occupancy grid, which a cheap exact check makes unnecessary), edges
//! between nodes closer than δ_PRM whose straight segment is valid (exact check), then A* with the
//! Euclidean heuristic from start to goal. Beyond the paper, as OMPL's PRM grows its roadmap until
//! it joins start and goal: the first roadmap has `nodes` nodes, and one that does not join them is
//! grown (twice the nodes) and searched again, within the iteration budget; a share of the nodes
//! comes from the bridge test (narrow passages); each node joins at most its 32 nearest neighbours.

use kiddo::{KdTree, SquaredEuclidean};
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::astar::{astar, Search};
use crate::error::PlanError;
use crate::planner::{sample_uniform, Clock, Plan, PlanStatus, Planner};
use crate::problem::PlanProblem;
use crate::validity::Validity;

/// Most neighbours each roadmap node tries to join (the nearest within δ_PRM).
const MAX_NEIGHBOURS: std::num::NonZeroUsize = std::num::NonZeroUsize::MIN.saturating_add(31);
/// Nodes asked of the kd-tree to find `MAX_NEIGHBOURS` earlier ones.
const QUERY_NEIGHBOURS: std::num::NonZeroUsize = std::num::NonZeroUsize::MIN.saturating_add(64);

/// Standard deviation of the bridge test's second point, m (at most half of δ_PRM).
const BRIDGE_SIGMA: f64 = 0.5;

/// A position's bits, to find identical samples.
fn bits(p: &Vector3<f64>) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// A standard normal 3-vector (Box–Muller on the planner's own generator).
fn gaussian3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| {
        let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = rng.gen();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    })
}

/// PRM parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prm {
    /// Roadmap nodes sampled in free space (start and goal come on top).
    pub nodes: usize,
    /// δ_PRM, m.
    pub connect_radius: f64,
    /// Share of samples drawn by the bridge test (narrow passages), in [0, 1].
    pub bridge_fraction: f64,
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
        // Samples are checked exactly (the BVH makes a point check cheap), so no occupancy grid
        // has to be built first.
        let free = |p: &Vector3<f64>| validity.point_valid(p);
        let mut pts = vec![problem.start, problem.goal];
        let mut seen = std::collections::HashSet::new();
        for p in &pts {
            seen.insert(bits(p));
        }
        let mut kd: KdTree<f64, 3> = KdTree::new();
        for (i, p) in pts.iter().enumerate() {
            kd.add(&[p.x, p.y, p.z], i as u64);
        }
        let mut adj: Vec<Vec<(usize, f64)>> = vec![Vec::new(); pts.len()];
        let r2 = self.connect_radius * self.connect_radius;
        let sigma = (0.5 * self.connect_radius).min(BRIDGE_SIGMA);
        let mut connected = 0;
        let mut target = self.nodes + 2;
        let mut it = 0;
        // Rounds: sample up to `target` nodes, join the new ones, search; a roadmap that does not
        // yet join start and goal gets twice the nodes (the iteration budget bounds the rounds).
        loop {
            while pts.len() < target {
                if let Some(status) = clock.over(it) {
                    return Ok(clock.finish(status, Vec::new(), it, pts.len() as u64, validity));
                }
                it += 1;
                let p = sample_uniform(&problem.bounds, rng);
                let node = if rng.gen::<f64>() < self.bridge_fraction {
                    // Bridge test (Hsu et al. 2003): two invalid points close together whose
                    // midpoint is valid lie across a narrow passage.
                    if free(&p) {
                        None
                    } else {
                        let q = p + gaussian3(rng) * sigma;
                        let mid = 0.5 * (p + q);
                        (!free(&q) && problem.bounds.contains(&mid) && free(&mid)).then_some(mid)
                    }
                } else {
                    free(&p).then_some(p)
                };
                // Identical samples would be one node twice (and overflow a kd-tree leaf).
                if let Some(n) = node.filter(|n| seen.insert(bits(n))) {
                    kd.add(&[n.x, n.y, n.z], pts.len() as u64);
                    pts.push(n);
                    adj.push(Vec::new());
                }
            }
            // Join each new node to its nearest (at most `MAX_NEIGHBOURS`) nodes within δ_PRM;
            // every edge test counts against the iteration budget.
            for i in connected..pts.len() {
                if let Some(status) = clock.over(it) {
                    return Ok(clock.finish(status, Vec::new(), it, pts.len() as u64, validity));
                }
                let p = pts[i];
                // Its nearest earlier nodes (each pair is tried once, from its later node); the
                // query asks for enough to find `MAX_NEIGHBOURS` of them besides itself and the
                // later ones.
                let earlier = kd
                    .nearest_n_within::<SquaredEuclidean>(
                        &[p.x, p.y, p.z],
                        r2,
                        QUERY_NEIGHBOURS,
                        true,
                    )
                    .into_iter()
                    .filter(|nb| (nb.item as usize) < i)
                    .take(MAX_NEIGHBOURS.get());
                for nb in earlier {
                    let j = nb.item as usize;
                    it += 1;
                    if validity.segment_valid(&p, &pts[j]) {
                        let d = nb.distance.sqrt();
                        adj[i].push((j, d));
                        adj[j].push((i, d));
                    }
                }
            }
            connected = pts.len();
            // Sampling, edge tests and A* expansions share the iteration budget.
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
            match search {
                Search::Found { path: ids, .. } => {
                    let path: Vec<Vector3<f64>> = ids.iter().map(|&i| pts[i]).collect();
                    // Each roadmap edge once, from its later node.
                    let edges = adj.iter().enumerate().flat_map(|(i, links)| {
                        let pts = &pts;
                        links
                            .iter()
                            .filter(move |&&(j, _)| j < i)
                            .map(move |&(j, _)| [pts[i].into(), pts[j].into()])
                    });
                    return Ok(clock
                        .finish(PlanStatus::Exact, path, expansions, nodes, validity)
                        .with_tree(edges));
                }
                Search::Failed(PlanStatus::Exhausted) => {
                    it = expansions;
                    target = target
                        .saturating_mul(2)
                        .min(crate::config::MAX_PRM_NODES * 8);
                    if pts.len() >= target {
                        return Ok(clock.finish(
                            PlanStatus::Exhausted,
                            Vec::new(),
                            it,
                            nodes,
                            validity,
                        ));
                    }
                }
                Search::Failed(status) => {
                    return Ok(clock.finish(status, Vec::new(), expansions, nodes, validity))
                }
            }
        }
    }
}
