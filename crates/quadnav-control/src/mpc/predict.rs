//! Predicted obstacles along the horizon: where each observed obstacle will be at t + k·dt and
//! how much to inflate it there, from its last observation (constant velocity, optionally with
//! a growing radius) or, as an ablation, from its exact future.

use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Observation, Tracked};

use crate::config::{PredictionConfig, PredictionModel};
use crate::error::ControlError;

/// Longest look-ahead from an observation's stamp, s: beyond it a constant-velocity guess is
/// held where it got to.
const MAX_EXTRAPOLATION: f64 = 3.0;
/// An observation older than this at the time of a step is forgotten, s: an obstacle not seen
/// for so long (out of range, lost) is not avoided as a ghost.
pub const STALE_AFTER: f64 = 1.0;
/// An observation stamped this much (s) before the one held restarts the obstacle (the
/// observer's clock went back); smaller steps back are out-of-order deliveries and ignored.
const CLOCK_RESTART: f64 = 0.5;

/// The obstacles a controller observes and what it last saw of each.
#[derive(Clone, Debug)]
pub struct Predictor {
    cfg: PredictionConfig,
    tracked: Vec<Tracked>,
    last: Vec<Option<Observation>>,
}

/// One predicted obstacle at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Predicted {
    /// Centre, m.
    pub center: Vector3<f64>,
    /// Extra radius to keep, m.
    pub inflation: f64,
}

impl Predictor {
    /// A predictor for `tracked` (ids are indices into it). The oracle model needs every tracked
    /// obstacle's future.
    pub fn new(cfg: &PredictionConfig, tracked: Vec<Tracked>) -> Result<Self, ControlError> {
        cfg.validate("controller.prediction")?;
        if cfg.model == PredictionModel::Oracle {
            if let Some(t) = tracked.iter().find(|t| t.oracle.is_none()) {
                return Err(ControlError::invalid(
                    "controller.prediction.model",
                    format!(
                        "`oracle` needs the exact future of every moving obstacle, and `{}` has none (people who react to the drone cannot be foreseen)",
                        t.silhouette.name
                    ),
                ));
            }
        }
        let n = tracked.len();
        Ok(Self {
            cfg: cfg.clone(),
            tracked,
            last: vec![None; n],
        })
    }

    /// The model in use.
    pub fn model(&self) -> PredictionModel {
        self.cfg.model
    }

    /// Number of tracked obstacles.
    pub fn len(&self) -> usize {
        self.tracked.len()
    }

    /// True without tracked obstacles.
    pub fn is_empty(&self) -> bool {
        self.tracked.is_empty()
    }

    /// The tracked obstacles.
    pub fn tracked(&self) -> &[Tracked] {
        &self.tracked
    }

    /// Forgets every observation.
    pub fn reset(&mut self) {
        self.last.iter_mut().for_each(|o| *o = None);
    }

    /// Takes in observations; ones with an unknown id or non-finite numbers are ignored, and
    /// an older stamp never replaces a newer one.
    pub fn observe(&mut self, observations: &[Observation]) {
        for o in observations {
            let finite = o.pos.iter().chain(o.vel.iter()).all(|v| v.is_finite())
                && o.stamp.is_finite()
                && o.accel_rms.is_finite()
                && o.pos_std.is_finite();
            if !finite {
                continue;
            }
            if let Some(slot) = self.last.get_mut(o.id) {
                if slot.is_none_or(|s| s.stamp <= o.stamp || s.stamp - o.stamp > CLOCK_RESTART) {
                    *slot = Some(*o);
                }
            }
        }
    }

    /// Forgets observations older than [`STALE_AFTER`] at time `now` (s).
    pub fn forget_stale(&mut self, now: f64) {
        for slot in &mut self.last {
            if slot.is_some_and(|o| now - o.stamp > STALE_AFTER) {
                *slot = None;
            }
        }
    }

    /// The last observation of obstacle `id`.
    pub fn last(&self, id: usize) -> Option<&Observation> {
        self.last.get(id).and_then(|o| o.as_ref())
    }

    /// Where obstacle `id` is predicted at time `t`, `None` before it was first observed.
    pub fn predict(&self, id: usize, t: f64) -> Option<Predicted> {
        let o = self.last(id)?;
        let tau = (t - o.stamp).clamp(0.0, MAX_EXTRAPOLATION);
        let cv = o.pos + o.vel * tau;
        Some(match self.cfg.model {
            PredictionModel::ConstantVelocity => Predicted {
                center: cv,
                inflation: 0.0,
            },
            PredictionModel::Uncertain => Predicted {
                center: cv,
                inflation: (self.cfg.sigmas * (o.pos_std + 0.5 * o.accel_rms * tau * tau))
                    .min(self.cfg.max_inflation),
            },
            PredictionModel::Oracle => Predicted {
                center: self.tracked[id]
                    .oracle
                    .as_ref()
                    .map_or(cv, |track| track.position(t)),
                inflation: 0.0,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadnav_core::{Motion, Obstacle, Shape};
    use std::sync::Arc;

    fn walker() -> Tracked {
        let o = Obstacle {
            name: "walker".into(),
            shape: Shape::Cylinder {
                radius: 0.25,
                height: 1.8,
            },
            rpy: [0.0; 3],
            motion: Motion::PingPong {
                from: [0.0, 0.0, 0.9],
                to: [1.0, 0.0, 0.9],
                speed: 1.0,
                s0: 0.0,
            },
            spawn_at: None,
        };
        Tracked {
            silhouette: o.silhouette(),
            oracle: Some(Arc::new(o.motion.clone())),
        }
    }

    fn seen(stamp: f64) -> Observation {
        Observation {
            id: 0,
            stamp,
            pos: Vector3::new(0.5, 0.0, 0.9),
            vel: Vector3::new(1.0, 0.0, 0.0),
            accel_rms: 2.0,
            pos_std: 0.01,
            velocity_known: true,
        }
    }

    #[test]
    fn constant_velocity_extrapolates_and_oracle_turns_back() {
        let mut cv = Predictor::new(&PredictionConfig::default(), vec![walker()]).expect("ok");
        assert!(cv.predict(0, 0.0).is_none());
        cv.observe(&[seen(0.5)]);
        let p = cv.predict(0, 1.5).expect("seen");
        assert!((p.center.x - 1.5).abs() < 1e-12 && p.inflation == 0.0);
        let cfg = PredictionConfig {
            model: PredictionModel::Oracle,
            ..PredictionConfig::default()
        };
        let mut oracle = Predictor::new(&cfg, vec![walker()]).expect("ok");
        oracle.observe(&[seen(0.5)]);
        // The ping-pong turns at x = 1 at t = 1 and is back at 0.5 at t = 1.5.
        assert!((oracle.predict(0, 1.5).expect("seen").center.x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn uncertain_inflation_grows_and_is_capped() {
        let cfg = PredictionConfig {
            model: PredictionModel::Uncertain,
            ..PredictionConfig::default()
        };
        let mut p = Predictor::new(&cfg, vec![walker()]).expect("ok");
        p.observe(&[seen(0.0)]);
        let a = p.predict(0, 0.1).expect("seen").inflation;
        let b = p.predict(0, 0.3).expect("seen").inflation;
        let c = p.predict(0, 2.0).expect("seen").inflation;
        assert!(a > 0.01 && b > a, "{a} {b}");
        assert_eq!(c, cfg.max_inflation);
    }

    #[test]
    fn older_and_bad_observations_are_ignored() {
        let mut p = Predictor::new(&PredictionConfig::default(), vec![walker()]).expect("ok");
        p.observe(&[seen(1.0)]);
        p.observe(&[seen(0.7)]);
        let mut bad = seen(2.0);
        bad.pos.x = f64::NAN;
        p.observe(&[bad, Observation { id: 7, ..seen(3.0) }]);
        assert_eq!(p.last(0).expect("seen").stamp, 1.0);
        // A clock that went back by more than half a second restarts the obstacle...
        p.observe(&[seen(0.2)]);
        assert_eq!(p.last(0).expect("seen").stamp, 0.2);
        // ...and an observation a second old is forgotten.
        p.forget_stale(1.3);
        assert!(p.last(0).is_none());
    }

    #[test]
    fn oracle_without_a_future_is_refused() {
        let mut t = walker();
        t.oracle = None;
        let cfg = PredictionConfig {
            model: PredictionModel::Oracle,
            ..PredictionConfig::default()
        };
        let e = Predictor::new(&cfg, vec![t]).expect_err("refused");
        assert!(e.to_string().contains("walker"), "{e}");
    }
}
