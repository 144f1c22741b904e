//! The `riccati` solver: a primal-dual interior point for the stage-structured [`OcpQp`] that
//! exploits its structure (a Riccati recursion on 6 × 6 / 3 × 3 blocks per Newton step, as HPIPM
//! does), with the soft half-spaces' slacks eliminated stage by stage; Mehrotra
//! predictor–corrector. Cost per iteration grows linearly with the horizon and the number of
//! soft rows. The states are always the exact rollout of the inputs, so the dynamics hold at
//! every iterate.
//!
//! Termination is on measured residuals ([`ocp::Residuals`]): the largest scaled primal residual
//! of the inequality rows, the largest scaled stationarity residual in u and s (the dynamics'
//! multipliers come from the costate recursion, so the states' stationarity holds by
//! construction), and the mean complementarity, against [`Tolerances::SOLVED`]; checked before
//! every iteration and after the last. An iterate that stops within [`Tolerances::ALMOST`] is
//! returned as `AlmostSolved`. A warm start that does not converge is retried once from the
//! centred cold start.
//!
//! Why by hand: no Rust crate solves stage-structured QPs; the general sparse solvers (clarabel,
//! OSQP) factor the whole KKT system and take several times longer on this problem (BENCHMARKS.md).
//! Agreement with clarabel and the independent KKT check are tested in
//! `tests/riccati_agrees_with_clarabel.rs`.
//!
//! One piece (about 720 lines of code with its tests): the factorisation, the Newton step and
//! the Mehrotra iteration share the stage buffers and the slack elimination, which splitting would
//! have to expose between files; the block algebra on A and B is in `blocks`.

// Stage loops index several per-stage arrays at once: k is the stage, clearer than zips.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Matrix3x6, Matrix6, Vector3, Vector6};

use super::ocp::{self, OcpQp, OcpSolution, OcpSolver, QpStatus, Residuals, Tolerances};
use crate::error::ControlError;

mod blocks;

use blocks::{a_mul, at_mul, at_p_a, double_integrator, SparseB};

/// Settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpmSettings {
    /// Iteration limit per attempt.
    pub max_iter: u32,
    /// Complementarity at which a warm start is centred.
    pub warm_mu: f64,
    /// Retry a warm start that did not converge from the cold start.
    pub cold_retry: bool,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            warm_mu: 1e-5,
            cold_retry: true,
        }
    }
}

/// Fraction of the distance to the boundary taken by each step: cold starts (far from the
/// solution) keep a safer margin, warm starts (near it) step further and finish an iteration
/// sooner.
const STEP_FRACTION_COLD: f64 = 0.99;
/// See [`STEP_FRACTION_COLD`].
const STEP_FRACTION_WARM: f64 = 0.995;
/// Cold start: inputs start this fraction of their range inside the bounds.
const COLD_MARGIN: f64 = 0.1;
/// Warm start: inputs start at least this fraction of their range inside their bounds.
const WARM_MARGIN: f64 = 1e-3;
/// Cold start: each soft row's slack starts this far (m) above its violation, and both its
/// multipliers at [`COLD_SOFT_MULTIPLIER`]: on the corridor's active-set changes this start
/// converges in at most 19 iterations (1 m and 1 took up to 24).
const COLD_SLACK: f64 = 0.1;
/// See [`COLD_SLACK`].
const COLD_SOFT_MULTIPLIER: f64 = 10.0;

/// One soft half-space row pair: A (b − nᵀp − mᵀv − s + w_A = 0) and B (−s + w_B = 0), with its
/// slack s.
#[derive(Debug, Clone, Copy, Default)]
struct SoftRow {
    n: Vector3<f64>,
    /// Velocity part m (used only when `has_v`: rows on the position alone keep the 3 × 3 work).
    nv: Vector3<f64>,
    has_v: bool,
    b: f64,
    rho1: f64,
    rho2: f64,
    s: f64,
    wa: f64,
    la: f64,
    wb: f64,
    lb: f64,
    ds: f64,
    dwa: f64,
    dla: f64,
    dwb: f64,
    dlb: f64,
    /// Reduced right-hand side of the slack equation, kept for the back substitution.
    rts: f64,
    /// Cached per direction: residuals, complementarity targets, D_A and the slack pivot h_s.
    rpa: f64,
    rpb: f64,
    rca: f64,
    rcb: f64,
    da: f64,
    hs: f64,
}

/// The box rows of one input stage: hi (u − hi + w = 0) and lo (lo − u + w = 0).
#[derive(Debug, Clone, Copy, Default)]
struct BoxRows {
    whi: Vector3<f64>,
    lhi: Vector3<f64>,
    wlo: Vector3<f64>,
    llo: Vector3<f64>,
    dwhi: Vector3<f64>,
    dlhi: Vector3<f64>,
    dwlo: Vector3<f64>,
    dllo: Vector3<f64>,
    /// Cached per direction: residuals and complementarity targets of both rows.
    rphi: Vector3<f64>,
    rplo: Vector3<f64>,
    rchi: Vector3<f64>,
    rclo: Vector3<f64>,
}

/// The structure of one input stage's matrices, found once per solve: A = [[I, aI], [0, I]]
/// (`Some(a)`: the MPC's double integrator) and B's non-zeros.
#[derive(Debug, Clone, Copy, Default)]
struct StageShape {
    a: Option<f64>,
    b: SparseB,
    /// Q of the state stage k + 1 is diagonal.
    q_diag: bool,
}

/// Per-stage factorisation and right-hand-side storage.
#[derive(Debug, Clone, Copy, Default)]
#[allow(non_snake_case)]
struct Stage {
    K: Matrix3x6<f64>,
    Hux: Matrix3x6<f64>,
    Huu_inv: Matrix3<f64>,
    kff: Vector3<f64>,
    ru: Vector3<f64>,
    du: Vector3<f64>,
}

/// Iterates and factorisation storage, reused between solves (no allocation once sized).
#[derive(Debug, Clone, Default)]
#[allow(non_snake_case)]
struct Workspace {
    u: Vec<Vector3<f64>>,
    x: Vec<Vector6<f64>>,
    boxes: Vec<BoxRows>,
    soft: Vec<SoftRow>,
    /// Soft rows of state stage k + 1 are `soft[soft_start[k]..soft_start[k + 1]]`.
    soft_start: Vec<usize>,
    stages: Vec<Stage>,
    /// P_k (index k = 0..N) and the reduced state Hessians / gradients (index k = 1..N).
    Pk: Vec<Matrix6<f64>>,
    Qt: Vec<Matrix6<f64>>,
    qx: Vec<Vector6<f64>>,
    /// Costates π_1..π_N of the current iterate (index k − 1).
    pi: Vec<Vector6<f64>>,
    iterations: u32,
}

impl Workspace {
    fn shape(&mut self, qp: &OcpQp) {
        let n = qp.horizon();
        self.u.resize(n, Vector3::zeros());
        self.x.resize(n, Vector6::zeros());
        self.boxes.resize(n, BoxRows::default());
        self.stages.resize(n, Stage::default());
        self.pi.resize(n, Vector6::zeros());
        self.Pk.resize(n + 1, Matrix6::zeros());
        self.Qt.resize(n + 1, Matrix6::zeros());
        self.qx.resize(n + 1, Vector6::zeros());
        self.soft.clear();
        self.soft_start.clear();
        for st in &qp.states {
            self.soft_start.push(self.soft.len());
            self.soft.extend(st.soft.iter().map(|h| SoftRow {
                n: h.n,
                nv: h.nv,
                has_v: h.nv != Vector3::zeros(),
                b: h.b,
                rho1: h.weight.linear,
                rho2: h.weight.quadratic,
                ..SoftRow::default()
            }));
        }
        self.soft_start.push(self.soft.len());
    }
}

/// The structure of every stage, found again only when a stage's A, B or Q changed since the
/// last solve (`seen` keeps those of the last solve).
fn stage_shapes(qp: &OcpQp, seen: &mut Vec<[f64; 90]>, out: &mut Vec<StageShape>) {
    let n = qp.horizon();
    seen.resize(n, [f64::NAN; 90]);
    out.resize(n, StageShape::default());
    for k in 0..n {
        let (a, b, q) = (&qp.inputs[k].a, &qp.inputs[k].b, &qp.states[k].q);
        let s = &mut seen[k];
        if s[..36] == *a.as_slice() && s[36..54] == *b.as_slice() && s[54..] == *q.as_slice() {
            continue;
        }
        s[..36].copy_from_slice(a.as_slice());
        s[36..54].copy_from_slice(b.as_slice());
        s[54..].copy_from_slice(q.as_slice());
        out[k] = StageShape {
            a: double_integrator(a),
            b: SparseB::new(b),
            q_diag: is_diagonal(q),
        };
    }
}

/// True when every off-diagonal entry is zero.
fn is_diagonal(m: &Matrix6<f64>) -> bool {
    let s = m.as_slice();
    (0..36).all(|i| i % 7 == 0 || s[i] == 0.0)
}

/// The stage-structured interior point behind [`OcpSolver`].
#[derive(Debug, Clone, Default)]
pub struct RiccatiSolver {
    settings: IpmSettings,
    ws: Workspace,
    shapes: Vec<StageShape>,
    /// A, B, Q of every stage at the last solve (the shapes' key).
    seen: Vec<[f64; 90]>,
    sol: OcpSolution,
}

impl RiccatiSolver {
    /// A solver with `settings`.
    pub fn new(settings: IpmSettings) -> Self {
        Self {
            settings,
            ..Self::default()
        }
    }

    fn write_solution(&mut self, qp: &OcpQp, status: QpStatus, residuals: Residuals) {
        let ws = &self.ws;
        let sol = &mut self.sol;
        sol.shape(qp);
        sol.u.copy_from_slice(&ws.u);
        sol.x.copy_from_slice(&ws.x);
        for (k, b) in ws.boxes.iter().enumerate() {
            sol.lam_hi[k] = b.lhi;
            sol.lam_lo[k] = b.llo;
        }
        for (j, r) in ws.soft.iter().enumerate() {
            sol.slack[j] = r.s;
            sol.lam_soft[j] = r.la;
            sol.lam_slack[j] = r.lb;
        }
        sol.status = Some(status);
        sol.iterations = ws.iterations;
        sol.residuals = residuals;
    }
}

impl OcpSolver for RiccatiSolver {
    fn name(&self) -> &'static str {
        "riccati"
    }

    fn solve(
        &mut self,
        qp: &OcpQp,
        guess: Option<&[Vector3<f64>]>,
    ) -> Result<&OcpSolution, ControlError> {
        qp.check_shape()?;
        let n = qp.horizon();
        self.ws.shape(qp);
        stage_shapes(qp, &mut self.seen, &mut self.shapes);
        let guess = guess.filter(|g| g.len() == n);
        match guess {
            Some(g) => self.ws.u.copy_from_slice(g),
            None => self.ws.u.iter_mut().for_each(|u| *u = Vector3::zeros()),
        }
        let max_iter = self.settings.max_iter;
        let retry = self.settings.cold_retry;
        let warm = guess.map(|_| Warm {
            mu: self.settings.warm_mu,
            give_up_when_blocked: retry,
        });
        let (mut status, mut res) = ipm(qp, &self.shapes, &mut self.ws, max_iter, warm);
        let blocked = status == QpStatus::MaxIterations && self.ws.iterations == 1;
        if let (Some(g), true) = (guess, !status.is_usable() && retry) {
            // A warm start against a changed active set is blocked or stalls: retry from the
            // centred cold start; should that fail too after a blocked warm start, run the warm
            // start through after all (it is slow there, but converges where the cold start
            // occasionally does not).
            let mut spent = self.ws.iterations;
            self.ws.u.iter_mut().for_each(|u| *u = Vector3::zeros());
            (status, res) = ipm(qp, &self.shapes, &mut self.ws, max_iter, None);
            if blocked && !status.is_usable() {
                spent += self.ws.iterations;
                self.ws.u.copy_from_slice(g);
                let through = warm.map(|w| Warm {
                    give_up_when_blocked: false,
                    ..w
                });
                (status, res) = ipm(qp, &self.shapes, &mut self.ws, max_iter, through);
            }
            self.ws.iterations += spent;
        }
        self.write_solution(qp, status, res);
        Ok(&self.sol)
    }
}

/// Largest α' ≤ α with v + α' dv ≥ 0 (v ≥ 0); divides only when the step α would cross zero.
#[inline]
fn max_step(v: f64, dv: f64, alpha: f64) -> f64 {
    if v + alpha * dv < 0.0 {
        -v / dv
    } else {
        alpha
    }
}

/// States rolled out from x_0 and the inputs in `ws.u`.
fn rollout(qp: &OcpQp, shapes: &[StageShape], ws: &mut Workspace) {
    let mut x = qp.x0;
    for k in 0..qp.horizon() {
        let is = &qp.inputs[k];
        let sh = &shapes[k];
        x = a_mul(&is.a, sh.a, &x) + sh.b.mul(&ws.u[k]) + is.c;
        ws.x[k] = x;
    }
}

/// The interior point from the inputs in `ws.u`: warm (`Some(μ₀)`: inputs barely inside their
/// bounds, multipliers centred at μ₀) or cold. Returns the status and the residuals of the
/// returned iterate.
/// A warm start: multipliers centred at complementarity `mu`; with `give_up_when_blocked`, a
/// first step shorter than [`BLOCKED_ALPHA`] ends the attempt (`MaxIterations` after 1).
#[derive(Debug, Clone, Copy)]
struct Warm {
    mu: f64,
    give_up_when_blocked: bool,
}

fn ipm(
    qp: &OcpQp,
    sh: &[StageShape],
    ws: &mut Workspace,
    max_iter: u32,
    warm: Option<Warm>,
) -> (QpStatus, Residuals) {
    let n = qp.horizon();
    let (margin, mu0) = match warm {
        Some(w) => (WARM_MARGIN, w.mu),
        None => (COLD_MARGIN, 0.0),
    };
    let lam3 = |w: Vector3<f64>| w.map(|w| if mu0 > 0.0 { mu0 / w } else { 1.0 });
    for k in 0..n {
        let is = &qp.inputs[k];
        for i in 0..3 {
            let (lo, hi) = (is.u_lo[i], is.u_hi[i]);
            let m = margin * (hi - lo);
            let v = ws.u[k][i];
            // max/min, not clamp: bad data (lo > hi, NaN) must not panic.
            ws.u[k][i] = if v.is_finite() { v } else { 0.0 }.max(lo + m).min(hi - m);
        }
        let bx = &mut ws.boxes[k];
        bx.whi = is.u_hi - ws.u[k];
        bx.wlo = ws.u[k] - is.u_lo;
        bx.lhi = lam3(bx.whi);
        bx.llo = lam3(bx.wlo);
    }
    rollout(qp, sh, ws);
    for k in 0..n {
        let x = ws.x[k];
        for r in &mut ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let viol = r.b - r.value(&x);
            if mu0 > 0.0 {
                // Warm: centred at μ₀ with the slack's own stationarity 2ρ₂s + ρ₁ = λ_A + λ_B
                // holding. A satisfied half-space (viol ≤ 0) has s ≈ 0 and λ_B ≈ ρ₁, a violated
                // one s ≈ viol and λ_A ≈ 2ρ₂s + ρ₁; the tight row's w is μ₀ / λ.
                let total = |s: f64| (2.0 * r.rho2 * s + r.rho1).max(mu0);
                if viol <= 0.0 {
                    r.s = mu0 / total(0.0);
                    r.wa = r.s - viol;
                    r.wb = r.s;
                    r.la = (mu0 / r.wa).min(0.5 * total(r.s));
                    r.lb = total(r.s) - r.la;
                } else {
                    r.wa = mu0 / total(viol);
                    r.s = viol + r.wa;
                    r.wb = r.s;
                    r.lb = (mu0 / r.wb).min(0.5 * total(r.s));
                    r.la = total(r.s) - r.lb;
                }
            } else {
                r.s = viol.max(0.0) + COLD_SLACK;
                r.wa = r.s - viol;
                r.wb = r.s;
                r.la = COLD_SOFT_MULTIPLIER;
                r.lb = COLD_SOFT_MULTIPLIER;
            }
        }
    }
    let m_rows = (6 * n + 2 * ws.soft.len()) as f64;
    let fraction = if mu0 > 0.0 {
        STEP_FRACTION_WARM
    } else {
        STEP_FRACTION_COLD
    };
    ws.iterations = 0;
    let mut polished: Option<(Workspace, Residuals)> = None;
    let mut res = Residuals::default();
    for it in 0..=max_iter {
        // The complementarity first (cheap): only an iterate that meets its tolerance can have
        // converged, and only then are the full residuals measured (and at the end).
        let mu = complementarity(ws, 0.0) / m_rows;
        if !mu.is_finite() {
            return (QpStatus::Failed, UNMEASURED);
        }
        if mu <= Tolerances::SOLVED.gap || it == max_iter {
            res = residuals(qp, sh, ws, m_rows);
            if !(res.primal.is_finite() && res.dual.is_finite()) {
                return (QpStatus::Failed, UNMEASURED);
            }
            if Tolerances::SOLVED.met(&res) {
                // Converged; but one row may still be far from complementary (an active input
                // 1e-5 off its bound): one more step, if the budget allows, settles it. The
                // converged iterate is kept in case that step does not.
                if res.gap_max <= POLISH_GAP_MAX || polished.is_some() || it == max_iter {
                    return (QpStatus::Solved, res);
                }
                polished = Some((ws.clone(), res));
            } else if let Some((saved, saved_res)) = polished.take() {
                return restore(ws, saved, saved_res);
            }
        } else if let Some((saved, saved_res)) = polished.take() {
            return restore(ws, saved, saved_res);
        }
        if it == max_iter {
            break;
        }
        ws.iterations = it + 1;
        if !factor(qp, sh, ws) {
            if let Some((saved, saved_res)) = polished.take() {
                return restore(ws, saved, saved_res);
            }
            // Ill-conditioned beyond the regularisation (the barrier terms grow as the gap
            // vanishes): the iterate is returned as almost solved if it is.
            let res = residuals(qp, sh, ws, m_rows);
            let status = if Tolerances::ALMOST.met(&res) {
                QpStatus::AlmostSolved
            } else {
                QpStatus::Failed
            };
            return (status, res);
        }
        // Predictor (affine scaling), then Mehrotra's corrector with the same factorisation.
        direction(qp, sh, ws, 0.0, false);
        let a_aff = step_length(ws, 1.0);
        let mu_aff = complementarity(ws, a_aff) / m_rows;
        let sigma = (mu_aff / mu).powi(3).clamp(0.0, 1.0);
        // Once the gap is within its tolerance but the residuals are not, hold the barrier
        // just below the tolerance instead of driving it to zero: the barrier terms then stay
        // conditioned and the Newton steps close the residuals (driving it on made the input
        // Hessians lose definiteness at gaps of 1e-14 with the dual residual stuck at 1e-3).
        let floor = if mu <= Tolerances::SOLVED.gap {
            0.1 * Tolerances::SOLVED.gap
        } else {
            0.0
        };
        direction(qp, sh, ws, (sigma * mu).max(floor), true);
        // Fraction to the boundary: the base fraction far from the solution, tending to 1 as
        // the complementarity vanishes (τ = 1 − √μ), so that near the solution a step removes
        // almost all of the residuals instead of leaving (1 − τ) of them.
        let tau = (1.0 - mu.sqrt()).max(fraction);
        let alpha = (tau * step_length(ws, 1.0 / tau)).min(1.0);
        take_step(qp, sh, ws, alpha);
        if warm.is_some_and(|w| w.give_up_when_blocked) && it == 0 && alpha < BLOCKED_ALPHA {
            // The warm start is blocked: the solution lies far from the shifted plan (the
            // active set changed, e.g. a person stepped into the horizon) and a barrier centred
            // at μ₀ only creeps towards it (10–40 iterations, the gap first growing). Give up
            // at once; the caller starts cold, which converges in 10–20.
            return (QpStatus::MaxIterations, res);
        }
    }
    let status = if Tolerances::ALMOST.met(&res) {
        QpStatus::AlmostSolved
    } else {
        QpStatus::MaxIterations
    };
    (status, res)
}

/// Puts back the converged iterate `saved` after a polishing step that did not keep it
/// converged (the iterations spent stay counted).
fn restore(ws: &mut Workspace, saved: Workspace, res: Residuals) -> (QpStatus, Residuals) {
    let spent = ws.iterations;
    *ws = saved;
    ws.iterations = spent;
    (QpStatus::Solved, res)
}

/// Residuals reported with a `Failed` solve (not measured: the iterate is not usable).
const UNMEASURED: Residuals = Residuals {
    primal: f64::INFINITY,
    dual: f64::INFINITY,
    gap: f64::INFINITY,
    gap_max: f64::INFINITY,
};

/// A converged iterate whose largest complementarity exceeds this takes one more step.
const POLISH_GAP_MAX: f64 = 1e-7;

/// A warm start whose first step is shorter than this is abandoned for the cold start.
const BLOCKED_ALPHA: f64 = 0.1;

/// Σ (w + αΔw)(λ + αΔλ) over all rows.
fn complementarity(ws: &Workspace, a: f64) -> f64 {
    let mut c = 0.0;
    for b in &ws.boxes {
        c += (b.whi + b.dwhi * a).dot(&(b.lhi + b.dlhi * a))
            + (b.wlo + b.dwlo * a).dot(&(b.llo + b.dllo * a));
    }
    for r in &ws.soft {
        c += (r.wa + a * r.dwa) * (r.la + a * r.dla) + (r.wb + a * r.dwb) * (r.lb + a * r.dlb);
    }
    c
}

/// Row residuals r_p = G z + w − h of the box rows of stage k: (hi, lo).
#[inline]
fn box_residuals(
    is: &ocp::InputStage,
    u: &Vector3<f64>,
    b: &BoxRows,
) -> (Vector3<f64>, Vector3<f64>) {
    (u + b.whi - is.u_hi, is.u_lo - u + b.wlo)
}

impl SoftRow {
    /// nᵀp (+ mᵀv) at state `x`.
    #[inline]
    fn value(&self, x: &Vector6<f64>) -> f64 {
        let p = self.n.dot(&x.fixed_rows::<3>(0));
        if self.has_v {
            p + self.nv.dot(&x.fixed_rows::<3>(3))
        } else {
            p
        }
    }
}

/// Row residuals of a soft row pair at state x: (A, B).
#[inline]
fn soft_residuals(r: &SoftRow, x: &Vector6<f64>) -> (f64, f64) {
    (r.b - r.value(x) - r.s + r.wa, -r.s + r.wb)
}

/// The residuals of the current iterate, scaled as [`ocp::kkt_residuals`] scales them: primal
/// rows (with their slack variables w), stationarity in u (costates by the backward recursion)
/// and in s, mean complementarity. Leaves the costates in `ws.pi`.
fn residuals(qp: &OcpQp, sh: &[StageShape], ws: &mut Workspace, m_rows: f64) -> Residuals {
    let n = qp.horizon();
    let (mut rp, mut sp): (f64, f64) = (0.0, 1.0);
    let (mut rd, mut sd): (f64, f64) = (0.0, 1.0);
    let mut next = Vector6::zeros();
    for k in (0..n).rev() {
        let st = &qp.states[k];
        let e = ws.x[k] - st.x_ref;
        let mut g = if sh[k].q_diag {
            st.q.diagonal().component_mul(&e)
        } else {
            st.q * e
        };
        let x = ws.x[k];
        for r in &ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            for i in 0..3 {
                g[i] -= r.la * r.n[i];
            }
            if r.has_v {
                for i in 0..3 {
                    g[3 + i] -= r.la * r.nv[i];
                }
            }
            let (ra, rb) = soft_residuals(r, &x);
            rp = rp.max(ra.abs()).max(rb.abs());
            sp = sp.max(r.b.abs());
            let total = 2.0 * r.rho2 * r.s + r.rho1;
            rd = rd.max((total - r.la - r.lb).abs());
            sd = sd.max(total).max(r.la).max(r.lb);
        }
        if k + 1 < n {
            g += at_mul(&qp.inputs[k + 1].a, sh[k + 1].a, &next);
        }
        ws.pi[k] = g;
        next = g;
        let is = &qp.inputs[k];
        let u = ws.u[k];
        let b = &ws.boxes[k];
        let (h, l) = box_residuals(is, &u, b);
        rp = rp.max(h.amax()).max(l.amax());
        sp = sp.max(is.u_hi.amax()).max(is.u_lo.amax());
        let ru = is.r * (u - is.u_ref);
        let bpi = sh[k].b.tr_mul(&g);
        rd = rd.max((ru + bpi + b.lhi - b.llo).amax());
        sd = sd
            .max(ru.amax())
            .max(bpi.amax())
            .max(b.lhi.amax())
            .max(b.llo.amax());
        sp = sp.max(ws.x[k].amax());
    }
    Residuals {
        primal: rp / sp,
        dual: rd / sd,
        gap: complementarity(ws, 0.0) / m_rows,
        gap_max: complementarity_max(ws),
    }
}

/// The largest wλ of any row at the current iterate.
fn complementarity_max(ws: &Workspace) -> f64 {
    let mut c: f64 = 0.0;
    for b in &ws.boxes {
        c = c
            .max(b.whi.component_mul(&b.lhi).max())
            .max(b.wlo.component_mul(&b.llo).max());
    }
    for r in &ws.soft {
        c = c.max(r.wa * r.la).max(r.wb * r.lb);
    }
    c
}

/// Inverse of a symmetric positive definite 3 × 3 matrix by Cholesky. Rounding in the Riccati
/// recursion under a strong barrier can cost it definiteness by a hair: then a small diagonal
/// regularisation (relative 1e-12, growing to 1e-6) is added. `None` if even that fails.
fn spd_inverse(m: Matrix3<f64>) -> Option<Matrix3<f64>> {
    if let Some(c) = m.cholesky() {
        return Some(c.inverse());
    }
    let scale = m.diagonal().amax();
    if !scale.is_finite() || scale <= 0.0 {
        return None;
    }
    [1e-12, 1e-9, 1e-6].iter().find_map(|r| {
        (m + Matrix3::identity() * (r * scale))
            .cholesky()
            .map(|c| c.inverse())
    })
}

/// Riccati factorisation of the reduced KKT system at the current iterate. Returns false when
/// a stage's input Hessian is not positive definite even after regularisation.
#[allow(non_snake_case)]
fn factor(qp: &OcpQp, shapes: &[StageShape], ws: &mut Workspace) -> bool {
    let n = qp.horizon();
    for k in 0..n {
        // State stage k+1: Q_{k+1} plus the eliminated soft rows.
        let mut Qt = qp.states[k].q;
        for r in &ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let da = r.la / r.wa;
            let hs = 2.0 * r.rho2 + da + r.lb / r.wb;
            // d_A·(1 − d_A/h_s), written without the cancellation when d_A ≫ 2ρ₂ + d_B.
            let coef = da * (2.0 * r.rho2 + r.lb / r.wb) / hs;
            if r.has_v {
                let row = Vector6::new(r.n.x, r.n.y, r.n.z, r.nv.x, r.nv.y, r.nv.z);
                Qt += row * row.transpose() * coef;
            } else {
                let nn = r.n * r.n.transpose() * coef;
                let mut blk = Qt.fixed_view_mut::<3, 3>(0, 0);
                blk += nn;
            }
        }
        ws.Qt[k + 1] = Qt;
    }
    ws.Pk[n] = ws.Qt[n];
    for k in (0..n).rev() {
        let is = &qp.inputs[k];
        let sh = &shapes[k];
        let b = &ws.boxes[k];
        let barrier = b.lhi.component_div(&b.whi) + b.llo.component_div(&b.wlo);
        let P1 = ws.Pk[k + 1];
        let PB = sh.b.left_mul(&P1);
        let mut Huu = sh.b.tr_left(&PB) + is.r;
        for i in 0..3 {
            Huu[(i, i)] += barrier[i];
        }
        let PBt = PB.transpose();
        let Hux = match sh.a {
            Some(a) => {
                let x1 = PBt.fixed_view::<3, 3>(0, 0).into_owned();
                let x2 = PBt.fixed_view::<3, 3>(0, 3).into_owned();
                let mut h = Matrix3x6::zeros();
                h.fixed_view_mut::<3, 3>(0, 0).copy_from(&x1);
                h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(x1 * a + x2));
                h
            }
            None => PBt * is.a,
        };
        let Some(inv) = spd_inverse(Huu) else {
            return false;
        };
        let st = &mut ws.stages[k];
        st.Hux = Hux;
        st.Huu_inv = inv;
        st.K = -(inv * Hux);
        if k > 0 {
            let mut Pk = ws.Qt[k] + at_p_a(&is.a, sh.a, &P1) + Hux.transpose() * st.K;
            if Pk.diagonal().min() < 0.0 {
                // Under a strong barrier the subtraction above can cancel catastrophically and
                // lose definiteness; the Joseph form, a sum of PSD terms, cannot.
                let acl = is.a + is.b * st.K;
                let mut rk = is.r;
                for i in 0..3 {
                    rk[(i, i)] += barrier[i];
                }
                Pk = ws.Qt[k] + acl.transpose() * P1 * acl + st.K.transpose() * rk * st.K;
            }
            ws.Pk[k] = (Pk + Pk.transpose()) * 0.5;
        }
    }
    true
}

/// Computes the Newton direction for the target complementarity `target` (σμ); with
/// `corrector`, adds the second-order term Δw∘Δλ of the affine direction stored in the `d*` fields.
fn direction(qp: &OcpQp, shapes: &[StageShape], ws: &mut Workspace, target: f64, corrector: bool) {
    let n = qp.horizon();
    let tv = Vector3::repeat(target);
    // Reduced gradients: r̃_d = r_d + Gᵀ(D r_p − r_c / w), slacks eliminated.
    for k in 0..n {
        let is = &qp.inputs[k];
        let st = &qp.states[k];
        let u = ws.u[k];
        let b = &mut ws.boxes[k];
        let (rp_hi, rp_lo) = box_residuals(is, &u, b);
        let mut rc_hi = b.whi.component_mul(&b.lhi) - tv;
        let mut rc_lo = b.wlo.component_mul(&b.llo) - tv;
        if corrector {
            rc_hi += b.dwhi.component_mul(&b.dlhi);
            rc_lo += b.dwlo.component_mul(&b.dllo);
        }
        (b.rphi, b.rplo, b.rchi, b.rclo) = (rp_hi, rp_lo, rc_hi, rc_lo);
        let t_hi = (b.lhi.component_mul(&rp_hi) - rc_hi).component_div(&b.whi);
        let t_lo = (b.llo.component_mul(&rp_lo) - rc_lo).component_div(&b.wlo);
        ws.stages[k].ru = is.r * (u - is.u_ref) + b.lhi - b.llo + t_hi - t_lo;
        let e = ws.x[k] - st.x_ref;
        let mut g = if shapes[k].q_diag {
            st.q.diagonal().component_mul(&e)
        } else {
            st.q * e
        };
        let x = ws.x[k];
        let mut gp = Vector3::zeros();
        let mut gv = Vector3::zeros();
        for r in &mut ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let (rp_a, rp_b) = soft_residuals(r, &x);
            let mut rc_a = r.wa * r.la - target;
            let mut rc_b = r.wb * r.lb - target;
            if corrector {
                rc_a += r.dwa * r.dla;
                rc_b += r.dwb * r.dlb;
            }
            let da = r.la / r.wa;
            let t_a = (r.la * rp_a - rc_a) / r.wa;
            let t_b = (r.lb * rp_b - rc_b) / r.wb;
            let rd_s = 2.0 * r.rho2 * r.s + r.rho1 - r.la - r.lb;
            r.rts = rd_s - t_a - t_b;
            let hs = 2.0 * r.rho2 + da + r.lb / r.wb;
            (r.rpa, r.rpb, r.rca, r.rcb, r.da, r.hs) = (rp_a, rp_b, rc_a, rc_b, da, hs);
            let f = r.la + t_a + (da / hs) * r.rts;
            gp -= r.n * f;
            if r.has_v {
                gv -= r.nv * f;
            }
        }
        let mut top = g.fixed_rows_mut::<3>(0);
        top += gp;
        let mut bottom = g.fixed_rows_mut::<3>(3);
        bottom += gv;
        ws.qx[k + 1] = g;
    }
    // Backward pass for the affine terms.
    let mut p = ws.qx[n];
    for k in (0..n).rev() {
        // The states are always the exact rollout of the inputs (see `take_step`), so the
        // dynamics residual is zero and Δx_{k+1} = A Δx_k + B Δu_k.
        let pc = p;
        let sh = &shapes[k];
        let st = &mut ws.stages[k];
        let hu = st.ru + sh.b.tr_mul(&pc);
        st.kff = -(st.Huu_inv * hu);
        if k > 0 {
            p = ws.qx[k] + at_mul(&qp.inputs[k].a, sh.a, &pc) + st.Hux.transpose() * st.kff;
        }
    }
    // Forward pass, then slacks, w and λ: Δw = −r_p − GΔz, Δλ = (−r_c − λ∘Δw) / w.
    let mut dx = Vector6::zeros();
    for k in 0..n {
        let sh = &shapes[k];
        let st = &mut ws.stages[k];
        let du = st.K * dx + st.kff;
        st.du = du;
        dx = a_mul(&qp.inputs[k].a, sh.a, &dx) + sh.b.mul(&du);
        let b = &mut ws.boxes[k];
        let dw_hi = -b.rphi - du;
        let dw_lo = -b.rplo + du;
        b.dlhi = (-b.rchi - b.lhi.component_mul(&dw_hi)).component_div(&b.whi);
        b.dllo = (-b.rclo - b.llo.component_mul(&dw_lo)).component_div(&b.wlo);
        b.dwhi = dw_hi;
        b.dwlo = dw_lo;
        for r in &mut ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let ndp = r.value(&dx);
            let ds = (-r.rts - r.da * ndp) / r.hs;
            let dwa = -r.rpa + ndp + ds;
            let dwb = -r.rpb + ds;
            r.ds = ds;
            r.dla = (-r.rca - r.la * dwa) / r.wa;
            r.dlb = (-r.rcb - r.lb * dwb) / r.wb;
            r.dwa = dwa;
            r.dwb = dwb;
        }
    }
}

/// Largest α ≤ `start` keeping every w and λ non-negative.
fn step_length(ws: &Workspace, start: f64) -> f64 {
    let mut a: f64 = start;
    for b in &ws.boxes {
        for i in 0..3 {
            a = max_step(b.whi[i], b.dwhi[i], a);
            a = max_step(b.lhi[i], b.dlhi[i], a);
            a = max_step(b.wlo[i], b.dwlo[i], a);
            a = max_step(b.llo[i], b.dllo[i], a);
        }
    }
    for r in &ws.soft {
        a = max_step(r.wa, r.dwa, a);
        a = max_step(r.la, r.dla, a);
        a = max_step(r.wb, r.dwb, a);
        a = max_step(r.lb, r.dlb, a);
    }
    a
}

/// Moves every iterate by `a` times its direction; the states are rolled out again from the new
/// inputs, so the dynamics hold to rounding at every iterate (the direction's Δx is exactly the
/// linear response, the rollout only removes accumulated rounding).
fn take_step(qp: &OcpQp, shapes: &[StageShape], ws: &mut Workspace, a: f64) {
    for k in 0..ws.u.len() {
        let du = ws.stages[k].du;
        ws.u[k] += du * a;
        let b = &mut ws.boxes[k];
        b.whi += b.dwhi * a;
        b.lhi += b.dlhi * a;
        b.wlo += b.dwlo * a;
        b.llo += b.dllo * a;
    }
    rollout(qp, shapes, ws);
    for r in &mut ws.soft {
        r.s += r.ds * a;
        r.wa += r.dwa * a;
        r.la += r.dla * a;
        r.wb += r.dwb * a;
        r.lb += r.dlb * a;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spd_inverse_regularises_a_hair_of_indefiniteness_and_refuses_garbage() {
        // Positive definite: the plain Cholesky inverse.
        let m = Matrix3::new(4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 2.0);
        let inv = spd_inverse(m).expect("SPD");
        assert!((inv * m - Matrix3::identity()).amax() < 1e-12);
        // Lost definiteness by rounding (one eigenvalue -1e-13 of a scale-1 matrix): the
        // regularised inverse exists and is finite.
        let mut almost = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1e-13));
        almost[(0, 1)] = 1e-14;
        almost[(1, 0)] = 1e-14;
        assert!(almost.cholesky().is_none());
        let inv = spd_inverse(almost).expect("regularised");
        assert!(inv.iter().all(|v| v.is_finite()));
        // Clearly indefinite, or not finite: refused (the solve then ends `Failed`).
        assert!(spd_inverse(Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))).is_none());
        assert!(spd_inverse(Matrix3::repeat(f64::NAN)).is_none());
    }
}
