//! What a merge checks before it trusts a shard: its manifest against the definition it holds
//! (the hash, the seeds, the combinations and their labels, the episode count, the shard's id
//! range), and its rows against their hash as they are read.

use std::path::Path;

use anyhow::Result;
use serde::Deserialize;

use super::Manifest;
use crate::sweep::ComboLabel;

/// Refuses the input (exit code 2, as bad scenario input).
macro_rules! bail {
    ($($t:tt)*) => {
        return Err(crate::error::UsageError(format!($($t)*)).into())
    };
}

/// What the merge reads back from a definition.
#[derive(Deserialize)]
struct Definition {
    seeds: u64,
    vary: Vec<(String, Vec<String>)>,
    controller: String,
}

/// Checks `m` (read from `dir`) against its own definition: the hash, and every count and range
/// the definition fixes.
pub(super) fn check_manifest(m: &Manifest, dir: &Path) -> Result<()> {
    let name = dir.display();
    if blake3::hash(m.definition.as_bytes()).to_hex().as_str() != m.definition_blake3 {
        bail!(
            "{name}: manifest.json's definition does not match its hash (the manifest was edited)"
        );
    }
    let def: Definition = match serde_json::from_str(&m.definition) {
        Ok(d) => d,
        Err(e) => bail!("{name}: manifest.json's definition cannot be read: {e}"),
    };
    if def.seeds != m.seeds || def.vary != m.vary || def.controller != m.controller {
        bail!("{name}: manifest.json's seeds, vary or controller differ from its definition");
    }
    let combos = def
        .vary
        .iter()
        .try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len()));
    let total = combos.and_then(|c| c.checked_mul(usize::try_from(def.seeds).ok()?));
    let (Some(combos), Some(total)) = (combos, total) else {
        bail!("{name}: manifest.json's definition has more episodes than can be counted");
    };
    if m.combinations.len() != combos {
        bail!(
            "{name}: manifest.json lists {} combinations, its definition {combos}",
            m.combinations.len()
        );
    }
    if m.combinations != combination_labels(&def.vary) {
        bail!("{name}: manifest.json's combination labels differ from its definition's values");
    }
    if m.total_episodes != total {
        bail!(
            "{name}: manifest.json says {} episodes, its definition {total} ({combos} combinations × {} seeds)",
            m.total_episodes,
            def.seeds
        );
    }
    let (i, k) = (m.shard.index, m.shard.count);
    if k == 0 || i >= k || k > crate::sweep::MAX_SHARDS {
        bail!(
            "{name}: manifest.json names shard {i}/{k}: the index must be below the count, the count at most {}",
            crate::sweep::MAX_SHARDS
        );
    }
    let range = m.shard.range(total);
    if m.episodes != (range.start, range.end) {
        bail!(
            "{name}: manifest.json says shard {i}/{k} holds episodes {}..{}; of {total} episodes it holds {}..{}",
            m.episodes.0,
            m.episodes.1,
            range.start,
            range.end
        );
    }
    Ok(())
}

/// The label (`key=value;…`) and first varied value of every combination of `vary` (values as
/// TOML text), in the sweep's order: the first key varies slowest.
fn combination_labels(vary: &[(String, Vec<String>)]) -> Vec<ComboLabel> {
    let mut combos: Vec<Vec<(&str, &str)>> = vec![Vec::new()];
    for (key, values) in vary {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((key.as_str(), v.as_str()));
                    c
                })
            })
            .collect();
    }
    combos
        .into_iter()
        .map(|c| {
            let label = c
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(";");
            let x = c.first().and_then(|(_, v)| {
                let value: toml::Value = toml::from_str::<toml::Table>(&format!("x = {v}"))
                    .ok()?
                    .remove("x")?;
                value
                    .as_float()
                    .or_else(|| value.as_integer().map(|i| i as f64))
            });
            (label, x)
        })
        .collect()
}

/// A reader that hashes what it reads.
pub(super) struct Hashing<R> {
    pub(super) inner: R,
    pub(super) hasher: blake3::Hasher,
}

impl<R: std::io::Read> std::io::Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
}
