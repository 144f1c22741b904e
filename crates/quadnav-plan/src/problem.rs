//! The planning problem (OMPL's problem definition): start, goal, planning bounds and budget.

use nalgebra::Vector3;
use quadnav_core::Aabb;

use crate::error::PlanError;
use crate::validity::Validity;

/// How much a planner may spend before it reports failure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Iterations (samples for the sampling planners, node expansions for A*).
    pub max_iterations: u64,
    /// Wall time, s.
    pub time_limit: f64,
}

/// Plan from `start` to `goal` inside `bounds`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanProblem {
    /// Start position, world frame, m.
    pub start: Vector3<f64>,
    /// Goal position, world frame, m.
    pub goal: Vector3<f64>,
    /// Planning bounds (sampling region and grid extent), m.
    pub bounds: Aabb,
    /// Spending limits.
    pub budget: Budget,
}

impl PlanProblem {
    /// Errors when the bounds are degenerate, the budget is not positive, or the start or goal is
    /// invalid (outside the bounds or inside an inflated obstacle). Every planner calls this first.
    pub fn check(&self, validity: &dyn Validity) -> Result<(), PlanError> {
        let b = &self.bounds;
        // The extent must stay finite through the uniform sampler's scale, extent / (1 − 2⁻⁵²).
        let sampleable = |i: usize| ((b.max[i] - b.min[i]) / (1.0 - f64::EPSILON)).is_finite();
        if !(0..3).all(|i| sampleable(i) && b.min[i] < b.max[i]) {
            return Err(PlanError::config(
                "bounds",
                format!(
                    "min must be below max on every axis, with a finite extent, got min {:?} max {:?}",
                    b.min, b.max
                ),
            ));
        }
        if self.budget.max_iterations == 0 {
            return Err(PlanError::config(
                "planner.max_iterations",
                "must be > 0, got 0",
            ));
        }
        crate::error::positive("planner.time_limit", self.budget.time_limit)?;
        for (which, p) in [("start", &self.start), ("goal", &self.goal)] {
            let problem = if !b.contains(p) && p.iter().all(|v| v.is_finite()) {
                Some(format!(
                    "is outside the planning bounds [{:?}, {:?}]",
                    b.min, b.max
                ))
            } else {
                validity.why_invalid(p)
            };
            if let Some(problem) = problem {
                return Err(PlanError::BadEndpoint {
                    which,
                    pos: [p.x, p.y, p.z],
                    problem,
                });
            }
        }
        Ok(())
    }
}
