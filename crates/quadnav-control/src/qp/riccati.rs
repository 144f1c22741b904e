//! The `riccati` backend: a primal-dual interior-point solver for the MPC's QP that exploits its
//! stage structure (a Riccati recursion on 6 × 6 / 3 × 3 blocks per Newton step, as HPIPM does),
//! with the soft half-spaces' slacks eliminated stage by stage; Mehrotra predictor–corrector.
//! Cost per iteration grows linearly with the horizon and the number of half-spaces.
//!
//! Problem (stages k = 0..N−1 inputs, k = 1..N states, x₀ given):
//! ```text
//! min  Σ_{k=1}^{N−1} ½‖x_k − r_k‖²_Q + ½‖x_N − r_N‖²_P + Σ_{k=0}^{N−1} ½‖u_k‖²_R + Σ_{k,j} (ρ₁ s_kj + ρ₂ s_kj²)
//! s.t. x_{k+1} = A x_k + B u_k,   u_lo ≤ u_k ≤ u_hi,   n_kjᵀ p_k ≥ b_kj − s_kj,   s_kj ≥ 0
//! ```
//! Why by hand: no Rust crate solves stage-structured QPs; the general sparse solvers (clarabel,
//! OSQP) factor the whole KKT system and take several times longer on this problem (BENCHMARKS.md).
//! Agreement with clarabel is tested in `tests/riccati_agrees_with_clarabel.rs`.

use nalgebra::{Matrix3, Matrix3x6, Matrix6, Matrix6x3, Vector3, Vector6};

/// A soft half-space n·p ≥ b − s on the position of one stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftHalfSpace {
    /// Normal (unit or not), acting on the position p = x[0..3].
    pub n: Vector3<f64>,
    /// Offset, m.
    pub b: f64,
}

/// Problem data; allocate once with [`StagedQp::new`] and overwrite the values every step.
#[derive(Debug, Clone)]
pub struct StagedQp {
    /// Dynamics x⁺ = A x + B u.
    pub A: Matrix6<f64>,
    /// See `A`.
    pub B: Matrix6x3<f64>,
    /// Stage state weight.
    pub Q: Matrix6<f64>,
    /// Terminal state weight.
    pub P: Matrix6<f64>,
    /// Input weight (diagonal used).
    pub R: Matrix3<f64>,
    /// Input bounds.
    pub u_lo: Vector3<f64>,
    /// See `u_lo`.
    pub u_hi: Vector3<f64>,
    /// Linear and quadratic slack penalties.
    pub rho1: f64,
    /// See `rho1`.
    pub rho2: f64,
    /// Initial state.
    pub x0: Vector6<f64>,
    /// References r_1..r_N (index k−1).
    pub xref: Vec<Vector6<f64>>,
    /// Half-spaces of stages 1..N (index k−1).
    pub half_spaces: Vec<Vec<SoftHalfSpace>>,
}

impl StagedQp {
    /// Zero data for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            A: Matrix6::identity(),
            B: Matrix6x3::zeros(),
            Q: Matrix6::identity(),
            P: Matrix6::identity(),
            R: Matrix3::identity(),
            u_lo: Vector3::repeat(-1.0),
            u_hi: Vector3::repeat(1.0),
            rho1: 0.0,
            rho2: 1.0,
            x0: Vector6::zeros(),
            xref: vec![Vector6::zeros(); n],
            half_spaces: vec![Vec::new(); n],
        }
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.xref.len()
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpmStatus {
    /// Converged to the tolerances.
    Solved,
    /// Hit the iteration limit.
    MaxIterations,
    /// A non-finite value appeared (bad data).
    NumericalError,
}

/// Settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpmSettings {
    /// Iteration limit.
    pub max_iter: u32,
    /// Convergence: mean complementarity and the largest primal residual (inequality rows and
    /// dynamics) below `tol`, and the dual (stationarity) residual shrunk by √tol relative to the
    /// start (it contracts by (1 − α) with every step of length α, which the solver tracks).
    pub tol: f64,
    /// Warm start: keep the given inputs (e.g. the previous plan shifted) and start every
    /// multiplier at μ₀ / w, i.e. centred at complementarity μ₀. `None`: cold start.
    pub warm_start_mu: Option<f64>,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            max_iter: 50,
            tol: 1e-8,
            warm_start_mu: None,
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
/// Warm start: inputs and slacks start at least this far inside their bounds (fraction / m).
const WARM_MARGIN: f64 = 1e-3;

/// One soft half-space row pair: A (b − nᵀp − s ≤ 0) and B (−s ≤ 0), with its slack s.
#[derive(Debug, Clone, Copy, Default)]
struct SoftRow {
    n: Vector3<f64>,
    b: f64,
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

/// The box rows of one input stage: hi (u − hi ≤ 0) and lo (lo − u ≤ 0).
#[derive(Debug, Clone, Copy)]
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

impl Default for BoxRows {
    fn default() -> Self {
        let z = Vector3::zeros();
        Self {
            whi: z,
            lhi: z,
            wlo: z,
            llo: z,
            dwhi: z,
            dlhi: z,
            dwlo: z,
            dllo: z,
            rphi: z,
            rplo: z,
            rchi: z,
            rclo: z,
        }
    }
}

/// Per-stage factorisation and right-hand-side storage.
#[derive(Debug, Clone, Copy)]
struct Stage {
    K: Matrix3x6<f64>,
    Hux: Matrix3x6<f64>,
    Huu_inv: Matrix3<f64>,
    kff: Vector3<f64>,
    ru: Vector3<f64>,
    du: Vector3<f64>,
}

impl Default for Stage {
    fn default() -> Self {
        Self {
            K: Matrix3x6::zeros(),
            Hux: Matrix3x6::zeros(),
            Huu_inv: Matrix3::zeros(),
            kff: Vector3::zeros(),
            ru: Vector3::zeros(),
            du: Vector3::zeros(),
        }
    }
}

/// Iterates and factorisation storage, reused between solves (no allocation once sized).
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// Inputs u_0..u_{N−1}; on entry, the initial guess.
    pub u: Vec<Vector3<f64>>,
    /// States x_1..x_N (index k−1).
    pub x: Vec<Vector6<f64>>,
    boxes: Vec<BoxRows>,
    soft: Vec<SoftRow>,
    /// Soft rows of state stage k are `soft[soft_start[k]..soft_start[k + 1]]`.
    soft_start: Vec<usize>,
    stages: Vec<Stage>,
    dx: Vec<Vector6<f64>>,
    /// P_k (index k = 0..N) and the reduced state Hessians / gradients (index k = 1..N).
    Pk: Vec<Matrix6<f64>>,
    Qt: Vec<Matrix6<f64>>,
    qx: Vec<Vector6<f64>>,
    /// Iterations of the last solve.
    pub iterations: u32,
}

impl Workspace {
    /// Slack of soft half-space `j` of state stage `k` (1-based stage index k+1), m.
    pub fn slack(&self, k: usize, j: usize) -> f64 {
        self.soft[self.soft_start[k] + j].s
    }

    fn shape(&mut self, qp: &StagedQp) {
        let n = qp.horizon();
        if self.u.len() != n {
            self.u.clear();
            self.u.resize(n, Vector3::zeros());
        }
        self.x.resize(n, Vector6::zeros());
        self.dx.resize(n, Vector6::zeros());
        self.boxes.resize(n, BoxRows::default());
        self.stages.resize(n, Stage::default());
        self.Pk.resize(n + 1, Matrix6::zeros());
        self.Qt.resize(n + 1, Matrix6::zeros());
        self.qx.resize(n + 1, Vector6::zeros());
        self.soft.clear();
        self.soft_start.clear();
        for hs in &qp.half_spaces {
            self.soft_start.push(self.soft.len());
            self.soft.extend(hs.iter().map(|h| SoftRow {
                n: h.n,
                b: h.b,
                ..SoftRow::default()
            }));
        }
        self.soft_start.push(self.soft.len());
    }
}

/// x⁺ = A x with A = [[I, a I], [0, I]] when `a` is given (the MPC's double integrator), else general.
#[inline]
fn a_mul(qp: &StagedQp, a: Option<f64>, x: &Vector6<f64>) -> Vector6<f64> {
    match a {
        Some(a) => Vector6::new(
            x[0] + a * x[3],
            x[1] + a * x[4],
            x[2] + a * x[5],
            x[3],
            x[4],
            x[5],
        ),
        None => qp.A * x,
    }
}

/// Aᵀ y, structured as in [`a_mul`].
#[inline]
fn at_mul(qp: &StagedQp, a: Option<f64>, y: &Vector6<f64>) -> Vector6<f64> {
    match a {
        Some(a) => Vector6::new(
            y[0],
            y[1],
            y[2],
            a * y[0] + y[3],
            a * y[1] + y[4],
            a * y[2] + y[5],
        ),
        None => qp.A.transpose() * y,
    }
}

/// Aᵀ P A for symmetric P, structured as in [`a_mul`].
#[inline]
fn at_p_a(qp: &StagedQp, a: Option<f64>, p: &Matrix6<f64>) -> Matrix6<f64> {
    let Some(a) = a else {
        return qp.A.transpose() * p * qp.A;
    };
    let p11 = p.fixed_view::<3, 3>(0, 0).into_owned();
    let p12 = p.fixed_view::<3, 3>(0, 3).into_owned();
    let p22 = p.fixed_view::<3, 3>(3, 3).into_owned();
    let m12 = p11 * a + p12;
    let m22 = p11 * (a * a) + (p12 + p12.transpose()) * a + p22;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&p11);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&m12);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&m12.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&m22);
    out
}

/// The non-zero entries of B (row, column, value): the MPC's B has three.
#[derive(Debug, Clone, Copy)]
struct SparseB {
    nz: [(usize, usize, f64); 18],
    len: usize,
}

impl SparseB {
    fn new(B: &Matrix6x3<f64>) -> Self {
        let mut nz = [(0, 0, 0.0); 18];
        let mut len = 0;
        for c in 0..3 {
            for r in 0..6 {
                if B[(r, c)] != 0.0 {
                    nz[len] = (r, c, B[(r, c)]);
                    len += 1;
                }
            }
        }
        Self { nz, len }
    }
    fn entries(&self) -> &[(usize, usize, f64)] {
        &self.nz[..self.len]
    }
    /// B u.
    #[inline]
    fn mul(&self, u: &Vector3<f64>) -> Vector6<f64> {
        let mut y = Vector6::zeros();
        for &(r, c, v) in self.entries() {
            y[r] += v * u[c];
        }
        y
    }
    /// Bᵀ y.
    #[inline]
    fn tr_mul(&self, y: &Vector6<f64>) -> Vector3<f64> {
        let mut u = Vector3::zeros();
        for &(r, c, v) in self.entries() {
            u[c] += v * y[r];
        }
        u
    }
    /// P B for a 6 × 6 P.
    #[inline]
    fn left_mul(&self, P: &Matrix6<f64>) -> Matrix6x3<f64> {
        let mut out = Matrix6x3::zeros();
        for &(r, c, v) in self.entries() {
            for i in 0..6 {
                out[(i, c)] += P[(i, r)] * v;
            }
        }
        out
    }
    /// Bᵀ M for a 6 × 3 M.
    #[inline]
    fn tr_left(&self, M: &Matrix6x3<f64>) -> Matrix3<f64> {
        let mut out = Matrix3::zeros();
        for &(r, c, v) in self.entries() {
            for j in 0..3 {
                out[(c, j)] += v * M[(r, j)];
            }
        }
        out
    }
}

/// `Some(a)` when A = [[I, a I], [0, I]] exactly.
fn double_integrator(A: &Matrix6<f64>) -> Option<f64> {
    let a = A[(0, 3)];
    let mut expect = Matrix6::identity();
    for i in 0..3 {
        expect[(i, i + 3)] = a;
    }
    (*A == expect).then_some(a)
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

/// Solves `qp`; `ws.u` on entry is the initial guess of the inputs (e.g. the previous plan
/// shifted). Returns the status; the solution is in `ws.u`, `ws.x` and [`Workspace::slack`].
pub fn solve(qp: &StagedQp, ws: &mut Workspace, settings: &IpmSettings) -> IpmStatus {
    let n = qp.horizon();
    let a = double_integrator(&qp.A);
    let bs = SparseB::new(&qp.B);
    ws.shape(qp);
    // Initial point: inputs strictly inside their bounds, states by rollout (dynamics exact),
    // slacks and multipliers positive. Cold: 10% inside the bounds, unit multipliers. Warm: the
    // given inputs barely inside, multipliers centred at μ₀.
    let (margin, mu0) = match settings.warm_start_mu {
        Some(mu0) => (WARM_MARGIN, mu0),
        None => (COLD_MARGIN, 0.0),
    };
    let lam3 = |w: Vector3<f64>| w.map(|w| if mu0 > 0.0 { mu0 / w } else { 1.0 });
    let mut x = qp.x0;
    for k in 0..n {
        for i in 0..3 {
            let (lo, hi) = (qp.u_lo[i], qp.u_hi[i]);
            let m = margin * (hi - lo);
            ws.u[k][i] = ws.u[k][i].clamp(lo + m, hi - m);
        }
        x = a_mul(qp, a, &x) + bs.mul(&ws.u[k]);
        ws.x[k] = x;
        let bx = &mut ws.boxes[k];
        bx.whi = qp.u_hi - ws.u[k];
        bx.wlo = ws.u[k] - qp.u_lo;
        bx.lhi = lam3(bx.whi);
        bx.llo = lam3(bx.wlo);
        let p = x.fixed_rows::<3>(0).into_owned();
        for r in &mut ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let viol = r.b - r.n.dot(&p);
            if mu0 > 0.0 {
                // Warm: centred at μ₀ with the slack's own stationarity 2ρ₂s + ρ₁ = λ_A + λ_B
                // holding. A satisfied half-space (viol ≤ 0) has s ≈ 0 and λ_B ≈ ρ₁, a violated
                // one s ≈ viol and λ_A ≈ 2ρ₂s + ρ₁; the tight row's w is μ₀ / λ.
                let total = |s: f64| (2.0 * qp.rho2 * s + qp.rho1).max(mu0);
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
                r.s = viol.max(0.0) + 1.0;
                r.wa = r.s - viol;
                r.wb = r.s;
                r.la = 1.0;
                r.lb = 1.0;
            }
        }
    }
    let m_rows = (6 * n + 2 * ws.soft.len()) as f64;
    let fraction = if mu0 > 0.0 {
        STEP_FRACTION_WARM
    } else {
        STEP_FRACTION_COLD
    };
    let mut dual_scale = 1.0;
    let mut status = IpmStatus::MaxIterations;
    ws.iterations = 0;
    for it in 0..settings.max_iter {
        let mu = complementarity(ws, 0.0) / m_rows;
        let rp = primal_residual_inf(qp, ws);
        if !mu.is_finite() || !rp.is_finite() {
            status = IpmStatus::NumericalError;
            break;
        }
        if mu < settings.tol && rp < settings.tol && dual_scale < settings.tol.sqrt() {
            status = IpmStatus::Solved;
            break;
        }
        ws.iterations = it + 1;
        if !factor(qp, a, &bs, ws) {
            status = IpmStatus::NumericalError;
            break;
        }
        // Predictor (affine scaling), then Mehrotra's corrector with the same factorisation.
        direction(qp, a, &bs, ws, 0.0, false);
        let a_aff = step_length(ws, 1.0);
        let mu_aff = complementarity(ws, a_aff) / m_rows;
        let sigma = (mu_aff / mu).powi(3).clamp(0.0, 1.0);
        direction(qp, a, &bs, ws, sigma * mu, true);
        let alpha = (fraction * step_length(ws, 1.0 / fraction)).min(1.0);
        take_step(qp, a, &bs, ws, alpha);
        dual_scale *= 1.0 - alpha;
    }
    status
}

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
fn box_residuals(qp: &StagedQp, u: &Vector3<f64>, b: &BoxRows) -> (Vector3<f64>, Vector3<f64>) {
    (u + b.whi - qp.u_hi, qp.u_lo - u + b.wlo)
}

/// Row residuals of a soft row pair at position p: (A, B).
#[inline]
fn soft_residuals(r: &SoftRow, p: &Vector3<f64>) -> (f64, f64) {
    (r.b - r.n.dot(p) - r.s + r.wa, -r.s + r.wb)
}

/// Largest residual of the inequality rows (the dynamics hold exactly by construction).
fn primal_residual_inf(qp: &StagedQp, ws: &Workspace) -> f64 {
    let mut m: f64 = 0.0;
    for k in 0..qp.horizon() {
        let (h, l) = box_residuals(qp, &ws.u[k], &ws.boxes[k]);
        m = m.max(h.amax()).max(l.amax());
        let p = ws.x[k].fixed_rows::<3>(0).into_owned();
        for r in &ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let (ra, rb) = soft_residuals(r, &p);
            m = m.max(ra.abs()).max(rb.abs());
        }
    }
    m
}

/// Riccati factorisation of the reduced KKT system at the current iterate.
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

/// Returns false when a stage's input Hessian is not positive definite.
fn factor(qp: &StagedQp, a: Option<f64>, bs: &SparseB, ws: &mut Workspace) -> bool {
    let n = qp.horizon();
    let rdiag = qp.R.diagonal();
    for k in 0..n {
        // State stage k+1: Q (or P) plus the eliminated soft rows.
        let mut Qt = if k + 1 == n { qp.P } else { qp.Q };
        for r in &ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let da = r.la / r.wa;
            let hs = 2.0 * qp.rho2 + da + r.lb / r.wb;
            // d_A·(1 − d_A/h_s), written without the cancellation when d_A ≫ 2ρ₂ + d_B.
            let coef = da * (2.0 * qp.rho2 + r.lb / r.wb) / hs;
            let nn = r.n * r.n.transpose() * coef;
            let mut blk = Qt.fixed_view_mut::<3, 3>(0, 0);
            blk += nn;
        }
        ws.Qt[k + 1] = Qt;
    }
    ws.Pk[n] = ws.Qt[n];
    for k in (0..n).rev() {
        let b = &ws.boxes[k];
        let rt = rdiag + b.lhi.component_div(&b.whi) + b.llo.component_div(&b.wlo);
        let P1 = ws.Pk[k + 1];
        let PB = bs.left_mul(&P1);
        let mut Huu = bs.tr_left(&PB);
        for i in 0..3 {
            Huu[(i, i)] += rt[i];
        }
        let PBt = PB.transpose();
        let Hux = match a {
            Some(a) => {
                let x1 = PBt.fixed_view::<3, 3>(0, 0).into_owned();
                let x2 = PBt.fixed_view::<3, 3>(0, 3).into_owned();
                let mut h = Matrix3x6::zeros();
                h.fixed_view_mut::<3, 3>(0, 0).copy_from(&x1);
                h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(x1 * a + x2));
                h
            }
            None => PBt * qp.A,
        };
        // Huu is symmetric positive definite (R > 0 plus a PSD term): Cholesky; a failure means
        // non-finite or inconsistent data.
        let Some(inv) = spd_inverse(Huu) else {
            return false;
        };
        let st = &mut ws.stages[k];
        st.Hux = Hux;
        st.Huu_inv = inv;
        st.K = -(inv * Hux);
        if k > 0 {
            let mut Pk = ws.Qt[k] + at_p_a(qp, a, &P1) + Hux.transpose() * st.K;
            if Pk.diagonal().min() < 0.0 {
                // Under a strong barrier the subtraction above can cancel catastrophically and
                // lose definiteness; the Joseph form, a sum of PSD terms, cannot.
                let acl = qp.A + qp.B * st.K;
                let rk = Matrix3::from_diagonal(&rt);
                Pk = ws.Qt[k] + acl.transpose() * P1 * acl + st.K.transpose() * rk * st.K;
            }
            ws.Pk[k] = (Pk + Pk.transpose()) * 0.5;
        }
    }
    true
}

/// Computes the Newton direction for the target complementarity `target` (σμ); with
/// `corrector`, adds the second-order term Δw∘Δλ of the affine direction stored in the `d*` fields.
fn direction(
    qp: &StagedQp,
    a: Option<f64>,
    bs: &SparseB,
    ws: &mut Workspace,
    target: f64,
    corrector: bool,
) {
    let n = qp.horizon();
    let tv = Vector3::repeat(target);
    let q_diag = (Matrix6::from_diagonal(&qp.Q.diagonal()) == qp.Q).then(|| qp.Q.diagonal());
    // Reduced gradients: r̃_d = r_d + Gᵀ(D r_p − r_c / w), slacks eliminated.
    for k in 0..n {
        let u = ws.u[k];
        let b = &mut ws.boxes[k];
        let (rp_hi, rp_lo) = box_residuals(qp, &u, b);
        let mut rc_hi = b.whi.component_mul(&b.lhi) - tv;
        let mut rc_lo = b.wlo.component_mul(&b.llo) - tv;
        if corrector {
            rc_hi += b.dwhi.component_mul(&b.dlhi);
            rc_lo += b.dwlo.component_mul(&b.dllo);
        }
        (b.rphi, b.rplo, b.rchi, b.rclo) = (rp_hi, rp_lo, rc_hi, rc_lo);
        let t_hi = (b.lhi.component_mul(&rp_hi) - rc_hi).component_div(&b.whi);
        let t_lo = (b.llo.component_mul(&rp_lo) - rc_lo).component_div(&b.wlo);
        ws.stages[k].ru = qp.R * u + b.lhi - b.llo + t_hi - t_lo;
        let e = ws.x[k] - qp.xref[k];
        let mut g = match (k + 1 == n, q_diag) {
            (false, Some(d)) => d.component_mul(&e),
            (false, None) => qp.Q * e,
            (true, _) => qp.P * e,
        };
        let p = ws.x[k].fixed_rows::<3>(0).into_owned();
        let mut gp = Vector3::zeros();
        for r in &mut ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let (rp_a, rp_b) = soft_residuals(r, &p);
            let mut rc_a = r.wa * r.la - target;
            let mut rc_b = r.wb * r.lb - target;
            if corrector {
                rc_a += r.dwa * r.dla;
                rc_b += r.dwb * r.dlb;
            }
            let da = r.la / r.wa;
            let t_a = (r.la * rp_a - rc_a) / r.wa;
            let t_b = (r.lb * rp_b - rc_b) / r.wb;
            let rd_s = 2.0 * qp.rho2 * r.s + qp.rho1 - r.la - r.lb;
            r.rts = rd_s - t_a - t_b;
            let hs = 2.0 * qp.rho2 + da + r.lb / r.wb;
            (r.rpa, r.rpb, r.rca, r.rcb, r.da, r.hs) = (rp_a, rp_b, rc_a, rc_b, da, hs);
            gp -= r.n * (r.la + t_a + (da / hs) * r.rts);
        }
        let mut top = g.fixed_rows_mut::<3>(0);
        top += gp;
        ws.qx[k + 1] = g;
    }
    // Backward pass for the affine terms.
    let mut p = ws.qx[n];
    for k in (0..n).rev() {
        // The states are always the exact rollout of the inputs (see `take_step`), so the
        // dynamics residual is zero and Δx_{k+1} = A Δx_k + B Δu_k.
        let pc = p;
        let st = &mut ws.stages[k];
        let hu = st.ru + bs.tr_mul(&pc);
        st.kff = -(st.Huu_inv * hu);
        if k > 0 {
            p = ws.qx[k] + at_mul(qp, a, &pc) + st.Hux.transpose() * st.kff;
        }
    }
    // Forward pass, then slacks, w and λ: Δw = −r_p − GΔz, Δλ = (−r_c − λ∘Δw) / w.
    let mut dx = Vector6::zeros();
    for k in 0..n {
        let st = &mut ws.stages[k];
        let du = st.K * dx + st.kff;
        st.du = du;
        dx = a_mul(qp, a, &dx) + bs.mul(&du);
        ws.dx[k] = dx;
        let b = &mut ws.boxes[k];
        let dw_hi = -b.rphi - du;
        let dw_lo = -b.rplo + du;
        b.dlhi = (-b.rchi - b.lhi.component_mul(&dw_hi)).component_div(&b.whi);
        b.dllo = (-b.rclo - b.llo.component_mul(&dw_lo)).component_div(&b.wlo);
        b.dwhi = dw_hi;
        b.dwlo = dw_lo;
        let dp = dx.fixed_rows::<3>(0).into_owned();
        for r in &mut ws.soft[ws.soft_start[k]..ws.soft_start[k + 1]] {
            let ndp = r.n.dot(&dp);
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
fn take_step(qp: &StagedQp, am: Option<f64>, bs: &SparseB, ws: &mut Workspace, a: f64) {
    let mut x = qp.x0;
    for k in 0..ws.u.len() {
        ws.u[k] += ws.stages[k].du * a;
        x = a_mul(qp, am, &x) + bs.mul(&ws.u[k]);
        ws.x[k] = x;
        let b = &mut ws.boxes[k];
        b.whi += b.dwhi * a;
        b.lhi += b.dlhi * a;
        b.wlo += b.dwlo * a;
        b.llo += b.dllo * a;
    }
    for r in &mut ws.soft {
        r.s += r.ds * a;
        r.wa += r.dwa * a;
        r.la += r.dla * a;
        r.wb += r.dwb * a;
        r.lb += r.dlb * a;
    }
}
