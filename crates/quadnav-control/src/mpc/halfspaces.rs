//! Obstacles as soft half-spaces (paper eq. 6): for each selected obstacle i and horizon step k,
//! the plane through the point of the obstacle (static ones where they stand, observed ones
//! where the [`super::predict::Predictor`] puts them at t + k·dt) nearest to the linearisation
//! point p̄_k, with normal pointing from the obstacle to p̄_k,
//! pushed out by the inflation radius. For a convex obstacle the plane supports it, so
//! nᵀp_k ≥ b always keeps a sphere of the inflation radius around p_k off the obstacle.

use nalgebra::Vector3;
use quadnav_core::world::Projection;
use quadnav_core::{Obstacle, World};

/// Below this distance (m) the nearest-point direction is numerically meaningless; the normal
/// then points from the obstacle's centre to p̄_k.
const NORMAL_EPS: f64 = 1e-9;

/// One half-space nᵀp ≥ offset on a predicted position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSpace {
    /// The obstacle, `None` for an unused slot: index i < S into the MPC's static world's
    /// obstacles, or S + j for tracked obstacle j (see [`crate::Mpc::obstacle_name`]).
    pub obstacle: Option<usize>,
    /// Unit normal, world frame.
    pub normal: Vector3<f64>,
    /// Offset b, m (inflation included).
    pub offset: f64,
}

impl HalfSpace {
    /// An unused slot.
    pub const UNUSED: Self = Self {
        obstacle: None,
        normal: Vector3::new(0.0, 0.0, 0.0),
        offset: 0.0,
    };
}

/// Pushes onto `candidates` every static obstacle of `world` whose signed distance to any of
/// the sample points (p̄_0 at t, p̄_{N/2} and p̄_N) is within `range` (m), with that smallest
/// distance. `candidates` is cleared first.
pub(crate) fn static_candidates(
    world: &World,
    lin: &[Vector3<f64>],
    range: f64,
    candidates: &mut Vec<(f64, usize)>,
) {
    candidates.clear();
    let Some(n) = lin.len().checked_sub(1) else {
        return;
    };
    let samples = [0, n / 2, n];
    // Only obstacles whose box comes within `range` of a sample point can be within `range` of
    // it: the BVH of the fixed obstacles gives those; each gets its exact distance (the smallest
    // over the samples) once.
    for &k in &samples {
        let p = lin[k];
        let cube = quadnav_core::Aabb::new(
            [p.x - range, p.y - range, p.z - range],
            [p.x + range, p.y + range, p.z + range],
        );
        world.any_fixed_near(&cube, |i| {
            candidates.push((f64::INFINITY, i));
            false
        });
    }
    candidates.sort_unstable_by_key(|c| c.1);
    candidates.dedup_by_key(|c| c.1);
    for c in candidates.iter_mut() {
        c.0 = samples
            .iter()
            .map(|&k| world.point_distance(c.1, 0.0, &lin[k]))
            .fold(f64::INFINITY, f64::min);
    }
    candidates.retain(|c| c.0 <= range);
}

/// Fills `selected` with the nearest `selected.len()` candidates (ties by index); the rest of
/// the slots get `None`.
pub(crate) fn rank(candidates: &mut [(f64, usize)], selected: &mut [Option<usize>]) {
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (slot, s) in selected.iter_mut().enumerate() {
        *s = candidates.get(slot).map(|c| c.1);
    }
}

/// The half-space keeping p (m) off static obstacle `i`, linearised at `p_bar`, inflated by
/// `inflate` (m).
pub(crate) fn half_space(world: &World, i: usize, p_bar: &Vector3<f64>, inflate: f64) -> HalfSpace {
    let proj = world.project_point(i, 0.0, p_bar);
    supporting(i, proj, world.obstacle_position(i, 0.0), p_bar, inflate)
}

/// The half-space keeping p (m) off `shape` placed at `center` (a predicted obstacle, numbered
/// `id` in the MPC's slots), linearised at `p_bar`, inflated by `inflate` (m).
pub(crate) fn half_space_at(
    id: usize,
    shape: &Obstacle,
    center: &Vector3<f64>,
    p_bar: &Vector3<f64>,
    inflate: f64,
) -> HalfSpace {
    supporting(
        id,
        shape.project_point_at(center, p_bar),
        *center,
        p_bar,
        inflate,
    )
}

/// The plane through the projection `proj` of `p_bar`, normal from the obstacle to `p_bar`.
fn supporting(
    id: usize,
    proj: Projection,
    center: Vector3<f64>,
    p_bar: &Vector3<f64>,
    inflate: f64,
) -> HalfSpace {
    let d = proj.point - p_bar;
    let dist = d.norm();
    let normal = if dist > NORMAL_EPS {
        if proj.inside {
            d / dist
        } else {
            -d / dist
        }
    } else {
        let c = p_bar - center;
        if c.norm() > NORMAL_EPS {
            c.normalize()
        } else {
            Vector3::z()
        }
    };
    HalfSpace {
        obstacle: Some(id),
        normal,
        offset: normal.dot(&proj.point) + inflate,
    }
}
