//! Sharded sweeps that merge exactly (`quadnav sweep … --shard I/K`, `quadnav sweep-merge`).
//!
//! A sweep's definition — the scenario file's table, the contents of every file it names (the
//! vehicle, URDFs), the seeds per combination, the `--vary` values and the controller — fixes
//! every episode: its id (combination × seeds + episode), its
//! seed and its parameters. Shard I of K runs the contiguous id range [I·N/K, (I+1)·N/K) of the N
//! episodes and writes the rows at full precision (`rows.csv`, every float in Rust's shortest
//! round-trip form) with a [`Manifest`]: the definition itself and its hash, the hash of the
//! rows, the shard, the quadnav version, the hash of the binary that ran it, the target and the
//! scenario file's hash. The manifest is written last, so a killed shard has none and the merge
//! names it.
//!
//! The merge recomputes what the definition fixes (the seeds, the combinations, the episode
//! count, each shard's id range) and refuses a manifest that disagrees with it or with its hash;
//! it checks that the manifests agree (definition, binary, version, shard count), that every
//! shard is there once, that each shard's rows hash to what its manifest says and that the ids
//! run without gap or repeat, then streams the rows in id order into `episodes.csv` and the per-combination summaries (exact quantiles: only the
//! columns they need are kept, 32 bytes per row), so `summary.json` and `sweep.png` equal a
//! single machine's, timing fields aside.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use quadnav_control::ControllerKind;

use crate::overrides::Vary;
use crate::scenario::Scenario;
use crate::sweep::{ComboLabel, Shard, SummaryAcc, SweepRow, SweepSummary};

mod verify;
use verify::{check_manifest, Hashing};

/// Refuses the input (exit code 2, as bad scenario input).
macro_rules! bail {
    ($($t:tt)*) => {
        return Err(crate::error::UsageError(format!($($t)*)).into())
    };
}

/// Version of the shard files' format.
pub const FORMAT: u32 = 2;

/// The machine a shard ran on, as far as it can change floating-point results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// `std::env::consts::ARCH`.
    pub arch: String,
    /// `std::env::consts::OS`.
    pub os: String,
    /// CPU features the binary was compiled to use (they decide the instructions, hence the
    /// rounding, of every float operation).
    pub target_features: Vec<String>,
    /// CPU features of the machine it ran on (informative).
    pub cpu_features: Vec<String>,
}

impl Target {
    /// This machine and binary.
    pub fn here() -> Self {
        let mut compiled = Vec::new();
        let mut cpu = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            macro_rules! feature {
                ($($f:tt),*) => {$(
                    if cfg!(target_feature = $f) {
                        compiled.push($f.to_string());
                    }
                    if std::arch::is_x86_feature_detected!($f) {
                        cpu.push($f.to_string());
                    }
                )*};
            }
            feature!("sse2", "sse4.1", "sse4.2", "avx", "avx2", "fma", "avx512f");
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = &mut cpu;
            if cfg!(target_feature = "neon") {
                compiled.push("neon".to_string());
            }
        }
        Self {
            arch: std::env::consts::ARCH.to_string(),
            os: std::env::consts::OS.to_string(),
            target_features: compiled,
            cpu_features: cpu,
        }
    }
}

/// What a shard folder holds besides its rows (`manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: u32,
    /// quadnav's version.
    pub quadnav_version: String,
    /// The program that ran the shard (the `quadnav` binary, or the Python extension module).
    pub binary: String,
    /// BLAKE3 of that file.
    pub binary_blake3: String,
    /// The machine.
    pub target: Target,
    /// BLAKE3 of [`Manifest::definition`].
    pub definition_blake3: String,
    /// The sweep definition, JSON text: the scenario table, BLAKE3 of every file it names,
    /// seeds, vary, controller.
    pub definition: String,
    /// BLAKE3 of this shard's `rows.csv`.
    pub rows_blake3: String,
    /// The scenario file as given.
    pub scenario: String,
    /// BLAKE3 of the scenario file's bytes.
    pub scenario_blake3: String,
    /// Controller.
    pub controller: String,
    /// Episodes per combination.
    pub seeds: u64,
    /// The varied keys and their values (TOML text).
    pub vary: Vec<(String, Vec<String>)>,
    /// Label and first varied value of every combination.
    pub combinations: Vec<ComboLabel>,
    /// This shard.
    pub shard: Shard,
    /// Its episode ids, [start, end).
    pub episodes: (usize, usize),
    /// Episodes of the whole sweep.
    pub total_episodes: usize,
    /// Wall time of the shard, s.
    pub wall_time_s: f64,
}

/// BLAKE3 of a file, hex (a 60 MB binary in ~0.05 s, where SHA-256 took 0.6 s per shard).
pub fn file_blake3(path: &Path) -> Result<String> {
    let mut f = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let mut h = blake3::Hasher::new();
    std::io::copy(&mut f, &mut h).with_context(|| format!("reading {}", path.display()))?;
    Ok(h.finalize().to_hex().to_string())
}

/// The files a scenario table names, as written and as the scenario at `path` resolves them:
/// the vehicle file (unless built in) and the URDF of every obstacle.
fn named_files(path: &Path, table: &toml::Table) -> Vec<(String, PathBuf)> {
    let base = path.parent().unwrap_or(Path::new("."));
    let mut files = Vec::new();
    if let Some(v) = table.get("vehicle").and_then(|v| v.as_str()) {
        if v != "cf2x" {
            files.push((v.to_string(), base.join(v)));
        }
    }
    let obstacles = table
        .get("world")
        .and_then(|w| w.get("obstacles"))
        .and_then(|o| o.as_array());
    for o in obstacles.into_iter().flatten() {
        if let Some(u) = o.get("urdf").and_then(|u| u.as_str()) {
            files.push((u.to_string(), base.join(u)));
        }
    }
    files
}

/// The sweep definition as JSON text (what [`Manifest::definition`] holds and
/// `definition_blake3` hashes): the scenario `table`, the BLAKE3 of every file it names
/// (`files`: as written, hash), the seeds, the varied values and the controller.
pub fn definition_text(
    table: &toml::Table,
    files: &[(String, String)],
    seeds: u64,
    vary: &[Vary],
    controller: &str,
) -> Result<String> {
    let def = serde_json::json!({
        "scenario": table,
        "files": files,
        "seeds": seeds,
        "vary": vary.iter().map(|v| (v.key.clone(), v.values.iter().map(|x| x.to_string()).collect::<Vec<_>>())).collect::<Vec<_>>(),
        "controller": controller,
    });
    serde_json::to_string(&def).context("encoding the sweep definition")
}

/// Quotes a CSV field (RFC 4180: inner quotes doubled).
pub fn csv_quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// Splits one CSV line into fields (RFC 4180 quoting; no line breaks inside fields): borrowed
/// slices, owned only where doubled quotes had to be undone.
fn csv_fields(line: &str) -> Vec<std::borrow::Cow<'_, str>> {
    use std::borrow::Cow;
    let mut out = Vec::with_capacity(26);
    let mut rest = line;
    loop {
        if let Some(q) = rest.strip_prefix('"') {
            // A quoted field: up to the quote that is not doubled.
            let mut end = 0;
            let bytes = q.as_bytes();
            let mut doubled = false;
            while end < bytes.len() {
                if bytes[end] == b'"' {
                    if bytes.get(end + 1) == Some(&b'"') {
                        doubled = true;
                        end += 2;
                        continue;
                    }
                    break;
                }
                end += 1;
            }
            let body = &q[..end.min(q.len())];
            out.push(if doubled {
                Cow::Owned(body.replace("\"\"", "\""))
            } else {
                Cow::Borrowed(body)
            });
            rest = q.get(end + 1..).unwrap_or("");
            match rest.strip_prefix(',') {
                Some(r) => rest = r,
                None => return out,
            }
        } else {
            match rest.find(',') {
                Some(i) => {
                    out.push(Cow::Borrowed(&rest[..i]));
                    rest = &rest[i + 1..];
                }
                None => {
                    out.push(Cow::Borrowed(rest));
                    return out;
                }
            }
        }
    }
}

/// Columns of `episodes.csv` and `rows.csv`.
pub const COLUMNS: &str = "combo,params,episode,seed,outcome,error,rmse_m,collisions,min_clearance_m,time_to_goal_s,solve_median_ms,solve_p99_ms,solve_max_ms,fallbacks,almost_solved,iterations_p99,iterations_max,path_length_m,plan_ms,collision_with,collision_fault,moving_clearance_m,intrusion_s,replans,reactive_activations,time_ratio,estimation_rmse_m";

/// Appends one row to `out` (no newline): `exact` writes every float in its shortest round-trip
/// form (`rows.csv`), otherwise with `episodes.csv`'s fixed decimals.
pub fn write_csv_line(out: &mut String, r: &SweepRow, exact: bool) {
    use std::fmt::Write as _;
    fn float(out: &mut String, v: f64, digits: usize, exact: bool) {
        // Writing into a String cannot fail.
        let _ = if exact {
            write!(out, ",{v}")
        } else {
            write!(out, ",{v:.digits$}")
        };
    }
    fn int(out: &mut String, v: impl std::fmt::Display) {
        let _ = write!(out, ",{v}");
    }
    fn text(out: &mut String, v: &str) {
        out.push(',');
        out.push_str(v);
    }
    fn quoted(out: &mut String, v: &str) {
        out.push_str(",\"");
        out.push_str(&v.replace('"', "\"\""));
        out.push('"');
    }
    let _ = write!(out, "{}", r.combo);
    quoted(out, &r.params);
    int(out, r.episode);
    int(out, r.seed);
    text(out, &r.outcome);
    quoted(out, &r.error);
    float(out, r.rmse_m, 5, exact);
    int(out, r.collisions);
    float(out, r.min_clearance_m, 4, exact);
    float(out, r.time_to_goal_s, 3, exact);
    float(out, r.solve_median_ms, 4, exact);
    float(out, r.solve_p99_ms, 4, exact);
    float(out, r.solve_max_ms, 4, exact);
    int(out, r.fallbacks);
    int(out, r.almost_solved);
    int(out, r.iterations_p99);
    int(out, r.iterations_max);
    float(out, r.path_length_m, 3, exact);
    float(out, r.plan_ms, 3, exact);
    text(out, &r.collision_with);
    text(out, &r.collision_fault);
    float(out, r.moving_clearance_m, 4, exact);
    float(out, r.intrusion_s, 3, exact);
    int(out, r.replans);
    int(out, r.reactive_activations);
    float(out, r.time_ratio, 4, exact);
    float(out, r.estimation_rmse_m, 6, exact);
}

/// Parses one line of `rows.csv`.
pub fn parse_row(line: &str) -> Result<SweepRow> {
    let v = csv_fields(line);
    if v.len() != 27 {
        bail!("expected 27 fields, got {}", v.len());
    }
    fn num<T: std::str::FromStr>(
        v: &[std::borrow::Cow<'_, str>],
        i: usize,
        name: &str,
    ) -> Result<T> {
        v[i].parse().map_err(|_| {
            crate::error::UsageError(format!("`{name}`: `{}` is not a number", v[i])).into()
        })
    }
    Ok(SweepRow {
        combo: num(&v, 0, "combo")?,
        params: v[1].to_string(),
        episode: num(&v, 2, "episode")?,
        seed: num(&v, 3, "seed")?,
        outcome: v[4].to_string(),
        error: v[5].to_string(),
        rmse_m: num(&v, 6, "rmse_m")?,
        collisions: num(&v, 7, "collisions")?,
        min_clearance_m: num(&v, 8, "min_clearance_m")?,
        time_to_goal_s: num(&v, 9, "time_to_goal_s")?,
        solve_median_ms: num(&v, 10, "solve_median_ms")?,
        solve_p99_ms: num(&v, 11, "solve_p99_ms")?,
        solve_max_ms: num(&v, 12, "solve_max_ms")?,
        fallbacks: num(&v, 13, "fallbacks")?,
        almost_solved: num(&v, 14, "almost_solved")?,
        iterations_p99: num(&v, 15, "iterations_p99")?,
        iterations_max: num(&v, 16, "iterations_max")?,
        path_length_m: num(&v, 17, "path_length_m")?,
        plan_ms: num(&v, 18, "plan_ms")?,
        collision_with: v[19].to_string(),
        collision_fault: v[20].to_string(),
        moving_clearance_m: num(&v, 21, "moving_clearance_m")?,
        intrusion_s: num(&v, 22, "intrusion_s")?,
        replans: num(&v, 23, "replans")?,
        reactive_activations: num(&v, 24, "reactive_activations")?,
        time_ratio: num(&v, 25, "time_ratio")?,
        estimation_rmse_m: num(&v, 26, "estimation_rmse_m")?,
    })
}

/// The texts of a shard folder's files: (`manifest.json`, `rows.csv`, `episodes.csv`).
pub fn shard_texts(rows: &[SweepRow], manifest: &Manifest) -> Result<(String, String, String)> {
    let mut exact = String::with_capacity(rows.len() * 200);
    let mut rounded = String::with_capacity(rows.len() * 160);
    for out in [&mut exact, &mut rounded] {
        out.push_str(COLUMNS);
        out.push('\n');
    }
    for r in rows {
        write_csv_line(&mut exact, r, true);
        exact.push('\n');
        write_csv_line(&mut rounded, r, false);
        rounded.push('\n');
    }
    let manifest = Manifest {
        rows_blake3: blake3::hash(exact.as_bytes()).to_hex().to_string(),
        ..manifest.clone()
    };
    let text = serde_json::to_string_pretty(&manifest).context("encoding manifest.json")?;
    Ok((text + "\n", exact, rounded))
}

/// Writes a shard folder's `rows.csv` and `episodes.csv`, then its `manifest.json` (last).
pub fn write_shard(dir: &Path, rows: &[SweepRow], manifest: &Manifest) -> Result<()> {
    let (manifest, exact, rounded) = shard_texts(rows, manifest)?;
    std::fs::write(dir.join("rows.csv"), exact).context("writing rows.csv")?;
    std::fs::write(dir.join("episodes.csv"), rounded).context("writing episodes.csv")?;
    std::fs::write(dir.join("manifest.json"), manifest).context("writing manifest.json")
}

/// Reads a shard folder's manifest.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join("manifest.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        bail!(
            "{}: no manifest.json (the shard did not finish: run it again)",
            dir.display()
        );
    };
    let m: Manifest = match serde_json::from_str(&text) {
        Ok(m) => m,
        Err(e) => bail!("{}: not a quadnav shard manifest: {e}", path.display()),
    };
    if m.format != FORMAT {
        bail!(
            "{}: shard format {} (this quadnav reads {FORMAT})",
            path.display(),
            m.format
        );
    }
    Ok(m)
}

/// What a merge produced.
pub struct Merged {
    /// The manifests, in shard order.
    pub manifests: Vec<Manifest>,
    /// Per-combination summaries.
    pub summaries: Vec<SweepSummary>,
    /// Rows merged.
    pub rows: usize,
    /// BLAKE3 of the merged `rows.csv`.
    pub rows_blake3: String,
}

/// Merges shard folders `dirs` into `out` (`episodes.csv`, `rows.csv`, `summary.json`,
/// `sweep.png` when something was varied): checks the manifests agree and the episodes are
/// complete, streams the rows in id order.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged> {
    if dirs.is_empty() {
        return Err(crate::error::UsageError("sweep-merge: give the shard folders".into()).into());
    }
    let mut manifests: Vec<(Manifest, &PathBuf)> = dirs
        .iter()
        .map(|d| Ok((read_manifest(d)?, d)))
        .collect::<Result<_>>()?;
    for (m, d) in &manifests {
        check_manifest(m, d)?;
    }
    manifests.sort_by_key(|(m, _)| m.shard.index);
    let (first, first_dir) = &manifests[0];
    for (m, d) in &manifests[1..] {
        let differs = |what: &str, a: &str, b: &str| -> Result<()> {
            if a != b {
                bail!(
                    "{} and {}: different {what} ({a} vs {b}); shards of one sweep must come from the same definition and binary",
                    first_dir.display(),
                    d.display()
                );
            }
            Ok(())
        };
        differs(
            "sweep definitions",
            &first.definition_blake3,
            &m.definition_blake3,
        )?;
        differs(
            "quadnav versions",
            &first.quadnav_version,
            &m.quadnav_version,
        )?;
        differs("binaries", &first.binary_blake3, &m.binary_blake3)?;
        differs(
            "shard counts",
            &first.shard.count.to_string(),
            &m.shard.count.to_string(),
        )?;
    }
    let k = first.shard.count;
    let mut seen = vec![None::<&PathBuf>; k];
    for (m, d) in &manifests {
        if let Some(other) = seen[m.shard.index] {
            bail!(
                "shard {}/{k} given twice ({} and {})",
                m.shard.index,
                other.display(),
                d.display()
            );
        }
        seen[m.shard.index] = Some(d);
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_none())
        .map(|(i, _)| format!("{i}/{k}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard(s) {} missing: run `quadnav sweep … --shard I/{k}` for each and merge again",
            missing.join(", ")
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut episodes = std::io::BufWriter::new(
        std::fs::File::create(out.join("episodes.csv")).context("writing episodes.csv")?,
    );
    let mut exact = std::io::BufWriter::new(
        std::fs::File::create(out.join("rows.csv")).context("writing rows.csv")?,
    );
    writeln!(episodes, "{COLUMNS}")?;
    writeln!(exact, "{COLUMNS}")?;
    let mut merged_hash = blake3::Hasher::new();
    merged_hash.update(COLUMNS.as_bytes());
    merged_hash.update(b"\n");
    let mut accs: Vec<SummaryAcc> = first
        .combinations
        .iter()
        .map(|(label, x)| SummaryAcc::new(label, *x))
        .collect();
    let seeds = first.seeds as usize;
    let mut next = 0usize;
    let mut buf = String::with_capacity(256);
    for (m, d) in &manifests {
        let range = m.shard.range(m.total_episodes);
        if m.episodes.0 != next || m.episodes != (range.start, range.end) {
            bail!(
                "{}: shard {}/{k} holds episodes {}..{}, expected from {next}",
                d.display(),
                m.shard.index,
                m.episodes.0,
                m.episodes.1
            );
        }
        let path = d.join("rows.csv");
        let f = match std::fs::File::open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                bail!("{}: no rows.csv (not a finished shard)", d.display())
            }
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        let mut reader = std::io::BufReader::new(Hashing {
            inner: f,
            hasher: blake3::Hasher::new(),
        });
        let mut lines = (&mut reader).lines();
        match lines.next() {
            Some(Ok(h)) if h == COLUMNS => {}
            _ => bail!("{}: not a quadnav rows.csv", path.display()),
        }
        for (n, line) in lines.enumerate() {
            let line = match line {
                Ok(l) => l,
                Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
                    bail!("{} line {}: not UTF-8 text", path.display(), n + 2)
                }
                Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
            };
            let r =
                parse_row(&line).with_context(|| format!("{} line {}", path.display(), n + 2))?;
            let id = (r.combo < accs.len())
                .then(|| r.combo.checked_mul(seeds)?.checked_add(r.episode as usize))
                .flatten();
            if id != Some(next) {
                bail!(
                    "{} line {}: combination {} episode {} where episode {next} was expected (a row is missing or repeated)",
                    path.display(),
                    n + 2,
                    r.combo,
                    r.episode
                );
            }
            accs[r.combo].push(&r);
            buf.clear();
            write_csv_line(&mut buf, &r, false);
            buf.push('\n');
            episodes.write_all(buf.as_bytes())?;
            // rows.csv lines are already in the exact form: copied as they are.
            exact.write_all(line.as_bytes())?;
            exact.write_all(b"\n")?;
            merged_hash.update(line.as_bytes());
            merged_hash.update(b"\n");
            next += 1;
        }
        let hash = reader.into_inner().hasher.finalize().to_hex().to_string();
        if hash != m.rows_blake3 {
            bail!(
                "{}: rows.csv does not hash to what manifest.json says (the rows were edited or cut)",
                d.display()
            );
        }
        if next != m.episodes.1 {
            bail!(
                "{}: shard {}/{k} ends at episode {next}, its manifest says {}",
                d.display(),
                m.shard.index,
                m.episodes.1
            );
        }
    }
    if next != first.total_episodes {
        bail!(
            "the shards hold {next} of {} episodes",
            first.total_episodes
        );
    }
    episodes.flush().context("writing episodes.csv")?;
    exact.flush().context("writing rows.csv")?;
    let summaries: Vec<SweepSummary> = accs.into_iter().map(SummaryAcc::finish).collect();
    Ok(Merged {
        manifests: manifests.into_iter().map(|(m, _)| m).collect(),
        summaries,
        rows: next,
        rows_blake3: merged_hash.finalize().to_hex().to_string(),
    })
}

/// What a sweep ran: the program and the scenario, fingerprinted before the first episode (a
/// rebuild or an edit while it runs must not change what its manifest says, nor fail it).
pub struct Provenance {
    binary: std::path::PathBuf,
    binary_blake3: String,
    scenario_blake3: String,
    table: toml::Table,
    /// Every file the scenario names: as written, BLAKE3.
    files: Vec<(String, String)>,
}

impl Provenance {
    /// Fingerprints `binary` (the program running the sweep) and the scenario at `path`. The
    /// scenario is read first, so that a missing or unreadable one is the input error (exit 2)
    /// that the sweep itself would report.
    pub fn capture(path: &Path, binary: &Path) -> Result<Self> {
        let table = Scenario::read_table(path)?;
        let files = named_files(path, &table)
            .into_iter()
            .map(|(written, f)| Ok((written, file_blake3(&f)?)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            binary: binary.to_path_buf(),
            binary_blake3: file_blake3(binary)?,
            scenario_blake3: file_blake3(path)?,
            table,
            files,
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
    shard: Shard,
    labels: &[ComboLabel],
    provenance: &Provenance,
    wall_time_s: f64,
) -> Result<Manifest> {
    let table = &provenance.table;
    let definition = definition_text(table, &provenance.files, seeds, vary, controller.as_str())?;
    let total = labels.len() * seeds as usize;
    let r = shard.range(total);
    Ok(Manifest {
        format: FORMAT,
        quadnav_version: env!("CARGO_PKG_VERSION").to_string(),
        binary: provenance.binary.display().to_string(),
        binary_blake3: provenance.binary_blake3.clone(),
        target: Target::here(),
        definition_blake3: blake3::hash(definition.as_bytes()).to_hex().to_string(),
        definition,
        rows_blake3: String::new(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_definition_covers_the_files_the_scenario_names() {
        let dir = std::env::temp_dir().join(format!("quadnav-def-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let scenario = dir.join("s.toml");
        std::fs::write(
            &scenario,
            "vehicle = \"v.toml\"\n[[world.obstacles]]\nname = \"desk\"\nurdf = \"desk.urdf\"\n",
        )
        .expect("scenario");
        let definition = |vehicle: &str, urdf: &str| {
            std::fs::write(dir.join("v.toml"), vehicle).expect("vehicle");
            std::fs::write(dir.join("desk.urdf"), urdf).expect("urdf");
            let p = Provenance::capture(&scenario, &scenario).expect("captured");
            definition_text(&p.table, &p.files, 1, &[], "mpc").expect("definition")
        };
        let base = definition("mass = 1", "<robot/>");
        assert_eq!(base, definition("mass = 1", "<robot/>"));
        assert_ne!(base, definition("mass = 2", "<robot/>"), "vehicle file");
        assert_ne!(base, definition("mass = 1", "<robot name=\"b\"/>"), "URDF");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
