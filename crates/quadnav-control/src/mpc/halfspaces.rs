//! Obstacles as soft half-spaces (paper eq. 6): for each selected obstacle i and horizon step k,
//! the plane through the point of the obstacle (at time t + k·dt, moving ones along their motion
//! law) nearest to the linearisation point p̄_k, with normal pointing from the obstacle to p̄_k,
//! pushed out by the inflation radius. For a convex obstacle the plane supports it, so
//! nᵀp_k ≥ b always keeps a sphere of the inflation radius around p_k off the obstacle.

use nalgebra::Vector3;
use quadnav_core::World;

/// Below this distance (m) the nearest-point direction is numerically meaningless; the normal
/// then points from the obstacle's centre to p̄_k.
const NORMAL_EPS: f64 = 1e-9;

/// One half-space nᵀp ≥ offset on a predicted position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSpace {
    /// The obstacle (index into `World::obstacles()`), `None` for an unused slot.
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

/// Fills `selected` with the nearest `selected.len()` obstacles (ties by index) whose signed
/// distance to any of the sample points (p̄_0 at t, p̄_{N/2} and p̄_N at their times) is within
/// `range` (m); the rest of the slots get `None`. `candidates` is scratch space.
pub(crate) fn select_obstacles(
    world: &World,
    t: f64,
    dt: f64,
    lin: &[Vector3<f64>],
    range: f64,
    candidates: &mut Vec<(f64, usize)>,
    selected: &mut [Option<usize>],
) {
    candidates.clear();
    let Some(n) = lin.len().checked_sub(1) else {
        selected.iter_mut().for_each(|s| *s = None);
        return;
    };
    let samples = [0, n / 2, n];
    // Only obstacles whose box comes within `range` of a sample point can be within `range` of
    // it: the BVH of the fixed obstacles (and the few moving ones) gives those; each gets its
    // exact distance (the smallest over the samples) once.
    for &k in &samples {
        let p = lin[k];
        let cube = quadnav_core::Aabb::new(
            [p.x - range, p.y - range, p.z - range],
            [p.x + range, p.y + range, p.z + range],
        );
        world.any_obstacle_near(t + k as f64 * dt, &cube, |i| {
            candidates.push((f64::INFINITY, i));
            false
        });
    }
    candidates.sort_unstable_by_key(|c| c.1);
    candidates.dedup_by_key(|c| c.1);
    for c in candidates.iter_mut() {
        c.0 = samples
            .iter()
            .map(|&k| world.point_distance(c.1, t + k as f64 * dt, &lin[k]))
            .fold(f64::INFINITY, f64::min);
    }
    candidates.retain(|c| c.0 <= range);
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (slot, s) in selected.iter_mut().enumerate() {
        *s = candidates.get(slot).map(|c| c.1);
    }
}

/// The half-space keeping p (m) off obstacle `i` at time `t` (s), linearised at `p_bar`,
/// inflated by `inflate` (m).
pub(crate) fn half_space(
    world: &World,
    i: usize,
    t: f64,
    p_bar: &Vector3<f64>,
    inflate: f64,
) -> HalfSpace {
    let proj = world.project_point(i, t, p_bar);
    let d = proj.point - p_bar;
    let dist = d.norm();
    let normal = if dist > NORMAL_EPS {
        if proj.inside {
            d / dist
        } else {
            -d / dist
        }
    } else {
        let c = p_bar - world.obstacle_position(i, t);
        if c.norm() > NORMAL_EPS {
            c.normalize()
        } else {
            Vector3::z()
        }
    };
    HalfSpace {
        obstacle: Some(i),
        normal,
        offset: normal.dot(&proj.point) + inflate,
    }
}
