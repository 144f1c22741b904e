//! quadnav's global planning (SPEC §6), with the roles kept apart as OMPL does: the problem
//! ([`PlanProblem`]), the validity checker ([`Validity`], exact checks against the static
//! obstacles' inflated AABBs), the planners behind one [`Planner`] trait ([`Rrt`],
//! [`RrtConnect`], [`RrtStar`], [`Prm`], [`GridAstar`]), the simplifier ([`shortcut()`]), the
//! smoother ([`smooth_safe`], PCHIP with an exact re-check) and the time parametrization
//! ([`PathReference`], a `quadnav_core::Reference`).
//!
//! The runner calls [`plan_reference`]: configuration in, a time-parametrized reference out.
//! A planner that finds no path within its budget makes it return [`PlanError::NoPath`].

pub mod astar;
pub mod config;
pub mod error;
pub mod grid;
mod nn;
pub mod pchip;
pub mod planner;
pub mod plot;
pub mod prm;
pub mod problem;
pub mod rrt;
pub mod rrt_connect;
pub mod rrt_star;
pub mod shortcut;
pub mod smooth;
pub mod timing;
pub mod validity;

use nalgebra::Vector3;
use quadnav_core::{Aabb, Path, World};
use rand_chacha::ChaCha8Rng;

pub use astar::GridAstar;
pub use config::{Algorithm, ObstacleModel, PlannerConfig};
pub use error::PlanError;
pub use grid::OccupancyGrid;
pub use pchip::Pchip;
pub use planner::{Plan, PlanStats, PlanStatus, Planner};
pub use prm::Prm;
pub use problem::{Budget, PlanProblem};
pub use rrt::Rrt;
pub use rrt_connect::RrtConnect;
pub use rrt_star::RrtStar;
pub use shortcut::shortcut;
pub use smooth::{smooth_safe, Smoothed, SmoothingOutcome};
pub use timing::{PathReference, TimingLimits, YawMode};
pub use validity::{BoxValidity, ExactValidity, NamedBox, Validity};

/// The planner `algorithm` configured by `cfg`.
pub fn planner_for(algorithm: Algorithm, cfg: &PlannerConfig) -> Box<dyn Planner> {
    match algorithm {
        Algorithm::Rrt => Box::new(Rrt {
            step: cfg.rrt.step,
            goal_bias: cfg.rrt.goal_bias,
            goal_tolerance: cfg.rrt.goal_tolerance,
        }),
        Algorithm::RrtConnect => Box::new(RrtConnect {
            step: cfg.rrt_connect.step,
        }),
        Algorithm::RrtStar => Box::new(RrtStar {
            step: cfg.rrt_star.step,
            goal_bias: cfg.rrt_star.goal_bias,
            goal_tolerance: cfg.rrt_star.goal_tolerance,
            gamma_scale: cfg.rrt_star.gamma_scale,
            iterations: cfg.rrt_star.iterations,
        }),
        Algorithm::Prm => Box::new(Prm {
            nodes: cfg.prm.nodes,
            connect_radius: cfg.prm.connect_radius,
            bridge_fraction: cfg.prm.bridge_fraction,
            lazy: cfg.prm.lazy,
        }),
        Algorithm::Astar => Box::new(GridAstar {
            resolution: cfg.grid.resolution,
        }),
    }
}

/// The planner `cfg.algorithm` names, with its parameters from `cfg`.
pub fn planner_from_config(cfg: &PlannerConfig) -> Box<dyn Planner> {
    planner_for(cfg.algorithm, cfg)
}

/// Everything [`plan_reference`] produced.
#[derive(Debug, Clone)]
pub struct PlanResult {
    /// Which planner ran.
    pub algorithm: Algorithm,
    /// The planner's answer: status, raw path, stats.
    pub plan: Plan,
    /// The raw path after shortcutting (the raw path when shortcutting is off), m.
    pub shortcut: Path,
    /// The smoother's report; `smoothed.path` is the delivered path (dense polyline), m.
    pub smoothed: Smoothed,
    /// Inflation of the obstacle boxes: drone radius + margin, m.
    pub inflation: f64,
    /// Smallest distance from the delivered path's samples to the raw static obstacles, m — their
    /// boxes under the AABB model, their shapes under the exact one (drone centre; subtract the
    /// drone radius for body clearance). Infinite with no obstacles.
    pub min_clearance: f64,
    /// Smallest distance from the delivered path's samples to the inflated boxes, m (≥ 0).
    pub min_clearance_inflated: f64,
    /// The time-parametrized delivered path.
    pub reference: PathReference,
}

/// Plans from `start` to `goal` in `world`'s static obstacles inside the planning `bounds`, then
/// shortcuts, smooths (collision-safe) and time-parametrizes the path. `drone_radius` (m) plus
/// `cfg.margin` inflates the obstacle boxes.
///
/// Errors: a bad configuration or drone radius ([`PlanError::Config`]), a start or goal outside
/// the bounds or inside an inflated obstacle ([`PlanError::BadEndpoint`]), and no path within the
/// The validity checker of obstacle model `model` over `world` within the planning `bounds`,
/// obstacles inflated by `inflation` (m).
pub fn make_validity<'w>(
    model: ObstacleModel,
    world: &'w World,
    bounds: Aabb,
    inflation: f64,
) -> Box<dyn Validity + 'w> {
    match model {
        ObstacleModel::Aabb => Box::new(BoxValidity::from_world(world, bounds, inflation)),
        ObstacleModel::BoundingBox => {
            Box::new(BoxValidity::from_world_grouped(world, bounds, inflation))
        }
        ObstacleModel::Exact => Box::new(ExactValidity::new(world, bounds, inflation)),
    }
}

/// The raw (uninflated) boxes round each whole static obstacle.
fn grouped_boxes(world: &World) -> Vec<Aabb> {
    BoxValidity::from_world_grouped(world, world.bounds(), 0.0)
        .boxes()
        .iter()
        .map(|b| b.aabb)
        .collect()
}

/// budget ([`PlanError::NoPath`], carrying the status, iterations and time).
pub fn plan_reference(
    world: &World,
    cfg: &PlannerConfig,
    bounds: Aabb,
    drone_radius: f64,
    start: Vector3<f64>,
    goal: Vector3<f64>,
    rng: &mut ChaCha8Rng,
) -> Result<PlanResult, PlanError> {
    cfg.validate()?;
    error::non_negative("vehicle.collision_radius", drone_radius)?;
    let inflation = drone_radius + cfg.margin;
    let validity = make_validity(cfg.obstacles, world, bounds, inflation);
    let validity = validity.as_ref();
    let problem = PlanProblem {
        start,
        goal,
        bounds,
        budget: Budget {
            max_iterations: cfg.max_iterations,
            time_limit: cfg.time_limit,
        },
    };
    let planner = planner_from_config(cfg);
    let plan = planner.plan(&problem, validity, rng)?;
    if !plan.status.is_solved() {
        return Err(PlanError::NoPath {
            planner: planner.name().into(),
            status: plan.status,
            iterations: plan.stats.iterations,
            time_s: plan.stats.time_s,
        });
    }
    let short = if cfg.shortcut {
        shortcut(&plan.path, validity)
    } else {
        plan.path.clone()
    };
    let smoothed = smooth_safe(
        &short,
        validity,
        cfg.smoothing.enabled,
        cfg.smoothing.sample_spacing,
        cfg.smoothing.max_rounds,
    )?;
    let reference = PathReference::new(&smoothed.path, &cfg.timing.limits())?;
    let raw_boxes: Vec<Aabb> = world
        .static_aabbs(0.0)
        .into_iter()
        .map(|(_, b)| b)
        .collect();
    let min_clearance_inflated = smoothed
        .path
        .points
        .iter()
        .map(|p| validity.clearance(p))
        .fold(f64::INFINITY, f64::min);
    // Against what the planner checked: the raw boxes, or (exact model) the shapes themselves.
    let min_clearance = match cfg.obstacles {
        ObstacleModel::Aabb => min_distance(&smoothed.path, &raw_boxes),
        ObstacleModel::BoundingBox => min_distance(&smoothed.path, &grouped_boxes(world)),
        ObstacleModel::Exact => min_clearance_inflated + inflation,
    };
    Ok(PlanResult {
        algorithm: cfg.algorithm,
        plan,
        shortcut: short,
        smoothed,
        inflation,
        min_clearance,
        min_clearance_inflated,
        reference,
    })
}

/// Smallest distance from the points of `path` to `boxes`, m.
pub fn min_distance(path: &Path, boxes: &[Aabb]) -> f64 {
    let index = quadnav_core::bvh::BoxIndex::new(boxes.to_vec());
    path.points
        .iter()
        .filter_map(|p| index.nearest(p).map(|(_, d)| d))
        .fold(f64::INFINITY, f64::min)
}
