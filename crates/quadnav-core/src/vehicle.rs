//! Vehicle parameters (SPEC §3), the rotor layout and the allocation between rotor speeds and
//! collective thrust / body torques. This file is the one place that defines rotor order, positions
//! and spin directions; the mixer used by every controller is the inverse defined here.

use nalgebra::{Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::error::{positive, CoreError};
use crate::limits::in_range;

/// Number of rotors.
pub const N_ROTORS: usize = 4;

/// Rotor positions in the body frame (x forward, y left), in m, in motor order 0..3:
/// prop0 (+,−), prop1 (−,−), prop2 (−,+), prop3 (+,+), scaled by `arm_xy` (gym-pybullet-drones cf2x.urdf).
pub const ROTOR_SIGNS_XY: [[f64; 2]; N_ROTORS] =
    [[1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]];

/// Yaw reaction sign of each rotor: τz = km · Σ sign_i · rpm_i² (SPEC §3).
pub const ROTOR_YAW_SIGNS: [f64; N_ROTORS] = [-1.0, 1.0, -1.0, 1.0];

/// Vehicle parameters. Defaults are the Crazyflie 2.x "cf2x" of gym-pybullet-drones
/// (`assets/cf2x.urdf`); other airframes load from TOML with the same keys.
/// In a vehicle TOML file every key is required (a missing `mass` is an error, not cf2x's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Name of the airframe.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Arm length (centre to rotor), m. Informational; the geometry uses `rotor_xy`.
    pub arm: f64,
    /// |x| = |y| offset of every rotor centre from the body origin, m.
    pub rotor_xy: f64,
    /// Thrust coefficient, N / RPM² (thrust per rotor = kf · rpm²).
    pub kf: f64,
    /// Torque coefficient, N·m / RPM² (yaw torque per rotor = km · rpm²).
    pub km: f64,
    /// Diagonal of the inertia tensor in the body frame, kg·m².
    pub inertia: [f64; 3],
    /// Maximum collective thrust over weight (at g = 9.8 m/s² in cf2x's definition).
    pub thrust_to_weight: f64,
    /// Propeller radius, m (used by ground effect).
    pub prop_radius: f64,
    /// Rotor-drag coefficients (xy, z), N per (m/s · rad/s) (gym-pybullet-drones `DRAG_COEFF`).
    pub drag_xy: f64,
    /// See `drag_xy`.
    pub drag_z: f64,
    /// Ground-effect coefficient (gym-pybullet-drones `GND_EFF_COEFF`), dimensionless.
    pub ground_effect_coeff: f64,
    /// First-order motor time constant, s (only used when motor lag is switched on).
    pub motor_time_constant: f64,
    /// Collision cylinder radius, m (axis along body z).
    pub collision_radius: f64,
    /// Collision cylinder height, m, centred on the body origin.
    pub collision_height: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        Self::cf2x()
    }
}

impl Vehicle {
    /// The built-in Crazyflie 2.x X configuration (SPEC §3).
    pub fn cf2x() -> Self {
        Self {
            name: "cf2x".into(),
            mass: 0.027,
            arm: 0.0397,
            rotor_xy: 0.028,
            kf: 3.16e-10,
            km: 7.94e-12,
            inertia: [1.4e-5, 1.4e-5, 2.17e-5],
            thrust_to_weight: 2.25,
            prop_radius: 0.0231348,
            drag_xy: 9.1785e-7,
            drag_z: 10.311e-7,
            ground_effect_coeff: 11.36859,
            // RotorPy's crazyflie_params.py uses 0.072 s (peers.md); off unless switched on.
            motor_time_constant: 0.072,
            collision_radius: 0.06,
            collision_height: 0.025,
        }
    }

    /// Parses a vehicle TOML document; `source` names the file in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, CoreError> {
        let v: Vehicle = toml::from_str(text)
            .map_err(|e| CoreError::invalid(source, e.to_string().trim().to_string()))?;
        v.validate("vehicle")?;
        Ok(v)
    }

    /// Checks every parameter against a plausible range for a multirotor (from sub-10 g micro
    /// drones to ~100 kg lifters); errors name `prefix.key`, the range and the unit.
    pub fn validate(&self, prefix: &str) -> Result<(), CoreError> {
        let k = |s: &str| format!("{prefix}.{s}");
        in_range(&k("mass"), self.mass, 1e-3, 100.0, "kg")?;
        in_range(&k("arm"), self.arm, 1e-3, 5.0, "m")?;
        in_range(&k("rotor_xy"), self.rotor_xy, 1e-3, 5.0, "m")?;
        in_range(&k("kf"), self.kf, 1e-14, 1e-3, "N/RPM²")?;
        in_range(&k("km"), self.km, 1e-16, 1e-4, "N·m/RPM²")?;
        for (i, j) in self.inertia.iter().enumerate() {
            in_range(&format!("{prefix}.inertia[{i}]"), *j, 1e-9, 100.0, "kg·m²")?;
        }
        // Principal moments of a rigid body: each at most the sum of the other two.
        let j = self.inertia;
        for i in 0..3 {
            let others = j[(i + 1) % 3] + j[(i + 2) % 3];
            if j[i] > others * (1.0 + 1e-9) {
                return Err(CoreError::invalid(
                    format!("{prefix}.inertia[{i}]"),
                    format!(
                        "{} kg·m² exceeds the sum of the other two principal moments ({} kg·m²): no rigid body has these moments",
                        crate::limits::number(j[i]),
                        crate::limits::number(others)
                    ),
                ));
            }
        }
        in_range(&k("thrust_to_weight"), self.thrust_to_weight, 0.0, 20.0, "")?;
        if self.thrust_to_weight <= 1.0 {
            return Err(CoreError::invalid(
                k("thrust_to_weight"),
                format!(
                    "must be > 1 for the vehicle to lift off, got {}",
                    self.thrust_to_weight
                ),
            ));
        }
        in_range(&k("prop_radius"), self.prop_radius, 1e-3, 2.0, "m")?;
        in_range(&k("drag_xy"), self.drag_xy, 0.0, 1e-2, "N/(m/s·rad/s)")?;
        in_range(&k("drag_z"), self.drag_z, 0.0, 1e-2, "N/(m/s·rad/s)")?;
        in_range(
            &k("ground_effect_coeff"),
            self.ground_effect_coeff,
            0.0,
            1e3,
            "",
        )?;
        in_range(
            &k("motor_time_constant"),
            self.motor_time_constant,
            1e-4,
            1.0,
            "s",
        )?;
        in_range(
            &k("collision_radius"),
            self.collision_radius,
            1e-3,
            5.0,
            "m",
        )?;
        in_range(
            &k("collision_height"),
            self.collision_height,
            1e-3,
            5.0,
            "m",
        )?;
        positive(&k("mass"), self.mass)?;
        // The derived motor limit must be a sane number too (an absurd kf against a heavy
        // airframe would ask for rotors faster than any motor).
        let max_rpm = self.max_rpm(9.8);
        if !(max_rpm.is_finite() && max_rpm <= 1e6) {
            return Err(CoreError::invalid(
                k("kf"),
                format!(
                    "gives a maximum rotor speed of {max_rpm:e} RPM for mass {} kg (at most 1e6 RPM)",
                    self.mass
                ),
            ));
        }
        Ok(())
    }

    /// Weight m·g, N.
    pub fn weight(&self, gravity: f64) -> f64 {
        self.mass * gravity
    }

    /// Rotor speed at which the four rotors together carry the weight, RPM.
    pub fn hover_rpm(&self, gravity: f64) -> f64 {
        (self.weight(gravity) / (4.0 * self.kf)).sqrt()
    }

    /// Maximum rotor speed, RPM: sqrt(thrust_to_weight · m g / (4 kf)) (cf2x: 21702.6 at g = 9.8).
    pub fn max_rpm(&self, gravity: f64) -> f64 {
        (self.thrust_to_weight * self.weight(gravity) / (4.0 * self.kf)).sqrt()
    }

    /// Maximum collective thrust, N (cf2x: 0.595 N at g = 9.8).
    pub fn max_thrust(&self, gravity: f64) -> f64 {
        4.0 * self.kf * self.max_rpm(gravity).powi(2)
    }

    /// Maximum roll/pitch torque (two rotors at max, two at zero), N·m.
    pub fn max_xy_torque(&self, gravity: f64) -> f64 {
        2.0 * self.rotor_xy * self.kf * self.max_rpm(gravity).powi(2)
    }

    /// Maximum yaw torque (two rotors at max, two at zero), N·m.
    pub fn max_z_torque(&self, gravity: f64) -> f64 {
        2.0 * self.km * self.max_rpm(gravity).powi(2)
    }

    /// Inertia diagonal as a vector, kg·m².
    pub fn inertia_vec(&self) -> Vector3<f64> {
        Vector3::from(self.inertia)
    }

    /// Rotor centre positions in the body frame, m.
    pub fn rotor_positions_body(&self) -> [Vector3<f64>; N_ROTORS] {
        ROTOR_SIGNS_XY.map(|[sx, sy]| Vector3::new(sx * self.rotor_xy, sy * self.rotor_xy, 0.0))
    }

    /// The allocation matrix A with [T, τx, τy, τz]ᵀ = A · rpm² (SPEC §3).
    pub fn allocation_matrix(&self) -> Matrix4<f64> {
        let mut a = Matrix4::zeros();
        for i in 0..N_ROTORS {
            let [sx, sy] = ROTOR_SIGNS_XY[i];
            a[(0, i)] = self.kf;
            // τ = r × F ẑ = (y F, −x F, 0)
            a[(1, i)] = sy * self.rotor_xy * self.kf;
            a[(2, i)] = -sx * self.rotor_xy * self.kf;
            a[(3, i)] = ROTOR_YAW_SIGNS[i] * self.km;
        }
        a
    }

    /// Collective thrust (N) and body torques (N·m) produced by the rotor speeds `rpm` (RPM).
    pub fn wrench_from_rpm(&self, rpm: &[f64; N_ROTORS]) -> (f64, Vector3<f64>) {
        let sq = Vector4::from_iterator(rpm.iter().map(|r| r * r));
        let w = self.allocation_matrix() * sq;
        (w[0], Vector3::new(w[1], w[2], w[3]))
    }

    /// The mixer: rotor speeds (RPM, clipped to [0, max RPM]) that produce collective thrust
    /// `thrust` (N) and body torques `torque` (N·m) as closely as the limits allow.
    pub fn rpm_from_wrench(
        &self,
        thrust: f64,
        torque: &Vector3<f64>,
        gravity: f64,
    ) -> [f64; N_ROTORS] {
        self.mixer(gravity).rpm(thrust, torque)
    }

    /// The mixer with its matrix and motor limit computed once, for loops that call it at 240 Hz.
    pub fn mixer(&self, gravity: f64) -> Mixer {
        Mixer {
            matrix: self.mixer_matrix(),
            max_rpm: self.max_rpm(gravity),
        }
    }

    /// Inverse of [`Vehicle::allocation_matrix`]: rpm² = M · [T, τx, τy, τz]ᵀ.
    pub fn mixer_matrix(&self) -> Matrix4<f64> {
        // Closed form of the inverse for the symmetric X layout (checked against `allocation_matrix`
        // in the tests): each rotor gets T/4 plus its share of each torque.
        let mut m = Matrix4::zeros();
        for i in 0..N_ROTORS {
            let [sx, sy] = ROTOR_SIGNS_XY[i];
            m[(i, 0)] = 1.0 / (4.0 * self.kf);
            m[(i, 1)] = sy / (4.0 * self.rotor_xy * self.kf);
            m[(i, 2)] = -sx / (4.0 * self.rotor_xy * self.kf);
            m[(i, 3)] = ROTOR_YAW_SIGNS[i] / (4.0 * self.km);
        }
        m
    }
}

/// [`Vehicle::rpm_from_wrench`] with the vehicle-dependent parts precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    matrix: Matrix4<f64>,
    max_rpm: f64,
}

impl Mixer {
    /// Rotor speeds (RPM, within [0, max RPM]) for collective thrust `thrust` (N) and body
    /// torques `torque` (N·m). When the rotors cannot produce the wrench, it is desaturated in
    /// priority order, as PX4's multirotor mixer does: roll and pitch first (the collective
    /// thrust shifts down, or up, until they fit, and only if their spread alone exceeds the
    /// rotors' range are they scaled down), then yaw with what is left, scaled to fit.
    /// A non-finite wrench gives non-finite speeds (so the caller's finiteness check rejects it
    /// rather than flying all rotors at 0).
    pub fn rpm(&self, thrust: f64, torque: &Vector3<f64>) -> [f64; N_ROTORS] {
        if !(thrust.is_finite() && torque.iter().all(|v| v.is_finite())) {
            return [f64::NAN; N_ROTORS];
        }
        let col = |j: usize| {
            Vector4::new(
                self.matrix[(0, j)],
                self.matrix[(1, j)],
                self.matrix[(2, j)],
                self.matrix[(3, j)],
            )
        };
        let top = self.max_rpm * self.max_rpm;
        // Squared speeds: collective share, roll/pitch part, yaw part.
        let base = col(0) * thrust;
        let rp = col(1) * torque.x + col(2) * torque.y;
        let yaw = col(3) * torque.z;
        let c = base[0];
        let (lo, hi) = (rp.min(), rp.max());
        let (rp, c) = if hi - lo > top {
            // Roll/pitch alone exceed the rotors' range: scale them into it, centred.
            let f = top / (hi - lo);
            (rp * f, -lo * f)
        } else {
            // Shift the collective so that roll/pitch fit (thrust gives way to attitude).
            // max/min, not clamp: rounding may leave top − hi a hair below −lo.
            (rp, c.max(-lo).min(top - hi))
        };
        let sq = rp.add_scalar(c);
        // Yaw: the largest share in [0, 1] that keeps every rotor in range.
        let mut share: f64 = 1.0;
        for i in 0..N_ROTORS {
            let y = yaw[i];
            if y > 0.0 {
                share = share.min((top - sq[i]).max(0.0) / y);
            } else if y < 0.0 {
                share = share.min(sq[i].max(0.0) / -y);
            }
        }
        let sq = sq + yaw * share.clamp(0.0, 1.0);
        [0, 1, 2, 3].map(|i| sq[i].max(0.0).sqrt().min(self.max_rpm))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.8;

    #[test]
    fn derived_constants_match_spec() {
        let v = Vehicle::cf2x();
        assert!((v.hover_rpm(G) - 14468.4).abs() < 0.1, "{}", v.hover_rpm(G));
        assert!((v.max_rpm(G) - 21702.6).abs() < 0.1, "{}", v.max_rpm(G));
        assert!(
            (v.max_thrust(G) - 0.595).abs() < 1e-3,
            "{}",
            v.max_thrust(G)
        );
    }

    #[test]
    fn allocation_matches_spec_torque_formulas() {
        let v = Vehicle::cf2x();
        let rpm = [12000.0, 13000.0, 14000.0, 15500.0];
        let f: Vec<f64> = rpm.iter().map(|r| v.kf * r * r).collect();
        let tx = 0.028 * (-f[0] - f[1] + f[2] + f[3]);
        let ty = 0.028 * (-f[0] + f[1] + f[2] - f[3]);
        let tz = v.km * (-rpm[0].powi(2) + rpm[1].powi(2) - rpm[2].powi(2) + rpm[3].powi(2));
        let (thrust, tau) = v.wrench_from_rpm(&rpm);
        assert!((thrust - f.iter().sum::<f64>()).abs() < 1e-15);
        assert!((tau.x - tx).abs() < 1e-15, "{} {}", tau.x, tx);
        assert!((tau.y - ty).abs() < 1e-15, "{} {}", tau.y, ty);
        assert!((tau.z - tz).abs() < 1e-15, "{} {}", tau.z, tz);
    }

    #[test]
    fn mixer_inverts_allocation() {
        let v = Vehicle::cf2x();
        let prod = v.allocation_matrix() * v.mixer_matrix();
        assert!((prod - Matrix4::identity()).abs().max() < 1e-9, "{prod}");
        let rpm = [12000.0, 13000.0, 14000.0, 15500.0];
        let (t, tau) = v.wrench_from_rpm(&rpm);
        let back = v.rpm_from_wrench(t, &tau, G);
        for i in 0..4 {
            assert!((back[i] - rpm[i]).abs() < 1e-6);
        }
    }

    #[test]
    fn desaturation_keeps_roll_and_pitch_before_thrust_and_yaw() {
        let v = Vehicle::cf2x();
        let max = v.max_rpm(G);
        let in_range = |rpm: &[f64; 4]| rpm.iter().all(|r| (0.0..=max + 1e-9).contains(r));
        // Near-full thrust plus a roll torque: the roll torque is delivered exactly, the
        // collective gives way.
        let tau = Vector3::new(0.004, -0.002, 0.0);
        let rpm = v.rpm_from_wrench(0.58, &tau, G);
        let (t, got) = v.wrench_from_rpm(&rpm);
        assert!(in_range(&rpm), "{rpm:?}");
        assert!(
            (got.x - tau.x).abs() < 1e-9 && (got.y - tau.y).abs() < 1e-9,
            "{got}"
        );
        assert!(t < 0.58 && t > 0.3, "{t}");
        // Clipping rotor by rotor (the old mixer) would have lost part of the roll torque.
        let sq = v.mixer_matrix() * Vector4::new(0.58, tau.x, tau.y, 0.0);
        let clipped = [0, 1, 2, 3].map(|i| sq[i].max(0.0).sqrt().min(max));
        let (_, naive) = v.wrench_from_rpm(&clipped);
        assert!((naive.x - tau.x).abs() > 1e-4, "{naive}");
        // Roll plus a yaw torque the rotors cannot add on top: roll kept, yaw reduced, same sign.
        let tau = Vector3::new(0.006, 0.0, 0.002);
        let rpm = v.rpm_from_wrench(0.3, &tau, G);
        let (_, got) = v.wrench_from_rpm(&rpm);
        assert!(in_range(&rpm), "{rpm:?}");
        assert!((got.x - tau.x).abs() < 1e-9, "{got}");
        assert!(got.z > 0.0 && got.z < tau.z, "{got}");
        // Roll and pitch beyond what the rotors can give at any thrust: scaled, direction kept.
        let tau = Vector3::new(0.03, 0.02, 0.0);
        let rpm = v.rpm_from_wrench(0.3, &tau, G);
        let (_, got) = v.wrench_from_rpm(&rpm);
        assert!(in_range(&rpm), "{rpm:?}");
        assert!(
            got.x > 0.0 && (got.y / got.x - tau.y / tau.x).abs() < 1e-9,
            "{got}"
        );
        // Inside the envelope nothing changes.
        let tau = Vector3::new(0.001, 0.0005, 0.0002);
        let rpm = v.rpm_from_wrench(0.3, &tau, G);
        let (t, got) = v.wrench_from_rpm(&rpm);
        assert!(
            (t - 0.3).abs() < 1e-12 && (got - tau).norm() < 1e-12,
            "{t} {got}"
        );
    }

    #[test]
    fn mixer_saturates_at_the_motor_limits() {
        let v = Vehicle::cf2x();
        // Far more thrust than the rotors have: every motor at its maximum.
        let rpm = v.rpm_from_wrench(10.0, &Vector3::zeros(), G);
        assert!(
            rpm.iter().all(|r| (*r - v.max_rpm(G)).abs() < 1e-9),
            "{rpm:?}"
        );
        // A roll torque larger than half the thrust can give: rotors 0 and 1 stop.
        let rpm = v.rpm_from_wrench(0.1, &Vector3::new(0.01, 0.0, 0.0), G);
        assert_eq!((rpm[0], rpm[1]), (0.0, 0.0), "{rpm:?}");
        assert!(rpm[2] > 0.0 && rpm[3] > 0.0);
    }

    #[test]
    fn vehicle_toml_rejects_unknown_and_negative() {
        let e = Vehicle::from_toml_str("mass = 0.03\nwings = 2\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("wings"), "{e}");
        let full = toml::to_string(&Vehicle::cf2x()).unwrap();
        let with_mass = |m: &str| full.replace("mass = 0.027", &format!("mass = {m}"));
        let e = Vehicle::from_toml_str(&with_mass("-0.03"), "x.toml").unwrap_err();
        assert!(e.to_string().contains("vehicle.mass"), "{e}");
        // Physically absurd values name the key and its range.
        for m in ["1e308", "1e-300"] {
            let e = Vehicle::from_toml_str(&with_mass(m), "x.toml").unwrap_err();
            assert!(
                e.to_string().contains("vehicle.mass") && e.to_string().contains("kg"),
                "{e}"
            );
        }
        let v = Vehicle::from_toml_str(&with_mass("0.05"), "x.toml").unwrap();
        assert_eq!(v.mass, 0.05);
        assert_eq!(v.kf, Vehicle::cf2x().kf);
        // Every key is required: a partial file is not silently completed with cf2x's values.
        let e = Vehicle::from_toml_str("name = \"heavy\"\nmass = 0.05\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("missing field"), "{e}");
    }
}
