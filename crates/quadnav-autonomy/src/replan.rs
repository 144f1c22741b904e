//! Iterative global replanning (`[replan]`): the planner is run again when the path ahead is
//! blocked by an obstacle the drone sees standing still (a box that appeared, a door that
//! closed, a person who stopped), when progress towards the goal stalls, or on a schedule. It
//! plans against the static world plus those standing obstacles, from where the drone will be
//! when the plan takes over (`deadline` later in simulated time: the loop keeps flying the old
//! reference meanwhile), and the new reference joins the old one smoothly over `blend` seconds.
//!
//! [`Replanner`] is the seam the loop calls at every control tick; [`PathReplanner`] is the
//! implementation over `quadnav-plan`'s planners.

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_core::{Motion, Obstacle, RefPoint, Reference, State, World};
use quadnav_plan::{PlanError, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use quadnav_core::{Aabb, CoreError, Observation, Tracked};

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
    pub reference: Result<Arc<dyn Reference>, PlanError>,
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
    /// Why planning failed, if it did (written as its message).
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "message_of")]
    pub error: Option<PlanError>,
}

fn message_of<S: serde::Serializer>(e: &Option<PlanError>, s: S) -> Result<S::Ok, S::Error> {
    match e {
        Some(e) => s.collect_str(e),
        None => s.serialize_none(),
    }
}

/// Step of the samples of the path ahead checked for blockage, s.
const LOOK_STEP: f64 = 0.1;
/// An observation older than this (s) no longer says the obstacle stands there.
const STALE: f64 = 1.0;

/// `[replan]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplanConfig {
    /// Replanning on (default true; planned references only).
    pub enabled: bool,
    /// Look this far ahead along the reference for obstacles standing on it, s (default 4).
    pub look_ahead: f64,
    /// An observed obstacle slower than this stands still, m/s (default 0.1).
    pub stationary_speed: f64,
    /// Replan when the distance to the goal has not shrunk by `stall_progress` m for this long,
    /// s (default 5; 0 turns it off).
    pub stall_time: f64,
    /// See `stall_time`, m (default 0.25).
    pub stall_progress: f64,
    /// Replan on a schedule every this many seconds (default 0: off).
    pub every: f64,
    /// Simulated time from the request to the new reference taking over, s: the planning
    /// latency the loop models (default 0.25). The planner itself runs with the scenario's
    /// budgets, like the first plan, so that its result does not depend on the machine's load.
    pub deadline: f64,
    /// Time over which the new reference replaces the old one, s (default 1).
    pub blend: f64,
    /// Most replans per episode (default 20).
    pub max_replans: usize,
}

impl Default for ReplanConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            look_ahead: 4.0,
            stationary_speed: 0.1,
            stall_time: 5.0,
            stall_progress: 0.25,
            every: 0.0,
            deadline: 0.25,
            blend: 1.0,
            max_replans: 20,
        }
    }
}

impl ReplanConfig {
    /// Checks every value; errors name `replan.<key>`.
    pub fn validate(&self) -> Result<(), CoreError> {
        let check = |key: &str, v: f64, lo: f64, hi: f64| {
            quadnav_core::limits::in_range(&format!("replan.{key}"), v, lo, hi, "")
                .map(|_| ())
                .map_err(CoreError::from)
        };
        check("look_ahead", self.look_ahead, 0.0, 60.0)?;
        check("stationary_speed", self.stationary_speed, 0.0, 10.0)?;
        check("stall_time", self.stall_time, 0.0, 1e4)?;
        check("stall_progress", self.stall_progress, 0.0, 100.0)?;
        check("every", self.every, 0.0, 1e4)?;
        check("deadline", self.deadline, 1e-3, 10.0)?;
        check("blend", self.blend, 0.0, 10.0)?;
        if self.max_replans > 1000 {
            return Err(CoreError::invalid(
                "replan.max_replans",
                format!("must be at most 1000, got {}", self.max_replans),
            ));
        }
        Ok(())
    }
}

/// `r` started at `t0`: sample(t) = r.sample(t − t0).
struct Shifted {
    inner: quadnav_plan::PathReference,
    t0: f64,
}

/// The old reference handing over to the new one between `t0` and `t0 + blend` with a smooth
/// (C¹) weight.
struct Blend {
    old: Arc<dyn Reference>,
    new: Shifted,
    t0: f64,
    blend: f64,
}

impl Reference for Blend {
    fn sample(&self, t: f64) -> RefPoint {
        let new = self.new.inner.sample(t - self.new.t0);
        if self.blend <= 0.0 || t >= self.t0 + self.blend {
            return new;
        }
        let old = self.old.sample(t);
        if t <= self.t0 {
            return old;
        }
        let s = (t - self.t0) / self.blend;
        let w = s * s * (3.0 - 2.0 * s);
        let dw = 6.0 * s * (1.0 - s) / self.blend;
        RefPoint {
            pos: old.pos * (1.0 - w) + new.pos * w,
            vel: old.vel * (1.0 - w) + new.vel * w + (new.pos - old.pos) * dw,
            acc: old.acc * (1.0 - w) + new.acc * w,
            yaw: if w < 0.5 { old.yaw } else { new.yaw },
        }
    }
    fn duration(&self) -> f64 {
        self.new.t0 + self.new.inner.duration()
    }
}

/// The replanner of one episode.
pub struct PathReplanner {
    cfg: ReplanConfig,
    planner: PlannerConfig,
    bounds: Aabb,
    drone_radius: f64,
    goal: Vector3<f64>,
    seed: u64,
    count: usize,
    quiet_until: f64,
    best: (f64, f64),
    last_scheduled: f64,
}

impl PathReplanner {
    /// A replanner to `goal` in the planning region `bounds` with the scenario's planner
    /// settings, seeded from the episode seed.
    pub fn new(
        cfg: &ReplanConfig,
        planner: &PlannerConfig,
        bounds: Aabb,
        drone_radius: f64,
        goal: Vector3<f64>,
        seed: u64,
    ) -> Self {
        Self {
            cfg: cfg.clone(),
            planner: planner.clone(),
            bounds,
            drone_radius,
            goal,
            seed,
            count: 0,
            quiet_until: 0.0,
            best: (f64::INFINITY, 0.0),
            last_scheduled: 0.0,
        }
    }

    /// Observed obstacles standing still now, as fixed obstacles where they were last seen.
    fn standing(&self, t: f64, known: &Known<'_>) -> Vec<Obstacle> {
        known
            .last
            .iter()
            .enumerate()
            .filter_map(|(j, o)| {
                let o = o.as_ref()?;
                let still = o.velocity_known
                    && o.vel.norm() < self.cfg.stationary_speed
                    && t - o.stamp < STALE;
                still.then(|| {
                    let mut ob = known.tracked[j].silhouette.clone();
                    ob.motion = Motion::Fixed {
                        position: o.pos.into(),
                    };
                    ob
                })
            })
            .collect()
    }

    /// The first standing obstacle the reference ahead passes within the planner's inflation
    /// of.
    fn blocked_by(
        &self,
        t: f64,
        reference: &dyn Reference,
        standing: &[Obstacle],
    ) -> Option<String> {
        let inflate = self.drone_radius + self.planner.margin;
        let steps = (self.cfg.look_ahead / LOOK_STEP).ceil() as usize;
        for o in standing {
            let c = Vector3::from(match o.motion {
                Motion::Fixed { position } => position,
                _ => continue,
            });
            for k in 0..=steps {
                let p = reference.sample(t + k as f64 * LOOK_STEP).pos;
                let proj = o.project_point_at(&c, &p);
                if proj.inside || (proj.point - p).norm() < inflate {
                    return Some(o.name.clone());
                }
            }
        }
        None
    }
}

impl Replanner for PathReplanner {
    fn check(
        &mut self,
        t: f64,
        state: &State,
        reference: &Arc<dyn Reference>,
        known: &Known<'_>,
    ) -> Option<Replan> {
        if self.count >= self.cfg.max_replans || t < self.quiet_until {
            return None;
        }
        let d_goal = (state.pos_world - self.goal).norm();
        if d_goal < self.best.0 - self.cfg.stall_progress || !self.best.0.is_finite() {
            self.best = (d_goal, t);
        }
        let standing = self.standing(t, known);
        let reason = if let Some(name) = self.blocked_by(t, reference.as_ref(), &standing) {
            format!("blocked by {name}")
        } else if self.cfg.stall_time > 0.0 && t - self.best.1 > self.cfg.stall_time {
            "stalled".to_string()
        } else if self.cfg.every > 0.0 && t - self.last_scheduled >= self.cfg.every {
            "scheduled".to_string()
        } else {
            return None;
        };
        self.count += 1;
        self.last_scheduled = t;
        self.best = (d_goal, t);
        let apply_at = t + self.cfg.deadline;
        // Where the drone will be when the plan takes over, if that is free; else where it is.
        let ahead = state.pos_world + state.vel_world * self.cfg.deadline;
        let clock = std::time::Instant::now();
        let result = (|| -> Result<Arc<dyn Reference>, PlanError> {
            let mut obstacles: Vec<Obstacle> = known
                .world
                .obstacles()
                .iter()
                .filter(|o| o.is_static())
                .cloned()
                .collect();
            obstacles.extend(standing);
            let world = World::new(
                known.world.bounds(),
                known.world.has_ground(),
                known.world.gravity(),
                obstacles,
            )?;
            let start = if self.bounds.contains(&ahead) {
                ahead
            } else {
                state.pos_world
            };
            let mut rng =
                ChaCha8Rng::seed_from_u64(crate::episode_seed(self.seed, self.count as u64));
            let plan = quadnav_plan::plan_reference(
                &world,
                &self.planner,
                self.bounds,
                self.drone_radius,
                start,
                self.goal,
                &mut rng,
            )
            .or_else(|_| {
                quadnav_plan::plan_reference(
                    &world,
                    &self.planner,
                    self.bounds,
                    self.drone_radius,
                    state.pos_world,
                    self.goal,
                    &mut rng,
                )
            })?;
            Ok(Arc::new(Blend {
                old: reference.clone(),
                new: Shifted {
                    inner: plan.reference,
                    t0: apply_at,
                },
                t0: apply_at,
                blend: self.cfg.blend,
            }))
        })();
        let wall_s = clock.elapsed().as_secs_f64();
        // No new check until the new reference has fully taken over.
        self.quiet_until = apply_at + self.cfg.blend;
        Some(Replan {
            reason,
            reference: result,
            apply_at,
            wall_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadnav_core::Hover;

    #[test]
    fn blend_is_continuous_and_ends_on_the_new_reference() {
        let old: Arc<dyn Reference> = Arc::new(Hover {
            pos: Vector3::new(0.0, 0.0, 1.0),
            duration: 10.0,
        });
        let path = quadnav_core::Path::new(vec![
            Vector3::new(0.0, 1.0, 1.0),
            Vector3::new(3.0, 1.0, 1.0),
        ]);
        let inner = quadnav_plan::PathReference::new(
            &path,
            &quadnav_plan::TimingLimits {
                max_speed: 0.5,
                max_accel: 1.0,
                max_lateral_accel: 1.0,
                yaw: quadnav_plan::YawMode::Constant,
            },
        )
        .expect("a straight path is timed");
        let b = Blend {
            old: old.clone(),
            new: Shifted { inner, t0: 2.0 },
            t0: 2.0,
            blend: 1.0,
        };
        assert_eq!(b.sample(1.0).pos, old.sample(1.0).pos);
        let mut prev = b.sample(2.0).pos;
        for k in 1..=200 {
            let p = b.sample(2.0 + k as f64 * 0.01).pos;
            assert!((p - prev).norm() < 0.03, "jump at step {k}");
            prev = p;
        }
        assert!((b.sample(3.5).pos.y - 1.0).abs() < 1e-12);
    }
}
