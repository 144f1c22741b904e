//! Path simplification (OMPL's path simplifier role), deterministic. A pass densifies the path (a
//! candidate waypoint every [`SHORTCUT_SPACING`], so shortcuts may start and end mid-segment) and
//! keeps the shortest chain of candidates, in path order, whose straight links are valid (dynamic
//! programming over the visibility of the candidates: O(n²) exact segment checks). Passes repeat
//! while they shorten the path by more than [`MIN_GAIN`], at most [`MAX_PASSES`] times. After each
//! pass the corners are relaxed: each interior waypoint moves toward the midpoint of its
//! neighbours, wholly or along one axis, by the largest of 1, 1/2, 1/4, 1/8 of the way that keeps
//! both links valid and shortens them, so corners slide along obstacle edges toward the taut path.

use nalgebra::Vector3;
use quadnav_core::Path;

use crate::smooth::densify;
use crate::validity::Validity;

/// Spacing of the candidate waypoints of a pass, m (widened so a pass has at most
/// [`MAX_CANDIDATES`]).
pub const SHORTCUT_SPACING: f64 = 0.2;
/// Most candidates in one pass (bounds the O(n²) checks).
pub const MAX_CANDIDATES: usize = 300;
/// Most passes.
pub const MAX_PASSES: usize = 10;
/// A pass that gains less than this fraction of the length ends the shortcutting.
pub const MIN_GAIN: f64 = 1e-5;

/// Relaxation sweeps after each pass.
pub const RELAX_SWEEPS: usize = 50;
/// A relaxation move must shorten the two links by more than this, m.
const RELAX_MIN_GAIN: f64 = 1e-6;
/// Step fractions tried by the relaxation.
const RELAX_STEPS: [f64; 4] = [1.0, 0.5, 0.25, 0.125];

/// Moves interior waypoints toward their neighbours' midpoints (whole, or one axis at a time so
/// a corner can slide along an obstacle edge) while both links stay valid and get shorter.
fn relax(p: &mut [Vector3<f64>], validity: &dyn Validity) {
    let local =
        |a: &Vector3<f64>, x: &Vector3<f64>, b: &Vector3<f64>| (x - a).norm() + (b - x).norm();
    for _ in 0..RELAX_SWEEPS {
        let mut moved = false;
        for i in 1..p.len().saturating_sub(1) {
            let (a, b) = (p[i - 1], p[i + 1]);
            let target = 0.5 * (a + b);
            let full = target - p[i];
            let dirs = [
                full,
                Vector3::x() * full.x,
                Vector3::y() * full.y,
                Vector3::z() * full.z,
            ];
            'dirs: for dir in dirs {
                for f in RELAX_STEPS {
                    let cand = p[i] + dir * f;
                    if local(&a, &cand, &b) < local(&a, &p[i], &b) - RELAX_MIN_GAIN
                        && validity.segment_valid(&a, &cand)
                        && validity.segment_valid(&cand, &b)
                    {
                        p[i] = cand;
                        moved = true;
                        break 'dirs;
                    }
                }
            }
        }
        if !moved {
            break;
        }
    }
}

/// The shortest valid chain through the candidates `p` in order (consecutive candidates are
/// assumed linked validly, as segments of the input path).
fn shortest_chain(p: &[Vector3<f64>], validity: &dyn Validity) -> Path {
    let n = p.len();
    let mut cost = vec![f64::INFINITY; n];
    let mut prev = vec![0; n];
    cost[0] = 0.0;
    for j in 1..n {
        cost[j] = cost[j - 1] + (p[j] - p[j - 1]).norm();
        prev[j] = j - 1;
        for i in 0..j - 1 {
            let c = cost[i] + (p[j] - p[i]).norm();
            if c < cost[j] && validity.segment_valid(&p[i], &p[j]) {
                cost[j] = c;
                prev[j] = i;
            }
        }
    }
    let mut out = vec![p[n - 1]];
    let mut k = n - 1;
    while k != 0 {
        k = prev[k];
        out.push(p[k]);
    }
    out.reverse();
    Path::new(out)
}

/// A long raw path (a tree grown with a tiny step has one vertex per step) first thinned
/// greedily: from each kept vertex, the farthest later vertex it sees, found by doubling the jump
/// and then halving back (O(log n) checks per kept vertex, not O(n²)); every kept link is checked.
fn thin(points: &[Vector3<f64>], validity: &dyn Validity) -> Vec<Vector3<f64>> {
    let n = points.len();
    let mut out = vec![points[0]];
    let mut i = 0;
    while i + 1 < n {
        let mut good = 1;
        let mut jump = 2;
        while i + jump < n && validity.segment_valid(&points[i], &points[i + jump]) {
            good = jump;
            jump *= 2;
        }
        let mut bad = jump.min(n - i);
        while bad - good > 1 {
            let mid = good + (bad - good) / 2;
            if validity.segment_valid(&points[i], &points[i + mid]) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        i += good;
        out.push(points[i]);
    }
    out
}

/// The shortcut path: same ends, never longer, every segment valid when `path`'s were.
pub fn shortcut(path: &Path, validity: &dyn Validity) -> Path {
    if path.points.len() <= 2 {
        return path.clone();
    }
    let mut best = if path.points.len() > MAX_CANDIDATES {
        Path::new(thin(&path.points, validity))
    } else {
        path.clone()
    };
    for _ in 0..MAX_PASSES {
        let spacing = SHORTCUT_SPACING.max(best.length() / MAX_CANDIDATES as f64);
        let mut next = shortest_chain(&densify(&best.points, spacing), validity);
        relax(&mut next.points, validity);
        let gain = best.length() - next.length();
        if gain > 0.0 {
            best = next;
        }
        if gain <= MIN_GAIN * best.length() {
            break;
        }
    }
    best
}
