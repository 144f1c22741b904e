//! The one assembler: from a scenario's resolved configurations to an [`Episode`] ready to fly —
//! the episode's world (phases drawn from the seed), the plan, the scene with its people, the
//! autonomy (controller, perception with oracle futures where the prediction asks for them,
//! replanner, pacing), the plant with its model mismatch, the sensing and the wind, and the
//! rules. `quadnav run`, sweeps, `serve` and the Gym environments all build through here.
//!
//! Seeds: every random choice of an episode flows from its seed, each on its own stream — the
//! planner 0, the moving obstacles' phases 1, the Gym environments' obstacle jitter 2, the
//! people, the mismatch, the wind and the sensors on streams of their own (`quadnav_sim::noise`).

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_control::{
    build_controller, ControlError, Controller, ControllerConfig, ControllerKind, PredictionModel,
};
use quadnav_core::{Aabb, CoreError, Figure8, Motion, Reference, State, Tracked, Vehicle, World};
use quadnav_plan::{PlanError, PlanResult, PlannerConfig};
use quadnav_sim::mismatch::{Mismatch, MismatchConfig};
use quadnav_sim::sensors::SensorsConfig;
use quadnav_sim::wind::{Wind, WindConfig};
use quadnav_sim::{Crowd, Plant, PlantConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::autonomy::Autonomy;
use crate::client::ClientLoop;
use crate::episode::{Episode, EpisodeError, EpisodeRules, Goal};
use crate::estimation::Sensing;
use crate::pacing::PacingConfig;
use crate::perception::{Perception, PerceptionConfig};
use crate::replan::{PathReplanner, ReplanConfig, Replanner};
use crate::scene::Scene;

/// Why an episode could not be assembled or flown (bad configuration, planner failure).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RunError {
    /// The planner found no path within its budget (or rejected the problem).
    #[error("planning failed: {0}")]
    Plan(#[from] PlanError),
    /// The controller could not be built.
    #[error("controller: {0}")]
    Control(#[from] ControlError),
    /// The world could not be rebuilt with new phases.
    #[error("world: {0}")]
    World(#[from] CoreError),
    /// The loop could not go on (a world query failed).
    #[error("episode: {0}")]
    Episode(#[from] EpisodeError),
}

/// `[mission]`: where the flight starts and ends. `start` and `goal` are required whenever the
/// table is given (and the table is required for a planned reference).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionSpec {
    /// Start position (hovering at rest), m.
    pub start: [f64; 3],
    /// Goal position, m (planned references).
    pub goal: [f64; 3],
    /// Goal reached within this distance, m. Default 0.1.
    #[serde(default = "default_goal_tolerance")]
    pub goal_tolerance: f64,
    /// … and below this speed, m/s. Default 0.2.
    #[serde(default = "default_goal_speed")]
    pub goal_speed: f64,
    /// Run ends after this simulated time, s. Default 60.
    #[serde(default = "default_time_limit")]
    pub time_limit: f64,
    /// Ground contacts within this horizontal distance of start or goal are take-off / landing,
    /// not collisions, m. Default 0.3.
    #[serde(default = "default_takeoff_zone")]
    pub takeoff_zone_radius: f64,
}

fn default_goal_tolerance() -> f64 {
    0.1
}
fn default_goal_speed() -> f64 {
    0.2
}
fn default_time_limit() -> f64 {
    60.0
}
fn default_takeoff_zone() -> f64 {
    0.3
}

impl Default for MissionSpec {
    fn default() -> Self {
        Self {
            start: [0.0, 0.0, 1.0],
            goal: [0.0, 0.0, 1.0],
            goal_tolerance: default_goal_tolerance(),
            goal_speed: default_goal_speed(),
            time_limit: default_time_limit(),
            takeoff_zone_radius: default_takeoff_zone(),
        }
    }
}

/// What the drone flies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Task {
    /// The analytic figure-8, flown to its end.
    Figure8(Figure8),
    /// A path planned from `mission.start` to `mission.goal` on the static world.
    Planned,
}

/// Builds the people of an episode from its seed: the crowd and the world index of each of its
/// walkers (the scenario's crowd generator).
pub type PeopleBuilder<'a> = dyn Fn(u64) -> Result<(Option<Crowd>, Vec<usize>), CoreError> + 'a;

/// A scenario's configurations, resolved: everything an episode is built from.
pub struct Resolved<'a> {
    /// The vehicle.
    pub vehicle: &'a Vehicle,
    /// The world with the moving obstacles at their configured phases.
    pub world: &'a World,
    /// Region the planner samples, m.
    pub planning_bounds: Aabb,
    /// What to fly.
    pub task: Task,
    /// Start, goal, limits.
    pub mission: &'a MissionSpec,
    /// The drone's initial state.
    pub initial_state: State,
    /// `[planner]`.
    pub planner: &'a PlannerConfig,
    /// `[controller]`.
    pub controller: &'a ControllerConfig,
    /// `[sim]`.
    pub sim: PlantConfig,
    /// `[perception]`.
    pub perception: &'a PerceptionConfig,
    /// `[replan]`.
    pub replan: &'a ReplanConfig,
    /// `[pacing]`.
    pub pacing: &'a PacingConfig,
    /// `[sensors]`.
    pub sensors: &'a SensorsConfig,
    /// `[wind]`.
    pub wind: &'a WindConfig,
    /// `[mismatch]`.
    pub mismatch: &'a MismatchConfig,
    /// The people of an episode seed.
    pub people: &'a PeopleBuilder<'a>,
}

/// What varies between episodes of one scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Controller flown.
    pub controller: ControllerKind,
    /// Seed of the planner's random choices.
    pub seed: u64,
    /// Draw the moving obstacles' starting phases from `seed` instead of the scenario's `s0`.
    pub randomize_phases: bool,
    /// Keep every sample (off for sweeps, which only need the metrics).
    pub keep_samples: bool,
}

/// An episode assembled and ready to fly, with what was planned for it.
pub struct Assembled {
    /// The loop: scene, autonomy, plant, sensing, wind, rules.
    pub episode: Episode,
    /// The plan, for planned references.
    pub plan: Option<PlanResult>,
    /// Wall time of planning, s.
    pub plan_wall_s: f64,
    /// Start and end of the measured window, s.
    pub window: (f64, f64),
    /// World indices of the moving obstacles (scripted ones and people; not the fixed ones that
    /// appear).
    pub moving: Vec<usize>,
    /// The prediction model of the controller.
    pub prediction: PredictionModel,
    /// The plant's model errors in this episode.
    pub mismatch: Mismatch,
}

/// Derives the seed of episode `i` from the scenario seed (SplitMix64 step, so neighbouring
/// episodes get unrelated streams).
pub fn episode_seed(base: u64, i: u64) -> u64 {
    let mut z = base.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// `world` with the moving obstacles' starting phases drawn from `seed` (stream 1).
pub fn world_with_phases(world: &World, seed: u64) -> Result<World, CoreError> {
    // Stream 1 of the episode seed: independent of the planner's stream 0.
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    let obstacles = world
        .obstacles()
        .iter()
        .cloned()
        .map(|mut o| {
            match &mut o.motion {
                Motion::PingPong { from, to, s0, .. } => {
                    let len = (Vector3::from(*to) - Vector3::from(*from)).norm();
                    *s0 = rng.gen_range(0.0..(2.0 * len).max(f64::MIN_POSITIVE));
                }
                Motion::Loop { points, s0, .. } => {
                    let n = points.len();
                    let total: f64 = (0..n)
                        .map(|i| {
                            (Vector3::from(points[(i + 1) % n]) - Vector3::from(points[i])).norm()
                        })
                        .sum();
                    *s0 = rng.gen_range(0.0..total.max(f64::MIN_POSITIVE));
                }
                Motion::Fixed { .. } | Motion::Driven { .. } => {}
            }
            o
        })
        .collect();
    World::new(
        world.bounds(),
        world.has_ground(),
        world.gravity(),
        obstacles,
    )
}

/// `world` with every fixed obstacle (each compound as a whole) shifted by a uniform offset in
/// [−`jitter`, `jitter`] m in x and y, drawn from `seed` (stream 2).
pub fn world_with_jitter(world: &World, jitter: f64, seed: u64) -> Result<World, CoreError> {
    if jitter == 0.0 {
        return Ok(world.clone());
    }
    // Stream 2 of the episode seed: independent of the planner (0) and the phases (1).
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(2);
    let mut offsets: std::collections::BTreeMap<String, Vector3<f64>> = Default::default();
    let obstacles = world
        .obstacles()
        .iter()
        .map(|o| {
            let mut o = o.clone();
            if let Motion::Fixed { .. } = o.motion {
                let group = quadnav_core::world::group_of(&o.name).to_string();
                let j = jitter;
                let d = *offsets.entry(group).or_insert_with(|| {
                    Vector3::new(rng.gen_range(-j..=j), rng.gen_range(-j..=j), 0.0)
                });
                o.motion = o.motion.translated(&d);
            }
            o
        })
        .collect();
    World::new(
        world.bounds(),
        world.has_ground(),
        world.gravity(),
        obstacles,
    )
}

impl Resolved<'_> {
    /// Plans from `mission.start` to `mission.goal` in `world` with planner settings `cfg`, the
    /// planner's random choices drawn from `seed` (the one place every command plans).
    pub fn plan(
        &self,
        world: &World,
        cfg: &PlannerConfig,
        seed: u64,
    ) -> Result<PlanResult, PlanError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        quadnav_plan::plan_reference(
            world,
            cfg,
            self.planning_bounds,
            self.vehicle.collision_radius,
            Vector3::from(self.mission.start),
            Vector3::from(self.mission.goal),
            &mut rng,
        )
    }

    /// The simulated time limit: the mission's, and no longer than an analytic reference.
    pub fn time_limit(&self) -> f64 {
        match self.task {
            Task::Figure8(f) => self.mission.time_limit.min(f.duration()),
            Task::Planned => self.mission.time_limit,
        }
    }

    /// The rules of an episode: the goal for a planned reference, the take-off zones.
    pub fn rules(&self) -> EpisodeRules {
        let m = self.mission;
        EpisodeRules {
            time_limit: self.time_limit(),
            goal: matches!(self.task, Task::Planned).then(|| Goal {
                pos: Vector3::from(m.goal),
                tolerance: m.goal_tolerance,
                speed: m.goal_speed,
            }),
            zones: vec![Vector3::from(m.start), Vector3::from(m.goal)],
            zone_radius: m.takeoff_zone_radius,
        }
    }

    /// The plant of the episode drawn from `seed`: the vehicle with its `[mismatch]`, starting
    /// at the initial state; the rotor drag is on when the air moves (`[wind]` acts through it).
    pub fn plant(&self, seed: u64) -> (Plant, Mismatch) {
        let gravity = self.world.gravity();
        let mismatch = self.mismatch.draw(seed);
        let (vehicle, _) = mismatch.apply(self.vehicle, gravity);
        let mut sim = self.sim;
        sim.drag |= self.wind.is_active();
        (
            Plant::new(vehicle, gravity, sim, self.initial_state),
            mismatch,
        )
    }

    /// The controller `kind` built for the static world and the scene's tracked obstacles, and
    /// those tracked obstacles: with their futures for the `oracle` prediction, `foresee` s of
    /// them (motion laws for scripted obstacles, the simulated future of people who ignore the
    /// drone, none for people who react).
    pub fn controller(
        &self,
        kind: ControllerKind,
        scene: &Scene,
        static_world: Arc<World>,
        foresee: f64,
    ) -> Result<(Box<dyn Controller>, Vec<Tracked>), ControlError> {
        let cfg = self.controller;
        let tracked = if cfg.prediction.model == PredictionModel::Oracle {
            let dt = self.sim.dt;
            let keep = (cfg.mpc.dt() / dt).round().max(1.0) as usize;
            scene.tracked_with_oracles(dt, keep, foresee)
        } else {
            scene.world().tracked()
        };
        let controller = build_controller(kind, cfg, self.vehicle, static_world, tracked.clone())?;
        Ok((controller, tracked))
    }

    /// Builds every controller for the scene of `seed` once, so that a set-up failure (a
    /// Riccati equation without a solution, an `oracle` for people who react) is found when a
    /// scenario is checked, not when it runs.
    pub fn check_controllers(&self, seed: u64) -> Result<(), ControlError> {
        let (crowd, people) = (self.people)(seed)?;
        let scene = Scene::new(self.world.clone(), crowd, people)?;
        let static_world = Arc::new(self.world.static_view()?);
        for kind in ControllerKind::ALL {
            // The futures' length does not change what is built: one step of them is enough.
            self.controller(kind, &scene, static_world.clone(), 0.0)?;
        }
        Ok(())
    }

    /// The drone's software for `scene`: the controller `kind` (see [`Resolved::controller`]),
    /// the perception and, for a `planned` reference, the replanner, all seeded from `seed`,
    /// flying `reference`.
    pub fn autonomy(
        &self,
        scene: &Scene,
        static_world: Arc<World>,
        reference: Arc<dyn Reference>,
        kind: ControllerKind,
        seed: u64,
        planned: bool,
    ) -> Result<Autonomy, RunError> {
        let horizon = self.controller.mpc.horizon as f64 * self.controller.mpc.dt();
        let (controller, tracked) = self.controller(
            kind,
            scene,
            static_world.clone(),
            self.time_limit() + horizon + 1.0,
        )?;
        let perception = Perception::new(
            self.perception,
            scene.world().tracked_indices().to_vec(),
            seed,
        )?;
        let replanner: Option<Box<dyn Replanner>> = (planned && self.replan.enabled).then(|| {
            Box::new(PathReplanner::new(
                self.replan,
                self.planner,
                self.planning_bounds,
                self.vehicle.collision_radius,
                Vector3::from(self.mission.goal),
                seed,
            )) as Box<dyn Replanner>
        });
        Ok(Autonomy::new(
            controller,
            perception,
            static_world,
            tracked,
            reference,
            replanner,
        )
        .with_pacing(self.pacing))
    }

    /// Plans (for planned references) and assembles the loop for a client that is the plant
    /// (`quadnav serve`): the scene of `seed` at its configured phases, the autonomy with
    /// controller `kind` flying the analytic or planned reference. Returns the plan too.
    pub fn assemble_client(
        &self,
        kind: ControllerKind,
        seed: u64,
    ) -> Result<(ClientLoop, Option<PlanResult>), RunError> {
        let static_world = Arc::new(self.world.static_view()?);
        let (reference, plan): (Arc<dyn Reference>, _) = match self.task {
            Task::Figure8(f) => (Arc::new(f), None),
            Task::Planned => {
                let plan = self.plan(&static_world, self.planner, seed)?;
                (Arc::new(plan.reference.clone()), Some(plan))
            }
        };
        let (crowd, people) = (self.people)(seed)?;
        let scene = Scene::new(self.world.clone(), crowd, people)?;
        let planned = plan.is_some();
        let autonomy = self.autonomy(&scene, static_world, reference, kind, seed, planned)?;
        let radius = self.vehicle.collision_radius;
        Ok((ClientLoop::new(autonomy, scene, radius), plan))
    }

    /// Plans (for planned references) and assembles one episode: the scene (moving obstacles,
    /// people drawn from `opts.seed`), the autonomy, the plant, the sensing and the wind.
    pub fn assemble(&self, opts: &RunOptions) -> Result<Assembled, RunError> {
        let world = if opts.randomize_phases {
            world_with_phases(self.world, opts.seed)?
        } else {
            self.world.clone()
        };
        self.assemble_in(world, None, opts)
    }

    /// [`Resolved::assemble`] in a given episode `world`, flying `reference` when given
    /// (planned or not, its plan) instead of planning.
    pub fn assemble_in(
        &self,
        world: World,
        reference: Option<(Arc<dyn Reference>, bool)>,
        opts: &RunOptions,
    ) -> Result<Assembled, RunError> {
        // Planner and controller know the static world only; the rest they observe.
        let static_world = Arc::new(world.static_view()?);
        let plan_clock = std::time::Instant::now();
        let (reference, plan, planned, window): (
            Arc<dyn Reference>,
            Option<PlanResult>,
            bool,
            (f64, f64),
        ) = match (reference, self.task) {
            (Some((r, planned)), Task::Figure8(f)) => (
                r,
                None,
                planned,
                (f.hover_time, f.hover_time + f.flight_time),
            ),
            (Some((r, planned)), Task::Planned) => (r, None, planned, (0.0, f64::INFINITY)),
            (None, Task::Figure8(f)) => (
                Arc::new(f),
                None,
                false,
                (f.hover_time, f.hover_time + f.flight_time),
            ),
            (None, Task::Planned) => {
                let plan = self.plan(&static_world, self.planner, opts.seed)?;
                let r: Arc<dyn Reference> = Arc::new(plan.reference.clone());
                (r, Some(plan), true, (0.0, f64::INFINITY))
            }
        };
        let plan_wall_s = plan_clock.elapsed().as_secs_f64();
        let (crowd, people) = (self.people)(opts.seed)?;
        let scene = Scene::new(world, crowd, people)?;
        let autonomy = self.autonomy(
            &scene,
            static_world,
            reference.clone(),
            opts.controller,
            opts.seed,
            planned,
        )?;
        let (plant, mismatch) = self.plant(opts.seed);
        let gravity = scene.world().gravity();
        let sensing = Sensing::new(
            self.sensors,
            self.sim.dt,
            gravity,
            &self.initial_state,
            opts.seed,
        )?;
        let wind = self
            .wind
            .is_active()
            .then(|| Wind::new(self.wind, opts.seed));
        let moving = (0..scene.world().obstacles().len())
            .filter(|&i| !scene.world().obstacles()[i].motion.is_fixed())
            .collect();
        Ok(Assembled {
            episode: Episode::new(scene, autonomy, plant, self.rules())
                .with_sensing(sensing)
                .with_wind(wind),
            mismatch,
            plan,
            plan_wall_s,
            window,
            moving,
            prediction: self.controller.prediction.model,
        })
    }
}
