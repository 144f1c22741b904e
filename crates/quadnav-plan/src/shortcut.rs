//! Path simplification (OMPL's path simplifier role): deterministic greedy shortcutting. A pass
//! densifies the path (a waypoint every [`SHORTCUT_SPACING`]) so that shortcuts may start and end
//! mid-segment, then from each kept waypoint jumps to the farthest later waypoint reachable by
//! one valid straight segment. Passes repeat while they shorten the path by more than
//! [`MIN_GAIN`], at most [`MAX_PASSES`] times.

use quadnav_core::Path;

use crate::smooth::densify;
use crate::validity::Validity;

/// Spacing of the candidate waypoints of a pass, m.
pub const SHORTCUT_SPACING: f64 = 0.2;
/// Most passes.
pub const MAX_PASSES: usize = 4;
/// A pass that gains less than this fraction of the length ends the shortcutting.
pub const MIN_GAIN: f64 = 1e-3;

/// One greedy pass over the waypoints as given.
fn greedy(p: &[quadnav_core::nalgebra::Vector3<f64>], validity: &dyn Validity) -> Path {
    let mut out = vec![p[0]];
    let mut i = 0;
    while i + 1 < p.len() {
        // The next waypoint is always reachable (a segment of the input path).
        let j = (i + 2..p.len()).rev().find(|&j| validity.segment_valid(&p[i], &p[j])).unwrap_or(i + 1);
        out.push(p[j]);
        i = j;
    }
    Path::new(out)
}

/// The shortcut path: same ends, never longer, every segment valid when `path`'s were.
/// Deterministic (no randomness).
pub fn shortcut(path: &Path, validity: &dyn Validity) -> Path {
    if path.points.len() <= 2 {
        return path.clone();
    }
    let mut best = greedy(&path.points, validity);
    for _ in 0..MAX_PASSES {
        let next = greedy(&densify(&best.points, SHORTCUT_SPACING), validity);
        let gain = best.length() - next.length();
        if gain <= MIN_GAIN * best.length() {
            if gain > 0.0 {
                best = next;
            }
            break;
        }
        best = next;
    }
    best
}
