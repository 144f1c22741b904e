//! The one closed loop every client steps (`quadnav run`, `sweep`, the Gym environments, the
//! examples and the tests): world → sensors → estimate → autonomy → plant → checks → observers.
//!
//! - [`Scene`]: the true world as it evolves.
//! - [`Autonomy`]: what runs on the drone (perception, replanning, pacing, the controller).
//! - [`Episode`]: scene + autonomy + plant + sensing + wind + the rules (divergence, goal,
//!   contact with the true world), one [`Observer::on_tick`] per plant step for metrics, logs and
//!   recorders. [`Episode::step`] advances one plant step with a [`Pilot`] as the command source
//!   (the drone's own software, that plus a residual, or an outside policy);
//!   [`Episode::run`] is a loop of steps.
//!
//! Per plant step k at t = k·dt: the true state and the estimate are checked for divergence,
//! the pilot gives the command (the autonomy senses the scene at t, may replan, paces and
//! controls), observers see the tick, the goal and the time limit are checked; then the plant
//! (with the sensors sampling it, in the wind) and the scene both advance to t + dt and the drone
//! is checked for contact against the scene at t + dt.

use nalgebra::Vector3;
use quadnav_control::ControlError;
use quadnav_core::{AttitudeTarget, Command, CoreError, State, Vehicle, World};
use quadnav_sim::wind::Wind;
use quadnav_sim::Plant;
use serde::Serialize;

use crate::autonomy::Autonomy;
use crate::estimation::Sensing;
use crate::scene::Scene;

/// A drone slower than this (m/s) at contact is stationary: the contact is passive.
const STATIONARY_SPEED: f64 = 0.1;

/// How an episode ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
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
        reason: DivergenceReason,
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

    /// When it ended, s.
    pub fn time(&self) -> f64 {
        match self {
            Outcome::ReachedGoal { t }
            | Outcome::Completed { t }
            | Outcome::Collision { t, .. }
            | Outcome::TimeLimit { t }
            | Outcome::Diverged { t, .. } => *t,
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
#[non_exhaustive]
pub enum EpisodeError {
    /// The world could not answer a query or be updated.
    #[error("world: {0}")]
    World(#[from] CoreError),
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

/// Where a plant step's command comes from.
pub enum Pilot<'a> {
    /// The drone's own software flies (`quadnav run`, sweeps).
    Autonomy,
    /// The drone's software flies and these rotor speeds (RPM) are added to its command: a
    /// learned residual.
    Residual([f64; 4]),
    /// A policy outside the drone's software: the command from the time (s) and the state the
    /// drone got (the estimate when it flies on one). Perception, replanning and the controller
    /// of the autonomy do not run.
    External(&'a mut dyn FnMut(f64, &State) -> Result<Command, ControlError>),
}

/// One episode: the autonomy flying the plant through the scene.
pub struct Episode {
    scene: Scene,
    autonomy: Autonomy,
    plant: Plant,
    rules: EpisodeRules,
    sensing: Option<Sensing>,
    wind: Option<Wind>,
    vehicle: Vehicle,
    bounds: quadnav_core::Aabb,
    /// Plant steps to the time limit.
    n_steps: usize,
    /// The next plant step.
    k: usize,
    /// How it ended and the simulated time reached.
    end: Option<(Outcome, f64)>,
}

impl Episode {
    /// Assembles an episode.
    pub fn new(scene: Scene, autonomy: Autonomy, plant: Plant, rules: EpisodeRules) -> Self {
        let dt = plant.dt();
        let n_steps = (rules.time_limit / dt).round() as usize;
        let vehicle = plant.vehicle().clone();
        let bounds = scene.world().bounds();
        Self {
            scene,
            autonomy,
            plant,
            rules,
            sensing: None,
            wind: None,
            vehicle,
            bounds,
            n_steps,
            k: 0,
            end: None,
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

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The rules.
    pub fn rules(&self) -> &EpisodeRules {
        &self.rules
    }

    /// Simulated time of the next step, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.plant.dt()
    }

    /// The true state now.
    pub fn state(&self) -> State {
        self.plant.state()
    }

    /// The state the drone's software gets now: the estimate, or the true state with ideal
    /// sensing.
    pub fn estimate(&self) -> State {
        let state = self.plant.state();
        self.sensing.as_ref().map_or(state, Sensing::estimate)
    }

    /// How the episode ended and the simulated time reached, once it has.
    pub fn ended(&self) -> Option<&(Outcome, f64)> {
        self.end.as_ref()
    }

    /// Takes the episode apart after a run.
    pub fn into_parts(self) -> (Scene, Autonomy, Plant) {
        (self.scene, self.autonomy, self.plant)
    }

    fn finish(&mut self, outcome: Outcome, t: f64) -> Option<Outcome> {
        self.end = Some((outcome.clone(), t));
        Some(outcome)
    }

    /// The divergence of the true state or of the estimate at `t`, if either diverged.
    fn divergence(&self, state: &State, estimate: &State, t: f64) -> Option<Outcome> {
        if let Some(o) = diverged(state, &self.bounds, t) {
            return Some(o);
        }
        // With ideal sensing the estimate is the state just checked.
        self.sensing.as_ref()?;
        diverged(estimate, &self.bounds, t).map(|o| {
            let reason = match o {
                Outcome::Diverged { reason, .. } => DivergenceReason::Estimate(Box::new(reason)),
                _ => DivergenceReason::Estimate(Box::new(DivergenceReason::NotFinite)),
            };
            Outcome::Diverged { reason, t }
        })
    }

    /// Ends the episode now if the state it stands in already ends it (divergence, goal, time
    /// limit): the checks [`Episode::step`] makes around the command, without computing one.
    /// For clients that step several plant steps at a time and must know the end at once.
    /// Returns the outcome when the episode has ended.
    pub fn settle(&mut self) -> Option<&Outcome> {
        if self.end.is_none() {
            let t = self.time();
            let state = self.plant.state();
            let estimate = self.estimate();
            if let Some(o) = self.divergence(&state, &estimate, t) {
                self.finish(o, t);
            } else if self.rules.reached_goal(&state) {
                self.finish(Outcome::ReachedGoal { t }, t);
            } else if self.k >= self.n_steps {
                let o = self.time_up(t);
                self.finish(o, t);
            }
        }
        self.end.as_ref().map(|(o, _)| o)
    }

    fn time_up(&self, t: f64) -> Outcome {
        if self.rules.goal.is_some() {
            Outcome::TimeLimit {
                t: self.rules.time_limit,
            }
        } else {
            Outcome::Completed { t }
        }
    }

    /// One plant step with `pilot` as the command source; returns the outcome when the episode
    /// ends at this step (and on every call after it).
    pub fn step(
        &mut self,
        pilot: Pilot<'_>,
        observers: &mut [&mut dyn Observer],
    ) -> Result<Option<Outcome>, EpisodeError> {
        if let Some((o, _)) = &self.end {
            return Ok(Some(o.clone()));
        }
        let dt = self.plant.dt();
        let step = self.k;
        let t = step as f64 * dt;
        let state = self.plant.state();
        let estimate = self.sensing.as_ref().map_or(state, Sensing::estimate);
        if let Some(o) = self.divergence(&state, &estimate, t) {
            return Ok(self.finish(o, t));
        }
        let cmd = match pilot {
            Pilot::Autonomy => self
                .autonomy
                .tick(t, &estimate, Some(self.scene.world()), None),
            Pilot::Residual(extra) => self
                .autonomy
                .tick(t, &estimate, Some(self.scene.world()), None)
                .map(|mut c| {
                    c.rpm = std::array::from_fn(|i| c.rpm[i] + extra[i]);
                    c
                }),
            Pilot::External(policy) => policy(t, &estimate),
        };
        let cmd = match cmd {
            Ok(c) => c,
            Err(e) => {
                let reason = DivergenceReason::Controller(e);
                return Ok(self.finish(Outcome::Diverged { reason, t }, t));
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
            vehicle: &self.vehicle,
        };
        for o in observers.iter_mut() {
            o.on_tick(&tick)?;
        }
        if self.rules.reached_goal(&state) {
            return Ok(self.finish(Outcome::ReachedGoal { t }, t));
        }
        if step >= self.n_steps {
            let o = self.time_up(t);
            return Ok(self.finish(o, t));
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
        self.scene
            .advance(dt, &state, self.vehicle.collision_radius)?;
        self.k += 1;
        let t_next = t + dt;
        if let Some(o) = self
            .rules
            .contact(self.scene.world(), t_next, &after, &self.vehicle)?
        {
            return Ok(self.finish(o, t_next));
        }
        Ok(None)
    }

    /// Flies to the end with the drone's own software; returns the outcome and the simulated
    /// time reached.
    pub fn run(
        &mut self,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(Outcome, f64), EpisodeError> {
        loop {
            if self.step(Pilot::Autonomy, observers)?.is_some() {
                if let Some(end) = &self.end {
                    return Ok(end.clone());
                }
            }
        }
    }
}

/// Why an episode diverged.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum DivergenceReason {
    /// The true state stopped being finite.
    NotFinite,
    /// The drone left the flight bounds at this position, m.
    LeftBounds([f64; 3]),
    /// The estimate diverged so.
    Estimate(Box<DivergenceReason>),
    /// The controller could not compute a command.
    Controller(ControlError),
}

impl std::fmt::Display for DivergenceReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotFinite => write!(f, "state is not finite"),
            Self::LeftBounds(p) => write!(f, "left the flight bounds at {p:?}"),
            Self::Estimate(r) => write!(f, "estimate: {r}"),
            Self::Controller(e) => write!(f, "controller: {e}"),
        }
    }
}

impl Serialize for DivergenceReason {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

fn diverged(state: &State, bounds: &quadnav_core::Aabb, t: f64) -> Option<Outcome> {
    if !state.is_finite() {
        return Some(Outcome::Diverged {
            reason: DivergenceReason::NotFinite,
            t,
        });
    }
    if !bounds.contains(&state.pos_world) {
        return Some(Outcome::Diverged {
            reason: DivergenceReason::LeftBounds(state.pos_world.into()),
            t,
        });
    }
    None
}

/// An outside command, for [`Pilot::External`]: rotor speeds (RPM) with no attitude target.
pub fn external_command(rpm: [f64; 4]) -> Command {
    Command {
        rpm,
        target: AttitudeTarget {
            roll: 0.0,
            pitch: 0.0,
            yaw: 0.0,
            thrust: 0.0,
        },
        solve: None,
    }
}
