//! `quadnav sweep` and `quadnav sweep-merge`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use quadnav_control::ControllerKind;

use super::io::{prepare_dir, write_json};
use super::run::{check_rrd_supported, write_recording};
use crate::overrides::{combo_scenario, parse_varies, Vary};
use crate::runner::{run_episode, RunOptions};
use crate::shard::{shard_manifest, Provenance};
use crate::sweep::*;

/// Writes `summary.json` (and `sweep.png` when a key was varied) and prints the summary table.
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_summary(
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
    sayln!("| params | episodes | success | 95% CI | collision eps (drone at fault / passive) | errors | RMSE median [m] | RMSE p95 [m] | solve median [ms] | worst p99 [ms] | min clearance [m] | moving clearance [m] | personal space median [s] | replans (min per ep) | reactive activations | time ratio median | fallbacks | almost solved | max iterations | estimation error median [m] |");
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
            s.moving_clearance_m,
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
        Some(s) => crate::sweep::Shard::parse(s)?,
        None => crate::sweep::Shard::ALL,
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
    if shard != crate::sweep::Shard::ALL {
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
pub(crate) fn record_worst(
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
        shard: crate::sweep::Shard::ALL,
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
