//! The reference trajectory r(t) that controllers track: the seam between planning and control.

use nalgebra::Vector3;

/// One sample of a reference trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefPoint {
    /// Position, world frame, m.
    pub pos: Vector3<f64>,
    /// Velocity, world frame, m/s.
    pub vel: Vector3<f64>,
    /// Acceleration, world frame, m/s².
    pub acc: Vector3<f64>,
    /// Heading, rad.
    pub yaw: f64,
}

impl RefPoint {
    /// At rest at `pos` with yaw 0.
    pub fn at_rest(pos: Vector3<f64>) -> Self {
        Self {
            pos,
            vel: Vector3::zeros(),
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }
}

/// A reference trajectory. `sample` is defined for every t: before 0 it returns the start, after
/// `duration()` the end (at rest for planned paths).
pub trait Reference: Send + Sync {
    /// The reference at time `t`, s.
    fn sample(&self, t: f64) -> RefPoint;
    /// Length of the trajectory, s.
    fn duration(&self) -> f64;
}

/// Hover at a fixed point for a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hover {
    /// Where, m.
    pub pos: Vector3<f64>,
    /// For how long, s.
    pub duration: f64,
}

impl Reference for Hover {
    fn sample(&self, _t: f64) -> RefPoint {
        RefPoint::at_rest(self.pos)
    }
    fn duration(&self) -> f64 {
        self.duration
    }
}

/// The figure-8 (Lissajous) of SPEC §5: x = A sin(ωτ), y = (A/2) sin(2ωτ), z = height, with
/// τ = t − hover_time; hovering at the curve's start for t < hover_time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figure8 {
    /// Amplitude A, m.
    pub amplitude: f64,
    /// Period 2π/ω, s.
    pub period: f64,
    /// Flight height, m.
    pub height: f64,
    /// Centre (x, y) of the curve, m.
    pub center: [f64; 2],
    /// Hover time before the curve starts, s.
    pub hover_time: f64,
    /// Time flown on the curve after the hover, s.
    pub flight_time: f64,
}

impl Figure8 {
    /// The paper's figure-8 as SPEC §5 fixes it: A = 1 m, T = 6.7 s, z = 1 m, 1 s hover, 30 s flight.
    pub fn spec() -> Self {
        Self {
            amplitude: 1.0,
            period: 6.7,
            height: 1.0,
            center: [0.0, 0.0],
            hover_time: 1.0,
            flight_time: 30.0,
        }
    }
}

impl Reference for Figure8 {
    fn sample(&self, t: f64) -> RefPoint {
        let w = 2.0 * std::f64::consts::PI / self.period;
        let tau = (t - self.hover_time).clamp(0.0, self.flight_time);
        let moving = t > self.hover_time && t < self.hover_time + self.flight_time;
        let a = self.amplitude;
        let pos = Vector3::new(
            self.center[0] + a * (w * tau).sin(),
            self.center[1] + 0.5 * a * (2.0 * w * tau).sin(),
            self.height,
        );
        let (vel, acc) = if moving {
            (
                Vector3::new(a * w * (w * tau).cos(), a * w * (2.0 * w * tau).cos(), 0.0),
                Vector3::new(
                    -a * w * w * (w * tau).sin(),
                    -2.0 * a * w * w * (2.0 * w * tau).sin(),
                    0.0,
                ),
            )
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        RefPoint {
            pos,
            vel,
            acc,
            yaw: 0.0,
        }
    }
    fn duration(&self) -> f64 {
        self.hover_time + self.flight_time
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure8_velocity_is_the_derivative_of_position() {
        let f = Figure8::spec();
        for &t in &[1.5, 3.0, 7.7, 20.0] {
            let h = 1e-6;
            let num = (f.sample(t + h).pos - f.sample(t - h).pos) / (2.0 * h);
            assert!((num - f.sample(t).vel).norm() < 1e-6);
            let numa = (f.sample(t + h).vel - f.sample(t - h).vel) / (2.0 * h);
            assert!((numa - f.sample(t).acc).norm() < 1e-5);
        }
        assert_eq!(f.sample(0.0).pos, Vector3::new(0.0, 0.0, 1.0));
    }
}
