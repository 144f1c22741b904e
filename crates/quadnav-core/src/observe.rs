//! What a controller may know about the obstacles it cannot know beforehand (moving ones and
//! ones that appear): their silhouettes (name, shape, orientation) up front, and observations
//! (position, estimated velocity, at a time stamp) as the episode goes. Never their motion laws,
//! except through [`Track`] for the `oracle` prediction ablation.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::world::{Motion, Obstacle, World};

/// One obstacle's observed state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Index into the tracked list the controller was built with ([`World::tracked`]).
    pub id: usize,
    /// When the measurement was taken, s (the observation reaches the controller later by the
    /// sensor latency).
    pub stamp: f64,
    /// Centre, world frame, m.
    pub pos: Vector3<f64>,
    /// Velocity estimated from successive positions, m/s.
    pub vel: Vector3<f64>,
    /// Root mean square of the acceleration seen so far (from successive velocity estimates),
    /// m/s²: how far the obstacle departs from constant velocity.
    pub accel_rms: f64,
    /// Standard deviation of the position noise, m (0 for ideal perception).
    pub pos_std: f64,
    /// False while the velocity is a guess (0 m/s from a single measurement): such an
    /// obstacle is not known to stand still.
    pub velocity_known: bool,
}

/// A future the episode knows exactly (a motion law, or a recorded trajectory of people who
/// ignore the drone): only the `oracle` prediction ablation reads it.
pub trait Track: Send + Sync {
    /// Centre at time `t`, m.
    fn position(&self, t: f64) -> Vector3<f64>;
}

impl Track for Motion {
    fn position(&self, t: f64) -> Vector3<f64> {
        Motion::position(self, t)
    }
}

/// A trajectory sampled every `dt` seconds from `t0`, linearly interpolated, held at its ends.
#[derive(Debug, Clone)]
pub struct Sampled {
    /// Time of the first sample, s.
    pub t0: f64,
    /// Sample spacing, s.
    pub dt: f64,
    /// Centres, m.
    pub points: Vec<Vector3<f64>>,
}

impl Track for Sampled {
    fn position(&self, t: f64) -> Vector3<f64> {
        let (Some(first), Some(last)) = (self.points.first(), self.points.last()) else {
            return Vector3::zeros();
        };
        let u = (t - self.t0) / self.dt;
        if u.is_nan() || u <= 0.0 {
            return *first;
        }
        let k = u.floor() as usize;
        if k + 1 >= self.points.len() {
            return *last;
        }
        let f = u - k as f64;
        self.points[k] * (1.0 - f) + self.points[k + 1] * f
    }
}

/// One obstacle a controller learns about by observation.
#[derive(Clone)]
pub struct Tracked {
    /// Name, shape and orientation; its motion is [`Motion::Driven`] at the origin and its
    /// `spawn_at` cleared (the silhouette says nothing of where or when).
    pub silhouette: Obstacle,
    /// Its exact future, for the `oracle` ablation only (`None` when the episode cannot know
    /// it, e.g. people who react to the drone).
    pub oracle: Option<Arc<dyn Track>>,
}

impl std::fmt::Debug for Tracked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tracked")
            .field("silhouette", &self.silhouette.name)
            .field("oracle", &self.oracle.is_some())
            .finish()
    }
}

impl Obstacle {
    /// The obstacle's name, shape and orientation, nothing of its motion or spawn time.
    pub fn silhouette(&self) -> Obstacle {
        Obstacle {
            name: self.name.clone(),
            shape: self.shape,
            rpy: self.rpy,
            motion: Motion::Driven { position: [0.0; 3] },
            spawn_at: None,
        }
    }
}

impl World {
    /// Silhouettes of the obstacles a controller has to observe, with their motion laws as
    /// oracles (driven obstacles get none: the episode may supply a recorded one).
    pub fn tracked(&self) -> Vec<Tracked> {
        self.tracked_indices()
            .iter()
            .map(|&i| {
                let o = &self.obstacles()[i];
                let oracle: Option<Arc<dyn Track>> = match &o.motion {
                    Motion::Driven { .. } => None,
                    m => Some(Arc::new(m.clone())),
                };
                Tracked {
                    silhouette: o.silhouette(),
                    oracle,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_interpolates_and_holds_its_ends() {
        let s = Sampled {
            t0: 1.0,
            dt: 0.5,
            points: vec![Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0)],
        };
        assert_eq!(s.position(0.0), Vector3::zeros());
        assert!((s.position(1.25).x - 0.5).abs() < 1e-12);
        assert_eq!(s.position(9.0).x, 1.0);
        assert_eq!(s.position(f64::NAN), Vector3::zeros());
    }
}
