//! Clarabel and OSQP give the same solution on the same QPs: MPC problems recorded along a flight
//! past an obstacle (half-spaces active) are solved from scratch by both backends, and the
//! closed loop flies the figure-8 alike with either.
#![cfg(feature = "osqp")]
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::qp::ocp::{kkt_residuals, OcpQp, OcpSolver, QpStatus};
use quadnav_control::qp::sparse::SparseOcp;
use quadnav_control::qp::QpSettings;
use quadnav_control::{Backend, ControllerConfig, ControllerKind};
use quadnav_core::{Figure8, Reference, State};

/// Solves `qp` from a cold start through the adapter; returns [u_0, p_1 … p_N] flattened.
fn solve(backend: Backend, qp: &OcpQp, eps: f64) -> Vec<f64> {
    let mut b = SparseOcp::new(
        backend,
        QpSettings {
            max_iter: 20_000,
            eps,
        },
    );
    let sol = b.solve(qp, None).expect("setup");
    // Usable: OSQP at eps 1e-4 stops short of quadnav's `Solved` and says so
    // (backends_report_honest_statuses); the agreement of the solutions is what is checked here.
    assert!(
        sol.status.is_some_and(QpStatus::is_usable),
        "{backend:?}: {:?}",
        sol.status
    );
    let kkt = kkt_residuals(qp, sol);
    assert!(kkt.primal < 1e-3 && kkt.dual < 1e-2, "{backend:?}: {kkt:?}");
    let mut out = sol.u[0].as_slice().to_vec();
    for x in &sol.x {
        out.extend_from_slice(&x.as_slice()[..3]);
    }
    out
}

#[test]
fn same_qps_same_solutions() {
    let qps = qps_past_a_pillar(4);
    assert!(qps.len() >= 8);
    let mut worst_u = 0.0f64;
    let mut worst_p = 0.0f64;
    let diff = |a: &[f64], b: &[f64], r: std::ops::Range<usize>| {
        r.map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
    };
    for qp in &qps {
        let a = solve(Backend::Clarabel, qp, 1e-4);
        let b = solve(Backend::Osqp, qp, 1e-6);
        worst_u = worst_u.max(diff(&a, &b, 0..3));
        worst_p = worst_p.max(diff(&a, &b, 3..a.len()));
    }
    println!(
        "{} QPs: worst |Δu_0| {worst_u:.2e}, worst |Δp_k| {worst_p:.2e} m",
        qps.len()
    );
    assert!(worst_u < 1e-3, "u_0 differs by {worst_u}");
    assert!(worst_p < 1e-3, "plan differs by {worst_p} m");
    // With the shipped OSQP tolerance (1e-4) and a cold start (the MPC warm-starts) the first
    // input agrees to a few hundredths (N / rad).
    let worst_default = qps
        .iter()
        .map(|qp| {
            let a = solve(Backend::Clarabel, qp, 1e-4);
            let b = solve(Backend::Osqp, qp, 1e-4);
            diff(&a, &b, 0..3)
        })
        .fold(0.0, f64::max);
    println!("default OSQP eps: worst |Δu_0| {worst_default:.2e}");
    assert!(
        worst_default < 5e-2,
        "u_0 differs by {worst_default} at eps 1e-4"
    );
}

#[test]
fn figure8_flies_alike_with_either_backend() {
    let f8 = Figure8::spec();
    let mut rmse = Vec::new();
    for backend in [Backend::Clarabel, Backend::Osqp] {
        let mut cfg = ControllerConfig::default();
        cfg.mpc.backend = backend;
        let c = controller_with(ControllerKind::Mpc, &cfg, empty_world());
        assert_eq!(c.name(), format!("mpc-{}", backend.as_str()));
        let f = fly(
            c,
            Arc::new(f8),
            State::at_rest(f8.sample(0.0).pos),
            f8.duration(),
        );
        rmse.push(f.rmse(f8.hover_time, f8.duration()));
    }
    println!(
        "figure-8 RMSE: clarabel {:.4} m, osqp {:.4} m",
        rmse[0], rmse[1]
    );
    assert!((rmse[0] - rmse[1]).abs() < 2e-3, "{rmse:?}");
}
