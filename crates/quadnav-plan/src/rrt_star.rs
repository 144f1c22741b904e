//! RRT* (Karaman & Frazzoli 2011): RRT that picks the cheapest valid parent among the nodes
//! within the rewiring radius r(n) = min(γ (ln n / n)^(1/d), η) and rewires those neighbours
//! through the new node when that is cheaper. Runs for its sample budget, and past it until the
//! first path to the goal is found (within the planner-wide iteration and time budget, as RRT
//! runs), and returns the cheapest path to the goal found.

use std::f64::consts::PI;

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::error::PlanError;
use crate::planner::{steer, BoxSampler, Clock, Plan, PlanStatus, Planner, Tree};
use crate::problem::PlanProblem;
use crate::validity::Validity;

/// Dimension of the planning space.
const DIM: f64 = 3.0;

/// RRT* parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrtStar {
    /// Steering step η, also the largest rewiring radius, m.
    pub step: f64,
    /// Probability of sampling the goal, in [0, 1].
    pub goal_bias: f64,
    /// Nodes this close to the goal may connect to it, m.
    pub goal_tolerance: f64,
    /// γ as a multiple of the Karaman–Frazzoli lower bound (> 1 for asymptotic optimality).
    pub gamma_scale: f64,
    /// Samples drawn before returning the best path (more while no path is found yet).
    pub iterations: u64,
}

impl RrtStar {
    /// γ for the volume `volume` (m³): gamma_scale · 2 (1 + 1/d)^(1/d) (μ / ζ_d)^(1/d), ζ_3 = 4π/3.
    pub fn gamma(&self, volume: f64) -> f64 {
        let zeta = 4.0 / 3.0 * PI;
        self.gamma_scale * 2.0 * (1.0 + 1.0 / DIM).powf(1.0 / DIM) * (volume / zeta).powf(1.0 / DIM)
    }

    /// Rewiring radius with `n` nodes in the tree, m.
    pub fn radius(&self, gamma: f64, n: usize) -> f64 {
        let n = n.max(2) as f64;
        (gamma * (n.ln() / n).powf(1.0 / DIM)).min(self.step)
    }
}

/// Most neighbours considered for the parent choice and the rewiring of one sample: beyond
/// k-nearest RRT*'s k = e(1 + 1/d)·ln n (≈ 40 at 10⁵ nodes), so the radius rule is unchanged in
/// practice but a huge `step` or `gamma_scale` cannot make the search quadratic.
const MAX_REWIRE_NEIGHBOURS: std::num::NonZeroUsize =
    std::num::NonZeroUsize::MIN.saturating_add(63);

/// Adds `delta` to the cost of every descendant of `root` (after `root`'s own cost changed).
fn propagate(children: &[Vec<usize>], cost: &mut [f64], root: usize, delta: f64) {
    let mut stack = children[root].clone();
    while let Some(k) = stack.pop() {
        cost[k] += delta;
        stack.extend_from_slice(&children[k]);
    }
}

impl Planner for RrtStar {
    fn name(&self) -> &'static str {
        "rrt_star"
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
        let size = Vector3::from(problem.bounds.max) - Vector3::from(problem.bounds.min);
        let gamma = self.gamma(size.x * size.y * size.z);
        let mut tree = Tree::with_radius_queries(problem.start);
        let mut cost = vec![0.0];
        let mut children: Vec<Vec<usize>> = vec![Vec::new()];
        // Nodes with a valid straight link to the goal.
        let mut goal_links: Vec<usize> = Vec::new();
        if validity.segment_valid(&problem.start, &goal)
            && (problem.start - goal).norm() <= self.goal_tolerance
        {
            goal_links.push(0);
        }
        let mut it = 0;
        let mut end_status = PlanStatus::IterationLimit;
        // The refinement budget, and past it on to the first path (within the planner-wide
        // `max_iterations`, which `clock` counts): RRT* finds a path wherever RRT would.
        while it < self.iterations || goal_links.is_empty() {
            if let Some(status) = clock.over(it) {
                end_status = status;
                break;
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
            let r = self.radius(gamma, tree.len() + 1);
            let neighbours = tree.within(&new, r, MAX_REWIRE_NEIGHBOURS);
            // Cheapest valid parent (the nearest node is valid already).
            let mut parent = near;
            let mut best = cost[near] + (new - tree.pos[near]).norm();
            for &j in &neighbours {
                let c = cost[j] + (new - tree.pos[j]).norm();
                if j != near && c < best && validity.segment_valid(&tree.pos[j], &new) {
                    parent = j;
                    best = c;
                }
            }
            let i = tree.add(new, parent);
            cost.push(best);
            children.push(Vec::new());
            children[parent].push(i);
            for &j in &neighbours {
                let c = best + (new - tree.pos[j]).norm();
                if j != parent && c < cost[j] && validity.segment_valid(&new, &tree.pos[j]) {
                    let old = tree.parent[j];
                    children[old].retain(|&k| k != j);
                    children[i].push(j);
                    tree.parent[j] = i;
                    let delta = c - cost[j];
                    cost[j] = c;
                    propagate(&children, &mut cost, j, delta);
                }
            }
            if (new - goal).norm() <= self.goal_tolerance && validity.segment_valid(&new, &goal) {
                goal_links.push(i);
            }
        }
        let best = goal_links
            .iter()
            .map(|&i| (cost[i] + (tree.pos[i] - goal).norm(), i))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        Ok(match best {
            Some((_, i)) => {
                let mut path = tree.path_to(i);
                if tree.pos[i] != goal {
                    path.push(goal);
                }
                clock.finish(PlanStatus::Exact, path, it, tree.len() as u64, validity)
            }
            None => clock.finish(end_status, Vec::new(), it, tree.len() as u64, validity),
        }
        .with_tree(tree.edges()))
    }
}
