//! Clarabel (interior point, pure Rust) behind [`QpBackend`]. Box rows l ≤ a·z ≤ u become two
//! `NonnegativeCone` rows (u − a·z ≥ 0, a·z − l ≥ 0), equalities a `ZeroCone` row. The solver is
//! set up once with `presolve_enable = false` and `input_sparse_dropzeros = false`, so that
//! `update_q` / `update_A` / `update_b` replace the data in place (no re-setup; the symbolic
//! factorisation and the equilibration of set-up are reused). Iterative refinement of the KKT
//! solves is off (see `ClarabelBackend::new`). Clarabel 0.11 has
//! no warm start (an interior-point method starts from its own central point), so
//! [`QpBackend::warm_start`] is a no-op here.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::{QpBackend, QpProblem, QpSettings, QpStatus, RowKind};
use crate::error::ControlError;

/// Clarabel's own iteration limit is far below OSQP's (it needs tens, not thousands).
const CLARABEL_MAX_ITER: u32 = 200;

/// The clarabel backend.
pub struct ClarabelBackend {
    solver: DefaultSolver<f64>,
    /// For each clarabel A entry: (index into the caller's A values, sign).
    a_map: Vec<(usize, f64)>,
    /// For each clarabel row: (caller row, which bound: +1 upper, −1 lower, 0 equality).
    b_map: Vec<(usize, i8)>,
    a_buf: Vec<f64>,
    b_buf: Vec<f64>,
    q_buf: Vec<f64>,
    p_buf: Vec<f64>,
    /// Caller rows' dual in OSQP's convention.
    y: Vec<f64>,
}

fn err(problem: impl std::fmt::Display) -> ControlError {
    ControlError::Backend {
        backend: "clarabel",
        problem: problem.to_string(),
    }
}

impl ClarabelBackend {
    /// Sets the solver up for `problem`'s pattern and data.
    pub fn new(problem: &QpProblem, settings: &QpSettings) -> Result<Self, ControlError> {
        let m = problem.m();
        // Clarabel row numbering: equalities first (zero cone), then inequalities.
        let mut first_row = vec![0usize; m];
        let mut b_map = Vec::new();
        for (r, k) in problem.kinds.iter().enumerate() {
            if *k == RowKind::Equality {
                first_row[r] = b_map.len();
                b_map.push((r, 0i8));
            }
        }
        let n_eq = b_map.len();
        for (r, k) in problem.kinds.iter().enumerate() {
            match k {
                RowKind::Equality => {}
                RowKind::Box => {
                    first_row[r] = b_map.len();
                    b_map.push((r, 1));
                    b_map.push((r, -1));
                }
                RowKind::Lower => {
                    first_row[r] = b_map.len();
                    b_map.push((r, -1));
                }
            }
        }
        let n_ineq = b_map.len() - n_eq;
        let a = &problem.a;
        let mut colptr = vec![0usize; a.ncols + 1];
        let mut rowval = Vec::new();
        let mut a_map = Vec::new();
        for c in 0..a.ncols {
            let mut col: Vec<(usize, usize, f64)> = Vec::new();
            for nz in a.colptr[c]..a.colptr[c + 1] {
                let r = a.rowval[nz];
                match problem.kinds[r] {
                    RowKind::Equality => col.push((first_row[r], nz, 1.0)),
                    RowKind::Box => {
                        col.push((first_row[r], nz, 1.0));
                        col.push((first_row[r] + 1, nz, -1.0));
                    }
                    RowKind::Lower => col.push((first_row[r], nz, -1.0)),
                }
            }
            col.sort_by_key(|e| e.0);
            for (row, nz, sign) in col {
                rowval.push(row);
                a_map.push((nz, sign));
            }
            colptr[c + 1] = rowval.len();
        }
        let a_buf: Vec<f64> = a_map.iter().map(|&(nz, s)| s * a.nzval[nz]).collect();
        let mut me = Self {
            solver: {
                let p = &problem.p;
                let pm = CscMatrix::new(
                    p.nrows,
                    p.ncols,
                    p.colptr.clone(),
                    p.rowval.clone(),
                    p.nzval.clone(),
                );
                let am = CscMatrix::new(b_map.len(), a.ncols, colptr, rowval, a_buf.clone());
                let b: Vec<f64> = vec![0.0; b_map.len()];
                let cones = [
                    SupportedConeT::ZeroConeT(n_eq),
                    SupportedConeT::NonnegativeConeT(n_ineq),
                ];
                let s: DefaultSettings<f64> = DefaultSettingsBuilder::default()
                    .verbose(false)
                    .presolve_enable(false)
                    .input_sparse_dropzeros(false)
                    .max_iter(settings.max_iter.min(CLARABEL_MAX_ITER))
                    // The refinement step after each KKT solve cost ~30 % of the solve time and
                    // did not change the solutions (backends_agree); the tolerances stay 1e-8.
                    .iterative_refinement_enable(false)
                    .build()
                    .map_err(err)?;
                DefaultSolver::new(&pm, &problem.q, &am, &b, &cones, s).map_err(err)?
            },
            b_buf: vec![0.0; b_map.len()],
            q_buf: problem.q.clone(),
            p_buf: problem.p.nzval.clone(),
            y: vec![0.0; m],
            a_map,
            b_map,
            a_buf,
        };
        me.update(None, &problem.q, None, &problem.l, &problem.u)?;
        Ok(me)
    }
}

impl QpBackend for ClarabelBackend {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn update(
        &mut self,
        p_values: Option<&[f64]>,
        q: &[f64],
        a_values: Option<&[f64]>,
        l: &[f64],
        u: &[f64],
    ) -> Result<(), ControlError> {
        if let Some(pv) = p_values {
            self.p_buf.copy_from_slice(pv);
            self.solver.update_P(&self.p_buf).map_err(err)?;
        }
        self.q_buf.copy_from_slice(q);
        self.solver.update_q(&self.q_buf).map_err(err)?;
        if let Some(av) = a_values {
            for (dst, &(nz, s)) in self.a_buf.iter_mut().zip(&self.a_map) {
                *dst = s * av[nz];
            }
            self.solver.update_A(&self.a_buf).map_err(err)?;
        }
        for (dst, &(r, which)) in self.b_buf.iter_mut().zip(&self.b_map) {
            *dst = match which {
                0 => l[r],
                1 => u[r],
                _ => -l[r],
            };
        }
        self.solver.update_b(&self.b_buf).map_err(err)?;
        Ok(())
    }

    fn warm_start(&mut self, _x: &[f64], _y: &[f64]) {}

    fn solve(&mut self) -> (QpStatus, u32) {
        self.solver.solve();
        let sol = &self.solver.solution;
        self.y.iter_mut().for_each(|v| *v = 0.0);
        for (z, &(r, which)) in sol.z.iter().zip(&self.b_map) {
            self.y[r] += if which < 0 { -z } else { *z };
        }
        let status = match sol.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => QpStatus::Infeasible,
            _ => QpStatus::Failed,
        };
        (status, sol.iterations)
    }

    fn x(&self) -> &[f64] {
        &self.solver.solution.x
    }

    fn y(&self) -> &[f64] {
        &self.y
    }
}
