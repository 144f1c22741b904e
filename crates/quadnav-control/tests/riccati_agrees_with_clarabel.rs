//! The stage-structured interior point (`riccati` backend) finds the same minimiser as clarabel:
//! on a hand-built MPC QP with active soft half-spaces (solved by clarabel as a general QP), and
//! through the MPC itself on problems met while flying past obstacles.
mod common;

use std::sync::Arc;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use common::*;
use quadnav_control::qp::riccati::{
    solve, IpmSettings, IpmStatus, SoftHalfSpace, StagedQp, Workspace,
};
use quadnav_control::{Backend, Controller, ControllerConfig, Mpc, MpcCascade, MpcConfig};
use quadnav_core::nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};
use quadnav_core::{Aabb, Hover, Obstacle, Shape, State, Vehicle, World};
use quadnav_sim::{Plant, PlantConfig};

/// An MPC-like QP: forward-Euler model at 1/48 s, a pillar beside the reference (its half-space
/// binds) and a far wall (inactive).
fn staged(n: usize, obstacles: bool) -> StagedQp {
    let dt = 1.0 / 48.0;
    let mut qp = StagedQp::new(n);
    let mut a = Matrix6::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let mut b = Matrix6x3::zeros();
    b[(3, 2)] = G * dt;
    b[(4, 1)] = -G * dt;
    b[(5, 0)] = dt / 0.027;
    qp.A = a;
    qp.B = b;
    qp.Q = Matrix6::from_diagonal(&Vector6::new(10.0, 10.0, 10.0, 1.0, 1.0, 1.0));
    qp.P = qp.Q * 5.0;
    qp.R = Matrix3::from_diagonal(&Vector3::new(10.0, 1.0, 1.0));
    qp.u_lo = Vector3::new(-0.2, -0.5, -0.5);
    qp.u_hi = Vector3::new(0.3, 0.5, 0.5);
    qp.rho1 = 1000.0;
    qp.rho2 = 1000.0;
    qp.x0 = Vector6::new(0.0, 0.05, 0.5, 0.3, 0.0, 0.0);
    for k in 0..n {
        let t = (k + 1) as f64 * dt;
        qp.xref[k] = Vector6::new(0.5 * t, 0.0, 0.6, 0.5, 0.0, 0.0);
        if obstacles {
            let p = Vector3::new(0.5 * t, 0.02, 0.6);
            let c = Vector3::new(0.4, -0.1, 0.6);
            let nrm = (p - c).normalize();
            qp.half_spaces[k].push(SoftHalfSpace {
                n: nrm,
                b: nrm.dot(&c) + 0.3,
            });
            qp.half_spaces[k].push(SoftHalfSpace {
                n: Vector3::new(0.0, -1.0, 0.0),
                b: -1.4,
            });
        }
    }
    qp
}

/// The same QP through clarabel as a general QP over [u_0..u_{N−1}, x_1..x_N, s].
fn clarabel_inputs(qp: &StagedQp) -> Vec<f64> {
    let n = qp.horizon();
    let ms: usize = qp.half_spaces.iter().map(Vec::len).sum();
    let (nu, nx) = (3 * n, 6 * n);
    let nv = nu + nx + ms;
    let iu = |k: usize| 3 * k;
    let ix = |k: usize| nu + 6 * k;
    let mut p = vec![vec![0.0; nv]; nv];
    let mut q = vec![0.0; nv];
    for k in 0..n {
        for i in 0..3 {
            p[iu(k) + i][iu(k) + i] = qp.R[(i, i)];
        }
        let w = if k + 1 == n { qp.P } else { qp.Q };
        let g = -(w * qp.xref[k]);
        for i in 0..6 {
            q[ix(k) + i] = g[i];
            for j in i..6 {
                p[ix(k) + i][ix(k) + j] = w[(i, j)];
            }
        }
    }
    let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
    let mut rhs = Vec::new();
    for k in 0..n {
        for i in 0..6 {
            let mut r = vec![(ix(k) + i, 1.0)];
            for j in 0..3 {
                r.push((iu(k) + j, -qp.B[(i, j)]));
            }
            let c = if k == 0 {
                (qp.A * qp.x0)[i]
            } else {
                for j in 0..6 {
                    r.push((ix(k - 1) + j, -qp.A[(i, j)]));
                }
                0.0
            };
            rows.push(r);
            rhs.push(c);
        }
    }
    let n_eq = rows.len();
    let mut si = nu + nx;
    for k in 0..n {
        for i in 0..3 {
            rows.push(vec![(iu(k) + i, 1.0)]);
            rhs.push(qp.u_hi[i]);
            rows.push(vec![(iu(k) + i, -1.0)]);
            rhs.push(-qp.u_lo[i]);
        }
        for h in &qp.half_spaces[k] {
            p[si][si] = 2.0 * qp.rho2;
            q[si] = qp.rho1;
            let mut r: Vec<(usize, f64)> = (0..3).map(|i| (ix(k) + i, -h.n[i])).collect();
            r.push((si, -1.0));
            rows.push(r);
            rhs.push(-h.b);
            rows.push(vec![(si, -1.0)]);
            rhs.push(0.0);
            si += 1;
        }
    }
    let mut dense = vec![vec![0.0; nv]; rows.len()];
    for (r, row) in rows.iter().enumerate() {
        for &(j, v) in row {
            dense[r][j] += v;
        }
    }
    let cones = [
        SupportedConeT::ZeroConeT(n_eq),
        SupportedConeT::NonnegativeConeT(rows.len() - n_eq),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .expect("settings");
    let mut solver = DefaultSolver::new(
        &CscMatrix::from(&p),
        &q,
        &CscMatrix::from(&dense),
        &rhs,
        &cones,
        settings,
    )
    .expect("clarabel accepts the QP");
    solver.solve();
    solver.solution.x[..nu].to_vec()
}

#[test]
fn same_minimiser_as_clarabel_with_and_without_half_spaces() {
    for obstacles in [false, true] {
        let qp = staged(48, obstacles);
        let mut ws = Workspace::default();
        assert_eq!(
            solve(&qp, &mut ws, &IpmSettings::default()),
            IpmStatus::Solved
        );
        let reference = clarabel_inputs(&qp);
        let worst = (0..48)
            .flat_map(|k| (0..3).map(move |i| (k, i)))
            .map(|(k, i)| (ws.u[k][i] - reference[3 * k + i]).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-5,
            "obstacles {obstacles}: worst input difference {worst}"
        );
        if obstacles {
            // The pillar's half-space binds: some slack or the plan bends round it.
            assert!(
                ws.u.iter().any(|u| u[1].abs() > 1e-3),
                "the plan should steer"
            );
        }
    }
}

#[test]
fn mpc_steps_agree_with_clarabel_past_obstacles() {
    // States met while the MPC holds a point behind a pillar it started in front of.
    let pillar = Obstacle::fixed(
        "pillar",
        Shape::Cylinder {
            radius: 0.25,
            height: 3.0,
        },
        [0.5, 0.05, 1.5],
    );
    let box_ = Obstacle::fixed(
        "box",
        Shape::Box {
            size: [0.4, 0.4, 0.4],
        },
        [0.6, -0.6, 1.0],
    );
    let world = Arc::new(
        World::new(
            Aabb::new([-2.0, -2.0, 0.0], [3.0, 2.0, 3.0]),
            false,
            G,
            vec![pillar, box_],
        )
        .expect("valid"),
    );
    let vehicle = Vehicle::cf2x();
    let goal = Hover {
        pos: Vector3::new(1.2, 0.0, 1.0),
        duration: 10.0,
    };
    let mut c =
        MpcCascade::new(&ControllerConfig::default(), &vehicle, world.clone()).expect("builds");
    let mut plant = Plant::new(
        vehicle.clone(),
        G,
        PlantConfig::default(),
        State::at_rest(Vector3::new(-0.2, 0.0, 1.0)),
    );
    // Two MPCs, one per backend, fed the same flown states: both warm-started from their own
    // previous plans (the path every in-flight step takes), they must keep choosing the same input.
    let mpc = |backend| {
        let cfg = MpcConfig {
            backend,
            ..MpcConfig::default()
        };
        Mpc::new(&cfg, &vehicle, world.clone()).expect("builds")
    };
    let (mut ric, mut cla) = (mpc(Backend::Riccati), mpc(Backend::Clarabel));
    let mut checked = 0;
    let mut active = 0;
    for i in 0..(4.0 / DT) as usize {
        let t = i as f64 * DT;
        let state = plant.state();
        let cmd = c.update(t, &state, &goal).expect("update");
        if cmd.solve.is_some() {
            let a = ric.step(t, &state, &goal).expect("step");
            let b = cla.step(t, &state, &goal).expect("step");
            assert_eq!(a.status, b.status, "t = {t:.2}");
            let d = (0..3).map(|j| (a.u[j] - b.u[j]).abs()).fold(0.0, f64::max);
            assert!(d < 1e-3, "t = {t:.2}: u {:?} vs {:?}", a.u, b.u);
            checked += 1;
            active += usize::from(ric.active_half_spaces() > 0);
        }
        plant.step(&cmd.rpm);
    }
    assert!(checked >= 190, "{checked}");
    assert!(
        active >= 1,
        "some compared steps should have active half-spaces"
    );
}
