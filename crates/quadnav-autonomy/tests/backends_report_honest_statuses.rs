//! A backend that says `Solved` has solved: on the MPC problems of a flight past a pillar and a
//! box (half-spaces active), replayed in order and warm-started as the MPC runs them, every
//! `Solved` first input is within 1e-3 of the exact one (Clarabel from a cold start, its KKT
//! residuals checked independently against [`REFERENCE`]); a solve short of that must say
//! `AlmostSolved` (or worse). The figures per backend are printed.
mod common;

use common::*;
use quadnav_control::qp::ocp::{kkt_residuals, OcpQp, OcpSolver, QpStatus, Tolerances};
use quadnav_control::qp::riccati::{IpmSettings, RiccatiSolver};
use quadnav_control::qp::sparse::SparseOcp;
use quadnav_control::qp::QpSettings;
use quadnav_control::Backend;
use quadnav_core::nalgebra::Vector3;

/// What the reference solve must meet, on the independent KKT residuals: feasibility and
/// stationarity a hundred times tighter than `Solved` (an interior point stops on its duality
/// gap, so the mean complementarity is left at 1e-6).
const REFERENCE: Tolerances = Tolerances {
    primal: 1e-8,
    dual: 1e-8,
    gap: 1e-6,
};

/// The first input of the exact solution.
fn exact_u0(qp: &OcpQp) -> Vector3<f64> {
    let mut clarabel = SparseOcp::new(
        Backend::Clarabel,
        QpSettings {
            max_iter: 200,
            eps: 1e-9,
        },
    );
    let sol = clarabel.solve(qp, None).expect("set up");
    assert_eq!(sol.status, Some(QpStatus::Solved));
    let r = kkt_residuals(qp, sol);
    assert!(REFERENCE.met(&r), "the reference is not exact: {r:?}");
    sol.u[0]
}

/// Replays `qps` in order through `solver`, each warm-started from the previous solution shifted
/// one stage; returns (solved, almost solved, worst u₀ error of a `Solved` one, worst of an
/// `AlmostSolved` one).
fn replay(
    solver: &mut dyn OcpSolver,
    qps: &[OcpQp],
    exact: &[Vector3<f64>],
) -> (usize, usize, f64, f64) {
    let (mut solved, mut almost, mut worst_solved, mut worst_almost) = (0, 0, 0.0f64, 0.0f64);
    let mut guess: Option<Vec<Vector3<f64>>> = None;
    for (qp, u0) in qps.iter().zip(exact) {
        let sol = solver.solve(qp, guess.as_deref()).expect("set up");
        let err = (sol.u[0] - u0).amax();
        match sol.status {
            Some(QpStatus::Solved) => {
                solved += 1;
                worst_solved = worst_solved.max(err);
            }
            Some(QpStatus::AlmostSolved) => {
                almost += 1;
                worst_almost = worst_almost.max(err);
            }
            _ => {}
        }
        let mut g = sol.u[1..].to_vec();
        g.push(*sol.u.last().expect("a horizon"));
        guess = Some(g);
    }
    (solved, almost, worst_solved, worst_almost)
}

fn backends() -> Vec<(&'static str, Box<dyn OcpSolver>)> {
    #[cfg_attr(not(feature = "osqp"), allow(unused_mut))]
    let mut out: Vec<(&'static str, Box<dyn OcpSolver>)> = vec![
        (
            "riccati",
            Box::new(RiccatiSolver::new(IpmSettings::default())),
        ),
        (
            "clarabel",
            Box::new(SparseOcp::new(
                Backend::Clarabel,
                QpSettings {
                    max_iter: 200,
                    eps: 1e-4,
                },
            )),
        ),
    ];
    #[cfg(feature = "osqp")]
    out.push((
        "osqp",
        Box::new(SparseOcp::new(
            Backend::Osqp,
            QpSettings {
                max_iter: 2000,
                eps: 1e-4,
            },
        )),
    ));
    out
}

#[test]
fn a_solved_first_input_is_the_exact_one() {
    let qps = qps_past_a_pillar(1);
    assert!(qps.len() >= 150, "{} problems", qps.len());
    let exact: Vec<Vector3<f64>> = qps.iter().map(exact_u0).collect();
    for (name, mut solver) in backends() {
        let (solved, almost, worst_solved, worst_almost) = replay(solver.as_mut(), &qps, &exact);
        println!(
            "{name}: {solved} solved (worst |Δu₀| {worst_solved:.2e}), {almost} almost solved (worst {worst_almost:.2e}) of {}",
            qps.len()
        );
        assert!(
            worst_solved <= 1e-3,
            "{name} says solved with u₀ {worst_solved:.3e} from the exact one"
        );
        assert!(
            solved + almost > qps.len() * 9 / 10,
            "{name}: too few usable"
        );
    }
}
