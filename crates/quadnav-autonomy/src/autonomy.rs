//! What runs on the drone: perception turns the scene into observations, the optional
//! [`Replanner`] replaces the reference, the pacer slows it for a drone held back, and the
//! controller flies it. It never reads a motion law. [`crate::Episode::step`] ticks it once
//! per plant step; [`crate::ClientLoop::step`] once per request of a client that is the plant.

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_control::{ControlError, Controller};
use quadnav_core::{Command, Observation, Reference, State, Tracked, World};

use crate::pacing::{Paced, Pacer, PacingConfig};
use crate::perception::Perception;
use crate::replan::{Known, ReplanEvent, Replanner};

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

    /// The static world the drone was given.
    pub fn static_world(&self) -> &Arc<World> {
        &self.static_world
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
