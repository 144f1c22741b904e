//! The one closed loop every caller flies (`quadnav run`, `sweep`, `serve`, the examples and the
//! tests): world → observations → replanner → controller → plant → checks → observers.
//!
//! - [`Scene`]: the true world as it evolves (moving obstacles by their laws, people by their
//!   walking model, obstacles appearing at their `spawn_at`).
//! - [`Autonomy`]: what runs on the drone: perception turns the scene into observations, the
//!   optional [`Replanner`] replaces the reference, the controller flies it. It never reads a
//!   motion law; `serve` drives it directly with the client's state (the client is the plant).
//! - [`Episode`]: autonomy + plant + checks (divergence, goal, contact with the true world),
//!   one [`Observer::on_tick`] per plant step for metrics, logs and recorders.
//!
//! Per plant step k at t = k·dt: the state is checked for divergence, the sensors measure the
//! scene at t, the replanner may act, the controller computes the command, observers see the
//! tick, the goal is checked; then the plant and the scene both advance to t + dt and the drone
//! is checked for contact against the scene at t + dt.

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_control::{ControlError, Controller};
use quadnav_core::{
    Command, CoreError, Observation, Reference, Sampled, State, Track, Tracked, Vehicle, World,
};
use serde::Serialize;

use crate::crowd::{Crowd, DroneAgent};
use crate::pacing::{Paced, Pacer, PacingConfig};
use crate::perception::Perception;
use crate::sensors::Sensing;
use crate::wind::Wind;
use crate::Plant;

/// Longest step the people are advanced by at once, s.
const MAX_CROWD_DT: f64 = 1.0 / 240.0;
/// A drone slower than this (m/s) at contact is stationary: the contact is passive.
const STATIONARY_SPEED: f64 = 0.1;

/// How an episode ended.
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
        /// True when the drone moved into the obstacle (always for static ones); false when a
        /// moving obstacle ran into a drone that was stationary or moving away from it.
        at_fault: bool,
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

/// Why an episode could not go on (not an outcome: a fault of the set-up or the tools).
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The world could not answer a query or be updated.
    #[error("world: {0}")]
    World(#[from] CoreError),
}

/// The true world as it evolves.
pub struct Scene {
    world: World,
    crowd: Option<Crowd>,
    /// World index of crowd person k, and the height of its centre, m.
    people: Vec<(usize, f64)>,
}

impl Scene {
    /// A scene of `world` whose driven obstacles `people[k]` (world index) are person k of
    /// `crowd`, their centres at the heights the world gives them now.
    pub fn new(world: World, crowd: Option<Crowd>, people: Vec<usize>) -> Result<Self, CoreError> {
        let n = crowd.as_ref().map_or(0, |c| c.len());
        if people.len() != n {
            return Err(CoreError::invalid(
                "world.people",
                format!(
                    "{} people in the crowd, {} driven obstacles",
                    n,
                    people.len()
                ),
            ));
        }
        let people = people
            .into_iter()
            .map(|i| (i, world.obstacle_position(i, 0.0).z))
            .collect();
        let mut scene = Self {
            world,
            crowd,
            people,
        };
        scene.place()?;
        Ok(scene)
    }

    /// A scene without people.
    pub fn still(world: World) -> Self {
        Self {
            world,
            crowd: None,
            people: Vec::new(),
        }
    }

    fn place(&mut self) -> Result<(), CoreError> {
        if let Some(c) = &self.crowd {
            for (k, &(i, z)) in self.people.iter().enumerate() {
                let p = c.position(k);
                self.world.set_driven_position(i, [p.x, p.y, z])?;
            }
        }
        Ok(())
    }

    /// The true world now.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The true world, for the record.
    pub fn into_world(self) -> World {
        self.world
    }

    /// The people's model, if any.
    pub fn crowd(&self) -> Option<&Crowd> {
        self.crowd.as_ref()
    }

    /// The crowd person behind world obstacle `i`, if it is one.
    pub fn person_of(&self, i: usize) -> Option<usize> {
        self.people.iter().position(|&(j, _)| j == i)
    }

    /// The true velocity of obstacle `i` at `t`, m/s: the walking model's for a person, a
    /// central difference (±1 ms) of the motion law otherwise (0 for fixed obstacles); `None`
    /// for a driven obstacle the scene does not move.
    pub fn velocity(&self, i: usize, t: f64) -> Option<Vector3<f64>> {
        match &self.world.obstacles().get(i)?.motion {
            quadnav_core::Motion::Fixed { .. } => Some(Vector3::zeros()),
            quadnav_core::Motion::Driven { .. } => {
                let v = self.crowd.as_ref()?.velocity(self.person_of(i)?);
                Some(Vector3::new(v.x, v.y, 0.0))
            }
            m => {
                let h = 1e-3;
                Some((m.position(t + h) - m.position(t - h)) / (2.0 * h))
            }
        }
    }

    /// Advances the people by `dt` (s), reacting ones seeing the drone `state` with collision
    /// radius `radius` (m).
    pub fn advance(&mut self, dt: f64, state: &State, radius: f64) -> Result<(), CoreError> {
        let Some(c) = &mut self.crowd else {
            return Ok(());
        };
        let drone = DroneAgent {
            pos: [state.pos_world.x, state.pos_world.y],
            vel: [state.vel_world.x, state.vel_world.y],
            radius,
        };
        let mut left = dt;
        while left > 1e-12 {
            let h = left.min(MAX_CROWD_DT);
            c.step(h, Some(&drone));
            left -= h;
        }
        self.place()
    }

    /// The exact future of the people who ignore the drone for `duration` (s), simulated at
    /// step `dt` exactly as [`Scene::advance`] moves them and kept every `keep` steps (linear in
    /// between; `None` for people who react: nobody can know theirs). Entry k is person k.
    pub fn foresee(&self, dt: f64, keep: usize, duration: f64) -> Vec<Option<Arc<dyn Track>>> {
        let Some(c) = &self.crowd else {
            return Vec::new();
        };
        let keep = keep.max(1);
        let mut sim = c.clone();
        let steps = (duration / dt).ceil().max(0.0) as usize;
        let mut tracks: Vec<Vec<Vector3<f64>>> =
            vec![Vec::with_capacity(steps / keep + 2); c.len()];
        for step in 0..=steps {
            if step % keep == 0 {
                for (k, &(_, z)) in self.people.iter().enumerate() {
                    let p = sim.position(k);
                    tracks[k].push(Vector3::new(p.x, p.y, z));
                }
            }
            if step < steps {
                let mut left = dt;
                while left > 1e-12 {
                    let h = left.min(MAX_CROWD_DT);
                    sim.step(h, None);
                    left -= h;
                }
            }
        }
        let dt = dt * keep as f64;
        tracks
            .into_iter()
            .enumerate()
            .map(|(k, points)| {
                (!c.reacts(k)).then(|| {
                    Arc::new(Sampled {
                        t0: c.time(),
                        dt,
                        points,
                    }) as Arc<dyn Track>
                })
            })
            .collect()
    }

    /// The tracked obstacles of the world (moving, driven, appearing), with oracles: motion laws
    /// for scripted ones, the foreseen future for people who ignore the drone (`horizon` s,
    /// simulated at step `dt` and kept every `keep` steps), none for people who react.
    pub fn tracked_with_oracles(&self, dt: f64, keep: usize, horizon: f64) -> Vec<Tracked> {
        let mut tracked = self.world.tracked();
        let idx = self.world.tracked_indices();
        let futures = self.foresee(dt, keep, horizon);
        for (k, (i, _)) in self.people.iter().enumerate() {
            if let Some(j) = idx.iter().position(|x| x == i) {
                tracked[j].oracle = futures.get(k).cloned().flatten();
            }
        }
        tracked
    }
}

/// What the drone knows when it replans.
pub struct Known<'a> {
    /// The static world it was given.
    pub world: &'a World,
    /// The obstacles it tracks.
    pub tracked: &'a [Tracked],
    /// Its last observation of each (`None`: not seen yet).
    pub last: &'a [Option<Observation>],
}

/// A replanner's decision.
pub struct Replan {
    /// Why it replanned (`blocked by box`, `stalled`, `scheduled`).
    pub reason: String,
    /// The new reference (for all t), or why planning failed.
    pub reference: Result<Arc<dyn Reference>, String>,
    /// Simulated time from which it is flown, s (the planner's deadline after the request).
    pub apply_at: f64,
    /// Wall time the planner took, s.
    pub wall_s: f64,
}

/// Decides when to replan and plans (implemented over the planners by the `quadnav` crate).
pub trait Replanner: Send {
    /// Called at every control tick with the reference flown; returns a replan when one is
    /// due (and was carried out).
    fn check(
        &mut self,
        t: f64,
        state: &State,
        reference: &Arc<dyn Reference>,
        known: &Known<'_>,
    ) -> Option<Replan>;
}

/// One replan of an episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplanEvent {
    /// Request time, s.
    pub t: f64,
    /// Why.
    pub reason: String,
    /// When the new reference took over, s (`None`: planning failed, the old one stays).
    pub applied_at: Option<f64>,
    /// Planner wall time, s.
    pub wall_s: f64,
    /// Why planning failed, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// An observation a client sends (`serve`): a tracked obstacle's position at `stamp`, and its
/// velocity if the client knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClientObservation {
    /// Tracked id.
    pub id: usize,
    /// Time of the measurement, s.
    pub stamp: f64,
    /// Centre, m.
    pub pos: Vector3<f64>,
    /// Velocity, m/s (estimated from successive positions when absent).
    pub vel: Option<Vector3<f64>>,
}

/// What runs on the drone.
pub struct Autonomy {
    controller: Box<dyn Controller>,
    perception: Perception,
    static_world: Arc<World>,
    tracked: Vec<Tracked>,
    /// The reference flown now (the planned one, delayed by the pacer).
    reference: Arc<dyn Reference>,
    /// The reference as planned (or replanned, or sent by a client).
    planned: Arc<dyn Reference>,
    pacer: Option<Pacer>,
    replanner: Option<Box<dyn Replanner>>,
    pending: Option<(f64, Arc<dyn Reference>)>,
    replans: Vec<ReplanEvent>,
    observations: Vec<Observation>,
    next_check: Option<f64>,
}

impl Autonomy {
    /// The drone's software: `controller` (built for `static_world` and `tracked`) flying
    /// `reference`, sensing with `perception`, replanning with `replanner` if given.
    pub fn new(
        controller: Box<dyn Controller>,
        perception: Perception,
        static_world: Arc<World>,
        tracked: Vec<Tracked>,
        reference: Arc<dyn Reference>,
        replanner: Option<Box<dyn Replanner>>,
    ) -> Self {
        Self {
            controller,
            perception,
            static_world,
            tracked,
            planned: reference.clone(),
            reference,
            pacer: None,
            replanner,
            pending: None,
            replans: Vec::new(),
            observations: Vec::new(),
            next_check: None,
        }
    }

    /// Paces the reference (`[pacing]`, see [`crate::pacing`]) when `cfg.enabled`.
    pub fn with_pacing(mut self, cfg: &PacingConfig) -> Self {
        self.pacer = cfg.enabled.then(|| Pacer::new(cfg));
        self
    }

    /// How far the paced reference has fallen behind the planned one, s (0 without pacing).
    pub fn pacing_delay(&self) -> f64 {
        self.pacer.as_ref().map_or(0.0, Pacer::delay)
    }

    /// Flies `reference` from now on, undelayed.
    fn install(&mut self, reference: Arc<dyn Reference>) {
        if let Some(p) = self.pacer.as_mut() {
            p.restart();
        }
        self.planned = reference.clone();
        self.reference = reference;
    }

    /// Slows the reference's clock since the last tick for a drone lagging behind it.
    fn pace(&mut self, t: f64, state: &State) {
        let Some(pacer) = self.pacer.as_mut() else {
            return;
        };
        let lag = (state.pos_world - self.reference.sample(t).pos).norm();
        if pacer.advance(t, lag) {
            self.reference = Arc::new(Paced {
                inner: self.planned.clone(),
                delay: pacer.delay(),
            });
        }
    }

    /// One tick at time `t` with the measured `state`: observe the true `scene` through the
    /// sensors (or take the client's observations instead), maybe replan, pace the reference,
    /// then control.
    pub fn tick(
        &mut self,
        t: f64,
        state: &State,
        scene: Option<&World>,
        client: Option<&[ClientObservation]>,
    ) -> Result<Command, ControlError> {
        self.observations.clear();
        match client {
            Some(obs) => {
                for o in obs {
                    if let Some(seen) = self.perception.ingest(o.id, o.stamp, o.pos, o.vel) {
                        self.observations.push(seen);
                    }
                }
            }
            None => {
                if let Some(world) = scene {
                    let seen = self.perception.sense(t, &state.pos_world, world);
                    self.observations.extend_from_slice(seen);
                }
            }
        }
        if !self.observations.is_empty() {
            self.controller.observe(&self.observations);
        }
        self.maybe_replan(t, state);
        self.pace(t, state);
        self.controller.update(t, state, self.reference.as_ref())
    }

    fn maybe_replan(&mut self, t: f64, state: &State) {
        if let Some((at, _)) = &self.pending {
            if t + 1e-9 >= *at {
                if let Some((_, r)) = self.pending.take() {
                    self.install(r);
                }
            }
        }
        let period = self.controller.control_period();
        let due = self.next_check.is_none_or(|n| t + 1e-9 >= n);
        if !due || self.pending.is_some() {
            return;
        }
        self.next_check = Some(t + period);
        let Some(rp) = self.replanner.as_mut() else {
            return;
        };
        let known = Known {
            world: &self.static_world,
            tracked: &self.tracked,
            last: self.perception.last(),
        };
        let Some(plan) = rp.check(t, state, &self.reference, &known) else {
            return;
        };
        let (applied_at, error) = match plan.reference {
            Ok(r) => {
                let at = plan.apply_at.max(t);
                self.pending = Some((at, r));
                (Some(at), None)
            }
            Err(e) => (None, Some(e)),
        };
        self.replans.push(ReplanEvent {
            t,
            reason: plan.reason,
            applied_at,
            wall_s: plan.wall_s,
            error,
        });
    }

    /// Replaces the reference flown from now on (a client's target); `keep_replanning = false`
    /// also switches the replanner off (it would plan over the client's reference).
    pub fn set_reference(&mut self, reference: Arc<dyn Reference>, keep_replanning: bool) {
        self.install(reference);
        if !keep_replanning {
            self.replanner = None;
            self.pending = None;
        }
    }

    /// The controller, taken out (to fly it again elsewhere).
    pub fn into_controller(self) -> Box<dyn Controller> {
        self.controller
    }

    /// Resets the controller (its plan, integrators and observations).
    pub fn reset(&mut self) {
        self.controller.reset();
    }

    /// Forgets every observation, in the perception and in the controller (whose plan restarts):
    /// for a switch to another source of observations.
    pub fn forget_observations(&mut self) {
        self.perception.reset();
        self.controller.reset();
    }

    /// The controller.
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// The reference flown now.
    pub fn reference(&self) -> &Arc<dyn Reference> {
        &self.reference
    }

    /// Observations delivered at the last tick.
    pub fn observations(&self) -> &[Observation] {
        &self.observations
    }

    /// The perception.
    pub fn perception(&self) -> &Perception {
        &self.perception
    }

    /// The tracked obstacles.
    pub fn tracked(&self) -> &[Tracked] {
        &self.tracked
    }

    /// Replans so far.
    pub fn replans(&self) -> &[ReplanEvent] {
        &self.replans
    }
}

/// Where the episode ends well.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Goal position, m.
    pub pos: Vector3<f64>,
    /// Distance within which it counts as reached, m.
    pub tolerance: f64,
    /// Speed below which it counts as reached, m/s.
    pub speed: f64,
}

/// The rules of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRules {
    /// Simulated time limit, s.
    pub time_limit: f64,
    /// `Some`: reaching it ends the episode; `None`: flying to the time limit completes it (an
    /// analytic reference).
    pub goal: Option<Goal>,
    /// Ground contacts within `zone_radius` (horizontally) of these points are take-off and
    /// landing, not collisions.
    pub zones: Vec<Vector3<f64>>,
    /// See `zones`, m.
    pub zone_radius: f64,
}

impl EpisodeRules {
    /// True when `state` is within the goal's tolerance and slower than its speed.
    pub fn reached_goal(&self, state: &State) -> bool {
        self.goal.as_ref().is_some_and(|g| {
            (state.pos_world - g.pos).norm() < g.tolerance && state.vel_world.norm() < g.speed
        })
    }

    /// The collision outcome, if the drone in `after` touches `world` at `t` (ground contacts
    /// inside a take-off zone do not count), with who was at fault.
    pub fn contact(
        &self,
        world: &World,
        t: f64,
        after: &State,
        vehicle: &Vehicle,
    ) -> Result<Option<Outcome>, CoreError> {
        // Ground contacts near start and goal are take-off and landing, not collisions.
        let in_zone = self
            .zones
            .iter()
            .any(|p| (after.pos_world.xy() - p.xy()).norm() < self.zone_radius);
        let hit = if in_zone {
            world.contact_obstacles(t, after, vehicle)?
        } else {
            world.contact(t, after, vehicle)?
        };
        Ok(hit.map(|id| {
            let at_fault = match id {
                // A fixed obstacle (one that appeared too) cannot run into anything.
                quadnav_core::ObstacleId::Index(i) if !world.obstacles()[i].motion.is_fixed() => {
                    let d = world.obstacle_position(i, t) - after.pos_world;
                    let v = after.vel_world;
                    let d_xy = Vector3::new(d.x, d.y, 0.0);
                    let towards = d_xy.norm() > 1e-9 && v.dot(&d_xy) > 0.0;
                    v.norm() >= STATIONARY_SPEED && towards
                }
                _ => true,
            };
            Outcome::Collision {
                obstacle: world.name(id).to_string(),
                t,
                at_fault,
            }
        }))
    }

    /// The divergence outcome, if `state` is not finite or outside `bounds` at `t`.
    pub fn diverged(state: &State, bounds: &quadnav_core::Aabb, t: f64) -> Option<Outcome> {
        diverged(state, bounds, t)
    }
}

/// What observers see after the controller has acted at one plant step.
pub struct Tick<'a> {
    /// Plant step index.
    pub step: usize,
    /// Time, s.
    pub t: f64,
    /// The true state (what the metrics measure).
    pub state: &'a State,
    /// The state the drone's software got: the estimate, or the true state with ideal sensing.
    pub estimate: &'a State,
    /// The command just computed.
    pub cmd: &'a Command,
    /// The true world at `t`.
    pub world: &'a World,
    /// The drone's software.
    pub autonomy: &'a Autonomy,
    /// The vehicle.
    pub vehicle: &'a Vehicle,
}

/// Hooks into the loop: metrics, logs, recorders.
pub trait Observer {
    /// Called once per plant step after the controller acted.
    fn on_tick(&mut self, tick: &Tick<'_>) -> Result<(), CoreError>;
}

impl<F: FnMut(&Tick<'_>) -> Result<(), CoreError>> Observer for F {
    fn on_tick(&mut self, tick: &Tick<'_>) -> Result<(), CoreError> {
        self(tick)
    }
}

/// One episode: the autonomy flying the plant through the scene.
pub struct Episode {
    scene: Scene,
    autonomy: Autonomy,
    plant: Plant,
    rules: EpisodeRules,
    sensing: Option<Sensing>,
    wind: Option<Wind>,
}

impl Episode {
    /// Assembles an episode.
    pub fn new(scene: Scene, autonomy: Autonomy, plant: Plant, rules: EpisodeRules) -> Self {
        Self {
            scene,
            autonomy,
            plant,
            rules,
            sensing: None,
            wind: None,
        }
    }

    /// The drone flies on the estimate of `sensing` instead of the true state.
    pub fn with_sensing(mut self, sensing: Option<Sensing>) -> Self {
        self.sensing = sensing;
        self
    }

    /// The plant flies in `wind` (the plant's drag should be on: the wind acts through it).
    pub fn with_wind(mut self, wind: Option<Wind>) -> Self {
        self.wind = wind;
        self
    }

    /// The sensors and estimator, when the drone flies on an estimate.
    pub fn sensing(&self) -> Option<&Sensing> {
        self.sensing.as_ref()
    }

    /// The drone's software.
    pub fn autonomy(&self) -> &Autonomy {
        &self.autonomy
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Takes the episode apart after a run.
    pub fn into_parts(self) -> (Scene, Autonomy, Plant) {
        (self.scene, self.autonomy, self.plant)
    }

    /// Flies to the end; returns the outcome and the simulated time reached.
    pub fn run(
        &mut self,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(Outcome, f64), EpisodeError> {
        let dt = self.plant.dt();
        let n_steps = (self.rules.time_limit / dt).round() as usize;
        let vehicle = self.plant.vehicle().clone();
        let radius = vehicle.collision_radius;
        let bounds = self.scene.world().bounds();
        let mut t = 0.0;
        for step in 0..=n_steps {
            t = step as f64 * dt;
            let state = self.plant.state();
            if let Some(o) = diverged(&state, &bounds, t) {
                return Ok((o, t));
            }
            let estimate = self.sensing.as_ref().map_or(state, Sensing::estimate);
            if let Some(o) = diverged(&estimate, &bounds, t) {
                let reason = match o {
                    Outcome::Diverged { reason, .. } => format!("estimate: {reason}"),
                    _ => "estimate diverged".into(),
                };
                return Ok((Outcome::Diverged { reason, t }, t));
            }
            let cmd = match self
                .autonomy
                .tick(t, &estimate, Some(self.scene.world()), None)
            {
                Ok(c) => c,
                Err(e) => {
                    return Ok((
                        Outcome::Diverged {
                            reason: format!("controller: {e}"),
                            t,
                        },
                        t,
                    ))
                }
            };
            let tick = Tick {
                step,
                t,
                state: &state,
                estimate: &estimate,
                cmd: &cmd,
                world: self.scene.world(),
                autonomy: &self.autonomy,
                vehicle: &vehicle,
            };
            for o in observers.iter_mut() {
                o.on_tick(&tick)?;
            }
            if self.rules.reached_goal(&state) {
                return Ok((Outcome::ReachedGoal { t }, t));
            }
            if step == n_steps {
                break;
            }
            if let Some(w) = &self.wind {
                self.plant.set_air(w.velocity(t));
            }
            match &mut self.sensing {
                Some(s) => {
                    let mut k = 0usize;
                    self.plant.step_observed(&cmd.rpm, s.substeps(), |p, h| {
                        k += 1;
                        s.sample(t + k as f64 * h, h, &p.state(), &p.specific_force());
                    });
                    s.evaluate();
                }
                None => self.plant.step(&cmd.rpm),
            }
            if let Some(w) = &mut self.wind {
                w.advance(dt);
            }
            let after = self.plant.state();
            self.scene.advance(dt, &state, radius)?;
            let t_next = t + dt;
            if let Some(o) = self
                .rules
                .contact(self.scene.world(), t_next, &after, &vehicle)?
            {
                return Ok((o, t_next));
            }
        }
        let end = if self.rules.goal.is_some() {
            Outcome::TimeLimit {
                t: self.rules.time_limit,
            }
        } else {
            Outcome::Completed { t }
        };
        Ok((end, t))
    }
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
