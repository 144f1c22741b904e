//! The MPC's optimal-control problem in stage form, the one seam between the controller and every
//! solver (in the spirit of HPIPM's OCP-QP and acados' interface):
//!
//! ```text
//! min  Σ_{k=0}^{N−1} ½‖u_k − ū_k‖²_{R_k} + Σ_{k=1}^{N} ½‖x_k − x̄_k‖²_{Q_k} + Σ_{k,j} (ρ₁ s_kj + ρ₂ s_kj²)
//! s.t. x_0 given,   x_{k+1} = A_k x_k + B_k u_k + c_k,   u_lo,k ≤ u_k ≤ u_hi,k,
//!      n_kjᵀ p_k + m_kjᵀ v_k ≥ b_kj − s_kj,   s_kj ≥ 0   (x_k = [p_k, v_k]; m = 0 for a row on
//!                                                     the position only)
//! ```
//!
//! Stage N's Q is the terminal weight. Every soft half-space carries its own slack weights (ρ₁,
//! ρ₂), so obstacles, the floor and the flight box are the same kind of row with different
//! prices. The controller writes the data in place every step ([`OcpQp`] allocates once);
//! a solver implements [`OcpSolver`]. [`kkt_residuals`] checks any returned solution
//! independently of the solver that produced it.

// Stage loops index several per-stage arrays at once: k is the stage, clearer than zips.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};

use crate::error::ControlError;

/// Prices of a soft constraint's slack s ≥ 0: cost ρ₁ s + ρ₂ s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlackWeight {
    /// ρ₁ (exact penalty: above the constraint's multiplier, the constraint holds exactly).
    pub linear: f64,
    /// ρ₂ (> 0).
    pub quadratic: f64,
}

/// A soft half-space nᵀp + mᵀv ≥ b − s on the state of one state stage (its position p and
/// velocity v; most rows have m = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftHalfSpace {
    /// Normal (unit or not), acting on p = x[0..3].
    pub n: Vector3<f64>,
    /// Velocity part m, acting on v = x[3..6] (zero for a row on the position only), s.
    pub nv: Vector3<f64>,
    /// Offset, m.
    pub b: f64,
    /// Slack prices.
    pub weight: SlackWeight,
}

impl SoftHalfSpace {
    /// A row on the position only: nᵀp ≥ b − s.
    pub fn on_position(n: Vector3<f64>, b: f64, weight: SlackWeight) -> Self {
        Self {
            n,
            nv: Vector3::zeros(),
            b,
            weight,
        }
    }

    /// nᵀp + mᵀv at state `x`.
    #[inline]
    pub fn value(&self, x: &Vector6<f64>) -> f64 {
        let p = x.fixed_rows::<3>(0);
        let v = x.fixed_rows::<3>(3);
        self.n.dot(&p) + self.nv.dot(&v)
    }
}

/// Dynamics, input cost and input bounds of input stage k (x_k, u_k → x_{k+1}).
#[derive(Debug, Clone, PartialEq)]
pub struct InputStage {
    /// x_{k+1} = A x_k + B u_k + c.
    pub a: Matrix6<f64>,
    /// See `a`.
    pub b: Matrix6x3<f64>,
    /// See `a`.
    pub c: Vector6<f64>,
    /// Input weight (symmetric positive definite).
    pub r: Matrix3<f64>,
    /// Input reference ū_k.
    pub u_ref: Vector3<f64>,
    /// Input bounds (lo < hi).
    pub u_lo: Vector3<f64>,
    /// See `u_lo`.
    pub u_hi: Vector3<f64>,
}

/// Cost and soft constraints of state stage k = 1..N.
#[derive(Debug, Clone, PartialEq)]
pub struct StateStage {
    /// State weight (symmetric positive semidefinite); the terminal weight at k = N.
    pub q: Matrix6<f64>,
    /// State reference x̄_k.
    pub x_ref: Vector6<f64>,
    /// Soft half-spaces on x_k.
    pub soft: Vec<SoftHalfSpace>,
}

/// The stage-structured QP.
#[derive(Debug, Clone, PartialEq)]
pub struct OcpQp {
    /// Initial state x_0 (fixed).
    pub x0: Vector6<f64>,
    /// Input stages 0..N−1.
    pub inputs: Vec<InputStage>,
    /// State stages 1..N (index k − 1).
    pub states: Vec<StateStage>,
}

impl OcpQp {
    /// Horizon `n` with every stage set to `input` / `state` (overwrite the values in place
    /// afterwards; soft lists keep their capacity).
    pub fn new(n: usize, input: InputStage, state: StateStage) -> Self {
        Self {
            x0: Vector6::zeros(),
            inputs: vec![input; n],
            states: vec![state; n],
        }
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.inputs.len()
    }

    /// Soft half-spaces in all.
    pub fn soft_count(&self) -> usize {
        self.states.iter().map(|s| s.soft.len()).sum()
    }

    /// Checks the stage counts (what a solver needs in order not to index out of range); the
    /// values are checked by [`OcpQp::check`]. Non-finite values that slip through make a solve
    /// end `Failed`, never panic.
    pub fn check_shape(&self) -> Result<(), ControlError> {
        if self.inputs.len() != self.states.len() || self.inputs.is_empty() {
            return Err(ControlError::Backend {
                backend: "ocp",
                problem: format!(
                    "{} input stages and {} state stages (need the same, ≥ 1)",
                    self.inputs.len(),
                    self.states.len()
                ),
            });
        }
        Ok(())
    }

    /// Checks shapes and that every number is finite, bounds ordered, weights positive.
    pub fn check(&self) -> Result<(), ControlError> {
        let bad = |what: String| ControlError::Backend {
            backend: "ocp",
            problem: what,
        };
        self.check_shape()?;
        if !self.x0.iter().all(|v| v.is_finite()) {
            return Err(bad("x0 is not finite".into()));
        }
        for (k, s) in self.inputs.iter().enumerate() {
            let finite =
                s.a.iter()
                    .chain(s.b.iter())
                    .chain(s.c.iter())
                    .chain(s.r.iter());
            if !finite.chain(s.u_ref.iter()).all(|v| v.is_finite())
                || !(0..3).all(|i| s.u_lo[i].is_finite() && s.u_hi[i].is_finite())
            {
                return Err(bad(format!("input stage {k} has a non-finite value")));
            }
            if !(0..3).all(|i| s.u_lo[i] < s.u_hi[i]) {
                return Err(bad(format!("input stage {k}: u_lo ≥ u_hi")));
            }
        }
        for (k, s) in self.states.iter().enumerate() {
            if !s.q.iter().chain(s.x_ref.iter()).all(|v| v.is_finite()) {
                return Err(bad(format!("state stage {} has a non-finite value", k + 1)));
            }
            for h in &s.soft {
                let ok = h.n.iter().chain(h.nv.iter()).all(|v| v.is_finite())
                    && h.b.is_finite()
                    && h.weight.linear.is_finite()
                    && h.weight.linear >= 0.0
                    && h.weight.quadratic.is_finite()
                    && h.weight.quadratic > 0.0;
                if !ok {
                    return Err(bad(format!(
                        "state stage {}: a soft half-space has a bad value",
                        k + 1
                    )));
                }
            }
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Converged to the `Solved` tolerances ([`Tolerances::SOLVED`]).
    Solved,
    /// Stopped (iteration or time limit) at an iterate within the looser
    /// [`Tolerances::ALMOST`]: usable.
    AlmostSolved,
    /// Iteration or time limit reached far from the solution.
    MaxIterations,
    /// Primal or dual infeasible.
    Infeasible,
    /// Numerical failure.
    Failed,
}

impl QpStatus {
    /// True when the solution may be applied.
    pub fn is_usable(self) -> bool {
        matches!(self, Self::Solved | Self::AlmostSolved)
    }
}

impl From<QpStatus> for quadnav_core::SolveStatus {
    fn from(s: QpStatus) -> Self {
        match s {
            QpStatus::Solved => Self::Solved,
            QpStatus::AlmostSolved => Self::AlmostSolved,
            QpStatus::MaxIterations => Self::MaxIterations,
            QpStatus::Infeasible => Self::Infeasible,
            QpStatus::Failed => Self::Failed,
        }
    }
}

/// Scaled KKT residuals of an iterate (see [`kkt_residuals`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Residuals {
    /// Largest violation of the dynamics, input bounds and soft rows (incl. s ≥ 0), divided by
    /// max(1, largest bound / offset / state magnitude).
    pub primal: f64,
    /// Largest stationarity residual (inputs and slacks), divided by max(1, largest term in
    /// those equations), as Clarabel scales its dual residual.
    pub dual: f64,
    /// Mean complementarity (multiplier × constraint margin) over the inequality rows.
    pub gap: f64,
    /// Largest complementarity of any row (reported, not a termination criterion: it stalls
    /// on weakly active rows, multiplier and margin both near 0, where the optimum does not
    /// care; requiring it ≤ 1e-7 cost 18 fallbacks in 200 corridor episodes instead of 0).
    pub gap_max: f64,
}

/// Termination tolerances on [`Residuals`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Scaled primal residual.
    pub primal: f64,
    /// Scaled dual residual.
    pub dual: f64,
    /// Mean complementarity.
    pub gap: f64,
}

impl Tolerances {
    /// `Solved`: scaled residuals ≤ 1e-6, mean complementarity ≤ 1e-8.
    pub const SOLVED: Self = Self {
        primal: 1e-6,
        dual: 1e-6,
        gap: 1e-8,
    };
    /// `AlmostSolved`: scaled residuals ≤ 1e-3, mean complementarity ≤ 1e-5.
    pub const ALMOST: Self = Self {
        primal: 1e-3,
        dual: 1e-3,
        gap: 1e-5,
    };

    /// True when `r` meets every tolerance.
    pub fn met(&self, r: &Residuals) -> bool {
        r.primal <= self.primal && r.dual <= self.dual && r.gap <= self.gap
    }
}

/// A solution with its multipliers (all ≥ 0), in the layout of the problem.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OcpSolution {
    /// Inputs u_0..u_{N−1}.
    pub u: Vec<Vector3<f64>>,
    /// States x_1..x_N (index k − 1).
    pub x: Vec<Vector6<f64>>,
    /// Slacks of the soft rows, stage after stage in the problem's order.
    pub slack: Vec<f64>,
    /// Multipliers of u ≤ u_hi per input stage.
    pub lam_hi: Vec<Vector3<f64>>,
    /// Multipliers of u ≥ u_lo.
    pub lam_lo: Vec<Vector3<f64>>,
    /// Multipliers of nᵀp + s ≥ b, as `slack`.
    pub lam_soft: Vec<f64>,
    /// Multipliers of s ≥ 0, as `slack`.
    pub lam_slack: Vec<f64>,
    /// Outcome.
    pub status: Option<QpStatus>,
    /// Iterations (all attempts).
    pub iterations: u32,
    /// Residuals the solver measured at the returned iterate.
    pub residuals: Residuals,
}

impl OcpSolution {
    /// Sizes the vectors for `qp` (values unspecified).
    pub fn shape(&mut self, qp: &OcpQp) {
        let n = qp.horizon();
        let m = qp.soft_count();
        self.u.resize(n, Vector3::zeros());
        self.x.resize(n, Vector6::zeros());
        self.lam_hi.resize(n, Vector3::zeros());
        self.lam_lo.resize(n, Vector3::zeros());
        for v in [&mut self.slack, &mut self.lam_soft, &mut self.lam_slack] {
            v.resize(m, 0.0);
        }
    }
}

/// A solver of [`OcpQp`]s. Set it up once; `solve` as often as the data change.
pub trait OcpSolver: Send {
    /// Short name (`riccati`, `clarabel`, `osqp`).
    fn name(&self) -> &'static str;
    /// Solves `qp`. `guess`: inputs to start from (e.g. the previous plan shifted one stage);
    /// solvers that cannot warm start ignore it. Solver trouble is reported in the solution's
    /// status, not as an error; errors mean the data cannot be handed to the solver at all.
    fn solve(
        &mut self,
        qp: &OcpQp,
        guess: Option<&[Vector3<f64>]>,
    ) -> Result<&OcpSolution, ControlError>;
}

/// Costates π_1..π_N of `sol` (index k − 1): the multipliers of the dynamics that make the
/// states' stationarity hold exactly, π_k = Q_k(x_k − x̄_k) − Σ_j λ_kj [n_kj; m_kj] + A_kᵀ π_{k+1}.
pub fn costates(qp: &OcpQp, sol: &OcpSolution) -> Vec<Vector6<f64>> {
    let n = qp.horizon();
    let mut pi = vec![Vector6::zeros(); n];
    let mut start = vec![0usize; n + 1];
    for k in 0..n {
        start[k + 1] = start[k] + qp.states[k].soft.len();
    }
    let mut next = Vector6::zeros();
    for k in (0..n).rev() {
        let st = &qp.states[k];
        let mut g = st.q * (sol.x[k] - st.x_ref);
        for (j, h) in st.soft.iter().enumerate() {
            let l = sol.lam_soft[start[k] + j];
            for i in 0..3 {
                g[i] -= l * h.n[i];
                g[3 + i] -= l * h.nv[i];
            }
        }
        if k + 1 < n {
            g += qp.inputs[k + 1].a.transpose() * next;
        }
        pi[k] = g;
        next = g;
    }
    pi
}

/// The scaled KKT residuals of `sol` for `qp`, computed from the problem data alone (the
/// independent check of any solver): primal feasibility of every row, stationarity in u and s
/// with the dynamics' multipliers from [`costates`], and the mean and largest complementarity. Negative
/// multipliers count as a dual residual.
pub fn kkt_residuals(qp: &OcpQp, sol: &OcpSolution) -> Residuals {
    let n = qp.horizon();
    // f64::max skips NaN: a non-finite solution has infinite residuals, whatever its numbers.
    let finite = sol
        .u
        .iter()
        .flat_map(|v| v.iter())
        .chain(sol.x.iter().flat_map(|v| v.iter()))
        .chain(sol.lam_hi.iter().flat_map(|v| v.iter()))
        .chain(sol.lam_lo.iter().flat_map(|v| v.iter()))
        .chain(&sol.slack)
        .chain(&sol.lam_soft)
        .chain(&sol.lam_slack)
        .all(|v| v.is_finite());
    let shaped = sol.u.len() == n
        && sol.x.len() == n
        && sol.lam_hi.len() == n
        && sol.lam_lo.len() == n
        && sol.slack.len() == qp.soft_count()
        && sol.lam_soft.len() == qp.soft_count()
        && sol.lam_slack.len() == qp.soft_count();
    if !finite || !shaped {
        return Residuals {
            primal: f64::INFINITY,
            dual: f64::INFINITY,
            gap: f64::INFINITY,
            gap_max: f64::INFINITY,
        };
    }
    let pi = costates(qp, sol);
    let (mut rp, mut sp): (f64, f64) = (0.0, 1.0);
    let (mut rd, mut sd): (f64, f64) = (0.0, 1.0);
    let (mut gap, mut gap_sum, mut rows): (f64, f64, usize) = (0.0, 0.0, 0);
    let mut x = qp.x0;
    let mut j0 = 0;
    for k in 0..n {
        let is = &qp.inputs[k];
        let u = sol.u[k];
        let next = is.a * x + is.b * u + is.c;
        rp = rp.max((sol.x[k] - next).amax());
        sp = sp.max(next.amax());
        x = sol.x[k];
        for i in 0..3 {
            rp = rp.max(u[i] - is.u_hi[i]).max(is.u_lo[i] - u[i]);
            sp = sp.max(is.u_hi[i].abs()).max(is.u_lo[i].abs());
            let (lh, ll) = (sol.lam_hi[k][i], sol.lam_lo[k][i]);
            rd = rd.max(-lh).max(-ll);
            let (ch, cl) = (
                lh * (is.u_hi[i] - u[i]).max(0.0),
                ll * (u[i] - is.u_lo[i]).max(0.0),
            );
            gap = gap.max(ch).max(cl);
            gap_sum += ch + cl;
            rows += 2;
        }
        let ru = is.r * (u - is.u_ref);
        let bpi = is.b.transpose() * pi[k];
        let stat = ru + bpi + sol.lam_hi[k] - sol.lam_lo[k];
        rd = rd.max(stat.amax());
        sd = sd
            .max(ru.amax())
            .max(bpi.amax())
            .max(sol.lam_hi[k].amax())
            .max(sol.lam_lo[k].amax());
        for (j, h) in qp.states[k].soft.iter().enumerate() {
            let (s, la, lb) = (
                sol.slack[j0 + j],
                sol.lam_soft[j0 + j],
                sol.lam_slack[j0 + j],
            );
            let margin = h.value(&sol.x[k]) + s - h.b;
            rp = rp.max(-margin).max(-s);
            sp = sp.max(h.b.abs());
            rd = rd.max(-la).max(-lb);
            let total = 2.0 * h.weight.quadratic * s + h.weight.linear;
            rd = rd.max((total - la - lb).abs());
            sd = sd.max(total).max(la).max(lb);
            let (ca, cb) = (la * margin.max(0.0), lb * s.max(0.0));
            gap = gap.max(ca).max(cb);
            gap_sum += ca + cb;
            rows += 2;
        }
        j0 += qp.states[k].soft.len();
    }
    Residuals {
        primal: rp.max(0.0) / sp,
        dual: rd.max(0.0) / sd,
        gap: if rows == 0 {
            0.0
        } else {
            gap_sum / rows as f64
        },
        gap_max: gap,
    }
}

/// The input stage the MPC's model uses everywhere: `a`, `b`, no affine term, weight `r`, zero
/// input reference, bounds `lo`/`hi`.
pub fn input_stage(
    a: Matrix6<f64>,
    b: Matrix6x3<f64>,
    r: Matrix3<f64>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
) -> InputStage {
    InputStage {
        a,
        b,
        c: Vector6::zeros(),
        r,
        u_ref: Vector3::zeros(),
        u_lo: lo,
        u_hi: hi,
    }
}
