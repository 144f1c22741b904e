//! Planner settings as plain serde structs: the scenario file's `[planner]` table verbatim.
//!
//! ```toml
//! [planner]
//! algorithm = "rrt"        # rrt | rrt_connect | rrt_star | prm | astar
//! margin = 0.1             # m, added to the drone radius to inflate the obstacle boxes
//! shortcut = true
//! max_iterations = 200000
//! time_limit = 5.0         # s
//! [planner.rrt]
//! step = 0.3
//! goal_bias = 0.1
//! goal_tolerance = 0.3
//! [planner.rrt_connect]
//! step = 0.3
//! [planner.rrt_star]
//! step = 0.5
//! goal_bias = 0.05
//! goal_tolerance = 0.3
//! gamma_scale = 1.1
//! iterations = 3000
//! [planner.prm]
//! nodes = 500
//! connect_radius = 1.2
//! [planner.grid]
//! resolution = 0.1
//! [planner.smoothing]
//! enabled = true
//! sample_spacing = 0.02
//! max_rounds = 6
//! [planner.timing]
//! max_speed = 0.5
//! max_accel = 0.5
//! max_lateral_accel = 0.5
//! yaw = "constant"         # constant | heading
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{in_range, non_negative, positive, PlanError};
use crate::timing::{TimingLimits, YawMode};

/// Which global planner runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// RRT (SPEC §6), the paper's choice.
    #[default]
    Rrt,
    /// RRT-Connect (bidirectional).
    RrtConnect,
    /// RRT* (asymptotically optimal).
    RrtStar,
    /// PRM on the occupancy grid's free space, searched with A*.
    Prm,
    /// A* on the 26-connected occupancy grid.
    Astar,
}

impl Algorithm {
    /// Every algorithm, in configuration order.
    pub const ALL: [Algorithm; 5] = [
        Algorithm::Rrt,
        Algorithm::RrtConnect,
        Algorithm::RrtStar,
        Algorithm::Prm,
        Algorithm::Astar,
    ];

    /// The configuration name (`rrt`, `rrt_connect`, `rrt_star`, `prm`, `astar`).
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Rrt => "rrt",
            Algorithm::RrtConnect => "rrt_connect",
            Algorithm::RrtStar => "rrt_star",
            Algorithm::Prm => "prm",
            Algorithm::Astar => "astar",
        }
    }

    /// Parses a configuration name.
    pub fn from_name(name: &str) -> Result<Self, PlanError> {
        Self::ALL
            .into_iter()
            .find(|a| a.name() == name)
            .ok_or_else(|| {
                PlanError::config(
                    "planner.algorithm",
                    format!("must be one of rrt, rrt_connect, rrt_star, prm, astar, got `{name}`"),
                )
            })
    }
}

/// `[planner.rrt]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConfig {
    /// Extension step δ_RRT, m. Default 0.3.
    pub step: f64,
    /// Probability of sampling the goal, in [0, 1]. Default 0.1.
    pub goal_bias: f64,
    /// A node this close to the goal ends the search, m. Default 0.3.
    pub goal_tolerance: f64,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            step: 0.3,
            goal_bias: 0.1,
            goal_tolerance: 0.3,
        }
    }
}

/// `[planner.rrt_connect]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConnectConfig {
    /// Extension step, m. Default 0.3.
    pub step: f64,
}

impl Default for RrtConnectConfig {
    fn default() -> Self {
        Self { step: 0.3 }
    }
}

/// `[planner.rrt_star]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RrtStarConfig {
    /// Steering step η (also the largest rewiring radius), m. Default 0.5.
    pub step: f64,
    /// Probability of sampling the goal, in [0, 1]. Default 0.05.
    pub goal_bias: f64,
    /// Nodes this close to the goal may connect to it, m. Default 0.3.
    pub goal_tolerance: f64,
    /// γ as a multiple of Karaman & Frazzoli's lower bound 2(1 + 1/d)^(1/d)(μ(X)/ζ_d)^(1/d),
    /// μ(X) the bounds' volume; must be > 1 for asymptotic optimality. Default 1.1.
    pub gamma_scale: f64,
    /// Samples drawn before returning the best path (the refinement budget; the planner-wide
    /// `max_iterations` and `time_limit` still cap it). Default 3000.
    pub iterations: u64,
}

impl Default for RrtStarConfig {
    fn default() -> Self {
        Self {
            step: 0.5,
            goal_bias: 0.05,
            goal_tolerance: 0.3,
            gamma_scale: 1.1,
            iterations: 3000,
        }
    }
}

/// `[planner.prm]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PrmConfig {
    /// Roadmap nodes sampled in the grid's free space (start and goal come on top). Default 500.
    pub nodes: usize,
    /// δ_PRM: nodes closer than this are joined when their segment is valid, m. Default 1.2.
    pub connect_radius: f64,
}

impl Default for PrmConfig {
    fn default() -> Self {
        Self {
            nodes: 500,
            connect_radius: 1.2,
        }
    }
}

/// `[planner.grid]`: the occupancy grid of PRM and A*.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// Cell edge, m. Default 0.1.
    pub resolution: f64,
}

impl Default for GridConfig {
    fn default() -> Self {
        Self { resolution: 0.1 }
    }
}

/// `[planner.smoothing]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SmoothingConfig {
    /// PCHIP smoothing on (off: the straight segments are delivered). Default true.
    pub enabled: bool,
    /// Largest gap between the samples of the delivered path (collision check and timing grid), m.
    /// Default 0.02.
    pub sample_spacing: f64,
    /// Subdivision rounds tried where the curve clips before falling back to straight segments.
    /// Default 6.
    pub max_rounds: usize,
}

impl Default for SmoothingConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            sample_spacing: 0.02,
            max_rounds: 6,
        }
    }
}

/// `[planner.timing]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TimingConfig {
    /// Speed limit, m/s. Default 0.5 (the corridor's students are timed for it, SPEC §5).
    pub max_speed: f64,
    /// Tangential acceleration limit, m/s². Default 0.5.
    pub max_accel: f64,
    /// Lateral acceleration limit (v ≤ sqrt(a_lat / κ)), m/s². Default 0.5.
    pub max_lateral_accel: f64,
    /// Yaw of the reference: `constant` (0 rad) or `heading`. Default `constant`.
    pub yaw: YawMode,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            max_speed: 0.5,
            max_accel: 0.5,
            max_lateral_accel: 0.5,
            yaw: YawMode::Constant,
        }
    }
}

impl TimingConfig {
    /// As [`TimingLimits`].
    pub fn limits(&self) -> TimingLimits {
        TimingLimits {
            max_speed: self.max_speed,
            max_accel: self.max_accel,
            max_lateral_accel: self.max_lateral_accel,
            yaw: self.yaw,
        }
    }
}

/// `[planner]`: the global planner, its post-processing and the time parametrization.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Which planner. Default `rrt`.
    pub algorithm: Algorithm,
    /// Added to the drone radius to inflate the obstacle boxes, m. Default 0.1.
    pub margin: f64,
    /// Greedy shortcutting of the raw path before smoothing. Default true.
    pub shortcut: bool,
    /// Iteration budget (samples; node expansions for A*). Default 200000.
    pub max_iterations: u64,
    /// Wall-time budget, s. Default 5.
    pub time_limit: f64,
    /// RRT parameters.
    pub rrt: RrtConfig,
    /// RRT-Connect parameters.
    pub rrt_connect: RrtConnectConfig,
    /// RRT* parameters.
    pub rrt_star: RrtStarConfig,
    /// PRM parameters.
    pub prm: PrmConfig,
    /// Occupancy grid (PRM, A*).
    pub grid: GridConfig,
    /// Smoothing.
    pub smoothing: SmoothingConfig,
    /// Time parametrization.
    pub timing: TimingConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Rrt,
            margin: 0.1,
            shortcut: true,
            max_iterations: 200_000,
            time_limit: 5.0,
            rrt: RrtConfig::default(),
            rrt_connect: RrtConnectConfig::default(),
            rrt_star: RrtStarConfig::default(),
            prm: PrmConfig::default(),
            grid: GridConfig::default(),
            smoothing: SmoothingConfig::default(),
            timing: TimingConfig::default(),
        }
    }
}

/// Largest allowed `sample_spacing`, m: above it the clip check and the timing grid are too coarse.
const MAX_SAMPLE_SPACING: f64 = 0.1;

impl PlannerConfig {
    /// Checks every value; the error names the key, e.g. `planner.rrt.step must be > 0, got 0`.
    pub fn validate(&self) -> Result<(), PlanError> {
        non_negative("planner.margin", self.margin)?;
        if self.max_iterations == 0 {
            return Err(PlanError::config(
                "planner.max_iterations",
                "must be > 0, got 0",
            ));
        }
        positive("planner.time_limit", self.time_limit)?;
        positive("planner.rrt.step", self.rrt.step)?;
        in_range("planner.rrt.goal_bias", self.rrt.goal_bias, 0.0, 1.0)?;
        positive("planner.rrt.goal_tolerance", self.rrt.goal_tolerance)?;
        positive("planner.rrt_connect.step", self.rrt_connect.step)?;
        positive("planner.rrt_star.step", self.rrt_star.step)?;
        in_range(
            "planner.rrt_star.goal_bias",
            self.rrt_star.goal_bias,
            0.0,
            1.0,
        )?;
        positive(
            "planner.rrt_star.goal_tolerance",
            self.rrt_star.goal_tolerance,
        )?;
        positive("planner.rrt_star.gamma_scale", self.rrt_star.gamma_scale)?;
        if self.rrt_star.iterations == 0 {
            return Err(PlanError::config(
                "planner.rrt_star.iterations",
                "must be > 0, got 0",
            ));
        }
        if self.prm.nodes == 0 {
            return Err(PlanError::config("planner.prm.nodes", "must be > 0, got 0"));
        }
        positive("planner.prm.connect_radius", self.prm.connect_radius)?;
        positive("planner.grid.resolution", self.grid.resolution)?;
        positive(
            "planner.smoothing.sample_spacing",
            self.smoothing.sample_spacing,
        )?;
        if self.smoothing.sample_spacing > MAX_SAMPLE_SPACING {
            return Err(PlanError::config(
                "planner.smoothing.sample_spacing",
                format!(
                    "must be <= {MAX_SAMPLE_SPACING} m, got {}",
                    self.smoothing.sample_spacing
                ),
            ));
        }
        positive("planner.timing.max_speed", self.timing.max_speed)?;
        positive("planner.timing.max_accel", self.timing.max_accel)?;
        positive(
            "planner.timing.max_lateral_accel",
            self.timing.max_lateral_accel,
        )?;
        Ok(())
    }
}
