//! A geometric path: the planners' output and the input of smoothing and time parametrization.

use nalgebra::Vector3;

/// A polyline through waypoints, world frame, m.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Path {
    /// Waypoints from start to goal, m.
    pub points: Vec<Vector3<f64>>,
}

impl Path {
    /// From waypoints.
    pub fn new(points: Vec<Vector3<f64>>) -> Self {
        Self { points }
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        self.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no waypoints.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}
