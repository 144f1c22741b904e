//! The paper's MPC (§III-B, SPEC §6) as one stage-structured [`OcpQp`] over the states
//! x_1 … x_N and inputs u_0 … u_{N−1}:
//! minimise Σ_{k<N} ‖x_k − r_k‖²_Q + ‖u_k‖²_R + ‖x_N − r_N‖²_P + Σ (ρ₁ s + ρ₂ s²)
//! subject to x_0 = measured state, x_{k+1} = A x_k + B u_k, input bounds consistent with the
//! vehicle (see [`Mpc::input_bounds`]), and soft half-spaces on the states, every one with its
//! own slack prices:
//!
//! - obstacles: for the M nearest convex parts and k = 1 … N, the separating plane nᵀp_k ≥ b
//!   around the linearisation point (left out at a step where that point is more than
//!   `FAR_HALF_SPACE` clear of it, or of an observed obstacle's outermost row); an observed
//!   obstacle's plane may carry a personal-space row (pushed out) and a barrier row on the
//!   state, nᵀ(v_k − v_o) ≥ −(nᵀp_k − b)/τ (`barrier_time`), and observed obstacles close
//!   together may share one plane, their group's (`group_gap`);
//! - the floor (with ground) and the flight box: p_k within the world bounds shrunk by the
//!   drone's radius, each side present at the steps where the linearisation point comes within
//!   `BOUND_NEAR` of it.
//!
//! Each step writes the stage data in place (references, x_0, the soft rows), hands the problem
//! to the solver warm-started with the plan in force shifted by one stage, and reads u_0. A
//! solve that is neither `Solved` nor `AlmostSolved` keeps the shifted previous plan.

pub mod halfspaces;
pub mod model;
pub mod predict;

use std::sync::Arc;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use quadnav_core::{Observation, Reference, SolveStatus, State, Tracked, Vehicle, World};

use crate::config::{MpcConfig, PredictionConfig, TerminalCost};
use crate::error::ControlError;
use crate::qp::ocp::{self, OcpQp, OcpSolver, SlackWeight, SoftHalfSpace, StateStage};
use crate::qp::{make_solver, QpSettings};
pub use halfspaces::HalfSpace;
pub use model::Model;
pub use predict::{Predicted, Predictor};

/// A slack above this (m) counts its half-space as active (violated by the plan).
pub const ACTIVE_SLACK: f64 = 1e-6;
/// A half-space whose linearisation point p̄_k lies farther than this (m) on its free side is
/// left out at that step, when p̄ is the previous plan: the plan moves far less than this between
/// steps, so such a row never binds, but it cost clarabel ~1 interior-point iteration in 8. For
/// an observed obstacle the distance is taken to its outermost row: its personal-space row (the
/// plane pushed out by `personal_space`) or, with `barrier_time` τ, the distance at which its
/// barrier row starts to bind, τ × the closing speed (bounded by |v̄_k − v_o|), whichever is
/// farther; so those rows are kept wherever they are within this.
const FAR_HALF_SPACE: f64 = 1.0;
/// A side of the flight box (or the floor) enters a step's problem when the linearisation point
/// is within this distance (m) of it.
const BOUND_NEAR: f64 = 0.5;
/// Initial capacity of the obstacle candidate list (grows once for bigger worlds).
const CANDIDATES_CAPACITY: usize = 64;
/// Share of the vehicle's maximum collective thrust the MPC may plan with at full tilt (the
/// torques the attitude loop adds on top are given priority by the mixer's desaturation).
const THRUST_SHARE: f64 = 1.0;

/// Result of one MPC step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcOutput {
    /// [u1 (N), φ (rad), θ (rad)] to apply now, world frame.
    pub u: [f64; 3],
    /// Solver outcome (a fallback plan was used unless `Solved` or `AlmostSolved`).
    pub status: SolveStatus,
    /// Solver iterations.
    pub iterations: u32,
}

/// What a soft row of the problem stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RowOwner {
    /// Obstacle half-space `planes[i]` ((k − 1)·M + slot).
    Obstacle(usize),
    /// A side of the flight box or the floor.
    Bound,
    /// The personal-space row of an observed obstacle's half-space (never counted active).
    PersonalSpace,
    /// The barrier row of an observed obstacle's half-space (never counted active).
    Barrier,
}

/// The MPC position controller.
pub struct Mpc {
    cfg: MpcConfig,
    /// Static obstacles only: everything else arrives as observations.
    world: Arc<World>,
    predictor: Predictor,
    model: Model,
    dt: f64,
    n: usize,
    slots: usize,
    inflate: f64,
    u_lo: Vector3<f64>,
    u_hi: Vector3<f64>,
    qp: OcpQp,
    solver: Box<dyn OcpSolver>,
    /// The plan in force: inputs u_0.. and states x_1.. (last solution, or the shifted previous
    /// one after a failure).
    plan_u: Vec<Vector3<f64>>,
    plan_x: Vec<Vector6<f64>>,
    have_plan: bool,
    guess: Vec<Vector3<f64>>,
    lin: Vec<Vector3<f64>>,
    predicted: Vec<Vector3<f64>>,
    candidates: Vec<(f64, usize)>,
    selected: Vec<Option<usize>>,
    planes: Vec<HalfSpace>,
    /// Per slot of the stage being written: the barrier row's obstacle velocity.
    stage_vel: Vec<Option<Vector3<f64>>>,
    /// Per slot of the stage being written: the observed obstacle, for the grouping.
    stage_members: Vec<Option<halfspaces::Member>>,
    /// Slack of each half-space of `planes` in the plan in force (0 for unused slots; NaN after
    /// a fallback, whose plan is not the solution of these rows).
    plane_slack: Vec<f64>,
    owners: Vec<RowOwner>,
    active: usize,
    active_bounds: usize,
    fallbacks: usize,
}

impl Mpc {
    /// Sets the problem up once for `vehicle` in `world` (gravity, bounds and the static
    /// obstacles from the world: its moving or appearing obstacles are dropped, the MPC learns
    /// of them only through [`Mpc::observe`], as the obstacles of `tracked`, predicted by
    /// `prediction`).
    pub fn new(
        cfg: &MpcConfig,
        vehicle: &Vehicle,
        world: Arc<World>,
        tracked: Vec<Tracked>,
        prediction: &PredictionConfig,
    ) -> Result<Self, ControlError> {
        cfg.validate("controller.mpc")?;
        let world = if world.obstacles().iter().all(|o| o.is_static()) {
            world
        } else {
            Arc::new(world.static_view()?)
        };
        let predictor = Predictor::new(prediction, tracked)?;
        let dt = cfg.dt();
        let g = world.gravity();
        let model = Model::new(dt, g, vehicle.mass);
        let q_mat = Matrix6::from_diagonal(&Vector6::from(cfg.q));
        let r_mat = Matrix3::from_diagonal(&Vector3::from(cfg.r));
        let p_term = match cfg.terminal {
            TerminalCost::Riccati => model.riccati(&q_mat, &r_mat)?,
            TerminalCost::Q => q_mat,
        };
        let n = cfg.horizon;
        let slots = cfg
            .max_obstacles
            .min(world.obstacles().len() + predictor.len());
        // The drone's collision cylinder fits in a sphere of this radius.
        let inflate = vehicle
            .collision_radius
            .hypot(0.5 * vehicle.collision_height)
            + cfg.obstacle_margin;
        let (u_lo, u_hi) = Self::input_bounds(cfg, vehicle, g)?;
        // The OCP's cost is ½‖·‖²: weights doubled so that the minimiser is the paper's.
        let input = ocp::input_stage(model.A, model.B, r_mat * 2.0, u_lo, u_hi);
        let state = StateStage {
            q: q_mat * 2.0,
            x_ref: Vector6::zeros(),
            soft: Vec::with_capacity(3 * slots + 6),
        };
        let mut qp = OcpQp::new(n, input, state);
        if let Some(last) = qp.states.last_mut() {
            last.q = p_term * 2.0;
        }
        // The stage matrices never change after this; the per-step data are checked by the
        // solvers (shape) and end a solve `Failed` if not finite.
        qp.check()?;
        let solver = make_solver(
            cfg.backend,
            &QpSettings {
                max_iter: cfg.max_iter,
                eps: cfg.eps,
            },
        )?;
        Ok(Self {
            cfg: cfg.clone(),
            world,
            predictor,
            model,
            dt,
            n,
            slots,
            inflate,
            u_lo,
            u_hi,
            qp,
            solver,
            plan_u: vec![Vector3::zeros(); n],
            plan_x: vec![Vector6::zeros(); n],
            have_plan: false,
            guess: vec![Vector3::zeros(); n],
            lin: vec![Vector3::zeros(); n + 1],
            predicted: vec![Vector3::zeros(); n + 1],
            candidates: Vec::with_capacity(CANDIDATES_CAPACITY),
            selected: vec![None; slots],
            planes: vec![HalfSpace::UNUSED; slots * n],
            stage_vel: vec![None; slots],
            stage_members: vec![None; slots],
            plane_slack: vec![0.0; slots * n],
            owners: Vec::with_capacity(n * (3 * slots + 6)),
            active: 0,
            active_bounds: 0,
            fallbacks: 0,
        })
    }

    /// The input bounds the MPC plans with, [u1, φ, θ] low and high: φ and θ within the tilt
    /// limit, and u1 such that the collective thrust the attitude loop then commands,
    /// (m·g + u1) / (cos φ cos θ), stays within the vehicle's maximum T_max even at full tilt on
    /// both axes (and at or above zero): u1 ≤ T_max·cos²(tilt) − m·g,
    /// u1 ≥ −m·g. The configured `thrust_min` / `thrust_max` are kept where they are tighter.
    /// Errors when the vehicle cannot hover at the tilt limit with that share.
    pub fn input_bounds(
        cfg: &MpcConfig,
        vehicle: &Vehicle,
        gravity: f64,
    ) -> Result<(Vector3<f64>, Vector3<f64>), ControlError> {
        let weight = vehicle.weight(gravity);
        let c2 = cfg.tilt_max.cos().powi(2);
        let top = THRUST_SHARE * vehicle.max_thrust(gravity) * c2 - weight;
        if top <= 0.0 {
            return Err(ControlError::invalid(
                "controller.mpc.tilt_max",
                format!(
                    "at a tilt of {} rad the vehicle cannot hold its weight with {:.0} % of its                      maximum thrust; lower tilt_max",
                    cfg.tilt_max,
                    THRUST_SHARE * 100.0
                ),
            ));
        }
        let hi = cfg.thrust_max.min(top);
        let lo = cfg.thrust_min.max(-weight);
        Ok((
            Vector3::new(lo, -cfg.tilt_max, -cfg.tilt_max),
            Vector3::new(hi, cfg.tilt_max, cfg.tilt_max),
        ))
    }

    /// Takes in obstacle observations (ids index the tracked list it was built with).
    pub fn observe(&mut self, observations: &[Observation]) {
        self.predictor.observe(observations);
    }

    /// The predictor of the observed obstacles.
    pub fn predictor(&self) -> &Predictor {
        &self.predictor
    }

    /// Name of the obstacle a [`HalfSpace::obstacle`] refers to.
    pub fn obstacle_name(&self, id: usize) -> &str {
        let s = self.world.obstacles().len();
        match id.checked_sub(s) {
            None => &self.world.obstacles()[id].name,
            Some(j) => self
                .predictor
                .tracked()
                .get(j)
                .map_or("?", |t| t.silhouette.name.as_str()),
        }
    }

    /// Forgets the plan (the next step linearises around the reference) and every observation.
    pub fn reset(&mut self) {
        self.predictor.reset();
        self.have_plan = false;
        self.active = 0;
        self.active_bounds = 0;
        self.fallbacks = 0;
        self.selected.iter_mut().for_each(|v| *v = None);
    }

    /// Name of the solver.
    pub fn backend_name(&self) -> &'static str {
        self.solver.name()
    }

    /// Model step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Predicted positions p_0 … p_N of the plan in force, m.
    pub fn predicted_path(&self) -> &[Vector3<f64>] {
        &self.predicted
    }

    /// Velocity of the plan in force at stage k (1 … N; clamped), m/s.
    pub fn planned_velocity(&self, k: usize) -> Vector3<f64> {
        let k = k.clamp(1, self.n);
        self.plan_x[k - 1].fixed_rows::<3>(3).into_owned()
    }

    /// Obstacle half-spaces of the last step, indexed (k − 1)·M + slot for k = 1 … N.
    pub fn half_spaces(&self) -> &[HalfSpace] {
        &self.planes
    }

    /// Slack of each half-space of [`Mpc::half_spaces`] in the plan in force, m (NaN after a
    /// fallback).
    pub fn half_space_slack(&self) -> &[f64] {
        &self.plane_slack
    }

    /// The plan in force as states [x, y, z, vx, vy, vz] at stages 0 … N (stage 0: the state
    /// the MPC was given).
    pub fn predicted_states(&self) -> impl Iterator<Item = [f64; 6]> + '_ {
        std::iter::once(self.qp.x0)
            .chain(self.plan_x.iter().copied())
            .map(|x| [x[0], x[1], x[2], x[3], x[4], x[5]])
    }

    /// Obstacle slots M.
    pub fn obstacle_slots(&self) -> usize {
        self.slots
    }

    /// Obstacle half-spaces whose slack exceeds [`ACTIVE_SLACK`] in the plan in force.
    pub fn active_half_spaces(&self) -> usize {
        self.active
    }

    /// Floor / flight-box rows whose slack exceeds [`ACTIVE_SLACK`] in the plan in force.
    pub fn active_bounds(&self) -> usize {
        self.active_bounds
    }

    /// Solves that delivered no usable plan since the last reset.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// Sphere radius kept off obstacles and the bounds (drone bounding radius + margin), m.
    pub fn inflation(&self) -> f64 {
        self.inflate
    }

    /// Input bounds in force, [u1, φ, θ] (see [`Mpc::input_bounds`]).
    pub fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.u_lo, self.u_hi)
    }

    /// The problem as handed to the solver at the last step.
    pub fn problem(&self) -> &OcpQp {
        &self.qp
    }

    /// One MPC step at time `t` (s) from the measured `state`.
    pub fn step(
        &mut self,
        t: f64,
        state: &State,
        reference: &dyn Reference,
    ) -> Result<MpcOutput, ControlError> {
        let (n, dt) = (self.n, self.dt);
        for k in 0..=n {
            let tk = t + k as f64 * dt;
            let r = reference.sample(tk);
            if !(r.pos.iter().chain(r.vel.iter()).all(|v| v.is_finite())) {
                return Err(ControlError::NonFiniteReference { t: tk });
            }
            if k > 0 {
                self.qp.states[k - 1].x_ref =
                    Vector6::new(r.pos.x, r.pos.y, r.pos.z, r.vel.x, r.vel.y, r.vel.z);
            }
            if !self.have_plan {
                self.lin[k] = r.pos;
            }
        }
        let x0 = Vector6::new(
            state.pos_world.x,
            state.pos_world.y,
            state.pos_world.z,
            state.vel_world.x,
            state.vel_world.y,
            state.vel_world.z,
        );
        self.qp.x0 = x0;
        // Warm start and linearisation: the plan in force shifted by one stage (the last stage
        // repeats its input and rolls the model on).
        if self.have_plan {
            for k in 0..n {
                self.guess[k] = self.plan_u[(k + 1).min(n - 1)];
                if k + 1 < n {
                    self.lin[k + 1] = self.plan_x[k + 1].fixed_rows::<3>(0).into_owned();
                }
            }
            let last = self.model.A * self.plan_x[n - 1] + self.model.B * self.plan_u[n - 1];
            self.lin[n] = last.fixed_rows::<3>(0).into_owned();
        }
        self.lin[0] = state.pos_world;
        self.predictor.forget_stale(t);
        self.write_soft_rows(t);
        let guess = self.have_plan.then_some(self.guess.as_slice());
        let sol = self.solver.solve(&self.qp, guess)?;
        let status = sol.status.unwrap_or(ocp::QpStatus::Failed);
        let iterations = sol.iterations;
        let usable = status.is_usable()
            && sol.u.iter().all(|u| u.iter().all(|v| v.is_finite()))
            && sol.x.iter().all(|x| x.iter().all(|v| v.is_finite()));
        self.active = 0;
        self.active_bounds = 0;
        if usable {
            self.plan_u.copy_from_slice(&sol.u);
            self.plan_x.copy_from_slice(&sol.x);
            self.plane_slack.iter_mut().for_each(|s| *s = 0.0);
            for (owner, s) in self.owners.iter().zip(&sol.slack) {
                if let RowOwner::Obstacle(idx) = owner {
                    if let Some(slot) = self.plane_slack.get_mut(*idx) {
                        *slot = *s;
                    }
                }
                if *s > ACTIVE_SLACK {
                    match owner {
                        RowOwner::Obstacle(_) => self.active += 1,
                        RowOwner::Bound => self.active_bounds += 1,
                        RowOwner::PersonalSpace | RowOwner::Barrier => {}
                    }
                }
            }
            self.have_plan = true;
        } else {
            self.fallbacks += 1;
            self.plane_slack.iter_mut().for_each(|s| *s = f64::NAN);
            // The shifted previous plan (or hover inputs before the first plan), rolled out
            // from the measured state.
            if self.have_plan {
                self.plan_u.copy_from_slice(&self.guess);
            } else {
                self.plan_u.iter_mut().for_each(|u| *u = Vector3::zeros());
            }
            let mut x = x0;
            for k in 0..n {
                x = self.model.A * x + self.model.B * self.plan_u[k];
                self.plan_x[k] = x;
            }
        }
        self.predicted[0] = state.pos_world;
        for k in 0..n {
            self.predicted[k + 1] = self.plan_x[k].fixed_rows::<3>(0).into_owned();
        }
        let u0 = self.plan_u[0];
        let u = [
            u0[0].clamp(self.u_lo[0], self.u_hi[0]),
            u0[1].clamp(self.u_lo[1], self.u_hi[1]),
            u0[2].clamp(self.u_lo[2], self.u_hi[2]),
        ];
        let status = if usable {
            status.into()
        } else if status.is_usable() {
            SolveStatus::Failed
        } else {
            status.into()
        };
        Ok(MpcOutput {
            u,
            status,
            iterations,
        })
    }

    /// Selects the nearest obstacle parts and writes every stage's soft rows: their half-spaces
    /// around the linearisation points, then the floor and flight-box sides that are near.
    fn write_soft_rows(&mut self, t: f64) {
        let n = self.n;
        for st in &mut self.qp.states {
            st.soft.clear();
        }
        self.owners.clear();
        let obstacle_price = SlackWeight {
            linear: self.cfg.slack_linear,
            quadratic: self.cfg.slack_quadratic,
        };
        let personal_price = SlackWeight {
            linear: self.cfg.personal_space_linear,
            quadratic: self.cfg.personal_space_quadratic,
        };
        let personal = self.cfg.personal_space;
        let bound_price = SlackWeight {
            linear: self.cfg.bounds_slack_linear,
            quadratic: self.cfg.bounds_slack_quadratic,
        };
        let n_static = self.world.obstacles().len();
        if self.slots > 0 {
            let range = self.cfg.obstacle_range;
            halfspaces::static_candidates(&self.world, &self.lin, range, &mut self.candidates);
            let samples = [0, n / 2, n];
            for j in 0..self.predictor.len() {
                let shape = &self.predictor.tracked()[j].silhouette;
                let d = samples
                    .iter()
                    .filter_map(|&k| {
                        let at = self.predictor.predict(j, t + k as f64 * self.dt)?;
                        let proj = shape.project_point_at(&at.center, &self.lin[k]);
                        let d = (proj.point - self.lin[k]).norm();
                        Some(if proj.inside { -d } else { d } - at.inflation)
                    })
                    .fold(f64::INFINITY, f64::min);
                if d <= range {
                    self.candidates.push((d, n_static + j));
                }
            }
            halfspaces::rank(&mut self.candidates, &mut self.selected);
        }
        // Around a previous plan, far half-spaces are left out (see FAR_HALF_SPACE); around the
        // reference (no plan yet) every one is kept.
        let far = if self.have_plan {
            FAR_HALF_SPACE
        } else {
            f64::INFINITY
        };
        // Fixed obstacles' planes keep the static margin too (observed obstacles' keep `inflate`).
        let static_inflate = self.inflate + self.cfg.static_margin;
        let barrier = self.cfg.barrier_time;
        let group_gap = self.cfg.group_gap;
        let world = Arc::clone(&self.world);
        let bounds = world.bounds();
        let mut lo = Vector3::from(bounds.min).add_scalar(self.inflate);
        if world.has_ground() {
            lo.z = lo.z.max(self.inflate);
        }
        let hi = Vector3::from(bounds.max).add_scalar(-self.inflate);
        for k in 1..=n {
            let tk = t + k as f64 * self.dt;
            let p = self.lin[k];
            for i in 0..self.slots {
                let idx = (k - 1) * self.slots + i;
                let mut obstacle_vel = None;
                let mut member = None;
                // An observed obstacle's rows are kept this much farther out (m): its
                // personal-space row, and a barrier row, which binds wherever the plane is
                // nearer than τ × the closing speed (bounded by |v̄_k − v_o|).
                let mut extra = personal;
                let hs = match self.selected[i] {
                    // The box distance bounds the true one from below: far by the box means
                    // far, without the exact projection.
                    Some(o) if o < n_static => {
                        if world.obstacle_aabb(o, tk).distance_to_point(&p) - static_inflate > far {
                            HalfSpace::UNUSED
                        } else {
                            halfspaces::half_space(&world, o, &p, static_inflate)
                        }
                    }
                    Some(o) => match self.predictor.predict(o - n_static, tk) {
                        Some(at) => {
                            let shape = &self.predictor.tracked()[o - n_static].silhouette;
                            let he = shape.half_extents();
                            let aabb = quadnav_core::Aabb::new(
                                (at.center - he).into(),
                                (at.center + he).into(),
                            );
                            let inflate = self.inflate + at.inflation;
                            if barrier > 0.0 {
                                obstacle_vel = self
                                    .predictor
                                    .predict(o - n_static, tk + self.dt)
                                    .map(|next| (next.center - at.center) / self.dt);
                                if let Some(v_o) = obstacle_vel {
                                    let x = self.plan_x[k.min(n - 1)];
                                    let v = Vector3::new(x[3], x[4], x[5]);
                                    let closing = (v - v_o).norm();
                                    if closing.is_finite() {
                                        extra = extra.max(barrier * closing);
                                    }
                                }
                            }
                            if aabb.distance_to_point(&p) - inflate > far + extra {
                                HalfSpace::UNUSED
                            } else {
                                if group_gap > 0.0 {
                                    member = Some(halfspaces::Member {
                                        tracked: o - n_static,
                                        center: at.center,
                                        inflate,
                                    });
                                }
                                halfspaces::half_space_at(o, shape, &at.center, &p, inflate)
                            }
                        }
                        None => HalfSpace::UNUSED,
                    },
                    None => HalfSpace::UNUSED,
                };
                let observed = hs.obstacle.is_some_and(|o| o >= n_static);
                let reach = if observed { far + extra } else { far };
                let hs = if hs.obstacle.is_some() && hs.normal.dot(&p) - hs.offset > reach {
                    HalfSpace::UNUSED
                } else {
                    hs
                };
                self.planes[idx] = hs;
                self.stage_vel[i] = obstacle_vel;
                self.stage_members[i] = member.filter(|_| hs.obstacle.is_some());
            }
            // Observed obstacles close together: one plane each, their group's.
            if group_gap > 0.0 {
                let row = (k - 1) * self.slots;
                halfspaces::group_planes(
                    &mut self.planes[row..row + self.slots],
                    &self.stage_members,
                    self.predictor.tracked(),
                    &p,
                    group_gap,
                );
            }
            for i in 0..self.slots {
                let idx = (k - 1) * self.slots + i;
                let hs = self.planes[idx];
                let obstacle_vel = self.stage_vel[i];
                let observed = hs.obstacle.is_some_and(|o| o >= n_static);
                if hs.obstacle.is_some() {
                    self.qp.states[k - 1].soft.push(SoftHalfSpace::on_position(
                        hs.normal,
                        hs.offset,
                        obstacle_price,
                    ));
                    self.owners.push(RowOwner::Obstacle(idx));
                    // An observed obstacle's personal space: the same plane, pushed out.
                    if observed && personal > 0.0 {
                        self.qp.states[k - 1].soft.push(SoftHalfSpace::on_position(
                            hs.normal,
                            hs.offset + personal,
                            personal_price,
                        ));
                        self.owners.push(RowOwner::PersonalSpace);
                    }
                    // Its barrier row: nᵀp + τ nᵀv ≥ b + τ nᵀv_o, the plan closing on the
                    // plane no faster than its distance to it over τ.
                    if let Some(v_o) = obstacle_vel.filter(|v| v.iter().all(|c| c.is_finite())) {
                        self.qp.states[k - 1].soft.push(SoftHalfSpace {
                            n: hs.normal,
                            nv: hs.normal * barrier,
                            b: hs.offset + barrier * hs.normal.dot(&v_o),
                            weight: obstacle_price,
                        });
                        self.owners.push(RowOwner::Barrier);
                    }
                }
            }
            for axis in 0..3 {
                let mut e = Vector3::zeros();
                e[axis] = 1.0;
                if p[axis] - lo[axis] < BOUND_NEAR {
                    self.qp.states[k - 1].soft.push(SoftHalfSpace::on_position(
                        e,
                        lo[axis],
                        bound_price,
                    ));
                    self.owners.push(RowOwner::Bound);
                }
                if hi[axis] - p[axis] < BOUND_NEAR {
                    self.qp.states[k - 1].soft.push(SoftHalfSpace::on_position(
                        -e,
                        -hi[axis],
                        bound_price,
                    ));
                    self.owners.push(RowOwner::Bound);
                }
            }
        }
    }
}
