//! Scenario files (TOML): the one description of an experiment — seed, vehicle, world, mission,
//! reference, planner, controller, simulation — parsed into plain structs that reject unknown
//! keys, validated with errors that name the file and the key, and resolved into a [`World`].

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use quadnav_core::error::{non_negative, positive};
use quadnav_core::limits::{
    coord3, in_range, read_text_capped, MAX_COORD, MAX_OBSTACLES, MAX_SIZE, MAX_TIME_LIMIT,
};
use quadnav_core::urdf::load_urdf;
use quadnav_core::{Aabb, CoreError, Figure8, Motion, Obstacle, Shape, State, Vehicle, World};
use quadnav_sim::PlantConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a scenario was rejected. Displayed as `file: key: problem`.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read (or is larger than `limits::MAX_FILE_BYTES`).
    #[error("{file}: cannot read: {problem}")]
    Io {
        /// The scenario file.
        file: String,
        /// The OS error or the size problem, in words.
        problem: String,
    },
    /// TOML syntax, wrong type or unknown key (the message names the key and line).
    #[error("{file}: {message}")]
    Parse {
        /// The scenario file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A value is impossible.
    #[error("{file}: {source}")]
    Invalid {
        /// The scenario file.
        file: String,
        /// What and where.
        source: CoreError,
    },
}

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

fn default_person_radius() -> f64 {
    0.25
}
fn default_person_height() -> f64 {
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

fn default_height_min() -> f64 {
    1.6
}
fn default_height_max() -> f64 {
    1.9
}
fn default_walk_speed() -> f64 {
    1.34
}
fn default_walk_std() -> f64 {
    0.26
}
fn default_crowd_clear() -> f64 {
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

fn yes() -> bool {
    true
}
fn default_gravity() -> f64 {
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

fn default_vehicle() -> String {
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

impl Scenario {
    /// Reads, validates and resolves the scenario at `path`.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::from_table(path, Self::read_table(path)?)
    }

    /// Reads the scenario file at `path` as a TOML table, unvalidated (for `--vary` and `--set`,
    /// which edit it first): at most `limits::MAX_FILE_BYTES`, nesting bounded, syntax checked.
    pub fn read_table(path: &Path) -> Result<toml::Table, ScenarioError> {
        let text = read_text_capped(path).map_err(|problem| ScenarioError::Io {
            file: path.display().to_string(),
            problem,
        })?;
        parse_table(path, &text)
    }

    /// Reads, validates and resolves a scenario given as TOML text; `path` names it in errors
    /// and anchors the files it names (URDF, vehicle).
    pub fn from_toml_str(path: &Path, text: &str) -> Result<Self, ScenarioError> {
        Self::from_table(path, parse_table(path, text)?)
    }

    /// Resolves an already parsed TOML table (used by `--vary`, which edits the table first).
    pub fn from_table(path: &Path, value: toml::Table) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let planned = match value.get("reference") {
            None => true,
            Some(r) => r.get("type").and_then(toml::Value::as_str) == Some("planned"),
        };
        if planned && !value.contains_key("mission") {
            return Err(ScenarioError::Invalid {
                file,
                source: CoreError::invalid(
                    "mission",
                    "missing: a planned reference needs a [mission] table with `start` and `goal`",
                ),
            });
        }
        let parsed: ScenarioFile =
            ScenarioFile::deserialize(toml::Value::Table(value)).map_err(|e| {
                ScenarioError::Parse {
                    file: file.clone(),
                    message: e.to_string().trim().to_string(),
                }
            })?;
        Self::resolve(path, parsed)
    }

    /// Validates and resolves a parsed scenario.
    pub fn resolve(path: &Path, file: ScenarioFile) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let invalid = |source: CoreError| ScenarioError::Invalid {
            file: name.clone(),
            source,
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let vehicle = if file.vehicle == "cf2x" {
            Vehicle::cf2x()
        } else {
            let vpath = base.join(&file.vehicle);
            let text = read_text_capped(&vpath).map_err(|e| {
                invalid(CoreError::invalid(
                    "vehicle",
                    format!("cannot read `{}`: {e}", vpath.display()),
                ))
            })?;
            quadnav_core::limits::check_toml_nesting(&text).map_err(|e| {
                invalid(CoreError::invalid(
                    "vehicle",
                    format!("`{}`: {e}", vpath.display()),
                ))
            })?;
            Vehicle::from_toml_str(&text, &vpath.display().to_string()).map_err(|e| {
                invalid(CoreError::invalid(
                    "vehicle",
                    format!("in `{}`: {e}", vpath.display()),
                ))
            })?
        };
        let (world, planning_bounds) = build_world(&file, base).map_err(invalid)?;
        validate_mission(&file, &world, &planning_bounds, &vehicle).map_err(invalid)?;
        file.planner
            .validate()
            .map_err(|e| invalid(CoreError::invalid("planner", e.to_string())))?;
        file.controller
            .validate()
            .map_err(|e| invalid(CoreError::invalid("controller", e.to_string())))?;
        validate_against_mission(&file).map_err(invalid)?;
        positive("sim.dt", file.sim.dt).map_err(invalid)?;
        in_range("sim.dt", file.sim.dt, 1e-5, 0.05, "s").map_err(invalid)?;
        if file.sim.dt > 0.05 {
            return Err(invalid(CoreError::invalid(
                "sim.dt",
                format!(
                    "{} s is too coarse for the attitude dynamics (max 0.05)",
                    file.sim.dt
                ),
            )));
        }
        validate_rates(&file).map_err(invalid)?;
        validate_work(&file, &vehicle, &world, &planning_bounds).map_err(invalid)?;
        file.perception.validate().map_err(invalid)?;
        file.replan.validate().map_err(invalid)?;
        file.pacing.validate().map_err(invalid)?;
        file.sensors.validate().map_err(invalid)?;
        file.sensors.substeps(file.sim.dt).map_err(invalid)?;
        file.wind.validate().map_err(invalid)?;
        file.mismatch.validate().map_err(invalid)?;
        in_range("sim.actuator_delay", file.sim.actuator_delay, 0.0, 0.5, "s").map_err(invalid)?;
        // Build the controllers once, so that a Riccati equation that cannot be solved (or any
        // other set-up failure) is found by `check`, not by `run`; the oracle gets the futures
        // an episode would give it (none for people who react to the drone).
        let shared = std::sync::Arc::new(world.static_view().map_err(invalid)?);
        let mut tracked = world.tracked();
        let reacting: Vec<String> = people_specs(&file, file.seed, &crowd_walls(world.obstacles()))
            .map_err(invalid)?
            .into_iter()
            .filter(|p| p.reacts)
            .map(|p| p.name)
            .collect();
        for t in &mut tracked {
            if t.oracle.is_none() && !reacting.contains(&t.silhouette.name) {
                t.oracle = Some(std::sync::Arc::new(t.silhouette.motion.clone()));
            }
        }
        for kind in quadnav_control::ControllerKind::ALL {
            quadnav_control::build_controller(
                kind,
                &file.controller,
                &vehicle,
                shared.clone(),
                tracked.clone(),
            )
            .map_err(|e| invalid(CoreError::invalid("controller", e.to_string())))?;
        }
        let people = world
            .obstacles()
            .iter()
            .filter(|o| matches!(o.motion, Motion::Driven { .. }))
            .count();
        if file.controller.prediction.model == quadnav_control::PredictionModel::Oracle
            && people > 0
        {
            // The oracle keeps every person's future at the MPC's rate for the whole episode.
            let samples =
                people as f64 * (file.mission.time_limit + 2.0) * file.controller.mpc.rate_hz;
            if samples > MAX_ORACLE_SAMPLES {
                return Err(invalid(CoreError::invalid(
                    "controller.prediction.model",
                    format!(
                        "`oracle` would keep {samples:.0} future positions ({people} people × mission.time_limit × rate_hz), more than {MAX_ORACLE_SAMPLES:.0}: shorten the time limit or use constant_velocity"
                    ),
                )));
            }
        }
        let scn = Self {
            path: path.to_path_buf(),
            file,
            vehicle,
            world,
            planning_bounds,
        };
        scn.crowd(scn.file.seed).map_err(invalid)?;
        Ok(scn)
    }

    /// The vehicle's initial state: at rest, level, at `mission.start`.
    pub fn initial_state(&self) -> State {
        match &self.file.reference {
            ReferenceSpec::Figure8 { .. } => {
                let f = self.figure8().unwrap_or_else(Figure8::spec);
                State::at_rest(quadnav_core::Reference::sample(&f, 0.0).pos)
            }
            ReferenceSpec::Planned => State::at_rest(Vector3::from(self.file.mission.start)),
        }
    }

    /// The scenario as parsed, with the files it names (URDF, vehicle) made absolute so that the
    /// copy written into a run folder can be run from anywhere.
    pub fn resolved_file(&self) -> ScenarioFile {
        let base = self.path.parent().unwrap_or(Path::new("."));
        let absolute =
            |p: &Path| std::path::absolute(base.join(p)).unwrap_or_else(|_| base.join(p));
        let mut file = self.file.clone();
        for o in &mut file.world.obstacles {
            if let Some(u) = &o.urdf {
                o.urdf = Some(absolute(u));
            }
        }
        if file.vehicle != "cf2x" {
            file.vehicle = absolute(Path::new(&file.vehicle)).display().to_string();
        }
        file
    }

    /// Plans from `mission.start` to `mission.goal` in `world` with planner settings `cfg`, the
    /// planner's random choices drawn from `seed` (the one place every command plans).
    pub fn plan(
        &self,
        world: &World,
        cfg: &quadnav_plan::PlannerConfig,
        seed: u64,
    ) -> Result<quadnav_plan::PlanResult, quadnav_plan::PlanError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        quadnav_plan::plan_reference(
            world,
            cfg,
            self.planning_bounds,
            self.vehicle.collision_radius,
            Vector3::from(self.file.mission.start),
            Vector3::from(self.file.mission.goal),
            &mut rng,
        )
    }

    /// The scenario's configurations resolved for the assembler of `quadnav-autonomy`, handed
    /// to `f` (the crowd generator borrows the scenario).
    pub fn with_resolved<R>(&self, f: impl FnOnce(&quadnav_autonomy::Resolved<'_>) -> R) -> R {
        let people = |seed: u64| self.crowd(seed);
        let r = quadnav_autonomy::Resolved {
            vehicle: &self.vehicle,
            world: &self.world,
            planning_bounds: self.planning_bounds,
            task: match self.figure8() {
                Some(f) => quadnav_autonomy::Task::Figure8(f),
                None => quadnav_autonomy::Task::Planned,
            },
            mission: &self.file.mission,
            initial_state: self.initial_state(),
            planner: &self.file.planner,
            controller: &self.file.controller,
            sim: self.file.sim,
            perception: &self.file.perception,
            replan: &self.file.replan,
            pacing: &self.file.pacing,
            sensors: &self.file.sensors,
            wind: &self.file.wind,
            mismatch: &self.file.mismatch,
            people: &people,
        };
        f(&r)
    }

    /// The analytic figure-8, when the scenario flies one.
    pub fn figure8(&self) -> Option<Figure8> {
        match self.file.reference {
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

/// TOML text as a table: nesting bounded first (deep tables overflowed the stack), then parsed.
fn parse_table(path: &Path, text: &str) -> Result<toml::Table, ScenarioError> {
    let file = path.display().to_string();
    quadnav_core::limits::check_toml_nesting(text).map_err(|message| ScenarioError::Parse {
        file: file.clone(),
        message,
    })?;
    toml::from_str(text).map_err(|e| ScenarioError::Parse {
        file,
        message: e.to_string().trim().to_string(),
    })
}

fn build_world(file: &ScenarioFile, base: &Path) -> Result<(World, Aabb), CoreError> {
    let w = &file.world;
    let mut obstacles = Vec::new();
    let generated = w.random_boxes.as_ref().map_or(0, |rb| rb.count);
    if generated > MAX_RANDOM_BOXES {
        return Err(CoreError::invalid(
            "world.random_boxes.count",
            format!("must be ≤ {MAX_RANDOM_BOXES}, got {generated}"),
        ));
    }
    if w.obstacles.len().saturating_add(generated) > MAX_OBSTACLES {
        return Err(CoreError::invalid(
            "world.obstacles",
            format!(
                "at most {MAX_OBSTACLES} obstacles in all, got {} listed + {generated} random",
                w.obstacles.len()
            ),
        ));
    }
    for (i, o) in w.obstacles.iter().enumerate() {
        let key = format!("world.obstacles[{i}]");
        obstacles.extend(obstacle_from_spec(o, &key, base)?);
        if obstacles.len() > MAX_OBSTACLES {
            return Err(CoreError::invalid(
                key,
                format!("brings the world past {MAX_OBSTACLES} obstacles (URDF parts included)"),
            ));
        }
    }
    if let Some(rb) = &w.random_boxes {
        obstacles.extend(random_boxes(rb, &file.mission)?);
    }
    let walls = crowd_walls(&obstacles);
    for (i, p) in people_specs(file, file.seed, &walls)?
        .into_iter()
        .enumerate()
    {
        let key = format!("world.people[{i}]");
        if p.name.contains('/') {
            return Err(CoreError::invalid(
                format!("{key}.name"),
                "`/` is reserved for the parts of compound and URDF obstacles",
            ));
        }
        in_range(&format!("{key}.radius"), p.radius, 0.05, 2.0, "m")?;
        in_range(&format!("{key}.height"), p.height, 0.1, 3.0, "m")?;
        coord3(&format!("{key}.start"), [p.start[0], p.start[1], 0.0])?;
        obstacles.push(Obstacle {
            name: p.name.clone(),
            shape: Shape::Cylinder {
                radius: p.radius,
                height: p.height,
            },
            rpy: [0.0; 3],
            motion: Motion::Driven {
                position: [p.start[0], p.start[1], 0.5 * p.height],
            },
            spawn_at: None,
        });
    }
    if obstacles.len() > MAX_OBSTACLES {
        return Err(CoreError::invalid(
            "world.people",
            format!("brings the world past {MAX_OBSTACLES} obstacles"),
        ));
    }
    let bounds: Aabb = w.bounds.into();
    let world = World::new(bounds, w.ground, w.gravity, obstacles)?;
    let planning: Aabb = w.planning_bounds.map(Aabb::from).unwrap_or(bounds);
    coord3("world.planning_bounds.min", planning.min)?;
    coord3("world.planning_bounds.max", planning.max)?;
    for k in 0..3 {
        if planning.min[k] >= planning.max[k] {
            return Err(CoreError::invalid(
                "world.planning_bounds",
                "min must be below max on every axis",
            ));
        }
        if planning.min[k] < bounds.min[k] || planning.max[k] > bounds.max[k] {
            return Err(CoreError::invalid(
                "world.planning_bounds",
                format!(
                    "must lie inside world.bounds (min {:?} max {:?}): leaving those ends a run as diverged, got min {:?} max {:?}",
                    bounds.min, bounds.max, planning.min, planning.max
                ),
            ));
        }
    }
    Ok((world, planning))
}

fn obstacle_from_spec(
    o: &ObstacleSpec,
    key: &str,
    base: &Path,
) -> Result<Vec<Obstacle>, CoreError> {
    let mut parts = obstacle_parts(o, key, base)?;
    if let Some(ts) = o.spawn_at {
        in_range(&format!("{key}.spawn_at"), ts, 0.0, MAX_TIME_LIMIT, "s")?;
        for p in &mut parts {
            p.spawn_at = Some(ts);
        }
    }
    Ok(parts)
}

fn obstacle_parts(o: &ObstacleSpec, key: &str, base: &Path) -> Result<Vec<Obstacle>, CoreError> {
    if o.name.contains('/') {
        return Err(CoreError::invalid(
            format!("{key}.name"),
            "`/` is reserved for the parts of compound and URDF obstacles (`desk/top`)",
        ));
    }
    for k in 0..3 {
        in_range(&format!("{key}.rpy[{k}]"), o.rpy[k], -1e3, 1e3, "rad")?;
    }
    match (&o.shape, &o.urdf) {
        (Some(_), Some(_)) => {
            return Err(CoreError::invalid(
                key,
                "give either `shape` or `urdf`, not both",
            ))
        }
        (None, None) => {
            return Err(CoreError::invalid(
                key,
                "needs `shape` (box, cylinder, sphere) or `urdf`",
            ))
        }
        _ => {}
    }
    let motion = match (&o.position, &o.motion) {
        (Some(_), Some(_)) => {
            return Err(CoreError::invalid(
                key,
                "give either `position` or `motion`, not both",
            ))
        }
        (None, None) => {
            return Err(CoreError::invalid(
                key,
                "needs `position` (fixed) or `motion` (moving)",
            ))
        }
        (Some(p), None) => Motion::Fixed {
            position: coord3(&format!("{key}.position"), *p)?,
        },
        (None, Some(m)) => m.clone(),
    };
    if let Some(urdf) = &o.urdf {
        let Motion::Fixed { position } = motion else {
            return Err(CoreError::invalid(
                format!("{key}.motion"),
                "URDF obstacles must be fixed (use `position`)",
            ));
        };
        let placement = Isometry3::from_parts(
            Translation3::from(Vector3::from(position)),
            UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
        );
        return load_urdf(&base.join(urdf), &o.name, placement);
    }
    if o.shape == Some(ShapeKind::Compound) {
        return compound(o, key, motion);
    }
    if o.parts.is_some() {
        return Err(CoreError::invalid(
            format!("{key}.parts"),
            "only `shape = \"compound\"` obstacles have parts",
        ));
    }
    let Some(kind) = o.shape else {
        return Err(CoreError::invalid(key, "needs `shape`"));
    };
    let shape = primitive(kind, o.size, o.radius, o.height, key)?;
    Ok(vec![Obstacle {
        spawn_at: None,
        name: o.name.clone(),
        shape,
        rpy: o.rpy,
        motion,
    }])
}

/// The primitive `kind` with its sizes; errors name `key.size` etc., and sizes that do not
/// apply to the shape.
fn primitive(
    kind: ShapeKind,
    size: Option<[f64; 3]>,
    radius: Option<f64>,
    height: Option<f64>,
    key: &str,
) -> Result<Shape, CoreError> {
    let need = |v: Option<f64>, what: &str| {
        v.ok_or_else(|| CoreError::invalid(format!("{key}.{what}"), "missing"))
    };
    let shape = match kind {
        ShapeKind::Box => Shape::Box {
            size: size.ok_or_else(|| CoreError::invalid(format!("{key}.size"), "missing"))?,
        },
        ShapeKind::Cylinder => Shape::Cylinder {
            radius: need(radius, "radius")?,
            height: need(height, "height")?,
        },
        ShapeKind::Sphere => Shape::Sphere {
            radius: need(radius, "radius")?,
        },
        ShapeKind::Compound => {
            return Err(CoreError::invalid(
                format!("{key}.shape"),
                "a part cannot itself be a compound",
            ))
        }
    };
    let given = [
        ("size", size.is_some()),
        ("radius", radius.is_some()),
        ("height", height.is_some()),
    ];
    let applies = |k: &str| match shape {
        Shape::Box { .. } => k == "size",
        Shape::Cylinder { .. } => k != "size",
        Shape::Sphere { .. } => k == "radius",
    };
    if let Some((k, _)) = given.iter().find(|(k, set)| *set && !applies(k)) {
        return Err(CoreError::invalid(
            format!("{key}.{k}"),
            "does not apply to this shape",
        ));
    }
    shape.validate(key)?;
    Ok(shape)
}

/// The parts of compound obstacle `o` as obstacles named `name/part`, each placed by the
/// compound's pose (its `position` or `motion`, and `rpy`) and moving with it.
fn compound(o: &ObstacleSpec, key: &str, motion: Motion) -> Result<Vec<Obstacle>, CoreError> {
    if o.name.is_empty() {
        return Err(CoreError::invalid(
            format!("{key}.name"),
            "must not be empty",
        ));
    }
    for (what, set) in [
        ("size", o.size.is_some()),
        ("radius", o.radius.is_some()),
        ("height", o.height.is_some()),
    ] {
        if set {
            return Err(CoreError::invalid(
                format!("{key}.{what}"),
                "a compound's sizes are given per part",
            ));
        }
    }
    let parts = match &o.parts {
        Some(p) if !p.is_empty() => p,
        _ => {
            return Err(CoreError::invalid(
                format!("{key}.parts"),
                "a compound needs at least one part",
            ))
        }
    };
    if parts.len() > MAX_PARTS {
        return Err(CoreError::invalid(
            format!("{key}.parts"),
            format!("at most {MAX_PARTS} parts, got {}", parts.len()),
        ));
    }
    let frame = UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]);
    let mut out = Vec::with_capacity(parts.len());
    for (j, p) in parts.iter().enumerate() {
        let pkey = format!("{key}.parts[{j}]");
        let label = p.name.clone().unwrap_or_else(|| j.to_string());
        if label.is_empty() || label.contains('/') {
            return Err(CoreError::invalid(
                format!("{pkey}.name"),
                "must be non-empty and without `/`",
            ));
        }
        coord3(&format!("{pkey}.offset"), p.offset)?;
        for k in 0..3 {
            in_range(&format!("{pkey}.rpy[{k}]"), p.rpy[k], -1e3, 1e3, "rad")?;
        }
        let shape = primitive(p.shape, p.size, p.radius, p.height, &pkey)?;
        let offset = frame * Vector3::from(p.offset);
        let rot = frame * UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
        let (r, pi, y) = rot.euler_angles();
        out.push(Obstacle {
            spawn_at: None,
            name: format!("{}/{label}", o.name),
            shape,
            rpy: [r, pi, y],
            motion: motion.translated(&offset),
        });
    }
    Ok(out)
}

/// Largest `world.random_boxes.count` accepted.
const MAX_RANDOM_BOXES: usize = 10_000;

fn random_boxes(rb: &RandomBoxes, mission: &MissionSpec) -> Result<Vec<Obstacle>, CoreError> {
    let key = "world.random_boxes";
    if rb.count > MAX_RANDOM_BOXES {
        return Err(CoreError::invalid(
            format!("{key}.count"),
            format!("must be ≤ {MAX_RANDOM_BOXES}, got {}", rb.count),
        ));
    }
    for k in 0..3 {
        positive(&format!("{key}.size_min[{k}]"), rb.size_min[k])?;
        in_range(
            &format!("{key}.size_max[{k}]"),
            rb.size_max[k],
            0.0,
            MAX_SIZE,
            "m",
        )?;
        positive(&format!("{key}.size_max[{k}]"), rb.size_max[k])?;
        if rb.size_min[k] > rb.size_max[k] {
            return Err(CoreError::invalid(
                format!("{key}.size_max[{k}]"),
                "must be >= size_min",
            ));
        }
    }
    in_range(
        &format!("{key}.keep_clear"),
        rb.keep_clear,
        0.0,
        MAX_SIZE,
        "m",
    )?;
    in_range(
        &format!("{key}.cylinder_fraction"),
        rb.cylinder_fraction,
        0.0,
        1.0,
        "",
    )?;
    coord3(&format!("{key}.region.min"), rb.region.min)?;
    coord3(&format!("{key}.region.max"), rb.region.max)?;
    for k in 0..2 {
        if rb.region.min[k] >= rb.region.max[k] {
            return Err(CoreError::invalid(
                format!("{key}.region"),
                "min must be below max in x and y",
            ));
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(rb.seed);
    let clear = [Vector3::from(mission.start), Vector3::from(mission.goal)];
    let mut out = Vec::with_capacity(rb.count);
    let mut attempts = 0usize;
    while out.len() < rb.count {
        attempts += 1;
        if attempts > 1000 * rb.count.max(1) {
            return Err(CoreError::invalid(
                format!("{key}.count"),
                format!(
                    "could only place {} of {} boxes away from start and goal",
                    out.len(),
                    rb.count
                ),
            ));
        }
        let size = [0, 1, 2].map(|k| rng.gen_range(rb.size_min[k]..=rb.size_max[k]));
        let x = rng.gen_range(rb.region.min[0]..rb.region.max[0]);
        let y = rng.gen_range(rb.region.min[1]..rb.region.max[1]);
        // Drawn only when pillars are asked for, so box-only rooms keep their old layout.
        let pillar = rb.cylinder_fraction > 0.0 && rng.gen::<f64>() < rb.cylinder_fraction;
        let half = if pillar {
            let r = 0.5 * size[0].min(size[1]);
            [r, r]
        } else {
            [size[0] / 2.0, size[1] / 2.0]
        };
        let aabb = Aabb::new(
            [x - half[0], y - half[1], 0.0],
            [x + half[0], y + half[1], size[2]],
        );
        if clear
            .iter()
            .any(|p| aabb.distance_to_point(p) < rb.keep_clear)
        {
            continue;
        }
        let k = out.len() + 1;
        let (name, shape) = if pillar {
            (
                format!("pillar_{k}"),
                Shape::Cylinder {
                    radius: half[0],
                    height: size[2],
                },
            )
        } else {
            (format!("box_{k}"), Shape::Box { size })
        };
        out.push(Obstacle::fixed(name, shape, [x, y, size[2] / 2.0]));
    }
    Ok(out)
}

/// The runner calls the controller once per plant step: the attitude loop must run at the plant
/// rate and the outer loops every whole number of plant steps.
fn validate_rates(file: &ScenarioFile) -> Result<(), CoreError> {
    let dt = file.sim.dt;
    let c = &file.controller;
    let att = 1.0 / c.attitude.rate_hz;
    if ((att - dt) / dt).abs() > 1e-9 {
        return Err(CoreError::invalid(
            "controller.attitude.rate_hz",
            format!(
                "must equal the plant rate 1/sim.dt = {:.3} Hz, got {}",
                1.0 / dt,
                c.attitude.rate_hz
            ),
        ));
    }
    for (key, rate) in [
        ("controller.mpc.rate_hz", c.mpc.rate_hz),
        ("controller.pid.rate_hz", c.pid.rate_hz),
    ] {
        let steps = 1.0 / rate / dt;
        if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
            return Err(CoreError::invalid(
                key,
                format!("its period must be a whole number of plant steps (sim.dt = {dt} s), got {rate} Hz"),
            ));
        }
    }
    Ok(())
}

fn validate_mission(
    file: &ScenarioFile,
    world: &World,
    planning: &Aabb,
    vehicle: &Vehicle,
) -> Result<(), CoreError> {
    let m = &file.mission;
    coord3("mission.start", m.start)?;
    coord3("mission.goal", m.goal)?;
    in_range(
        "mission.goal_tolerance",
        m.goal_tolerance,
        1e-4,
        MAX_SIZE,
        "m",
    )?;
    in_range("mission.goal_speed", m.goal_speed, 1e-4, 100.0, "m/s")?;
    positive("mission.time_limit", m.time_limit)?;
    if m.time_limit > MAX_TIME_LIMIT {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!("must be ≤ {MAX_TIME_LIMIT} s, got {}", m.time_limit),
        ));
    }
    in_range(
        "mission.takeoff_zone_radius",
        m.takeoff_zone_radius,
        0.0,
        MAX_SIZE,
        "m",
    )?;
    if let ReferenceSpec::Figure8 { .. } = file.reference {
        return validate_figure8(file, world, vehicle);
    }
    let (start, goal) = (Vector3::from(m.start), Vector3::from(m.goal));
    let gap = (goal - start).norm();
    if gap <= m.goal_tolerance {
        return Err(CoreError::invalid(
            "mission.goal",
            format!(
                "{:?} is {gap:.3} m from mission.start, within mission.goal_tolerance = {} m: nothing to fly",
                m.goal, m.goal_tolerance
            ),
        ));
    }
    let points = [("mission.start", m.start), ("mission.goal", m.goal)];
    let flight = world.bounds();
    let inflate = vehicle.collision_radius + file.planner.margin;
    let planners_view =
        quadnav_plan::make_validity(file.planner.obstacles, world, *planning, inflate);
    for (key, p) in points {
        let v = Vector3::from(p);
        if !flight.contains(&v) {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{p:?} is outside world.bounds min {:?} max {:?} (leaving them ends a run as diverged)",
                    flight.min, flight.max
                ),
            ));
        }
        if !planning.contains(&v) {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{p:?} is outside the planning bounds min {:?} max {:?}",
                    planning.min, planning.max
                ),
            ));
        }
        // Moving obstacles are checked where they are at t = 0.
        if let Some(id) = world.contact(0.0, &State::at_rest(v), vehicle)? {
            return Err(CoreError::invalid(
                key,
                format!("{p:?} is inside obstacle `{}`", world.name(id)),
            ));
        }
        // What the planners will say of it (their obstacle model: inflated boxes or shapes).
        if let Some(why) = planners_view.why_invalid(&v) {
            return Err(CoreError::invalid(key, format!("{p:?} {why}")));
        }
    }
    Ok(())
}

/// Points at which the figure-8 is checked against the bounds and the obstacles before a run.
const FIGURE8_CHECK_SAMPLES: usize = 2000;
/// Fastest figure-8 accepted (peak speed), m/s.
const MAX_FIGURE8_SPEED: f64 = 20.0;
/// Most planner extension steps across the planning bounds' diagonal.
const MAX_STEPS_ACROSS: f64 = 1.0e4;
/// Most plant steps in one run (`mission.time_limit` / `sim.dt`): ~1 s of CPU per 10⁶.
const MAX_PLANT_STEPS: f64 = 2.0e6;
/// Most control steps (recorded samples) in one run (`mission.time_limit` × the outer rate):
/// each sample is ~230 B in memory and a CSV row.
const MAX_CONTROL_STEPS: f64 = 5.0e5;

/// Work a run will do, and numerical stability, checked before it starts.
fn validate_work(
    file: &ScenarioFile,
    vehicle: &Vehicle,
    world: &World,
    planning: &Aabb,
) -> Result<(), CoreError> {
    let m = &file.mission;
    let dt = file.sim.dt;
    let plant_steps = m.time_limit / dt;
    if plant_steps > MAX_PLANT_STEPS {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!(
                "{} s at sim.dt = {dt} s is {plant_steps:.3e} plant steps, more than {MAX_PLANT_STEPS:e}",
                m.time_limit
            ),
        ));
    }
    let c = &file.controller;
    let rate = c.mpc.rate_hz.max(c.pid.rate_hz);
    let control_steps = m.time_limit * rate;
    if control_steps > MAX_CONTROL_STEPS {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!(
                "{} s at the outer loop's {rate} Hz is {control_steps:.3e} control steps, more than {MAX_CONTROL_STEPS:e}",
                m.time_limit
            ),
        ));
    }
    // The motor speed at this gravity, not only at cf2x's 9.8 m/s².
    let max_rpm = vehicle.max_rpm(world.gravity());
    if !(max_rpm.is_finite() && max_rpm <= 1e6) {
        return Err(CoreError::invalid(
            "world.gravity",
            format!(
                "{} m/s² asks {max_rpm:.3e} RPM of the vehicle's rotors (at most 1e6)",
                world.gravity()
            ),
        ));
    }
    // RK4 is stable for h·λ up to ~2.8: keep the stiff parts well inside it.
    if file.sim.motor_lag && dt > vehicle.motor_time_constant {
        return Err(CoreError::invalid(
            "vehicle.motor_time_constant",
            format!(
                "{} s is shorter than sim.dt = {dt} s: the motor lag would make the integration unstable (use a smaller sim.dt or switch sim.motor_lag off)",
                vehicle.motor_time_constant
            ),
        ));
    }
    if file.sim.drag {
        let omega_sum = 4.0 * vehicle.max_rpm(world.gravity()) * 2.0 * std::f64::consts::PI / 60.0;
        let rate = vehicle.drag_xy.max(vehicle.drag_z) * omega_sum / vehicle.mass;
        if rate * dt > 1.0 {
            return Err(CoreError::invalid(
                "vehicle.drag_xy",
                format!(
                    "rotor drag decays velocity at {rate:.3e} 1/s, too stiff for sim.dt = {dt} s"
                ),
            ));
        }
    }
    let p = &file.planner;
    // A tree extended in steps far smaller than the region grows long straight chains (RRT-
    // Connect adds one node per step), which make its kd-tree degenerate: bound the steps needed
    // to cross the planning bounds.
    let diagonal = Vector3::from(planning.max) - Vector3::from(planning.min);
    for (key, step) in [
        ("planner.rrt.step", p.rrt.step),
        ("planner.rrt_connect.step", p.rrt_connect.step),
        ("planner.rrt_star.step", p.rrt_star.step),
    ] {
        let steps = diagonal.norm() / step;
        if steps > MAX_STEPS_ACROSS {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{step} m needs {steps:.3e} steps to cross the {:.1} m planning bounds, more than {MAX_STEPS_ACROSS:e}",
                    diagonal.norm()
                ),
            ));
        }
    }
    // A grid coarser than the planning region has no usable cell.
    if matches!(
        p.algorithm,
        quadnav_plan::Algorithm::Prm | quadnav_plan::Algorithm::Astar
    ) {
        let smallest = (0..3)
            .map(|k| planning.max[k] - planning.min[k])
            .fold(f64::INFINITY, f64::min);
        if p.grid.resolution > smallest {
            return Err(CoreError::invalid(
                "planner.grid.resolution",
                format!(
                    "{} m is larger than the planning bounds' smallest extent {smallest} m",
                    p.grid.resolution
                ),
            ));
        }
    }
    Ok(())
}

/// The figure-8's parameters in range, and its whole curve (one period suffices: it repeats)
/// inside the flight bounds and clear of every obstacle, moving ones where they are then.
fn validate_figure8(
    file: &ScenarioFile,
    world: &World,
    vehicle: &Vehicle,
) -> Result<(), CoreError> {
    let ReferenceSpec::Figure8 {
        amplitude,
        period,
        height,
        center,
        hover_time,
        flight_time,
    } = file.reference
    else {
        return Ok(());
    };
    let m = &file.mission;
    in_range("reference.amplitude", amplitude, 1e-3, MAX_COORD, "m")?;
    in_range("reference.period", period, 0.1, 1e4, "s")?;
    in_range("reference.height", height, -MAX_COORD, MAX_COORD, "m")?;
    positive("reference.height", height)?;
    in_range("reference.center[0]", center[0], -MAX_COORD, MAX_COORD, "m")?;
    in_range("reference.center[1]", center[1], -MAX_COORD, MAX_COORD, "m")?;
    in_range("reference.hover_time", hover_time, 0.0, MAX_TIME_LIMIT, "s")?;
    in_range(
        "reference.flight_time",
        flight_time,
        1e-3,
        MAX_TIME_LIMIT,
        "s",
    )?;
    non_negative("reference.hover_time", hover_time)?;
    if m.time_limit <= hover_time {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!(
                "{} s ends before the figure-8 starts (reference.hover_time = {hover_time} s)",
                m.time_limit
            ),
        ));
    }
    let curve = Figure8 {
        amplitude,
        period,
        height,
        center,
        hover_time,
        flight_time,
    };
    // Peak speed of the curve: |ṗ| ≤ Aω·√(1 + 1) (x = A sin ωt, y = A/2 sin 2ωt).
    let omega = 2.0 * std::f64::consts::PI / period;
    let peak = amplitude * omega * 2f64.sqrt();
    if peak > MAX_FIGURE8_SPEED {
        return Err(CoreError::invalid(
            "reference.period",
            format!(
                "with amplitude {amplitude} m the figure-8 peaks near {peak:.1} m/s, faster than {MAX_FIGURE8_SPEED} m/s"
            ),
        ));
    }
    // The hover point, then one period of the curve itself (it repeats).
    let span = flight_time.min(period);
    let bounds = world.bounds();
    for k in 0..=FIGURE8_CHECK_SAMPLES + 1 {
        let t = if k == 0 {
            0.0
        } else {
            hover_time + span * (k - 1) as f64 / FIGURE8_CHECK_SAMPLES as f64
        };
        let p = quadnav_core::Reference::sample(&curve, t).pos;
        let r = vehicle.collision_radius;
        let inside = (0..3).all(|i| p[i] - r >= bounds.min[i] && p[i] + r <= bounds.max[i]);
        if !inside {
            return Err(CoreError::invalid(
                "reference",
                format!(
                    "the figure-8 leaves world.bounds (min {:?} max {:?}) at t = {t:.2} s, at ({:.2}, {:.2}, {:.2}) m: check amplitude, center and height",
                    bounds.min, bounds.max, p.x, p.y, p.z
                ),
            ));
        }
        if let Some(id) = world.contact(t, &State::at_rest(p), vehicle)? {
            return Err(CoreError::invalid(
                "reference",
                format!(
                    "the figure-8 passes through obstacle `{}` at t = {t:.2} s, at ({:.2}, {:.2}, {:.2}) m",
                    world.name(id),
                    p.x,
                    p.y,
                    p.z
                ),
            ));
        }
    }
    Ok(())
}

/// Planner settings that only make sense against the mission: a goal tolerance that already
/// holds at the start would deliver a path of one point.
fn validate_against_mission(file: &ScenarioFile) -> Result<(), CoreError> {
    if !matches!(file.reference, ReferenceSpec::Planned) {
        return Ok(());
    }
    let m = &file.mission;
    let gap = (Vector3::from(m.goal) - Vector3::from(m.start)).norm();
    let p = &file.planner;
    let tolerance = match p.algorithm {
        quadnav_plan::Algorithm::Rrt => Some(("planner.rrt.goal_tolerance", p.rrt.goal_tolerance)),
        quadnav_plan::Algorithm::RrtStar => {
            Some(("planner.rrt_star.goal_tolerance", p.rrt_star.goal_tolerance))
        }
        _ => None,
    };
    if let Some((key, tol)) = tolerance {
        if tol >= gap {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{tol} m is not below the start–goal distance {gap:.3} m: the start itself would count as reaching the goal"
                ),
            ));
        }
    }
    Ok(())
}

/// Most future positions the `oracle` prediction may keep for the people of one episode
/// (24 bytes each).
const MAX_ORACLE_SAMPLES: f64 = 5e6;

/// Static obstacles reaching below this height (m) are walls to the people.
const PEOPLE_WALL_TOP: f64 = 1.5;
/// Stream of the episode seed the generated people's starts and door orders are drawn from.
const CROWD_START_STREAM: u64 = 4;
/// Draws of a generated person's start before giving up.
const START_TRIES: usize = 1000;

/// The people's walls: the x–y footprints of the static obstacles that reach below
/// [`PEOPLE_WALL_TOP`].
fn crowd_walls(obstacles: &[Obstacle]) -> Vec<quadnav_sim::Wall2> {
    obstacles
        .iter()
        .filter(|o| o.is_static())
        .filter_map(|o| {
            let Motion::Fixed { position } = o.motion else {
                return None;
            };
            let he = o.half_extents();
            (position[2] - he.z < PEOPLE_WALL_TOP).then(|| {
                quadnav_sim::Wall2::new(
                    [position[0] - he.x, position[1] - he.y],
                    [position[0] + he.x, position[1] + he.y],
                )
            })
        })
        .collect()
}

/// The scenario's people: the listed ones, then the generated ones with starts and door orders
/// drawn from `seed`.
fn people_specs(
    file: &ScenarioFile,
    seed: u64,
    walls: &[quadnav_sim::Wall2],
) -> Result<Vec<PersonToml>, CoreError> {
    let mut people = file.world.people.clone();
    let Some(g) = &file.world.crowd.generate else {
        return Ok(people);
    };
    let key = "world.crowd.generate";
    if g.count > 256 {
        return Err(CoreError::invalid(
            format!("{key}.count"),
            format!("at most 256 generated people, got {}", g.count),
        ));
    }
    if g.doors.len() < 2 {
        return Err(CoreError::invalid(
            format!("{key}.doors"),
            "needs at least two doors to walk between",
        ));
    }
    for (i, d) in g.doors.iter().enumerate() {
        coord3(&format!("{key}.doors[{i}]"), [d[0], d[1], 0.0])?;
    }
    coord3(
        &format!("{key}.region_min"),
        [g.region_min[0], g.region_min[1], 0.0],
    )?;
    coord3(
        &format!("{key}.region_max"),
        [g.region_max[0], g.region_max[1], 0.0],
    )?;
    if g.region_min[0] >= g.region_max[0] || g.region_min[1] >= g.region_max[1] {
        return Err(CoreError::invalid(
            format!("{key}.region_min"),
            "must be below region_max on both axes",
        ));
    }
    in_range(&format!("{key}.height_min"), g.height_min, 0.1, 3.0, "m")?;
    in_range(
        &format!("{key}.height_max"),
        g.height_max,
        g.height_min,
        3.0,
        "m",
    )?;
    in_range(&format!("{key}.radius"), g.radius, 0.05, 2.0, "m")?;
    in_range(&format!("{key}.speed_mean"), g.speed_mean, 0.1, 3.0, "m/s")?;
    in_range(&format!("{key}.speed_std"), g.speed_std, 0.0, 2.0, "m/s")?;
    in_range(&format!("{key}.keep_clear"), g.keep_clear, 0.0, 100.0, "m")?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(CROWD_START_STREAM);
    let mission = [file.mission.start, file.mission.goal];
    let golden = 0.618_033_988_749_894_9;
    for k in 0..g.count {
        let mut start = None;
        for _ in 0..START_TRIES {
            let p = [
                rng.gen_range(g.region_min[0]..g.region_max[0]),
                rng.gen_range(g.region_min[1]..g.region_max[1]),
            ];
            let clear_of_walls = walls.iter().all(|w| w.distance(p) > g.radius + 0.1);
            let clear_of_mission = mission
                .iter()
                .all(|m| (m[0] - p[0]).hypot(m[1] - p[1]) > g.keep_clear);
            let clear_of_people = people.iter().all(|q: &PersonToml| {
                (q.start[0] - p[0]).hypot(q.start[1] - p[1]) > q.radius + g.radius + 0.1
            });
            if clear_of_walls && clear_of_mission && clear_of_people {
                start = Some(p);
                break;
            }
        }
        let Some(start) = start else {
            return Err(CoreError::invalid(
                format!("{key}.count"),
                format!("found no free start for person {k} in {START_TRIES} draws: the region is too crowded"),
            ));
        };
        let first = rng.gen_range(0..g.doors.len());
        let goals: Vec<[f64; 2]> = (0..g.doors.len())
            .map(|d| g.doors[(first + d) % g.doors.len()])
            .collect();
        let frac = ((k as f64 + 0.5) * golden).fract();
        people.push(PersonToml {
            name: format!("person_{k}"),
            start,
            radius: g.radius,
            height: g.height_min + (g.height_max - g.height_min) * frac,
            reacts: g.reacts,
            model: quadnav_sim::WalkModel::SocialForce {
                goals,
                speed_mean: g.speed_mean,
                speed_std: g.speed_std,
            },
        });
    }
    Ok(people)
}

impl Scenario {
    /// The people of an episode drawn from `seed` (generated starts, walking noise), with the
    /// world index of each person's obstacle; `(None, [])` without people.
    pub fn crowd(&self, seed: u64) -> Result<(Option<quadnav_sim::Crowd>, Vec<usize>), CoreError> {
        let walls = crowd_walls(self.world.obstacles());
        let specs = people_specs(&self.file, seed, &walls)?;
        if specs.is_empty() {
            return Ok((None, Vec::new()));
        }
        let mut indices = Vec::with_capacity(specs.len());
        for p in &specs {
            let i = self
                .world
                .obstacles()
                .iter()
                .position(|o| o.name == p.name)
                .ok_or_else(|| {
                    CoreError::invalid("world.people", format!("`{}` is not in the world", p.name))
                })?;
            indices.push(i);
        }
        let b = self.world.bounds();
        let crowd = quadnav_sim::Crowd::new(
            specs
                .into_iter()
                .map(|p| quadnav_sim::PersonSpec {
                    start: p.start,
                    radius: p.radius,
                    model: p.model,
                    reacts: p.reacts,
                })
                .collect(),
            walls,
            [b.min[0], b.min[1]],
            [b.max[0], b.max[1]],
            self.file.world.crowd.params,
            seed,
        )
        .map_err(|e| {
            let key = if e.key.starts_with("params") {
                format!("world.crowd.{}", e.key)
            } else {
                format!("world.{}", e.key)
            };
            CoreError::invalid(key, e.reason.clone())
        })?;
        Ok((Some(crowd), indices))
    }

    /// World indices of the people: every obstacle that moves (scripted or walking).
    pub fn people_indices(&self, world: &World) -> Vec<usize> {
        (0..world.obstacles().len())
            .filter(|&i| !world.obstacles()[i].motion.is_fixed())
            .collect()
    }
}

/// The unit of scenario key `key` (dotted, as `--set` and `--vary` take it), read from the
/// tables of `docs/scenario-format.md` and `docs/sensing.md` (compiled in, so the docs stay the
/// one source): "–" for numbers without unit, `None` for a key the tables do not list.
pub fn unit_of(key: &str) -> Option<&'static str> {
    static UNITS: std::sync::OnceLock<std::collections::HashMap<String, &'static str>> =
        std::sync::OnceLock::new();
    UNITS
        .get_or_init(|| {
            let mut units = unit_tables(include_str!("../../../docs/scenario-format.md"), "");
            units.extend(unit_tables(
                include_str!("../../../docs/sensing.md"),
                "sensors",
            ));
            units
        })
        .get(key)
        .copied()
}

/// `prefix.key → unit` from the Markdown tables of `doc` whose header has a `unit` column; the
/// prefix is the table named (`` `[planner.rrt]` ``) by the nearest heading or line above the
/// table, or `default_prefix` (after a heading that names none).
fn unit_tables(
    doc: &'static str,
    default_prefix: &str,
) -> std::collections::HashMap<String, &'static str> {
    let mut out = std::collections::HashMap::new();
    let mut prefix = default_prefix.to_string();
    let mut unit_col: Option<usize> = None;
    for line in doc.lines() {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if !line.starts_with('|') {
            unit_col = None;
            // A heading or a line naming a table: `[name]` or `[[name]]` in backticks.
            let named = line.split('`').nth(1).filter(|s| s.starts_with('['));
            if line.starts_with('#') || (named.is_some() && line.trim().starts_with('`')) {
                prefix = match named {
                    Some(n) => n.trim_matches(|c| c == '[' || c == ']').to_string(),
                    None => default_prefix.to_string(),
                };
            }
            continue;
        }
        if cells.first() == Some(&"key") {
            unit_col = cells.iter().position(|c| *c == "unit");
            continue;
        }
        let (Some(col), Some(key)) = (unit_col, cells.first()) else {
            continue;
        };
        let (Some(key), Some(unit)) = (
            key.strip_prefix('`').and_then(|k| k.strip_suffix('`')),
            cells.get(col),
        ) else {
            continue;
        };
        if key.starts_with('[') || unit.is_empty() {
            continue;
        }
        let full = if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        };
        out.insert(full, *unit);
    }
    out
}

#[cfg(test)]
mod unit_tests {
    use super::unit_of;

    #[test]
    fn units_come_from_the_format_tables() {
        assert_eq!(unit_of("controller.mpc.obstacle_margin"), Some("m"));
        assert_eq!(unit_of("controller.mpc.rate_hz"), Some("Hz"));
        assert_eq!(unit_of("planner.rrt.step"), Some("m"));
        assert_eq!(unit_of("planner.time_limit"), Some("s"));
        assert_eq!(unit_of("perception.latency"), Some("s"));
        assert_eq!(unit_of("perception.dropout"), Some("–"));
        assert_eq!(unit_of("sensors.imu.gyro_noise"), Some("rad/s/√Hz"));
        assert_eq!(unit_of("controller.mpc.no_such_key"), None);
    }
}
