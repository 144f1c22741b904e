//! The crowd's plane geometry: wall rectangles, keeping a person out of them and inside its
//! region, whether a wall blocks a straight walk, and the detour round it.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::CrowdParams;

type V2 = Vector2<f64>;

/// An axis-aligned wall rectangle in the x–y plane, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall2 {
    /// Lower-left corner.
    pub min: [f64; 2],
    /// Upper-right corner.
    pub max: [f64; 2],
}

impl Wall2 {
    /// The rectangle spanned by `min` and `max`.
    pub fn new(min: [f64; 2], max: [f64; 2]) -> Self {
        Self { min, max }
    }

    /// The point of the rectangle nearest to `p` (`p` itself when inside).
    pub fn nearest_point(&self, p: [f64; 2]) -> [f64; 2] {
        [
            p[0].clamp(self.min[0], self.max[0]),
            p[1].clamp(self.min[1], self.max[1]),
        ]
    }

    /// Distance from `p` to the rectangle (0 inside).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.distance_squared(p).sqrt()
    }

    fn distance_squared(&self, p: [f64; 2]) -> f64 {
        let q = self.nearest_point(p);
        let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
        dx * dx + dy * dy
    }

    /// Whether `p` is strictly inside the rectangle.
    pub fn contains_strictly(&self, p: [f64; 2]) -> bool {
        p[0] > self.min[0] && p[0] < self.max[0] && p[1] > self.min[1] && p[1] < self.max[1]
    }

    fn min_v(&self) -> V2 {
        V2::new(self.min[0], self.min[1])
    }

    fn max_v(&self) -> V2 {
        V2::new(self.max[0], self.max[1])
    }
}

/// Pushes the disc (`p`, `r`) out of `wall` along the nearest-point normal and removes the
/// inward velocity component; returns whether it moved.
pub(super) fn push_out_of_wall(p: &mut V2, v: &mut V2, r: f64, wall: &Wall2) -> bool {
    let (lo, hi) = (wall.min_v(), wall.max_v());
    let q = V2::new(p.x.clamp(lo.x, hi.x), p.y.clamp(lo.y, hi.y));
    let d = *p - q;
    let dist2 = d.norm_squared();
    if dist2 >= r * r {
        return false;
    }
    let dist = dist2.sqrt();
    let n = if dist > 1e-12 {
        let n = d / dist;
        *p = q + n * r;
        n
    } else {
        // Centre inside: leave through the nearest face.
        let faces = [
            (p.x - lo.x, V2::new(-1.0, 0.0)),
            (hi.x - p.x, V2::new(1.0, 0.0)),
            (p.y - lo.y, V2::new(0.0, -1.0)),
            (hi.y - p.y, V2::new(0.0, 1.0)),
        ];
        let mut best = faces[0];
        for f in &faces[1..] {
            if f.0 < best.0 {
                best = *f;
            }
        }
        let n = best.1;
        if n.x < 0.0 {
            p.x = lo.x - r;
        } else if n.x > 0.0 {
            p.x = hi.x + r;
        } else if n.y < 0.0 {
            p.y = lo.y - r;
        } else {
            p.y = hi.y + r;
        }
        n
    };
    let vn = v.dot(&n);
    if vn < 0.0 {
        *v -= n * vn;
    }
    true
}

/// Keeps `p` inside [lo, hi] (per axis), zeroing the outward velocity; returns whether it moved.
pub(super) fn clamp_into(p: &mut V2, v: &mut V2, lo: V2, hi: V2) -> bool {
    let mut moved = false;
    for k in 0..2 {
        if lo[k] > hi[k] {
            let mid = 0.5 * (lo[k] + hi[k]);
            if p[k] != mid {
                p[k] = mid;
                v[k] = 0.0;
                moved = true;
            }
        } else if p[k] < lo[k] {
            p[k] = lo[k];
            v[k] = v[k].max(0.0);
            moved = true;
        } else if p[k] > hi[k] {
            p[k] = hi[k];
            v[k] = v[k].min(0.0);
            moved = true;
        }
    }
    moved
}

/// Entry parameter in [0, 1] of the segment `a`→`b` into the rectangle [`lo`, `hi`], if it
/// meets it (slab method).
pub(super) fn segment_hits(a: V2, b: V2, lo: V2, hi: V2) -> Option<f64> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for k in 0..2 {
        if d[k].abs() < 1e-12 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return None;
            }
        } else {
            let (u, w) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
            t0 = t0.max(u.min(w));
            t1 = t1.min(u.max(w));
            if t0 > t1 {
                return None;
            }
        }
    }
    Some(t0)
}

/// Margin by which `wall` is inflated for the line-of-sight test from `a` to `b`: the radius
/// plus 5 cm, or nothing when an end is already that close (hugging a wall, or a goal beside
/// one), so that only a segment crossing the wall itself counts as blocked there.
pub(super) fn sight_margin(a: V2, b: V2, r: f64, wall: &Wall2) -> f64 {
    let m = r + 0.05;
    let near = |p: V2| wall.distance_squared([p.x, p.y]) < m * m;
    if near(a) || near(b) {
        0.0
    } else {
        m
    }
}

pub(super) fn blocks(a: V2, b: V2, r: f64, wall: &Wall2) -> Option<f64> {
    let m = r + 0.05;
    // The raw rectangle is inside the inflated one: test that first, it is usually clear.
    let t = segment_hits(
        a,
        b,
        wall.min_v().add_scalar(-m),
        wall.max_v().add_scalar(m),
    )?;
    if sight_margin(a, b, r, wall) == m {
        Some(t)
    } else {
        segment_hits(a, b, wall.min_v(), wall.max_v())
    }
}

/// Where a person at `p` heading for `goal` aims: `goal` itself when the straight line is clear
/// of walls; otherwise the next corner of the shortest way around the first blocking wall,
/// going round its corners (inflated by radius + clearance, inside [`lo_ok`, `hi_ok`] and clear
/// of other walls) one way or the other until the goal is in sight. Helbing & Molnár (1995)
/// route pedestrians along polygons of such edges; this is a local version of it that handles
/// isolated convex obstacles (one wall at a time), not mazes.
pub(super) fn detour_target(
    p: V2,
    goal: V2,
    r: f64,
    walls: &[Wall2],
    lo_ok: V2,
    hi_ok: V2,
    prm: &CrowdParams,
) -> V2 {
    let mut first: Option<(f64, usize)> = None;
    for (j, w) in walls.iter().enumerate() {
        if let Some(t) = blocks(p, goal, r, w) {
            if first.is_none_or(|(t0, _)| t < t0) {
                first = Some((t, j));
            }
        }
    }
    let Some((_, j)) = first else {
        return goal;
    };
    let w = &walls[j];
    let c = r + prm.detour_clearance_m;
    let (lo, hi) = (w.min_v().add_scalar(-c), w.max_v().add_scalar(c));
    // Counter-clockwise.
    let corners = [lo, V2::new(hi.x, lo.y), hi, V2::new(lo.x, hi.y)];
    let usable = corners.map(|k| {
        k.x >= lo_ok.x
            && k.x <= hi_ok.x
            && k.y >= lo_ok.y
            && k.y <= hi_ok.y
            && walls
                .iter()
                .all(|o| o.distance_squared([k.x, k.y]) >= r * r)
    });
    // A corner this close counts as reached: aim at the next one.
    let reach = 0.5 * prm.detour_clearance_m;
    let mut best: Option<(f64, V2)> = None;
    for s in 0..4 {
        if !usable[s] || blocks(p, corners[s], r, w).is_some() {
            continue;
        }
        for dir in [1, 3] {
            let mut cost = (corners[s] - p).norm();
            let mut k = s;
            let mut path = [s; 4];
            for len in 1..=4 {
                if blocks(corners[k], goal, r, w).is_none() {
                    cost += (goal - corners[k]).norm();
                    let aim = if (corners[s] - p).norm() > reach {
                        corners[s]
                    } else if len > 1 {
                        corners[path[1]]
                    } else {
                        goal
                    };
                    if best.is_none_or(|(c0, _)| cost < c0) {
                        best = Some((cost, aim));
                    }
                    break;
                }
                if len == 4 {
                    break;
                }
                let next = (k + dir) % 4;
                if !usable[next] {
                    break;
                }
                cost += (corners[next] - corners[k]).norm();
                path[len] = next;
                k = next;
            }
        }
    }
    best.map_or(goal, |(_, k)| k)
}
