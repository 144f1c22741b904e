//! The MPC's QP and its solvers. The problem is the stage-structured [`ocp::OcpQp`]; every
//! solver implements [`ocp::OcpSolver`]: the structured interior point [`riccati`] directly,
//! the general sparse solvers (clarabel; OSQP with the `osqp` feature) through the one adapter
//! [`sparse::SparseOcp`], which assembles a sparse [`QpProblem`] (minimise ½ zᵀPz + qᵀz
//! subject to l ≤ Az ≤ u, rows tagged by kind) and hands it to a [`QpBackend`]. A new solver is
//! one file: an `OcpSolver`, or a `QpBackend` behind the adapter.

pub mod clarabel;
pub mod ocp;
#[cfg(feature = "osqp")]
pub mod osqp;
pub mod riccati;
pub mod sparse;

use serde::{Deserialize, Serialize};

use crate::error::ControlError;

/// QP solver behind the MPC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Clarabel (interior point on the assembled sparse QP, pure Rust); always available.
    Clarabel,
    /// OSQP (ADMM); needs the crate feature `osqp`.
    Osqp,
    /// quadnav's stage-structured interior-point solver (`qp::riccati`), pure Rust, the
    /// fastest; the default.
    #[default]
    Riccati,
}

impl Backend {
    /// Lowercase name, as in the TOML.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Clarabel => "clarabel",
            Self::Osqp => "osqp",
            Self::Riccati => "riccati",
        }
    }
}
pub use ocp::{OcpQp, OcpSolution, OcpSolver, QpStatus};

/// A sparse matrix in compressed sparse column form (the layout both solvers take).
#[derive(Debug, Clone, PartialEq)]
pub struct Csc {
    /// Rows.
    pub nrows: usize,
    /// Columns.
    pub ncols: usize,
    /// Column pointers, length ncols + 1.
    pub colptr: Vec<usize>,
    /// Row index of each stored entry (sorted within a column).
    pub rowval: Vec<usize>,
    /// Value of each stored entry; explicit zeros are kept (they are part of the pattern).
    pub nzval: Vec<f64>,
}

impl Csc {
    /// Builds a matrix from (row, col, value) triplets, which must be distinct positions.
    /// Returns the matrix and, for each triplet, the index of its entry in `nzval`.
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        triplets: &[(usize, usize, f64)],
    ) -> (Self, Vec<usize>) {
        let mut order: Vec<usize> = (0..triplets.len()).collect();
        order.sort_by_key(|&i| (triplets[i].1, triplets[i].0));
        let mut colptr = vec![0; ncols + 1];
        let mut rowval = Vec::with_capacity(triplets.len());
        let mut nzval = Vec::with_capacity(triplets.len());
        let mut position = vec![0; triplets.len()];
        for (nz, &i) in order.iter().enumerate() {
            let (r, c, v) = triplets[i];
            colptr[c + 1] += 1;
            rowval.push(r);
            nzval.push(v);
            position[i] = nz;
        }
        for c in 0..ncols {
            colptr[c + 1] += colptr[c];
        }
        (
            Self {
                nrows,
                ncols,
                colptr,
                rowval,
                nzval,
            },
            position,
        )
    }

    /// Iterates over (row, col, value) of the stored entries.
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.ncols).flat_map(move |c| {
            (self.colptr[c]..self.colptr[c + 1]).map(move |k| (self.rowval[k], c, self.nzval[k]))
        })
    }
}

/// How a constraint row bounds Az. Fixed at set-up (the cone structure cannot change).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// l = u.
    Equality,
    /// l ≤ a·z ≤ u, both finite.
    Box,
    /// l ≤ a·z (u = +∞).
    Lower,
}

/// A QP: minimise ½ zᵀPz + qᵀz subject to l ≤ Az ≤ u.
#[derive(Debug, Clone, PartialEq)]
pub struct QpProblem {
    /// Hessian, upper triangle only.
    pub p: Csc,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint matrix.
    pub a: Csc,
    /// Lower bounds (unused for nothing: every kind has a finite lower bound).
    pub l: Vec<f64>,
    /// Upper bounds (+∞ for `RowKind::Lower`).
    pub u: Vec<f64>,
    /// Kind of each row.
    pub kinds: Vec<RowKind>,
}

impl QpProblem {
    /// The problem with no variables and no rows.
    pub fn empty() -> Self {
        let (p, _) = Csc::from_triplets(0, 0, &[]);
        Self {
            a: p.clone(),
            p,
            q: vec![],
            l: vec![],
            u: vec![],
            kinds: vec![],
        }
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.q.len()
    }
    /// Number of constraint rows.
    pub fn m(&self) -> usize {
        self.l.len()
    }
}

/// Solver settings shared by the backends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSettings {
    /// Iteration limit.
    pub max_iter: u32,
    /// Absolute / relative tolerance (OSQP).
    pub eps: f64,
}

/// A sparse QP solver set up once for one [`QpProblem`] pattern (behind [`sparse::SparseOcp`]).
pub trait QpBackend: Send {
    /// Short name (`clarabel`, `osqp`).
    fn name(&self) -> &'static str;
    /// Replaces the problem data: the values of P and A in their original patterns (`None`:
    /// unchanged), `q` (length n) and the bounds `l`, `u` (length m).
    fn update(
        &mut self,
        p_values: Option<&[f64]>,
        q: &[f64],
        a_values: Option<&[f64]>,
        l: &[f64],
        u: &[f64],
    ) -> Result<(), ControlError>;
    /// Starting point of the next solve: primal `x` (length n) and dual `y` (length m, OSQP's sign
    /// convention: y > 0 on active upper bounds). Backends that cannot warm start ignore it.
    fn warm_start(&mut self, x: &[f64], y: &[f64]);
    /// Solves; returns the status and the iteration count.
    fn solve(&mut self) -> (QpStatus, u32);
    /// Primal solution of the last solve (length n).
    fn x(&self) -> &[f64];
    /// Dual solution of the last solve (length m, OSQP's sign convention).
    fn y(&self) -> &[f64];
}

/// Sets up the chosen sparse backend for `problem`.
pub fn make_backend(
    backend: Backend,
    problem: &QpProblem,
    settings: &QpSettings,
) -> Result<Box<dyn QpBackend>, ControlError> {
    match backend {
        Backend::Clarabel => Ok(Box::new(clarabel::ClarabelBackend::new(problem, settings)?)),
        #[cfg(feature = "osqp")]
        Backend::Osqp => Ok(Box::new(osqp::OsqpBackend::new(problem, settings)?)),
        #[cfg(not(feature = "osqp"))]
        Backend::Osqp => Err(ControlError::invalid(
            "controller.mpc.backend",
            "`osqp` needs quadnav-control built with the cargo feature `osqp`",
        )),
        Backend::Riccati => Err(ControlError::invalid(
            "controller.mpc.backend",
            "`riccati` is a structured solver, not a sparse backend: use `make_solver`",
        )),
    }
}

/// Sets up the chosen solver of the MPC's [`OcpQp`]: the structured interior point, or a sparse
/// backend behind the adapter.
pub fn make_solver(
    backend: Backend,
    settings: &QpSettings,
) -> Result<Box<dyn OcpSolver>, ControlError> {
    match backend {
        Backend::Riccati => Ok(Box::new(riccati::RiccatiSolver::new(
            riccati::IpmSettings {
                max_iter: settings
                    .max_iter
                    .min(riccati::IpmSettings::default().max_iter),
                ..riccati::IpmSettings::default()
            },
        ))),
        other => {
            // Fail now, not at the first solve, when the backend is not built in.
            if other == Backend::Osqp && !cfg!(feature = "osqp") {
                make_backend(other, &QpProblem::empty(), settings)?;
            }
            Ok(Box::new(sparse::SparseOcp::new(other, *settings)))
        }
    }
}
