//! The loop for a client that is the plant (`quadnav serve`, the Python `Controller`): the
//! client sends its state at its own times, the drone's software answers with a command, and the
//! client's physics flies it.
//!
//! Per call with the client's time t and state: the scene (the scenario's moving obstacles and
//! people, simulated here until the client sends observations of its own) follows the client's
//! clock forward to t, then [`Autonomy::tick`] — the same tick [`crate::Episode::step`] runs —
//! senses it (or takes the client's observations), may replan, paces and controls. What
//! `Episode::step` does beyond that (the plant step, the sensors, the wind, the rules) is the
//! client's: its simulator holds the physics and decides what ends an episode.

use quadnav_control::ControlError;
use quadnav_core::{Command, CoreError, SolveInfo, State};

use crate::autonomy::{Autonomy, ClientObservation};
use crate::scene::Scene;

/// Longest stretch of the client's time the scene is advanced by in one call, s: a jump in the
/// client's clock does not stall the loop.
pub const MAX_SCENE_ADVANCE: f64 = 1.0;

/// Why a client step could not give a command.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// The scene could not be advanced.
    #[error("scene: {0}")]
    Scene(#[from] CoreError),
    /// The controller could not compute a command.
    #[error("controller: {0}")]
    Controller(#[from] ControlError),
    /// The controller computed a command that is not finite; it was reset.
    #[error("the controller produced a non-finite command; it was reset")]
    NotFinite,
}

/// What one client step gave.
#[derive(Debug, Clone)]
pub struct ClientStep {
    /// The command of the last substep.
    pub command: Command,
    /// The outer loop's solve, if it ran in any substep (the last one that did).
    pub solve: Option<SolveInfo>,
    /// Seconds of the client's clock the scene could not follow in this step (beyond
    /// [`MAX_SCENE_ADVANCE`]); 0 when it followed all of it.
    pub scene_skipped_s: f64,
}

/// The drone's software serving a client that is the plant.
pub struct ClientLoop {
    autonomy: Autonomy,
    scene: Scene,
    scene_t: f64,
    drone_radius: f64,
    /// The client has sent observations: the scene is no longer sensed.
    client_perception: bool,
    last_t: Option<f64>,
}

impl ClientLoop {
    /// `autonomy` flying for a client through `scene` (at time 0), the drone's collision radius
    /// `drone_radius` (m) for the people who react to it.
    pub fn new(autonomy: Autonomy, scene: Scene, drone_radius: f64) -> Self {
        Self {
            autonomy,
            scene,
            scene_t: 0.0,
            drone_radius,
            client_perception: false,
            last_t: None,
        }
    }

    /// The drone's software.
    pub fn autonomy(&self) -> &Autonomy {
        &self.autonomy
    }

    /// The drone's software, to change its reference or reset it.
    pub fn autonomy_mut(&mut self) -> &mut Autonomy {
        &mut self.autonomy
    }

    /// The scene as simulated here.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// True once the client has sent observations of its own.
    pub fn client_perception(&self) -> bool {
        self.client_perception
    }

    /// The client's time of the last successful step, s.
    pub fn last_time(&self) -> Option<f64> {
        self.last_t
    }

    /// One step at the client's time `t` (s) with its `state`, and its observations if it sends
    /// any (from the first on, the scene is no longer sensed, and what the drone had perceived
    /// of it is forgotten). With `substeps` > 1 the autonomy ticks that many times over the
    /// interval since the previous step, ending at `t`, with the same state (the client's
    /// observations delivered with the last). On an error the session's clock and source of
    /// observations stay as they were; the scene, a switch to the client's observations and the
    /// substeps already ticked are not undone.
    pub fn step(
        &mut self,
        t: f64,
        state: &State,
        observations: Option<&[ClientObservation]>,
        substeps: usize,
    ) -> Result<ClientStep, ClientError> {
        let client_perception = self.client_perception || observations.is_some();
        // The scene follows the client's clock forward (never back).
        let mut scene_skipped_s = 0.0;
        if !client_perception && t > self.scene_t {
            let span = t - self.scene_t;
            if span > MAX_SCENE_ADVANCE && self.scene.crowd().is_some() {
                scene_skipped_s = span - MAX_SCENE_ADVANCE;
            }
            self.scene
                .advance(span.min(MAX_SCENE_ADVANCE), state, self.drone_radius)?;
            self.scene_t = t;
        }
        // Switching to the client's observations: nothing of the simulated scene may linger in
        // the estimates or the prediction.
        if client_perception && !self.client_perception {
            self.autonomy.forget_observations();
        }
        let substeps = substeps.max(1);
        let span = self.last_t.map_or(0.0, |t0| (t - t0).max(0.0));
        let mut solve = None;
        // Substeps cover the interval since the previous step, ending at `t`; observations at
        // the step's time only, so with its last substep.
        for k in 0..substeps - 1 {
            let tk = t - span * (substeps - 1 - k) as f64 / substeps as f64;
            solve = self.autonomy.tick(tk, state, None, None)?.solve.or(solve);
        }
        let (scene, client) = if client_perception {
            (None, observations)
        } else {
            (Some(self.scene.world()), None)
        };
        let command = self.autonomy.tick(t, state, scene, client)?;
        let solve = command.solve.or(solve);
        if !command.is_finite() {
            // The controller restarts from the next step's state.
            self.autonomy.reset();
            return Err(ClientError::NotFinite);
        }
        self.client_perception = client_perception;
        self.last_t = Some(t);
        Ok(ClientStep {
            command,
            solve,
            scene_skipped_s,
        })
    }
}
