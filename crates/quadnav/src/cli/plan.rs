//! `quadnav plan`: every planner N times on one world, with the plot of their paths.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

use quadnav_core::limits::MAX_PLAN_RUNS;

use super::io::{prepare_dir, write_json};
use crate::error::usage;
use crate::metrics::percentile;
use crate::runner::episode_seed;
use crate::scenario::Scenario;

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

pub(crate) fn median(v: &mut [f64]) -> f64 {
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
