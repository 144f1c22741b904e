//! Controller settings: plain serde structs, embedded verbatim as a scenario's `[controller]`
//! table (`controller.mpc.horizon`, `controller.attitude.law`, `controller.pid.rate_hz`, ...).
//! Every field has a documented default; `validate()` names the offending key.

use serde::{Deserialize, Serialize};

use quadnav_core::error::positive;
use quadnav_core::limits::in_range as range;

use crate::error::ControlError;

/// All controller settings. TOML: `[controller]`, `[controller.mpc]`, `[controller.attitude]`,
/// `[controller.pid]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Heading the MPC cascade flies: `"fixed"` (default: the reference's own yaw), `"path"`
    /// (along the reference velocity) or `"look_ahead"` (towards where the reference will be
    /// `yaw_look_ahead` s later, turning into curves before they come).
    pub yaw: YawMode,
    /// Look-ahead time of `yaw = "look_ahead"`, s (default 0.5).
    pub yaw_look_ahead: f64,
    /// Largest yaw rate the heading reference moves at, rad/s (default 2).
    pub yaw_rate_max: f64,
    /// The MPC position loop.
    pub mpc: MpcConfig,
    /// The attitude loop under the MPC.
    pub attitude: AttitudeConfig,
    /// The DSLPIDControl baseline.
    pub pid: PidConfig,
    /// How the MPC predicts the obstacles it observes along its horizon.
    pub prediction: PredictionConfig,
    /// The reactive ORCA safety layer between the MPC and the attitude loop.
    pub reactive: ReactiveConfig,
}

/// Prediction model of the observed (moving or appearing) obstacles. TOML:
/// `[controller.prediction]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PredictionConfig {
    /// `"constant_velocity"` (default, the paper's: the last observed position moved on at the
    /// estimated velocity), `"uncertain"` (the same centre, radius inflated along the horizon by
    /// the observed acceleration and the position noise) or `"oracle"` (the scenario's exact
    /// future: an ablation only, not something a real robot has).
    pub model: PredictionModel,
    /// Uncertain model: inflation = `sigmas` · (σ_p + ½·a_rms·τ²) at look-ahead τ (default 1).
    pub sigmas: f64,
    /// Uncertain model: largest inflation, m (default 0.3).
    pub max_inflation: f64,
}

/// See [`PredictionConfig::model`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PredictionModel {
    /// Constant velocity from the last observation.
    #[default]
    ConstantVelocity,
    /// Constant velocity, radius growing with the observed acceleration.
    Uncertain,
    /// The exact future (ablation).
    Oracle,
}

impl PredictionModel {
    /// Every model, in table order.
    pub const ALL: [PredictionModel; 3] = [Self::Oracle, Self::ConstantVelocity, Self::Uncertain];

    /// Name as in the TOML.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ConstantVelocity => "constant_velocity",
            Self::Uncertain => "uncertain",
            Self::Oracle => "oracle",
        }
    }
}

impl std::str::FromStr for PredictionModel {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                ControlError::invalid(
                    "controller.prediction.model",
                    format!(
                        "unknown model `{s}` (expected constant_velocity, uncertain or oracle)"
                    ),
                )
            })
    }
}

impl Default for PredictionConfig {
    fn default() -> Self {
        Self {
            model: PredictionModel::ConstantVelocity,
            sigmas: 1.0,
            max_inflation: 0.3,
        }
    }
}

impl PredictionConfig {
    /// Checks every value; errors name `<prefix>.<key>`.
    pub fn validate(&self, prefix: &str) -> Result<(), ControlError> {
        range(&format!("{prefix}.sigmas"), self.sigmas, 0.0, 10.0, "")?;
        range(
            &format!("{prefix}.max_inflation"),
            self.max_inflation,
            0.0,
            5.0,
            "m",
        )?;
        Ok(())
    }
}

/// How the MPC cascade chooses its heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum YawMode {
    /// The reference's yaw (0 for the shipped references).
    #[default]
    Fixed,
    /// Along the reference velocity (held when it is slower than 0.05 m/s).
    Path,
    /// Towards the reference position `yaw_look_ahead` s ahead (held when that is within 5 cm).
    LookAhead,
}

impl YawMode {
    /// Name as in the TOML.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Fixed => "fixed",
            Self::Path => "path",
            Self::LookAhead => "look_ahead",
        }
    }
}

impl ControllerConfig {
    /// Checks every value; errors name `controller.<table>.<key>`.
    pub fn validate(&self) -> Result<(), ControlError> {
        range(
            "controller.yaw_look_ahead",
            self.yaw_look_ahead,
            0.0,
            60.0,
            "s",
        )?;
        positive("controller.yaw_rate_max", self.yaw_rate_max)?;
        range(
            "controller.yaw_rate_max",
            self.yaw_rate_max,
            1e-3,
            100.0,
            "rad/s",
        )?;
        self.mpc.validate("controller.mpc")?;
        self.attitude.validate("controller.attitude")?;
        self.pid.validate("controller.pid")?;
        self.prediction.validate("controller.prediction")?;
        self.reactive.validate("controller.reactive")?;
        Ok(())
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            yaw: YawMode::Fixed,
            yaw_look_ahead: 0.5,
            yaw_rate_max: 2.0,
            mpc: MpcConfig::default(),
            attitude: AttitudeConfig::default(),
            pid: PidConfig::default(),
            prediction: PredictionConfig::default(),
            reactive: ReactiveConfig::default(),
        }
    }
}

pub use crate::qp::Backend;

/// How the MPC's tilt inputs become the attitude target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TiltMapping {
    /// Roll and pitch are the inputs themselves (the model's small-angle map a = g·θ; the
    /// paper's; default).
    #[default]
    SmallAngle,
    /// The inputs are read as the accelerations the model gives them (a_x = g·θ, a_y = −g·φ,
    /// a_z = u1/m) and the attitude target is the one whose tilted thrust produces exactly those
    /// accelerations with the tilt-compensated thrust: θ = atan2(a_x', g + a_z),
    /// φ = atan2(−a_y', √(a_x'² + (g + a_z)²)) in the heading frame. Equal for small tilts; at
    /// large ones it removes the model's tan θ ≈ θ error.
    Exact,
}

/// Terminal cost ‖x_N − x_ref,N‖²_P.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TerminalCost {
    /// P solves the discrete algebraic Riccati equation of the model with Q and R (computed once).
    #[default]
    Riccati,
    /// P = Q.
    Q,
}

/// The MPC of SPEC §6 / paper §III-B. TOML: `[controller.mpc]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcConfig {
    /// QP solver: `"riccati"` (default, stage-structured interior point), `"clarabel"` or `"osqp"`
    /// (crate feature `osqp`).
    pub backend: Backend,
    /// Outer-loop rate, Hz; the model step is dt = 1/rate_hz (default 48).
    pub rate_hz: f64,
    /// Horizon N, steps (default 48, i.e. 1 s).
    pub horizon: usize,
    /// State weights Q on [x, y, z, vx, vy, vz] (m⁻², (m/s)⁻²); default (10, 10, 10, 1, 1, 1).
    pub q: [f64; 6],
    /// Input weights R on [u1 (N⁻²), φ, θ (rad⁻²)]; default (10, 1, 1).
    pub r: [f64; 3],
    /// Terminal weight: `"riccati"` (default) or `"q"`.
    pub terminal: TerminalCost,
    /// Lower bound of the thrust deviation u1 from hover, N (default −0.2).
    pub thrust_min: f64,
    /// Upper bound of u1, N (default 0.3).
    pub thrust_max: f64,
    /// Bound on |φ| and |θ|, rad (default 0.5).
    pub tilt_max: f64,
    /// Small-angle (default) or exact map from the tilt inputs to the attitude target.
    pub tilt_mapping: TiltMapping,
    /// Time constant of the disturbance estimate, s (default 0: off). When on, the acceleration
    /// the model does not explain (v̇ measured − B·u applied, over each MPC period) is low-pass
    /// filtered into d̂ and cancelled through the inputs, so that a constant push (a heavier
    /// plant, a steady wind) leaves no tracking offset (offset-free MPC).
    pub disturbance_tau: f64,
    /// Obstacles given half-spaces at once: the nearest M (default 5; 0 disables avoidance).
    pub max_obstacles: usize,
    /// Obstacles farther than this from the current position and predicted path are ignored, m
    /// (default 3).
    pub obstacle_range: f64,
    /// Clearance kept beyond the drone's bounding radius, m (default 0.05).
    pub obstacle_margin: f64,
    /// Linear slack penalty, per m (default 1000).
    pub slack_linear: f64,
    /// Quadratic slack penalty, per m² (default 1000).
    pub slack_quadratic: f64,
    /// Extra clearance kept from fixed obstacles (pillars, tables, boxes) beyond
    /// `obstacle_margin`, m (default 0). Their half-spaces are taken with this much more
    /// inflation; observed obstacles (moving and appearing ones) are not affected. The MPC's
    /// model has no attitude lag, so a plan that brakes hard along a fixed obstacle's plane is
    /// flown a few centimetres past it; this keeps that overshoot off the obstacle without
    /// pushing the observed obstacles' planes out.
    pub static_margin: f64,
    /// Barrier time τ of observed obstacles (moving and appearing ones), s (default 0: off).
    /// Each observed obstacle's half-space nᵀp ≥ b gets a row on the state too,
    /// nᵀ(v − v_o) ≥ −(nᵀp − b)/τ (v_o: the obstacle's predicted velocity at that stage), priced
    /// like the half-space: the plan may close on an observed obstacle only as fast as its
    /// distance allows (a discrete control barrier function). In `scenarios/crowd.toml` it cost more collisions than it saved
    /// (BENCHMARKS.md), so the crowd leaves it off.
    pub barrier_time: f64,
    /// Observed obstacles closer together than this, edge to edge (m, default 0: off), are one:
    /// each one's half-space takes the normal of the group's convex hull toward the
    /// linearisation point (out through the nearest side where that point is between them),
    /// so the plan passes the group instead of threading a gap between two of its members that
    /// the prediction shows open while its members close it.
    pub group_gap: f64,
    /// Personal space kept around observed obstacles (moving and appearing ones) beyond
    /// `obstacle_margin`, m (default 0: off). Each observed obstacle's half-space gets a second, cheaper row pushed
    /// out by this much: the drone keeps its distance from them when it can, and gives the
    /// room up (its slack) when the reference pulls it through, still held off by the first.
    pub personal_space: f64,
    /// Linear slack price of the personal-space rows, per m (default 40).
    pub personal_space_linear: f64,
    /// Quadratic slack price of the personal-space rows, per m² (default 100).
    pub personal_space_quadratic: f64,
    /// Linear slack price of the floor and flight-box rows, per m (default 10000).
    pub bounds_slack_linear: f64,
    /// Quadratic slack price of the floor and flight-box rows, per m² (default 10000).
    pub bounds_slack_quadratic: f64,
    /// Solver iteration limit (default 2000, OSQP's; clarabel uses min(this, 200), riccati
    /// min(this, 100) per attempt). A cap of 250 would keep OSQP inside the control period but
    /// its capped iterates cut 1–5 cm into obstacle margins (tests/mpc_keeps_prediction_out_of_
    /// obstacle.rs), so the default stays.
    pub max_iter: u32,
    /// Absolute and relative tolerance of OSQP (default 1e-4).
    pub eps: f64,
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self {
            backend: Backend::Riccati,
            rate_hz: 48.0,
            horizon: 48,
            q: [10.0, 10.0, 10.0, 1.0, 1.0, 1.0],
            r: [10.0, 1.0, 1.0],
            terminal: TerminalCost::Riccati,
            thrust_min: -0.2,
            thrust_max: 0.3,
            tilt_max: 0.5,
            tilt_mapping: TiltMapping::SmallAngle,
            disturbance_tau: 0.0,
            max_obstacles: 5,
            obstacle_range: 3.0,
            obstacle_margin: 0.05,
            static_margin: 0.0,
            barrier_time: 0.0,
            group_gap: 0.0,
            slack_linear: 1000.0,
            slack_quadratic: 1000.0,
            personal_space: 0.0,
            personal_space_linear: 40.0,
            personal_space_quadratic: 100.0,
            bounds_slack_linear: 1e4,
            bounds_slack_quadratic: 1e4,
            max_iter: 2000,
            eps: 1e-4,
        }
    }
}

impl MpcConfig {
    /// Model and control step dt, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Checks every value; errors name `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), ControlError> {
        let k = |s: &str| format!("{prefix}.{s}");
        range(&k("rate_hz"), self.rate_hz, 1.0, 1e4, "Hz")?;
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return Err(ControlError::invalid(
                k("horizon"),
                format!("must be in 1..={MAX_HORIZON}, got {}", self.horizon),
            ));
        }
        for (i, w) in self.q.iter().enumerate() {
            range(&format!("{prefix}.q[{i}]"), *w, 0.0, WEIGHT_MAX, "")?;
        }
        for (i, w) in self.r.iter().enumerate() {
            positive(&format!("{prefix}.r[{i}]"), *w)?;
            range(&format!("{prefix}.r[{i}]"), *w, WEIGHT_MIN, WEIGHT_MAX, "")?;
        }
        range(&k("thrust_min"), self.thrust_min, -1e3, 1e3, "N")?;
        range(&k("thrust_max"), self.thrust_max, -1e3, 1e3, "N")?;
        if !(self.thrust_min < 0.0 && self.thrust_max > 0.0) {
            return Err(ControlError::invalid(
                k("thrust_min"),
                format!(
                    "need thrust_min < 0 < thrust_max (hover strictly inside the range), got [{}, {}]",
                    self.thrust_min, self.thrust_max
                ),
            ));
        }
        positive(&k("tilt_max"), self.tilt_max)?;
        if !(self.disturbance_tau.is_finite() && (0.0..=100.0).contains(&self.disturbance_tau)) {
            return Err(ControlError::invalid(
                k("disturbance_tau"),
                format!("must be in [0, 100] s, got {}", self.disturbance_tau),
            ));
        }
        if self.tilt_max >= std::f64::consts::FRAC_PI_2 {
            return Err(ControlError::invalid(
                k("tilt_max"),
                format!("must be below π/2 rad, got {}", self.tilt_max),
            ));
        }
        if self.max_obstacles > MAX_OBSTACLES {
            return Err(ControlError::invalid(
                k("max_obstacles"),
                format!("must be ≤ {MAX_OBSTACLES}, got {}", self.max_obstacles),
            ));
        }
        range(&k("obstacle_range"), self.obstacle_range, 0.0, 1e4, "m")?;
        range(&k("obstacle_margin"), self.obstacle_margin, 0.0, 10.0, "m")?;
        range(&k("static_margin"), self.static_margin, 0.0, 10.0, "m")?;
        range(&k("barrier_time"), self.barrier_time, 0.0, 10.0, "s")?;
        range(&k("group_gap"), self.group_gap, 0.0, 10.0, "m")?;
        range(
            &k("slack_linear"),
            self.slack_linear,
            0.0,
            SLACK_MAX,
            "per m",
        )?;
        positive(&k("slack_quadratic"), self.slack_quadratic)?;
        range(
            &k("slack_quadratic"),
            self.slack_quadratic,
            WEIGHT_MIN,
            SLACK_MAX,
            "per m²",
        )?;
        range(&k("personal_space"), self.personal_space, 0.0, 10.0, "m")?;
        range(
            &k("personal_space_linear"),
            self.personal_space_linear,
            0.0,
            SLACK_MAX,
            "per m",
        )?;
        positive(
            &k("personal_space_quadratic"),
            self.personal_space_quadratic,
        )?;
        range(
            &k("personal_space_quadratic"),
            self.personal_space_quadratic,
            WEIGHT_MIN,
            SLACK_MAX,
            "per m²",
        )?;
        range(
            &k("bounds_slack_linear"),
            self.bounds_slack_linear,
            0.0,
            SLACK_MAX,
            "per m",
        )?;
        positive(&k("bounds_slack_quadratic"), self.bounds_slack_quadratic)?;
        range(
            &k("bounds_slack_quadratic"),
            self.bounds_slack_quadratic,
            WEIGHT_MIN,
            SLACK_MAX,
            "per m²",
        )?;
        if self.max_iter == 0 || self.max_iter > MAX_SOLVER_ITERATIONS {
            return Err(ControlError::invalid(
                k("max_iter"),
                format!(
                    "must be in 1..={MAX_SOLVER_ITERATIONS}, got {}",
                    self.max_iter
                ),
            ));
        }
        positive(&k("eps"), self.eps)?;
        range(&k("eps"), self.eps, 1e-12, 1.0, "")?;
        if self.backend == Backend::Osqp && !cfg!(feature = "osqp") {
            return Err(ControlError::invalid(
                k("backend"),
                "`osqp` needs quadnav-control built with the cargo feature `osqp` \
                 (e.g. `cargo build --features quadnav-control/osqp`); use \"clarabel\"",
            ));
        }
        Ok(())
    }
}

/// Range of the MPC's cost weights: beyond it the Riccati equation and the QP lose every digit.
const WEIGHT_MIN: f64 = 1e-6;
const WEIGHT_MAX: f64 = 1e6;
/// Largest slack penalty.
const SLACK_MAX: f64 = 1e9;
/// Largest solver iteration limit.
pub const MAX_SOLVER_ITERATIONS: u32 = 100_000;
/// Largest attitude gain, s⁻² (the default roll/pitch kp is 900).
const GAIN_MAX: f64 = 1e6;

/// Longest accepted horizon, steps (a sanity bound on the QP size).
pub const MAX_HORIZON: usize = 400;
/// Most obstacles accepted in the QP at once.
pub const MAX_OBSTACLES: usize = 32;

/// Control law of the attitude loop under the MPC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AttitudeLaw {
    /// Torque-space PD(+I) on the rotation-matrix error, τ = J·(−kp∘e_R − kd∘ω − ki∘∫e_R) + ω×Jω,
    /// then the vehicle's mixer (default).
    #[default]
    Torque,
    /// DSLPIDControl's attitude law (gains of SPEC §6, PWM mixer), run at `rate_hz`.
    Dsl,
}

/// The attitude loop of the MPC cascade. TOML: `[controller.attitude]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AttitudeConfig {
    /// `"torque"` (default) or `"dsl"`.
    pub law: AttitudeLaw,
    /// Rate of the attitude loop, Hz (default 240, one call per plant step); its integrator and
    /// finite differences use dt = 1/rate_hz.
    pub rate_hz: f64,
    /// Proportional gains on the attitude error (roll, pitch, yaw), rad/s² per rad (torque law;
    /// default (900, 900, 100): 30 rad/s roll/pitch bandwidth).
    pub kp: [f64; 3],
    /// Derivative gains on the body rate, rad/s² per rad/s (torque law; default (48, 48, 16),
    /// damping ratio 0.8).
    pub kd: [f64; 3],
    /// Integral gains, rad/s² per rad·s (torque law; default 0).
    pub ki: [f64; 3],
    /// Divide the collective thrust by cos φ cos θ (the measured body-z tilt) so that its vertical
    /// part is m·g + u1, as the MPC's model assumes (default true).
    pub tilt_compensation: bool,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        Self {
            law: AttitudeLaw::Torque,
            rate_hz: 240.0,
            kp: [900.0, 900.0, 100.0],
            kd: [48.0, 48.0, 16.0],
            ki: [0.0; 3],
            tilt_compensation: true,
        }
    }
}

impl AttitudeConfig {
    /// Checks every value; errors name `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), ControlError> {
        range(&format!("{prefix}.rate_hz"), self.rate_hz, 1.0, 1e5, "Hz")?;
        for (name, g) in [("kp", self.kp), ("kd", self.kd), ("ki", self.ki)] {
            for (i, x) in g.iter().enumerate() {
                range(&format!("{prefix}.{name}[{i}]"), *x, 0.0, GAIN_MAX, "")?;
            }
        }
        Ok(())
    }
}

/// The DSLPIDControl baseline. TOML: `[controller.pid]`. Gains are the original's constants
/// (see `dslpid`), not settings, so that the baseline stays the published one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidConfig {
    /// Control rate, Hz (default 48, gym-pybullet-drones' `ctrl_freq`); the RPMs are held
    /// between updates.
    pub rate_hz: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        Self { rate_hz: 48.0 }
    }
}

impl PidConfig {
    /// Checks every value; errors name `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), ControlError> {
        range(&format!("{prefix}.rate_hz"), self.rate_hz, 1.0, 1e4, "Hz")?;
        Ok(())
    }
}

/// Finite and within [lo, hi] (a plausible range, so that the message points at the key, not at
/// the numerical trouble the value would cause later).
/// `[controller.reactive]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReactiveConfig {
    /// The layer on (default false).
    pub enabled: bool,
    /// ORCA time horizon: collisions within it are avoided, s (default 1.5).
    pub time_horizon: f64,
    /// Where along the MPC's plan the preferred velocity is read, s (default 0.25).
    pub look_ahead: f64,
    /// Time to reach the safe velocity, s (default 0.3).
    pub response_time: f64,
    /// Fastest safe velocity, m/s (default 1.5).
    pub max_speed: f64,
    /// Added to the drone's and the obstacles' radii, m (default 0.1).
    pub margin: f64,
}

impl Default for ReactiveConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            time_horizon: 1.5,
            look_ahead: 0.25,
            response_time: 0.3,
            max_speed: 1.5,
            margin: 0.1,
        }
    }
}

impl ReactiveConfig {
    /// Checks every value; errors name `<prefix>.<key>`.
    pub fn validate(&self, prefix: &str) -> Result<(), ControlError> {
        let check =
            |key: &str, v: f64, lo: f64, hi: f64| range(&format!("{prefix}.{key}"), v, lo, hi, "");
        check("time_horizon", self.time_horizon, 0.05, 20.0)?;
        check("look_ahead", self.look_ahead, 0.0, 5.0)?;
        check("response_time", self.response_time, 0.02, 5.0)?;
        check("max_speed", self.max_speed, 0.01, 20.0)?;
        check("margin", self.margin, 0.0, 2.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_toml_round_trips() {
        let c = ControllerConfig::default();
        c.validate().expect("defaults are valid");
        let text = "[mpc]\nhorizon = 30\n[attitude]\nlaw = \"dsl\"\n";
        let c: ControllerConfig = toml::from_str(text).expect("parses");
        assert_eq!(c.mpc.horizon, 30);
        assert_eq!(c.attitude.law, AttitudeLaw::Dsl);
        assert_eq!(c.mpc.q, MpcConfig::default().q);
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut c = ControllerConfig::default();
        c.mpc.horizon = 0;
        let e = c.validate().expect_err("horizon 0");
        assert!(e.to_string().contains("controller.mpc.horizon"), "{e}");
        let mut c = ControllerConfig::default();
        c.mpc.r[1] = f64::NAN;
        let e = c.validate().expect_err("NaN weight");
        assert!(e.to_string().contains("controller.mpc.r[1]"), "{e}");
        let e = toml::from_str::<ControllerConfig>("[mpc]\nhorizn = 3\n").expect_err("typo");
        assert!(e.to_string().contains("horizn"), "{e}");
    }

    #[cfg(not(feature = "osqp"))]
    #[test]
    fn osqp_without_feature_is_a_clear_error() {
        let mut c = ControllerConfig::default();
        c.mpc.backend = Backend::Osqp;
        let e = c.validate().expect_err("no osqp");
        assert!(e.to_string().contains("controller.mpc.backend"), "{e}");
        assert!(e.to_string().contains("feature"), "{e}");
    }
}
