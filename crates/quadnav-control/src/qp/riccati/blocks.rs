//! The block algebra of the Riccati recursion on this problem's structure: products with the
//! dynamics matrix A (a double integrator where it is one: x ↦ [p + a v; v], no full 6 × 6
//! product), and the input matrix B as the few entries it has.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};

/// x⁺ = A x with A = [[I, a I], [0, I]] when `a` is given, else general.
#[inline]
pub(super) fn a_mul(am: &Matrix6<f64>, a: Option<f64>, x: &Vector6<f64>) -> Vector6<f64> {
    match a {
        Some(a) => Vector6::new(
            x[0] + a * x[3],
            x[1] + a * x[4],
            x[2] + a * x[5],
            x[3],
            x[4],
            x[5],
        ),
        None => am * x,
    }
}

/// Aᵀ y, structured as in [`a_mul`].
#[inline]
pub(super) fn at_mul(am: &Matrix6<f64>, a: Option<f64>, y: &Vector6<f64>) -> Vector6<f64> {
    match a {
        Some(a) => Vector6::new(
            y[0],
            y[1],
            y[2],
            a * y[0] + y[3],
            a * y[1] + y[4],
            a * y[2] + y[5],
        ),
        None => am.transpose() * y,
    }
}

/// Aᵀ P A for symmetric P, structured as in [`a_mul`].
#[inline]
pub(super) fn at_p_a(am: &Matrix6<f64>, a: Option<f64>, p: &Matrix6<f64>) -> Matrix6<f64> {
    let Some(a) = a else {
        return am.transpose() * p * am;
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
pub(super) struct SparseB {
    nz: [(usize, usize, f64); 18],
    len: usize,
}

impl SparseB {
    #[allow(non_snake_case)]
    pub(super) fn new(B: &Matrix6x3<f64>) -> Self {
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
    pub(super) fn entries(&self) -> &[(usize, usize, f64)] {
        &self.nz[..self.len]
    }
    /// B u.
    #[inline]
    pub(super) fn mul(&self, u: &Vector3<f64>) -> Vector6<f64> {
        let mut y = Vector6::zeros();
        for &(r, c, v) in self.entries() {
            y[r] += v * u[c];
        }
        y
    }
    /// Bᵀ y.
    #[inline]
    pub(super) fn tr_mul(&self, y: &Vector6<f64>) -> Vector3<f64> {
        let mut u = Vector3::zeros();
        for &(r, c, v) in self.entries() {
            u[c] += v * y[r];
        }
        u
    }
    /// P B for a 6 × 6 P.
    #[inline]
    #[allow(non_snake_case)]
    pub(super) fn left_mul(&self, P: &Matrix6<f64>) -> Matrix6x3<f64> {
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
    #[allow(non_snake_case)]
    pub(super) fn tr_left(&self, M: &Matrix6x3<f64>) -> Matrix3<f64> {
        let mut out = Matrix3::zeros();
        for &(r, c, v) in self.entries() {
            for j in 0..3 {
                out[(c, j)] += v * M[(r, j)];
            }
        }
        out
    }
}

impl Default for SparseB {
    fn default() -> Self {
        Self {
            nz: [(0, 0, 0.0); 18],
            len: 0,
        }
    }
}

/// `Some(a)` when A = [[I, a I], [0, I]] exactly.
#[allow(non_snake_case)]
pub(super) fn double_integrator(A: &Matrix6<f64>) -> Option<f64> {
    let a = A[(0, 3)];
    let s = A.as_slice();
    // Column-major: entry (r, c) is s[6c + r].
    let ok = (0..36).all(|i| {
        let (r, c) = (i % 6, i / 6);
        let want = if r == c {
            1.0
        } else if c == r + 3 && r < 3 {
            a
        } else {
            0.0
        };
        s[i] == want
    });
    ok.then_some(a)
}
