//! A deterministic pedestrian (crowd) simulator in the x–y plane, for flying the drone among
//! people. Each person is a disc of radius `r` that walks by one of two models and, if it
//! `reacts`, also avoids the drone with ORCA.
//!
//! # Models
//!
//! **Random waypoint** (Johnson & Maltz 1996, "Dynamic source routing in ad hoc wireless
//! networks"): a waypoint is drawn uniformly in the person's region (re-drawn up to
//! [`CrowdParams::waypoint_redraws`] times while it lies inside a wall rectangle inflated by the
//! radius); the person walks straight toward it at a speed drawn per leg from
//! N(mean, std) clipped to [[`WAYPOINT_SPEED_MIN`], [`WAYPOINT_SPEED_MAX`]] m/s, its heading
//! offset from the straight line by a small Ornstein–Uhlenbeck angle (stationary std
//! [`CrowdParams::heading_noise_std_rad`], correlation time [`CrowdParams::heading_noise_tau_s`],
//! so the noise does not depend on the step size), pauses `pause_s` on arrival (within
//! [`CrowdParams::waypoint_tolerance_m`]) and draws the next waypoint. A leg that has not
//! arrived after `2·distance/speed + 5 s` (blocked by a wall) is abandoned for a new waypoint.
//! The person's centre is kept inside its region.
//!
//! **Social force** (Helbing & Molnár 1995; circular specification of Helbing, Farkas &
//! Vicsek 2000), per unit mass:
//! ```text
//! a_i = (v0_i e_i − v_i)/τ                                    driving term toward the goal
//!     + Σ_j A exp((r_ij − d_ij)/B) n_ij                       other people, while d_ij − r_ij < range
//!     + Σ_j [k (r_ij − d_ij) + c (v_j − v_i)·n_ij] n_ij        body contact, only while d_ij < r_ij
//!     + Σ_w A_w exp((r_i − d_iw)/B_w) n_iw                    walls, nearest point of each
//!     + ξ_i,   ξ_i ~ N(0, σ_ξ² I) drawn every (sub)step        fluctuation
//! v_i ← v_i + a_i h, capped at 1.3·v0_i;   p_i ← p_i + v_i h   semi-implicit Euler
//! ```
//! `r_ij = r_i + r_j`, `d_ij` the centre distance, `n_ij` the unit vector from j to i, `e_i` the
//! unit vector toward the goal (or a detour corner, below). The desired speed `v0_i` is drawn
//! once per person from N(`speed_mean`, `speed_std`) clipped to
//! [[`SOCIAL_SPEED_MIN`], [`SOCIAL_SPEED_MAX`]] m/s. The person starts heading to `goals[0]`;
//! within [`CrowdParams::goal_radius_m`] of its goal it picks a new goal uniformly among the
//! other goals, so people cross between doors forever. Social-force people feel every person
//! (either model); random-waypoint people feel nobody (unless they react, see below).
//!
//! Constants ([`CrowdParams::default`]) and where they come from:
//!
//! | constant | value | source |
//! | --- | --- | --- |
//! | relaxation time τ | 0.5 s | Helbing & Molnár 1995 (τ_α = 0.5 s); Helbing et al. 2000 |
//! | desired speed v0 | N(1.34, 0.26) m/s (the caller's `speed_mean`/`speed_std`) | Helbing & Molnár 1995, after Henderson 1971 |
//! | speed cap | 1.3·v0 | Helbing & Molnár 1995 (v_max = 1.3 v0) |
//! | person repulsion A, B | 2.1 m/s², 0.3 m | the numbers of Helbing & Molnár 1995 (V⁰ = 2.1 m²/s², σ = 0.3 m), used as the acceleration amplitude and range of the exponential form of Helbing et al. 2000 |
//! | wall repulsion A_w, B_w | 10 m/s², 0.2 m | Helbing & Molnár 1995 (U⁰ = 10 m²/s², R = 0.2 m), read the same way |
//! | body force k | 1500 s⁻² | Helbing et al. 2000: k = 1.2·10⁵ kg/s² over m = 80 kg |
//! | contact damping c | 55 s⁻¹ | ours: √(2k), critical damping of a pair's relative normal motion |
//! | fluctuation σ_ξ | 0.3 m/s² per axis | ours: a small symmetry breaker (Helbing et al. 2000 add a fluctuation term too) |
//! | interaction range | 2 m beyond contact | ours: A·exp(−2/0.3) ≈ 3·10⁻³ m/s² there, 1 % of σ_ξ |
//!
//! Helbing & Molnár's 1995 constants are potential strengths (their force is the gradient, a
//! factor 1/σ larger); used as the amplitude of the force they give the gentler
//! "A ≈ 2 m/s², B ≈ 0.3 m" crowd common in robot-navigation simulators. At contact that
//! repulsion (2.1 m/s²) is weaker than the driving term from rest (v0/τ ≈ 2.7 m/s²), so without
//! the body force head-on pairs walk through each other; the damping makes such bumps inelastic
//! instead of bouncing people back at full speed. Helbing et al.'s sliding friction is left out
//! (stiff at these overlaps). `body_force_k = contact_damping = 0` gives the pure exponential
//! model. The fluctuation is white per (sub)step, so its effect on the velocity shrinks as
//! √step (≈ 0.01 m/s rms at 240 Hz).
//!
//! What it gives: in a 12 × 8 m hall with four doors (the tests), 14 people (0.15 per m²) with
//! v0 ~ N(1.34, 0.26) average ≈ 1.07 m/s over 60 s, 20–24 people ≈ 0.95–1.0 m/s. The loss is
//! the turn at each door (≈ 7 % alone) and the counterflow where everyone converges on the
//! same door points; bodies touch (d < r_i + r_j) rarely and overlap by at most a few percent.
//!
//! **Detours.** A goal hidden behind a wall would pin a social-force person to the wall's face
//! (the repulsion cancels the driving term). So, as Helbing & Molnár route pedestrians along
//! polygons of edges, a person whose straight line to its goal (widened by its radius) crosses
//! a wall aims instead at the next corner of the shortest way around that wall, corners taken
//! [`CrowdParams::detour_clearance_m`] beyond the radius, re-planned every
//! [`CrowdParams::detour_period_s`]. It handles isolated convex obstacles one at a time, not
//! mazes (give intermediate goals there). Random-waypoint people detour the same way, within
//! their region. `detour_clearance_m = 0` walks straight.
//!
//! # Walls and bounds
//!
//! Walls ([`Wall2`]) are axis-aligned rectangles and are hard: after each integration step a disc
//! overlapping a wall is pushed out along the nearest-point normal (along the nearest face if its
//! centre is inside) and its inward velocity component removed; the same is done with
//! `bounds` (the centre is kept `r` inside them) and, for random-waypoint people, with their
//! region. Up to four passes are made; walls are applied last, so in a gap narrower than the
//! person's diameter the walls win over the bounds. Bounds do not repel: the caller passes the
//! hall's outer walls as [`Wall2`]s for that.
//!
//! # Reaction to the drone (ORCA)
//!
//! A person with `reacts: true` computes its preferred velocity from its model (the new
//! social-force velocity `v + a h`, or the waypoint velocity), then runs ORCA (van den Berg,
//! Guy, Lin & Manocha 2011, "Reciprocal n-body collision avoidance", Robotics Research, STAR 70)
//! against the drone and the [`CrowdParams::orca_max_neighbours`] nearest other people within
//! [`CrowdParams::orca_neighbour_dist_m`] (6 within 4 m by default), with time horizon
//! [`CrowdParams::orca_time_horizon_s`] (2 s), and takes the ORCA velocity, capped at 1.3 times
//! its nominal speed. ORCA is `dodgy_2d` 0.5 (a Rust port of RVO2): its
//! `Agent::compute_avoiding_velocity` with no obstacles (walls stay hard constraints, and the
//! preferred velocity already carries the wall repulsion). It works in `glam` f32; the person is
//! put at the origin and its neighbours relative to it, so f32 loses nothing at large
//! coordinates. The person's share of avoiding the drone is [`CrowdParams::orca_drone_share`]
//! (0.5 = reciprocal ORCA, the drone's planner doing its half; 1 = the person assumes the drone
//! does not avoid); with other people it is reciprocal (½). ORCA runs only while the drone is
//! within reach: once the gap between the discs exceeds horizon × (the person's top speed + the
//! drone's speed), no velocity can meet the drone within the horizon and the person walks by its
//! model alone, exactly as without a drone.
//!
//! `dodgy_2d` draws a random direction from rand's thread RNG in one degenerate case (two discs
//! already overlapping with the relative velocity exactly equal to relative position / step);
//! a neighbour in that exact case is left out of that step's ORCA so the run stays
//! deterministic. Non-finite input or output falls back to the preferred velocity.
//!
//! People with `reacts: false` never see the drone, so a crowd without reacting people is
//! bit-identical with and without a drone. (A reacting person that dodges the drone moves
//! differently and so pushes its neighbours differently: the drone's effect reaches
//! non-reacting people only through reacting ones within the interaction range.)
//!
//! # Determinism
//!
//! There is no global RNG: person `i` owns a `ChaCha8Rng` seeded with `seed_from_u64(seed)` and
//! `set_stream(i)`, so its draws do not depend on the others'. Gaussians are Box–Muller. Forces
//! are computed from the state at the start of each (sub)step, so the update order does not
//! matter. Same inputs, same seed → bit-identical trajectories on the same build.
//!
//! A step `dt` longer than [`CrowdParams::max_substep_s`] is split into equal substeps (at most
//! [`MAX_SUBSTEPS`]); the noise is drawn per substep. A non-finite or non-positive `dt` is
//! ignored. Nothing panics on input: accessors given an out-of-range index return NaN (or
//! `false`).
//!
//! One piece (about 690 lines of code): both walking models are stepped in one pass of
//! `Crowd::step`, because social-force people feel every person whatever their model, and the
//! ORCA avoidance, the wall projection and the random streams are shared. The specs and
//! parameters with their checks are in `params`, the plane geometry in `geometry`, the tests in
//! `tests`; the people's generator (starts, goals, doors) is the scenario's (`quadnav::scenario`).

use std::borrow::Cow;

use dodgy_2d::{Agent, AvoidanceOptions, Vec2};
use nalgebra::Vector2;
use quadnav_core::error::finite2 as finite2_checked;
use quadnav_core::limits::in_range;
use quadnav_core::ConfigError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::noise::Normal;

mod geometry;
mod params;
pub use geometry::Wall2;
use geometry::{clamp_into, detour_target, push_out_of_wall};
use params::{check_rect, validate_params};
pub use params::{CrowdParams, PersonSpec, WalkModel};

type V2 = Vector2<f64>;

/// Random-waypoint leg speeds are clipped to [this, [`WAYPOINT_SPEED_MAX`]], m/s.
pub const WAYPOINT_SPEED_MIN: f64 = 0.2;
/// See [`WAYPOINT_SPEED_MIN`].
pub const WAYPOINT_SPEED_MAX: f64 = 2.5;
/// Social-force desired speeds are clipped to [this, [`SOCIAL_SPEED_MAX`]], m/s.
pub const SOCIAL_SPEED_MIN: f64 = 0.5;
/// See [`SOCIAL_SPEED_MIN`].
pub const SOCIAL_SPEED_MAX: f64 = 2.2;
/// Most substeps one [`Crowd::step`] is split into.
pub const MAX_SUBSTEPS: usize = 1000;
/// Passes of the hard wall/bounds projection per step.
const PROJECTION_PASSES: usize = 4;
/// Extra time a random-waypoint leg gets beyond twice its nominal duration, s.
const LEG_SLACK_S: f64 = 5.0;

/// The drone as the people see it (its horizontal disc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneAgent {
    /// Position in the x–y plane, m.
    pub pos: [f64; 2],
    /// Velocity in the x–y plane, m/s.
    pub vel: [f64; 2],
    /// Radius of its disc (arms plus margin), m.
    pub radius: f64,
}

/// Invalid crowd input: the workspace's configuration error, whose key names the offending
/// entry (`people[3].model.goals`, `walls[0].max`, `params.tau_s`, …).
pub type CrowdError = ConfigError;

fn err(key: impl Into<String>, reason: impl Into<String>) -> CrowdError {
    ConfigError::new(key, reason)
}

#[derive(Debug, Clone)]
enum Kind {
    Waypoint {
        region_min: V2,
        region_max: V2,
        speed_mean: f64,
        speed_std: f64,
        pause_s: f64,
        target: V2,
        leg_speed: f64,
        /// Time left in the current pause, s (≤ 0 while walking).
        pause_left: f64,
        /// Time left before the leg is abandoned, s.
        leg_left: f64,
        /// Ornstein–Uhlenbeck heading offset, rad.
        heading: f64,
        walking: bool,
    },
    Social {
        goals: Vec<V2>,
        goal: usize,
        v0: f64,
    },
}

#[derive(Debug, Clone)]
struct Person {
    radius: f64,
    reacts: bool,
    p: V2,
    v: V2,
    /// Where the person aims (goal, waypoint or detour corner), the goal it was planned for,
    /// and the time since.
    aim: V2,
    aim_goal: V2,
    aim_age: f64,
    normal: Normal,
    kind: Kind,
}

/// The simulated crowd.
#[derive(Debug, Clone)]
pub struct Crowd {
    people: Vec<Person>,
    walls: Vec<Wall2>,
    bounds_min: V2,
    bounds_max: V2,
    params: CrowdParams,
    time: f64,
    // Scratch buffers, reused every step.
    acc: Vec<V2>,
    dir: Vec<V2>,
    vel_new: Vec<V2>,
    near: Vec<(f64, usize)>,
    agents: Vec<Cow<'static, Agent>>,
}

fn finite2(v: [f64; 2]) -> bool {
    v[0].is_finite() && v[1].is_finite()
}

fn v2(a: [f64; 2]) -> V2 {
    V2::new(a[0], a[1])
}

fn to_glam(v: V2) -> Vec2 {
    Vec2::new(v.x as f32, v.y as f32)
}

impl Crowd {
    /// A crowd of `people` among `walls` inside the rectangle [`bounds_min`, `bounds_max`], every
    /// person's random draws seeded from (`seed`, its index).
    pub fn new(
        people: Vec<PersonSpec>,
        walls: Vec<Wall2>,
        bounds_min: [f64; 2],
        bounds_max: [f64; 2],
        params: CrowdParams,
        seed: u64,
    ) -> Result<Self, CrowdError> {
        validate_params(&params)?;
        finite2_checked("bounds_min", bounds_min)?;
        finite2_checked("bounds_max", bounds_max)?;
        if bounds_max[0] <= bounds_min[0] || bounds_max[1] <= bounds_min[1] {
            return Err(err(
                "bounds_max",
                format!("must be > bounds_min component-wise, got min {bounds_min:?}, max {bounds_max:?}"),
            ));
        }
        for (j, w) in walls.iter().enumerate() {
            check_rect(&format!("walls[{j}]."), w.min, w.max, false)?;
        }
        let bounds = Wall2::new(bounds_min, bounds_max);
        let mut out = Vec::with_capacity(people.len());
        for (i, spec) in people.into_iter().enumerate() {
            let key = |name: &str| format!("people[{i}].{name}");
            finite2_checked(&key("start"), spec.start)?;
            in_range(&key("radius"), spec.radius, 0.01, 5.0, "m")?;
            let r = spec.radius;
            if !(spec.start[0] >= bounds_min[0]
                && spec.start[0] <= bounds_max[0]
                && spec.start[1] >= bounds_min[1]
                && spec.start[1] <= bounds_max[1])
            {
                return Err(err(
                    key("start"),
                    format!(
                        "{:?} is outside the bounds {bounds_min:?}–{bounds_max:?}",
                        spec.start
                    ),
                ));
            }
            for (j, w) in walls.iter().enumerate() {
                let d = w.distance(spec.start);
                if d < r {
                    return Err(err(
                        key("start"),
                        format!(
                            "{:?} puts the disc of radius {r} inside walls[{j}] (distance {d})",
                            spec.start
                        ),
                    ));
                }
            }
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            let mut normal = Normal::new(rng);
            let p = v2(spec.start);
            let kind = match spec.model {
                WalkModel::RandomWaypoint {
                    region_min,
                    region_max,
                    speed_mean,
                    speed_std,
                    pause_s,
                } => {
                    check_rect(&key("model.region_"), region_min, region_max, false)?;
                    in_range(&key("model.speed_mean"), speed_mean, 1e-3, 10.0, "m/s")?;
                    in_range(&key("model.speed_std"), speed_std, 0.0, 5.0, "m/s")?;
                    in_range(&key("model.pause_s"), pause_s, 0.0, 3600.0, "s")?;
                    let (lo, hi) = (v2(region_min), v2(region_max));
                    if p.x < lo.x || p.x > hi.x || p.y < lo.y || p.y > hi.y {
                        return Err(err(
                            key("start"),
                            format!(
                                "{:?} is outside model.region_min/max {region_min:?}–{region_max:?}",
                                spec.start
                            ),
                        ));
                    }
                    let mut k = Kind::Waypoint {
                        region_min: lo,
                        region_max: hi,
                        speed_mean,
                        speed_std,
                        pause_s,
                        target: p,
                        leg_speed: speed_mean,
                        pause_left: 0.0,
                        leg_left: 0.0,
                        heading: 0.0,
                        walking: true,
                    };
                    new_leg(&mut k, p, r, &walls, &params, &mut normal);
                    k
                }
                WalkModel::SocialForce {
                    goals,
                    speed_mean,
                    speed_std,
                } => {
                    if goals.len() < 2 {
                        return Err(err(
                            key("model.goals"),
                            format!("needs at least 2 goals, got {}", goals.len()),
                        ));
                    }
                    for (g, goal) in goals.iter().enumerate() {
                        let gk = key(&format!("model.goals[{g}]"));
                        finite2_checked(&gk.clone(), *goal)?;
                        if bounds.distance(*goal) > 0.0 {
                            return Err(err(gk, format!("{goal:?} is outside the bounds")));
                        }
                        if let Some(j) = walls.iter().position(|w| w.contains_strictly(*goal)) {
                            return Err(err(gk, format!("{goal:?} is inside walls[{j}]")));
                        }
                    }
                    in_range(&key("model.speed_mean"), speed_mean, 1e-3, 10.0, "m/s")?;
                    in_range(&key("model.speed_std"), speed_std, 0.0, 5.0, "m/s")?;
                    let v0 = (speed_mean + speed_std * normal.standard())
                        .clamp(SOCIAL_SPEED_MIN, SOCIAL_SPEED_MAX);
                    Kind::Social {
                        goals: goals.into_iter().map(v2).collect(),
                        goal: 0,
                        v0,
                    }
                }
            };
            out.push(Person {
                radius: r,
                reacts: spec.reacts,
                p,
                v: V2::zeros(),
                aim: p,
                aim_goal: V2::from_element(f64::NAN),
                aim_age: 0.0,
                normal,
                kind,
            });
        }
        let n = out.len();
        Ok(Self {
            people: out,
            walls,
            bounds_min: v2(bounds_min),
            bounds_max: v2(bounds_max),
            params,
            time: 0.0,
            acc: vec![V2::zeros(); n],
            dir: vec![V2::zeros(); n],
            vel_new: vec![V2::zeros(); n],
            near: Vec::with_capacity(n),
            agents: Vec::with_capacity(n + 1),
        })
    }

    /// Advances the crowd by `dt` seconds; `drone` is seen by reacting people only. A
    /// non-finite or non-positive `dt` does nothing; a drone with a non-finite entry or a
    /// non-positive radius is ignored.
    pub fn step(&mut self, dt: f64, drone: Option<&DroneAgent>) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let drone = drone
            .filter(|d| finite2(d.pos) && finite2(d.vel) && d.radius.is_finite() && d.radius > 0.0);
        let n_sub = ((dt / self.params.max_substep_s).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let h = dt / n_sub as f64;
        for _ in 0..n_sub {
            self.substep(h, drone);
        }
        self.time += dt;
    }

    fn substep(&mut self, h: f64, drone: Option<&DroneAgent>) {
        let n = self.people.len();
        let prm = self.params;
        // Where everyone aims (the goal or waypoint, or a detour corner, re-planned every
        // `detour_period_s`), and the desired directions of the social-force people.
        for i in 0..n {
            let person = &mut self.people[i];
            let r = person.radius;
            let (mut lo_ok, mut hi_ok) = (
                self.bounds_min.add_scalar(r),
                self.bounds_max.add_scalar(-r),
            );
            let goal = match &person.kind {
                Kind::Social { goals, goal, .. } => Some(goals[*goal]),
                Kind::Waypoint {
                    region_min,
                    region_max,
                    target,
                    walking,
                    ..
                } => {
                    lo_ok = lo_ok.sup(region_min);
                    hi_ok = hi_ok.inf(region_max);
                    walking.then_some(*target)
                }
            };
            self.dir[i] = V2::zeros();
            let Some(goal) = goal else {
                continue;
            };
            if prm.detour_clearance_m <= 0.0 {
                person.aim = goal;
            } else if person.aim_goal != goal
                || person.aim_age >= prm.detour_period_s
                || (person.aim != goal
                    && (person.aim - person.p).norm() < 0.5 * prm.detour_clearance_m)
            {
                person.aim = detour_target(person.p, goal, r, &self.walls, lo_ok, hi_ok, &prm);
                person.aim_goal = goal;
                person.aim_age = 0.0;
            }
            person.aim_age += h;
            let to = person.aim - person.p;
            let dist = to.norm();
            if dist > 1e-9 {
                self.dir[i] = to / dist;
            }
        }
        self.social_accelerations();
        let heading_decay = (-h / prm.heading_noise_tau_s).exp();
        let heading_kick = prm.heading_noise_std_rad * (1.0 - heading_decay * heading_decay).sqrt();

        // Preferred velocities (each person's own state and RNG only).
        for i in 0..n {
            let acc = self.acc[i];
            let e = self.dir[i];
            let person = &mut self.people[i];
            let p = person.p;
            let aim = person.aim;
            let v_pref = match &mut person.kind {
                Kind::Social { v0, .. } => {
                    let (zx, zy) = person.normal.pair();
                    let a = (e * *v0 - person.v) / prm.tau_s
                        + acc
                        + V2::new(zx, zy) * prm.force_noise_std;
                    let mut v = person.v + a * h;
                    let vmax = prm.max_speed_factor * *v0;
                    let s = v.norm();
                    if s > vmax {
                        v *= vmax / s;
                    }
                    v
                }
                Kind::Waypoint {
                    leg_speed,
                    pause_left,
                    heading,
                    walking,
                    ..
                } => {
                    let z = person.normal.standard();
                    *heading = *heading * heading_decay + heading_kick * z;
                    if *walking {
                        let to = aim - p;
                        let dist = to.norm();
                        if dist <= *leg_speed * h {
                            // Land on the waypoint (or corner) rather than overshoot it.
                            to / h
                        } else {
                            let (s, c) = heading.sin_cos();
                            let e = to / dist;
                            V2::new(c * e.x - s * e.y, s * e.x + c * e.y) * *leg_speed
                        }
                    } else {
                        *pause_left -= h;
                        V2::zeros()
                    }
                }
            };
            self.vel_new[i] = v_pref;
        }

        // ORCA for the reacting people, from the state at the start of the substep.
        for i in 0..n {
            if self.people[i].reacts {
                if let Some(v) = self.orca_velocity(i, h, drone) {
                    self.vel_new[i] = v;
                }
            }
        }

        // Integrate, enforce the hard constraints, and handle arrivals.
        for i in 0..n {
            let v_new = self.vel_new[i];
            let walls = &self.walls;
            let (bmin, bmax) = (self.bounds_min, self.bounds_max);
            let person = &mut self.people[i];
            let r = person.radius;
            person.v = v_new;
            person.p += v_new * h;
            let region = match &person.kind {
                Kind::Waypoint {
                    region_min,
                    region_max,
                    ..
                } => Some((*region_min, *region_max)),
                Kind::Social { .. } => None,
            };
            let (lo, hi) = (bmin.add_scalar(r), bmax.add_scalar(-r));
            for _ in 0..PROJECTION_PASSES {
                let mut moved = clamp_into(&mut person.p, &mut person.v, lo, hi);
                if let Some((rlo, rhi)) = region {
                    moved |= clamp_into(&mut person.p, &mut person.v, rlo, rhi);
                }
                for w in walls {
                    moved |= push_out_of_wall(&mut person.p, &mut person.v, r, w);
                }
                if !moved {
                    break;
                }
            }
            let p = person.p;
            match &mut person.kind {
                Kind::Social { goals, goal, .. } => {
                    if (goals[*goal] - p).norm() < prm.goal_radius_m {
                        let m = goals.len();
                        let k = (person.normal.uniform() * (m - 1) as f64) as usize;
                        let k = k.min(m - 2);
                        *goal = if k >= *goal { k + 1 } else { k };
                    }
                }
                kind @ Kind::Waypoint { .. } => {
                    let mut leg_over = false;
                    if let Kind::Waypoint {
                        target,
                        pause_s,
                        pause_left,
                        leg_left,
                        walking,
                        ..
                    } = kind
                    {
                        if *walking {
                            *leg_left -= h;
                            if (*target - p).norm() < prm.waypoint_tolerance_m {
                                *walking = false;
                                *pause_left = *pause_s;
                                person.v = V2::zeros();
                            } else if *leg_left <= 0.0 {
                                leg_over = true;
                            }
                        }
                        if !*walking && *pause_left <= 0.0 {
                            leg_over = true;
                        }
                    }
                    if leg_over {
                        new_leg(kind, p, r, walls, &prm, &mut person.normal);
                    }
                }
            }
        }
    }

    /// Social-force accelerations from other people and walls (no driving term, no noise) for
    /// the social-force people; zero for the others.
    fn social_accelerations(&mut self) {
        let prm = &self.params;
        let n = self.people.len();
        for a in &mut self.acc {
            *a = V2::zeros();
        }
        let range = prm.interaction_range_m;
        for i in 0..n {
            let pi = &self.people[i];
            let si = matches!(pi.kind, Kind::Social { .. });
            for j in (i + 1)..n {
                let pj = &self.people[j];
                let sj = matches!(pj.kind, Kind::Social { .. });
                if !si && !sj {
                    continue;
                }
                let d = pi.p - pj.p;
                let rij = pi.radius + pj.radius;
                let dist2 = d.norm_squared();
                let reach = rij + range;
                if dist2 > reach * reach {
                    continue;
                }
                let dist = dist2.sqrt();
                let nij = if dist > 1e-12 {
                    d / dist
                } else {
                    V2::new(1.0, 0.0)
                };
                let overlap = rij - dist;
                let mut mag = prm.person_repulsion_a * (overlap / prm.person_repulsion_b).exp();
                if overlap > 0.0 {
                    let closing = (pj.v - pi.v).dot(&nij);
                    mag += prm.body_force_k * overlap + prm.contact_damping * closing;
                }
                let f = nij * mag;
                if si {
                    self.acc[i] += f;
                }
                if sj {
                    self.acc[j] -= f;
                }
            }
            if si {
                let r = pi.radius;
                let p = [pi.p.x, pi.p.y];
                let mut a = V2::zeros();
                let reach = r + range;
                for w in &self.walls {
                    let q = w.nearest_point(p);
                    let d = V2::new(p[0] - q[0], p[1] - q[1]);
                    let dist2 = d.norm_squared();
                    if dist2 <= 1e-24 || dist2 > reach * reach {
                        continue;
                    }
                    let dist = dist2.sqrt();
                    a += d
                        * (prm.wall_repulsion_a * ((r - dist) / prm.wall_repulsion_b).exp() / dist);
                }
                self.acc[i] += a;
            }
        }
    }

    /// The ORCA velocity of reacting person `i` given its preferred velocity in `vel_new[i]`;
    /// `None` keeps the preferred velocity.
    fn orca_velocity(&mut self, i: usize, h: f64, drone: Option<&DroneAgent>) -> Option<V2> {
        let prm = &self.params;
        let me = &self.people[i];
        let d = drone?;
        let v_pref = self.vel_new[i];
        let nominal = match &me.kind {
            Kind::Social { v0, .. } => *v0,
            Kind::Waypoint {
                leg_speed,
                speed_mean,
                ..
            } => leg_speed.max(*speed_mean),
        };
        let vmax = prm.max_speed_factor * nominal;
        // Out of reach within the horizon: no velocity of ours can meet the drone.
        let gap = (v2(d.pos) - me.p).norm() - me.radius - d.radius;
        if gap > prm.orca_time_horizon_s * (vmax + v2(d.vel).norm()) {
            return None;
        }
        let max_speed = vmax as f32;
        let time_step = h as f32;
        let self_agent = Agent {
            position: Vec2::ZERO,
            velocity: to_glam(me.v),
            radius: me.radius as f32,
            avoidance_responsibility: 1.0,
        };
        // The `k` nearest people within the neighbour distance, nearest first (ties: lower index).
        self.near.clear();
        let nd2 = prm.orca_neighbour_dist_m * prm.orca_neighbour_dist_m;
        let k = prm.orca_max_neighbours;
        for (j, o) in self.people.iter().enumerate() {
            if j == i || k == 0 {
                continue;
            }
            let d2 = (o.p - me.p).norm_squared();
            if d2 >= nd2 || (self.near.len() == k && self.near.last().is_some_and(|l| d2 >= l.0)) {
                continue;
            }
            if self.near.len() == k {
                self.near.pop();
            }
            let at = self.near.partition_point(|e| e.0 <= d2);
            self.near.insert(at, (d2, j));
        }
        self.agents.clear();
        let usable = |a: &Agent| {
            // dodgy_2d's only random branch (see module docs): skip such a neighbour.
            let rel = a.position;
            let sum_r = self_agent.radius + a.radius;
            let w = self_agent.velocity - a.velocity - rel / time_step;
            let recip = w.length_recip();
            rel.is_finite()
                && a.velocity.is_finite()
                && (rel.length_squared() > sum_r * sum_r || (recip.is_finite() && recip > 0.0))
        };
        let share = prm.orca_drone_share;
        let a = Agent {
            position: to_glam(v2(d.pos) - me.p),
            velocity: to_glam(v2(d.vel)),
            radius: d.radius as f32,
            avoidance_responsibility: ((1.0 - share) / share) as f32,
        };
        if usable(&a) {
            self.agents.push(Cow::Owned(a));
        }
        for &(_, j) in &self.near {
            let o = &self.people[j];
            let a = Agent {
                position: to_glam(o.p - me.p),
                velocity: to_glam(o.v),
                radius: o.radius as f32,
                avoidance_responsibility: 1.0,
            };
            if usable(&a) {
                self.agents.push(Cow::Owned(a));
            }
        }
        if self.agents.is_empty() {
            return None;
        }
        let pref = to_glam(v_pref);
        if !(pref.is_finite()
            && self_agent.velocity.is_finite()
            && max_speed.is_finite()
            && time_step > 0.0)
        {
            return None;
        }
        let options = AvoidanceOptions {
            obstacle_margin: 0.0,
            time_horizon: prm.orca_time_horizon_s as f32,
            obstacle_time_horizon: prm.orca_time_horizon_s as f32,
        };
        let v = self_agent.compute_avoiding_velocity(
            &self.agents,
            &[],
            pref,
            max_speed,
            time_step,
            &options,
        );
        v.is_finite()
            .then(|| V2::new(f64::from(v.x), f64::from(v.y)))
    }

    /// Number of people.
    pub fn len(&self) -> usize {
        self.people.len()
    }

    /// Whether there are no people.
    pub fn is_empty(&self) -> bool {
        self.people.is_empty()
    }

    /// Position of person `i`, m (NaN if `i` is out of range).
    pub fn position(&self, i: usize) -> Vector2<f64> {
        self.people
            .get(i)
            .map_or(V2::from_element(f64::NAN), |p| p.p)
    }

    /// Velocity of person `i`, m/s (NaN if `i` is out of range).
    pub fn velocity(&self, i: usize) -> Vector2<f64> {
        self.people
            .get(i)
            .map_or(V2::from_element(f64::NAN), |p| p.v)
    }

    /// Radius of person `i`, m (NaN if `i` is out of range).
    pub fn radius(&self, i: usize) -> f64 {
        self.people.get(i).map_or(f64::NAN, |p| p.radius)
    }

    /// Whether person `i` avoids the drone (`false` if `i` is out of range).
    pub fn reacts(&self, i: usize) -> bool {
        self.people.get(i).is_some_and(|p| p.reacts)
    }

    /// Where person `i` is heading: its goal or waypoint, m (NaN if `i` is out of range).
    pub fn target(&self, i: usize) -> Vector2<f64> {
        match self.people.get(i).map(|p| &p.kind) {
            Some(Kind::Social { goals, goal, .. }) => goals[*goal],
            Some(Kind::Waypoint { target, .. }) => *target,
            None => V2::from_element(f64::NAN),
        }
    }

    /// The desired speed v0 of a social-force person, or the current leg speed of a
    /// random-waypoint one, m/s (NaN if `i` is out of range).
    pub fn nominal_speed(&self, i: usize) -> f64 {
        match self.people.get(i).map(|p| &p.kind) {
            Some(Kind::Social { v0, .. }) => *v0,
            Some(Kind::Waypoint { leg_speed, .. }) => *leg_speed,
            None => f64::NAN,
        }
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall2] {
        &self.walls
    }

    /// The bounds rectangle (min, max), m.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        (
            [self.bounds_min.x, self.bounds_min.y],
            [self.bounds_max.x, self.bounds_max.y],
        )
    }

    /// The model constants.
    pub fn params(&self) -> &CrowdParams {
        &self.params
    }
}

/// Starts a new random-waypoint leg from `p`: draws the waypoint and the leg speed.
fn new_leg(
    kind: &mut Kind,
    p: V2,
    r: f64,
    walls: &[Wall2],
    prm: &CrowdParams,
    normal: &mut Normal,
) {
    if let Kind::Waypoint {
        region_min,
        region_max,
        speed_mean,
        speed_std,
        target,
        leg_speed,
        pause_left,
        leg_left,
        walking,
        ..
    } = kind
    {
        let span = *region_max - *region_min;
        let mut w = *region_min;
        for _ in 0..prm.waypoint_redraws.max(1) {
            let (ux, uy) = (normal.uniform(), normal.uniform());
            w = *region_min + V2::new(ux * span.x, uy * span.y);
            if walls.iter().all(|wall| wall.distance([w.x, w.y]) >= r) {
                break;
            }
        }
        *target = w;
        *leg_speed = (*speed_mean + *speed_std * normal.standard())
            .clamp(WAYPOINT_SPEED_MIN, WAYPOINT_SPEED_MAX);
        *leg_left = 2.0 * (w - p).norm() / *leg_speed + LEG_SLACK_S;
        *pause_left = 0.0;
        *walking = true;
    }
}

#[cfg(test)]
mod tests;
