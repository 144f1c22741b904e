//! OSQP 0.6 (ADMM) behind [`QpBackend`] (crate feature `osqp`). Settings follow the issue:
//! eps_abs = eps_rel = `eps` (1e-4), polish off, warm start on, a fixed rho-adaptation interval
//! of 25 iterations (OSQP's default interval depends on measured setup time, which would make
//! runs non-deterministic), termination checked every 5 iterations, `max_iter` (2000; an
//! iteration cap, not a time limit, so that runs stay deterministic). Infinite bounds are passed as OSQP's ±1e30.

use std::borrow::Cow;

use osqp::{CscMatrix, Problem, Settings, Status};

use super::{QpBackend, QpProblem, QpSettings, QpStatus, RowKind};
use crate::error::ControlError;

/// OSQP's infinity (`OSQP_INFTY`).
const OSQP_INFTY: f64 = 1e30;
/// Iterations between rho updates (fixed for determinism).
const ADAPTIVE_RHO_INTERVAL: u32 = 25;
/// Iterations between termination checks (OSQP's default is 25). The warm-started MPC QPs
/// mostly converge in 5–15 iterations; a check costs about two iterations.
const CHECK_TERMINATION_INTERVAL: u32 = 5;

/// The OSQP backend.
pub struct OsqpBackend {
    problem: Problem,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    nrows: usize,
    ncols: usize,
    l: Vec<f64>,
    u: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
}

fn clip_inf(v: f64) -> f64 {
    v.clamp(-OSQP_INFTY, OSQP_INFTY)
}

impl OsqpBackend {
    /// Sets OSQP up for `problem`.
    pub fn new(problem: &QpProblem, settings: &QpSettings) -> Result<Self, ControlError> {
        let csc = |m: &super::Csc| CscMatrix {
            nrows: m.nrows,
            ncols: m.ncols,
            indptr: Cow::Owned(m.colptr.clone()),
            indices: Cow::Owned(m.rowval.clone()),
            data: Cow::Owned(m.nzval.clone()),
        };
        let s = Settings::default()
            .verbose(false)
            .eps_abs(settings.eps)
            .eps_rel(settings.eps)
            .polish(false)
            .warm_start(true)
            .adaptive_rho_interval(Some(ADAPTIVE_RHO_INTERVAL))
            .max_iter(settings.max_iter)
            .check_termination(Some(CHECK_TERMINATION_INTERVAL));
        let l: Vec<f64> = problem.l.iter().map(|v| clip_inf(*v)).collect();
        let u: Vec<f64> = problem
            .u
            .iter()
            .zip(&problem.kinds)
            .map(|(v, k)| {
                if *k == RowKind::Lower {
                    OSQP_INFTY
                } else {
                    clip_inf(*v)
                }
            })
            .collect();
        let p = Problem::new(csc(&problem.p), &problem.q, csc(&problem.a), &l, &u, &s).map_err(
            |e| ControlError::Backend {
                backend: "osqp",
                problem: format!("setup failed: {e:?}"),
            },
        )?;
        Ok(Self {
            problem: p,
            colptr: problem.a.colptr.clone(),
            p_colptr: problem.p.colptr.clone(),
            p_rowval: problem.p.rowval.clone(),
            rowval: problem.a.rowval.clone(),
            nrows: problem.a.nrows,
            ncols: problem.a.ncols,
            x: vec![0.0; problem.n()],
            y: vec![0.0; problem.m()],
            l,
            u,
        })
    }
}

impl QpBackend for OsqpBackend {
    fn name(&self) -> &'static str {
        "osqp"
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
            self.problem.update_P(CscMatrix {
                nrows: self.ncols,
                ncols: self.ncols,
                indptr: Cow::Borrowed(&self.p_colptr),
                indices: Cow::Borrowed(&self.p_rowval),
                data: Cow::Borrowed(pv),
            });
        }
        self.problem.update_lin_cost(q);
        if let Some(av) = a_values {
            self.problem.update_A(CscMatrix {
                nrows: self.nrows,
                ncols: self.ncols,
                indptr: Cow::Borrowed(&self.colptr),
                indices: Cow::Borrowed(&self.rowval),
                data: Cow::Borrowed(av),
            });
        }
        for (d, s) in self.l.iter_mut().zip(l) {
            *d = clip_inf(*s);
        }
        for (d, s) in self.u.iter_mut().zip(u) {
            *d = clip_inf(*s);
        }
        self.problem.update_bounds(&self.l, &self.u);
        Ok(())
    }

    fn warm_start(&mut self, x: &[f64], y: &[f64]) {
        self.problem.warm_start(x, y);
    }

    fn solve(&mut self) -> (QpStatus, u32) {
        let status = self.problem.solve();
        let iters = status.iter();
        let (s, sol) = match &status {
            Status::Solved(s) => (QpStatus::Solved, Some(s)),
            Status::SolvedInaccurate(s) => (QpStatus::AlmostSolved, Some(s)),
            Status::MaxIterationsReached(s) | Status::TimeLimitReached(s) => {
                (QpStatus::MaxIterations, Some(s))
            }
            Status::PrimalInfeasible(_)
            | Status::PrimalInfeasibleInaccurate(_)
            | Status::DualInfeasible(_)
            | Status::DualInfeasibleInaccurate(_) => (QpStatus::Infeasible, None),
            _ => (QpStatus::Failed, None),
        };
        if let Some(sol) = sol {
            self.x.copy_from_slice(sol.x());
            self.y.copy_from_slice(sol.y());
        }
        (s, iters)
    }

    fn x(&self) -> &[f64] {
        &self.x
    }

    fn y(&self) -> &[f64] {
        &self.y
    }
}
