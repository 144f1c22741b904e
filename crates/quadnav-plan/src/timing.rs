//! Time parametrization: the delivered path becomes a reference r(t) (`quadnav_core::Reference`)
//! moving along arc length under a speed limit, a tangential acceleration limit and a curvature
//! speed limit v ≤ sqrt(a_lat,max / κ). The velocity profile comes from a forward and a backward
//! pass on the path's fine arc-length grid (its dense samples); within a grid segment the
//! tangential acceleration is constant, so s(t) is exact there, and `sample(t)` is a binary
//! search. The reference starts and ends at rest.

use nalgebra::Vector3;
use quadnav_core::{Path, RefPoint, Reference};
use serde::{Deserialize, Serialize};

use crate::error::PlanError;
use crate::pchip::dedup;

/// Heading of the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YawMode {
    /// Constant yaw 0 rad.
    #[default]
    Constant,
    /// Along the horizontal direction of motion (kept when the path is vertical), rad.
    Heading,
}

/// Limits of the time parametrization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingLimits {
    /// Speed limit, m/s.
    pub max_speed: f64,
    /// Tangential acceleration limit, m/s².
    pub max_accel: f64,
    /// Lateral (centripetal) acceleration limit, m/s².
    pub max_lateral_accel: f64,
    /// Heading rule.
    pub yaw: YawMode,
}

/// Horizontal tangent below which the heading is kept from the previous point.
const MIN_HORIZONTAL_TANGENT: f64 = 1e-6;
/// Half-width (in grid points) of the moving average applied to the curvature estimate.
const CURVATURE_SMOOTHING_HALF_WIDTH: usize = 2;

/// A time-parametrized path: position, velocity, acceleration and yaw at any t.
#[derive(Debug, Clone, PartialEq)]
pub struct PathReference {
    /// Grid points, m.
    pos: Vec<Vector3<f64>>,
    /// Unit tangent at each grid point.
    tangent: Vec<Vector3<f64>>,
    /// Curvature vector κ·N at each grid point, 1/m.
    curvature: Vec<Vector3<f64>>,
    /// Arc length at each grid point, m.
    s: Vec<f64>,
    /// Speed at each grid point, m/s.
    v: Vec<f64>,
    /// Time at each grid point, s.
    t: Vec<f64>,
    /// Tangential acceleration on each grid segment, m/s².
    a: Vec<f64>,
    /// Yaw at each grid point, rad (unwrapped).
    yaw: Vec<f64>,
}

impl PathReference {
    /// Time-parametrizes `path` (its points are the arc-length grid: pass the dense delivered
    /// path). Errors with fewer than two distinct points or non-positive limits.
    pub fn new(path: &Path, limits: &TimingLimits) -> Result<Self, PlanError> {
        crate::error::positive("planner.timing.max_speed", limits.max_speed)?;
        crate::error::positive("planner.timing.max_accel", limits.max_accel)?;
        crate::error::positive("planner.timing.max_lateral_accel", limits.max_lateral_accel)?;
        let mut pos = dedup(&path.points);
        if pos.len() < 2 {
            return Err(PlanError::Path(format!(
                "needs two distinct points to time-parametrize, got {}",
                pos.len()
            )));
        }
        // Both ends are at rest: a single segment would take 2Δs/(0 + 0). Its midpoint gives
        // the speed profile somewhere to rise.
        if pos.len() == 2 {
            let mid = 0.5 * (pos[0] + pos[1]);
            pos.insert(1, mid);
        }
        let n = pos.len();
        let ds: Vec<f64> = pos.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let mut s = vec![0.0];
        for d in &ds {
            s.push(s[s.len() - 1] + d);
        }
        let seg_dir: Vec<Vector3<f64>> = pos
            .windows(2)
            .zip(&ds)
            .map(|(w, d)| (w[1] - w[0]) / *d)
            .collect();
        let tangent: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let t = seg_dir[i.saturating_sub(1)] + seg_dir[i.min(n - 2)];
                if t.norm() > 0.0 {
                    t.normalize()
                } else {
                    seg_dir[i.min(n - 2)]
                }
            })
            .collect();
        // Discrete curvature: change of segment direction over the mean adjacent segment length.
        let raw_curv: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                if i == 0 || i == n - 1 {
                    Vector3::zeros()
                } else {
                    (seg_dir[i] - seg_dir[i - 1]) / (0.5 * (ds[i - 1] + ds[i]))
                }
            })
            .collect();
        let curvature: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let lo = i.saturating_sub(CURVATURE_SMOOTHING_HALF_WIDTH);
                let hi = (i + CURVATURE_SMOOTHING_HALF_WIDTH).min(n - 1);
                raw_curv[lo..=hi].iter().sum::<Vector3<f64>>() / (hi - lo + 1) as f64
            })
            .collect();
        // The curvature limit uses the unsmoothed (larger) estimate too, so corners are respected.
        let mut v: Vec<f64> = (0..n)
            .map(|i| {
                let k = raw_curv[i].norm().max(curvature[i].norm());
                if k > 0.0 {
                    limits.max_speed.min((limits.max_lateral_accel / k).sqrt())
                } else {
                    limits.max_speed
                }
            })
            .collect();
        v[0] = 0.0;
        v[n - 1] = 0.0;
        for i in 0..n - 1 {
            v[i + 1] = v[i + 1].min((v[i] * v[i] + 2.0 * limits.max_accel * ds[i]).sqrt());
        }
        for i in (0..n - 1).rev() {
            v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * limits.max_accel * ds[i]).sqrt());
        }
        let a: Vec<f64> = (0..n - 1)
            .map(|i| (v[i + 1] * v[i + 1] - v[i] * v[i]) / (2.0 * ds[i]))
            .collect();
        let mut t = vec![0.0];
        for i in 0..n - 1 {
            // Constant acceleration on the segment: Δt = 2 Δs / (v_i + v_{i+1}) (> 0: only the two
            // ends are at rest and every segment has positive length).
            t.push(t[i] + 2.0 * ds[i] / (v[i] + v[i + 1]));
        }
        let mut yaw = vec![0.0; n];
        if limits.yaw == YawMode::Heading {
            let mut prev: Option<f64> = None;
            for i in 0..n {
                let h = tangent[i];
                let y = if h.xy().norm() > MIN_HORIZONTAL_TANGENT {
                    Some(h.y.atan2(h.x))
                } else {
                    prev
                };
                let y = match (y, prev) {
                    (Some(y), Some(p)) => p + wrap_pi(y - p),
                    (y, _) => y.unwrap_or(0.0),
                };
                yaw[i] = y;
                prev = Some(y);
            }
        }
        Ok(Self {
            pos,
            tangent,
            curvature,
            s,
            v,
            t,
            a,
            yaw,
        })
    }

    /// Path length, m.
    pub fn length(&self) -> f64 {
        self.s[self.s.len() - 1]
    }

    /// Highest speed on the profile, m/s.
    pub fn peak_speed(&self) -> f64 {
        self.v.iter().copied().fold(0.0, f64::max)
    }

    /// Start position, m.
    pub fn start(&self) -> Vector3<f64> {
        self.pos[0]
    }

    /// End position, m.
    pub fn end(&self) -> Vector3<f64> {
        self.pos[self.pos.len() - 1]
    }

    /// The tangential acceleration on the segment containing `t`, m/s² (for tests and logs).
    pub fn tangential_accel(&self, t: f64) -> f64 {
        let k = self.segment(t);
        self.a[k]
    }

    fn segment(&self, t: f64) -> usize {
        self.t
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(self.a.len() - 1)
    }
}

fn wrap_pi(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

impl Reference for PathReference {
    fn sample(&self, t: f64) -> RefPoint {
        let last = self.pos.len() - 1;
        if t <= 0.0 {
            return RefPoint {
                yaw: self.yaw[0],
                ..RefPoint::at_rest(self.pos[0])
            };
        }
        if t >= self.t[last] {
            return RefPoint {
                yaw: self.yaw[last],
                ..RefPoint::at_rest(self.pos[last])
            };
        }
        let k = self.segment(t);
        let tau = t - self.t[k];
        let ds = self.s[k + 1] - self.s[k];
        let along = (self.v[k] * tau + 0.5 * self.a[k] * tau * tau).clamp(0.0, ds);
        let f = along / ds;
        let speed = self.v[k] + self.a[k] * tau;
        let lerp = |x: &Vector3<f64>, y: &Vector3<f64>| x + (y - x) * f;
        let tangent = lerp(&self.tangent[k], &self.tangent[k + 1]);
        let tangent = if tangent.norm() > 0.0 {
            tangent.normalize()
        } else {
            self.tangent[k]
        };
        let curvature = lerp(&self.curvature[k], &self.curvature[k + 1]);
        RefPoint {
            pos: lerp(&self.pos[k], &self.pos[k + 1]),
            vel: tangent * speed,
            acc: tangent * self.a[k] + curvature * (speed * speed),
            yaw: self.yaw[k] + (self.yaw[k + 1] - self.yaw[k]) * f,
        }
    }

    fn duration(&self) -> f64 {
        self.t[self.t.len() - 1]
    }
}
