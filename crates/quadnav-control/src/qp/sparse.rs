//! The one adapter from the stage-structured [`OcpQp`] to a general sparse [`QpBackend`]
//! (clarabel, OSQP). Variables z = [x_1 … x_N, u_0 … u_{N−1}, s], with each state stage given
//! `capacity` slack slots (unused slots: a zero normal and an inactive bound, so that the
//! sparsity pattern does not change when the number of soft rows does):
//!
//! - P = blkdiag(Q_1 … Q_N, R_0 … R_{N−1}, 2ρ₂ per slot), q = (−Q_k x̄_k, −R_k ū_k, ρ₁);
//! - rows: dynamics x_{k+1} − A_k x_k − B_k u_k = c_k (+ A_0 x_0 at k = 0), input boxes,
//!   soft rows nᵀp_k + mᵀv_k + s ≥ b and s ≥ 0 (all six state columns in the pattern, so that
//!   a row gaining a velocity part keeps it).
//!
//! The problem is assembled every solve in a fixed order; while its pattern (the non-zeros of
//! A_k, B_k, Q_k, R_k and the capacity) stays the same, only values are handed to the backend,
//! which keeps its set-up; a new pattern (a new capacity, a changed model) sets the backend up
//! again. The backend is warm-started with the guess rolled out and its previous duals shifted
//! one stage. Multipliers are read back in the problem's convention, and the residuals of the
//! returned solution are measured with [`ocp::kkt_residuals`].

// Stage loops index several per-stage arrays at once: k is the stage, clearer than zips.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Vector3, Vector6};

use super::ocp::{self, OcpQp, OcpSolution, OcpSolver, QpStatus};
use super::{make_backend, Csc, QpBackend, QpProblem, QpSettings, RowKind};
use crate::error::ControlError;
use crate::qp::Backend;

/// Lower bound written into unused soft rows: s ≥ −1 m never binds (s ≥ 0 anyway).
const INACTIVE_BOUND: f64 = -1.0;
/// Quadratic price of an unused slot's slack (its optimum is s = 0 whatever the price).
const UNUSED_SLACK_PRICE: f64 = 1.0;

/// The problem in triplet form, in the fixed assembly order.
#[derive(Debug, Clone, Default)]
struct Assembly {
    p: Vec<(usize, usize, f64)>,
    a: Vec<(usize, usize, f64)>,
    q: Vec<f64>,
    l: Vec<f64>,
    u: Vec<f64>,
    kinds: Vec<RowKind>,
}

/// Index arithmetic of the sparse form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    n: usize,
    cap: usize,
}

impl Layout {
    fn x(&self, k: usize) -> usize {
        6 * (k - 1)
    }
    fn u(&self, k: usize) -> usize {
        6 * self.n + 3 * k
    }
    fn s(&self, k: usize, i: usize) -> usize {
        9 * self.n + (k - 1) * self.cap + i
    }
    fn vars(&self) -> usize {
        9 * self.n + self.cap * self.n
    }
    fn row_dyn(&self, k: usize) -> usize {
        6 * k
    }
    fn row_u(&self, k: usize) -> usize {
        6 * self.n + 3 * k
    }
    fn row_a(&self, k: usize, i: usize) -> usize {
        9 * self.n + (k - 1) * self.cap + i
    }
    fn row_b(&self, k: usize, i: usize) -> usize {
        9 * self.n + self.cap * self.n + (k - 1) * self.cap + i
    }
    fn rows(&self) -> usize {
        9 * self.n + 2 * self.cap * self.n
    }
}

/// Writes `qp` in sparse form into `out`. With `setup`, unused slots get a placeholder unit
/// normal instead of a zero one (so that the backends' equilibration sees the rows' real scale).
fn assemble(qp: &OcpQp, lay: Layout, setup: bool, out: &mut Assembly) {
    let n = lay.n;
    out.p.clear();
    out.a.clear();
    out.q.clear();
    out.q.resize(lay.vars(), 0.0);
    out.l.clear();
    out.l.resize(lay.rows(), 0.0);
    out.u.clear();
    out.u.resize(lay.rows(), 0.0);
    out.kinds.clear();
    out.kinds.resize(lay.rows(), RowKind::Equality);
    for k in 1..=n {
        let st = &qp.states[k - 1];
        let c = lay.x(k);
        for r in 0..6 {
            for cc in r..6 {
                if st.q[(r, cc)] != 0.0 {
                    out.p.push((c + r, c + cc, st.q[(r, cc)]));
                }
            }
        }
        let g = -(st.q * st.x_ref);
        out.q[c..c + 6].copy_from_slice(g.as_slice());
    }
    for k in 0..n {
        let is = &qp.inputs[k];
        let c = lay.u(k);
        for r in 0..3 {
            for cc in r..3 {
                if is.r[(r, cc)] != 0.0 {
                    out.p.push((c + r, c + cc, is.r[(r, cc)]));
                }
            }
        }
        let g = -(is.r * is.u_ref);
        out.q[c..c + 3].copy_from_slice(g.as_slice());
    }
    for k in 1..=n {
        let soft = &qp.states[k - 1].soft;
        for i in 0..lay.cap {
            let (rho1, rho2) = match soft.get(i) {
                Some(h) => (h.weight.linear, h.weight.quadratic),
                None => (0.0, UNUSED_SLACK_PRICE),
            };
            out.p.push((lay.s(k, i), lay.s(k, i), 2.0 * rho2));
            out.q[lay.s(k, i)] = rho1;
        }
    }
    for k in 0..n {
        let is = &qp.inputs[k];
        let r0 = lay.row_dyn(k);
        let mut rhs = is.c;
        if k == 0 {
            rhs += is.a * qp.x0;
        }
        for j in 0..6 {
            out.a.push((r0 + j, lay.x(k + 1) + j, 1.0));
            if k > 0 {
                for c in 0..6 {
                    if is.a[(j, c)] != 0.0 {
                        out.a.push((r0 + j, lay.x(k) + c, -is.a[(j, c)]));
                    }
                }
            }
            for c in 0..3 {
                if is.b[(j, c)] != 0.0 {
                    out.a.push((r0 + j, lay.u(k) + c, -is.b[(j, c)]));
                }
            }
            out.l[r0 + j] = rhs[j];
            out.u[r0 + j] = rhs[j];
        }
        let ru = lay.row_u(k);
        for j in 0..3 {
            out.a.push((ru + j, lay.u(k) + j, 1.0));
            out.l[ru + j] = is.u_lo[j];
            out.u[ru + j] = is.u_hi[j];
            out.kinds[ru + j] = RowKind::Box;
        }
    }
    let unit = 1.0 / 3f64.sqrt();
    for k in 1..=n {
        let soft = &qp.states[k - 1].soft;
        for i in 0..lay.cap {
            let ra = lay.row_a(k, i);
            let (normal, nv, b) = match soft.get(i) {
                Some(h) => (h.n, h.nv, h.b),
                None if setup => (Vector3::repeat(unit), Vector3::zeros(), INACTIVE_BOUND),
                None => (Vector3::zeros(), Vector3::zeros(), INACTIVE_BOUND),
            };
            for j in 0..3 {
                out.a.push((ra, lay.x(k) + j, normal[j]));
            }
            for j in 0..3 {
                out.a.push((ra, lay.x(k) + 3 + j, nv[j]));
            }
            out.a.push((ra, lay.s(k, i), 1.0));
            out.l[ra] = b;
            out.u[ra] = f64::INFINITY;
            out.kinds[ra] = RowKind::Lower;
            let rb = lay.row_b(k, i);
            out.a.push((rb, lay.s(k, i), 1.0));
            out.l[rb] = 0.0;
            out.u[rb] = f64::INFINITY;
            out.kinds[rb] = RowKind::Lower;
        }
    }
}

/// True when two triplet lists have the same positions in the same order.
fn same_pattern(a: &[(usize, usize, f64)], b: &[(usize, usize, f64)]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.0 == y.0 && x.1 == y.1)
}

/// A backend set up for one pattern.
struct Setup {
    backend: Box<dyn QpBackend>,
    lay: Layout,
    /// The set-up assembly (its pattern) and each triplet's index into the CSC values.
    pattern: Assembly,
    p_pos: Vec<usize>,
    a_pos: Vec<usize>,
    p_vals: Vec<f64>,
    a_vals: Vec<f64>,
}

/// [`OcpSolver`] over a sparse backend.
pub struct SparseOcp {
    backend: Backend,
    settings: QpSettings,
    setup: Option<Setup>,
    asm: Assembly,
    warm_x: Vec<f64>,
    warm_y: Vec<f64>,
    /// Duals of the last usable solve (OSQP's convention), for the next warm start.
    last_y: Vec<f64>,
    sol: OcpSolution,
}

impl SparseOcp {
    /// The adapter for `backend` (set up at the first solve).
    pub fn new(backend: Backend, settings: QpSettings) -> Self {
        Self {
            backend,
            settings,
            setup: None,
            asm: Assembly::default(),
            warm_x: Vec::new(),
            warm_y: Vec::new(),
            last_y: Vec::new(),
            sol: OcpSolution::default(),
        }
    }

    fn set_up(&mut self, qp: &OcpQp, lay: Layout) -> Result<(), ControlError> {
        let mut pattern = Assembly::default();
        assemble(qp, lay, true, &mut pattern);
        let (p, p_pos) = Csc::from_triplets(lay.vars(), lay.vars(), &pattern.p);
        let (a, a_pos) = Csc::from_triplets(lay.rows(), lay.vars(), &pattern.a);
        let (p_vals, a_vals) = (p.nzval.clone(), a.nzval.clone());
        let problem = QpProblem {
            p,
            q: pattern.q.clone(),
            a,
            l: pattern.l.clone(),
            u: pattern.u.clone(),
            kinds: pattern.kinds.clone(),
        };
        let backend = make_backend(self.backend, &problem, &self.settings)?;
        self.setup = Some(Setup {
            backend,
            lay,
            pattern,
            p_pos,
            a_pos,
            p_vals,
            a_vals,
        });
        self.last_y.clear();
        self.last_y.resize(lay.rows(), 0.0);
        Ok(())
    }

    /// Warm start: the guess's inputs, its rolled-out states and the slacks that make each soft
    /// row hold; the previous duals shifted one stage (the last stage repeats).
    fn warm_start(&mut self, qp: &OcpQp, lay: Layout, guess: &[Vector3<f64>]) {
        let n = lay.n;
        self.warm_x.clear();
        self.warm_x.resize(lay.vars(), 0.0);
        let mut x = qp.x0;
        for k in 0..n {
            let is = &qp.inputs[k];
            x = is.a * x + is.b * guess[k] + is.c;
            self.warm_x[lay.x(k + 1)..lay.x(k + 1) + 6].copy_from_slice(x.as_slice());
            self.warm_x[lay.u(k)..lay.u(k) + 3].copy_from_slice(guess[k].as_slice());
            for (i, h) in qp.states[k].soft.iter().enumerate() {
                self.warm_x[lay.s(k + 1, i)] = (h.b - h.value(&x)).max(0.0);
            }
        }
        self.warm_y.clear();
        self.warm_y.resize(lay.rows(), 0.0);
        for k in 0..n {
            let src = (k + 1).min(n - 1);
            for j in 0..6 {
                self.warm_y[lay.row_dyn(k) + j] = self.last_y[lay.row_dyn(src) + j];
            }
            for j in 0..3 {
                self.warm_y[lay.row_u(k) + j] = self.last_y[lay.row_u(src) + j];
            }
            for i in 0..lay.cap {
                self.warm_y[lay.row_a(k + 1, i)] = self.last_y[lay.row_a(src + 1, i)];
                self.warm_y[lay.row_b(k + 1, i)] = self.last_y[lay.row_b(src + 1, i)];
            }
        }
    }

    /// Reads the backend's solution back into the problem's layout.
    fn read_solution(&mut self, qp: &OcpQp, lay: Layout, x: &[f64], y: &[f64]) {
        let sol = &mut self.sol;
        sol.shape(qp);
        let mut j0 = 0;
        for k in 0..lay.n {
            sol.x[k] = Vector6::from_column_slice(&x[lay.x(k + 1)..lay.x(k + 1) + 6]);
            sol.u[k] = Vector3::from_column_slice(&x[lay.u(k)..lay.u(k) + 3]);
            for j in 0..3 {
                let v = y[lay.row_u(k) + j];
                sol.lam_hi[k][j] = v.max(0.0);
                sol.lam_lo[k][j] = (-v).max(0.0);
            }
            for i in 0..qp.states[k].soft.len() {
                sol.slack[j0 + i] = x[lay.s(k + 1, i)];
                sol.lam_soft[j0 + i] = -y[lay.row_a(k + 1, i)];
                sol.lam_slack[j0 + i] = -y[lay.row_b(k + 1, i)];
            }
            j0 += qp.states[k].soft.len();
        }
    }
}

impl OcpSolver for SparseOcp {
    fn name(&self) -> &'static str {
        self.backend.as_str()
    }

    fn solve(
        &mut self,
        qp: &OcpQp,
        guess: Option<&[Vector3<f64>]>,
    ) -> Result<&OcpSolution, ControlError> {
        qp.check()?;
        let n = qp.horizon();
        let need = qp.states.iter().map(|s| s.soft.len()).max().unwrap_or(0);
        let lay = match &self.setup {
            Some(s) if s.lay.n == n && s.lay.cap >= need => s.lay,
            _ => Layout { n, cap: need },
        };
        assemble(qp, lay, false, &mut self.asm);
        let fits = self.setup.as_ref().is_some_and(|s| {
            s.lay == lay
                && same_pattern(&s.pattern.p, &self.asm.p)
                && same_pattern(&s.pattern.a, &self.asm.a)
        });
        if !fits {
            self.set_up(qp, lay)?;
        }
        let guess = guess.filter(|g| g.len() == n);
        if let Some(g) = guess {
            self.warm_start(qp, lay, g);
        }
        let Some(setup) = self.setup.as_mut() else {
            return Err(ControlError::Backend {
                backend: self.backend.as_str(),
                problem: "not set up".into(),
            });
        };
        // P changes only when a slot's slack price does (a slot passing from an obstacle to a
        // bound row or to unused): then only is it handed over, which costs the backend a new
        // scaling of the problem.
        let mut p_changed = !fits;
        for (t, &pos) in self.asm.p.iter().zip(&setup.p_pos) {
            p_changed |= setup.p_vals[pos] != t.2;
            setup.p_vals[pos] = t.2;
        }
        for (t, &pos) in self.asm.a.iter().zip(&setup.a_pos) {
            setup.a_vals[pos] = t.2;
        }
        setup.backend.update(
            p_changed.then_some(setup.p_vals.as_slice()),
            &self.asm.q,
            Some(&setup.a_vals),
            &self.asm.l,
            &self.asm.u,
        )?;
        if guess.is_some() {
            setup.backend.warm_start(&self.warm_x, &self.warm_y);
        }
        let (mut status, iterations) = setup.backend.solve();
        let (x, y) = (setup.backend.x().to_vec(), setup.backend.y().to_vec());
        if status.is_usable() && !x.iter().chain(&y).all(|v| v.is_finite()) {
            status = QpStatus::Failed;
        }
        if status.is_usable() {
            self.last_y.copy_from_slice(&y);
        }
        self.read_solution(qp, lay, &x, &y);
        self.sol.iterations = iterations;
        self.sol.residuals = ocp::kkt_residuals(qp, &self.sol);
        // `Solved` means quadnav's `Solved`: feasible and stationary to Tolerances::SOLVED on
        // the independent residuals. A backend that stops on looser tolerances of its own (OSQP
        // at eps 1e-4: first inputs up to 8e-3 from the exact ones) has almost solved.
        let r = &self.sol.residuals;
        let tight = ocp::Tolerances::SOLVED;
        if status == QpStatus::Solved && !(r.primal <= tight.primal && r.dual <= tight.dual) {
            status = QpStatus::AlmostSolved;
        }
        self.sol.status = Some(status);
        Ok(&self.sol)
    }
}
