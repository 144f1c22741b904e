//! Shared closed-loop helpers for the integration tests: a minimal runner (controller, then plant
//! step, every 1/240 s) and the RMSE of SPEC §7 sampled at the control rate.
#![allow(dead_code)]

use std::sync::Arc;

use quadnav_control::{build_controller, Controller, ControllerConfig, ControllerKind};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Reference, State, Vehicle, World};
use quadnav_sim::{Plant, PlantConfig};

/// Plant step, s.
pub const DT: f64 = 1.0 / 240.0;
/// g, m/s².
pub const G: f64 = 9.8;

/// An empty world (no ground, no obstacles).
pub fn empty_world() -> Arc<World> {
    Arc::new(World::new(Aabb::new([-5.0; 3], [5.0; 3]), false, G, vec![]).expect("valid world"))
}

/// Builds `kind` with default settings in `world`.
pub fn controller(kind: ControllerKind, world: Arc<World>) -> Box<dyn Controller> {
    controller_with(kind, &ControllerConfig::default(), world)
}

/// Builds `kind` with `cfg` in `world`.
pub fn controller_with(
    kind: ControllerKind,
    cfg: &ControllerConfig,
    world: Arc<World>,
) -> Box<dyn Controller> {
    build_controller(kind, cfg, &Vehicle::cf2x(), world).expect("controller builds")
}

/// Result of a closed-loop flight.
pub struct Flight {
    /// (t, reference position, position) at every control step.
    pub samples: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    /// Every plant state.
    pub states: Vec<(f64, State)>,
}

impl Flight {
    /// RMSE of ‖p_ref − p‖ over samples with t in [t0, t1], m.
    pub fn rmse(&self, t0: f64, t1: f64) -> f64 {
        let e: Vec<f64> = self
            .samples
            .iter()
            .filter(|s| s.0 >= t0 - 1e-9 && s.0 <= t1 + 1e-9)
            .map(|s| (s.1 - s.2).norm_squared())
            .collect();
        (e.iter().sum::<f64>() / e.len() as f64).sqrt()
    }

    /// Largest ‖p_ref − p‖ over samples with t in [t0, t1], m.
    pub fn max_error(&self, t0: f64, t1: f64) -> f64 {
        self.samples
            .iter()
            .filter(|s| s.0 >= t0 - 1e-9 && s.0 <= t1 + 1e-9)
            .map(|s| (s.1 - s.2).norm())
            .fold(0.0, f64::max)
    }
}

/// Flies `controller` from `start` for `duration` s with plant switches `plant`, calling
/// `inspect` after every controller update.
pub fn fly_with(
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    start: State,
    duration: f64,
    plant: PlantConfig,
    mut inspect: impl FnMut(f64, &dyn Controller, &State),
) -> Flight {
    let mut p = Plant::new(Vehicle::cf2x(), G, plant, start);
    let every = (controller.control_period() / DT).round() as usize;
    let steps = (duration / DT).round() as usize;
    let mut samples = Vec::new();
    let mut states = Vec::new();
    for i in 0..=steps {
        let t = i as f64 * DT;
        let s = p.state();
        let cmd = controller
            .update(t, &s, reference)
            .expect("controller update");
        assert!(cmd.rpm.iter().all(|r| r.is_finite()));
        inspect(t, controller, &s);
        if i % every == 0 {
            samples.push((t, reference.sample(t).pos, s.pos_world));
        }
        states.push((t, s));
        p.step(&cmd.rpm);
    }
    Flight { samples, states }
}

/// [`fly_with`] on the default plant without inspection.
pub fn fly(
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    start: State,
    duration: f64,
) -> Flight {
    fly_with(
        controller,
        reference,
        start,
        duration,
        PlantConfig::default(),
        |_, _, _| {},
    )
}
