//! Planner settings as plain serde structs: the scenario file's `[planner]` table verbatim.
//!
//! ```toml
//! [planner]
//! algorithm = "rrt"        # rrt | rrt_connect | rrt_star | prm | astar
//! margin = 0.1             # m, added to the drone radius to inflate the obstacle boxes
//! obstacles = "aabb"       # aabb (inflated bounding boxes, the paper's) | exact (real shapes)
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
//! nodes = 50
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

use quadnav_core::ConfigError;
use serde::{Deserialize, Serialize};

use crate::error::{in_range, positive, PlanError};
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

/// What the planners check paths against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleModel {
    /// The static obstacles' axis-aligned bounding boxes, inflated by the drone radius + margin
    /// on every side (the paper's model, SPEC §6). Default.
    #[default]
    Aabb,
    /// Their real shapes (rotated boxes, cylinders, spheres, each URDF part and each part of a
    /// compound) inflated by a sphere of radius drone radius + margin: exact distances, no
    /// bounding-box corners.
    Exact,
    /// One inflated axis-aligned box round each whole obstacle: a compound (an L-shaped desk, a
    /// multi-part URDF model) becomes the box round all its parts. The over-conservative model
    /// the paper names as its limit, kept for comparison.
    BoundingBox,
}

impl ObstacleModel {
    /// The name as written in the scenario (`aabb`, `exact`, `bounding_box`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Aabb => "aabb",
            Self::Exact => "exact",
            Self::BoundingBox => "bounding_box",
        }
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
    /// Samples drawn before returning the best path (the refinement budget). Without a path by
    /// then, RRT* samples on until its first one, as RRT would; the planner-wide
    /// `max_iterations` and `time_limit` cap both. Default 3000.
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
    /// Nodes of the first roadmap, sampled in free space (start and goal come on top); a roadmap
    /// that does not join start and goal is grown to twice as many. Default 50.
    pub nodes: usize,
    /// δ_PRM: nodes closer than this are joined when their segment is valid, m. Default 1.2.
    pub connect_radius: f64,
    /// Share of the samples drawn by the bridge test (two invalid points close together whose
    /// midpoint is valid: a point in a narrow passage), in [0, 1]. Default 0.25.
    pub bridge_fraction: f64,
    /// Lazy PRM: check an edge only when a shortest roadmap path uses it (the same path as
    /// checking every edge when it is joined, with fewer checks). Default true.
    pub lazy: bool,
}

impl Default for PrmConfig {
    fn default() -> Self {
        Self {
            nodes: 50,
            connect_radius: 1.2,
            bridge_fraction: 0.25,
            lazy: true,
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
    /// `"aabb"` (default: the paper's inflated bounding boxes) or `"exact"` (the real shapes).
    pub obstacles: ObstacleModel,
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
            obstacles: ObstacleModel::Aabb,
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
/// Smallest allowed `sample_spacing`, m (the delivered path's sample count is capped too, by
/// [`crate::smooth::MAX_PATH_SAMPLES`]).
const MIN_SAMPLE_SPACING: f64 = 1e-4;
/// Largest `max_iterations` (and `rrt_star.iterations`): every tree node, roadmap sample or A*
/// expansion is counted against it, so trees stay within a few hundred MB.
pub const MAX_ITERATIONS: u64 = 2_000_000;
/// Longest `time_limit`, s.
pub const MAX_TIME_LIMIT: f64 = 600.0;
/// Largest `prm.nodes`.
pub const MAX_PRM_NODES: usize = 100_000;
/// Most subdivision rounds of the smoother.
pub const MAX_SMOOTHING_ROUNDS: usize = 20;
/// Range of lengths (steps, tolerances, radii, resolutions), m.
const LENGTH_RANGE: (f64, f64) = (1e-3, 1e4);

fn length(key: &str, v: f64) -> Result<(), PlanError> {
    in_range(key, v, LENGTH_RANGE.0, LENGTH_RANGE.1)?;
    Ok(())
}

fn at_most(key: &str, v: u64, max: u64) -> Result<(), PlanError> {
    if v == 0 {
        return Err(ConfigError::outside(key, v, "> 0").into());
    }
    quadnav_core::limits::count(key, v, max)?;
    Ok(())
}

impl PlannerConfig {
    /// Checks every value against its range; the error names the key, e.g.
    /// `planner.rrt.step must be in [0.001, 10000], got 0`.
    pub fn validate(&self) -> Result<(), PlanError> {
        in_range("planner.margin", self.margin, 0.0, 10.0)?;
        at_most(
            "planner.max_iterations",
            self.max_iterations,
            MAX_ITERATIONS,
        )?;
        positive("planner.time_limit", self.time_limit)?;
        in_range("planner.time_limit", self.time_limit, 0.0, MAX_TIME_LIMIT)?;
        length("planner.rrt.step", self.rrt.step)?;
        in_range("planner.rrt.goal_bias", self.rrt.goal_bias, 0.0, 1.0)?;
        length("planner.rrt.goal_tolerance", self.rrt.goal_tolerance)?;
        length("planner.rrt_connect.step", self.rrt_connect.step)?;
        length("planner.rrt_star.step", self.rrt_star.step)?;
        in_range(
            "planner.rrt_star.goal_bias",
            self.rrt_star.goal_bias,
            0.0,
            1.0,
        )?;
        length(
            "planner.rrt_star.goal_tolerance",
            self.rrt_star.goal_tolerance,
        )?;
        positive("planner.rrt_star.gamma_scale", self.rrt_star.gamma_scale)?;
        in_range(
            "planner.rrt_star.gamma_scale",
            self.rrt_star.gamma_scale,
            0.0,
            100.0,
        )?;
        at_most(
            "planner.rrt_star.iterations",
            self.rrt_star.iterations,
            MAX_ITERATIONS,
        )?;
        at_most(
            "planner.prm.nodes",
            self.prm.nodes as u64,
            MAX_PRM_NODES as u64,
        )?;
        length("planner.prm.connect_radius", self.prm.connect_radius)?;
        in_range(
            "planner.prm.bridge_fraction",
            self.prm.bridge_fraction,
            0.0,
            1.0,
        )?;
        length("planner.grid.resolution", self.grid.resolution)?;
        in_range(
            "planner.smoothing.sample_spacing",
            self.smoothing.sample_spacing,
            MIN_SAMPLE_SPACING,
            MAX_SAMPLE_SPACING,
        )?;
        if self.smoothing.max_rounds > MAX_SMOOTHING_ROUNDS {
            return Err(PlanError::config(
                "planner.smoothing.max_rounds",
                format!(
                    "must be ≤ {MAX_SMOOTHING_ROUNDS}, got {}",
                    self.smoothing.max_rounds
                ),
            ));
        }
        in_range(
            "planner.timing.max_speed",
            self.timing.max_speed,
            1e-3,
            100.0,
        )?;
        in_range("planner.timing.max_accel", self.timing.max_accel, 1e-3, 1e3)?;
        in_range(
            "planner.timing.max_lateral_accel",
            self.timing.max_lateral_accel,
            1e-3,
            1e3,
        )?;
        Ok(())
    }
}
