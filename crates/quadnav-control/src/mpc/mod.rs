//! The paper's MPC (§III-B, SPEC §6) as a sparse QP over z = [x_0 … x_N, u_0 … u_{N−1}, s]:
//! minimise Σ_{k<N} ‖x_k − r_k‖²_Q + ‖u_k‖²_R + ‖x_N − r_N‖²_P + Σ (ρ₁ s + ρ₂ s²)
//! subject to x_0 = measured state, x_{k+1} = A x_k + B u_k, input bounds, and for the M nearest
//! obstacles and k = 1 … N the soft half-spaces nᵀp_k + s ≥ b, s ≥ 0 (a half-space whose
//! linearisation point is more than `FAR_HALF_SPACE` clear of it is left out at that step).
//!
//! The QP and its sparsity pattern are built once; each step writes q (reference), the x_0 rows'
//! bounds, and the half-spaces' values (normals in A, offsets in l; unused slots get zero
//! normals and an inactive bound, so the pattern never changes), then warm-starts the backend
//! with the previous plan shifted by one stage (slacks and half-space duals follow their obstacle
//! across slot changes). With the `riccati` backend the same data (reference, x_0, the used
//! half-spaces) fill its staged form instead (`qp::riccati::StagedQp`), warm-started from the
//! same shifted plan. A failed solve keeps the shifted previous plan.

pub mod halfspaces;
pub mod model;

use std::sync::Arc;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use quadnav_core::{Reference, SolveStatus, State, Vehicle, World};

use crate::config::Backend;
use crate::config::{MpcConfig, TerminalCost};
use crate::error::ControlError;
use crate::qp::riccati::{self, IpmSettings, IpmStatus, SoftHalfSpace, StagedQp, Workspace};
use crate::qp::{make_backend, Csc, QpBackend, QpProblem, QpSettings, QpStatus, RowKind};
pub use halfspaces::HalfSpace;
pub use model::Model;

/// A slack above this (m) counts its half-space as active (violated by the plan).
pub const ACTIVE_SLACK: f64 = 1e-6;
/// Lower bound written into unused half-space rows: s ≥ −1 m never binds (s ≥ 0 anyway).
const INACTIVE_BOUND: f64 = -1.0;
/// A half-space whose linearisation point p̄_k lies farther than this (m) on its free side is
/// left out at that step (zero normal, inactive bound: same pattern), when p̄ is the previous
/// plan: the plan moves far less than this between steps, so such a row never binds, but it
/// cost clarabel ~1 interior-point iteration in 8.
const FAR_HALF_SPACE: f64 = 1.0;
/// Tolerance of the `riccati` backend on complementarity and residuals (1e-6 saves one
/// iteration in eight but leaves inputs near their bounds ~2e-3 rad inside them).
const STAGED_TOL: f64 = 1e-8;
/// Complementarity at which the `riccati` backend's warm start is centred.
const STAGED_WARM_MU: f64 = 1e-5;
/// Iteration cap of the `riccati` backend (it converges in 10–20 on this problem).
const STAGED_MAX_ITER: u32 = 100;
/// Initial capacity of the obstacle candidate list (grows once for bigger worlds).
const CANDIDATES_CAPACITY: usize = 64;

/// Index arithmetic of the QP's variables and rows.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// Horizon N.
    n: usize,
    /// Obstacle slots M.
    m: usize,
}

impl Layout {
    fn x(&self, k: usize) -> usize {
        6 * k
    }
    fn u(&self, k: usize) -> usize {
        6 * (self.n + 1) + 3 * k
    }
    /// Slack of slot i at step k ∈ 1..=N.
    fn s(&self, i: usize, k: usize) -> usize {
        6 * (self.n + 1) + 3 * self.n + (k - 1) * self.m + i
    }
    fn n_vars(&self) -> usize {
        6 * (self.n + 1) + 3 * self.n + self.m * self.n
    }
    fn row_dyn(&self, k: usize) -> usize {
        6 + 6 * k
    }
    fn row_u(&self, k: usize) -> usize {
        6 + 6 * self.n + 3 * k
    }
    fn row_h(&self, i: usize, k: usize) -> usize {
        6 + 9 * self.n + (k - 1) * self.m + i
    }
    fn row_s(&self, i: usize, k: usize) -> usize {
        6 + 9 * self.n + self.m * self.n + (k - 1) * self.m + i
    }
    fn n_rows(&self) -> usize {
        6 + 9 * self.n + 2 * self.m * self.n
    }
}

/// Result of one MPC step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcOutput {
    /// [u1 (N), φ (rad), θ (rad)] to apply now, world-yaw frame.
    pub u: [f64; 3],
    /// Solver outcome (a fallback plan was used unless `Solved`).
    pub status: SolveStatus,
    /// Solver iterations.
    pub iterations: u32,
}

/// The QP solver behind the MPC: a general sparse backend on the assembled QP, or the
/// stage-structured interior point on the same data.
enum Solver {
    Sparse(Box<dyn QpBackend>),
    Staged(Box<(StagedQp, Workspace)>),
}

/// The MPC position controller.
pub struct Mpc {
    cfg: MpcConfig,
    world: Arc<World>,
    lay: Layout,
    model: Model,
    dt: f64,
    inflate: f64,
    q_diag: [f64; 6],
    p_term: Matrix6<f64>,
    problem: QpProblem,
    /// A-value indices of the normal entries of each half-space row, by (k − 1)·M + i.
    hs_nz: Vec<[usize; 3]>,
    a_dirty: bool,
    solver: Solver,
    /// The plan in force (last solution, or the shifted previous one after a failure).
    z: Vec<f64>,
    y: Vec<f64>,
    have_plan: bool,
    warm_x: Vec<f64>,
    warm_y: Vec<f64>,
    lin: Vec<Vector3<f64>>,
    predicted: Vec<Vector3<f64>>,
    candidates: Vec<(f64, usize)>,
    selected: Vec<Option<usize>>,
    /// `selected` of the previous step (maps the slacks' warm start across slot changes).
    prev_selected: Vec<Option<usize>>,
    planes: Vec<HalfSpace>,
    active: usize,
    fallbacks: usize,
}

impl Mpc {
    /// Builds the QP once for `vehicle` in `world` (gravity from the world).
    pub fn new(
        cfg: &MpcConfig,
        vehicle: &Vehicle,
        world: Arc<World>,
    ) -> Result<Self, ControlError> {
        cfg.validate("controller.mpc")?;
        let dt = cfg.dt();
        let g = world.gravity();
        let model = Model::new(dt, g, vehicle.mass);
        let q_diag = cfg.q;
        let q_mat = Matrix6::from_diagonal(&Vector6::from(q_diag));
        let r_mat = Matrix3::from_diagonal(&Vector3::from(cfg.r));
        let p_term = match cfg.terminal {
            TerminalCost::Riccati => model.riccati(&q_mat, &r_mat)?,
            TerminalCost::Q => q_mat,
        };
        let lay = Layout {
            n: cfg.horizon,
            m: cfg.max_obstacles.min(world.obstacles().len()),
        };
        // The drone's collision cylinder fits in a sphere of this radius.
        let inflate = vehicle
            .collision_radius
            .hypot(0.5 * vehicle.collision_height)
            + cfg.obstacle_margin;
        let (problem, hs_nz) = build_problem(&lay, &model, &q_diag, &p_term, cfg);
        let solver = match cfg.backend {
            Backend::Riccati => Solver::Staged(Box::new((
                staged_qp(&lay, &model, &q_diag, &p_term, cfg),
                Workspace::default(),
            ))),
            other => Solver::Sparse(make_backend(
                other,
                &problem,
                &QpSettings {
                    max_iter: cfg.max_iter,
                    eps: cfg.eps,
                },
            )?),
        };
        let nv = lay.n_vars();
        let nr = lay.n_rows();
        Ok(Self {
            cfg: cfg.clone(),
            world,
            model,
            dt,
            inflate,
            q_diag,
            p_term,
            hs_nz,
            a_dirty: false,
            solver,
            z: vec![0.0; nv],
            y: vec![0.0; nr],
            have_plan: false,
            warm_x: vec![0.0; nv],
            warm_y: vec![0.0; nr],
            lin: vec![Vector3::zeros(); lay.n + 1],
            predicted: vec![Vector3::zeros(); lay.n + 1],
            candidates: Vec::with_capacity(CANDIDATES_CAPACITY),
            selected: vec![None; lay.m],
            prev_selected: vec![None; lay.m],
            planes: vec![HalfSpace::UNUSED; lay.m * lay.n],
            active: 0,
            fallbacks: 0,
            problem,
            lay,
        })
    }

    /// Forgets the plan (the next step linearises around the reference).
    pub fn reset(&mut self) {
        self.have_plan = false;
        self.active = 0;
        self.fallbacks = 0;
        self.z.iter_mut().for_each(|v| *v = 0.0);
        self.y.iter_mut().for_each(|v| *v = 0.0);
        self.selected.iter_mut().for_each(|v| *v = None);
    }

    /// Name of the QP backend.
    pub fn backend_name(&self) -> &'static str {
        match &self.solver {
            Solver::Sparse(b) => b.name(),
            Solver::Staged(_) => Backend::Riccati.as_str(),
        }
    }

    /// Model step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Predicted positions p_0 … p_N of the plan in force, m.
    pub fn predicted_path(&self) -> &[Vector3<f64>] {
        &self.predicted
    }

    /// Half-spaces of the last step, indexed (k − 1)·M + slot for k = 1 … N.
    pub fn half_spaces(&self) -> &[HalfSpace] {
        &self.planes
    }

    /// Obstacle slots M.
    pub fn obstacle_slots(&self) -> usize {
        self.lay.m
    }

    /// Half-spaces whose slack exceeds [`ACTIVE_SLACK`] in the plan in force.
    pub fn active_half_spaces(&self) -> usize {
        self.active
    }

    /// Failed or truncated solves since the last reset.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// Sphere radius kept off obstacles (drone bounding radius + margin), m.
    pub fn inflation(&self) -> f64 {
        self.inflate
    }

    /// The QP as it stands after the last data update (for tests and the backends' comparison).
    pub fn problem(&self) -> &QpProblem {
        &self.problem
    }

    /// One MPC step at time `t` (s) from the measured `state`.
    pub fn step(
        &mut self,
        t: f64,
        state: &State,
        reference: &dyn Reference,
    ) -> Result<MpcOutput, ControlError> {
        let lay = self.lay;
        let (n, dt) = (lay.n, self.dt);
        // Cost: q = −2 W r_k over the horizon.
        for k in 0..=n {
            let tk = t + k as f64 * dt;
            let r = reference.sample(tk);
            if !(r.pos.iter().chain(r.vel.iter()).all(|v| v.is_finite())) {
                return Err(ControlError::NonFiniteReference { t: tk });
            }
            let rv = Vector6::new(r.pos.x, r.pos.y, r.pos.z, r.vel.x, r.vel.y, r.vel.z);
            if let (Solver::Staged(st), true) = (&mut self.solver, k > 0) {
                st.0.xref[k - 1] = rv;
            }
            let qk = if k < n {
                -2.0 * Vector6::from(self.q_diag).component_mul(&rv)
            } else {
                -2.0 * self.p_term * rv
            };
            let c = lay.x(k);
            self.problem.q[c..c + 6].copy_from_slice(qk.as_slice());
            if !self.have_plan {
                self.lin[k] = r.pos;
            }
        }
        // x_0 = measured state.
        let x0 = [
            state.pos_world.x,
            state.pos_world.y,
            state.pos_world.z,
            state.vel_world.x,
            state.vel_world.y,
            state.vel_world.z,
        ];
        self.problem.l[..6].copy_from_slice(&x0);
        self.problem.u[..6].copy_from_slice(&x0);
        // Warm start and linearisation: the plan in force shifted by one stage.
        self.shift_plan(&x0);
        if self.have_plan {
            for k in 0..=n {
                let c = lay.x(k);
                self.lin[k] = Vector3::new(self.warm_x[c], self.warm_x[c + 1], self.warm_x[c + 2]);
            }
        }
        self.lin[0] = state.pos_world;
        if lay.m > 0 {
            self.update_half_spaces(t);
            self.shift_slacks();
        }
        let (status, iterations) = match &mut self.solver {
            Solver::Sparse(backend) => {
                let a_values = if self.a_dirty {
                    Some(self.problem.a.nzval.as_slice())
                } else {
                    None
                };
                backend.update(&self.problem.q, a_values, &self.problem.l, &self.problem.u)?;
                if self.have_plan {
                    backend.warm_start(&self.warm_x, &self.warm_y);
                }
                let (mut status, iterations) = backend.solve();
                if status == QpStatus::Solved {
                    if backend.x().iter().all(|v| v.is_finite()) {
                        self.z.copy_from_slice(backend.x());
                        self.y.copy_from_slice(backend.y());
                    } else {
                        status = QpStatus::Failed;
                    }
                }
                (status, iterations)
            }
            Solver::Staged(st) => {
                let (qp, ws) = &mut **st;
                qp.x0 = Vector6::from(x0);
                for k in 1..=n {
                    let hs = &mut qp.half_spaces[k - 1];
                    hs.clear();
                    for i in 0..lay.m {
                        let h = &self.planes[(k - 1) * lay.m + i];
                        if h.obstacle.is_some() {
                            hs.push(SoftHalfSpace {
                                n: h.normal,
                                b: h.offset,
                            });
                        }
                    }
                }
                // Warm start from the plan in force shifted by one stage, centred at STAGED_WARM_MU.
                let warm = self.have_plan.then_some(STAGED_WARM_MU);
                ws.u.resize(n, Vector3::zeros());
                for k in 0..n {
                    ws.u[k] = match warm {
                        Some(_) => Vector3::from_column_slice(&self.warm_x[lay.u(k)..lay.u(k) + 3]),
                        None => Vector3::zeros(),
                    };
                }
                let settings = IpmSettings {
                    max_iter: self.cfg.max_iter.min(STAGED_MAX_ITER),
                    tol: STAGED_TOL,
                    warm_start_mu: warm,
                };
                let mut ipm = riccati::solve(qp, ws, &settings);
                if ipm != IpmStatus::Solved && warm.is_some() {
                    // A warm start against a changed active set can stall: retry once from the
                    // centred cold start before falling back to the shifted plan.
                    let spent = ws.iterations;
                    ws.u.iter_mut().for_each(|u| *u = Vector3::zeros());
                    ipm = riccati::solve(
                        qp,
                        ws,
                        &IpmSettings {
                            warm_start_mu: None,
                            ..settings
                        },
                    );
                    ws.iterations += spent;
                }
                let status = match ipm {
                    IpmStatus::Solved => QpStatus::Solved,
                    IpmStatus::MaxIterations => QpStatus::MaxIterations,
                    IpmStatus::NumericalError => QpStatus::Failed,
                };
                let finite = ws.u.iter().all(|u| u.iter().all(|v| v.is_finite()));
                if status == QpStatus::Solved && finite {
                    self.z[..6].copy_from_slice(&x0);
                    for k in 0..n {
                        let (cx, cu) = (lay.x(k + 1), lay.u(k));
                        self.z[cx..cx + 6].copy_from_slice(ws.x[k].as_slice());
                        self.z[cu..cu + 3].copy_from_slice(ws.u[k].as_slice());
                    }
                    for k in 1..=n {
                        let mut j = 0;
                        for i in 0..lay.m {
                            self.z[lay.s(i, k)] =
                                if self.planes[(k - 1) * lay.m + i].obstacle.is_some() {
                                    j += 1;
                                    ws.slack(k - 1, j - 1)
                                } else {
                                    0.0
                                };
                        }
                    }
                }
                (
                    if finite { status } else { QpStatus::Failed },
                    ws.iterations,
                )
            }
        };
        self.a_dirty = false;
        if status == QpStatus::Solved {
            self.have_plan = true;
        } else {
            self.fallbacks += 1;
            if self.have_plan {
                self.z.copy_from_slice(&self.warm_x);
                self.y.copy_from_slice(&self.warm_y);
            } else {
                // No plan yet: hover inputs, states rolled out from the measurement.
                self.z.iter_mut().for_each(|v| *v = 0.0);
                let mut x = x0;
                for k in 0..=n {
                    self.z[lay.x(k)..lay.x(k) + 6].copy_from_slice(&x);
                    x = self.model.step(&x, &[0.0; 3]);
                }
            }
        }
        for k in 0..=n {
            let c = lay.x(k);
            self.predicted[k] = Vector3::new(self.z[c], self.z[c + 1], self.z[c + 2]);
        }
        self.active = 0;
        for k in 1..=n {
            for i in 0..lay.m {
                if self.planes[(k - 1) * lay.m + i].obstacle.is_some()
                    && self.z[lay.s(i, k)] > ACTIVE_SLACK
                {
                    self.active += 1;
                }
            }
        }
        let cu = lay.u(0);
        let u = [
            self.z[cu].clamp(self.cfg.thrust_min, self.cfg.thrust_max),
            self.z[cu + 1].clamp(-self.cfg.tilt_max, self.cfg.tilt_max),
            self.z[cu + 2].clamp(-self.cfg.tilt_max, self.cfg.tilt_max),
        ];
        Ok(MpcOutput {
            u,
            status: status.into(),
            iterations,
        })
    }

    /// Writes the plan in force, shifted by one stage, into `warm_x` / `warm_y` (x_0 = `x0`;
    /// the last stage repeats its input and rolls the model; slacks and their duals start at 0).
    fn shift_plan(&mut self, x0: &[f64; 6]) {
        let lay = self.lay;
        let n = lay.n;
        self.warm_x.iter_mut().for_each(|v| *v = 0.0);
        self.warm_y.iter_mut().for_each(|v| *v = 0.0);
        if !self.have_plan {
            return;
        }
        for k in 0..n {
            let (d, s) = (lay.x(k), lay.x(k + 1));
            for j in 0..6 {
                self.warm_x[d + j] = self.z[s + j];
            }
        }
        let last: [f64; 6] = std::array::from_fn(|j| self.z[lay.x(n) + j]);
        let u_last: [f64; 3] = std::array::from_fn(|j| self.z[lay.u(n - 1) + j]);
        let rolled = self.model.step(&last, &u_last);
        self.warm_x[lay.x(n)..lay.x(n) + 6].copy_from_slice(&rolled);
        self.warm_x[..6].copy_from_slice(x0);
        for k in 0..n {
            let src = lay.u((k + 1).min(n - 1));
            for j in 0..3 {
                self.warm_x[lay.u(k) + j] = self.z[src + j];
            }
        }
        self.warm_y[..6].copy_from_slice(&self.y[..6]);
        for k in 0..n {
            let sk = (k + 1).min(n - 1);
            for j in 0..6 {
                self.warm_y[lay.row_dyn(k) + j] = self.y[lay.row_dyn(sk) + j];
            }
            for j in 0..3 {
                self.warm_y[lay.row_u(k) + j] = self.y[lay.row_u(sk) + j];
            }
        }
    }

    /// Warm start of the slacks and of the half-space rows' duals: each slot's values from the
    /// slot that held the same obstacle in the plan in force, shifted by one stage (the last
    /// stage repeats); slots of newly selected obstacles start at 0.
    fn shift_slacks(&mut self) {
        if !self.have_plan {
            return;
        }
        let lay = self.lay;
        let n = lay.n;
        for i in 0..lay.m {
            let Some(o) = self.selected[i] else {
                continue;
            };
            let Some(j) = self.prev_selected.iter().position(|p| *p == Some(o)) else {
                continue;
            };
            for k in 1..=n {
                let sk = (k + 1).min(n);
                self.warm_x[lay.s(i, k)] = self.z[lay.s(j, sk)];
                self.warm_y[lay.row_h(i, k)] = self.y[lay.row_h(j, sk)];
                self.warm_y[lay.row_s(i, k)] = self.y[lay.row_s(j, sk)];
            }
        }
    }

    /// Selects the nearest obstacles and writes their half-spaces (normals into A's values,
    /// offsets into l) around the linearisation points.
    fn update_half_spaces(&mut self, t: f64) {
        let lay = self.lay;
        self.prev_selected.copy_from_slice(&self.selected);
        halfspaces::select_obstacles(
            &self.world,
            t,
            self.dt,
            &self.lin,
            self.cfg.obstacle_range,
            &mut self.candidates,
            &mut self.selected,
        );
        // Around a previous plan, far half-spaces are left out (see FAR_HALF_SPACE); around the
        // reference (no plan yet) every one is kept.
        let far = if self.have_plan {
            FAR_HALF_SPACE
        } else {
            f64::INFINITY
        };
        for k in 1..=lay.n {
            let tk = t + k as f64 * self.dt;
            for i in 0..lay.m {
                let idx = (k - 1) * lay.m + i;
                let hs = match self.selected[i] {
                    Some(o) => {
                        // The box distance bounds the true one from below: far by the box
                        // means far, without the exact projection.
                        let box_far = self
                            .world
                            .obstacle_aabb(o, tk)
                            .distance_to_point(&self.lin[k])
                            - self.inflate
                            > far;
                        let h = if box_far {
                            HalfSpace::UNUSED
                        } else {
                            halfspaces::half_space(&self.world, o, tk, &self.lin[k], self.inflate)
                        };
                        if box_far || h.normal.dot(&self.lin[k]) - h.offset > far {
                            HalfSpace::UNUSED
                        } else {
                            h
                        }
                    }
                    None => HalfSpace::UNUSED,
                };
                for (nz, v) in self.hs_nz[idx].iter().zip(hs.normal.iter()) {
                    self.problem.a.nzval[*nz] = *v;
                }
                self.problem.l[lay.row_h(i, k)] = if hs.obstacle.is_some() {
                    hs.offset
                } else {
                    INACTIVE_BOUND
                };
                self.planes[idx] = hs;
            }
        }
        self.a_dirty = true;
    }
}

/// The staged form of the same QP for the `riccati` backend. Its cost is ½‖·‖², the sparse QP's
/// is ‖·‖² (Hessian 2W): weights are doubled so that both have the same minimiser.
fn staged_qp(
    lay: &Layout,
    model: &Model,
    q_diag: &[f64; 6],
    p_term: &Matrix6<f64>,
    cfg: &MpcConfig,
) -> StagedQp {
    let mut qp = StagedQp::new(lay.n);
    qp.A = model.A;
    qp.B = model.B;
    qp.Q = Matrix6::from_diagonal(&Vector6::from(*q_diag)) * 2.0;
    qp.P = p_term * 2.0;
    qp.R = Matrix3::from_diagonal(&Vector3::from(cfg.r)) * 2.0;
    qp.u_lo = Vector3::new(cfg.thrust_min, -cfg.tilt_max, -cfg.tilt_max);
    qp.u_hi = Vector3::new(cfg.thrust_max, cfg.tilt_max, cfg.tilt_max);
    qp.rho1 = cfg.slack_linear;
    qp.rho2 = cfg.slack_quadratic;
    for hs in &mut qp.half_spaces {
        hs.reserve(lay.m);
    }
    qp
}

/// Builds the QP (pattern and the data that never change) and the A-value indices of the
/// half-space normals.
fn build_problem(
    lay: &Layout,
    model: &Model,
    q_diag: &[f64; 6],
    p_term: &Matrix6<f64>,
    cfg: &MpcConfig,
) -> (QpProblem, Vec<[usize; 3]>) {
    let n = lay.n;
    let nv = lay.n_vars();
    let nr = lay.n_rows();
    // Hessian (upper triangle): 2·blkdiag(Q … Q, P, R … R, ρ₂ I).
    let mut pt = Vec::new();
    for k in 0..n {
        for (j, w) in q_diag.iter().enumerate() {
            pt.push((lay.x(k) + j, lay.x(k) + j, 2.0 * w));
        }
    }
    for r in 0..6 {
        for c in r..6 {
            pt.push((lay.x(n) + r, lay.x(n) + c, 2.0 * p_term[(r, c)]));
        }
    }
    for k in 0..n {
        for j in 0..3 {
            pt.push((lay.u(k) + j, lay.u(k) + j, 2.0 * cfg.r[j]));
        }
    }
    for k in 1..=n {
        for i in 0..lay.m {
            pt.push((lay.s(i, k), lay.s(i, k), 2.0 * cfg.slack_quadratic));
        }
    }
    let (p, _) = Csc::from_triplets(nv, nv, &pt);
    let mut q = vec![0.0; nv];
    for k in 1..=n {
        for i in 0..lay.m {
            q[lay.s(i, k)] = cfg.slack_linear;
        }
    }
    // Constraints.
    let mut at = Vec::new();
    let mut l = vec![0.0; nr];
    let mut u = vec![0.0; nr];
    let mut kinds = vec![RowKind::Equality; nr];
    for j in 0..6 {
        at.push((j, lay.x(0) + j, 1.0));
    }
    for k in 0..n {
        let r0 = lay.row_dyn(k);
        for j in 0..6 {
            at.push((r0 + j, lay.x(k + 1) + j, 1.0));
            for c in 0..6 {
                let a = model.A[(j, c)];
                if a != 0.0 {
                    at.push((r0 + j, lay.x(k) + c, -a));
                }
            }
            for c in 0..3 {
                let b = model.B[(j, c)];
                if b != 0.0 {
                    at.push((r0 + j, lay.u(k) + c, -b));
                }
            }
        }
        let ru = lay.row_u(k);
        let lo = [cfg.thrust_min, -cfg.tilt_max, -cfg.tilt_max];
        let hi = [cfg.thrust_max, cfg.tilt_max, cfg.tilt_max];
        for j in 0..3 {
            at.push((ru + j, lay.u(k) + j, 1.0));
            l[ru + j] = lo[j];
            u[ru + j] = hi[j];
            kinds[ru + j] = RowKind::Box;
        }
    }
    // Half-space rows start with a placeholder unit normal (never zero at set-up, so that the
    // solvers' equilibration sees the rows' real scale) and an inactive bound.
    let unit = 1.0 / 3f64.sqrt();
    let mut hs_tr = Vec::new();
    for k in 1..=n {
        for i in 0..lay.m {
            let rh = lay.row_h(i, k);
            let t0 = at.len();
            for j in 0..3 {
                at.push((rh, lay.x(k) + j, unit));
            }
            hs_tr.push(t0);
            at.push((rh, lay.s(i, k), 1.0));
            l[rh] = INACTIVE_BOUND;
            u[rh] = f64::INFINITY;
            kinds[rh] = RowKind::Lower;
            let rs = lay.row_s(i, k);
            at.push((rs, lay.s(i, k), 1.0));
            l[rs] = 0.0;
            u[rs] = f64::INFINITY;
            kinds[rs] = RowKind::Lower;
        }
    }
    let (a, pos) = Csc::from_triplets(nr, nv, &at);
    let hs_nz = hs_tr
        .iter()
        .map(|&t0| [pos[t0], pos[t0 + 1], pos[t0 + 2]])
        .collect();
    (
        QpProblem {
            p,
            q,
            a,
            l,
            u,
            kinds,
        },
        hs_nz,
    )
}
