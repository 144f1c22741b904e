//! Obstacles as soft half-spaces (paper eq. 6): for each selected obstacle i and horizon step k,
//! the plane through the point of the obstacle (static ones where they stand, observed ones
//! where the [`super::predict::Predictor`] puts them at t + k·dt) nearest to the linearisation
//! point p̄_k, with normal pointing from the obstacle to p̄_k,
//! pushed out by the inflation radius. For a convex obstacle the plane supports it, so
//! nᵀp_k ≥ b always keeps a sphere of the inflation radius around p_k off the obstacle.

use nalgebra::{Vector2, Vector3};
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

/// Most observed obstacles one stage groups: every obstacle slot the MPC can have.
const MAX_MEMBERS: usize = crate::config::MAX_OBSTACLES;

/// An observed obstacle of one stage as the grouping sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Member {
    /// Index into the predictor's tracked obstacles.
    pub(crate) tracked: usize,
    /// Predicted centre, m.
    pub(crate) center: Vector3<f64>,
    /// Inflation of its half-space, m.
    pub(crate) inflate: f64,
}

/// Makes observed obstacles standing or moving close together one obstacle (one stage), in place:
/// `planes[i]` is slot i's half-space from [`half_space_at`], `members[i]` its observed
/// obstacle. Two of them whose horizontal footprints leave less than `gap` (m) between them,
/// edge to edge, are in one group (transitively); a lone one keeps its plane. A footprint is the
/// circle of the larger horizontal half-extent: exact for an upright cylinder (a person), a
/// box's bounding circle. Each group gets one horizontal normal: from the nearest point of the
/// convex hull of its members' centres to `p_bar` or, where `p_bar` is inside that hull (between
/// them), the outward normal of the hull's nearest edge; each member's plane becomes its
/// half-space linearised 100 m out along that normal (for a round shape the supporting plane
/// with that normal; for a box within |he|/100 rad of it), inflated as before. Together they
/// support the group's hull: the plan may pass the group but not thread the gap between two of
/// its members, which constant-velocity prediction can show open while its members close it.
/// Only mostly horizontal planes take part.
pub(crate) fn group_planes(
    planes: &mut [HalfSpace],
    members: &[Option<Member>],
    tracked: &[quadnav_core::observe::Tracked],
    p_bar: &Vector3<f64>,
    gap: f64,
) {
    let radius = |m: &Member| {
        let he = tracked[m.tracked].silhouette.half_extents();
        he.x.max(he.y)
    };
    // The members that take part: (slot, member).
    let mut parts: [(usize, Member); MAX_MEMBERS] = [(0, Member::default()); MAX_MEMBERS];
    let mut count = 0;
    for (i, (hs, m)) in planes.iter().zip(members).enumerate() {
        let Some(m) = m else { continue };
        // (Written so that a NaN normal takes no part.)
        if count < MAX_MEMBERS && hs.obstacle.is_some() && hs.normal.z.abs() <= 0.5 {
            parts[count] = (i, *m);
            count += 1;
        }
    }
    let parts = &parts[..count];
    // Groups by union-find over "less than `gap` apart".
    let mut group: [usize; MAX_MEMBERS] = std::array::from_fn(|j| j);
    fn root(group: &mut [usize], mut j: usize) -> usize {
        while group[j] != j {
            group[j] = group[group[j]];
            j = group[j];
        }
        j
    }
    for a in 0..count {
        for b in a + 1..count {
            let (ma, mb) = (&parts[a].1, &parts[b].1);
            let apart = (ma.center - mb.center).xy().norm() - radius(ma) - radius(mb);
            if apart < gap {
                let (ra, rb) = (root(&mut group, a), root(&mut group, b));
                group[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let far = |m: &Member| 100.0 + tracked[m.tracked].silhouette.half_extents().norm();
    for g in 0..count {
        if root(&mut group, g) != g {
            continue;
        }
        let mut centers = [Vector2::zeros(); MAX_MEMBERS];
        let mut slots = [0usize; MAX_MEMBERS];
        let mut size = 0;
        for (j, part) in parts.iter().enumerate() {
            if root(&mut group, j) == g {
                centers[size] = part.1.center.xy();
                slots[size] = j;
                size += 1;
            }
        }
        if size < 2 {
            continue;
        }
        let Some(n) = hull_normal(&mut centers[..size], &p_bar.xy()) else {
            continue;
        };
        let n = Vector3::new(n.x, n.y, 0.0);
        for &j in &slots[..size] {
            let (slot, m) = parts[j];
            let shape = &tracked[m.tracked].silhouette;
            let id = planes[slot].obstacle.unwrap_or(usize::MAX);
            planes[slot] =
                half_space_at(id, shape, &m.center, &(m.center + n * far(&m)), m.inflate);
        }
    }
}

/// The unit normal from the convex hull of `points` (reordered in place) to `p`: from the
/// hull's nearest point, or, with `p` inside the hull, the outward normal of its nearest edge.
/// `None` for fewer than two points, points that all coincide, or a value that is not finite.
fn hull_normal(points: &mut [Vector2<f64>], p: &Vector2<f64>) -> Option<Vector2<f64>> {
    if points.len() < 2 {
        return None;
    }
    if points.iter().any(|q| !q.iter().all(|v| v.is_finite())) || !p.iter().all(|v| v.is_finite()) {
        return None;
    }
    // Andrew's monotone chain: the hull counter-clockwise, collinear points dropped.
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull = [Vector2::zeros(); 2 * MAX_MEMBERS];
    let mut h = 0;
    for pass in 0..2 {
        let start = h;
        for i in 0..points.len() {
            let q = if pass == 0 {
                points[i]
            } else {
                points[points.len() - 1 - i]
            };
            while h >= start + 2 && cross(&hull[h - 2], &hull[h - 1], &q) <= 0.0 {
                h -= 1;
            }
            hull[h] = q;
            h += 1;
        }
        // The last point of each chain is the first of the other.
        h -= 1;
    }
    let hull = &hull[..h];
    if h < 2 {
        return None;
    }
    // Nearest boundary point, and whether p is inside every edge.
    let mut inside = true;
    let (mut best, mut best_d, mut best_edge) = (Vector2::zeros(), f64::INFINITY, 0);
    for e in 0..h {
        let (a, b) = (hull[e], hull[(e + 1) % h]);
        let ab = b - a;
        let len2 = ab.norm_squared();
        if len2 <= NORMAL_EPS * NORMAL_EPS {
            continue;
        }
        if cross(&a, &b, p) < 0.0 {
            inside = false;
        }
        let s = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
        let q = a + ab * s;
        let d = (p - q).norm();
        if d < best_d {
            (best, best_d, best_edge) = (q, d, e);
        }
    }
    if !best_d.is_finite() {
        // Every edge degenerate: the points coincide.
        return None;
    }
    // (A hull of two points is a segment: nothing is inside it.)
    if (!inside || h == 2) && best_d > NORMAL_EPS {
        return Some((p - best) / best_d);
    }
    // Inside (between the members): out through the nearest edge (counter-clockwise hull, so
    // its outward normal is the edge direction turned clockwise).
    let ab = hull[(best_edge + 1) % h] - hull[best_edge];
    let norm = ab.norm();
    (norm > NORMAL_EPS).then(|| Vector2::new(ab.y, -ab.x) / norm)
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
