//! The stage-structured interior point (`riccati` solver) finds the same minimiser as clarabel:
//! on a hand-built MPC problem with active soft half-spaces (solved by clarabel as a general QP
//! assembled here, independently of the crate's adapter, and through the adapter), and through
//! the MPC itself on problems met while flying past obstacles. Every returned solution passes
//! the independent KKT residual check; the iteration-limit, almost-solved and fallback paths are
//! exercised.
mod common;

use std::sync::Arc;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use common::*;
use quadnav_control::qp::ocp::{
    input_stage, kkt_residuals, OcpQp, OcpSolution, OcpSolver, QpStatus, SlackWeight,
    SoftHalfSpace, StateStage, Tolerances,
};
use quadnav_control::qp::riccati::{IpmSettings, RiccatiSolver};
use quadnav_control::qp::sparse::SparseOcp;
use quadnav_control::qp::QpSettings;
use quadnav_control::{Backend, ControllerKind, Mpc, MpcConfig, PredictionConfig};
use quadnav_core::nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};
use quadnav_core::{Hover, SolveStatus, State, Vehicle};
use quadnav_sim::PlantConfig;

const PRICE: SlackWeight = SlackWeight {
    linear: 1000.0,
    quadratic: 1000.0,
};

/// An MPC-like problem: forward-Euler model at 1/48 s, a pillar beside the reference (its
/// half-space binds), a far wall (inactive) and a floor row with its own (higher) price; with
/// `full_r`, an input weight with off-diagonal terms.
fn staged(n: usize, obstacles: bool, full_r: bool) -> OcpQp {
    staged_with(n, obstacles, full_r, false)
}

/// [`staged`], with `velocity` rows on the state too: a speed cap v_x ≤ 0.4 m/s (the reference
/// flies at 0.5) and a barrier-style row on the pillar, nᵀp + τ nᵀv ≥ b (τ = 0.5 s): the plan
/// may close on the pillar's plane only as fast as its distance allows. Both bind.
fn staged_with(n: usize, obstacles: bool, full_r: bool, velocity: bool) -> OcpQp {
    let dt = 1.0 / 48.0;
    let mut a = Matrix6::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let mut b = Matrix6x3::zeros();
    b[(3, 2)] = G * dt;
    b[(4, 1)] = -G * dt;
    b[(5, 0)] = dt / 0.027;
    let mut r = Matrix3::from_diagonal(&Vector3::new(10.0, 1.0, 1.0));
    if full_r {
        r[(1, 2)] = 0.4;
        r[(2, 1)] = 0.4;
        r[(0, 1)] = 0.5;
        r[(1, 0)] = 0.5;
    }
    let input = input_stage(
        a,
        b,
        r,
        Vector3::new(-0.2, -0.5, -0.5),
        Vector3::new(0.19, 0.5, 0.5),
    );
    let q = Matrix6::from_diagonal(&Vector6::new(10.0, 10.0, 10.0, 1.0, 1.0, 1.0));
    let state = StateStage {
        q,
        x_ref: Vector6::zeros(),
        soft: vec![],
    };
    let mut qp = OcpQp::new(n, input, state);
    qp.states[n - 1].q = q * 5.0;
    // With velocity rows the start is at the reference height: from 0.5 m the climb at full
    // thrust then ends with one thrust bound met only to the mean-complementarity tolerance
    // (7.8e-5 off it, with λ = 0.017, above this test's 1e-3 threshold for a weakly active
    // input), which the comparison below does not allow for; without the velocity rows the same
    // climb converges closer.
    let z0 = if velocity { 0.6 } else { 0.5 };
    qp.x0 = Vector6::new(0.0, 0.05, z0, 0.3, 0.0, 0.0);
    for k in 0..n {
        let t = (k + 1) as f64 * dt;
        qp.states[k].x_ref = Vector6::new(0.5 * t, 0.0, 0.6, 0.5, 0.0, 0.0);
        if obstacles {
            let p = Vector3::new(0.5 * t, 0.02, 0.6);
            let c = Vector3::new(0.4, -0.1, 0.6);
            let nrm = (p - c).normalize();
            qp.states[k]
                .soft
                .push(SoftHalfSpace::on_position(nrm, nrm.dot(&c) + 0.3, PRICE));
            if velocity {
                qp.states[k].soft.push(SoftHalfSpace {
                    n: Vector3::zeros(),
                    nv: -Vector3::x(),
                    b: -0.4,
                    weight: PRICE,
                });
                qp.states[k].soft.push(SoftHalfSpace {
                    n: nrm,
                    nv: nrm * 0.5,
                    b: nrm.dot(&c) + 0.3,
                    weight: PRICE,
                });
            }
            qp.states[k].soft.push(SoftHalfSpace::on_position(
                Vector3::new(0.0, -1.0, 0.0),
                -1.4,
                PRICE,
            ));
            qp.states[k].soft.push(SoftHalfSpace::on_position(
                Vector3::z(),
                0.55,
                SlackWeight {
                    linear: 1e4,
                    quadratic: 1e4,
                },
            ));
        }
    }
    qp
}

/// The same problem through clarabel as a general QP over [u_0..u_{N−1}, x_1..x_N, s],
/// assembled here; returns the inputs.
fn clarabel_inputs(qp: &OcpQp) -> Vec<f64> {
    let n = qp.horizon();
    let ms = qp.soft_count();
    let (nu, nx) = (3 * n, 6 * n);
    let nv = nu + nx + ms;
    let iu = |k: usize| 3 * k;
    let ix = |k: usize| nu + 6 * k;
    let mut p = vec![vec![0.0; nv]; nv];
    let mut q = vec![0.0; nv];
    for k in 0..n {
        let r = qp.inputs[k].r;
        for i in 0..3 {
            for j in i..3 {
                p[iu(k) + i][iu(k) + j] = r[(i, j)];
            }
        }
        let w = qp.states[k].q;
        let g = -(w * qp.states[k].x_ref);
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
        let st = &qp.inputs[k];
        for i in 0..6 {
            let mut r = vec![(ix(k) + i, 1.0)];
            for j in 0..3 {
                r.push((iu(k) + j, -st.b[(i, j)]));
            }
            let c = if k == 0 {
                (st.a * qp.x0)[i]
            } else {
                for j in 0..6 {
                    r.push((ix(k - 1) + j, -st.a[(i, j)]));
                }
                0.0
            };
            rows.push(r);
            rhs.push(c + st.c[i]);
        }
    }
    let n_eq = rows.len();
    let mut si = nu + nx;
    for k in 0..n {
        let st = &qp.inputs[k];
        for i in 0..3 {
            rows.push(vec![(iu(k) + i, 1.0)]);
            rhs.push(st.u_hi[i]);
            rows.push(vec![(iu(k) + i, -1.0)]);
            rhs.push(-st.u_lo[i]);
        }
        for h in &qp.states[k].soft {
            p[si][si] = 2.0 * h.weight.quadratic;
            q[si] = h.weight.linear;
            let mut r: Vec<(usize, f64)> = (0..3).map(|i| (ix(k) + i, -h.n[i])).collect();
            r.extend((0..3).map(|i| (ix(k) + 3 + i, -h.nv[i])));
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

/// Largest |u − reference| over the inputs that are not weakly active. A weakly active input
/// (within 1e-4 of a bound whose multiplier is below 1e-3) lies where the cost is flat to first
/// order: the mean-complementarity tolerance lets it sit up to ~1e-5 off the bound, which moves
/// the cost by less than 1e-9; such inputs are compared to 1e-4.
fn worst_difference(qp: &OcpQp, sol: &OcpSolution, reference: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for (k, u) in sol.u.iter().enumerate() {
        let is = &qp.inputs[k];
        for i in 0..3 {
            let weak = (is.u_hi[i] - u[i] < 1e-4 && sol.lam_hi[k][i] < 1e-3)
                || (u[i] - is.u_lo[i] < 1e-4 && sol.lam_lo[k][i] < 1e-3);
            let d = (u[i] - reference[3 * k + i]).abs();
            worst = worst.max(if weak { d / 10.0 } else { d });
        }
    }
    worst
}

/// `qp` solved cold through the crate's sparse adapter by `backend`; must end `Solved`.
fn through_adapter(backend: Backend, max_iter: u32, eps: f64, qp: &OcpQp) -> OcpSolution {
    let mut solver = SparseOcp::new(backend, QpSettings { max_iter, eps });
    let sol = solver.solve(qp, None).expect("solves").clone();
    assert_eq!(sol.status, Some(QpStatus::Solved), "{backend:?}");
    sol
}

/// Largest input difference between two solutions.
fn input_difference(a: &OcpSolution, b: &OcpSolution) -> f64 {
    a.u.iter()
        .zip(&b.u)
        .map(|(x, y)| (x - y).amax())
        .fold(0.0, f64::max)
}

#[test]
fn same_minimiser_as_clarabel_with_and_without_half_spaces() {
    for (obstacles, full_r, velocity) in [
        (false, false, false),
        (true, false, false),
        (true, true, false),
        (true, false, true),
        (true, true, true),
    ] {
        let qp = staged_with(48, obstacles, full_r, velocity);
        let mut ric = RiccatiSolver::new(IpmSettings::default());
        let sol = ric.solve(&qp, None).expect("solves").clone();
        assert_eq!(sol.status, Some(QpStatus::Solved));
        // The solver's own residuals and the independent check agree that it converged.
        assert!(
            Tolerances::SOLVED.met(&sol.residuals),
            "{:?}",
            sol.residuals
        );
        let kkt = kkt_residuals(&qp, &sol);
        assert!(
            kkt.primal < 1e-6 && kkt.dual < 1e-6 && kkt.gap < 1e-8,
            "obstacles {obstacles}, full R {full_r}, velocity {velocity}: {kkt:?}"
        );
        let reference = clarabel_inputs(&qp);
        let worst = worst_difference(&qp, &sol, &reference);
        assert!(
            worst < 1e-5,
            "obstacles {obstacles}, full R {full_r}, velocity {velocity}: worst input difference {worst}"
        );
        // The crate's adapter hands the same problem to clarabel: same minimiser, and its
        // solution passes the same check.
        let sc = through_adapter(Backend::Clarabel, 200, 1e-4, &qp);
        let kc = kkt_residuals(&qp, &sc);
        assert!(kc.primal < 1e-6 && kc.dual < 1e-5, "clarabel: {kc:?}");
        let worst_adapter = input_difference(&sc, &sol);
        assert!(worst_adapter < 1e-4, "adapter: {worst_adapter}");
        if obstacles {
            // The pillar's half-space binds: the plan bends round it.
            assert!(
                sol.u.iter().any(|u| u[1].abs() > 1e-3),
                "the plan should steer"
            );
        }
        if !velocity {
            continue;
        }
        // The velocity rows bind: the cap holds the plan at 0.4 m/s (without it, it flies
        // faster), and the barrier row has a multiplier.
        let vx_max = sol.x.iter().map(|x| x[3]).fold(f64::MIN, f64::max);
        let mut without = qp.clone();
        for st in &mut without.states {
            st.soft.retain(|h| h.nv == Vector3::zeros());
        }
        let free = RiccatiSolver::new(IpmSettings::default())
            .solve(&without, None)
            .expect("solves")
            .x
            .iter()
            .map(|x| x[3])
            .fold(f64::MIN, f64::max);
        assert!(
            (vx_max - 0.4).abs() < 1e-4,
            "full R {full_r}: capped at {vx_max}"
        );
        assert!(free > 0.45, "uncapped {free}");
        let slack = sol.slack.iter().copied().fold(0.0, f64::max);
        assert!(slack < 1e-6, "the rows can be met exactly: {slack}");
        // Rows per stage: pillar, cap, barrier, wall, floor.
        let barrier = (0..48).map(|k| sol.lam_soft[5 * k + 2]).fold(0.0, f64::max);
        assert!(
            barrier > 1e-3,
            "the barrier row binds somewhere: λ {barrier}"
        );
        // Warm-started from the solution shifted one stage (what the MPC hands it), riccati
        // converges to the same inputs.
        let shifted: Vec<Vector3<f64>> = (0..48).map(|k| sol.u[(k + 1).min(47)]).collect();
        let warm = RiccatiSolver::new(IpmSettings::default())
            .solve(&qp, Some(&shifted))
            .expect("solves")
            .clone();
        assert_eq!(warm.status, Some(QpStatus::Solved));
        let kw = kkt_residuals(&qp, &warm);
        assert!(kw.primal < 1e-6 && kw.dual < 1e-6, "warm: {kw:?}");
        let worst_warm = input_difference(&warm, &sol);
        assert!(worst_warm < 1e-4, "warm start: {worst_warm}");
        // OSQP through the adapter, when built: the same minimiser to its tolerance.
        #[cfg(feature = "osqp")]
        {
            let so = through_adapter(Backend::Osqp, 20_000, 1e-6, &qp);
            let ko = kkt_residuals(&qp, &so);
            assert!(ko.primal < 1e-3 && ko.dual < 1e-2, "osqp: {ko:?}");
            let worst_osqp = input_difference(&so, &sol);
            assert!(worst_osqp < 1e-3, "osqp: {worst_osqp}");
        }
    }
}

#[test]
fn iteration_limits_give_almost_solved_or_max_iterations_honestly() {
    let qp = staged(48, true, false);
    let mut seen = Vec::new();
    for max_iter in 1..=30 {
        let mut ric = RiccatiSolver::new(IpmSettings {
            max_iter,
            cold_retry: false,
            ..IpmSettings::default()
        });
        let sol = ric.solve(&qp, None).expect("solves").clone();
        let status = sol.status.expect("status");
        let kkt = kkt_residuals(&qp, &sol);
        // What the status claims, the independent residuals confirm (to rounding).
        let loose = |t: Tolerances| Tolerances {
            primal: t.primal * 10.0,
            dual: t.dual * 10.0,
            gap: t.gap * 10.0,
        };
        match status {
            QpStatus::Solved => assert!(loose(Tolerances::SOLVED).met(&kkt), "{kkt:?}"),
            QpStatus::AlmostSolved => {
                assert!(loose(Tolerances::ALMOST).met(&kkt), "{kkt:?}");
                assert!(!Tolerances::SOLVED.met(&sol.residuals));
            }
            QpStatus::MaxIterations => assert!(!Tolerances::ALMOST.met(&sol.residuals)),
            other => panic!("{other:?} at max_iter {max_iter}"),
        }
        assert!(sol.iterations <= max_iter);
        seen.push(status);
    }
    assert_eq!(seen[0], QpStatus::MaxIterations);
    assert!(seen.contains(&QpStatus::AlmostSolved), "{seen:?}");
    assert_eq!(seen.last(), Some(&QpStatus::Solved), "{seen:?}");
    // Once solved, always solved: more iterations are never worse.
    let first = seen
        .iter()
        .position(|s| *s == QpStatus::Solved)
        .expect("solved");
    assert!(
        seen[first..].iter().all(|s| *s == QpStatus::Solved),
        "{seen:?}"
    );
}

#[test]
fn an_mpc_whose_solver_gives_up_keeps_the_shifted_plan() {
    let world = common::empty_world();
    let vehicle = Vehicle::cf2x();
    let goal = Hover {
        pos: Vector3::new(0.5, 0.0, 1.0),
        duration: 10.0,
    };
    let mut good = Mpc::new(
        &MpcConfig::default(),
        &vehicle,
        world.clone(),
        vec![],
        &PredictionConfig::default(),
    )
    .expect("builds");
    let s0 = State::at_rest(Vector3::new(0.0, 0.0, 1.0));
    good.step(0.0, &s0, &goal).expect("step");
    let mut capped = Mpc::new(
        &MpcConfig {
            max_iter: 1,
            ..MpcConfig::default()
        },
        &vehicle,
        world,
        vec![],
        &PredictionConfig::default(),
    )
    .expect("builds");
    let out = capped.step(0.0, &s0, &goal).expect("step");
    assert_eq!(out.status, SolveStatus::MaxIterations);
    assert!(out.status.is_fallback());
    assert_eq!(capped.fallbacks(), 1);
    // No plan yet: hover inputs, the prediction rolled out from the measurement.
    assert_eq!(out.u, [0.0; 3]);
    assert!(capped
        .predicted_path()
        .iter()
        .all(|p| (p - s0.pos_world).norm() < 1e-12));
}

#[test]
fn mpc_steps_agree_with_clarabel_past_obstacles() {
    // States met while the MPC holds a point behind a pillar it started in front of.
    let world = pillar_and_box();
    let vehicle = Vehicle::cf2x();
    let goal = Hover {
        pos: Vector3::new(1.2, 0.0, 1.0),
        duration: 10.0,
    };
    // Two MPCs, one per backend, fed the same flown states: both warm-started from their own
    // previous plans (the path every in-flight step takes), they must keep choosing the same input.
    let mpc = |backend| {
        let cfg = MpcConfig {
            backend,
            ..MpcConfig::default()
        };
        Mpc::new(
            &cfg,
            &vehicle,
            world.clone(),
            vec![],
            &PredictionConfig::default(),
        )
        .expect("builds")
    };
    let (mut ric, mut cla) = (mpc(Backend::Riccati), mpc(Backend::Clarabel));
    let mut checked = 0;
    let mut active = 0;
    common::fly_in(
        &world,
        common::controller(ControllerKind::Mpc, world.clone()),
        Arc::new(goal),
        State::at_rest(Vector3::new(-0.2, 0.0, 1.0)),
        4.0,
        PlantConfig::default(),
        |tick| {
            let (t, state) = (tick.t, tick.state);
            if tick.cmd.solve.is_some() {
                let a = ric.step(t, state, &goal).expect("step");
                let b = cla.step(t, state, &goal).expect("step");
                assert_eq!(a.status, b.status, "t = {t:.2}");
                let d = (0..3).map(|j| (a.u[j] - b.u[j]).abs()).fold(0.0, f64::max);
                assert!(d < 1e-3, "t = {t:.2}: u {:?} vs {:?}", a.u, b.u);
                checked += 1;
                active += usize::from(ric.active_half_spaces() > 0);
            }
        },
    );
    assert!(checked >= 190, "{checked}");
    assert!(
        active >= 1,
        "some compared steps should have active half-spaces"
    );
}
