//! The commands behind the `quadnav` binary, as library functions so that tests and examples call
//! exactly what users run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use quadnav_control::ControllerKind;
use quadnav_core::Shape;
use rayon::prelude::*;
use serde::Serialize;

use quadnav_core::limits::{MAX_PLAN_RUNS, MAX_SWEEP_EPISODES, MAX_THREADS, MAX_VARY_VALUES};

use crate::metrics::percentile;
use crate::report;
use crate::runner::{episode_seed, run_episode, Episode, RunError, RunOptions};
use crate::scenario::{Scenario, ScenarioError};

/// Writes to stdout; a closed pipe (`quadnav world | head`) ends the output quietly instead of
/// panicking as `print!` does.
pub fn say(args: std::fmt::Arguments<'_>) -> std::io::Result<()> {
    use std::io::Write as _;
    match std::io::stdout().lock().write_fmt(args) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

/// `print!` through [`say`], returning its error with `?`.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::cli::say(format_args!($($t)*))? };
}

/// `println!` through [`say`].
#[macro_export]
macro_rules! sayln {
    () => { $crate::cli::say(format_args!("\n"))? };
    ($($t:tt)*) => {{ $crate::cli::say(format_args!($($t)*))?; $crate::cli::say(format_args!("\n"))? }};
}

/// A command-line argument that cannot be used (exit code 2, like bad scenario input).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Shorthand: an `anyhow` error carrying a [`UsageError`].
fn usage(msg: impl Into<String>) -> anyhow::Error {
    UsageError(msg.into()).into()
}

/// Exit code for an error: 2 for bad or impossible input (scenario, configuration, arguments,
/// unreachable goal), 1 for anything else (I/O, plotting).
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain()
        .any(|c| c.is::<ScenarioError>() || c.is::<RunError>() || c.is::<UsageError>())
    {
        2
    } else {
        1
    }
}

/// The error and its causes on one line, each cause once: a cause whose text its parent already
/// quotes (an I/O error inside a message that prints it) is not repeated.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// Writes `text` to a new file at `path`; an existing file is an error unless `force`.
pub fn write_new_file(path: &Path, text: &str, force: bool) -> Result<()> {
    use std::io::Write as _;
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true);
    if force {
        opts.create(true).truncate(true);
    } else {
        opts.create_new(true);
    }
    let mut f = opts.open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            usage(format!(
                "{} exists; pass --force to overwrite it",
                path.display()
            ))
        } else {
            anyhow::Error::new(e).context(format!("writing {}", path.display()))
        }
    })?;
    f.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Loads a scenario; the error names the file, the key and the problem.
pub fn load(path: &Path) -> Result<Scenario> {
    Ok(Scenario::load(path)?)
}

/// Loads a scenario with `--set KEY=VALUE` overrides applied to its table first (each value read
/// as TOML, as `--vary` reads its values); the result is validated like any scenario.
pub fn load_with(path: &Path, sets: &[String]) -> Result<Scenario> {
    if sets.is_empty() {
        return load(path);
    }
    let mut table = Scenario::read_table(path)?;
    for set in sets {
        let v = parse_vary(set).map_err(|e| usage(format!("--set: {e}")))?;
        let [value] = v.values.as_slice() else {
            return Err(usage(format!("--set `{set}`: give one value")));
        };
        set_key(&mut table, &v.key, value.clone())?;
    }
    let label = sets.join(", ");
    Scenario::from_table(path, table).with_context(|| format!("with --set {label}"))
}

fn shape_text(s: &Shape) -> String {
    match s {
        Shape::Box { size } => format!("box {:.2} x {:.2} x {:.2} m", size[0], size[1], size[2]),
        Shape::Cylinder { radius, height } => format!("cylinder r {radius:.2} m, h {height:.2} m"),
        Shape::Sphere { radius } => format!("sphere r {radius:.2} m"),
    }
}

/// The `check` summary: the resolved world in a few lines.
pub fn check_summary(scn: &Scenario) -> String {
    let w = &scn.world;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: ok — scenario `{}`, seed {}",
        scn.path.display(),
        scn.file.name,
        scn.file.seed
    );
    let _ = writeln!(
        s,
        "vehicle   {} (m {} kg, hover {:.1} RPM, max {:.1} RPM, max thrust {:.3} N)",
        scn.vehicle.name,
        scn.vehicle.mass,
        scn.vehicle.hover_rpm(w.gravity()),
        scn.vehicle.max_rpm(w.gravity()),
        scn.vehicle.max_thrust(w.gravity())
    );
    let b = w.bounds();
    let p = scn.planning_bounds;
    let _ = writeln!(
        s,
        "bounds    {:?} .. {:?} m; planning {:?} .. {:?} m; ground {}; g {} m/s²",
        b.min,
        b.max,
        p.min,
        p.max,
        w.has_ground(),
        w.gravity()
    );
    let moving = w.moving_indices().len();
    let _ = writeln!(
        s,
        "obstacles {} ({} static, {} moving)",
        w.obstacles().len(),
        w.obstacles().len() - moving,
        moving
    );
    for (i, o) in w.obstacles().iter().enumerate() {
        let motion = match &o.motion {
            quadnav_core::Motion::Fixed { position } => format!(
                "at ({:.2}, {:.2}, {:.2})",
                position[0], position[1], position[2]
            ),
            quadnav_core::Motion::PingPong {
                from,
                to,
                speed,
                s0,
            } => format!(
                "ping-pong ({:.2}, {:.2}) <-> ({:.2}, {:.2}) at {speed} m/s, s0 {s0} m",
                from[0], from[1], to[0], to[1]
            ),
            quadnav_core::Motion::Loop { points, speed, .. } => {
                format!("loop of {} points at {speed} m/s", points.len())
            }
            quadnav_core::Motion::Driven { position } => format!(
                "walking, starts at ({:.2}, {:.2})",
                position[0], position[1]
            ),
        };
        let motion = match o.spawn_at {
            Some(ts) => format!("{motion}, appears at t = {ts} s"),
            None => motion,
        };
        let _ = writeln!(
            s,
            "  {:<2} {:<14} {:<30} {motion}",
            i + 1,
            o.name,
            shape_text(&o.shape)
        );
    }
    match scn.figure8() {
        Some(f) => {
            let _ = writeln!(
                s,
                "reference figure-8: A {} m, period {} s, z {} m, {} s hover + {} s flight",
                f.amplitude, f.period, f.height, f.hover_time, f.flight_time
            );
        }
        None => {
            let m = &scn.file.mission;
            let _ = writeln!(
                s,
                "mission   start {:?} -> goal {:?} (tolerance {} m), time limit {} s; planner {}",
                m.start,
                m.goal,
                m.goal_tolerance,
                m.time_limit,
                scn.file.planner.algorithm.name()
            );
        }
    }
    s
}

fn prepare_dir(out: &Path, force: bool) -> Result<PathBuf> {
    report::claim_dir(out, force).with_context(|| format!("creating {}", out.display()))
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

/// Writes the run folder of one episode (SPEC §8).
pub fn write_run_folder(scn: &Scenario, ep: &Episode, seed: u64, dir: &Path) -> Result<()> {
    let resolved =
        toml::to_string(&scn.resolved_file()).context("serialising the resolved scenario")?;
    std::fs::write(dir.join("scenario.toml"), resolved).context("writing scenario.toml")?;
    write_json(&dir.join("world.json"), &report::world_json(scn, &ep.world))?;
    write_json(
        &dir.join("metrics.json"),
        &report::metrics_json(scn, ep, seed),
    )?;
    report::write_trajectory(ep, &dir.join("trajectory.csv")).context("writing trajectory.csv")?;
    report::write_mpc_log(ep, &dir.join("mpc.jsonl")).context("writing mpc.jsonl")?;
    let title = format!("{} — {}", scn.file.name, ep.controller);
    crate::plot::clearance(
        &ep.samples,
        scn.file.controller.mpc.obstacle_margin,
        scn.file.controller.mpc.personal_space,
        scn.file.controller.mpc.static_margin,
        &format!("{title}: clearance over time"),
        &dir.join("clearance.png"),
    )
    .map_err(anyhow::Error::msg)
    .context("writing clearance.png")?;
    crate::plot::tracking(
        &ep.samples,
        &format!("{title}: tracking per axis"),
        &dir.join("tracking.png"),
    )
    .map_err(anyhow::Error::msg)
    .context("drawing tracking.png")?;
    crate::plot::xy(
        &[(ep.controller.as_str(), &ep.samples)],
        xy_world(scn, ep),
        &format!("{title}: XY reference vs flown"),
        &dir.join("xy.png"),
    )
    .map_err(anyhow::Error::msg)
    .context("drawing xy.png")?;
    crate::anim::xy_gif(scn, ep, &dir.join("xy.gif"))
        .map_err(anyhow::Error::msg)
        .context("drawing xy.gif")?;
    if let Some(plan) = &ep.plan {
        let entries = [quadnav_plan::plot::PlotEntry {
            label: plan.algorithm.name(),
            raw: &plan.plan.path,
            shortcut: &plan.shortcut,
            smoothed: &plan.smoothed.path,
        }];
        quadnav_plan::plot::draw_paths(
            &ep.world,
            &scn.planning_bounds,
            &entries,
            &dir.join("plan.png"),
        )
        .context("drawing plan.png")?;
    }
    Ok(())
}

/// The world drawn under the XY plot: only when it has obstacles.
fn xy_world<'a>(
    scn: &Scenario,
    ep: &'a Episode,
) -> Option<(&'a quadnav_core::World, quadnav_core::Aabb)> {
    (!ep.world.obstacles().is_empty()).then_some((ep.world.as_ref(), scn.planning_bounds))
}

/// `quadnav run`.
pub fn run_command(
    scn: &Scenario,
    controller: ControllerKind,
    seed: u64,
    out: &Path,
    force: bool,
    rrd: Option<&Path>,
) -> Result<()> {
    check_rrd_supported(rrd)?;
    let opts = RunOptions {
        controller,
        seed,
        randomize_phases: false,
        keep_samples: true,
    };
    let ep = run_episode(scn, &opts).with_context(|| format!("running {}", scn.path.display()))?;
    let dir = prepare_dir(out, force)?;
    write_run_folder(scn, &ep, seed, &dir)?;
    say!("{}", report::summary(scn, &ep));
    sayln!("run folder {}", dir.display());
    if let Some(rrd) = rrd {
        write_recording(scn, &ep, rrd)?;
    }
    Ok(())
}

/// `quadnav compare`: the paper's Table I (Markdown) and the XY plot of every controller (Fig. 7).
pub fn compare_command(
    scn: &Scenario,
    controllers: &[ControllerKind],
    out: &Path,
    force: bool,
) -> Result<()> {
    let seed = scn.file.seed;
    let mut eps = Vec::new();
    for &c in controllers {
        let opts = RunOptions {
            controller: c,
            seed,
            randomize_phases: false,
            keep_samples: true,
        };
        let ep = run_episode(scn, &opts)
            .with_context(|| format!("running {} with {}", scn.path.display(), c.as_str()))?;
        eps.push(ep);
    }
    let dir = prepare_dir(out, force)?;
    for ep in &eps {
        let sub = dir.join(&ep.controller);
        std::fs::create_dir_all(&sub)?;
        write_run_folder(scn, ep, seed, &sub)?;
    }
    let table = table_one(&eps);
    std::fs::write(dir.join("table.md"), &table).context("writing table.md")?;
    let runs: Vec<(&str, &[crate::Sample])> = eps
        .iter()
        .map(|e| (e.controller.as_str(), e.samples.as_slice()))
        .collect();
    crate::plot::xy(
        &runs,
        eps.first().and_then(|e| xy_world(scn, e)),
        &format!("{}: XY reference vs flown", scn.file.name),
        &dir.join("xy.png"),
    )
    .map_err(anyhow::Error::msg)
    .context("drawing xy.png")?;
    sayln!("{table}");
    sayln!("folder {}", dir.display());
    Ok(())
}

/// The paper's Table I as Markdown: one column per controller, gain of the first over the second.
pub fn table_one(eps: &[Episode]) -> String {
    let mut s = String::new();
    let _ = write!(s, "| Metric |");
    for e in eps {
        let _ = write!(s, " {} |", e.controller);
    }
    let gain = eps.len() >= 2;
    if gain {
        let _ = write!(
            s,
            " Gain ({} vs {}) |",
            eps[0].controller, eps[1].controller
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "|---|{}{}",
        "---|".repeat(eps.len()),
        if gain { "---|" } else { "" }
    );
    type Row = (&'static str, fn(&Episode) -> f64, &'static str);
    let rows: [Row; 7] = [
        ("Tracking RMSE [m]", |e| e.metrics.rmse_m, "ratio"),
        ("Tracking MSE [m²]", |e| e.metrics.mse_m2, "ratio"),
        (
            "Smoothness, roll/pitch [rad]",
            |e| e.metrics.smoothness_rp_rad,
            "percent",
        ),
        (
            "Smoothness, roll/pitch/thrust÷mg",
            |e| e.metrics.smoothness_rpt,
            "percent",
        ),
        (
            "Compute time, mean [ms]",
            |e| e.metrics.solve_time.mean_ms,
            "none",
        ),
        (
            "Compute time, p99 [ms]",
            |e| e.metrics.solve_time.p99_ms,
            "none",
        ),
        (
            "Control effort [RPM²]",
            |e| e.metrics.control_effort_rpm2,
            "ratio",
        ),
    ];
    for (name, f, kind) in rows {
        let _ = write!(s, "| {name} |");
        for e in eps {
            let v = f(e);
            if v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3) {
                let _ = write!(s, " {v:.3e} |");
            } else {
                let _ = write!(s, " {v:.4} |");
            }
        }
        if gain {
            let (a, b) = (f(&eps[0]), f(&eps[1]));
            let g = match kind {
                "ratio" if a > 0.0 => format!("{:.1}×", b / a),
                "percent" if b > 0.0 => format!("{:.0}%", 100.0 * (b - a) / b),
                _ => "–".into(),
            };
            let _ = write!(s, " {g} |");
        }
        let _ = writeln!(s);
    }
    let _ = write!(s, "| Collisions |");
    for e in eps {
        let _ = write!(s, " {} |", e.metrics.collisions);
    }
    if gain {
        let _ = write!(s, " – |");
    }
    let _ = writeln!(s);
    let _ = write!(s, "| Outcome |");
    for e in eps {
        let _ = write!(s, " {} |", e.outcome.label());
    }
    if gain {
        let _ = write!(s, " – |");
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "\nSmoothness: {}; {}.",
        crate::metrics::SMOOTHNESS_DEFINITIONS[0],
        crate::metrics::SMOOTHNESS_DEFINITIONS[1]
    );
    s
}

/// One `--vary KEY=V1,V2,...` option.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// Dotted key into the scenario file, e.g. `planner.rrt.step`.
    pub key: String,
    /// Values, as TOML values.
    pub values: Vec<toml::Value>,
}

/// `text` split at the commas outside brackets, braces and quotes (`[1,2],[3,4]` is two values).
fn split_values(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut quote, mut start) = (0i32, None::<char>, 0);
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth <= 0 => {
                out.push(&text[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&text[start..]);
    out
}

/// Parses `KEY=V1,V2,...`; each value is read as TOML (numbers, booleans, quoted or bare
/// strings, arrays: commas inside brackets separate elements, not values).
pub fn parse_vary(text: &str) -> Result<Vary> {
    let (key, vals) = text
        .split_once('=')
        .ok_or_else(|| usage(format!("--vary `{text}`: expected KEY=V1,V2,...")))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(usage(format!(
            "--vary `{text}`: `{key}` is not a dotted key"
        )));
    }
    let values = split_values(vals)
        .into_iter()
        .map(|v| {
            let v = v.trim();
            toml::from_str::<toml::Table>(&format!("x = {v}"))
                .ok()
                .and_then(|mut t| t.remove("x"))
                .unwrap_or_else(|| toml::Value::String(v.to_string()))
        })
        .collect::<Vec<_>>();
    if values.is_empty() || vals.trim().is_empty() {
        return Err(usage(format!("--vary `{text}`: no values")));
    }
    if values.len() > MAX_VARY_VALUES {
        return Err(usage(format!(
            "--vary `{key}`: at most {MAX_VARY_VALUES} values, got {}",
            values.len()
        )));
    }
    Ok(Vary {
        key: key.to_string(),
        values,
    })
}

/// Sets `key` (dotted) in a TOML table, creating intermediate tables.
pub fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| {
            usage(format!(
                "--vary `{key}`: `{p}` is not a table in the scenario"
            ))
        })?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// One row of `episodes.csv`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SweepRow {
    /// Index of the parameter combination.
    pub combo: usize,
    /// The combination, `key=value;...`.
    pub params: String,
    /// Episode index within the combination.
    pub episode: u64,
    /// Episode seed.
    pub seed: u64,
    /// Outcome label.
    pub outcome: String,
    /// Planner failure or error message, empty otherwise.
    pub error: String,
    /// Tracking RMSE, m.
    pub rmse_m: f64,
    /// Contact events.
    pub collisions: usize,
    /// Minimum clearance, m.
    pub min_clearance_m: f64,
    /// Time to goal, s (NaN if not reached).
    pub time_to_goal_s: f64,
    /// Median outer-loop solve time, ms.
    pub solve_median_ms: f64,
    /// p99 outer-loop solve time, ms.
    pub solve_p99_ms: f64,
    /// Max outer-loop solve time, ms.
    pub solve_max_ms: f64,
    /// Solver fallbacks.
    pub fallbacks: usize,
    /// Solves that ended almost solved (their iterate was used).
    pub almost_solved: usize,
    /// 99th percentile of the solver iterations per solve.
    pub iterations_p99: u32,
    /// Most solver iterations of one solve.
    pub iterations_max: u32,
    /// Delivered path length, m.
    pub path_length_m: f64,
    /// Planning wall time, ms.
    pub plan_ms: f64,
    /// The obstacle of the collision, empty without one.
    pub collision_with: String,
    /// `drone` (it moved into the obstacle), `passive` (a person ran into a drone that was
    /// stationary or moving away), empty without a collision.
    pub collision_fault: String,
    /// Smallest clearance to a person, m (NaN without people).
    pub people_clearance_m: f64,
    /// Time within the personal-space distance of a person, s.
    pub intrusion_s: f64,
    /// Replans requested.
    pub replans: usize,
    /// MPC ticks at which the reactive layer replaced the command.
    pub reactive_activations: usize,
    /// Time to goal over the first plan's reference duration (the empty-world time; NaN if
    /// not reached).
    pub time_ratio: f64,
    /// RMS of the estimated position's error, m (NaN with ideal sensing).
    pub estimation_rmse_m: f64,
}

/// Summary of one parameter combination.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    /// The combination.
    pub params: String,
    /// Value of the first varied key (for plots), when numeric.
    pub x: Option<f64>,
    /// Episodes.
    pub episodes: usize,
    /// Successes (goal reached / completed).
    pub successes: usize,
    /// Success rate.
    pub success_rate: f64,
    /// Wilson 95% interval of the success rate.
    pub success_ci95: [f64; 2],
    /// Episodes with at least one collision.
    pub collision_episodes: usize,
    /// Planner failures and other errors.
    pub errors: usize,
    /// RMSE median and p95 over successful episodes, m.
    pub rmse_median_m: f64,
    /// See `rmse_median_m`.
    pub rmse_p95_m: f64,
    /// Median of the per-episode median solve time, ms.
    pub solve_median_ms: f64,
    /// Largest per-episode p99 solve time, ms.
    pub solve_p99_max_ms: f64,
    /// Smallest clearance seen, m.
    pub min_clearance_m: f64,
    /// Solver fallbacks in all episodes.
    pub fallbacks: usize,
    /// Almost-solved solves in all episodes.
    pub almost_solved: usize,
    /// Most solver iterations of any solve.
    pub iterations_max: u32,
    /// Collisions in which the drone moved into the obstacle.
    pub collisions_at_fault: usize,
    /// Collisions in which a person ran into a stationary or retreating drone.
    pub collisions_passive: usize,
    /// Smallest clearance to a person over all episodes, m.
    pub people_clearance_m: f64,
    /// Median time within personal space, s.
    pub intrusion_median_s: f64,
    /// Replans in all episodes.
    pub replans: usize,
    /// Fewest replans of one episode.
    pub replans_min: usize,
    /// Reactive-layer activations in all episodes.
    pub reactive_activations: usize,
    /// Median time-to-goal ratio over successful episodes.
    pub time_ratio_median: f64,
    /// Median of the estimated position's RMS error, m (NaN with ideal sensing).
    pub estimation_rmse_median_m: f64,
}

/// Wilson score interval for `k` successes in `n` trials at 95%.
pub fn wilson95(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * ((p * (1.0 - p) + z * z / (4.0 * n)) / n).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

fn row_of(
    combo: usize,
    params: &str,
    episode: u64,
    seed: u64,
    res: Result<Episode, RunError>,
) -> SweepRow {
    let nan = f64::NAN;
    match res {
        Ok(ep) => SweepRow {
            combo,
            params: params.to_string(),
            episode,
            seed,
            outcome: ep.outcome.label().to_string(),
            error: String::new(),
            rmse_m: ep.metrics.rmse_m,
            collisions: ep.metrics.collisions,
            min_clearance_m: ep.metrics.min_clearance_m.unwrap_or(nan),
            time_to_goal_s: match ep.outcome {
                crate::Outcome::ReachedGoal { t } => t,
                _ => nan,
            },
            solve_median_ms: ep.metrics.solve_time.median_ms,
            solve_p99_ms: ep.metrics.solve_time.p99_ms,
            solve_max_ms: ep.metrics.solve_time.max_ms,
            fallbacks: ep.metrics.solver_fallbacks,
            almost_solved: ep.metrics.solver_almost_solved,
            iterations_p99: ep.metrics.solve_iterations.p99,
            iterations_max: ep.metrics.solve_iterations.max,
            path_length_m: ep.plan.as_ref().map_or(nan, |p| p.smoothed.path.length()),
            plan_ms: ep.plan_wall_s * 1e3,
            collision_with: match &ep.outcome {
                crate::Outcome::Collision { obstacle, .. } => obstacle.clone(),
                _ => String::new(),
            },
            collision_fault: match &ep.outcome {
                crate::Outcome::Collision { at_fault, .. } => {
                    if *at_fault { "drone" } else { "passive" }.to_string()
                }
                _ => String::new(),
            },
            people_clearance_m: ep
                .metrics
                .people
                .as_ref()
                .map_or(nan, |p| p.min_clearance_m),
            intrusion_s: ep.metrics.people.as_ref().map_or(0.0, |p| p.intrusion_s),
            replans: ep.metrics.replans,
            reactive_activations: ep.metrics.reactive_activations,
            time_ratio: match (&ep.outcome, &ep.plan) {
                (crate::Outcome::ReachedGoal { t }, Some(p)) => {
                    t / quadnav_core::Reference::duration(&p.reference)
                }
                _ => nan,
            },
            estimation_rmse_m: ep.metrics.estimation_rmse_m.unwrap_or(nan),
        },
        Err(e) => SweepRow {
            combo,
            params: params.to_string(),
            episode,
            seed,
            outcome: "error".into(),
            error: e.to_string(),
            rmse_m: nan,
            collisions: 0,
            min_clearance_m: nan,
            time_to_goal_s: nan,
            solve_median_ms: nan,
            solve_p99_ms: nan,
            solve_max_ms: nan,
            fallbacks: 0,
            almost_solved: 0,
            iterations_p99: 0,
            iterations_max: 0,
            path_length_m: nan,
            plan_ms: nan,
            collision_with: String::new(),
            collision_fault: String::new(),
            people_clearance_m: nan,
            intrusion_s: 0.0,
            replans: 0,
            reactive_activations: 0,
            time_ratio: nan,
            estimation_rmse_m: nan,
        },
    }
}

fn summarise(params: &str, x: Option<f64>, rows: &[&SweepRow]) -> SweepSummary {
    let mut acc = SummaryAcc::new(params, x);
    for r in rows {
        acc.push(r);
    }
    acc.finish()
}

/// A combination's [`SweepSummary`], accumulated row by row: what a merge of shards streams
/// through, keeping only the columns whose exact quantiles the summary needs (32 bytes a row).
#[derive(Debug, Clone)]
pub struct SummaryAcc {
    params: String,
    x: Option<f64>,
    n: usize,
    ok: usize,
    rmse: Vec<f64>,
    solve_median: Vec<f64>,
    intrusion: Vec<f64>,
    time_ratio: Vec<f64>,
    estimation: Vec<f64>,
    collision_episodes: usize,
    errors: usize,
    solve_p99_max: f64,
    min_clearance: f64,
    fallbacks: usize,
    almost_solved: usize,
    iterations_max: u32,
    at_fault: usize,
    passive: usize,
    people_clearance: f64,
    replans: usize,
    replans_min: Option<usize>,
    reactive: usize,
}

impl SummaryAcc {
    /// An empty summary of combination `params` (first varied value `x`).
    pub fn new(params: &str, x: Option<f64>) -> Self {
        Self {
            params: params.to_string(),
            x,
            n: 0,
            ok: 0,
            rmse: Vec::new(),
            solve_median: Vec::new(),
            intrusion: Vec::new(),
            time_ratio: Vec::new(),
            estimation: Vec::new(),
            collision_episodes: 0,
            errors: 0,
            solve_p99_max: 0.0,
            min_clearance: f64::INFINITY,
            fallbacks: 0,
            almost_solved: 0,
            iterations_max: 0,
            at_fault: 0,
            passive: 0,
            people_clearance: f64::INFINITY,
            replans: 0,
            replans_min: None,
            reactive: 0,
        }
    }

    /// Adds one episode.
    pub fn push(&mut self, r: &SweepRow) {
        self.n += 1;
        let ok = r.outcome == "reached goal" || r.outcome == "completed";
        if ok {
            self.ok += 1;
            if r.rmse_m.is_finite() {
                self.rmse.push(r.rmse_m);
            }
            if r.time_ratio.is_finite() {
                self.time_ratio.push(r.time_ratio);
            }
        }
        if r.solve_median_ms.is_finite() {
            self.solve_median.push(r.solve_median_ms);
        }
        if r.estimation_rmse_m.is_finite() {
            self.estimation.push(r.estimation_rmse_m);
        }
        if r.solve_p99_ms.is_finite() {
            self.solve_p99_max = self.solve_p99_max.max(r.solve_p99_ms);
        }
        if r.min_clearance_m.is_finite() {
            self.min_clearance = self.min_clearance.min(r.min_clearance_m);
        }
        if r.people_clearance_m.is_finite() {
            self.people_clearance = self.people_clearance.min(r.people_clearance_m);
        }
        self.intrusion.push(r.intrusion_s);
        self.collision_episodes += usize::from(r.collisions > 0);
        self.errors += usize::from(r.outcome == "error");
        self.fallbacks += r.fallbacks;
        self.almost_solved += r.almost_solved;
        self.iterations_max = self.iterations_max.max(r.iterations_max);
        self.at_fault += usize::from(r.collision_fault == "drone");
        self.passive += usize::from(r.collision_fault == "passive");
        self.replans += r.replans;
        self.replans_min = Some(self.replans_min.map_or(r.replans, |m| m.min(r.replans)));
        self.reactive += r.reactive_activations;
    }

    /// The summary (exact quantiles of the kept columns).
    pub fn finish(mut self) -> SweepSummary {
        let n = self.n;
        for v in [
            &mut self.rmse,
            &mut self.solve_median,
            &mut self.intrusion,
            &mut self.time_ratio,
            &mut self.estimation,
        ] {
            v.sort_by(f64::total_cmp);
        }
        SweepSummary {
            params: self.params,
            x: self.x,
            episodes: n,
            successes: self.ok,
            success_rate: if n == 0 {
                0.0
            } else {
                self.ok as f64 / n as f64
            },
            success_ci95: wilson95(self.ok, n),
            collision_episodes: self.collision_episodes,
            errors: self.errors,
            rmse_median_m: percentile(&self.rmse, 50.0),
            rmse_p95_m: percentile(&self.rmse, 95.0),
            solve_median_ms: percentile(&self.solve_median, 50.0),
            solve_p99_max_ms: self.solve_p99_max,
            min_clearance_m: self.min_clearance,
            fallbacks: self.fallbacks,
            almost_solved: self.almost_solved,
            iterations_max: self.iterations_max,
            collisions_at_fault: self.at_fault,
            collisions_passive: self.passive,
            people_clearance_m: self.people_clearance,
            intrusion_median_s: percentile(&self.intrusion, 50.0),
            replans: self.replans,
            replans_min: self.replans_min.unwrap_or(0),
            reactive_activations: self.reactive,
            time_ratio_median: percentile(&self.time_ratio, 50.0),
            estimation_rmse_median_m: if self.estimation.is_empty() {
                f64::NAN
            } else {
                percentile(&self.estimation, 50.0)
            },
        }
    }
}

/// Obstacles (over all combinations) up to which a sweep keeps every resolved scenario in memory.
const SWEEP_KEPT_OBSTACLES: usize = 200_000;

/// A parameter combination's label (`key=value;...`) and its first varied value, if numeric.
pub type ComboLabel = (String, Option<f64>);

/// The crossed combinations of the varied values, in sweep order (the first key slowest).
fn crossed(vary: &[Vary]) -> Vec<Vec<(String, toml::Value)>> {
    let mut combos: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for v in vary {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                v.values.iter().map(move |val| {
                    let mut c = c.clone();
                    c.push((v.key.clone(), val.clone()));
                    c
                })
            })
            .collect();
    }
    combos
}

/// The scenario of combination `combo` of a sweep of `path` over `vary`.
fn combo_scenario(path: &Path, vary: &[Vary], combo: usize) -> Result<Scenario> {
    let mut table = Scenario::read_table(path)?;
    let combos = crossed(vary);
    let c = combos
        .get(combo)
        .with_context(|| format!("the sweep has no combination {combo}"))?;
    for (k, v) in c {
        set_key(&mut table, k, v.clone())?;
    }
    Ok(Scenario::from_table(path, table)?)
}

/// The sweep's worst episode: a drone-at-fault collision before a passive one, any collision
/// before a failure, a failure before a success, then the largest tracking RMSE.
pub fn worst_row(rows: &[SweepRow]) -> Option<&SweepRow> {
    let key = |r: &SweepRow| {
        (
            r.collisions > 0 && r.collision_fault != "passive",
            r.collisions > 0,
            !matches!(r.outcome.as_str(), "reached goal" | "completed"),
            if r.rmse_m.is_finite() {
                r.rmse_m
            } else {
                f64::INFINITY
            },
        )
    };
    rows.iter().max_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        (ka.0, ka.1, ka.2)
            .cmp(&(kb.0, kb.1, kb.2))
            .then(ka.3.total_cmp(&kb.3))
            // The first of equals (max_by keeps the last).
            .then(b.episode.cmp(&a.episode))
            .then(b.combo.cmp(&a.combo))
    })
}

/// Writes the rerun recording of `ep` to `rrd` (feature `rerun`).
#[cfg(feature = "rerun")]
pub fn write_recording(scn: &Scenario, ep: &Episode, rrd: &Path) -> Result<()> {
    crate::record::write_rrd(scn, ep, rrd)?;
    sayln!(
        "rerun recording {} (open it with `rerun {}`)",
        rrd.display(),
        rrd.display()
    );
    Ok(())
}

/// Without the `rerun` feature a recording cannot be written: says how to get one.
#[cfg(not(feature = "rerun"))]
pub fn write_recording(_scn: &Scenario, _ep: &Episode, rrd: &Path) -> Result<()> {
    check_rrd_supported(Some(rrd))
}

/// Fails early (before any flight) when `--rrd` is given to a build without the feature.
pub fn check_rrd_supported(rrd: Option<&Path>) -> Result<()> {
    match rrd {
        Some(p) if !cfg!(feature = "rerun") => Err(usage(format!(
            "--rrd {}: this quadnav was built without rerun support; build it with `cargo run --release --features rerun -- …`",
            p.display()
        ))),
        _ => Ok(()),
    }
}

/// Runs every episode of a sweep and returns the rows in a fixed order (independent of threads).
pub fn sweep_rows(
    path: &Path,
    seeds: u64,
    vary: &[Vary],
    controller: ControllerKind,
    progress: Option<&indicatif::ProgressBar>,
) -> Result<(Vec<SweepRow>, Vec<ComboLabel>)> {
    sweep_shard_rows(
        path,
        seeds,
        vary,
        controller,
        crate::shard::Shard::ALL,
        progress,
    )
}

/// Runs the episodes of shard `shard` of a sweep (ids fixed by the definition, not by the shard
/// count) and returns their rows in id order, with every combination's label.
pub fn sweep_shard_rows(
    path: &Path,
    seeds: u64,
    vary: &[Vary],
    controller: ControllerKind,
    shard: crate::shard::Shard,
    progress: Option<&indicatif::ProgressBar>,
) -> Result<(Vec<SweepRow>, Vec<ComboLabel>)> {
    if seeds == 0 {
        return Err(usage("--seeds must be at least 1"));
    }
    let combos_n = vary
        .iter()
        .try_fold(1u64, |acc, v| acc.checked_mul(v.values.len() as u64))
        .and_then(|c| c.checked_mul(seeds))
        .filter(|&n| n <= MAX_SWEEP_EPISODES);
    if combos_n.is_none() {
        return Err(usage(format!(
            "--seeds {seeds} × the --vary combinations is more than {MAX_SWEEP_EPISODES} episodes; split the sweep"
        )));
    }
    let base = Scenario::read_table(path)?;
    let combos = crossed(vary);
    // Every combination is resolved once here (so a bad one fails before any episode runs), but
    // kept only while the combinations' worlds are small together; otherwise each episode
    // resolves its own again, so memory does not grow with the number of combinations.
    let mut scenarios: Vec<Option<Scenario>> = Vec::new();
    let mut tables: Vec<toml::Table> = Vec::new();
    let mut labels = Vec::new();
    let mut kept_obstacles = 0usize;
    for c in &combos {
        let mut table = base.clone();
        for (k, v) in c {
            set_key(&mut table, k, v.clone())?;
        }
        let label = c
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(";");
        let x = c
            .first()
            .and_then(|(_, v)| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
        let scn = Scenario::from_table(path, table.clone())
            .with_context(|| format!("scenario with {label}"))?;
        kept_obstacles += scn.world.obstacles().len() + 1;
        if kept_obstacles <= SWEEP_KEPT_OBSTACLES {
            scenarios.push(Some(scn));
            tables.push(toml::Table::new());
        } else {
            scenarios.push(None);
            tables.push(table);
        }
        labels.push((label, x));
    }
    let all = scenarios.len() * seeds as usize;
    let jobs: Vec<(usize, u64)> = shard
        .range(all)
        .map(|id| (id / seeds as usize, (id % seeds as usize) as u64))
        .collect();
    if let Some(pb) = progress {
        pb.set_length(jobs.len() as u64);
    }
    let rows: Vec<SweepRow> = jobs
        .par_iter()
        .map(|&(c, i)| {
            let owned;
            let scn = match &scenarios[c] {
                Some(s) => s,
                None => match Scenario::from_table(path, tables[c].clone()) {
                    Ok(s) => {
                        owned = s;
                        &owned
                    }
                    Err(e) => {
                        return row_of(
                            c,
                            &labels[c].0,
                            i,
                            0,
                            Err(RunError::World(quadnav_core::CoreError::invalid(
                                "scenario",
                                e.to_string(),
                            ))),
                        )
                    }
                },
            };
            let seed = episode_seed(scn.file.seed, i);
            let opts = RunOptions {
                controller,
                seed,
                randomize_phases: true,
                keep_samples: false,
            };
            let row = row_of(c, &labels[c].0, i, seed, run_episode(scn, &opts));
            if let Some(pb) = progress {
                pb.inc(1);
            }
            row
        })
        .collect();
    Ok((rows, labels))
}

/// The summary of each combination of a sweep's rows (as `sweep_rows` returns them: in
/// combination order, `seeds` per combination).
pub fn sweep_summaries(rows: &[SweepRow], labels: &[ComboLabel], seeds: u64) -> Vec<SweepSummary> {
    labels
        .iter()
        .enumerate()
        .map(|(c, (label, x))| {
            let rs: Vec<&SweepRow> = rows
                .iter()
                .skip(c * seeds as usize)
                .take(seeds as usize)
                .collect();
            summarise(label, *x, &rs)
        })
        .collect()
}

/// Parses every `--vary KEY=V1,V2,...`.
pub fn parse_varies(vary: &[String]) -> Result<Vec<Vary>> {
    vary.iter().map(|v| parse_vary(v)).collect()
}

/// The worker threads of a sweep: `threads` of them (default: one per core).
pub fn sweep_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        // Each worker holds one episode (up to a few hundred MB for the largest accepted grid),
        // so more workers than a few per core only adds memory.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let max = MAX_THREADS.min(4 * cores);
        if t == 0 || t > max {
            return Err(usage(format!(
                "--threads must be in 1..={max} (4 per core on this machine), got {t}"
            )));
        }
        builder = builder.num_threads(t);
    }
    builder.build().context("starting the worker threads")
}

/// What a sweep ran: the program and the scenario, fingerprinted before the first episode (a
/// rebuild or an edit while it runs must not change what its manifest says, nor fail it).
pub struct Provenance {
    binary: std::path::PathBuf,
    binary_blake3: String,
    scenario_blake3: String,
    table: toml::Table,
}

impl Provenance {
    /// Fingerprints `binary` (the program running the sweep) and the scenario at `path`. The
    /// scenario is read first, so that a missing or unreadable one is the input error (exit 2)
    /// that the sweep itself would report.
    pub fn capture(path: &Path, binary: &Path) -> Result<Self> {
        let table = Scenario::read_table(path)?;
        Ok(Self {
            binary: binary.to_path_buf(),
            binary_blake3: crate::shard::file_blake3(binary)?,
            scenario_blake3: crate::shard::file_blake3(path)?,
            table,
        })
    }
}

/// The manifest of a shard of the sweep of `path` (`provenance`: captured before it ran).
#[allow(clippy::too_many_arguments)]
pub fn shard_manifest(
    path: &Path,
    seeds: u64,
    vary: &[Vary],
    controller: ControllerKind,
    shard: crate::shard::Shard,
    labels: &[ComboLabel],
    provenance: &Provenance,
    wall_time_s: f64,
) -> Result<crate::shard::Manifest> {
    let table = &provenance.table;
    let total = labels.len() * seeds as usize;
    let r = shard.range(total);
    Ok(crate::shard::Manifest {
        format: crate::shard::FORMAT,
        quadnav_version: env!("CARGO_PKG_VERSION").to_string(),
        binary: provenance.binary.display().to_string(),
        binary_blake3: provenance.binary_blake3.clone(),
        target: crate::shard::Target::here(),
        definition_blake3: crate::shard::definition_blake3(
            table,
            seeds,
            vary,
            controller.as_str(),
        )?,
        scenario: path.display().to_string(),
        scenario_blake3: provenance.scenario_blake3.clone(),
        controller: controller.as_str().to_string(),
        seeds,
        vary: vary
            .iter()
            .map(|v| {
                (
                    v.key.clone(),
                    v.values.iter().map(|x| x.to_string()).collect(),
                )
            })
            .collect(),
        combinations: labels.to_vec(),
        shard,
        episodes: (r.start, r.end),
        total_episodes: total,
        wall_time_s,
    })
}

/// Writes `summary.json` (and `sweep.png` when a key was varied) and prints the summary table.
#[allow(clippy::too_many_arguments)]
fn write_summary(
    dir: &Path,
    scenario: &str,
    controller: &str,
    seeds: u64,
    wall: f64,
    summaries: &[SweepSummary],
    first_key: Option<&str>,
    quiet: bool,
) -> Result<()> {
    write_json(
        &dir.join("summary.json"),
        &serde_json::json!({
            "scenario": scenario,
            "controller": controller,
            "episodes_per_combination": seeds,
            "wall_time_s": wall,
            "combinations": summaries,
        }),
    )?;
    if let Some(key) = first_key {
        crate::plot::sweep(summaries, key, &dir.join("sweep.png"))
            .map_err(anyhow::Error::msg)
            .context("drawing sweep.png")?;
    }
    if quiet {
        return Ok(());
    }
    sayln!("| params | episodes | success | 95% CI | collision eps (drone at fault / passive) | errors | RMSE median [m] | RMSE p95 [m] | solve median [ms] | worst p99 [ms] | min clearance [m] | people clearance [m] | personal space median [s] | replans (min per ep) | reactive activations | time ratio median | fallbacks | almost solved | max iterations | estimation error median [m] |");
    sayln!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for s in summaries {
        sayln!(
            "| {} | {} | {:.1}% | {:.1}–{:.1}% | {} ({} / {}) | {} | {:.4} | {:.4} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {} ({}) | {} | {:.3} | {} | {} | {} | {:.5} |",
            if s.params.is_empty() {
                "(scenario)"
            } else {
                &s.params
            },
            s.episodes,
            100.0 * s.success_rate,
            100.0 * s.success_ci95[0],
            100.0 * s.success_ci95[1],
            s.collision_episodes,
            s.collisions_at_fault,
            s.collisions_passive,
            s.errors,
            s.rmse_median_m,
            s.rmse_p95_m,
            s.solve_median_ms,
            s.solve_p99_max_ms,
            s.min_clearance_m,
            s.people_clearance_m,
            s.intrusion_median_s,
            s.replans,
            s.replans_min,
            s.reactive_activations,
            s.time_ratio_median,
            s.fallbacks,
            s.almost_solved,
            s.iterations_max,
            s.estimation_rmse_median_m
        );
    }
    Ok(())
}

/// `quadnav sweep` (`shard`: only that shard's episodes, for `quadnav sweep-merge`).
#[allow(clippy::too_many_arguments)]
pub fn sweep_command(
    path: &Path,
    seeds: u64,
    vary: &[String],
    controller: ControllerKind,
    threads: Option<usize>,
    shard: Option<&str>,
    out: &Path,
    force: bool,
    quiet: bool,
    rrd: Option<&Path>,
) -> Result<()> {
    check_rrd_supported(rrd)?;
    let vary = parse_varies(vary)?;
    let shard = match shard {
        Some(s) => crate::shard::Shard::parse(s)?,
        None => crate::shard::Shard::ALL,
    };
    let pool = sweep_pool(threads)?;
    let exe = std::env::current_exe().context("finding the quadnav binary")?;
    let provenance = Provenance::capture(path, &exe)?;
    let pb = if quiet {
        None
    } else {
        let pb = indicatif::ProgressBar::new(0);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} episodes ({per_sec}, eta {eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(pb)
    };
    let clock = std::time::Instant::now();
    let (rows, labels) =
        pool.install(|| sweep_shard_rows(path, seeds, &vary, controller, shard, pb.as_ref()))?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    let wall = clock.elapsed().as_secs_f64();
    let dir = prepare_dir(out, force)?;
    let manifest = shard_manifest(
        path,
        seeds,
        &vary,
        controller,
        shard,
        &labels,
        &provenance,
        wall,
    )?;
    crate::shard::write_shard(&dir, &rows, &manifest)?;
    if shard != crate::shard::Shard::ALL {
        sayln!(
            "shard {}/{}: episodes {}..{} of {} in {wall:.1} s; folder {} (merge with `quadnav sweep-merge`)",
            shard.index,
            shard.count,
            manifest.episodes.0,
            manifest.episodes.1,
            manifest.total_episodes,
            dir.display()
        );
        record_worst(path, &vary, controller, &rows, rrd)?;
        return Ok(());
    }
    let summaries = sweep_summaries(&rows, &labels, seeds);
    write_summary(
        &dir,
        &path.display().to_string(),
        controller.as_str(),
        seeds,
        wall,
        &summaries,
        vary.first().map(|v| v.key.as_str()),
        false,
    )?;
    sayln!(
        "{} episodes in {wall:.1} s; folder {}",
        rows.len(),
        dir.display()
    );
    record_worst(path, &vary, controller, &rows, rrd)
}

/// `sweep --rrd`: flies the worst episode again (the same seed and parameters give the same
/// flight) with every sample kept, and records it.
fn record_worst(
    path: &Path,
    vary: &[Vary],
    controller: ControllerKind,
    rows: &[SweepRow],
    rrd: Option<&Path>,
) -> Result<()> {
    let (Some(rrd), Some(worst)) = (rrd, worst_row(rows)) else {
        return Ok(());
    };
    let scn = combo_scenario(path, vary, worst.combo)?;
    let opts = RunOptions {
        controller,
        seed: worst.seed,
        randomize_phases: true,
        keep_samples: true,
    };
    let ep = run_episode(&scn, &opts)
        .with_context(|| format!("flying episode {} again", worst.episode))?;
    sayln!(
        "worst episode: {} of combination {} ({}), seed {}: {}, RMSE {:.4} m",
        worst.episode,
        worst.combo,
        if worst.params.is_empty() {
            "no varied keys"
        } else {
            &worst.params
        },
        worst.seed,
        worst.outcome,
        worst.rmse_m
    );
    write_recording(&scn, &ep, rrd)
}

/// `quadnav sweep-merge`: the shards of one sweep merged into the folder a single `quadnav
/// sweep` writes.
pub fn merge_command(dirs: &[PathBuf], out: &Path, force: bool, quiet: bool) -> Result<()> {
    let dir = prepare_dir(out, force)?;
    let merged = crate::shard::merge(dirs, &dir)?;
    let first = &merged.manifests[0];
    let wall: f64 = merged.manifests.iter().map(|m| m.wall_time_s).sum();
    write_summary(
        &dir,
        &first.scenario,
        &first.controller,
        first.seeds,
        wall,
        &merged.summaries,
        first.vary.first().map(|v| v.0.as_str()),
        quiet,
    )?;
    let manifest = crate::shard::Manifest {
        shard: crate::shard::Shard::ALL,
        episodes: (0, first.total_episodes),
        wall_time_s: wall,
        ..first.clone()
    };
    let text = serde_json::to_string_pretty(&manifest).context("encoding manifest.json")?;
    std::fs::write(dir.join("manifest.json"), text + "\n").context("writing manifest.json")?;
    if quiet {
        return Ok(());
    }
    sayln!(
        "{} episodes from {} shards merged; folder {}",
        merged.rows,
        merged.manifests.len(),
        dir.display()
    );
    Ok(())
}

/// One planner's results over `runs` seeds (`quadnav plan`).
#[derive(Debug, Clone, Serialize)]
pub struct PlannerRow {
    /// Planner name.
    pub planner: String,
    /// Plans attempted.
    pub runs: u64,
    /// Plans that found a path.
    pub successes: u64,
    /// Success rate.
    pub success_rate: f64,
    /// Median planner time, ms.
    pub time_median_ms: f64,
    /// 95th percentile planner time, ms.
    pub time_p95_ms: f64,
    /// Median iterations.
    pub iterations_median: f64,
    /// Median validity checks.
    pub validity_checks_median: f64,
    /// Median raw path length, m.
    pub raw_length_m: f64,
    /// Median shortcut path length, m.
    pub shortcut_length_m: f64,
    /// Median delivered (smoothed) length, m.
    pub smoothed_length_m: f64,
    /// Smallest distance of a delivered path to a raw obstacle box, m (drone centre).
    pub min_clearance_m: f64,
    /// Runs in which naive PCHIP clipped and the repair was needed.
    pub naive_clipped: u64,
    /// Delivered paths that clip the inflated boxes (must be 0).
    pub delivered_clipping: u64,
    /// First error message, if any run failed.
    pub first_error: String,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    percentile(v, 50.0)
}

/// `quadnav plan`: N plans per planner; table, CSV, JSON and the paths drawn over the world.
pub fn plan_command(
    scn: &Scenario,
    planners: Option<&str>,
    runs: u64,
    out: &Path,
    force: bool,
) -> Result<()> {
    use quadnav_plan::{Algorithm, BoxValidity, Validity};
    if scn.figure8().is_some() {
        return Err(usage(format!(
            "{}: the reference is an analytic figure-8; there is nothing to plan",
            scn.path.display()
        )));
    }
    let algorithms: Vec<Algorithm> = match planners {
        None => vec![scn.file.planner.algorithm],
        Some("all") => Algorithm::ALL.to_vec(),
        Some(list) => list
            .split(',')
            .map(|n| Algorithm::from_name(n.trim()))
            .collect::<Result<_, _>>()
            .map_err(|e| usage(format!("--planner: {e}")))?,
    };
    if runs == 0 || runs > MAX_PLAN_RUNS {
        return Err(usage(format!(
            "--runs must be in 1..={MAX_PLAN_RUNS}, got {runs}"
        )));
    }
    let radius = scn.vehicle.collision_radius;
    let mut rows = Vec::new();
    let mut firsts = Vec::new();
    for &alg in &algorithms {
        let mut cfg = scn.file.planner.clone();
        cfg.algorithm = alg;
        let validity =
            BoxValidity::from_world(&scn.world, scn.planning_bounds, radius + cfg.margin);
        let (mut times, mut iters, mut checks, mut raw, mut short, mut smooth) =
            (vec![], vec![], vec![], vec![], vec![], vec![]);
        let (mut ok, mut clipped, mut bad, mut min_c, mut first_error) =
            (0u64, 0u64, 0u64, f64::INFINITY, String::new());
        let mut first = None;
        for i in 0..runs {
            let seed = episode_seed(scn.file.seed, i);
            match scn.plan(&scn.world, &cfg, seed) {
                Ok(p) => {
                    ok += 1;
                    times.push(p.plan.stats.time_s * 1e3);
                    iters.push(p.plan.stats.iterations as f64);
                    checks.push(p.plan.stats.validity_checks as f64);
                    raw.push(p.plan.path.length());
                    short.push(p.shortcut.length());
                    smooth.push(p.smoothed.path.length());
                    min_c = min_c.min(p.min_clearance);
                    clipped += u64::from(p.smoothed.naive_clipped);
                    let pts = &p.smoothed.path.points;
                    bad += u64::from(
                        pts.windows(2)
                            .any(|w| !validity.segment_valid(&w[0], &w[1])),
                    );
                    if first.is_none() {
                        first = Some(p);
                    }
                }
                Err(e) => {
                    if first_error.is_empty() {
                        first_error = e.to_string();
                    }
                }
            }
        }
        rows.push(PlannerRow {
            planner: alg.name().to_string(),
            runs,
            successes: ok,
            success_rate: ok as f64 / runs as f64,
            time_median_ms: median(&mut times),
            time_p95_ms: percentile(&times, 95.0),
            iterations_median: median(&mut iters),
            validity_checks_median: median(&mut checks),
            raw_length_m: median(&mut raw),
            shortcut_length_m: median(&mut short),
            smoothed_length_m: median(&mut smooth),
            min_clearance_m: min_c,
            naive_clipped: clipped,
            delivered_clipping: bad,
            first_error,
        });
        if let Some(p) = first {
            firsts.push((alg.name(), p));
        }
    }
    let dir = prepare_dir(out, force)?;
    let mut table = String::new();
    let _ = writeln!(table, "| planner | success | time median [ms] | time p95 [ms] | iterations | validity checks | raw [m] | shortcut [m] | smoothed [m] | min clearance [m] | naive PCHIP clipped | delivered clipping |");
    let _ = writeln!(table, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut csv = String::from("planner,runs,successes,success_rate,time_median_ms,time_p95_ms,iterations_median,validity_checks_median,raw_length_m,shortcut_length_m,smoothed_length_m,min_clearance_m,naive_clipped,delivered_clipping\n");
    for r in &rows {
        let _ = writeln!(
            table,
            "| {} | {}/{} | {:.3} | {:.3} | {:.0} | {:.0} | {:.2} | {:.2} | {:.2} | {:.3} | {} | {} |",
            r.planner, r.successes, r.runs, r.time_median_ms, r.time_p95_ms, r.iterations_median, r.validity_checks_median,
            r.raw_length_m, r.shortcut_length_m, r.smoothed_length_m, r.min_clearance_m, r.naive_clipped, r.delivered_clipping
        );
        let _ = writeln!(
            csv,
            "{},{},{},{:.4},{:.4},{:.4},{},{},{:.4},{:.4},{:.4},{:.4},{},{}",
            r.planner,
            r.runs,
            r.successes,
            r.success_rate,
            r.time_median_ms,
            r.time_p95_ms,
            r.iterations_median,
            r.validity_checks_median,
            r.raw_length_m,
            r.shortcut_length_m,
            r.smoothed_length_m,
            r.min_clearance_m,
            r.naive_clipped,
            r.delivered_clipping
        );
    }
    std::fs::write(dir.join("planners.csv"), csv).context("writing planners.csv")?;
    write_json(&dir.join("planners.json"), &rows)?;
    if !firsts.is_empty() {
        let entries: Vec<quadnav_plan::plot::PlotEntry<'_>> = firsts
            .iter()
            .map(|(n, p)| quadnav_plan::plot::PlotEntry {
                label: n,
                raw: &p.plan.path,
                shortcut: &p.shortcut,
                smoothed: &p.smoothed.path,
            })
            .collect();
        quadnav_plan::plot::draw_paths(
            &scn.world,
            &scn.planning_bounds,
            &entries,
            &dir.join("paths.png"),
        )
        .context("drawing paths.png")?;
    }
    say!("{table}");
    for r in rows.iter().filter(|r| !r.first_error.is_empty()) {
        sayln!(
            "{}: {} failed; first error: {}",
            r.planner,
            r.runs - r.successes,
            r.first_error
        );
    }
    sayln!("folder {}", dir.display());
    if rows.iter().all(|r| r.successes == 0) {
        // An unreachable goal is bad input (exit 2), as for `run`.
        return Err(usage(format!(
            "no planner found a path (first error: {})",
            rows.first().map_or("", |r| r.first_error.as_str())
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{parse_vary, worst_row, SweepRow};

    #[test]
    fn vary_values_may_be_arrays_and_quoted_strings_with_commas() {
        let v = parse_vary("controller.mpc.q=[10,10,10,1,1,1], [10,10,10,3,3,3]").expect("parses");
        assert_eq!(v.values.len(), 2);
        let second = v.values[1].as_array().expect("an array");
        assert_eq!(second.len(), 6);
        assert_eq!(second[3].as_integer(), Some(3));
        let v = parse_vary("name=\"a,b\",c").expect("parses");
        assert_eq!(v.values.len(), 2);
        assert_eq!(v.values[0].as_str(), Some("a,b"));
        assert_eq!(v.values[1].as_str(), Some("c"));
        let v = parse_vary("planner.rrt.step=0.3,0.6").expect("parses");
        assert_eq!(v.values.len(), 2);
    }

    fn row(episode: u64, outcome: &str, rmse_m: f64, fault: &str) -> SweepRow {
        SweepRow {
            episode,
            outcome: outcome.into(),
            rmse_m,
            collisions: usize::from(!fault.is_empty()),
            collision_fault: fault.into(),
            ..SweepRow::default()
        }
    }

    #[test]
    fn the_worst_episode_is_a_drone_at_fault_collision_then_any_failure_then_the_largest_rmse() {
        let mut rows = vec![
            row(0, "reached goal", 0.05, ""),
            row(1, "reached goal", 0.09, ""),
            row(2, "reached goal", 0.09, ""),
            row(3, "time limit", 0.02, ""),
            row(4, "collision", 0.01, "passive"),
            row(5, "collision", 0.01, "drone"),
        ];
        let worst = |rows: &[SweepRow]| worst_row(rows).map(|r| r.episode);
        assert_eq!(worst(&rows), Some(5));
        rows.pop();
        assert_eq!(worst(&rows), Some(4));
        rows.pop();
        assert_eq!(worst(&rows), Some(3));
        rows.pop();
        // Equal rows: the first of them.
        assert_eq!(worst(&rows), Some(1));
        rows[0].rmse_m = f64::NAN;
        assert_eq!(
            worst(&rows),
            Some(0),
            "an undefined RMSE counts as the largest"
        );
        assert_eq!(worst(&[]), None);
    }
}
