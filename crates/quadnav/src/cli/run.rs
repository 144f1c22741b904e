//! `quadnav run` and `quadnav compare`: the run folder, the paper's Table I, recordings.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use quadnav_control::ControllerKind;

use super::io::{prepare_dir, write_json};
use crate::error::usage;
use crate::report;
use crate::runner::{run_episode, Episode, RunOptions};
use crate::scenario::Scenario;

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
pub(crate) fn xy_world<'a>(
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
