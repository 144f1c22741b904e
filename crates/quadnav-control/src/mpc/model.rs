//! The MPC's prediction model (paper eq. 4, SPEC §6): state x = [p, v] (world frame, m and m/s),
//! input u = [u1, φ, θ] (thrust deviation from hover in N, roll and pitch in rad, yaw ≈ 0),
//! forward Euler at dt: p += dt·v; vx += g·dt·θ; vy −= g·dt·φ; vz += dt·u1/m.

#![allow(non_snake_case)]

use nalgebra::{Matrix3, Matrix6, SMatrix};

use crate::error::ControlError;

/// Input matrix type (6 × 3).
pub type Matrix6x3 = SMatrix<f64, 6, 3>;

/// Iteration cap of the Riccati fixed point (it converges in a few thousand at dt = 1/48 s).
const RICCATI_MAX_ITER: usize = 200_000;
/// Relative change at which the Riccati iteration has converged.
const RICCATI_TOL: f64 = 1e-11;

/// The discrete model x⁺ = A x + B u.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// State matrix.
    pub A: Matrix6<f64>,
    /// Input matrix.
    pub B: Matrix6x3,
}

impl Model {
    /// The model at step `dt` (s), gravity `g` (m/s²) and mass `mass` (kg).
    pub fn new(dt: f64, g: f64, mass: f64) -> Self {
        let mut A = Matrix6::identity();
        for j in 0..3 {
            A[(j, 3 + j)] = dt;
        }
        let mut B = Matrix6x3::zeros();
        B[(3, 2)] = g * dt;
        B[(4, 1)] = -g * dt;
        B[(5, 0)] = dt / mass;
        Self { A, B }
    }

    /// One step x⁺ = A x + B u.
    pub fn step(&self, x: &[f64; 6], u: &[f64; 3]) -> [f64; 6] {
        let x = self.A * nalgebra::Vector6::from(*x) + self.B * nalgebra::Vector3::from(*u);
        x.into()
    }

    /// Solution P of the discrete algebraic Riccati equation
    /// P = Q + AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA, by fixed-point iteration from P = Q.
    pub fn riccati(
        &self,
        Q: &Matrix6<f64>,
        R: &Matrix3<f64>,
    ) -> Result<Matrix6<f64>, ControlError> {
        let (A, B) = (&self.A, &self.B);
        let mut P = *Q;
        for _ in 0..RICCATI_MAX_ITER {
            let BtP = B.transpose() * P;
            let S = R + BtP * B;
            let Sinv = S.try_inverse().ok_or_else(|| {
                ControlError::invalid("controller.mpc.terminal", "R + BᵀPB is singular")
            })?;
            let next = Q + A.transpose() * P * A - A.transpose() * BtP.transpose() * Sinv * BtP * A;
            let change = (next - P).abs().max();
            P = (next + next.transpose()) * 0.5;
            if change <= RICCATI_TOL * P.abs().max().max(1.0) {
                return Ok(P);
            }
        }
        Err(ControlError::invalid(
            "controller.mpc.terminal",
            "the Riccati iteration did not converge (is some state weight q zero?); use \"q\"",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn riccati_solves_the_dare() {
        let m = Model::new(1.0 / 48.0, 9.8, 0.027);
        let Q = Matrix6::from_diagonal(&nalgebra::Vector6::new(10.0, 10.0, 10.0, 1.0, 1.0, 1.0));
        let R = Matrix3::from_diagonal(&nalgebra::Vector3::new(10.0, 1.0, 1.0));
        let P = m.riccati(&Q, &R).expect("converges");
        let (A, B) = (m.A, m.B);
        let K = (R + B.transpose() * P * B)
            .try_inverse()
            .expect("invertible")
            * B.transpose()
            * P
            * A;
        let res = Q + A.transpose() * P * A - A.transpose() * P * B * K - P;
        assert!(res.abs().max() < 1e-6 * P.abs().max(), "{res}");
        // The closed loop A − BK is stable.
        let eig = (A - B * K).complex_eigenvalues();
        assert!(eig.iter().all(|e| e.norm() < 1.0), "{eig}");
    }
}
