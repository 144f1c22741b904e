//! The planner seam: one [`Planner`] trait, the [`Plan`] it returns (status, path, stats), and
//! the small pieces the planners share (uniform sampling, the budget clock, a kd-tree of nodes).

use std::time::Instant;

use kiddo::{KdTree, SquaredEuclidean};
use nalgebra::Vector3;
use quadnav_core::{Aabb, Path};
use rand::distributions::{Distribution, Uniform};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::PlanError;
pub use crate::error::PlanStatus;
use crate::nn::NodeIndex;
use crate::problem::{Budget, PlanProblem};
use crate::validity::Validity;

/// What a planning attempt cost.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlanStats {
    /// Iterations (samples, or node expansions for A*).
    pub iterations: u64,
    /// Nodes in the tree, roadmap or closed set.
    pub nodes: u64,
    /// Validity checks made by this attempt.
    pub validity_checks: u64,
    /// Wall time, s.
    pub time_s: f64,
}

/// A planner's answer. On failure `path` is empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// How it ended.
    pub status: PlanStatus,
    /// The raw path, start to goal (empty unless solved), m.
    pub path: Path,
    /// Cost.
    pub stats: PlanStats,
    /// The search's tree or roadmap as edges (m), for drawing: at most [`MAX_TREE_EDGES`] of
    /// them (the first ones grown); A\* gives the parent links of its closed set.
    pub tree: Vec<[[f64; 3]; 2]>,
}

/// Most edges kept in [`Plan::tree`] (a drawing, not a record of the search).
pub const MAX_TREE_EDGES: usize = 20_000;

impl Plan {
    /// The same plan with `tree` as its edges (capped at [`MAX_TREE_EDGES`]).
    pub(crate) fn with_tree(mut self, tree: impl IntoIterator<Item = [[f64; 3]; 2]>) -> Self {
        self.tree = tree.into_iter().take(MAX_TREE_EDGES).collect();
        self
    }
}

/// A global planner. Implementations check the problem first ([`PlanProblem::check`]) and end
/// within the budget; every random choice comes from `rng`.
pub trait Planner {
    /// Short name as in the configuration (`rrt`, `rrt_connect`, `rrt_star`, `prm`, `astar`).
    fn name(&self) -> &'static str;
    /// Plans `problem` against `validity`. Errors only for bad input; running out of budget is a
    /// [`Plan`] with a failure status.
    fn plan(
        &self,
        problem: &PlanProblem,
        validity: &dyn Validity,
        rng: &mut ChaCha8Rng,
    ) -> Result<Plan, PlanError>;
}

/// Iterations between two looks at the clock.
const CLOCK_EVERY: u64 = 64;

/// Budget bookkeeping for one attempt.
pub(crate) struct Clock {
    start: Instant,
    budget: Budget,
    checks0: u64,
}

impl Clock {
    pub(crate) fn start(budget: Budget, validity: &dyn Validity) -> Self {
        Self {
            start: Instant::now(),
            budget,
            checks0: validity.checks(),
        }
    }

    /// The failure status when iteration `it` is over budget, else `None`.
    pub(crate) fn over(&self, it: u64) -> Option<PlanStatus> {
        if it >= self.budget.max_iterations {
            Some(PlanStatus::IterationLimit)
        } else if it % CLOCK_EVERY == 0 && self.elapsed() > self.budget.time_limit {
            Some(PlanStatus::Timeout)
        } else {
            None
        }
    }

    /// True once the wall-time budget is spent (the outer guard of long phases: grid building,
    /// roadmap edges).
    pub(crate) fn timed_out(&self) -> bool {
        self.elapsed() > self.budget.time_limit
    }

    /// Iterations left in the budget after `it`.
    pub(crate) fn remaining(&self, it: u64) -> u64 {
        self.budget.max_iterations.saturating_sub(it)
    }

    pub(crate) fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Wraps up an attempt.
    pub(crate) fn finish(
        &self,
        status: PlanStatus,
        path: Vec<Vector3<f64>>,
        iterations: u64,
        nodes: u64,
        validity: &dyn Validity,
    ) -> Plan {
        Plan {
            status,
            path: if status.is_solved() {
                Path::new(path)
            } else {
                Path::default()
            },
            stats: PlanStats {
                iterations,
                nodes,
                validity_checks: validity.checks() - self.checks0,
                time_s: self.elapsed(),
            },
            tree: Vec::new(),
        }
    }
}

/// Points drawn uniformly in a box. The same numbers as `rng.gen_range(min..=max)` on each axis
/// (rand's inclusive float range is `Uniform::new_inclusive(..).sample(..)`), with each axis's
/// scale worked out once per plan instead of once per draw.
pub(crate) struct BoxSampler([Uniform<f64>; 3]);

impl BoxSampler {
    /// For `bounds` already checked by [`PlanProblem::check`] (finite, min < max, finite extent).
    pub(crate) fn new(bounds: &Aabb) -> Self {
        Self([0, 1, 2].map(|i| Uniform::new_inclusive(bounds.min[i], bounds.max[i])))
    }

    /// A point drawn uniformly in the box.
    #[inline]
    pub(crate) fn sample(&self, rng: &mut ChaCha8Rng) -> Vector3<f64> {
        Vector3::new(
            self.0[0].sample(rng),
            self.0[1].sample(rng),
            self.0[2].sample(rng),
        )
    }
}

/// `from` moved toward `to` by at most `step` (m).
pub(crate) fn steer(from: &Vector3<f64>, to: &Vector3<f64>, step: f64) -> Vector3<f64> {
    let d = to - from;
    let n = d.norm();
    if n <= step {
        *to
    } else {
        from + d * (step / n)
    }
}

/// Marks a tree root.
pub(crate) const NO_PARENT: usize = usize::MAX;

/// Nodes a [`Tree`] holds before its first reallocation.
const TREE_CAPACITY: usize = 512;
/// Waypoints a path from the tree holds before its first reallocation.
const PATH_CAPACITY: usize = 128;

/// Spare trees kept per thread at most (two for RRT-Connect, and one more).
const SPARES: usize = 3;
/// Trees whose buffers take more than this are not kept as spares (their memory is given back),
/// bytes: a tree of a few thousand nodes.
const SPARE_MAX_BYTES: usize = 1 << 20;

/// The emptied buffers of a finished tree.
struct Spare {
    pos: Vec<Vector3<f64>>,
    parent: Vec<usize>,
    index: NodeIndex,
}

thread_local! {
    /// Emptied trees of this thread's finished plans: making a tree's buffers (and its index's
    /// first leaf) anew costs ≈ 0.2 µs, a twentieth of a small plan.
    static SPARE_TREES: std::cell::RefCell<Vec<Spare>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Drop for Tree {
    /// Keeps the buffers of a tree without radius queries for this thread's next plan.
    fn drop(&mut self) {
        let bytes = self.pos.capacity() * std::mem::size_of::<Vector3<f64>>()
            + self.parent.capacity() * std::mem::size_of::<usize>()
            + self.index.heap_bytes();
        if self.kd.is_some() || bytes > SPARE_MAX_BYTES {
            return;
        }
        // During the thread's exit the list may be gone: the buffers are then simply freed.
        let _ = SPARE_TREES.try_with(|s| {
            if let Ok(mut s) = s.try_borrow_mut() {
                if s.len() < SPARES {
                    let mut spare = Spare {
                        pos: std::mem::take(&mut self.pos),
                        parent: std::mem::take(&mut self.parent),
                        index: std::mem::replace(&mut self.index, NodeIndex::empty()),
                    };
                    spare.pos.clear();
                    spare.parent.clear();
                    spare.index.clear();
                    s.push(spare);
                }
            }
        });
    }
}

/// A tree of positions with parents, a nearest-node index ([`NodeIndex`]) and, for RRT\*'s
/// rewiring, a kiddo k-d tree for radius queries.
pub(crate) struct Tree {
    pub(crate) pos: Vec<Vector3<f64>>,
    pub(crate) parent: Vec<usize>,
    index: NodeIndex,
    kd: Option<KdTree<f64, 3>>,
}

impl Tree {
    /// A tree of `root` answering [`Tree::nearest`]: one this thread's last plans left behind
    /// when there is one (its buffers kept, emptied), else a new one.
    pub(crate) fn new(root: Vector3<f64>) -> Self {
        let spare = SPARE_TREES
            .try_with(|s| s.try_borrow_mut().ok().and_then(|mut s| s.pop()))
            .ok()
            .flatten();
        match spare {
            Some(Spare { pos, parent, index }) => {
                let mut t = Self {
                    pos,
                    parent,
                    index,
                    kd: None,
                };
                t.add(root, NO_PARENT);
                t
            }
            None => Self::build(root, false),
        }
    }

    /// A tree of `root` answering [`Tree::nearest`] and [`Tree::within`].
    pub(crate) fn with_radius_queries(root: Vector3<f64>) -> Self {
        Self::build(root, true)
    }

    fn build(root: Vector3<f64>, radius: bool) -> Self {
        // Room for the trees of the usual plan, so that growing one rarely reallocates.
        let mut t = Self {
            pos: Vec::with_capacity(TREE_CAPACITY),
            parent: Vec::with_capacity(TREE_CAPACITY),
            index: NodeIndex::with_capacity(TREE_CAPACITY),
            kd: radius.then(|| KdTree::with_capacity(TREE_CAPACITY)),
        };
        t.add(root, NO_PARENT);
        t
    }

    pub(crate) fn add(&mut self, p: Vector3<f64>, parent: usize) -> usize {
        let i = self.pos.len();
        if let Some(kd) = &mut self.kd {
            kd.add(&[p.x, p.y, p.z], i as u64);
        }
        self.pos.push(p);
        self.parent.push(parent);
        self.index.add(&self.pos, i as u32);
        i
    }

    /// The node nearest `p` (the lowest index among equally near ones).
    pub(crate) fn nearest(&mut self, p: &Vector3<f64>) -> usize {
        // A tree always holds its root.
        self.index.nearest(&self.pos, p).map_or(0, |i| i as usize)
    }

    /// Indices of the nodes within `radius` (m) of `p`, nearest first, at most `max` of them (a
    /// cap on the work per sample, however large the radius); empty for a tree made without
    /// radius queries.
    pub(crate) fn within(
        &self,
        p: &Vector3<f64>,
        radius: f64,
        max: std::num::NonZeroUsize,
    ) -> Vec<usize> {
        self.kd.as_ref().map_or_else(Vec::new, |kd| {
            kd.nearest_n_within::<SquaredEuclidean>(&[p.x, p.y, p.z], radius * radius, max, true)
                .into_iter()
                .map(|n| n.item as usize)
                .collect()
        })
    }

    /// Positions from the root to node `i`.
    pub(crate) fn path_to(&self, i: usize) -> Vec<Vector3<f64>> {
        // Room for the usual path (a walk to count the nodes first costs more than growing).
        let mut out = Vec::with_capacity(PATH_CAPACITY);
        out.extend(self.ancestry(i).map(|j| self.pos[j]));
        out.reverse();
        out
    }

    /// Node `i`, its parent, and so on up to the root.
    pub(crate) fn ancestry(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        std::iter::successors(Some(i), |&j| {
            let p = self.parent[j];
            (p != NO_PARENT).then_some(p)
        })
    }

    pub(crate) fn len(&self) -> usize {
        self.pos.len()
    }

    /// Each node's link to its parent, root excluded.
    pub(crate) fn edges(&self) -> impl Iterator<Item = [[f64; 3]; 2]> + '_ {
        self.parent
            .iter()
            .enumerate()
            .filter(|(_, &p)| p != NO_PARENT)
            .map(|(i, &p)| [self.pos[i].into(), self.pos[p].into()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_box_sampler_draws_what_gen_range_draws() {
        // Plans stay the same numbers as before the sampler kept its scales.
        let bounds = Aabb::new([-0.5, -1.25, 0.1], [12.0, 1.25, 2.9]);
        let sampler = BoxSampler::new(&bounds);
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(7), ChaCha8Rng::seed_from_u64(7));
        for _ in 0..10_000 {
            let p = sampler.sample(&mut a);
            let q = Vector3::from_fn(|i, _| b.gen_range(bounds.min[i]..=bounds.max[i]));
            assert_eq!(p, q);
            assert!(bounds.contains(&p));
        }
    }
}
