//! Model mismatch (`[mismatch]` of a scenario; none by default): the plant flies a vehicle whose
//! mass, thrust constant, inertia and motor time constant differ from the ones the controllers
//! were built with. Each key is a relative error (0.1: the plant's value is 10 % larger); with
//! `randomize = true` each episode draws every error uniformly from ±(its value) instead, from
//! the episode seed (stream [`MISMATCH_STREAM`]). The motors keep their maximum speed: a heavier
//! plant has less thrust to spare.

use quadnav_core::{CoreError, Vehicle};
use serde::{Deserialize, Serialize};

use crate::noise::Normal;

/// Seed stream of the mismatch draws (after [`crate::noise::STREAM_BASE`]).
pub const MISMATCH_STREAM: u64 = 7;

/// `[mismatch]` of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct MismatchConfig {
    /// Relative mass error of the plant (default 0).
    pub mass: f64,
    /// Relative thrust-constant (kf) error (default 0).
    pub kf: f64,
    /// Relative inertia error, all three axes (default 0).
    pub inertia: f64,
    /// Relative motor-time-constant error (acts with `sim.motor_lag`; default 0).
    pub motor_time_constant: f64,
    /// Draw each error uniformly from ±(its value) per episode (default false: use the values).
    pub randomize: bool,
}

/// The relative errors one episode flies with.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Mismatch {
    /// Mass error.
    pub mass: f64,
    /// kf error.
    pub kf: f64,
    /// Inertia error.
    pub inertia: f64,
    /// Motor time constant error.
    pub motor_time_constant: f64,
}

impl MismatchConfig {
    /// True when any error is non-zero.
    pub fn is_active(&self) -> bool {
        self.mass != 0.0 || self.kf != 0.0 || self.inertia != 0.0 || self.motor_time_constant != 0.0
    }

    /// Checks every value; errors name `mismatch.<key>`.
    pub fn validate(&self) -> Result<(), CoreError> {
        for (key, v) in [
            ("mass", self.mass),
            ("kf", self.kf),
            ("inertia", self.inertia),
            ("motor_time_constant", self.motor_time_constant),
        ] {
            let key = format!("mismatch.{key}");
            quadnav_core::limits::in_range(&key, v, -0.9, 2.0, "")?;
            // A draw spans ±|v|: beyond 0.9 it could make a mass, an inertia, a thrust
            // constant or a time constant zero or negative.
            if self.randomize {
                quadnav_core::limits::in_range(&key, v, -0.9, 0.9, "with randomize = true")?;
            }
        }
        Ok(())
    }

    /// The errors of the episode drawn from `seed`.
    pub fn draw(&self, seed: u64) -> Mismatch {
        if !self.randomize {
            return Mismatch {
                mass: self.mass,
                kf: self.kf,
                inertia: self.inertia,
                motor_time_constant: self.motor_time_constant,
            };
        }
        let mut u = Normal::from_seed(seed, MISMATCH_STREAM);
        let mut pm = |x: f64| x.abs() * (2.0 * u.uniform() - 1.0);
        Mismatch {
            mass: pm(self.mass),
            kf: pm(self.kf),
            inertia: pm(self.inertia),
            motor_time_constant: pm(self.motor_time_constant),
        }
    }
}

impl Mismatch {
    /// The plant's vehicle: `nominal` with these errors, and the maximum rotor speed of the
    /// nominal motors (RPM) under gravity `gravity`.
    pub fn apply(&self, nominal: &Vehicle, gravity: f64) -> (Vehicle, f64) {
        let max_rpm = nominal.max_rpm(gravity);
        let mut v = nominal.clone();
        v.mass *= 1.0 + self.mass;
        v.kf *= 1.0 + self.kf;
        // The yaw-torque constant scales with the thrust constant (same propeller).
        v.km *= 1.0 + self.kf;
        v.inertia = v.inertia.map(|j| j * (1.0 + self.inertia));
        v.motor_time_constant *= 1.0 + self.motor_time_constant;
        // Keep the motors' top speed: thrust_to_weight = 4 kf max_rpm² / (m g).
        v.thrust_to_weight = 4.0 * v.kf * max_rpm * max_rpm / (v.mass * gravity);
        (v, max_rpm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_heavier_plant_keeps_its_motors() {
        let nominal = Vehicle::cf2x();
        let m = Mismatch {
            mass: 0.1,
            ..Mismatch::default()
        };
        let (v, max_rpm) = m.apply(&nominal, 9.8);
        assert!((v.mass - 1.1 * nominal.mass).abs() < 1e-12);
        assert!((v.max_rpm(9.8) - max_rpm).abs() < 1e-6 * max_rpm);
        assert!(v.hover_rpm(9.8) > nominal.hover_rpm(9.8));
    }

    #[test]
    fn every_accepted_mismatch_flies_a_physically_possible_plant() {
        let nominal = Vehicle::cf2x();
        let values = [-0.9, -0.5, 0.0, 0.9, 1.5, 2.0, 2.5, -1.0];
        for &v in &values {
            for randomize in [false, true] {
                let cfg = MismatchConfig {
                    mass: v,
                    kf: v,
                    inertia: v,
                    motor_time_constant: v,
                    randomize,
                };
                if cfg.validate().is_err() {
                    continue;
                }
                for seed in 0..200 {
                    let (p, _) = cfg.draw(seed).apply(&nominal, 9.8);
                    let positive = [p.mass, p.kf, p.km, p.motor_time_constant]
                        .into_iter()
                        .chain(p.inertia)
                        .all(|x| x.is_finite() && x > 0.0);
                    assert!(positive, "{cfg:?} seed {seed}: {p:?}");
                }
            }
        }
        // The planted defect of the issue: ±2 drawn per episode is refused.
        let wide = MismatchConfig {
            mass: 2.0,
            randomize: true,
            ..MismatchConfig::default()
        };
        assert!(wide.validate().is_err());
    }

    #[test]
    fn random_draws_stay_within_their_bounds_and_follow_the_seed() {
        let cfg = MismatchConfig {
            mass: 0.1,
            kf: 0.1,
            inertia: 0.2,
            motor_time_constant: 0.5,
            randomize: true,
        };
        let a = cfg.draw(1);
        assert_eq!(a, cfg.draw(1));
        assert_ne!(a, cfg.draw(2));
        for s in 0..200 {
            let d = cfg.draw(s);
            assert!(d.mass.abs() <= 0.1 && d.kf.abs() <= 0.1 && d.inertia.abs() <= 0.2);
        }
        assert!(MismatchConfig {
            mass: 5.0,
            ..MismatchConfig::default()
        }
        .validate()
        .is_err());
    }
}
