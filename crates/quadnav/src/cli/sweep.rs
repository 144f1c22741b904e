//! `quadnav sweep` and `quadnav sweep-merge`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use quadnav_control::ControllerKind;

use super::io::{output_error, prepare_dir, write_json};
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
/// sweep` writes. The merge is written into a fresh folder beside `out` and moved into `out`
/// only once it has succeeded: a refused merge leaves `out` as it was, and `out` may not be one
/// of the shard folders.
/// Returns the folder written (`out`, or `out-N` when `out` exists and `force` is off).
pub fn merge_command(dirs: &[PathBuf], out: &Path, force: bool, quiet: bool) -> Result<PathBuf> {
    refuse_input_as_output(dirs, out)?;
    let staging = staging_dir(out)?;
    let merged = merge_into(dirs, &staging, quiet);
    let merged = match merged {
        Ok(m) => m,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    let dir = match prepare_dir(out, force).and_then(|dir| move_files(&staging, &dir).map(|_| dir))
    {
        Ok(dir) => dir,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    let _ = std::fs::remove_dir_all(&staging);
    if quiet {
        return Ok(dir);
    }
    sayln!(
        "{} episodes from {} shards merged; folder {}",
        merged.rows,
        merged.manifests.len(),
        dir.display()
    );
    Ok(dir)
}

/// Merges `dirs` into the empty folder `dir`: rows, summaries, plot and manifest.
fn merge_into(dirs: &[PathBuf], dir: &Path, quiet: bool) -> Result<crate::shard::Merged> {
    let merged = crate::shard::merge(dirs, dir)?;
    let first = &merged.manifests[0];
    let wall: f64 = merged.manifests.iter().map(|m| m.wall_time_s).sum();
    write_summary(
        dir,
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
        rows_blake3: merged.rows_blake3.clone(),
        ..first.clone()
    };
    let text = serde_json::to_string_pretty(&manifest).context("encoding manifest.json")?;
    std::fs::write(dir.join("manifest.json"), text + "\n").context("writing manifest.json")?;
    Ok(merged)
}

/// Refuses an `out` that is one of the shard folders `dirs` (the merge would replace its input).
fn refuse_input_as_output(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let Ok(out) = std::fs::canonicalize(out) else {
        // It does not exist yet: no input can be it.
        return Ok(());
    };
    for d in dirs {
        if std::fs::canonicalize(d).is_ok_and(|d| d == out) {
            return Err(crate::error::usage(format!(
                "sweep-merge: --out {} is one of the shard folders; merge into another folder",
                out.display()
            )));
        }
    }
    Ok(())
}

/// A fresh, empty folder beside `out` to merge into.
fn staging_dir(out: &Path) -> Result<PathBuf> {
    let out: PathBuf = out.components().collect();
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "merge".into());
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty());
    let at = |k: u32| {
        let leaf = format!(".{name}.merging-{}-{k}", std::process::id());
        parent.map_or_else(|| PathBuf::from(&leaf), |p| p.join(&leaf))
    };
    if let Some(p) = parent {
        std::fs::create_dir_all(p).map_err(|e| output_error(p, e))?;
    }
    for k in 0..1000 {
        match std::fs::create_dir(at(k)) {
            Ok(()) => return Ok(at(k)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(output_error(&out, e)),
        }
    }
    Err(crate::error::usage(format!(
        "cannot create a folder to merge into beside {}",
        out.display()
    )))
}

/// Moves every file of `from` into `to`.
fn move_files(from: &Path, to: &Path) -> Result<()> {
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let src = entry
            .with_context(|| format!("reading {}", from.display()))?
            .path();
        let Some(name) = src.file_name() else {
            continue;
        };
        let dst = to.join(name);
        std::fs::rename(&src, &dst)
            .with_context(|| format!("moving {} to {}", src.display(), dst.display()))?;
    }
    Ok(())
}
