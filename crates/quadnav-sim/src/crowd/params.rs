//! What a crowd is built from: each person's walking model and spec, the models' parameters
//! with their published defaults, and the checks they pass before anyone walks.

use quadnav_core::error::finite2 as finite2_checked;
use quadnav_core::limits::in_range;
use serde::{Deserialize, Serialize};

use super::{err, CrowdError};

/// How a person walks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WalkModel {
    /// Straight legs between uniformly random waypoints in a rectangle, with pauses.
    RandomWaypoint {
        /// Lower-left corner of the waypoint region, m (the centre is kept inside it).
        region_min: [f64; 2],
        /// Upper-right corner of the waypoint region, m.
        region_max: [f64; 2],
        /// Mean leg speed, m/s.
        speed_mean: f64,
        /// Standard deviation of the leg speed, m/s.
        speed_std: f64,
        /// Pause at each waypoint, s.
        pause_s: f64,
    },
    /// Helbing's social force toward goals (doors), crossing between them forever.
    SocialForce {
        /// Goals, m (at least two); the person starts heading to `goals[0]`.
        goals: Vec<[f64; 2]>,
        /// Mean desired speed, m/s (1.34 in the literature).
        speed_mean: f64,
        /// Standard deviation of the desired speed, m/s (0.26 in the literature).
        speed_std: f64,
    },
}

/// One person as configured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Start position, m.
    pub start: [f64; 2],
    /// Disc radius, m (≈ 0.2–0.3 for an adult's shoulders).
    pub radius: f64,
    /// Walking model.
    pub model: WalkModel,
    /// Whether the person avoids the drone (ORCA); `false` ignores it entirely.
    #[serde(default)]
    pub reacts: bool,
}

/// Model constants shared by all people; see the module docs for their sources.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CrowdParams {
    /// Social-force relaxation time τ, s.
    pub tau_s: f64,
    /// Person–person repulsion amplitude A, m/s².
    pub person_repulsion_a: f64,
    /// Person–person repulsion range B, m.
    pub person_repulsion_b: f64,
    /// Body (contact) force per metre of overlap, 1/s² (per unit mass); 0 disables it.
    pub body_force_k: f64,
    /// Normal damping of the body force on contact, 1/s (per unit mass); makes bumps inelastic.
    pub contact_damping: f64,
    /// Person–wall repulsion amplitude A_w, m/s².
    pub wall_repulsion_a: f64,
    /// Person–wall repulsion range B_w, m.
    pub wall_repulsion_b: f64,
    /// Social forces are ignored beyond this gap between discs (or disc and wall), m.
    pub interaction_range_m: f64,
    /// Standard deviation of the per-(sub)step force fluctuation, m/s² per axis.
    pub force_noise_std: f64,
    /// Speed cap as a multiple of the desired (or leg) speed.
    pub max_speed_factor: f64,
    /// A social-force person picks a new goal within this distance of its goal, m.
    pub goal_radius_m: f64,
    /// A random-waypoint person has arrived within this distance of its waypoint, m.
    pub waypoint_tolerance_m: f64,
    /// Draws of a waypoint before one inside an inflated wall is accepted anyway.
    pub waypoint_redraws: u32,
    /// Stationary standard deviation of the random-waypoint heading offset, rad.
    pub heading_noise_std_rad: f64,
    /// Correlation time of the random-waypoint heading offset, s.
    pub heading_noise_tau_s: f64,
    /// ORCA time horizon, s.
    pub orca_time_horizon_s: f64,
    /// People within this centre distance are ORCA neighbours of a reacting person, m.
    pub orca_neighbour_dist_m: f64,
    /// At most this many people (nearest first) are ORCA neighbours.
    pub orca_max_neighbours: usize,
    /// A reacting person's share of avoiding the drone, in (0, 1] (0.5 = reciprocal).
    pub orca_drone_share: f64,
    /// Longest integration substep, s.
    pub max_substep_s: f64,
    /// Clearance of the detour corners beyond the radius, m; 0 walks straight at the goal
    /// even through walls (see the module docs).
    pub detour_clearance_m: f64,
    /// How often a person re-plans its detour, s.
    pub detour_period_s: f64,
}

impl Default for CrowdParams {
    fn default() -> Self {
        Self {
            tau_s: 0.5,
            person_repulsion_a: 2.1,
            person_repulsion_b: 0.3,
            body_force_k: 1500.0,
            contact_damping: 55.0,
            wall_repulsion_a: 10.0,
            wall_repulsion_b: 0.2,
            interaction_range_m: 2.0,
            force_noise_std: 0.3,
            max_speed_factor: 1.3,
            goal_radius_m: 0.5,
            waypoint_tolerance_m: 0.1,
            waypoint_redraws: 32,
            heading_noise_std_rad: 0.1,
            heading_noise_tau_s: 1.0,
            orca_time_horizon_s: 2.0,
            orca_neighbour_dist_m: 4.0,
            orca_max_neighbours: 6,
            orca_drone_share: 0.5,
            max_substep_s: 0.01,
            detour_clearance_m: 0.3,
            detour_period_s: 0.1,
        }
    }
}

pub(super) fn check_rect(
    prefix: &str,
    min: [f64; 2],
    max: [f64; 2],
    strict: bool,
) -> Result<(), CrowdError> {
    finite2_checked(&format!("{prefix}min"), min)?;
    finite2_checked(&format!("{prefix}max"), max)?;
    let bad = if strict {
        max[0] <= min[0] || max[1] <= min[1]
    } else {
        max[0] < min[0] || max[1] < min[1]
    };
    if bad {
        let rel = if strict { ">" } else { "≥" };
        return Err(err(
            format!("{prefix}max"),
            format!("must be {rel} {prefix}min component-wise, got min {min:?}, max {max:?}"),
        ));
    }
    Ok(())
}

/// Every parameter in a checked range (docs/limits.md), and the substep short enough for the
/// stiffest terms: the semi-implicit Euler step stays stable (h ≤ τ, k·h² ≤ 1, c·h ≤ 1), so no
/// accepted value can walk a person to a non-finite position.
pub(super) fn validate_params(p: &CrowdParams) -> Result<(), CrowdError> {
    let k = |name: &str| format!("params.{name}");
    let ranges = [
        ("tau_s", p.tau_s, 0.05, 10.0, "s"),
        (
            "person_repulsion_a",
            p.person_repulsion_a,
            0.0,
            100.0,
            "m/s²",
        ),
        ("person_repulsion_b", p.person_repulsion_b, 0.01, 10.0, "m"),
        ("body_force_k", p.body_force_k, 0.0, 1e5, "1/s²"),
        ("contact_damping", p.contact_damping, 0.0, 1000.0, "1/s"),
        ("wall_repulsion_a", p.wall_repulsion_a, 0.0, 1000.0, "m/s²"),
        ("wall_repulsion_b", p.wall_repulsion_b, 0.01, 10.0, "m"),
        (
            "interaction_range_m",
            p.interaction_range_m,
            0.0,
            100.0,
            "m",
        ),
        ("force_noise_std", p.force_noise_std, 0.0, 100.0, "m/s²"),
        ("max_speed_factor", p.max_speed_factor, 0.1, 10.0, ""),
        ("goal_radius_m", p.goal_radius_m, 0.01, 100.0, "m"),
        (
            "waypoint_tolerance_m",
            p.waypoint_tolerance_m,
            1e-3,
            100.0,
            "m",
        ),
        (
            "waypoint_redraws",
            f64::from(p.waypoint_redraws),
            0.0,
            1000.0,
            "",
        ),
        (
            "heading_noise_std_rad",
            p.heading_noise_std_rad,
            0.0,
            std::f64::consts::PI,
            "rad",
        ),
        (
            "heading_noise_tau_s",
            p.heading_noise_tau_s,
            0.01,
            1000.0,
            "s",
        ),
        (
            "orca_time_horizon_s",
            p.orca_time_horizon_s,
            0.01,
            100.0,
            "s",
        ),
        (
            "orca_neighbour_dist_m",
            p.orca_neighbour_dist_m,
            0.0,
            100.0,
            "m",
        ),
        (
            "orca_max_neighbours",
            p.orca_max_neighbours as f64,
            0.0,
            100.0,
            "",
        ),
        ("max_substep_s", p.max_substep_s, 1e-4, 0.05, "s"),
        ("detour_clearance_m", p.detour_clearance_m, 0.0, 10.0, "m"),
        ("detour_period_s", p.detour_period_s, 0.0, 100.0, "s"),
    ];
    for (name, v, lo, hi, unit) in ranges {
        in_range(&k(name), v, lo, hi, unit)?;
    }
    let s = p.orca_drone_share;
    if !(s.is_finite() && s > 0.0 && s <= 1.0) {
        return Err(err(
            k("orca_drone_share"),
            format!("must be in (0, 1], got {s}"),
        ));
    }
    let h = p.max_substep_s;
    let stiff = [
        ("tau_s", h / p.tau_s, "the substep must not exceed tau_s"),
        (
            "body_force_k",
            p.body_force_k * h * h,
            "body_force_k × max_substep_s² must be ≤ 1",
        ),
        (
            "contact_damping",
            p.contact_damping * h,
            "contact_damping × max_substep_s must be ≤ 1",
        ),
    ];
    for (name, ratio, rule) in stiff {
        if ratio > 1.0 {
            return Err(err(
                k(name),
                format!("{rule} for a stable step (max_substep_s = {h} s): shorten params.max_substep_s"),
            ));
        }
    }
    Ok(())
}
