//! The air the drone flies in (`[wind]` of a scenario; still air by default): a mean wind,
//! Dryden turbulence and "1 − cosine" gusts, drawn from the episode seed.
//!
//! The wind acts on the plant through the relative airspeed `v − w` in the rotor-drag law of
//! gym-pybullet-drones (SPEC §4, `sim.drag`): a scenario with an active `[wind]` table flies with
//! that drag on. Turbulence follows the Dryden spectra of MIL-F-8785C as RotorPy's `DrydenWind`
//! does (Folk et al., *RotorPy*, 2023): with airspeed V (the mean wind speed, at least
//! [`MIN_AIRSPEED`]), along each horizontal axis
//!
//! ```text
//! H_u(s) = σ √(2 L/(π V)) / (1 + (L/V) s)                        (x: the longitudinal form)
//! H_v(s) = σ √(L/(π V)) (1 + √3 (L/V) s) / (1 + (L/V) s)²          (y, and z with L_w)
//! ```
//!
//! driven by white noise of two-sided intensity π (so each axis has standard deviation σ) and
//! integrated at the plant step. `length_scale` defaults to the low-altitude value at 2 m
//! (L_u = L_v = h/(0.177 + 0.000823 h)^1.2 with h in feet, ≈ 15.4 m; L_w = h = 2 m).

use nalgebra::Vector3;
use quadnav_core::CoreError;
use serde::{Deserialize, Serialize};

use crate::noise::Normal;

/// Seed stream of the turbulence (after [`crate::noise::STREAM_BASE`]).
pub const WIND_STREAM: u64 = 6;
/// Airspeed below which the Dryden filters use this value, m/s (their time constants are L/V).
pub const MIN_AIRSPEED: f64 = 0.5;

/// A discrete gust: the wind rises by `velocity` along a 1 − cos profile over `duration`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    /// Start, s.
    pub at: f64,
    /// Length, s (the peak is at the middle).
    pub duration: f64,
    /// Peak added wind, m/s (world frame).
    pub velocity: [f64; 3],
}

/// `[wind]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindConfig {
    /// Mean horizontal wind speed, m/s (default 0).
    pub mean: f64,
    /// Direction the mean wind blows towards, degrees counter-clockwise from +x (default 0).
    pub direction_deg: f64,
    /// Mean vertical wind, m/s (default 0).
    pub vertical: f64,
    /// Turbulence intensity σ on each axis, m/s (default 0: no turbulence).
    pub turbulence: f64,
    /// Horizontal turbulence length scale L_u = L_v, m (default 15.4, Dryden at 2 m).
    pub length_scale: f64,
    /// Vertical turbulence length scale L_w, m (default 2).
    pub vertical_length_scale: f64,
    /// Gusts (default none).
    pub gusts: Vec<Gust>,
}

impl Default for WindConfig {
    fn default() -> Self {
        Self {
            mean: 0.0,
            direction_deg: 0.0,
            vertical: 0.0,
            turbulence: 0.0,
            length_scale: 15.4,
            vertical_length_scale: 2.0,
            gusts: Vec::new(),
        }
    }
}

impl WindConfig {
    /// True when the air moves at all (the plant then flies with drag on).
    pub fn is_active(&self) -> bool {
        self.mean != 0.0 || self.vertical != 0.0 || self.turbulence != 0.0 || !self.gusts.is_empty()
    }

    /// The mean wind vector, m/s.
    pub fn mean_vector(&self) -> Vector3<f64> {
        let a = self.direction_deg.to_radians();
        Vector3::new(self.mean * a.cos(), self.mean * a.sin(), self.vertical)
    }

    /// Checks every value; errors name `wind.<key>`.
    pub fn validate(&self) -> Result<(), CoreError> {
        let check = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            quadnav_core::limits::in_range(&format!("wind.{key}"), v, lo, hi, unit).map(|_| ())
        };
        check("mean", self.mean, 0.0, 30.0, "m/s")?;
        check("direction_deg", self.direction_deg, -360.0, 360.0, "deg")?;
        check("vertical", self.vertical, -10.0, 10.0, "m/s")?;
        check("turbulence", self.turbulence, 0.0, 10.0, "m/s")?;
        check("length_scale", self.length_scale, 0.01, 1e4, "m")?;
        check(
            "vertical_length_scale",
            self.vertical_length_scale,
            0.01,
            1e4,
            "m",
        )?;
        if self.gusts.len() > 1000 {
            return Err(CoreError::invalid(
                "wind.gusts",
                format!("{} gusts, at most 1000", self.gusts.len()),
            ));
        }
        for (i, g) in self.gusts.iter().enumerate() {
            check(&format!("gusts[{i}].at"), g.at, 0.0, 1e6, "s")?;
            check(&format!("gusts[{i}].duration"), g.duration, 1e-3, 1e4, "s")?;
            for (k, v) in g.velocity.iter().enumerate() {
                check(&format!("gusts[{i}].velocity[{k}]"), *v, -30.0, 30.0, "m/s")?;
            }
        }
        Ok(())
    }
}

/// The wind of one episode.
#[derive(Debug, Clone)]
pub struct Wind {
    mean: Vector3<f64>,
    sigma: f64,
    airspeed: f64,
    length: [f64; 3],
    gusts: Vec<Gust>,
    /// Filter states: x axis (first order), y and z axes (second order, two each).
    x: f64,
    y: [f64; 2],
    z: [f64; 2],
    noise: Normal,
}

impl Wind {
    /// The wind of `cfg` for the episode drawn from `seed`.
    pub fn new(cfg: &WindConfig, seed: u64) -> Self {
        let mean = cfg.mean_vector();
        Self {
            mean,
            sigma: cfg.turbulence,
            airspeed: mean.norm().max(MIN_AIRSPEED),
            length: [
                cfg.length_scale,
                cfg.length_scale,
                cfg.vertical_length_scale,
            ],
            gusts: cfg.gusts.clone(),
            x: 0.0,
            y: [0.0; 2],
            z: [0.0; 2],
            noise: Normal::from_seed(seed, WIND_STREAM),
        }
    }

    /// The wind now (at the time of the last [`Wind::advance`]) plus the gusts at `t`, m/s.
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        let v = self.airspeed;
        let s = self.sigma;
        let turb = if s > 0.0 {
            let [lu, lv, lw] = self.length;
            let ku = s * (2.0 * lu / (std::f64::consts::PI * v)).sqrt();
            let second = |l: f64, x: &[f64; 2]| {
                let k = s * (l / (std::f64::consts::PI * v)).sqrt();
                k * (x[0] + 3f64.sqrt() * (l / v) * x[1])
            };
            Vector3::new(ku * self.x, second(lv, &self.y), second(lw, &self.z))
        } else {
            Vector3::zeros()
        };
        let mut gust = Vector3::zeros();
        for g in &self.gusts {
            let tau = t - g.at;
            if tau > 0.0 && tau < g.duration {
                let shape = 0.5 * (1.0 - (std::f64::consts::TAU * tau / g.duration).cos());
                gust += Vector3::from(g.velocity) * shape;
            }
        }
        self.mean + turb + gust
    }

    /// Advances the turbulence filters by `dt` (Euler–Maruyama, white noise of intensity π, in
    /// sub-steps of at most a tenth of the shortest time constant L/V, at most 1000 of them).
    pub fn advance(&mut self, dt: f64) {
        if self.sigma <= 0.0 || dt <= 0.0 {
            return;
        }
        let v = self.airspeed;
        let tau_min = self.length.iter().fold(f64::INFINITY, |a, &l| a.min(l / v));
        let n = ((10.0 * dt / tau_min).ceil() as usize).clamp(1, 1000);
        let h = dt / n as f64;
        for _ in 0..n {
            self.euler(h);
        }
    }

    fn euler(&mut self, dt: f64) {
        let v = self.airspeed;
        let [lu, lv, lw] = self.length;
        let scale = (std::f64::consts::PI / dt).sqrt();
        let wx = self.noise.standard() * scale;
        let tu = lu / v;
        self.x += dt * (wx - self.x) / tu;
        for (l, s) in [(lv, 0usize), (lw, 1usize)] {
            let w = self.noise.standard() * scale;
            let t = l / v;
            let st = if s == 0 { &mut self.y } else { &mut self.z };
            let (x1, x2) = (st[0], st[1]);
            st[0] = x1 + dt * x2;
            st[1] = x2 + dt * (w - x1 - 2.0 * t * x2) / (t * t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(cfg: &WindConfig, seconds: f64, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut w = Wind::new(cfg, 7);
        let n = (seconds / dt) as usize;
        let mut sum = Vector3::zeros();
        let mut sq = Vector3::zeros();
        for k in 0..n {
            w.advance(dt);
            let v = w.velocity(k as f64 * dt) - cfg.mean_vector();
            sum += v;
            sq += v.component_mul(&v);
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean.component_mul(&mean);
        (mean, var.map(f64::sqrt))
    }

    #[test]
    fn turbulence_has_the_configured_intensity_on_every_axis() {
        let cfg = WindConfig {
            mean: 2.0,
            turbulence: 0.3,
            length_scale: 5.0,
            vertical_length_scale: 2.0,
            ..WindConfig::default()
        };
        // Time constants 2.5 s and 1 s: 20 000 s is thousands of correlation times.
        let (mean, std) = stats(&cfg, 20_000.0, 1.0 / 240.0);
        for k in 0..3 {
            assert!((std[k] - 0.3).abs() < 0.03, "axis {k}: std {}", std[k]);
            assert!(mean[k].abs() < 0.05, "axis {k}: mean {}", mean[k]);
        }
    }

    #[test]
    fn short_length_scales_stay_stable_at_the_plant_step() {
        // L_w / V = 0.01 m / 30 m/s = 0.3 ms, far below the 4.2 ms plant step.
        let cfg = WindConfig {
            mean: 30.0,
            turbulence: 0.5,
            vertical_length_scale: 0.01,
            ..WindConfig::default()
        };
        let (_, std) = stats(&cfg, 200.0, 1.0 / 240.0);
        assert!(std.iter().all(|s| s.is_finite() && *s < 1.0), "{std}");
    }

    #[test]
    fn still_air_is_still_and_gusts_peak_mid_way() {
        let cfg = WindConfig {
            gusts: vec![Gust {
                at: 1.0,
                duration: 2.0,
                velocity: [1.0, 0.0, 0.0],
            }],
            ..WindConfig::default()
        };
        let mut w = Wind::new(&cfg, 1);
        w.advance(0.01);
        assert_eq!(w.velocity(0.5), Vector3::zeros());
        assert!((w.velocity(2.0).x - 1.0).abs() < 1e-12);
        assert!((w.velocity(1.5).x - 0.5).abs() < 1e-12);
        assert_eq!(w.velocity(3.5), Vector3::zeros());
        assert!(cfg.is_active());
        assert!(!WindConfig::default().is_active());
    }

    #[test]
    fn the_same_seed_blows_the_same_wind() {
        let cfg = WindConfig {
            mean: 0.5,
            turbulence: 0.2,
            ..WindConfig::default()
        };
        let (mut a, mut b) = (Wind::new(&cfg, 3), Wind::new(&cfg, 3));
        let mut c = Wind::new(&cfg, 4);
        for _ in 0..100 {
            a.advance(0.01);
            b.advance(0.01);
            c.advance(0.01);
        }
        assert_eq!(a.velocity(1.0), b.velocity(1.0));
        assert_ne!(a.velocity(1.0), c.velocity(1.0));
    }

    #[test]
    fn bad_values_name_their_key() {
        let cfg = WindConfig {
            turbulence: -1.0,
            ..WindConfig::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("wind.turbulence"), "{e}");
    }
}
