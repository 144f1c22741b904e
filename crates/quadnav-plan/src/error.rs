//! The one error type of `quadnav-plan`: bad configuration, impossible problems (start or goal
//! blocked or out of bounds), a planner that found no path within its budget, and plot output.

use quadnav_core::{ConfigError, CoreError};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What `quadnav-plan` cannot do, named precisely.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    /// A configuration value is out of range; its key is a dotted path, e.g. `planner.rrt.step`.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The start or the goal cannot be planned from or to.
    #[error("{which} ({:.3}, {:.3}, {:.3}) {problem}", pos[0], pos[1], pos[2])]
    BadEndpoint {
        /// `start` or `goal`.
        which: &'static str,
        /// The offending position, m.
        pos: [f64; 3],
        /// Why, e.g. ``is inside obstacle `table_1` inflated by 0.160 m``.
        problem: String,
    },
    /// The planner ended without a path (iteration or time budget spent, or search space exhausted).
    #[error("planner `{planner}` found no path: {status:?} after {iterations} iterations and {time_s:.3} s")]
    NoPath {
        /// Planner name (`rrt`, `astar`, ...).
        planner: String,
        /// How it ended.
        status: PlanStatus,
        /// Iterations spent.
        iterations: u64,
        /// Wall time spent, s.
        time_s: f64,
    },
    /// A path that the post-processing cannot use (e.g. fewer than two distinct points).
    #[error("path: {0}")]
    Path(String),
    /// Core rejected something (e.g. a world built for the tests).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// Drawing a plot failed.
    #[error("plot `{file}`: {problem}")]
    Plot {
        /// Output file.
        file: String,
        /// What went wrong.
        problem: String,
    },
}

impl PlanError {
    /// Shorthand for [`PlanError::Config`].
    pub fn config(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Config(ConfigError::new(key, problem))
    }
}

/// The workspace's range helpers, for this crate's checks.
pub(crate) use quadnav_core::error::{non_negative, positive};

/// Checks `value` lies in [lo, hi] (no unit); the error names `key`.
pub(crate) fn in_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<f64, ConfigError> {
    quadnav_core::limits::in_range(key, value, lo, hi, "")
}

/// How a planning attempt ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// A valid path from the start to exactly the goal.
    Exact,
    /// A valid path from the start to a point within the goal tolerance, whose last link to the
    /// goal itself is blocked.
    Approximate,
    /// The wall-time budget ran out before a solution.
    Timeout,
    /// The iteration budget ran out before a solution.
    IterationLimit,
    /// The search space (grid or roadmap) holds no path.
    Exhausted,
}

impl PlanStatus {
    /// True for [`PlanStatus::Exact`] and [`PlanStatus::Approximate`].
    pub fn is_solved(self) -> bool {
        matches!(self, PlanStatus::Exact | PlanStatus::Approximate)
    }
}
