//! RRT-Connect (Kuffner & LaValle 2000): two trees, from the start and from the goal; each
//! iteration extends one tree toward a uniform sample by one step δ, then greedily grows the
//! other tree toward the new node until it connects or is blocked; the trees swap roles.

use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

use crate::error::PlanError;
use crate::planner::{steer, BoxSampler, Clock, Plan, PlanStatus, Planner, Tree};
use crate::problem::PlanProblem;
use crate::validity::Validity;

/// RRT-Connect parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrtConnect {
    /// Extension step δ, m.
    pub step: f64,
}

/// Greedy connect: steps `tree` from its node nearest `target` toward `target`, adding at most
/// `max_steps` nodes (each counts against the iteration budget). Returns the last node added,
/// whether it reached `target`, and the nodes added.
fn connect(
    tree: &mut Tree,
    target: &Vector3<f64>,
    step: f64,
    validity: &dyn Validity,
    max_steps: u64,
) -> (Option<usize>, bool, u64) {
    let mut cur = tree.nearest(target);
    if tree.pos[cur] == *target {
        return (Some(cur), true, 0);
    }
    let mut last = None;
    let mut added = 0;
    while added < max_steps {
        let new = steer(&tree.pos[cur], target, step);
        // A step too small to move in floating point makes no progress: stop, never loop.
        if new == tree.pos[cur] || !validity.segment_valid(&tree.pos[cur], &new) {
            return (last, false, added);
        }
        cur = tree.add(new, cur);
        added += 1;
        last = Some(cur);
        if new == *target {
            return (last, true, added);
        }
    }
    (last, false, added)
}

/// The path from `a`'s root to its node `ia` and on from `b`'s node `ib` (the same point) to
/// `b`'s root: each tree's parent chain walked once.
fn joined(a: &Tree, ia: usize, b: &Tree, ib: usize) -> Vec<Vector3<f64>> {
    let mut path = a.path_to(ia);
    // The meeting point is in both trees: `b`'s half starts at its parent.
    path.extend(b.ancestry(ib).skip(1).map(|j| b.pos[j]));
    path
}

impl Planner for RrtConnect {
    fn name(&self) -> &'static str {
        "rrt_connect"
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
        let [mut start_tree, mut goal_tree] = [Tree::new(problem.start), Tree::new(problem.goal)];
        // The trees swap roles each iteration: `a` extends, `b` connects. The roles move, not the
        // trees (a `Tree` is a few hundred bytes).
        let mut a_is_start = true;
        let mut it = 0;
        loop {
            let (a, b) = if a_is_start {
                (&mut start_tree, &mut goal_tree)
            } else {
                (&mut goal_tree, &mut start_tree)
            };
            let nodes = (a.len() + b.len()) as u64;
            if let Some(status) = clock.over(it) {
                return Ok(clock
                    .finish(status, Vec::new(), it, nodes, validity)
                    .with_tree(a.edges().chain(b.edges())));
            }
            it += 1;
            let sample = sampler.sample(rng);
            let near = a.nearest(&sample);
            let new = steer(&a.pos[near], &sample, self.step);
            if new != a.pos[near] && validity.segment_valid(&a.pos[near], &new) {
                let ia = a.add(new, near);
                let (ib, reached, added) =
                    connect(b, &new, self.step, validity, clock.remaining(it));
                it += added;
                if let (Some(ib), true) = (ib, reached) {
                    let mut path = joined(a, ia, b, ib);
                    if !a_is_start {
                        path.reverse();
                    }
                    let nodes = (a.len() + b.len()) as u64;
                    return Ok(clock
                        .finish(PlanStatus::Exact, path, it, nodes, validity)
                        .with_tree(a.edges().chain(b.edges())));
                }
            }
            a_is_start = !a_is_start;
        }
    }
}
