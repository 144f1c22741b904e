//! RRT exactly as SPEC §6 (LaValle 1998): sample uniformly in the bounds (with goal bias),
//! extend the nearest node toward the sample by δ_RRT, accept the node if it and its edge are
//! valid, stop at the first node within the goal tolerance, return the tree path.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::error::PlanError;
use crate::planner::{steer, BoxSampler, Clock, Plan, PlanStatus, Planner, Tree};
use crate::problem::PlanProblem;
use crate::validity::Validity;

/// RRT parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rrt {
    /// Extension step δ_RRT, m.
    pub step: f64,
    /// Probability of sampling the goal instead of a uniform point, in [0, 1].
    pub goal_bias: f64,
    /// A node this close to the goal ends the search, m.
    pub goal_tolerance: f64,
}

impl Planner for Rrt {
    fn name(&self) -> &'static str {
        "rrt"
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
        let goal = problem.goal;
        let mut tree = Tree::new(problem.start);
        // The start within the tolerance ends the search only when it sees the goal: a path of
        // the start alone is no path.
        if (problem.start - goal).norm() <= self.goal_tolerance
            && validity.segment_valid(&problem.start, &goal)
        {
            return Ok(finish_at(&clock, &tree, 0, problem, validity, 0));
        }
        let mut it = 0;
        loop {
            if let Some(status) = clock.over(it) {
                return Ok(clock
                    .finish(status, Vec::new(), it, tree.len() as u64, validity)
                    .with_tree(tree.edges()));
            }
            it += 1;
            let sample = if rng.gen::<f64>() < self.goal_bias {
                goal
            } else {
                sampler.sample(rng)
            };
            let near = tree.nearest(&sample);
            let new = steer(&tree.pos[near], &sample, self.step);
            if new == tree.pos[near] || !validity.segment_valid(&tree.pos[near], &new) {
                continue;
            }
            let i = tree.add(new, near);
            if (new - goal).norm() <= self.goal_tolerance {
                return Ok(finish_at(&clock, &tree, i, problem, validity, it));
            }
        }
    }
}

/// The tree path to node `i` (within the goal tolerance), closed to the exact goal when that last
/// link is valid ([`PlanStatus::Exact`]), else left at node `i` ([`PlanStatus::Approximate`]).
pub(crate) fn finish_at(
    clock: &Clock,
    tree: &Tree,
    i: usize,
    problem: &PlanProblem,
    validity: &dyn Validity,
    it: u64,
) -> Plan {
    let mut path = tree.path_to(i);
    let status = if tree.pos[i] == problem.goal {
        PlanStatus::Exact
    } else if validity.segment_valid(&tree.pos[i], &problem.goal) {
        path.push(problem.goal);
        PlanStatus::Exact
    } else {
        PlanStatus::Approximate
    };
    clock
        .finish(status, path, it, tree.len() as u64, validity)
        .with_tree(tree.edges())
}
