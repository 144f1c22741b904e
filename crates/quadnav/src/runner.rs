//! One run of a scenario (SPEC §1): plan on the static world, assemble the scene (moving
//! obstacles, people), the drone's autonomy (perception, replanner, controller) and the plant,
//! and fly them through the one loop of [`quadnav_sim::episode`] until the goal, a collision,
//! divergence or the time limit, recording one [`Sample`] per control step.

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_control::{build_controller, ControllerKind, PredictionModel};
use quadnav_core::{Reference, SolveStatus, World};
use quadnav_plan::PlanResult;
use quadnav_sim::episode::{Autonomy, EpisodeRules, Goal, Observer, ReplanEvent, Scene, Tick};
use quadnav_sim::mismatch::Mismatch;
use quadnav_sim::perception::Perception;
use quadnav_sim::sensors::Sensing;
use quadnav_sim::wind::Wind;
use quadnav_sim::Plant;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use crate::metrics::{CollisionEvent, Metrics, PeopleMetrics, Sample};
use crate::scenario::Scenario;

pub use quadnav_sim::episode::Outcome;

/// Why a run could not be carried out at all (bad configuration, planner failure).
#[derive(Debug, Error)]
pub enum RunError {
    /// The planner found no path within its budget (or rejected the problem).
    #[error("planning failed: {0}")]
    Plan(#[from] quadnav_plan::PlanError),
    /// The controller could not be built.
    #[error("controller: {0}")]
    Control(#[from] quadnav_control::ControlError),
    /// The world could not be rebuilt with new phases.
    #[error("world: {0}")]
    World(#[from] quadnav_core::CoreError),
    /// The loop could not go on (a world query failed).
    #[error("episode: {0}")]
    Episode(#[from] quadnav_sim::episode::EpisodeError),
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

/// Everything a run produced.
pub struct Episode {
    /// How it ended.
    pub outcome: Outcome,
    /// SPEC §7 metrics.
    pub metrics: Metrics,
    /// One sample per control step (empty unless `keep_samples`).
    pub samples: Vec<Sample>,
    /// One record per MPC tick (MPC controllers, and only with `keep_samples`): the lines of
    /// `mpc.jsonl`.
    pub mpc_ticks: Vec<MpcTick>,
    /// Where each moving obstacle (`world.moving_indices()`, in that order) was at each sample,
    /// m (only with `keep_samples`).
    pub moving_track: Vec<Vec<[f64; 3]>>,
    /// Contact events.
    pub collisions: Vec<CollisionEvent>,
    /// The plan, for planned references.
    pub plan: Option<PlanResult>,
    /// The world flown (phases included).
    pub world: Arc<World>,
    /// Controller name.
    pub controller: String,
    /// Wall time of planning, s.
    pub plan_wall_s: f64,
    /// Wall time of the flight loop, s.
    pub flight_wall_s: f64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Replans (requests, successful or not).
    pub replans: Vec<ReplanEvent>,
    /// The prediction model the controller used.
    pub prediction: PredictionModel,
}

/// Derives the seed of episode `i` from the scenario seed (SplitMix64 step, so neighbouring
/// episodes get unrelated streams).
pub fn episode_seed(base: u64, i: u64) -> u64 {
    let mut z = base.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub(crate) fn world_with_phases(
    world: &World,
    seed: u64,
) -> Result<World, quadnav_core::CoreError> {
    use quadnav_core::Motion;
    use rand::Rng;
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

/// One imposed obstacle half-space of `mpc.jsonl`: [stage k, obstacle, nx, ny, nz, b, slack].
pub type HalfSpaceRow = (usize, String, f64, f64, f64, f64, f64);

/// What the MPC did at one of its ticks: a line of `mpc.jsonl`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MpcTick {
    /// Time, s.
    pub t: f64,
    /// Solver status (`solved`, `almost_solved`, `max_iterations`, …).
    pub status: &'static str,
    /// Solver iterations.
    pub iterations: u32,
    /// Wall time of the outer loop, ms.
    pub solve_ms: f64,
    /// The plan in force: [x, y, z, vx, vy, vz] (m, m/s) at stages 0 … N, stage 0 the state
    /// the MPC was given (the estimate when the drone flies on one).
    pub states: Vec<[f64; 6]>,
    /// Obstacle half-spaces imposed: [stage k (1 … N), obstacle, nx, ny, nz, b, slack]: the
    /// constraint nᵀp_k ≥ b − slack on the predicted position p_k, b in m with the inflation.
    pub half_spaces: Vec<HalfSpaceRow>,
    /// The moving obstacles the MPC predicted (the ones it has observed): name and, at stages
    /// 0 … N (times t + k·dt), [x, y, z, extra radius] in m.
    pub obstacles: Vec<(String, Vec<[f64; 4]>)>,
}

/// Distance to a person within which the drone intrudes on personal space, m.
pub const PERSONAL_SPACE: f64 = 0.5;

/// Records one [`Sample`] per control step, counts fallbacks and measures the people's
/// clearances.
struct Recorder<'a> {
    sample_every: usize,
    window: (f64, f64),
    period: f64,
    people: &'a [usize],
    samples: Vec<Sample>,
    fallbacks: usize,
    last_solve: (f64, Option<SolveStatus>, u32),
    people_min: f64,
    intrusion_s: f64,
    /// Record the MPC's ticks.
    log_mpc: bool,
    mpc_ticks: Vec<MpcTick>,
    /// Where the moving obstacles were at each sample (with `log_mpc`).
    moving_track: Vec<Vec<[f64; 3]>>,
}

impl Observer for Recorder<'_> {
    fn on_tick(&mut self, tick: &Tick<'_>) -> Result<(), quadnav_core::CoreError> {
        let (t, state, cmd) = (tick.t, tick.state, tick.cmd);
        if let Some(s) = cmd.solve {
            self.last_solve = (s.wall_time, Some(s.status), s.iterations);
            if s.status.is_fallback() {
                self.fallbacks += 1;
            }
            if self.log_mpc {
                if let Some(mpc) = tick.autonomy.controller().mpc() {
                    let slots = mpc.obstacle_slots().max(1);
                    let half_spaces = mpc
                        .half_spaces()
                        .iter()
                        .zip(mpc.half_space_slack())
                        .enumerate()
                        .filter_map(|(idx, (h, slack))| {
                            let o = h.obstacle?;
                            Some((
                                idx / slots + 1,
                                mpc.obstacle_name(o).to_string(),
                                h.normal.x,
                                h.normal.y,
                                h.normal.z,
                                h.offset,
                                *slack,
                            ))
                        })
                        .collect();
                    let predictor = mpc.predictor();
                    let stages = mpc.predicted_states().count();
                    let obstacles = (0..predictor.len())
                        .filter_map(|j| {
                            let at: Vec<[f64; 4]> = (0..stages)
                                .map(|k| {
                                    predictor
                                        .predict(j, t + k as f64 * mpc.dt())
                                        .map(|p| [p.center.x, p.center.y, p.center.z, p.inflation])
                                })
                                .collect::<Option<_>>()?;
                            Some((predictor.tracked()[j].silhouette.name.clone(), at))
                        })
                        .collect();
                    self.mpc_ticks.push(MpcTick {
                        t,
                        status: s.status.as_str(),
                        iterations: s.iterations,
                        solve_ms: s.wall_time * 1e3,
                        states: mpc.predicted_states().collect(),
                        half_spaces,
                        obstacles,
                    });
                }
            }
        }
        if tick.step % self.sample_every != 0 {
            return Ok(());
        }
        let r = tick.autonomy.reference().sample(t);
        let clearance = tick.world.clearance(t, state, tick.vehicle)?;
        let mut nearest_person = f64::INFINITY;
        for &i in self.people {
            nearest_person =
                nearest_person.min(tick.world.obstacle_clearance(i, t, state, tick.vehicle)?);
        }
        self.people_min = self.people_min.min(nearest_person);
        if self.log_mpc {
            let world = tick.world;
            self.moving_track.push(
                world
                    .moving_indices()
                    .iter()
                    .map(|&i| world.obstacle_position(i, t).into())
                    .collect(),
            );
        }
        if nearest_person < PERSONAL_SPACE {
            self.intrusion_s += self.period;
        }
        let rpy = state.rpy();
        self.samples.push(Sample {
            t,
            ref_pos: r.pos.into(),
            ref_vel: r.vel.into(),
            pos: state.pos_world.into(),
            vel: state.vel_world.into(),
            est_pos: tick.estimate.pos_world.into(),
            rpy: rpy.into(),
            cmd_roll: cmd.target.roll,
            cmd_pitch: cmd.target.pitch,
            cmd_yaw: cmd.target.yaw,
            cmd_thrust: cmd.target.thrust,
            rpm: cmd.rpm,
            solve_time: self.last_solve.0,
            solve_iterations: self.last_solve.2,
            solve_status: self.last_solve.1,
            clearance: clearance.map_or(f64::NAN, |c| c.distance),
            nearest: clearance.map(|c| c.obstacle),
            measured: t >= self.window.0 - 1e-9 && t <= self.window.1 + 1e-9,
        });
        self.last_solve = (f64::NAN, None, 0);
        Ok(())
    }
}

/// An episode assembled and ready to fly, with what was planned for it.
pub struct Assembled {
    /// The loop: scene, autonomy, plant, rules. Fly it with
    /// [`quadnav_sim::episode::Episode::run`].
    pub episode: quadnav_sim::episode::Episode,
    /// The plan, for planned references.
    pub plan: Option<PlanResult>,
    /// Wall time of planning, s.
    pub plan_wall_s: f64,
    /// Start and end of the measured window, s.
    pub window: (f64, f64),
    /// World indices of the people (moving obstacles).
    pub people: Vec<usize>,
    /// The prediction model of the controller.
    pub prediction: PredictionModel,
    /// The plant's model errors in this episode.
    pub mismatch: Mismatch,
}

/// The plant of the episode drawn from `seed`: the scenario's vehicle with its `[mismatch]`,
/// starting at the scenario's start; the rotor drag is on when the air moves (`[wind]` acts
/// through it).
pub fn build_plant(scn: &Scenario, seed: u64) -> (Plant, Mismatch) {
    let gravity = scn.world.gravity();
    let mismatch = scn.file.mismatch.draw(seed);
    let (vehicle, _) = mismatch.apply(&scn.vehicle, gravity);
    let mut sim = scn.file.sim;
    sim.drag |= scn.file.wind.is_active();
    (
        Plant::new(vehicle, gravity, sim, scn.initial_state()),
        mismatch,
    )
}

/// The drone's software for `scene`: the controller `kind` built for the static world and the
/// scene's tracked obstacles (with their futures for the `oracle` prediction, over
/// `time_limit`), the scenario's perception and, for a `planned` reference, its replanner, all
/// seeded from `seed`, flying `reference`. `run_episode` and `serve` build it alike.
#[allow(clippy::too_many_arguments)]
pub fn build_autonomy(
    scn: &Scenario,
    scene: &Scene,
    static_world: Arc<World>,
    reference: Arc<dyn Reference>,
    kind: ControllerKind,
    seed: u64,
    planned: bool,
    time_limit: f64,
) -> Result<Autonomy, RunError> {
    let cfg = &scn.file.controller;
    let tracked = if cfg.prediction.model == PredictionModel::Oracle {
        let dt = scn.file.sim.dt;
        let horizon = cfg.mpc.horizon as f64 * cfg.mpc.dt();
        let keep = (cfg.mpc.dt() / dt).round().max(1.0) as usize;
        scene.tracked_with_oracles(dt, keep, time_limit + horizon + 1.0)
    } else {
        scene.world().tracked()
    };
    let controller = build_controller(
        kind,
        cfg,
        &scn.vehicle,
        static_world.clone(),
        tracked.clone(),
    )?;
    let perception = Perception::new(&scn.file.perception, scene.world().tracked_indices(), seed)?;
    let replanner: Option<Box<dyn quadnav_sim::episode::Replanner>> =
        (planned && scn.file.replan.enabled).then(|| {
            Box::new(crate::replan::PathReplanner::new(
                &scn.file.replan,
                &scn.file.planner,
                scn.planning_bounds,
                scn.vehicle.collision_radius,
                Vector3::from(scn.file.mission.goal),
                seed,
            )) as Box<dyn quadnav_sim::episode::Replanner>
        });
    Ok(Autonomy::new(
        controller,
        perception,
        static_world,
        tracked,
        reference,
        replanner,
    )
    .with_pacing(&scn.file.pacing))
}

/// Plans (for planned references) and assembles one episode: the scene (moving obstacles,
/// people drawn from `opts.seed`), the autonomy (perception, replanner, controller built for
/// the static world) and the plant. What `run_episode` flies; the library's way into the loop.
pub fn assemble(scn: &Scenario, opts: &RunOptions) -> Result<Assembled, RunError> {
    let world = if opts.randomize_phases {
        world_with_phases(&scn.world, opts.seed)?
    } else {
        scn.world.clone()
    };
    // Planner and controller know the static world only; the rest they observe.
    let static_world = Arc::new(world.static_view()?);
    let mission = &scn.file.mission;
    let plan_clock = std::time::Instant::now();
    let (reference, plan, window): (Arc<dyn Reference>, Option<PlanResult>, (f64, f64)) =
        match scn.figure8() {
            Some(f) => (
                Arc::new(f),
                None,
                (f.hover_time, f.hover_time + f.flight_time),
            ),
            None => {
                let plan = scn.plan(&static_world, &scn.file.planner, opts.seed)?;
                let r: Arc<dyn Reference> = Arc::new(plan.reference.clone());
                (r, Some(plan), (0.0, f64::INFINITY))
            }
        };
    let plan_wall_s = plan_clock.elapsed().as_secs_f64();

    let time_limit = match scn.figure8() {
        Some(_) => mission.time_limit.min(reference.duration()),
        None => mission.time_limit,
    };
    let (crowd, people) = scn.crowd(opts.seed)?;
    let scene = Scene::new(world, crowd, people)?;
    let prediction = scn.file.controller.prediction.model;
    let autonomy = build_autonomy(
        scn,
        &scene,
        static_world,
        reference.clone(),
        opts.controller,
        opts.seed,
        plan.is_some(),
        time_limit,
    )?;
    let (plant, mismatch) = build_plant(scn, opts.seed);
    let gravity = scene.world().gravity();
    let sensing = Sensing::new(
        &scn.file.sensors,
        scn.file.sim.dt,
        gravity,
        &scn.initial_state(),
        opts.seed,
    )?;
    let wind = scn
        .file
        .wind
        .is_active()
        .then(|| Wind::new(&scn.file.wind, opts.seed));
    let analytic = scn.figure8().is_some();
    let rules = EpisodeRules {
        time_limit,
        goal: (!analytic).then(|| Goal {
            pos: Vector3::from(mission.goal),
            tolerance: mission.goal_tolerance,
            speed: mission.goal_speed,
        }),
        zones: vec![Vector3::from(mission.start), Vector3::from(mission.goal)],
        zone_radius: mission.takeoff_zone_radius,
    };
    let people = scn.people_indices(scene.world());
    Ok(Assembled {
        episode: quadnav_sim::episode::Episode::new(scene, autonomy, plant, rules)
            .with_sensing(sensing)
            .with_wind(wind),
        mismatch,
        plan,
        plan_wall_s,
        window,
        people,
        prediction,
    })
}

/// Plans (for planned references) and flies one episode.
pub fn run_episode(scn: &Scenario, opts: &RunOptions) -> Result<Episode, RunError> {
    let Assembled {
        mut episode,
        plan,
        plan_wall_s,
        window,
        people: people_idx,
        prediction,
        mismatch,
    } = assemble(scn, opts)?;
    let vehicle = &scn.vehicle;
    let period = episode.autonomy().controller().control_period();
    let mut recorder = Recorder {
        sample_every: ((period / scn.file.sim.dt).round() as usize).max(1),
        window,
        period,
        people: &people_idx,
        samples: Vec::new(),
        fallbacks: 0,
        last_solve: (f64::NAN, None, 0),
        people_min: f64::INFINITY,
        intrusion_s: 0.0,
        log_mpc: opts.keep_samples,
        mpc_ticks: Vec::new(),
        moving_track: Vec::new(),
    };
    let weight = vehicle.weight(episode.scene().world().gravity());
    let flight_clock = std::time::Instant::now();
    let (outcome, t) = episode.run(&mut [&mut recorder])?;
    let flight_wall_s = flight_clock.elapsed().as_secs_f64();
    let estimation = episode.sensing().map(|s| s.stats());
    let (scene, autonomy, plant) = episode.into_parts();
    let world = Arc::new(scene.into_world());
    let mut collisions = Vec::new();
    if let Outcome::Collision { obstacle, t, .. } = &outcome {
        collisions.push(CollisionEvent {
            t: *t,
            obstacle: obstacle.clone(),
            pos: plant.state().pos_world.into(),
        });
    }
    let mut samples = recorder.samples;
    let mpc_ticks = recorder.mpc_ticks;
    let moving_track = recorder.moving_track;
    let mut metrics = Metrics::compute(
        &samples,
        weight,
        period,
        collisions.len(),
        recorder.fallbacks,
        |id| world.name(id).to_string(),
    );
    if !people_idx.is_empty() {
        metrics.people = Some(PeopleMetrics {
            count: people_idx.len(),
            min_clearance_m: recorder.people_min,
            intrusion_s: recorder.intrusion_s,
            personal_space_m: PERSONAL_SPACE,
        });
    }
    metrics.replans = autonomy.replans().len();
    metrics.reactive_activations = autonomy.controller().reactive_activations();
    metrics.pacing_delay_s = autonomy.pacing_delay();
    metrics.prediction = prediction.as_str();
    if estimation.is_some() {
        metrics.estimation_rmse_m = Some(Metrics::estimation_rmse(&samples));
    }
    metrics.estimation = estimation;
    metrics.mismatch = scn.file.mismatch.is_active().then_some(mismatch);
    if !opts.keep_samples {
        samples = Vec::new();
    }
    Ok(Episode {
        outcome,
        metrics,
        samples,
        mpc_ticks,
        moving_track,
        collisions,
        plan,
        world,
        controller: autonomy.controller().name().to_string(),
        plan_wall_s,
        flight_wall_s,
        sim_time_s: t,
        replans: autonomy.replans().to_vec(),
        prediction,
    })
}
