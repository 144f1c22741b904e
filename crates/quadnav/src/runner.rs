//! One run of a scenario (SPEC §1): the episode assembled by [`quadnav_autonomy::assemble`]
//! (plan on the static world, scene, autonomy, plant, sensing, wind) flown through the one loop
//! of [`quadnav_autonomy::episode`] until the goal, a collision, divergence or the time limit,
//! recording one [`Sample`] per control step and the metrics of SPEC §7.

use std::sync::Arc;

use quadnav_autonomy::{Assembled, Observer, ReplanEvent, Tick};
use quadnav_control::PredictionModel;
use quadnav_core::{Motion, SolveStatus, World};
use quadnav_plan::PlanResult;

use crate::metrics::{CollisionEvent, Metrics, MovingMetrics, Sample};
use crate::scenario::Scenario;

pub use quadnav_autonomy::{episode_seed, Outcome, RunError, RunOptions};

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
    /// Where each tracked obstacle (moving or appearing; `world.tracked_indices()`, in that
    /// order) was at each sample, m (only with `keep_samples`).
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
    /// Obstacle half-spaces that shaped the plan (imposed, and within [`LOG_MARGIN`] of binding
    /// at their stage): [stage k (1 … N), obstacle, nx, ny, nz, b, slack], the constraint
    /// nᵀp_k ≥ b − slack on the predicted position p_k, b in m with the inflation.
    pub half_spaces: Vec<HalfSpaceRow>,
    /// The observed obstacles the MPC imposed half-spaces for at this tick, as it predicted
    /// them: name and, at stages 0 … N (times t + k·dt), [x, y, z, extra radius] in m, to the
    /// micrometre.
    pub obstacles: Vec<(String, Vec<[f64; 4]>)>,
}

/// Half-spaces farther than this from binding at their stage (nᵀp_k − (b − slack), m) are not
/// logged in `mpc.jsonl`: they were imposed but did not shape the plan.
pub const LOG_MARGIN: f64 = 0.1;

/// The numbers of `mpc.jsonl` are rounded to 1/`LOG_SCALE` (a micrometre, µm/s; offsets and
/// slacks alike; the half-spaces' unit normals to 1e-9).
pub const LOG_SCALE: f64 = 1e6;

/// Distance to a moving obstacle (a person or a scripted one) within which the drone intrudes
/// on personal space, m.
pub const PERSONAL_SPACE: f64 = 0.5;

/// Records one [`Sample`] per control step, counts fallbacks and measures the clearances to
/// the moving obstacles.
struct Recorder<'a> {
    sample_every: usize,
    window: (f64, f64),
    period: f64,
    /// World indices of the moving obstacles.
    moving: &'a [usize],
    samples: Vec<Sample>,
    fallbacks: usize,
    last_solve: (f64, Option<SolveStatus>, u32),
    moving_min: f64,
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
                if let Some(mpc) = quadnav_control::mpc_of(tick.autonomy.controller()) {
                    let slots = mpc.obstacle_slots().max(1);
                    let plan: Vec<[f64; 6]> = mpc.predicted_states().collect();
                    // Logged to the micrometre (LOG_SCALE): the full precision of every plan
                    // made long flights' logs hundreds of megabytes.
                    let um = |x: f64| (x * LOG_SCALE).round() / LOG_SCALE;
                    // Normals to 1e-9, so that nᵀp stays good to a micrometre 10 km out.
                    let unit = |x: f64| (x * 1e9).round() / 1e9;
                    // The half-spaces that shaped the plan: those binding or within LOG_MARGIN of
                    // binding at their stage (the others were imposed but left the plan alone).
                    let half_spaces: Vec<HalfSpaceRow> = mpc
                        .half_spaces()
                        .iter()
                        .zip(mpc.half_space_slack())
                        .enumerate()
                        .filter_map(|(idx, (h, slack))| {
                            let o = h.obstacle?;
                            let k = idx / slots + 1;
                            let p = plan.get(k)?;
                            let gap = h.normal.x * p[0] + h.normal.y * p[1] + h.normal.z * p[2]
                                - (h.offset - slack);
                            // A fallback tick's slacks are NaN: its rows are all listed.
                            (gap.is_nan() || gap <= LOG_MARGIN).then(|| {
                                (
                                    k,
                                    mpc.obstacle_name(o).to_string(),
                                    unit(h.normal.x),
                                    unit(h.normal.y),
                                    unit(h.normal.z),
                                    um(h.offset),
                                    um(*slack),
                                )
                            })
                        })
                        .collect();
                    let predictor = mpc.predictor();
                    let stages = mpc.predicted_states().count();
                    // The predictions the MPC used: those of the observed obstacles it imposed
                    // a half-space for this tick (a log of every prediction grew to a gigabyte
                    // with many obstacles).
                    let used: std::collections::HashSet<&str> =
                        half_spaces.iter().map(|h| h.1.as_str()).collect();
                    let obstacles = (0..predictor.len())
                        .filter_map(|j| {
                            let name = &predictor.tracked()[j].silhouette.name;
                            if !used.contains(name.as_str()) {
                                return None;
                            }
                            let at: Vec<[f64; 4]> = (0..stages)
                                .map(|k| {
                                    predictor.predict(j, t + k as f64 * mpc.dt()).map(|p| {
                                        [
                                            um(p.center.x),
                                            um(p.center.y),
                                            um(p.center.z),
                                            um(p.inflation),
                                        ]
                                    })
                                })
                                .collect::<Option<_>>()?;
                            Some((name.clone(), at))
                        })
                        .collect();
                    self.mpc_ticks.push(MpcTick {
                        t,
                        status: s.status.as_str(),
                        iterations: s.iterations,
                        solve_ms: s.wall_time * 1e3,
                        states: plan.iter().map(|x| x.map(um)).collect(),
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
        let mut nearest_moving = f64::INFINITY;
        for &i in self.moving {
            nearest_moving =
                nearest_moving.min(tick.world.obstacle_clearance(i, t, state, tick.vehicle)?);
        }
        self.moving_min = self.moving_min.min(nearest_moving);
        if self.log_mpc {
            let world = tick.world;
            self.moving_track.push(
                world
                    .tracked_indices()
                    .iter()
                    .map(|&i| world.obstacle_position(i, t).into())
                    .collect(),
            );
        }
        if nearest_moving < PERSONAL_SPACE {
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

/// Plans (for planned references) and assembles one episode of `scn`: what `run_episode`
/// flies; the library's way into the loop.
pub fn assemble(scn: &Scenario, opts: &RunOptions) -> Result<Assembled, RunError> {
    scn.with_resolved(|r| r.assemble(opts))
}

/// Plans (for planned references) and flies one episode.
pub fn run_episode(scn: &Scenario, opts: &RunOptions) -> Result<Episode, RunError> {
    let Assembled {
        mut episode,
        plan,
        plan_wall_s,
        window,
        moving,
        prediction,
        mismatch,
        ..
    } = assemble(scn, opts)?;
    let vehicle = &scn.vehicle;
    let period = episode.autonomy().controller().control_period();
    let mut recorder = Recorder {
        sample_every: ((period / scn.file.sim.dt).round() as usize).max(1),
        window,
        period,
        moving: &moving,
        samples: Vec::new(),
        fallbacks: 0,
        last_solve: (f64::NAN, None, 0),
        moving_min: f64::INFINITY,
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
    if !moving.is_empty() {
        let people = moving
            .iter()
            .filter(|&&i| matches!(world.obstacles()[i].motion, Motion::Driven { .. }))
            .count();
        metrics.moving_obstacles = Some(MovingMetrics {
            count: moving.len(),
            people,
            min_clearance_m: recorder.moving_min,
            intrusion_s: recorder.intrusion_s,
            personal_space_m: PERSONAL_SPACE,
        });
    }
    metrics.replans = autonomy.replans().len();
    metrics.reactive_activations = quadnav_control::reactive_activations(autonomy.controller());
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
