//! The scenario file's schema: plain structs that reject unknown keys, with their defaults.

use std::path::PathBuf;

use quadnav_core::{Aabb, Figure8, Motion, Vehicle, World};
use quadnav_sim::PlantConfig;
use serde::{Deserialize, Serialize};

/// Axis-aligned region given by two corners, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
}

impl From<BoundsSpec> for Aabb {
    fn from(b: BoundsSpec) -> Self {
        Aabb::new(b.min, b.max)
    }
}

/// Primitive shape names accepted by `[[world.obstacles]] shape`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// Box, needs `size`.
    Box,
    /// Upright cylinder, needs `radius` and `height`.
    Cylinder,
    /// Sphere, needs `radius`.
    Sphere,
    /// Several convex parts moving as one, needs `parts`.
    Compound,
}

/// Most parts in one compound obstacle.
pub const MAX_PARTS: usize = 256;

/// One part of a compound obstacle (`parts = [{ shape = "box", size = [...], offset = [...] }]`),
/// placed in the compound's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartSpec {
    /// Name of the part (the obstacle is named `compound/part`; default: the part's index).
    pub name: Option<String>,
    /// `box`, `cylinder` or `sphere`.
    pub shape: ShapeKind,
    /// Box edge lengths, m.
    pub size: Option<[f64; 3]>,
    /// Cylinder or sphere radius, m.
    pub radius: Option<f64>,
    /// Cylinder height, m.
    pub height: Option<f64>,
    /// Centre of the part in the compound's frame, m (default 0).
    #[serde(default)]
    pub offset: [f64; 3],
    /// Orientation of the part in the compound's frame, rad (default 0).
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// One `[[world.obstacles]]` entry: a primitive (`shape` + sizes) or a URDF file (`urdf`), fixed
/// at `position` or moving by `motion`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Unique name used in every output.
    pub name: String,
    /// Primitive shape (exclusive with `urdf`).
    pub shape: Option<ShapeKind>,
    /// URDF file with box / cylinder / sphere collision geometry, relative to the scenario file
    /// (exclusive with `shape`; fixed obstacles only).
    pub urdf: Option<PathBuf>,
    /// Box edge lengths, m.
    pub size: Option<[f64; 3]>,
    /// Cylinder or sphere radius, m.
    pub radius: Option<f64>,
    /// Cylinder height, m.
    pub height: Option<f64>,
    /// Centre of a primitive, or the URDF root link's origin, m (fixed obstacles).
    pub position: Option<[f64; 3]>,
    /// Orientation roll, pitch, yaw, rad (default 0).
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Motion law of a moving obstacle (exclusive with `position`).
    pub motion: Option<Motion>,
    /// The parts of a `compound` obstacle.
    pub parts: Option<Vec<PartSpec>>,
    /// Time the obstacle appears, s (default: there from the start). Planners never know it
    /// beforehand; the drone sees it appear and may replan.
    pub spawn_at: Option<f64>,
}

/// One `[[world.people]]` entry: a person walking by their own model (an upright cylinder
/// standing on the floor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonToml {
    /// Unique name used in every output.
    pub name: String,
    /// Start (x, y), m.
    pub start: [f64; 2],
    /// Radius of the person's cylinder, m (default 0.25).
    #[serde(default = "default_person_radius")]
    pub radius: f64,
    /// Height of the person, m (default 1.75).
    #[serde(default = "default_person_height")]
    pub height: f64,
    /// Avoids the drone (ORCA reciprocity) instead of ignoring it (default false).
    #[serde(default)]
    pub reacts: bool,
    /// How they walk: `{ kind = "social_force", goals = [[x, y], ...], speed_mean, speed_std }`
    /// or `{ kind = "random_waypoint", region_min, region_max, speed_mean, speed_std, pause_s }`.
    pub model: quadnav_sim::WalkModel,
}

pub(crate) fn default_person_radius() -> f64 {
    0.25
}
pub(crate) fn default_person_height() -> f64 {
    1.75
}

/// `[world.crowd]`: constants of the people's models and an optional generator of
/// social-force pedestrians crossing between doors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct CrowdSpec {
    /// Model constants (`quadnav_sim::CrowdParams`).
    pub params: quadnav_sim::CrowdParams,
    /// Generated pedestrians.
    pub generate: Option<CrowdGenerator>,
}

/// `[world.crowd.generate]`: `count` people named `person_<k>`, starting at seeded random free
/// points of the region (per episode seed), each crossing between the `doors` in a seeded
/// order; heights spread evenly over [height_min, height_max].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrowdGenerator {
    /// Number of people.
    pub count: usize,
    /// Door positions (x, y) they walk between, m (at least two).
    pub doors: Vec<[f64; 2]>,
    /// Lower corner (x, y) of the region they start in, m.
    pub region_min: [f64; 2],
    /// Upper corner (x, y) of that region, m.
    pub region_max: [f64; 2],
    /// Shortest person, m (default 1.6).
    #[serde(default = "default_height_min")]
    pub height_min: f64,
    /// Tallest person, m (default 1.9).
    #[serde(default = "default_height_max")]
    pub height_max: f64,
    /// Radius, m (default 0.25).
    #[serde(default = "default_person_radius")]
    pub radius: f64,
    /// Mean desired walking speed, m/s (default 1.34).
    #[serde(default = "default_walk_speed")]
    pub speed_mean: f64,
    /// Its standard deviation, m/s (default 0.26).
    #[serde(default = "default_walk_std")]
    pub speed_std: f64,
    /// They avoid the drone (default false: they ignore it).
    #[serde(default)]
    pub reacts: bool,
    /// No one starts closer than this to the mission's start or goal, m (default 1.5).
    #[serde(default = "default_crowd_clear")]
    pub keep_clear: f64,
}

pub(crate) fn default_height_min() -> f64 {
    1.6
}
pub(crate) fn default_height_max() -> f64 {
    1.9
}
pub(crate) fn default_walk_speed() -> f64 {
    1.34
}
pub(crate) fn default_walk_std() -> f64 {
    0.26
}
pub(crate) fn default_crowd_clear() -> f64 {
    1.5
}

/// `[world.random_boxes]`: a seeded generator of axis-aligned boxes standing on the ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomBoxes {
    /// Number of boxes.
    pub count: usize,
    /// Region (x, y) in which box centres are drawn, m.
    pub region: BoundsSpec,
    /// Smallest edge lengths (x, y, z), m.
    pub size_min: [f64; 3],
    /// Largest edge lengths (x, y, z), m.
    pub size_max: [f64; 3],
    /// No box comes closer than this to the mission's start or goal, m.
    pub keep_clear: f64,
    /// Seed of the generator (independent of the scenario seed, so sweeps keep the same room).
    pub seed: u64,
    /// Share of the obstacles made upright cylinders ("pillars", radius half the smaller of the
    /// drawn x and y sizes, height the drawn z size) instead of boxes, in [0, 1]. Default 0.
    #[serde(default)]
    pub cylinder_fraction: f64,
}

/// `[world]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// Flight region, m. Leaving it ends the run as diverged.
    pub bounds: BoundsSpec,
    /// Region the planners sample, m (default: `bounds`).
    pub planning_bounds: Option<BoundsSpec>,
    /// Ground plane z = 0 present (default true).
    #[serde(default = "yes")]
    pub ground: bool,
    /// Gravity g, m/s² (default 9.8, gym-pybullet-drones' value).
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Optional generated clutter.
    pub random_boxes: Option<RandomBoxes>,
    /// People walking by their own models.
    #[serde(default)]
    pub people: Vec<PersonToml>,
    /// The people's model constants and generated pedestrians.
    #[serde(default)]
    pub crowd: CrowdSpec,
}

pub(crate) fn yes() -> bool {
    true
}
pub(crate) fn default_gravity() -> f64 {
    9.8
}

pub use quadnav_autonomy::MissionSpec;

/// `[reference]`: what the controller tracks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// Plan from `mission.start` to `mission.goal` with `[planner]` (default).
    #[default]
    Planned,
    /// The analytic figure-8 of SPEC §5; flies without a planner.
    Figure8 {
        /// Amplitude A, m.
        amplitude: f64,
        /// Period, s.
        period: f64,
        /// Height, m.
        height: f64,
        /// Centre (x, y), m.
        #[serde(default)]
        center: [f64; 2],
        /// Hover before the curve, s (excluded from the metrics).
        hover_time: f64,
        /// Time on the curve, s.
        flight_time: f64,
    },
}

impl ReferenceSpec {
    /// The analytic figure-8 this spec describes (`None` for a planned reference).
    pub fn figure8(&self) -> Option<Figure8> {
        match *self {
            ReferenceSpec::Figure8 {
                amplitude,
                period,
                height,
                center,
                hover_time,
                flight_time,
            } => Some(Figure8 {
                amplitude,
                period,
                height,
                center,
                hover_time,
                flight_time,
            }),
            ReferenceSpec::Planned => None,
        }
    }
}

/// A whole scenario file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name used in outputs.
    pub name: String,
    /// Seed from which every random choice of a run flows.
    pub seed: u64,
    /// Built-in vehicle name (`cf2x`) or a vehicle TOML file relative to the scenario.
    #[serde(default = "default_vehicle")]
    pub vehicle: String,
    /// The world.
    pub world: WorldSpec,
    /// Start, goal, limits.
    #[serde(default)]
    pub mission: MissionSpec,
    /// What to track.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Global planner settings (`quadnav_plan::PlannerConfig`).
    #[serde(default)]
    pub planner: quadnav_plan::PlannerConfig,
    /// Controller settings (`quadnav_control::ControllerConfig`).
    #[serde(default)]
    pub controller: quadnav_control::ControllerConfig,
    /// Simulator settings (`quadnav_sim::PlantConfig`).
    #[serde(default)]
    pub sim: PlantConfig,
    /// How the drone perceives the obstacles it cannot know beforehand
    /// (`quadnav_autonomy::perception::PerceptionConfig`; ideal by default).
    #[serde(default)]
    pub perception: quadnav_autonomy::perception::PerceptionConfig,
    /// Iterative replanning (`quadnav_autonomy::ReplanConfig`).
    #[serde(default)]
    pub replan: quadnav_autonomy::ReplanConfig,
    /// Reference pacing: the reference waits for a drone held back
    /// (`quadnav_autonomy::pacing::PacingConfig`; off by default).
    #[serde(default)]
    pub pacing: quadnav_autonomy::pacing::PacingConfig,
    /// What the drone measures of itself and how it estimates its state
    /// (`quadnav_sim::sensors::SensorsConfig`; the true state by default).
    #[serde(default)]
    pub sensors: quadnav_sim::sensors::SensorsConfig,
    /// Wind, turbulence and gusts (`quadnav_sim::wind::WindConfig`; still air by default).
    #[serde(default)]
    pub wind: quadnav_sim::wind::WindConfig,
    /// Differences between the plant and the controllers' model
    /// (`quadnav_sim::mismatch::MismatchConfig`; none by default).
    #[serde(default)]
    pub mismatch: quadnav_sim::mismatch::MismatchConfig,
}

pub(crate) fn default_vehicle() -> String {
    "cf2x".into()
}

/// A scenario parsed, validated and resolved.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it came from.
    pub path: PathBuf,
    /// The parsed file (after any `--vary` overrides).
    pub file: ScenarioFile,
    /// The resolved vehicle.
    pub vehicle: Vehicle,
    /// The resolved world.
    pub world: World,
    /// Planning region, m.
    pub planning_bounds: Aabb,
}
