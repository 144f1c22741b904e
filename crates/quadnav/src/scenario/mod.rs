//! Scenario files (TOML): the one description of an experiment — seed, vehicle, world, mission,
//! reference, planner, controller, simulation — parsed into plain structs that reject unknown
//! keys, validated with errors that name the file and the key, and resolved into a [`World`].

use std::path::Path;

use nalgebra::Vector3;
use quadnav_core::error::positive;
use quadnav_core::limits::{in_range, read_text_capped};
use quadnav_core::{CoreError, Figure8, Motion, State, Vehicle, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use thiserror::Error;

mod people;
mod schema;
mod units;
mod validate;
mod world;

pub use schema::*;
pub use units::unit_of;

use people::MAX_ORACLE_SAMPLES;
use validate::{validate_against_mission, validate_mission, validate_rates, validate_work};
use world::build_world;

/// Why a scenario was rejected. Displayed as `file: key: problem`.
#[derive(Debug, Error)]
#[non_exhaustive]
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
    /// The planner settings are impossible.
    #[error("{file}: {source}")]
    Planner {
        /// The scenario file.
        file: String,
        /// What and where.
        source: Box<quadnav_plan::PlanError>,
    },
    /// The controller settings are impossible, or a controller cannot be built from them.
    #[error("{file}: {source}")]
    Controller {
        /// The scenario file.
        file: String,
        /// What and where.
        source: Box<quadnav_control::ControlError>,
    },
}

impl ScenarioError {
    /// The configuration error inside, when the rejection is about one key's value.
    pub fn config(&self) -> Option<&quadnav_core::ConfigError> {
        match self {
            Self::Invalid { source, .. } => source.config(),
            Self::Planner { source, .. } => match source.as_ref() {
                quadnav_plan::PlanError::Config(c) => Some(c),
                _ => None,
            },
            Self::Controller { source, .. } => match source.as_ref() {
                quadnav_control::ControlError::Config(c) => Some(c),
                _ => None,
            },
            _ => None,
        }
    }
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
            .map_err(|source| ScenarioError::Planner {
                file: name.clone(),
                source: Box::new(source),
            })?;
        file.controller
            .validate()
            .map_err(|source| ScenarioError::Controller {
                file: name.clone(),
                source: Box::new(source),
            })?;
        validate_against_mission(&file).map_err(invalid)?;
        positive("sim.dt", file.sim.dt).map_err(|e| invalid(e.into()))?;
        in_range("sim.dt", file.sim.dt, 1e-5, 0.05, "s").map_err(|e| invalid(e.into()))?;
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
        in_range("sim.actuator_delay", file.sim.actuator_delay, 0.0, 0.5, "s")
            .map_err(|e| invalid(e.into()))?;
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
        // People first: a crowd that cannot be built is the file's error, not a controller's.
        scn.crowd(scn.file.seed).map_err(invalid)?;
        scn.with_resolved(|r| r.check_controllers(scn.file.seed))
            .map_err(|source| ScenarioError::Controller {
                file: name.clone(),
                source: Box::new(source),
            })?;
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
        self.file.reference.figure8()
    }
}

/// TOML text as a table: nesting bounded first (deep tables overflowed the stack), then parsed.
pub(crate) fn parse_table(path: &Path, text: &str) -> Result<toml::Table, ScenarioError> {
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
