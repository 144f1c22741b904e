//! Reference pacing (`[pacing]`): the reference's clock slows, and stops, while the drone lags
//! behind it, so that a drone held back (by people crossing, by its personal space around
//! them) waits for the way to clear instead of racing after a reference that ran on. Without
//! it, a drone delayed by two seconds in a crowd chases its reference at 2–3.5 m/s, several
//! times the planned speed, and has no room left to brake for a pillar or a person.
//!
//! The paced reference is the flown one delayed by τ_d: r_paced(t) = r(t − τ_d). At every
//! control tick, with lag = |p − r_paced(t).pos| (the measured position p),
//!
//! ```text
//! clock rate = 1                                          lag ≤ free_lag
//!            = (stop_lag − lag) / (stop_lag − free_lag)   between
//!            = 0                                          lag ≥ stop_lag
//! τ_d += (1 − clock rate) · control period
//! ```
//!
//! The delay never shrinks (a drone that catches up goes on at the planned speed, it does not
//! skip ahead); a new reference (a replan, a client's target) starts undelayed.

use std::sync::Arc;

use quadnav_core::{CoreError, RefPoint, Reference};
use serde::{Deserialize, Serialize};

/// `[pacing]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PacingConfig {
    /// Pacing on (default false: the reference runs on the clock, as in the paper).
    pub enabled: bool,
    /// Lag up to which the reference runs at full speed, m (default 0.3).
    pub free_lag: f64,
    /// Lag at which the reference stops, m (default 0.8).
    pub stop_lag: f64,
}

impl Default for PacingConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            free_lag: 0.3,
            stop_lag: 0.8,
        }
    }
}

impl PacingConfig {
    /// Checks every value; errors name `pacing.<key>`.
    pub fn validate(&self) -> Result<(), CoreError> {
        quadnav_core::limits::in_range("pacing.free_lag", self.free_lag, 0.0, 100.0, "m")?;
        quadnav_core::limits::in_range("pacing.stop_lag", self.stop_lag, 0.0, 100.0, "m")?;
        if self.stop_lag <= self.free_lag {
            return Err(CoreError::invalid(
                "pacing.stop_lag",
                format!(
                    "must be greater than pacing.free_lag ({} m), got {} m",
                    self.free_lag, self.stop_lag
                ),
            ));
        }
        Ok(())
    }

    /// The reference clock's rate at `lag` m behind it.
    pub fn clock_rate(&self, lag: f64) -> f64 {
        if !lag.is_finite() {
            return 1.0;
        }
        ((self.stop_lag - lag) / (self.stop_lag - self.free_lag)).clamp(0.0, 1.0)
    }
}

/// `inner` delayed by `delay` s.
pub struct Paced {
    /// The reference as planned.
    pub inner: Arc<dyn Reference>,
    /// Delay, s.
    pub delay: f64,
}

impl Reference for Paced {
    fn sample(&self, t: f64) -> RefPoint {
        self.inner.sample(t - self.delay)
    }
    fn duration(&self) -> f64 {
        self.inner.duration() + self.delay
    }
}

/// The pacing state of one episode.
pub struct Pacer {
    cfg: PacingConfig,
    delay: f64,
    /// Time of the last [`Pacer::advance`], s.
    last: Option<f64>,
}

impl Pacer {
    /// Pacing with `cfg`, no delay yet.
    pub fn new(cfg: &PacingConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            delay: 0.0,
            last: None,
        }
    }

    /// The delay accumulated, s.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// Starts a new reference undelayed.
    pub fn restart(&mut self) {
        self.delay = 0.0;
    }

    /// Advances the delay from the last call to time `t` (s) for a drone `lag` m behind the
    /// paced reference; true when the delay changed.
    pub fn advance(&mut self, t: f64, lag: f64) -> bool {
        let elapsed = self.last.map_or(0.0, |l| (t - l).max(0.0));
        self.last = Some(t);
        let slow = (1.0 - self.cfg.clock_rate(lag)) * elapsed;
        if slow > 0.0 {
            self.delay += slow;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    struct Ramp;
    impl Reference for Ramp {
        fn sample(&self, t: f64) -> RefPoint {
            RefPoint::at_rest(Vector3::new(t, 0.0, 1.0))
        }
        fn duration(&self) -> f64 {
            10.0
        }
    }

    #[test]
    fn the_clock_runs_slows_and_stops_with_the_lag() {
        let cfg = PacingConfig::default();
        assert_eq!(cfg.clock_rate(0.0), 1.0);
        assert_eq!(cfg.clock_rate(0.3), 1.0);
        assert!((cfg.clock_rate(0.55) - 0.5).abs() < 1e-12);
        assert_eq!(cfg.clock_rate(0.8), 0.0);
        assert_eq!(cfg.clock_rate(5.0), 0.0);
        assert_eq!(cfg.clock_rate(f64::NAN), 1.0);
    }

    #[test]
    fn a_drone_standing_still_stops_the_reference_at_stop_lag() {
        let cfg = PacingConfig::default();
        let mut pacer = Pacer::new(&cfg);
        let base: Arc<dyn Reference> = Arc::new(Ramp);
        let period = 1.0 / 48.0;
        let mut t = 0.0;
        for _ in 0..48 * 20 {
            let paced = Paced {
                inner: base.clone(),
                delay: pacer.delay(),
            };
            // The drone hovers at the origin.
            let lag = paced.sample(t).pos.x.abs();
            pacer.advance(t, lag);
            t += period;
        }
        let x = t - period - pacer.delay();
        assert!(
            x > cfg.free_lag && x < cfg.stop_lag + 1e-9,
            "the reference ran to {x} m"
        );
        let mut p = Pacer::new(&cfg);
        assert!(!p.advance(0.0, 1.0));
        assert!(!p.advance(period, 0.1));
        assert_eq!(p.delay(), 0.0);
        assert!(p.advance(2.0 * period, 1.0));
        assert!((p.delay() - period).abs() < 1e-15);
        p.restart();
        assert_eq!(p.delay(), 0.0);
    }

    #[test]
    fn stop_lag_must_exceed_free_lag() {
        let cfg = PacingConfig {
            enabled: true,
            free_lag: 0.5,
            stop_lag: 0.5,
        };
        let e = cfg.validate().expect_err("refused").to_string();
        assert!(e.contains("pacing.stop_lag"), "{e}");
    }
}
