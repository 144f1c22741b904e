//! What a run leaves behind (SPEC §8): the run folder with the resolved scenario, the resolved
//! world, `metrics.json`, `trajectory.csv` and the PNG plots; and the summary printed to the user.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use quadnav_core::{Aabb, Obstacle, World};
use serde::Serialize;

use crate::metrics::{CollisionEvent, Metrics};
use crate::runner::{Episode, Outcome};
use crate::scenario::Scenario;

/// The resolved world as JSON, so another tool can build the same world (`quadnav world --json`).
#[derive(Debug, Serialize)]
pub struct WorldJson<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Flight bounds, m.
    pub bounds: Aabb,
    /// Planning bounds, m.
    pub planning_bounds: Aabb,
    /// Ground plane z = 0 present.
    pub ground: bool,
    /// g, m/s².
    pub gravity: f64,
    /// Conventions of the fields below.
    pub conventions: &'static str,
    /// Every obstacle: name, shape and size, orientation, motion law.
    pub obstacles: Vec<ObstacleJson<'a>>,
    /// Start and goal, m.
    pub start: [f64; 3],
    /// Goal, m.
    pub goal: [f64; 3],
    /// Mission: start, goal, tolerances, time limit.
    pub mission: &'a crate::scenario::MissionSpec,
    /// What the controller tracks (`planned` or the analytic figure-8 and its parameters).
    pub reference: &'a crate::scenario::ReferenceSpec,
    /// The vehicle flown (SPEC §3 constants).
    pub vehicle: &'a quadnav_core::Vehicle,
}

/// One obstacle in [`WorldJson`].
#[derive(Debug, Serialize)]
pub struct ObstacleJson<'a> {
    /// Name, shape, rpy and motion as the scenario resolved them.
    #[serde(flatten)]
    pub obstacle: &'a Obstacle,
    /// True when it moves.
    pub moving: bool,
    /// World AABB at t = 0, m.
    pub aabb_t0: Aabb,
}

/// Builds the JSON description of a scenario's world.
pub fn world_json<'a>(scn: &'a Scenario, world: &'a World) -> WorldJson<'a> {
    WorldJson {
        scenario: &scn.file.name,
        bounds: world.bounds(),
        planning_bounds: scn.planning_bounds,
        ground: world.has_ground(),
        gravity: world.gravity(),
        conventions: "SI units; positions are shape centres in the world frame (z up); rpy = roll, pitch, yaw in rad with R = Rz*Ry*Rx; cylinders stand along their local z; box size = full edge lengths; ping_pong: s = s0 + speed*t, u = s mod 2L, p = from + (to-from)*(u/L if u <= L else 2-u/L); loop: constant speed around the closed polyline starting s0 along it",
        obstacles: world
            .obstacles()
            .iter()
            .enumerate()
            .map(|(i, o)| ObstacleJson {
                obstacle: o,
                moving: !o.motion.is_fixed(),
                aabb_t0: world.obstacle_aabb(i, 0.0),
            })
            .collect(),
        start: scn.file.mission.start,
        goal: scn.file.mission.goal,
        mission: &scn.file.mission,
        reference: &scn.file.reference,
        vehicle: &scn.vehicle,
    }
}

/// The `metrics.json` document.
#[derive(Debug, Serialize)]
pub struct MetricsJson<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Scenario file.
    pub scenario_file: String,
    /// Controller flown.
    pub controller: &'a str,
    /// Seed of the run.
    pub seed: u64,
    /// quadnav version.
    pub quadnav_version: &'static str,
    /// How it ended.
    pub outcome: &'a Outcome,
    /// SPEC §7 metrics.
    pub metrics: &'a Metrics,
    /// Contact events.
    pub collisions: &'a [CollisionEvent],
    /// Planner summary (planned references).
    pub plan: Option<PlanJson>,
    /// How the controller predicted the obstacles it observes, and how it observed them.
    pub prediction: PredictionJson<'a>,
    /// Every replan of the run.
    pub replans: &'a [quadnav_autonomy::ReplanEvent],
    /// Wall times, s.
    pub wall_time_s: WallJson,
}

/// The resolved prediction model and perception in `metrics.json`.
#[derive(Debug, Serialize)]
pub struct PredictionJson<'a> {
    /// `constant_velocity`, `uncertain` or `oracle`.
    pub model: &'static str,
    /// The prediction settings.
    pub config: &'a quadnav_control::PredictionConfig,
    /// The perception settings (`[perception]`).
    pub perception: &'a quadnav_autonomy::perception::PerceptionConfig,
    /// The MPC's personal space around observed obstacles (`controller.mpc.personal_space`), m.
    pub personal_space_m: f64,
    /// τ of the MPC's barrier rows on observed obstacles (`controller.mpc.barrier_time`; 0: none), s.
    pub barrier_time_s: f64,
    /// Gap (edge to edge) below which the MPC takes observed obstacles as one
    /// (`controller.mpc.group_gap`; 0: never), m.
    pub group_gap_m: f64,
}

/// Planner summary in `metrics.json`.
#[derive(Debug, Serialize)]
pub struct PlanJson {
    /// Planner name.
    pub planner: String,
    /// Status.
    pub status: String,
    /// Raw path length, m.
    pub raw_length_m: f64,
    /// Delivered (smoothed) path length, m.
    pub smoothed_length_m: f64,
    /// Reference duration, s.
    pub reference_duration_s: f64,
    /// Planner wall time, s.
    pub time_s: f64,
}

/// Wall times in `metrics.json`.
#[derive(Debug, Serialize)]
pub struct WallJson {
    /// Planning, s.
    pub plan: f64,
    /// Flight loop, s.
    pub flight: f64,
    /// Simulated time over flight wall time.
    pub realtime_factor: f64,
}

/// Every file a quadnav command writes into an output folder (`--force` removes these, and
/// only these, so a reused folder holds no stale output and no user file is ever deleted).
pub const OUTPUT_FILES: [&str; 16] = [
    "scenario.toml",
    "world.json",
    "metrics.json",
    "trajectory.csv",
    "mpc.jsonl",
    "plan.png",
    "tracking.png",
    "clearance.png",
    "xy.png",
    "table.md",
    "episodes.csv",
    "summary.json",
    "sweep.png",
    "planners.csv",
    "planners.json",
    "paths.png",
];

/// Most `-N` suffixes tried for a new output folder.
const MAX_SUFFIX: u32 = 10_000;

/// Creates the output folder for `dir` and returns it. Without `force` an existing folder is
/// never touched: the first free `dir-2`, `dir-3`, … is claimed with an atomic `create_dir`, so
/// parallel commands aimed at one `--out` each get their own folder. With `force` the folder is
/// reused after the files in [`OUTPUT_FILES`] are removed from it and from its run subfolders
/// (those holding a `metrics.json`, as `compare` writes). A trailing `/` in `dir` names the same folder.
pub fn claim_dir(dir: &Path, force: bool) -> std::io::Result<PathBuf> {
    // Components drop a trailing separator and `.` parts: `runs/x/` and `runs/x` are one folder.
    let dir: PathBuf = dir.components().collect();
    if dir.as_os_str().is_empty() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the output folder is empty",
        ));
    }
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    if force && dir.is_dir() {
        clear_outputs(&dir)?;
        // `compare` writes one run folder per controller (`mpc-riccati/`, `pid/`, …).
        for entry in std::fs::read_dir(&dir)? {
            let sub = entry?.path();
            if sub.is_dir() && sub.join("metrics.json").is_file() {
                clear_outputs(&sub)?;
            }
        }
        return Ok(dir);
    }
    let name = dir.display().to_string();
    for k in 1..=MAX_SUFFIX {
        let candidate = if k == 1 {
            dir.clone()
        } else {
            PathBuf::from(format!("{name}-{k}"))
        };
        match std::fs::create_dir(&candidate) {
            Ok(()) => return Ok(candidate),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        format!("{name}-2 … {name}-{MAX_SUFFIX} all exist; pass --force or another --out"),
    ))
}

fn clear_outputs(dir: &Path) -> std::io::Result<()> {
    for f in OUTPUT_FILES {
        match std::fs::remove_file(dir.join(f)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Builds the `metrics.json` document of an episode.
pub fn metrics_json<'a>(scn: &'a Scenario, ep: &'a Episode, seed: u64) -> MetricsJson<'a> {
    MetricsJson {
        scenario: &scn.file.name,
        scenario_file: scn.path.display().to_string(),
        controller: &ep.controller,
        seed,
        quadnav_version: env!("CARGO_PKG_VERSION"),
        outcome: &ep.outcome,
        metrics: &ep.metrics,
        collisions: &ep.collisions,
        plan: ep.plan.as_ref().map(|p| PlanJson {
            planner: p.algorithm.name().to_string(),
            status: format!("{:?}", p.plan.status),
            raw_length_m: p.plan.path.length(),
            smoothed_length_m: p.smoothed.path.length(),
            reference_duration_s: quadnav_core::Reference::duration(&p.reference),
            time_s: p.plan.stats.time_s,
        }),
        prediction: PredictionJson {
            model: ep.prediction.as_str(),
            config: &scn.file.controller.prediction,
            perception: &scn.file.perception,
            personal_space_m: scn.file.controller.mpc.personal_space,
            barrier_time_s: scn.file.controller.mpc.barrier_time,
            group_gap_m: scn.file.controller.mpc.group_gap,
        },
        replans: &ep.replans,
        wall_time_s: WallJson {
            plan: ep.plan_wall_s,
            flight: ep.flight_wall_s,
            realtime_factor: ep.sim_time_s / ep.flight_wall_s.max(1e-12),
        },
    }
}

/// Writes `trajectory.csv`: one row per control step.
pub fn write_trajectory(ep: &Episode, path: &Path) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "t,ref_x,ref_y,ref_z,ref_vx,ref_vy,ref_vz,x,y,z,vx,vy,vz,roll,pitch,yaw,cmd_roll,cmd_pitch,cmd_yaw,cmd_thrust_n,rpm0,rpm1,rpm2,rpm3,solve_ms,solve_iterations,solve_status,clearance_m,nearest,measured,est_x,est_y,est_z"
    )?;
    for s in &ep.samples {
        let mut line = String::with_capacity(320);
        let _ = write!(line, "{:.6}", s.t);
        for v in s
            .ref_pos
            .iter()
            .chain(&s.ref_vel)
            .chain(&s.pos)
            .chain(&s.vel)
            .chain(&s.rpy)
        {
            let _ = write!(line, ",{v:.6}");
        }
        let _ = write!(
            line,
            ",{:.6},{:.6},{:.6},{:.6}",
            s.cmd_roll, s.cmd_pitch, s.cmd_yaw, s.cmd_thrust
        );
        for r in s.rpm {
            let _ = write!(line, ",{r:.2}");
        }
        let solve = if s.solve_time.is_finite() {
            format!("{:.4}", s.solve_time * 1e3)
        } else {
            String::new()
        };
        let status = s.solve_status.map_or("", |st| st.as_str());
        let clearance = if s.clearance.is_finite() {
            format!("{:.4}", s.clearance)
        } else {
            String::new()
        };
        let nearest = s.nearest.map_or("", |id| ep.world.name(id));
        let _ = write!(
            line,
            ",{solve},{},{status},{clearance},{nearest},{}",
            s.solve_iterations,
            u8::from(s.measured)
        );
        for v in &s.est_pos {
            let _ = write!(line, ",{v:.6}");
        }
        writeln!(f, "{line}")?;
    }
    f.flush()
}

/// Writes `mpc.jsonl`: one JSON object per MPC tick ([`crate::runner::MpcTick`]); nothing for
/// controllers without an MPC.
pub fn write_mpc_log(ep: &Episode, path: &Path) -> std::io::Result<()> {
    if ep.mpc_ticks.is_empty() {
        return Ok(());
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for tick in &ep.mpc_ticks {
        serde_json::to_writer(&mut f, tick)?;
        f.write_all(b"\n")?;
    }
    f.flush()
}

/// `x` with `digits` significant digits (plain decimals from 10⁻⁴ up, scientific below).
fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if mag < -4 {
        format!("{:.*e}", digits.saturating_sub(1), x)
    } else {
        let decimals = (digits as i32 - 1 - mag).max(0) as usize;
        format!("{x:.decimals$}")
    }
}

/// A one-screen summary of an episode.
pub fn summary(scn: &Scenario, ep: &Episode) -> String {
    let m = &ep.metrics;
    let mut s = String::new();
    let _ = writeln!(s, "scenario   {} ({})", scn.file.name, scn.path.display());
    let _ = writeln!(s, "controller {}", ep.controller);
    if let Some(p) = &ep.plan {
        let _ = writeln!(
            s,
            "plan       {} ({} obstacles) {:?}: raw {:.2} m, smoothed {:.2} m, reference {:.1} s, {:.1} ms",
            p.algorithm.name(),
            scn.file.planner.obstacles.as_str(),
            p.plan.status,
            p.plan.path.length(),
            p.smoothed.path.length(),
            quadnav_core::Reference::duration(&p.reference),
            ep.plan_wall_s * 1e3
        );
    }
    let detail = match &ep.outcome {
        Outcome::ReachedGoal { t } => format!("at t = {t:.2} s"),
        Outcome::Completed { t } => format!("at t = {t:.2} s"),
        Outcome::Collision {
            obstacle,
            t,
            at_fault,
        } => format!(
            "with `{obstacle}` at t = {t:.2} s ({})",
            if *at_fault {
                "drone at fault"
            } else {
                "passive: it ran into the drone"
            }
        ),
        Outcome::TimeLimit { t } => format!("{t:.1} s"),
        Outcome::Diverged { reason, t } => format!("{reason} at t = {t:.2} s"),
        other => format!("at t = {:.2} s", other.time()),
    };
    let _ = writeln!(s, "outcome    {} {detail}", ep.outcome.label());
    let _ = writeln!(
        s,
        "---------------------------------------------------------------"
    );
    let _ = writeln!(
        s,
        "tracking RMSE          {:>12.4} m   (MSE {} m², max {:.3} m)",
        m.rmse_m,
        significant(m.mse_m2, 3),
        m.max_error_m
    );
    let _ = writeln!(
        s,
        "control effort         {:>12.3e} RPM²",
        m.control_effort_rpm2
    );
    let _ = writeln!(
        s,
        "smoothness roll/pitch  {:>12.5} rad  (3-channel incl. thrust/mg: {:.5})",
        m.smoothness_rp_rad, m.smoothness_rpt
    );
    let st = &m.solve_time;
    let _ = writeln!(
        s,
        "solve time [ms]        mean {:.3}  median {:.3}  p99 {:.3}  max {:.3}  ({} calls, {} over {:.1} ms)",
        st.mean_ms, st.median_ms, st.p99_ms, st.max_ms, st.count, st.over_period, st.period_ms
    );
    let _ = writeln!(s, "yaw tracking RMSE      {:>12.4} rad", m.yaw_rmse_rad);
    let _ = writeln!(s, "solver fallbacks       {:>12}", m.solver_fallbacks);
    let it = &m.solve_iterations;
    if it.count > 0 && it.max > 0 {
        let tol = quadnav_control::qp::ocp::Tolerances::SOLVED;
        let tolerances = if ep.controller == "mpc-riccati" {
            format!(
                "solved at residuals ≤ {:.0e}, gap ≤ {:.0e}",
                tol.primal.max(tol.dual),
                tol.gap
            )
        } else {
            format!(
                "solved: the backend's own tolerances and residuals ≤ {:.0e}",
                tol.primal.max(tol.dual)
            )
        };
        let _ = writeln!(
            s,
            "solver iterations      median {}  p99 {}  max {}  (almost solved {}; {tolerances})",
            it.median, it.p99, it.max, m.solver_almost_solved
        );
    }
    let _ = writeln!(s, "collisions             {:>12}", m.collisions);
    if let (Some(c), Some(o)) = (m.min_clearance_m, &m.min_clearance_obstacle) {
        let _ = writeln!(s, "min clearance          {c:>12.3} m   (to `{o}`)");
    }
    if let (Some(e), Some(rmse)) = (&m.estimation, m.estimation_rmse_m) {
        let _ = writeln!(
            s,
            "state estimate         {:>12}   (IMU + {} + EKF: position error RMS {:.2} mm; NEES {:.2}, 9 if consistent, {:.0} % in the 95 % band; {}/{} fused, {} lost)",
            scn.file.sensors.source.as_str(),
            scn.file.sensors.source.as_str(),
            rmse * 1e3,
            e.nees_mean,
            e.nees_in_band * 100.0,
            e.fused,
            e.measurements,
            e.dropped
        );
    }
    let mut disturbances = Vec::new();
    if let Some(mm) = &m.mismatch {
        for (name, v) in [
            ("mass", mm.mass),
            ("kf", mm.kf),
            ("inertia", mm.inertia),
            ("motor τ", mm.motor_time_constant),
        ] {
            if v != 0.0 {
                disturbances.push(format!("{name} {:+.1} %", v * 100.0));
            }
        }
    }
    let w = &scn.file.wind;
    if w.is_active() {
        disturbances.push(format!(
            "wind {} m/s towards {}°, turbulence σ {} m/s, {} gusts",
            w.mean,
            w.direction_deg,
            w.turbulence,
            w.gusts.len()
        ));
    }
    if scn.file.sim.actuator_delay > 0.0 {
        disturbances.push(format!("actuator delay {} s", scn.file.sim.actuator_delay));
    }
    if !disturbances.is_empty() {
        let _ = writeln!(s, "plant vs model         {}", disturbances.join(", "));
    }
    if !ep.world.tracked_indices().is_empty() {
        let p = &scn.file.perception;
        let sensing = if p.is_ideal() {
            format!("ideal perception at {} Hz", p.rate_hz)
        } else {
            format!(
                "perception {} Hz, noise {} m, latency {} s, dropout {}",
                p.rate_hz, p.noise_std, p.latency, p.dropout
            )
        };
        let mpc = &scn.file.controller.mpc;
        let mut room = String::new();
        if mpc.personal_space > 0.0 {
            let _ = write!(room, "; personal space {} m", mpc.personal_space);
        }
        if mpc.static_margin > 0.0 {
            let _ = write!(room, "; static margin {} m", mpc.static_margin);
        }
        if mpc.barrier_time > 0.0 {
            let _ = write!(room, "; barrier rows τ {} s", mpc.barrier_time);
        }
        if mpc.group_gap > 0.0 {
            let _ = write!(
                room,
                "; observed obstacles nearer than {} m grouped",
                mpc.group_gap
            );
        }
        let _ = writeln!(
            s,
            "prediction             {:>12}   ({sensing}{room})",
            ep.prediction.as_str()
        );
    }
    if let Some(mm) = &m.moving_obstacles {
        let _ = writeln!(
            s,
            "moving obstacles       {:>12}   ({} people; min clearance {:.3} m, {:.2} s within {} m)",
            mm.count, mm.people, mm.min_clearance_m, mm.intrusion_s, mm.personal_space_m
        );
    }
    if !ep.replans.is_empty() {
        let ok = ep.replans.iter().filter(|r| r.applied_at.is_some()).count();
        let first = &ep.replans[0];
        let _ = writeln!(
            s,
            "replans                {:>12}   ({ok} applied; first at t = {:.2} s: {})",
            ep.replans.len(),
            first.t,
            first.reason
        );
    }
    if scn.file.controller.reactive.enabled {
        let _ = writeln!(
            s,
            "reactive layer         {:>12}   (MPC steps whose command the ORCA layer replaced)",
            m.reactive_activations
        );
    }
    if scn.file.pacing.enabled {
        let _ = writeln!(
            s,
            "pacing delay           {:>12.2} s   (the reference waited for the drone)",
            m.pacing_delay_s
        );
    }
    let _ = writeln!(s, "flown path length      {:>12.2} m", m.path_length_m);
    let _ = writeln!(
        s,
        "speed                  {:>12.0}x real time ({:.2} s simulated in {:.3} s)",
        ep.sim_time_s / ep.flight_wall_s.max(1e-12),
        ep.sim_time_s,
        ep.flight_wall_s
    );
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn small_errors_keep_their_digits() {
        assert_eq!(super::significant(5.5e-5, 3), "5.50e-5");
        assert_eq!(super::significant(0.00106, 3), "0.00106");
        assert_eq!(super::significant(0.1846, 3), "0.185");
        assert_eq!(super::significant(0.0, 3), "0");
    }
}
