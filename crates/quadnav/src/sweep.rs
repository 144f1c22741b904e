//! Sweeps as data: one row per episode, the summaries per parameter combination (with the
//! Wilson interval), the worst episode, the rows of a whole sweep or of one shard, and the
//! provenance a shard's manifest records. The `sweep` and `sweep-merge` commands, `shard` and
//! the sweep plot build on it.

use std::path::Path;

use anyhow::{Context, Result};
use quadnav_control::ControllerKind;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use quadnav_core::limits::{MAX_SWEEP_EPISODES, MAX_THREADS};

use crate::error::usage;
use crate::metrics::percentile;
use crate::overrides::{crossed, set_key, Vary};
use crate::runner::{episode_seed, run_episode, Episode, RunError, RunOptions};
use crate::scenario::Scenario;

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
    /// `drone` (it moved into the obstacle), `passive` (a moving obstacle ran into a drone that was
    /// stationary or moving away), empty without a collision.
    pub collision_fault: String,
    /// Smallest clearance to a moving obstacle (scripted or a person), m (NaN without any).
    pub moving_clearance_m: f64,
    /// Time within the personal-space distance of a moving obstacle, s.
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
    /// Collisions in which a moving obstacle ran into a stationary or retreating drone.
    pub collisions_passive: usize,
    /// Smallest clearance to a moving obstacle over all episodes, m.
    pub moving_clearance_m: f64,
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

pub(crate) fn row_of(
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
            moving_clearance_m: ep
                .metrics
                .moving_obstacles
                .as_ref()
                .map_or(nan, |p| p.min_clearance_m),
            intrusion_s: ep
                .metrics
                .moving_obstacles
                .as_ref()
                .map_or(0.0, |p| p.intrusion_s),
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
            moving_clearance_m: nan,
            intrusion_s: 0.0,
            replans: 0,
            reactive_activations: 0,
            time_ratio: nan,
            estimation_rmse_m: nan,
        },
    }
}

pub(crate) fn summarise(params: &str, x: Option<f64>, rows: &[&SweepRow]) -> SweepSummary {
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
    moving_clearance: f64,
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
            moving_clearance: f64::INFINITY,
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
        if r.moving_clearance_m.is_finite() {
            self.moving_clearance = self.moving_clearance.min(r.moving_clearance_m);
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
            moving_clearance_m: self.moving_clearance,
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
pub(crate) const SWEEP_KEPT_OBSTACLES: usize = 200_000;

/// A parameter combination's label (`key=value;...`) and its first varied value, if numeric.
pub type ComboLabel = (String, Option<f64>);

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

/// Most shards one sweep is split into.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/K` (0 ≤ I < K ≤ 10⁶).
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = || {
            crate::error::UsageError(format!(
                "--shard `{text}`: expected I/K with 0 <= I < K <= 1000000 (e.g. 3/8)"
            ))
        };
        let (i, k) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = k.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count || count > MAX_SHARDS {
            return Err(bad().into());
        }
        Ok(Shard { index, count })
    }

    /// The episode ids of this shard among `total`.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        let at = |i: usize| ((i as u128 * total as u128) / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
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
    sweep_shard_rows(path, seeds, vary, controller, Shard::ALL, progress)
}

/// Runs the episodes of shard `shard` of a sweep (ids fixed by the definition, not by the shard
/// count) and returns their rows in id order, with every combination's label.
pub fn sweep_shard_rows(
    path: &Path,
    seeds: u64,
    vary: &[Vary],
    controller: ControllerKind,
    shard: Shard,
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

#[cfg(test)]
mod tests {
    use super::{worst_row, SweepRow};
    use crate::overrides::parse_vary;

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
