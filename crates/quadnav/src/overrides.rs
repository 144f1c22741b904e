//! `--set KEY=VALUE` and `--vary KEY=V1,V2,…`: values read as TOML and written into a
//! scenario's table by dotted key before it is validated, and the crossed combinations of a sweep.

use std::path::Path;

use anyhow::{Context, Result};

use quadnav_core::limits::MAX_VARY_VALUES;

use crate::error::usage;
use crate::scenario::Scenario;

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

/// One `--vary KEY=V1,V2,...` option.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// Dotted key into the scenario file, e.g. `planner.rrt.step`.
    pub key: String,
    /// Values, as TOML values.
    pub values: Vec<toml::Value>,
}

/// `text` split at the commas outside brackets, braces and quotes (`[1,2],[3,4]` is two values).
pub(crate) fn split_values(text: &str) -> Vec<&str> {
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
            match toml::from_str::<toml::Table>(&format!("x = {v}")) {
                Ok(mut t) => Ok(t
                    .remove("x")
                    .unwrap_or_else(|| toml::Value::String(v.into()))),
                // A bare word is a string (`astar`); what opens an array, a table or a quoted
                // string must be one, whole.
                Err(e) if v.starts_with(['[', '{', '"', '\'']) => Err(usage(format!(
                    "`{key}={v}`: not a TOML value ({})",
                    e.message().trim().replace('\n', ": ")
                ))),
                Err(_) => Ok(toml::Value::String(v.to_string())),
            }
        })
        .collect::<Result<Vec<_>>>()?;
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

/// The crossed combinations of the varied values, in sweep order (the first key slowest).
pub(crate) fn crossed(vary: &[Vary]) -> Vec<Vec<(String, toml::Value)>> {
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
pub(crate) fn combo_scenario(path: &Path, vary: &[Vary], combo: usize) -> Result<Scenario> {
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

/// Parses every `--vary KEY=V1,V2,...`.
pub fn parse_varies(vary: &[String]) -> Result<Vec<Vary>> {
    vary.iter().map(|v| parse_vary(v)).collect()
}
