//! Shared closed-loop helpers for the integration tests: flights through quadnav's one episode
//! loop (`quadnav_autonomy::episode`) with an inspection hook, and the RMSE of SPEC §7 sampled at the
//! control rate.
#![allow(dead_code)]

use std::sync::Arc;

use quadnav_autonomy::perception::{Perception, PerceptionConfig};
use quadnav_autonomy::{Autonomy, Episode, EpisodeRules, Outcome, Scene, Tick};
use quadnav_control::{build_controller, Controller, ControllerConfig, ControllerKind};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, RefPoint, Reference, State, Vehicle, World};
use quadnav_sim::{Plant, PlantConfig};

/// Plant step, s.
pub const DT: f64 = 1.0 / 240.0;
/// g, m/s².
pub const G: f64 = 9.8;

/// A straight reference along +x from `a`: `length` m at `speed` m/s, at rest before and after.
pub struct Line {
    /// Start, m.
    pub a: Vector3<f64>,
    /// Speed, m/s.
    pub speed: f64,
    /// Length, m.
    pub length: f64,
}

impl Reference for Line {
    fn sample(&self, t: f64) -> RefPoint {
        let s = (self.speed * t).clamp(0.0, self.length);
        let moving = s > 0.0 && s < self.length;
        RefPoint {
            pos: self.a + Vector3::x() * s,
            vel: if moving {
                Vector3::x() * self.speed
            } else {
                Vector3::zeros()
            },
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }
    fn duration(&self) -> f64 {
        self.length / self.speed
    }
}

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
    let tracked = world.tracked();
    build_controller(kind, cfg, &Vehicle::cf2x(), world, tracked).expect("controller builds")
}

/// Result of a closed-loop flight.
pub struct Flight {
    /// (t, reference position, position) at every control step.
    pub samples: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    /// Every plant state.
    pub states: Vec<(f64, State)>,
    /// The controller flown, handed back.
    pub controller: Box<dyn Controller>,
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

/// Flies `controller` (built for `world`, its moving obstacles observed with ideal
/// perception) from `start` for `duration` s with plant switches `plant`, through the episode
/// loop, calling `inspect` after every controller update. Panics unless the flight lasts the
/// whole `duration` (no contact, no divergence).
pub fn fly_in(
    world: &World,
    controller: Box<dyn Controller>,
    reference: Arc<dyn Reference>,
    start: State,
    duration: f64,
    plant: PlantConfig,
    inspect: impl FnMut(&Tick<'_>),
) -> Flight {
    let pacing = quadnav_autonomy::pacing::PacingConfig::default();
    fly_paced(
        world, controller, reference, start, duration, plant, &pacing, inspect,
    )
}

/// [`fly_in`] with the reference paced by `pacing`.
#[allow(clippy::too_many_arguments, dead_code)]
pub fn fly_paced(
    world: &World,
    controller: Box<dyn Controller>,
    reference: Arc<dyn Reference>,
    start: State,
    duration: f64,
    plant: PlantConfig,
    pacing: &quadnav_autonomy::pacing::PacingConfig,
    mut inspect: impl FnMut(&Tick<'_>),
) -> Flight {
    let static_world = Arc::new(world.static_view().expect("static view"));
    let perception = Perception::new(
        &PerceptionConfig::default(),
        world.tracked_indices().to_vec(),
        0,
    )
    .expect("perception");
    let autonomy = Autonomy::new(
        controller,
        perception,
        static_world,
        world.tracked(),
        reference,
        None,
    )
    .with_pacing(pacing);
    let plant = Plant::new(Vehicle::cf2x(), world.gravity(), plant, start);
    let rules = EpisodeRules {
        time_limit: duration,
        goal: None,
        zones: Vec::new(),
        zone_radius: 0.0,
    };
    let mut episode = Episode::new(Scene::still(world.clone()), autonomy, plant, rules);
    let mut samples = Vec::new();
    let mut states = Vec::new();
    let mut every = None;
    let mut record = |tick: &Tick<'_>| -> Result<(), quadnav_core::CoreError> {
        assert!(tick.cmd.rpm.iter().all(|r| r.is_finite()));
        inspect(tick);
        let every = *every.get_or_insert_with(|| {
            (tick.autonomy.controller().control_period() / DT).round() as usize
        });
        if tick.step % every == 0 {
            let r = tick.autonomy.reference().sample(tick.t);
            samples.push((tick.t, r.pos, tick.state.pos_world));
        }
        states.push((tick.t, *tick.state));
        Ok(())
    };
    let (outcome, _) = episode.run(&mut [&mut record]).expect("episode runs");
    assert!(
        matches!(outcome, Outcome::Completed { .. }),
        "the flight ended early: {outcome:?}"
    );
    let (_, autonomy, _) = episode.into_parts();
    Flight {
        samples,
        states,
        controller: autonomy.into_controller(),
    }
}

/// Flies the MPC built with `cfg` in `world` along a [`Line`] from `start` (`speed` m/s,
/// `length` m) for `duration` s on the default plant, calling `inspect` with every tick and the
/// drone's clearance then (m; infinite with nothing near).
pub fn fly_mpc_along_x(
    world: &Arc<World>,
    cfg: &ControllerConfig,
    start: Vector3<f64>,
    speed: f64,
    length: f64,
    duration: f64,
    mut inspect: impl FnMut(&Tick<'_>, f64),
) -> Flight {
    let vehicle = Vehicle::cf2x();
    fly_in(
        world,
        controller_with(ControllerKind::Mpc, cfg, world.clone()),
        Arc::new(Line {
            a: start,
            speed,
            length,
        }),
        State::at_rest(start),
        duration,
        PlantConfig::default(),
        |tick| {
            let c = world
                .clearance(tick.t, tick.state, &vehicle)
                .expect("supported")
                .map_or(f64::INFINITY, |c| c.distance);
            inspect(tick, c);
        },
    )
}

/// Flies `controller` from `start` for `duration` s with plant switches `plant` in an empty
/// world, calling `inspect` after every controller update.
pub fn fly_with(
    controller: Box<dyn Controller>,
    reference: Arc<dyn Reference>,
    start: State,
    duration: f64,
    plant: PlantConfig,
    mut inspect: impl FnMut(f64, &dyn Controller, &State),
) -> Flight {
    fly_in(
        &empty_world(),
        controller,
        reference,
        start,
        duration,
        plant,
        |tick| inspect(tick.t, tick.autonomy.controller(), tick.state),
    )
}

/// [`fly_with`] on the default plant without inspection.
pub fn fly(
    controller: Box<dyn Controller>,
    reference: Arc<dyn Reference>,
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

/// The MPC's problem after its second step (a plan exists, so far half-spaces are left out),
/// built with `cfg` in a world of `obstacle` alone and hovering at `here`, the obstacle observed
/// at `pos + vel·t` moving at `vel`.
pub fn mpc_problem_near(
    obstacle: quadnav_core::Obstacle,
    cfg: &quadnav_control::MpcConfig,
    here: Vector3<f64>,
    pos: Vector3<f64>,
    vel: Vector3<f64>,
) -> quadnav_control::qp::ocp::OcpQp {
    mpc_problem_among(vec![obstacle], cfg, here, &[(pos, vel)])
}

/// [`mpc_problem_near`] with several obstacles, obstacle j observed at `seen[j].0 + seen[j].1·t`
/// moving at `seen[j].1`.
pub fn mpc_problem_among(
    obstacles: Vec<quadnav_core::Obstacle>,
    cfg: &quadnav_control::MpcConfig,
    here: Vector3<f64>,
    seen: &[(Vector3<f64>, Vector3<f64>)],
) -> quadnav_control::qp::ocp::OcpQp {
    use quadnav_control::{Mpc, PredictionConfig};
    use quadnav_core::{Hover, Observation};
    let world = Arc::new(
        World::new(
            Aabb::new([-4.0, -4.0, -4.0], [8.0, 4.0, 6.0]),
            false,
            G,
            obstacles,
        )
        .expect("valid"),
    );
    let mut mpc = Mpc::new(
        cfg,
        &Vehicle::cf2x(),
        world.clone(),
        world.tracked(),
        &PredictionConfig::default(),
    )
    .expect("builds");
    let hover = Hover {
        pos: here,
        duration: 10.0,
    };
    let s = State::at_rest(here);
    for t in [0.0, mpc.dt()] {
        let observed: Vec<Observation> = seen
            .iter()
            .enumerate()
            .map(|(id, &(pos, vel))| Observation {
                id,
                stamp: t,
                pos: pos + vel * t,
                vel,
                accel_rms: 0.0,
                pos_std: 0.0,
                velocity_known: true,
            })
            .collect();
        mpc.observe(&observed);
        mpc.step(t, &s, &hover).expect("step");
    }
    mpc.problem().clone()
}

/// The sphere radius the default MPC keeps off obstacles for the cf2x (bounding radius +
/// default margin), m.
pub fn default_inflation() -> f64 {
    let v = Vehicle::cf2x();
    v.collision_radius.hypot(0.5 * v.collision_height)
        + quadnav_control::MpcConfig::default().obstacle_margin
}

/// A person (a 0.25 m × 1.8 m cylinder) shuffling at 2 cm/s between `from` and `to`: moving, so
/// that the MPC observes it instead of mapping it.
pub fn shuffling_person(from: [f64; 3], to: [f64; 3]) -> quadnav_core::Obstacle {
    quadnav_core::Obstacle {
        spawn_at: None,
        name: "person".into(),
        shape: quadnav_core::Shape::Cylinder {
            radius: 0.25,
            height: 1.8,
        },
        rpy: [0.0; 3],
        motion: quadnav_core::Motion::PingPong {
            from,
            to,
            speed: 0.02,
            s0: 0.0,
        },
    }
}

/// A pillar and a box beside the line from (−0.2, 0, 1) to (1.2, 0, 1), in a room without
/// ground: the MPC's half-spaces are active flying it.
pub fn pillar_and_box() -> Arc<World> {
    let pillar = quadnav_core::Obstacle::fixed(
        "pillar",
        quadnav_core::Shape::Cylinder {
            radius: 0.25,
            height: 3.0,
        },
        [0.5, 0.05, 1.5],
    );
    let box_ = quadnav_core::Obstacle::fixed(
        "box",
        quadnav_core::Shape::Box {
            size: [0.4, 0.4, 0.4],
        },
        [0.6, -0.6, 1.0],
    );
    Arc::new(
        World::new(
            Aabb::new([-2.0, -2.0, 0.0], [3.0, 2.0, 3.0]),
            false,
            G,
            vec![pillar, box_],
        )
        .expect("valid"),
    )
}

/// QPs seen by the MPC while it holds a point just behind a pillar it started in front of (one
/// every `every` MPC ticks; half-spaces active).
pub fn qps_past_a_pillar(every: usize) -> Vec<quadnav_control::qp::ocp::OcpQp> {
    let world = pillar_and_box();
    let goal = quadnav_core::Hover {
        pos: Vector3::new(1.2, 0.0, 1.0),
        duration: 10.0,
    };
    let mut qps = Vec::new();
    let mut fallbacks = 0;
    fly_in(
        &world,
        controller(ControllerKind::Mpc, world.clone()),
        Arc::new(goal),
        State::at_rest(Vector3::new(-0.2, 0.0, 1.0)),
        4.0,
        PlantConfig::default(),
        |tick| {
            if let Some(mpc) = quadnav_control::mpc_of(tick.autonomy.controller()) {
                if tick.cmd.solve.is_some() && tick.step % (every * 5) == 0 {
                    qps.push(mpc.problem().clone());
                }
                fallbacks = mpc.fallbacks();
            }
        },
    );
    assert_eq!(fallbacks, 0);
    qps
}
