//! Collision-safe smoothing (SPEC §6): PCHIP through the waypoints, then an exact check of the
//! smoothed curve. The curve is sampled densely (at most `sample_spacing` apart) and every
//! segment between consecutive samples is checked exactly against the inflated boxes. Where an
//! interval clips, the midpoint of its raw segment becomes a new knot and the curve is rebuilt
//! (PCHIP through collinear knots is straight, so the curve is drawn onto the raw segments);
//! after `max_rounds` rounds the straight raw segments are delivered instead. A clipping path is
//! never returned.

use nalgebra::Vector3;
use quadnav_core::Path;
use serde::{Deserialize, Serialize};

use crate::error::PlanError;
use crate::pchip::{dedup, Pchip};
use crate::validity::Validity;

/// What the smoother delivered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmoothingOutcome {
    /// The naive PCHIP curve was valid.
    Smooth,
    /// The naive curve clipped; subdividing the clipping intervals fixed it.
    Subdivided,
    /// Subdividing did not fix it: the straight raw segments were delivered.
    StraightFallback,
    /// Smoothing was switched off: the straight raw segments were delivered.
    Disabled,
}

/// The smoother's report.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothed {
    /// The delivered path as a dense polyline (samples at most `sample_spacing` apart), m.
    pub path: Path,
    /// The knots of the delivered curve (the raw waypoints plus inserted midpoints), m.
    pub knots: Vec<Vector3<f64>>,
    /// True when the naive PCHIP curve through the raw waypoints clipped an obstacle.
    pub naive_clipped: bool,
    /// Intervals of the naive curve that clipped.
    pub naive_clipping_intervals: usize,
    /// Midpoints inserted in total.
    pub midpoints_inserted: usize,
    /// What was delivered.
    pub outcome: SmoothingOutcome,
}

/// Most samples of a delivered path (the clip check, the timing grid and every plot walk them):
/// a path length over `sample_spacing` above this is refused before anything is allocated.
pub const MAX_PATH_SAMPLES: u64 = 500_000;

/// Errors when the polyline through `points` sampled every `spacing` m would exceed
/// [`MAX_PATH_SAMPLES`].
fn check_sample_count(points: &[Vector3<f64>], spacing: f64) -> Result<(), PlanError> {
    let length: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let n = length / spacing + points.len() as f64;
    if n.is_finite() && n <= MAX_PATH_SAMPLES as f64 {
        Ok(())
    } else {
        Err(PlanError::config(
            "planner.smoothing.sample_spacing",
            format!(
                "{spacing} m over a {length:.1} m path gives {n:.3e} samples, more than {MAX_PATH_SAMPLES}; use a larger spacing"
            ),
        ))
    }
}

/// The straight polyline through `points`, densified to at most `spacing` (m) between samples.
pub fn densify(points: &[Vector3<f64>], spacing: f64) -> Vec<Vector3<f64>> {
    let Some(first) = points.first() else {
        return Vec::new();
    };
    let mut out = vec![*first];
    for w in points.windows(2) {
        let n = (((w[1] - w[0]).norm() / spacing).ceil() as usize).max(1);
        out.extend((1..=n).map(|j| {
            if j == n {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * (j as f64 / n as f64)
            }
        }));
    }
    out
}

/// True when the polyline through `pts` is valid segment by segment.
fn polyline_valid(pts: &[Vector3<f64>], validity: &dyn Validity) -> bool {
    pts.windows(2).all(|w| validity.segment_valid(&w[0], &w[1]))
}

/// Samples the curve; returns the samples and the indices of the clipping intervals.
fn sample_and_check(
    curve: &Pchip,
    spacing: f64,
    validity: &dyn Validity,
) -> (Vec<Vector3<f64>>, Vec<usize>) {
    let mut samples = vec![curve.knots()[0]];
    let mut bad = Vec::new();
    for k in 0..curve.intervals() {
        let s = curve.sample_interval(k, spacing);
        if !polyline_valid(&s, validity) {
            bad.push(k);
        }
        samples.extend_from_slice(&s[1..]);
    }
    (samples, bad)
}

/// Smooths `raw` (whose straight segments must be valid) as the module doc says. With
/// `enabled = false` the densified straight path is delivered. Errors when `raw` has fewer than
/// two distinct points or its own segments are invalid.
pub fn smooth_safe(
    raw: &Path,
    validity: &dyn Validity,
    enabled: bool,
    spacing: f64,
    max_rounds: usize,
) -> Result<Smoothed, PlanError> {
    let mut knots = dedup(&raw.points);
    if knots.len() < 2 {
        return Err(PlanError::Path(format!(
            "needs two distinct points to smooth, got {}",
            knots.len()
        )));
    }
    if !polyline_valid(&knots, validity) {
        return Err(PlanError::Path(
            "the raw path to smooth is itself invalid".into(),
        ));
    }
    // PCHIP samples by chord, so the raw polyline's length bounds every round's sample count.
    check_sample_count(&knots, spacing)?;
    let straight = |knots: Vec<Vector3<f64>>, naive_clipped, naive, inserted, outcome| Smoothed {
        path: Path::new(densify(&knots, spacing)),
        knots,
        naive_clipped,
        naive_clipping_intervals: naive,
        midpoints_inserted: inserted,
        outcome,
    };
    if !enabled {
        return Ok(straight(knots, false, 0, 0, SmoothingOutcome::Disabled));
    }
    let raw_knots = knots.clone();
    let mut naive = 0;
    let mut inserted = 0;
    for round in 0..=max_rounds {
        let Some(curve) = Pchip::new(&knots) else {
            break;
        };
        let (samples, bad) = sample_and_check(&curve, spacing, validity);
        if round == 0 {
            naive = bad.len();
        }
        if bad.is_empty() {
            let outcome = if round == 0 {
                SmoothingOutcome::Smooth
            } else {
                SmoothingOutcome::Subdivided
            };
            return Ok(Smoothed {
                path: Path::new(samples),
                knots,
                naive_clipped: naive > 0,
                naive_clipping_intervals: naive,
                midpoints_inserted: inserted,
                outcome,
            });
        }
        if round == max_rounds {
            break;
        }
        // Insert from the back so earlier indices stay put.
        for &k in bad.iter().rev() {
            let mid = 0.5 * (knots[k] + knots[k + 1]);
            knots.insert(k + 1, mid);
            inserted += 1;
        }
    }
    Ok(straight(
        raw_knots,
        naive > 0,
        naive,
        inserted,
        SmoothingOutcome::StraightFallback,
    ))
}
