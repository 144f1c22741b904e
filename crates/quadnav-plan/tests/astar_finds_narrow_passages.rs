//! Grid A* is complete down to passages narrower than its cells: a wall whose only gap is 4 cm
//! wide after inflation (the paper's grid, which blocks every cell an obstacle touches, has no
//! free cell in it at 0.1 m) is crossed, through cells that touch the wall but whose centres are
//! valid, with every such edge checked exactly, or on a refined grid.

use quadnav_core::nalgebra::Vector3;
use quadnav_core::Aabb;
use quadnav_plan::{
    BoxValidity, Budget, GridAstar, NamedBox, PlanProblem, PlanStatus, Planner, Validity,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A wall across x = 2 (0.1 m thick) from y = −1.5 to 1.5, with one gap of `free` metres of free
/// width (after inflation) centred at `y_gap`; boxes are given already inflated.
fn wall_with_gap(free: f64, y_gap: f64) -> Vec<NamedBox> {
    let lo = y_gap - free / 2.0;
    let hi = y_gap + free / 2.0;
    vec![
        NamedBox {
            name: "wall_a".into(),
            aabb: Aabb::new([1.95, -1.6, 0.0], [2.05, lo, 2.0]),
        },
        NamedBox {
            name: "wall_b".into(),
            aabb: Aabb::new([1.95, hi, 0.0], [2.05, 1.6, 2.0]),
        },
    ]
}

fn solve(free: f64, y_gap: f64, resolution: f64) -> (PlanStatus, Vec<Vector3<f64>>, BoxValidity) {
    let bounds = Aabb::new([0.0, -1.5, 0.2], [4.0, 1.5, 1.8]);
    let v = BoxValidity::new(bounds, wall_with_gap(free, y_gap), 0.16);
    let problem = PlanProblem {
        start: Vector3::new(0.5, 0.0, 1.0),
        goal: Vector3::new(3.5, 0.0, 1.0),
        bounds,
        budget: Budget {
            max_iterations: 2_000_000,
            time_limit: 30.0,
        },
    };
    let plan = GridAstar { resolution }
        .plan(&problem, &v, &mut ChaCha8Rng::seed_from_u64(0))
        .expect("valid problem");
    (plan.status, plan.path.points, v)
}

#[test]
fn a_gap_narrower_than_a_cell_is_found_and_the_path_is_valid() {
    // Gap centres placed off the cell centres and on them.
    for (free, y_gap) in [(0.04, 0.33), (0.04, 0.05), (0.12, -0.71), (0.02, 0.517)] {
        let (status, path, v) = solve(free, y_gap, 0.1);
        assert_eq!(status, PlanStatus::Exact, "gap {free} m at y = {y_gap}");
        assert!(
            path.windows(2).all(|w| v.segment_valid(&w[0], &w[1])),
            "gap {free} m at y = {y_gap}: invalid segment"
        );
        let crossing = path
            .windows(2)
            .find(|w| w[0].x <= 2.0 && w[1].x >= 2.0)
            .expect("crosses the wall");
        let f = (2.0 - crossing[0].x) / (crossing[1].x - crossing[0].x);
        let y = crossing[0].y + f * (crossing[1].y - crossing[0].y);
        assert!((y - y_gap).abs() <= free / 2.0 + 1e-9, "crossed at y = {y}");
    }
}

#[test]
fn a_closed_wall_is_reported_exhausted() {
    // The two halves overlap by 2 cm: no gap at all (touching faces would count as free).
    let (status, path, _) = solve(-0.02, 0.0, 0.1);
    assert_eq!(status, PlanStatus::Exhausted);
    assert!(path.is_empty());
}
