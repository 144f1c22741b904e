//! Step-wise environments for learning and for other loops: one [`NavEnv`] is one drone in one
//! scenario, stepped one control period at a time by an external policy; [`VecNavEnv`] steps N
//! of them at once on rayon's threads. The Python package's Gymnasium environments
//! (`quadnav.gym.NavEnv`, `VecNavEnv`) are thin layers over these.
//!
//! Each environment is one [`quadnav_autonomy::Episode`], assembled as `quadnav run` assembles
//! it (the same scene, people, plant with its mismatch, sensing, wind and rules) and stepped
//! through the same [`Episode::step`]: per [`NavEnv::step`] the action is the command source of
//! every plant substep (five at the default 48 Hz over the 240 Hz plant; see [`ActionKind`]), so
//! every scenario key acts here as in `quadnav run`. The drone's own state in the observation is
//! the one its software gets (the estimate when `[sensors]` gives one); the obstacle slots are
//! read from the true scene within `sense_range` (privileged: `[perception]` acts on the MPC of
//! the residual action, not on the slots); the reward is measured on the true state. The
//! observation is written into a caller's buffer of [`NavEnv::obs_dim`] `f32`s (layout in
//! [`ObsLayout`]).
//!
//! Every random choice of an episode flows from its seed: the moving obstacles' phases, the
//! people, the obstacle jitter, the planner. `reset(None)` after `reset(Some(s))` uses
//! [`crate::episode_seed`]`(s, k)` for the k-th following episode, so N environments reset with
//! seeds s, s+1, … give the same episodes stepped alone or together, whatever the thread count.
//!
//! One piece (about 780 lines of code with its settings): the settings, the observation
//! layout and the reward are read by `NavEnv::step` and `observe` line for line, and `VecNavEnv`
//! is their parallel loop.

use std::str::FromStr;
use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_autonomy::{
    episode_seed, external_command, world_with_jitter, world_with_phases, Episode, Outcome, Pilot,
    RunError, RunOptions,
};
use quadnav_control::{build_controller, Controller, ControllerKind};
use quadnav_core::error::positive;
use quadnav_core::limits::{count, in_range};
use quadnav_core::{Aabb, Command, ConfigError, RefPoint, Reference, State, World};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::scenario::Scenario;

/// Why an environment could not be built, reset or stepped.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EnvError {
    /// A setting is out of range.
    #[error("env: {0}")]
    Config(#[from] ConfigError),
    /// An action has the wrong length or is not finite.
    #[error("env: action: {0}")]
    Action(String),
    /// `step` after the episode ended, before `reset`.
    #[error("env: the episode has ended ({0}); call reset()")]
    Ended(String),
    /// Planning or building the controller failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A world query failed.
    #[error("world: {0}")]
    World(#[from] quadnav_core::CoreError),
    /// The loop could not go on.
    #[error("episode: {0}")]
    Episode(#[from] quadnav_autonomy::EpisodeError),
}

fn config(key: &str, msg: impl Into<String>) -> EnvError {
    EnvError::Config(ConfigError::new(key, msg))
}

/// What the policy's action means. Every action is 4 numbers in [−1, 1] (clipped).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    /// Rotor speeds around hover: rpmᵢ = hover·(1 + `rpm_scale`·aᵢ) (gym-pybullet-drones'
    /// `ActionType.RPM` with its 5 %), motor order of SPEC §3.
    Rpm,
    /// Collective thrust and body rates: T = weight·(1 + a₀), ω* = `max_rate`·a₁..₃ (body
    /// frame), held by a proportional rate loop at the plant rate (τ = J·k(ω* − ω) + ω × Jω)
    /// through the vehicle's mixer.
    Ctbr,
    /// World-frame velocity: v* = `max_speed`·a₀..₂ (norm capped at `max_speed`), a₃ ignored,
    /// flown by DSLPIDControl holding the position of the step's start (gym-pybullet-drones'
    /// `ActionType.VEL`).
    Velocity,
    /// The scenario's MPC flies the reference; the action adds a rotor-speed residual of
    /// hover·`residual_scale`·aᵢ to its command at every substep.
    MpcResidual,
}

impl ActionKind {
    /// Every kind.
    pub const ALL: [ActionKind; 4] = [Self::Rpm, Self::Ctbr, Self::Velocity, Self::MpcResidual];

    /// The name used in settings.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Rpm => "rpm",
            Self::Ctbr => "ctbr",
            Self::Velocity => "velocity",
            Self::MpcResidual => "mpc_residual",
        }
    }
}

impl FromStr for ActionKind {
    type Err = EnvError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| {
                config(
                    "action",
                    format!("unknown action `{s}` (expected rpm, ctbr, velocity or mpc_residual)"),
                )
            })
    }
}

/// Weights of the reward terms; the reward of a step is their sum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Per metre of progress towards the goal during the step (distance before − after).
    pub progress: f64,
    /// Per metre of tracking error |p − r(t)| at the step's end (subtracted).
    pub tracking: f64,
    /// Once, when the step ends in a collision or divergence (added: give it negative).
    pub collision: f64,
    /// Once, when the goal is reached.
    pub goal: f64,
    /// Per unit of |a|² (subtracted).
    pub effort: f64,
    /// Every step the episode goes on.
    pub alive: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            progress: 1.0,
            tracking: 0.1,
            collision: -10.0,
            goal: 10.0,
            effort: 0.0,
            alive: 0.0,
        }
    }
}

/// The terms of one step's reward (weighted), for logging.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RewardTerms {
    /// See [`RewardWeights::progress`].
    pub progress: f64,
    /// See [`RewardWeights::tracking`].
    pub tracking: f64,
    /// See [`RewardWeights::collision`].
    pub collision: f64,
    /// See [`RewardWeights::goal`].
    pub goal: f64,
    /// See [`RewardWeights::effort`].
    pub effort: f64,
    /// See [`RewardWeights::alive`].
    pub alive: f64,
}

impl RewardTerms {
    /// The reward: the sum of the terms.
    pub fn total(&self) -> f64 {
        self.progress + self.tracking + self.collision + self.goal + self.effort + self.alive
    }
}

/// Settings of an environment (the Python keyword arguments).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// Meaning of the action.
    pub action: ActionKind,
    /// Env steps per second; the plant's rate must be a multiple of it (48 Hz: 5 substeps of
    /// the 240 Hz plant).
    pub control_hz: f64,
    /// Obstacles in the observation, nearest first.
    pub nearest: usize,
    /// Obstacles farther than this (surface distance from the drone's centre, m) are not
    /// observed; empty slots read zero offset and velocity and this distance.
    pub sense_range: f64,
    /// Reward weights.
    pub reward: RewardWeights,
    /// Draw the moving obstacles' starting phases from the episode seed (else the scenario's).
    pub randomize_phases: bool,
    /// Shift every fixed obstacle (each compound as a whole) by a uniform offset in
    /// [−jitter, jitter] m in x and y, from the episode seed; the path is then replanned at
    /// every reset.
    pub jitter: f64,
    /// [`ActionKind::Rpm`]: fraction of hover speed per unit of action.
    pub rpm_scale: f64,
    /// [`ActionKind::Velocity`]: speed per unit of action, m/s.
    pub max_speed: f64,
    /// [`ActionKind::Ctbr`]: body rate per unit of action, rad/s.
    pub max_rate: f64,
    /// [`ActionKind::Ctbr`]: rate-loop gain, 1/s.
    pub rate_gain: f64,
    /// [`ActionKind::MpcResidual`]: fraction of hover speed per unit of action.
    pub residual_scale: f64,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            action: ActionKind::Rpm,
            control_hz: 48.0,
            nearest: 4,
            sense_range: 5.0,
            reward: RewardWeights::default(),
            randomize_phases: true,
            jitter: 0.0,
            rpm_scale: 0.05,
            max_speed: 1.0,
            max_rate: 3.0,
            rate_gain: 20.0,
            residual_scale: 0.05,
        }
    }
}

/// Most obstacles an observation may hold.
pub const MAX_NEAREST: usize = 64;

impl EnvConfig {
    /// Checks every setting; returns the number of plant substeps per env step at plant step
    /// `dt` (s).
    pub fn validate(&self, dt: f64) -> Result<usize, EnvError> {
        let pos = |key: &str, v: f64, max: f64| -> Result<(), EnvError> {
            positive(key, v)?;
            in_range(key, v, 0.0, max, "")?;
            Ok(())
        };
        pos("control_hz", self.control_hz, 1.0 / dt)?;
        pos("sense_range", self.sense_range, 1e3)?;
        pos("rpm_scale", self.rpm_scale, 1.0)?;
        pos("max_speed", self.max_speed, 20.0)?;
        pos("max_rate", self.max_rate, 50.0)?;
        pos("rate_gain", self.rate_gain, 1e3)?;
        pos("residual_scale", self.residual_scale, 1.0)?;
        in_range("jitter", self.jitter, 0.0, 10.0, "m")?;
        count("nearest", self.nearest as u64, MAX_NEAREST as u64)?;
        let w = &self.reward;
        for (k, v) in [
            ("progress", w.progress),
            ("tracking", w.tracking),
            ("collision", w.collision),
            ("goal", w.goal),
            ("effort", w.effort),
            ("alive", w.alive),
        ] {
            in_range(&format!("reward.{k}"), v, -1e6, 1e6, "")?;
        }
        let ratio = 1.0 / (dt * self.control_hz);
        let n = ratio.round();
        if (ratio - n).abs() > 1e-6 || n < 1.0 {
            return Err(config(
                "control_hz",
                format!(
                    "the plant's {:.0} Hz must be a whole multiple of it, got {}",
                    1.0 / dt,
                    self.control_hz
                ),
            ));
        }
        Ok(n as usize)
    }
}

/// Where the observation's parts sit (indices into the `f32` vector).
pub struct ObsLayout;

impl ObsLayout {
    /// Position, m (world).
    pub const POS: std::ops::Range<usize> = 0..3;
    /// Velocity, m/s (world).
    pub const VEL: std::ops::Range<usize> = 3..6;
    /// Attitude quaternion x, y, z, w (body to world).
    pub const QUAT: std::ops::Range<usize> = 6..10;
    /// Angular rate, rad/s (body frame).
    pub const ANG_VEL: std::ops::Range<usize> = 10..13;
    /// Reference position at t minus position, m.
    pub const REF_OFFSET: std::ops::Range<usize> = 13..16;
    /// Reference velocity at t, m/s.
    pub const REF_VEL: std::ops::Range<usize> = 16..19;
    /// Goal minus position, m (zeros for an analytic reference without a goal).
    pub const GOAL_OFFSET: std::ops::Range<usize> = 19..22;
    /// Start of the obstacle slots; slot j holds 7 numbers from `OBSTACLES + 7 j`: nearest
    /// surface point minus position (m, 3), the obstacle's velocity (m/s, 3) and the surface
    /// distance from the drone's centre (m, 1; negative inside).
    pub const OBSTACLES: usize = 22;
    /// Numbers per obstacle slot.
    pub const PER_OBSTACLE: usize = 7;

    /// Length of the observation with `nearest` obstacle slots.
    pub fn dim(nearest: usize) -> usize {
        Self::OBSTACLES + Self::PER_OBSTACLE * nearest
    }
}

/// What one step gave, besides the observation.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// Sum of the reward terms.
    pub reward: f64,
    /// The weighted terms.
    pub terms: RewardTerms,
    /// Collision, divergence or goal.
    pub terminated: bool,
    /// Time limit.
    pub truncated: bool,
    /// How the episode ended, when it did.
    pub outcome: Option<Outcome>,
}

/// Holds a setpoint for the velocity action's PID.
#[derive(Debug, Clone, Copy)]
struct Setpoint(RefPoint);

impl Reference for Setpoint {
    fn sample(&self, _t: f64) -> RefPoint {
        self.0
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// What turns the action into rotor speeds.
enum Inner {
    Rpm,
    Ctbr(quadnav_core::vehicle::Mixer),
    Velocity(Box<dyn Controller>),
    Residual,
}

/// One drone in one scenario, stepped by a policy.
pub struct NavEnv {
    scn: Arc<Scenario>,
    cfg: EnvConfig,
    substeps: usize,
    /// The reference planned once on the scenario's own static world (used while `jitter` is
    /// 0), or the analytic one.
    planned: Option<Arc<dyn Reference>>,
    hover_rpm: f64,
    weight: f64,
    /// Base seed and episodes since it was given.
    seed_base: u64,
    episodes: u64,
    seed: u64,
    episode: Episode,
    reference: Arc<dyn Reference>,
    inner: Inner,
    goal_distance: f64,
    tracking_error: f64,
    /// The reference at the current time (sampled once per step for the reward and the
    /// observation).
    ref_now: RefPoint,
    ended: Option<Outcome>,
    last_terms: RewardTerms,
    near: Vec<(f64, usize, Vector3<f64>)>,
}

/// The scenario's world with the moving obstacles' phases and the fixed obstacles' jitter of
/// episode `seed`.
fn episode_world(scn: &Scenario, cfg: &EnvConfig, seed: u64) -> Result<World, EnvError> {
    let world = if cfg.randomize_phases {
        world_with_phases(&scn.world, seed)?
    } else {
        scn.world.clone()
    };
    Ok(world_with_jitter(&world, cfg.jitter, seed)?)
}

/// An episode of `scn` drawn from `seed`, assembled as `quadnav run` assembles one, flying
/// `planned` when given (else planning on the episode's static world), with the command source
/// of `cfg.action`.
fn build(
    scn: &Scenario,
    cfg: &EnvConfig,
    planned: Option<&Arc<dyn Reference>>,
    seed: u64,
) -> Result<(Episode, Arc<dyn Reference>, Inner), EnvError> {
    let world = episode_world(scn, cfg, seed)?;
    let analytic = scn.figure8().is_some();
    scn.with_resolved(|r| {
        let reference = match planned {
            Some(p) => p.clone(),
            None => {
                let static_world = world.static_view()?;
                let plan = r
                    .plan(&static_world, &scn.file.planner, seed)
                    .map_err(RunError::from)?;
                Arc::new(plan.reference) as Arc<dyn Reference>
            }
        };
        // The drone's software flies only in the residual action; the others build the cheap
        // baseline controller in its place.
        let kind = match cfg.action {
            ActionKind::MpcResidual => ControllerKind::Mpc,
            _ => ControllerKind::PidVel,
        };
        let opts = RunOptions {
            controller: kind,
            seed,
            randomize_phases: false,
            keep_samples: false,
        };
        let assembled = r.assemble_in(world, Some((reference.clone(), !analytic)), &opts)?;
        let episode = assembled.episode;
        let g = episode.scene().world().gravity();
        let inner = match cfg.action {
            ActionKind::Rpm => Inner::Rpm,
            ActionKind::Ctbr => Inner::Ctbr(scn.vehicle.mixer(g)),
            ActionKind::Velocity => Inner::Velocity(
                build_controller(
                    ControllerKind::PidVel,
                    &scn.file.controller,
                    &scn.vehicle,
                    episode.autonomy().static_world().clone(),
                    Vec::new(),
                )
                .map_err(RunError::from)?,
            ),
            ActionKind::MpcResidual => Inner::Residual,
        };
        Ok((episode, reference, inner))
    })
}

impl NavEnv {
    /// An environment on `scn` with settings `cfg`, reset to the scenario's first episode
    /// (seed `episode_seed(scenario seed, 0)`, as `quadnav sweep`'s episode 0).
    pub fn new(scn: Arc<Scenario>, cfg: EnvConfig) -> Result<Self, EnvError> {
        let dt = scn.file.sim.dt;
        let substeps = cfg.validate(dt)?;
        let planned: Option<Arc<dyn Reference>> = match scn.figure8() {
            Some(f) => Some(Arc::new(f)),
            None if cfg.jitter == 0.0 => {
                let static_world = scn.world.static_view()?;
                let plan = scn
                    .plan(&static_world, &scn.file.planner, scn.file.seed)
                    .map_err(RunError::from)?;
                Some(Arc::new(plan.reference))
            }
            None => None,
        };
        let g = scn.world.gravity();
        let hover_rpm = scn.vehicle.hover_rpm(g);
        let weight = scn.vehicle.weight(g);
        let seed_base = scn.file.seed;
        let seed = episode_seed(seed_base, 0);
        let (episode, reference, inner) = build(&scn, &cfg, planned.as_ref(), seed)?;
        let mut env = Self {
            scn,
            cfg,
            substeps,
            planned,
            hover_rpm,
            weight,
            seed_base,
            episodes: 0,
            seed,
            episode,
            reference,
            inner,
            goal_distance: 0.0,
            tracking_error: 0.0,
            ref_now: RefPoint::at_rest(Vector3::zeros()),
            ended: None,
            last_terms: RewardTerms::default(),
            near: Vec::new(),
        };
        env.start();
        Ok(env)
    }

    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        ObsLayout::dim(self.cfg.nearest)
    }

    /// The settings.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scn
    }

    /// Plant substeps per env step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.episode.time()
    }

    /// Seed of the current episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The true state of the drone.
    pub fn state(&self) -> State {
        self.episode.state()
    }

    /// The state the drone's software gets (the estimate when it flies on one).
    pub fn estimate(&self) -> State {
        self.episode.estimate()
    }

    /// The episode: scene, autonomy, plant, sensing.
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    /// The true world now.
    pub fn world(&self) -> &World {
        self.episode.scene().world()
    }

    /// The reference flown (planned path or figure-8).
    pub fn reference(&self) -> &Arc<dyn Reference> {
        &self.reference
    }

    /// The terms of the last step's reward.
    pub fn last_terms(&self) -> RewardTerms {
        self.last_terms
    }

    /// How the episode ended, once it has.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.ended.as_ref()
    }

    /// Distance from the drone to the goal, m (0 without a goal).
    pub fn goal_distance(&self) -> f64 {
        self.goal_distance
    }

    /// Tracking error |p − r(t)| now, m.
    pub fn tracking_error(&self) -> f64 {
        self.tracking_error
    }

    /// Starts an episode: seed `Some(s)` (and `episode_seed(s, k)` for the k-th reset without
    /// one after it), writes the first observation into `obs`.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        let seed = match seed {
            Some(s) => {
                self.seed_base = s;
                self.episodes = 1;
                s
            }
            None => {
                let s = episode_seed(self.seed_base, self.episodes);
                self.episodes += 1;
                s
            }
        };
        let (episode, reference, inner) = build(&self.scn, &self.cfg, self.planned.as_ref(), seed)?;
        self.episode = episode;
        self.reference = reference;
        self.inner = inner;
        self.seed = seed;
        self.start();
        self.observe(obs)
    }

    /// The bookkeeping of a new episode.
    fn start(&mut self) {
        self.ended = None;
        self.last_terms = RewardTerms::default();
        let s0 = self.episode.state();
        self.goal_distance = self.distance_to_goal(&s0);
        self.ref_now = self.reference.sample(0.0);
        self.tracking_error = (s0.pos_world - self.ref_now.pos).norm();
    }

    fn distance_to_goal(&self, state: &State) -> f64 {
        self.episode
            .rules()
            .goal
            .as_ref()
            .map_or(0.0, |g| (g.pos - state.pos_world).norm())
    }

    /// One env step with `action` (4 numbers, clipped to [−1, 1]); writes the observation after
    /// it into `obs`.
    pub fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<StepResult, EnvError> {
        if let Some(o) = &self.ended {
            return Err(EnvError::Ended(o.label().to_string()));
        }
        let a: [f64; 4] = match action {
            [a0, a1, a2, a3] => [*a0, *a1, *a2, *a3].map(f64::from),
            _ => {
                return Err(EnvError::Action(format!(
                    "expected 4 numbers, got {}",
                    action.len()
                )))
            }
        };
        if !a.iter().all(|x| x.is_finite()) {
            return Err(EnvError::Action(format!("not finite: {a:?}")));
        }
        let a = a.map(|x| x.clamp(-1.0, 1.0));
        // The velocity action's setpoint is set once per env step, as gym-pybullet-drones' VEL
        // action does.
        let start = self.episode.estimate();
        let setpoint = Setpoint(RefPoint {
            pos: start.pos_world,
            vel: {
                let v = Vector3::new(a[0], a[1], a[2]) * self.cfg.max_speed;
                let n = v.norm();
                if n > self.cfg.max_speed {
                    v * (self.cfg.max_speed / n)
                } else {
                    v
                }
            },
            acc: Vector3::zeros(),
            yaw: 0.0,
        });
        // What the action asks for, worked out once for the step's substeps.
        let h = self.hover_rpm;
        let k = h * self.cfg.residual_scale;
        let residual = a.map(|x| k * x);
        let rpm = a.map(|x| h * (1.0 + self.cfg.rpm_scale * x));
        let thrust = self.weight * (1.0 + a[0]);
        let want = Vector3::new(a[1], a[2], a[3]) * self.cfg.max_rate;
        let j = self.scn.vehicle.inertia_vec();
        let gain = self.cfg.rate_gain;
        let mut outcome = None;
        for _ in 0..self.substeps {
            let ended = match &mut self.inner {
                Inner::Residual => self.episode.step(Pilot::Residual(residual), &mut [])?,
                Inner::Rpm => {
                    let mut policy = |_: f64, _: &State| Ok(external_command(rpm));
                    self.episode.step(Pilot::External(&mut policy), &mut [])?
                }
                Inner::Ctbr(mixer) => {
                    let mixer = &*mixer;
                    let mut policy = |_: f64, state: &State| {
                        let w = state.omega_body;
                        let jw = j.component_mul(&w);
                        let torque = j.component_mul(&(want - w)) * gain + w.cross(&jw);
                        Ok(external_command(mixer.rpm(thrust, &torque)))
                    };
                    self.episode.step(Pilot::External(&mut policy), &mut [])?
                }
                Inner::Velocity(c) => {
                    let mut policy = |t: f64, state: &State| -> Result<Command, _> {
                        c.update(t, state, &setpoint)
                    };
                    self.episode.step(Pilot::External(&mut policy), &mut [])?
                }
            };
            if ended.is_some() {
                outcome = ended;
                break;
            }
        }
        if outcome.is_none() {
            outcome = self.episode.settle().cloned();
        }
        let state = self.episode.state();
        let t = self.episode.time();
        let w = &self.cfg.reward;
        let distance = self.distance_to_goal(&state);
        let crashed = matches!(
            outcome,
            Some(Outcome::Collision { .. } | Outcome::Diverged { .. })
        );
        let reached = matches!(outcome, Some(Outcome::ReachedGoal { .. }));
        self.ref_now = self.reference.sample(t);
        self.tracking_error = (state.pos_world - self.ref_now.pos).norm();
        let terms = RewardTerms {
            progress: w.progress * (self.goal_distance - distance),
            tracking: -w.tracking * self.tracking_error,
            collision: if crashed { w.collision } else { 0.0 },
            goal: if reached { w.goal } else { 0.0 },
            effort: -w.effort * a.iter().map(|x| x * x).sum::<f64>(),
            alive: if outcome.is_none() { w.alive } else { 0.0 },
        };
        // A non-finite state (a diverged drone) must not poison the learner's numbers.
        let terms = if terms.total().is_finite() {
            terms
        } else {
            RewardTerms {
                collision: w.collision,
                ..RewardTerms::default()
            }
        };
        self.goal_distance = distance;
        self.last_terms = terms;
        let truncated = matches!(
            outcome,
            Some(Outcome::TimeLimit { .. } | Outcome::Completed { .. })
        );
        let terminated = outcome.is_some() && !truncated;
        self.ended = outcome.clone();
        self.observe(obs)?;
        Ok(StepResult {
            reward: terms.total(),
            terms,
            terminated,
            truncated,
            outcome,
        })
    }

    /// Writes the observation of now into `obs` (length [`NavEnv::obs_dim`]).
    pub fn observe(&mut self, obs: &mut [f32]) -> Result<(), EnvError> {
        let dim = self.obs_dim();
        if obs.len() != dim {
            return Err(config(
                "observation",
                format!("buffer holds {} numbers, the observation {dim}", obs.len()),
            ));
        }
        let s = self.episode.estimate();
        let p = s.pos_world;
        let r = self.ref_now;
        let q = s.world_from_body.coords;
        let goal = self
            .episode
            .rules()
            .goal
            .as_ref()
            .map_or(Vector3::zeros(), |g| g.pos - p);
        let head: [f64; ObsLayout::OBSTACLES] = [
            p.x,
            p.y,
            p.z,
            s.vel_world.x,
            s.vel_world.y,
            s.vel_world.z,
            q.x,
            q.y,
            q.z,
            q.w,
            s.omega_body.x,
            s.omega_body.y,
            s.omega_body.z,
            r.pos.x - p.x,
            r.pos.y - p.y,
            r.pos.z - p.z,
            r.vel.x,
            r.vel.y,
            r.vel.z,
            goal.x,
            goal.y,
            goal.z,
        ];
        for (o, v) in obs.iter_mut().zip(head) {
            *o = v as f32;
        }
        let k = self.cfg.nearest;
        if k == 0 {
            return Ok(());
        }
        // Candidates: obstacles whose box meets the cube of the sensing range.
        let range = self.cfg.sense_range;
        let scene = self.episode.scene();
        let world = scene.world();
        let region = Aabb::new(
            [p.x - range, p.y - range, p.z - range],
            [p.x + range, p.y + range, p.z + range],
        );
        let t = self.episode.time();
        self.near.clear();
        let near = &mut self.near;
        world.any_obstacle_near(t, &region, |i| {
            let pr = world.project_point(i, t, &p);
            let off = pr.point - p;
            let d = if pr.inside { -off.norm() } else { off.norm() };
            if d <= range {
                near.push((d, i, off));
            }
            false
        });
        // Nearest first; ties by index, so the order never depends on the traversal.
        near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for j in 0..k {
            let slot = &mut obs[ObsLayout::OBSTACLES + ObsLayout::PER_OBSTACLE * j..]
                [..ObsLayout::PER_OBSTACLE];
            match near.get(j) {
                Some(&(d, i, point)) => {
                    let v = scene.velocity(i, t).unwrap_or_else(Vector3::zeros);
                    let vals = [point.x, point.y, point.z, v.x, v.y, v.z, d];
                    for (o, x) in slot.iter_mut().zip(vals) {
                        *o = x as f32;
                    }
                }
                None => {
                    slot.fill(0.0);
                    slot[6] = range as f32;
                }
            }
        }
        Ok(())
    }
}

/// N environments of one scenario stepped together on rayon's threads, with Gymnasium's
/// next-step autoreset: the step after an episode ends resets that environment (seed `None`),
/// ignores its action and returns the first observation with reward 0 and both flags false.
pub struct VecNavEnv {
    envs: Vec<NavEnv>,
    needs_reset: Vec<bool>,
}

/// What one vector step gave for each environment.
#[derive(Debug, Clone, Default)]
pub struct VecStep {
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Outcome of the episodes that ended at this step.
    pub outcomes: Vec<Option<Outcome>>,
}

/// Most environments in one vector.
pub const MAX_ENVS: usize = 4096;

impl VecNavEnv {
    /// `n` environments on `scn` with settings `cfg`.
    pub fn new(scn: Arc<Scenario>, cfg: EnvConfig, n: usize) -> Result<Self, EnvError> {
        if n == 0 || n > MAX_ENVS {
            return Err(config(
                "num_envs",
                format!("must be in 1..={MAX_ENVS}, got {n}"),
            ));
        }
        let envs = (0..n)
            .map(|_| NavEnv::new(scn.clone(), cfg.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            envs,
            needs_reset: vec![false; n],
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Never: a vector holds at least one environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Observation length of one environment.
    pub fn obs_dim(&self) -> usize {
        self.envs[0].obs_dim()
    }

    /// The environments.
    pub fn envs(&self) -> &[NavEnv] {
        &self.envs
    }

    /// Resets every environment: environment i with `seed + i` (or each with its own next seed
    /// for `None`); `obs` holds N × obs_dim numbers, row-major.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        let seeds: Vec<Option<u64>> = (0..self.envs.len())
            .map(|i| seed.map(|s| s.wrapping_add(i as u64)))
            .collect();
        self.reset_each(&seeds, obs)
    }

    /// Resets environment i with `seeds[i]` (`None`: its own next seed).
    pub fn reset_each(&mut self, seeds: &[Option<u64>], obs: &mut [f32]) -> Result<(), EnvError> {
        let d = self.check(obs.len(), None)?;
        if seeds.len() != self.envs.len() {
            return Err(config(
                "seed",
                format!("{} seeds for {} environments", seeds.len(), self.envs.len()),
            ));
        }
        self.needs_reset.fill(false);
        self.envs
            .par_iter_mut()
            .zip(obs.par_chunks_mut(d))
            .zip(seeds.par_iter())
            .map(|((env, o), s)| env.reset(*s, o))
            .collect::<Result<Vec<()>, EnvError>>()?;
        Ok(())
    }

    fn check(&self, obs_len: usize, actions_len: Option<usize>) -> Result<usize, EnvError> {
        let (n, d) = (self.envs.len(), self.obs_dim());
        if obs_len != n * d {
            return Err(config(
                "observation",
                format!(
                    "buffer holds {obs_len} numbers, {n} observations need {}",
                    n * d
                ),
            ));
        }
        if let Some(len) = actions_len {
            if len != n * 4 {
                return Err(EnvError::Action(format!(
                    "expected {n} × 4 = {} numbers, got {len}",
                    n * 4
                )));
            }
        }
        Ok(d)
    }

    /// Steps every environment with its row of `actions` (N × 4), writing the observations into
    /// `obs` (N × obs_dim) and the rest into `out`.
    pub fn step(
        &mut self,
        actions: &[f32],
        obs: &mut [f32],
        out: &mut VecStep,
    ) -> Result<(), EnvError> {
        let d = self.check(obs.len(), Some(actions.len()))?;
        let n = self.envs.len();
        out.rewards.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        out.outcomes.resize(n, None);
        self.envs
            .par_iter_mut()
            .zip(self.needs_reset.par_iter_mut())
            .zip(obs.par_chunks_mut(d))
            .zip(actions.par_chunks(4))
            .zip(out.rewards.par_iter_mut())
            .zip(out.terminated.par_iter_mut())
            .zip(out.truncated.par_iter_mut())
            .zip(out.outcomes.par_iter_mut())
            .map(
                |(((((((env, reset), o), a), rew), term), trunc), outcome)| {
                    if *reset {
                        env.reset(None, o)?;
                        *reset = false;
                        (*rew, *term, *trunc, *outcome) = (0.0, false, false, None);
                        return Ok(());
                    }
                    let r = env.step(a, o)?;
                    *reset = r.terminated || r.truncated;
                    (*rew, *term, *trunc, *outcome) =
                        (r.reward, r.terminated, r.truncated, r.outcome);
                    Ok(())
                },
            )
            .collect::<Result<Vec<()>, EnvError>>()?;
        Ok(())
    }
}
