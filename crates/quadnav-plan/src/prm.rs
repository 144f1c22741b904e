//! PRM + A* (SPEC §6): nodes sampled in free space (each sample checked exactly; the paper
//! filters them through its occupancy grid, which a cheap exact check makes unnecessary), edges
//! between nodes closer than δ_PRM whose straight segment is valid (exact check), then A* with the
//! Euclidean heuristic from start to goal. Beyond the paper, as OMPL's PRM grows its roadmap until
//! it joins start and goal: the first roadmap has `nodes` nodes, and one that does not join them is
//! grown (twice the nodes) and searched again, within the iteration budget; a share of the nodes
//! comes from the bridge test (narrow passages); each node joins at most its 32 nearest neighbours.
//!
//! Lazy (the default; Lazy PRM, Bohlin & Kavraki 2000, with the edges evaluated inside one A*
//! as in Lazy Weighted A*, Cohen et al. 2014): edges enter the roadmap unchecked; A* checks an
//! edge only when it pops the node that edge reaches; a blocked edge leaves that node open, queued
//! again through its other closed neighbours. The path is the shortest in the roadmap of valid edges — the
//! eager roadmap's answer — with checks on the edges the search reached through only.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use kiddo::{KdTree, SquaredEuclidean};
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::astar::{astar, Search};
use crate::error::PlanError;
use crate::planner::{BoxSampler, Clock, Plan, PlanStatus, Planner};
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
    /// Check edges only when a shortest path uses them (Lazy PRM) instead of all when joined.
    pub lazy: bool,
}

/// What is known of a roadmap edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Edge {
    Unchecked,
    Valid,
    Blocked,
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
        let sampler = BoxSampler::new(&problem.bounds);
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
        // Each node's links: (neighbour, length, edge index into `edges`).
        let mut adj: Vec<Vec<(usize, f64, usize)>> = vec![Vec::new(); pts.len()];
        let mut edges: Vec<Edge> = Vec::new();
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
                let p = sampler.sample(rng);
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
            // every join (and, eager, its edge test) counts against the iteration budget.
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
                    // Every join counts against the budget, checked or not (a huge roadmap must
                    // stop at the budget, lazy or eager), and the budget is read before each
                    // one: a node's joins do not run past it.
                    if let Some(status) = clock.over(it) {
                        return Ok(clock.finish(
                            status,
                            Vec::new(),
                            it,
                            pts.len() as u64,
                            validity,
                        ));
                    }
                    it += 1;
                    let state = if self.lazy {
                        Edge::Unchecked
                    } else {
                        if validity.segment_valid(&p, &pts[j]) {
                            Edge::Valid
                        } else {
                            continue;
                        }
                    };
                    let d = nb.distance.sqrt();
                    adj[i].push((j, d, edges.len()));
                    adj[j].push((i, d, edges.len()));
                    edges.push(state);
                }
            }
            connected = pts.len();
            // Sampling, edge tests and A* expansions share the iteration budget.
            let mut expansions = it;
            let search = if self.lazy {
                lazy_astar(&pts, &adj, &mut edges, validity, &clock, &mut expansions)
            } else {
                astar(
                    pts.len(),
                    0,
                    1,
                    |i, out| {
                        out.clear();
                        out.extend(adj[i].iter().map(|&(j, d, _)| (j, d)));
                    },
                    |_, _| true,
                    |i| pts[i],
                    &clock,
                    &mut expansions,
                )
            };
            let nodes = pts.len() as u64;
            match search {
                Search::Found { path: ids, .. } => {
                    let path: Vec<Vector3<f64>> = ids.iter().map(|&i| pts[i]).collect();
                    // Each roadmap edge checked valid once, from its later node (lazy edges never
                    // checked are left out: they may cross obstacles).
                    let roadmap = adj.iter().enumerate().flat_map(|(i, links)| {
                        let (pts, edges) = (&pts, &edges);
                        links
                            .iter()
                            .filter(move |&&(j, _, e)| j < i && edges[e] == Edge::Valid)
                            .map(move |&(j, _, _)| [pts[i].into(), pts[j].into()])
                    });
                    return Ok(clock
                        .finish(PlanStatus::Exact, path, expansions, nodes, validity)
                        .with_tree(roadmap));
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

/// A* from node 0 to node 1 over the roadmap `adj`, checking each unchecked edge when the node it
/// leads to is popped through it (see the module's notes). Pops and checks count against the
/// clock's budget through `expansions`.
fn lazy_astar(
    pts: &[Vector3<f64>],
    adj: &[Vec<(usize, f64, usize)>],
    edges: &mut [Edge],
    validity: &dyn Validity,
    clock: &Clock,
    expansions: &mut u64,
) -> Search {
    let (source, target) = (0, 1);
    let goal = pts[target];
    let n = pts.len();
    let h = |j: usize| (pts[j] - goal).norm();
    let mut g = vec![f64::INFINITY; n];
    let mut best = vec![f64::INFINITY; n];
    let mut queued = vec![false; edges.len()];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    // (f, deeper first, node, from, edge, g): costs are ≥ 0, so their bits order like them.
    type Entry = (u64, u64, usize, usize, usize, u64);
    let mut open: BinaryHeap<Reverse<Entry>> = BinaryHeap::new();
    let push = |open: &mut BinaryHeap<Reverse<Entry>>, j: usize, from: usize, e: usize, gj: f64| {
        open.push(Reverse((
            (gj + h(j)).to_bits(),
            u64::MAX - gj.to_bits(),
            j,
            from,
            e,
            gj.to_bits(),
        )));
    };
    push(&mut open, source, usize::MAX, usize::MAX, 0.0);
    best[source] = 0.0;
    while let Some(Reverse((_, _, j, from, e, gj))) = open.pop() {
        if closed[j] {
            continue;
        }
        if let Some(status) = clock.over(*expansions) {
            return Search::Failed(status);
        }
        *expansions += 1;
        if let Some(edge) = edges.get_mut(e) {
            if *edge == Edge::Unchecked {
                // From the later node to the earlier, as the eager roadmap tests it (the slab
                // test is exact but not bit-for-bit symmetric on a grazing edge).
                let (a, b) = (from.max(j), from.min(j));
                *edge = if validity.segment_valid(&pts[a], &pts[b]) {
                    Edge::Valid
                } else {
                    Edge::Blocked
                };
            }
            if *edge == Edge::Blocked {
                // `j` stays open; queue it through each closed neighbour not queued yet (those
                // plain A* skipped as no better than this entry).
                best[j] = f64::INFINITY;
                for &(i, d, e2) in &adj[j] {
                    if closed[i] && !queued[e2] && edges[e2] != Edge::Blocked {
                        queued[e2] = true;
                        best[j] = best[j].min(g[i] + d);
                        push(&mut open, j, i, e2, g[i] + d);
                    }
                }
                continue;
            }
        }
        closed[j] = true;
        g[j] = f64::from_bits(gj);
        parent[j] = from;
        if j == target {
            return Search::found(parent, target);
        }
        // An edge is queued at most once (toward its end that is still open): here when it
        // improves on the best entry of that end, as in plain A*, else when that entry's edge
        // turns out blocked (above).
        for &(k, d, e2) in &adj[j] {
            let cand = g[j] + d;
            if !closed[k] && edges[e2] != Edge::Blocked && cand < best[k] {
                best[k] = cand;
                queued[e2] = true;
                push(&mut open, k, j, e2, cand);
            }
        }
    }
    Search::Failed(PlanStatus::Exhausted)
}
