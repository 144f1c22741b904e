//! The metrics of SPEC §7, one implementation for every controller: computed from the samples
//! the runner records at every control step (1/48 s).

use quadnav_core::{ObstacleId, SolveStatus};
use serde::Serialize;

/// One record per control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time, s.
    pub t: f64,
    /// Reference position, m.
    pub ref_pos: [f64; 3],
    /// Reference velocity, m/s.
    pub ref_vel: [f64; 3],
    /// Position, m.
    pub pos: [f64; 3],
    /// Velocity, m/s.
    pub vel: [f64; 3],
    /// The position the drone's software estimated (equal to `pos` with ideal sensing), m.
    pub est_pos: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f64; 3],
    /// Commanded roll, rad.
    pub cmd_roll: f64,
    /// Commanded pitch, rad.
    pub cmd_pitch: f64,
    /// Commanded yaw, rad.
    pub cmd_yaw: f64,
    /// Commanded collective thrust, N.
    pub cmd_thrust: f64,
    /// Commanded rotor speeds, RPM.
    pub rpm: [f64; 4],
    /// Outer-loop wall time of this control step, s (NaN when the outer loop did not run).
    pub solve_time: f64,
    /// Solver iterations of this control step (0 when the outer loop did not run).
    pub solve_iterations: u32,
    /// Solver status of this control step (None when the outer loop did not run).
    pub solve_status: Option<SolveStatus>,
    /// Signed clearance to the nearest obstacle, m (NaN when the world is empty).
    pub clearance: f64,
    /// The nearest obstacle.
    pub nearest: Option<ObstacleId>,
    /// True when the sample lies in the measured window.
    pub measured: bool,
}

/// A contact event between the drone and an obstacle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CollisionEvent {
    /// Time of first contact, s.
    pub t: f64,
    /// Obstacle name.
    pub obstacle: String,
    /// Position of the drone, m.
    pub pos: [f64; 3],
}

/// Summary statistics of a set of durations, in ms.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeStats {
    /// Number of calls.
    pub count: usize,
    /// Mean, ms.
    pub mean_ms: f64,
    /// Median, ms.
    pub median_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Maximum, ms.
    pub max_ms: f64,
    /// Calls longer than the control period (deadline misses).
    pub over_period: usize,
    /// The control period the misses are counted against, ms.
    pub period_ms: f64,
}

impl TimeStats {
    /// Statistics of `seconds` against the control period `period` (s).
    pub fn from_seconds(seconds: &[f64], period: f64) -> Self {
        let mut v: Vec<f64> = seconds.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let ms = |x: f64| x * 1e3;
        Self {
            count: v.len(),
            mean_ms: if v.is_empty() {
                0.0
            } else {
                ms(v.iter().sum::<f64>() / v.len() as f64)
            },
            median_ms: ms(percentile(&v, 50.0)),
            p99_ms: ms(percentile(&v, 99.0)),
            max_ms: ms(v.last().copied().unwrap_or(0.0)),
            over_period: v.iter().filter(|x| **x > period).count(),
            period_ms: ms(period),
        }
    }
}

/// Percentile `p` (0..100) of sorted values, nearest-rank; 0 for an empty slice.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Interior-point (or ADMM) iterations per outer-loop solve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationStats {
    /// Solves counted (0 for controllers without a solver).
    pub count: usize,
    /// Median iterations.
    pub median: u32,
    /// 99th percentile.
    pub p99: u32,
    /// Maximum.
    pub max: u32,
    /// (iterations, solves) for every iteration count that occurred, ascending.
    pub histogram: Vec<(u32, usize)>,
}

impl IterationStats {
    /// Statistics of `iterations`.
    pub fn from_counts(iterations: &[u32]) -> Self {
        let mut v = iterations.to_vec();
        v.sort_unstable();
        let pick = |p: f64| {
            if v.is_empty() {
                return 0;
            }
            let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
            v[rank.clamp(1, v.len()) - 1]
        };
        let mut histogram: Vec<(u32, usize)> = Vec::new();
        for &i in &v {
            match histogram.last_mut() {
                Some((j, c)) if *j == i => *c += 1,
                _ => histogram.push((i, 1)),
            }
        }
        Self {
            count: v.len(),
            median: pick(50.0),
            p99: pick(99.0),
            max: v.last().copied().unwrap_or(0),
            histogram,
        }
    }
}

/// The metrics of one run (SPEC §7).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Control steps in the measured window.
    pub steps: usize,
    /// Start and end of the measured window, s.
    pub window_s: [f64; 2],
    /// Root mean square of ‖p_ref − p‖ over control steps, m.
    pub rmse_m: f64,
    /// Mean of ‖p_ref − p‖², m².
    pub mse_m2: f64,
    /// Maximum of ‖p_ref − p‖, m.
    pub max_error_m: f64,
    /// Σ over control steps of Σ over the 4 motors of rpm², RPM².
    pub control_effort_rpm2: f64,
    /// Mean over control steps and over roll and pitch of |cmd_k − cmd_{k−1}|, rad.
    pub smoothness_rp_rad: f64,
    /// Mean over control steps and over roll, pitch and thrust/(m g) of |cmd_k − cmd_{k−1}|.
    pub smoothness_rpt: f64,
    /// The two smoothness definitions, in words.
    pub smoothness_definitions: [&'static str; 2],
    /// Root mean square of the heading error (measured yaw − commanded yaw, wrapped to ±π) over
    /// control steps, rad.
    pub yaw_rmse_rad: f64,
    /// Outer-loop wall time per call.
    pub solve_time: TimeStats,
    /// Solver calls that fell back (max iterations, infeasible, failed).
    pub solver_fallbacks: usize,
    /// Solver calls that stopped within the "almost solved" tolerances (their iterate was used).
    pub solver_almost_solved: usize,
    /// Iterations per solve, over the control steps sampled.
    pub solve_iterations: IterationStats,
    /// Contact events (drone shape vs obstacle, wall or ground outside the take-off zones).
    pub collisions: usize,
    /// Minimum signed clearance over the run, m (negative: penetration).
    pub min_clearance_m: Option<f64>,
    /// Obstacle at the minimum clearance.
    pub min_clearance_obstacle: Option<String>,
    /// Flown path length over the measured window, m.
    pub path_length_m: f64,
    /// The prediction model the MPC used for the obstacles it observes (`constant_velocity`,
    /// `uncertain`, `oracle`).
    pub prediction: &'static str,
    /// Replans requested during the run (successful or not).
    pub replans: usize,
    /// MPC ticks at which the reactive safety layer replaced the command.
    pub reactive_activations: usize,
    /// How far the paced reference fell behind the planned one by the end, s (0 without
    /// `[pacing]`).
    pub pacing_delay_s: f64,
    /// How close the drone came to the obstacles that move (scripted ones and people), when
    /// there are any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moving_obstacles: Option<MovingMetrics>,
    /// Root mean square of ‖p̂ − p‖ (the estimate the controllers flew on against the truth)
    /// over the measured window, m; only when the drone flies on an estimate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimation_rmse_m: Option<f64>,
    /// The estimator's counts and consistency, when the drone flies on an estimate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimation: Option<quadnav_autonomy::EstimationStats>,
    /// The plant's model errors (relative), when there are any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mismatch: Option<quadnav_sim::mismatch::Mismatch>,
}

/// The drone among the obstacles that move: scripted ones (a motion law) and people (a walking
/// model). Fixed obstacles that appear are not among them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MovingMetrics {
    /// Number of moving obstacles.
    pub count: usize,
    /// How many of them are people.
    pub people: usize,
    /// Smallest distance between the drone's collision shape and any moving obstacle, m
    /// (0: contact).
    pub min_clearance_m: f64,
    /// Time the drone spent within `personal_space_m` of a moving obstacle, s (control steps ×
    /// period).
    pub intrusion_s: f64,
    /// The personal-space distance, m.
    pub personal_space_m: f64,
}

/// Definition strings written with every metrics file.
pub const SMOOTHNESS_DEFINITIONS: [&str; 2] = [
    "smoothness_rp_rad: mean over control steps k>0 and over {roll, pitch} of |cmd_k - cmd_(k-1)| (rad)",
    "smoothness_rpt: mean over control steps k>0 and over {roll, pitch, thrust/(m g)} of |cmd_k - cmd_(k-1)|",
];

impl Metrics {
    /// Computes the metrics over the measured samples. `weight` is m·g (N), `period` the control
    /// period (s), `collisions` the contact events of the run.
    /// `name` turns an obstacle id into its name.
    pub fn compute(
        samples: &[Sample],
        weight: f64,
        period: f64,
        collisions: usize,
        fallbacks: usize,
        name: impl Fn(ObstacleId) -> String,
    ) -> Self {
        let m: Vec<&Sample> = samples.iter().filter(|s| s.measured).collect();
        let n = m.len();
        let err = |s: &Sample| {
            let d = [0, 1, 2].map(|i| s.ref_pos[i] - s.pos[i]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        let mse = if n == 0 {
            0.0
        } else {
            m.iter().map(|s| err(s).powi(2)).sum::<f64>() / n as f64
        };
        let max_error = m.iter().map(|s| err(s)).fold(0.0, f64::max);
        let effort = m
            .iter()
            .map(|s| s.rpm.iter().map(|r| r * r).sum::<f64>())
            .sum();
        let (mut rp, mut rpt) = (0.0, 0.0);
        for w in m.windows(2) {
            let dr = (w[1].cmd_roll - w[0].cmd_roll).abs();
            let dp = (w[1].cmd_pitch - w[0].cmd_pitch).abs();
            let dt = ((w[1].cmd_thrust - w[0].cmd_thrust) / weight).abs();
            rp += dr + dp;
            rpt += dr + dp + dt;
        }
        let pairs = n.saturating_sub(1).max(1) as f64;
        let solve: Vec<f64> = samples
            .iter()
            .map(|s| s.solve_time)
            .filter(|x| x.is_finite())
            .collect();
        let (min_c, min_o) = samples
            .iter()
            .filter(|s| s.clearance.is_finite())
            .min_by(|a, b| a.clearance.total_cmp(&b.clearance))
            .map(|s| (Some(s.clearance), s.nearest.map(&name)))
            .unwrap_or((None, None));
        let path_length = m
            .windows(2)
            .map(|w| {
                let d = [0, 1, 2].map(|i| w[1].pos[i] - w[0].pos[i]);
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .sum();
        Self {
            steps: n,
            window_s: [
                m.first().map_or(0.0, |s| s.t),
                m.last().map_or(0.0, |s| s.t),
            ],
            rmse_m: mse.sqrt(),
            mse_m2: mse,
            max_error_m: max_error,
            control_effort_rpm2: effort,
            smoothness_rp_rad: rp / (2.0 * pairs),
            smoothness_rpt: rpt / (3.0 * pairs),
            smoothness_definitions: SMOOTHNESS_DEFINITIONS,
            yaw_rmse_rad: if n == 0 {
                0.0
            } else {
                let wrap = |a: f64| {
                    let tau = std::f64::consts::TAU;
                    a - (a / tau).round() * tau
                };
                (m.iter()
                    .map(|s| wrap(s.rpy[2] - s.cmd_yaw).powi(2))
                    .sum::<f64>()
                    / n as f64)
                    .sqrt()
            },
            solve_time: TimeStats::from_seconds(&solve, period),
            solver_fallbacks: fallbacks,
            solver_almost_solved: samples
                .iter()
                .filter(|s| s.solve_status == Some(SolveStatus::AlmostSolved))
                .count(),
            solve_iterations: IterationStats::from_counts(
                &samples
                    .iter()
                    .filter(|s| {
                        s.solve_status
                            .is_some_and(|st| st != SolveStatus::NotApplicable)
                    })
                    .map(|s| s.solve_iterations)
                    .collect::<Vec<_>>(),
            ),
            collisions,
            min_clearance_m: min_c,
            min_clearance_obstacle: min_o,
            path_length_m: path_length,
            prediction: "constant_velocity",
            replans: 0,
            reactive_activations: 0,
            pacing_delay_s: 0.0,
            moving_obstacles: None,
            estimation_rmse_m: None,
            estimation: None,
            mismatch: None,
        }
    }

    /// RMS of ‖p̂ − p‖ over the measured samples, m (NaN without any).
    pub fn estimation_rmse(samples: &[Sample]) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for s in samples.iter().filter(|s| s.measured) {
            let d: f64 = (0..3).map(|k| (s.est_pos[k] - s.pos[k]).powi(2)).sum();
            sum += d;
            n += 1;
        }
        if n == 0 {
            f64::NAN
        } else {
            (sum / n as f64).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, err: f64, roll: f64) -> Sample {
        Sample {
            t,
            ref_pos: [err, 0.0, 0.0],
            ref_vel: [0.0; 3],
            pos: [0.0; 3],
            vel: [0.0; 3],
            est_pos: [0.0; 3],
            rpy: [0.0; 3],
            cmd_roll: roll,
            cmd_pitch: 0.0,
            cmd_yaw: 0.0,
            cmd_thrust: 0.2646,
            rpm: [10.0; 4],
            solve_time: 1e-3,
            solve_iterations: 10,
            solve_status: Some(SolveStatus::Solved),
            clearance: 1.0 - t,
            nearest: Some(ObstacleId::Index(0)),
            measured: true,
        }
    }

    #[test]
    fn metrics_follow_their_definitions() {
        let s = vec![
            sample(0.0, 3.0, 0.0),
            sample(0.5, 4.0, 0.1),
            sample(1.0, 0.0, 0.0),
        ];
        let m = Metrics::compute(&s, 0.2646, 1.0 / 48.0, 0, 0, |_| "x".into());
        assert!((m.mse_m2 - 25.0 / 3.0).abs() < 1e-12);
        assert!((m.rmse_m - (25.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(m.max_error_m, 4.0);
        assert_eq!(m.control_effort_rpm2, 3.0 * 4.0 * 100.0);
        // roll changes 0.1 then 0.1 over two pairs, pitch 0: mean over 2 pairs × 2 channels.
        assert!((m.smoothness_rp_rad - 0.2 / 4.0).abs() < 1e-12);
        assert!((m.smoothness_rpt - 0.2 / 6.0).abs() < 1e-12);
        assert_eq!(m.min_clearance_m, Some(0.0));
        assert_eq!(m.min_clearance_obstacle.as_deref(), Some("x"));
        assert_eq!(m.solve_time.count, 3);
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 50.0);
        assert_eq!(percentile(&v, 99.0), 99.0);
        assert_eq!(percentile(&v, 100.0), 100.0);
        let st = TimeStats::from_seconds(&[0.001, 0.03], 1.0 / 48.0);
        assert_eq!(st.over_period, 1);
    }
}
