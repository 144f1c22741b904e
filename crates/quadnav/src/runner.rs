//! The closed loop (SPEC §1): plan once, then fly — controller every plant step (its outer loop
//! at its own rate), plant at 1/240 s, collision check every plant step — until the goal, a
//! collision, divergence or the time limit, recording one [`Sample`] per control step.

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_control::{build_controller, ControllerKind};
use quadnav_core::{Reference, SolveStatus, State, World};
use quadnav_plan::PlanResult;
use quadnav_sim::Plant;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use thiserror::Error;

use crate::metrics::{CollisionEvent, Metrics, Sample};
use crate::scenario::Scenario;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// Within the goal tolerance and slower than the goal speed.
    ReachedGoal {
        /// Time to goal, s.
        t: f64,
    },
    /// An analytic reference was flown to its end.
    Completed {
        /// End time, s.
        t: f64,
    },
    /// The drone touched an obstacle.
    Collision {
        /// Obstacle name.
        obstacle: String,
        /// Time of contact, s.
        t: f64,
    },
    /// The time limit passed first.
    TimeLimit {
        /// The limit, s.
        t: f64,
    },
    /// The state left the flight bounds or stopped being finite.
    Diverged {
        /// Why.
        reason: String,
        /// When, s.
        t: f64,
    },
}

impl Outcome {
    /// Short name for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Outcome::ReachedGoal { .. } => "reached goal",
            Outcome::Completed { .. } => "completed",
            Outcome::Collision { .. } => "collision",
            Outcome::TimeLimit { .. } => "time limit",
            Outcome::Diverged { .. } => "diverged",
        }
    }

    /// True for the successful endings.
    pub fn is_success(&self) -> bool {
        matches!(
            self,
            Outcome::ReachedGoal { .. } | Outcome::Completed { .. }
        )
    }
}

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
}

/// Derives the seed of episode `i` from the scenario seed (SplitMix64 step, so neighbouring
/// episodes get unrelated streams).
pub fn episode_seed(base: u64, i: u64) -> u64 {
    let mut z = base.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn world_with_phases(world: &World, seed: u64) -> Result<World, quadnav_core::CoreError> {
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
                Motion::Fixed { .. } => {}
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

/// Plans (for planned references) and flies one episode.
pub fn run_episode(scn: &Scenario, opts: &RunOptions) -> Result<Episode, RunError> {
    let world = Arc::new(if opts.randomize_phases {
        world_with_phases(&scn.world, opts.seed)?
    } else {
        scn.world.clone()
    });
    let vehicle = &scn.vehicle;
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
                let plan = scn.plan(&world, &scn.file.planner, opts.seed)?;
                let r: Arc<dyn Reference> = Arc::new(plan.reference.clone());
                (r, Some(plan), (0.0, f64::INFINITY))
            }
        };
    let plan_wall_s = plan_clock.elapsed().as_secs_f64();

    let mut controller = build_controller(
        opts.controller,
        &scn.file.controller,
        vehicle,
        world.clone(),
    )?;
    let mut plant = Plant::new(
        vehicle.clone(),
        world.gravity(),
        scn.file.sim,
        scn.initial_state(),
    );
    let dt = plant.dt();
    let period = controller.control_period();
    let sample_every = ((period / dt).round() as usize).max(1);
    let time_limit = match scn.figure8() {
        Some(_) => mission.time_limit.min(reference.duration()),
        None => mission.time_limit,
    };
    let n_steps = (time_limit / dt).round() as usize;
    let goal = Vector3::from(mission.goal);
    let start = Vector3::from(mission.start);
    // Leaving the flight bounds is divergence, exactly as the scenario format says.
    let flight_bounds = world.bounds();
    let weight = vehicle.weight(world.gravity());

    let analytic = scn.figure8().is_some();
    let mut samples: Vec<Sample> = Vec::new();
    let mut collisions = Vec::new();
    let mut fallbacks = 0usize;
    let mut last_solve: (f64, Option<SolveStatus>, u32) = (f64::NAN, None, 0);
    let mut outcome = None;
    let flight_clock = std::time::Instant::now();
    let mut t = 0.0;
    for step in 0..=n_steps {
        t = step as f64 * dt;
        let state = plant.state();
        if let Some(o) = diverged(&state, &flight_bounds, t) {
            outcome = Some(o);
            break;
        }
        let cmd = match controller.update(t, &state, reference.as_ref()) {
            Ok(c) => c,
            Err(e) => {
                outcome = Some(Outcome::Diverged {
                    reason: format!("controller: {e}"),
                    t,
                });
                break;
            }
        };
        if let Some(s) = cmd.solve {
            last_solve = (s.wall_time, Some(s.status), s.iterations);
            if s.status.is_fallback() {
                fallbacks += 1;
            }
        }
        if step % sample_every == 0 {
            let r = reference.sample(t);
            let clearance = world.clearance(t, &state, vehicle)?;
            let rpy = state.rpy();
            let sample = Sample {
                t,
                ref_pos: r.pos.into(),
                ref_vel: r.vel.into(),
                pos: state.pos_world.into(),
                vel: state.vel_world.into(),
                rpy: rpy.into(),
                cmd_roll: cmd.target.roll,
                cmd_pitch: cmd.target.pitch,
                cmd_yaw: cmd.target.yaw,
                cmd_thrust: cmd.target.thrust,
                rpm: cmd.rpm,
                solve_time: last_solve.0,
                solve_iterations: last_solve.2,
                solve_status: last_solve.1,
                clearance: clearance.map_or(f64::NAN, |c| c.distance),
                nearest: clearance.map(|c| c.obstacle),
                measured: t >= window.0 - 1e-9 && t <= window.1 + 1e-9,
            };
            last_solve = (f64::NAN, None, 0);
            samples.push(sample);
        }
        if !analytic
            && (state.pos_world - goal).norm() < mission.goal_tolerance
            && state.vel_world.norm() < mission.goal_speed
        {
            outcome = Some(Outcome::ReachedGoal { t });
            break;
        }
        if step == n_steps {
            break;
        }
        plant.step(&cmd.rpm);
        let after = plant.state();
        let t_next = t + dt;
        // Ground contacts near start and goal are take-off and landing, not collisions.
        let in_zone = [start, goal]
            .iter()
            .any(|p| (after.pos_world.xy() - p.xy()).norm() < mission.takeoff_zone_radius);
        let hit = if in_zone {
            world.contact_obstacles(t_next, &after, vehicle)?
        } else {
            world.contact(t_next, &after, vehicle)?
        };
        // The run stops at the first contact event (SPEC §1), so each run has at most one.
        if let Some(id) = hit {
            collisions.push(CollisionEvent {
                t: t_next,
                obstacle: world.name(id).to_string(),
                pos: after.pos_world.into(),
            });
            outcome = Some(Outcome::Collision {
                obstacle: world.name(id).to_string(),
                t: t_next,
            });
            break;
        }
    }
    let flight_wall_s = flight_clock.elapsed().as_secs_f64();
    let outcome = outcome.unwrap_or(if analytic {
        Outcome::Completed { t }
    } else {
        Outcome::TimeLimit { t: time_limit }
    });
    let metrics = Metrics::compute(
        &samples,
        weight,
        period,
        collisions.len(),
        fallbacks,
        |id| world.name(id).to_string(),
    );
    if !opts.keep_samples {
        samples = Vec::new();
    }
    Ok(Episode {
        outcome,
        metrics,
        samples,
        collisions,
        plan,
        world: world.clone(),
        controller: controller.name().to_string(),
        plan_wall_s,
        flight_wall_s,
        sim_time_s: t,
    })
}

fn diverged(state: &State, bounds: &quadnav_core::Aabb, t: f64) -> Option<Outcome> {
    if !state.is_finite() {
        return Some(Outcome::Diverged {
            reason: "state is not finite".into(),
            t,
        });
    }
    if !bounds.contains(&state.pos_world) {
        return Some(Outcome::Diverged {
            reason: format!(
                "left the flight bounds at {:?}",
                <[f64; 3]>::from(state.pos_world)
            ),
            t,
        });
    }
    None
}
