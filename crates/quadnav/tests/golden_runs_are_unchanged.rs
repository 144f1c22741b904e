//! The behaviour pin: every shipped scenario flown by `quadnav run`, and a 20-seed sweep of the
//! corridor and of the crowd, give exactly the files pinned in `tests/golden/runs.json`.
//!
//! What is compared: `trajectory.csv` with the `solve_ms` column blanked, `metrics.json` without
//! its wall-clock figures (solve-time statistics, plan and flight wall times, the real-time
//! factor, replan wall times) and without the version and the file path, and the sweep's
//! `rows.csv` without its timing columns. Each is pinned by its BLAKE3 hash, with a few plain
//! figures beside it so that a failure says what moved.
//!
//! Re-pin (only for a deliberate change of behaviour, said in the commit):
//! `QUADNAV_BLESS=1 cargo test --release -p quadnav --test golden_runs_are_unchanged`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;
use std::sync::Mutex;

use serde_json::Value;

use shipped::root;

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/runs.json")
}

fn blessing() -> bool {
    std::env::var_os("QUADNAV_BLESS").is_some_and(|v| v == "1")
}

/// One test's pinned entry; blessing writes all entries of the file together.
static BLESSED: Mutex<()> = Mutex::new(());

fn out_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("golden-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn quadnav(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("quadnav starts");
    assert!(
        out.status.success(),
        "quadnav {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Keys of `metrics.json` that are wall-clock readings, versions or paths, at any depth.
const WALL_KEYS: &[&str] = &[
    "quadnav_version",
    "scenario_file",
    "wall_time_s",
    "wall_s",
    "time_s",
    "solve_time",
    "mean_ms",
    "median_ms",
    "p99_ms",
    "max_ms",
];

fn strip(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|k, _| !WALL_KEYS.contains(&k.as_str()));
            m.values_mut().for_each(strip);
        }
        Value::Array(a) => a.iter_mut().for_each(strip),
        _ => {}
    }
}

/// A CSV with the named columns blanked.
fn blank_columns(text: &str, columns: &[&str]) -> String {
    let mut lines = text.lines();
    let header = lines.next().expect("a header");
    let names: Vec<&str> = header.split(',').collect();
    for c in columns {
        assert!(names.contains(c), "column {c} is not in {header}");
    }
    let blank: Vec<bool> = names.iter().map(|n| columns.contains(n)).collect();
    let mut out = String::with_capacity(text.len());
    out.push_str(header);
    out.push('\n');
    for line in lines {
        // No field of these files holds a comma.
        let row: Vec<&str> = line
            .split(',')
            .enumerate()
            .map(|(i, f)| if blank.get(i) == Some(&true) { "" } else { f })
            .collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

fn hash(text: &str) -> String {
    blake3::hash(text.as_bytes()).to_hex().to_string()
}

/// Compares `entry` with the pinned one of `name` (or pins it when blessing).
fn check(name: &str, entry: Value) {
    let _guard = BLESSED.lock().unwrap_or_else(|e| e.into_inner());
    let path = golden_path();
    let mut all: BTreeMap<String, Value> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    if blessing() {
        all.insert(name.to_string(), entry);
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("golden dir");
        let text = serde_json::to_string_pretty(&all).expect("json");
        std::fs::write(&path, text + "\n").expect("golden file written");
        return;
    }
    let pinned = all.get(name).unwrap_or_else(|| {
        panic!(
            "{name} is not pinned in {}; pin it with QUADNAV_BLESS=1",
            path.display()
        )
    });
    assert_eq!(
        &entry,
        pinned,
        "{name} flies differently from its pin in {}",
        path.display()
    );
}

fn run_scenario(stem: &str) {
    let dir = out_dir(stem);
    let scenario = format!("scenarios/{stem}.toml");
    let dir_s = dir.to_str().expect("utf-8 path");
    quadnav(&["run", &scenario, "--out", dir_s, "--force"]);
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let csv = blank_columns(&csv, &["solve_ms"]);
    let metrics: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("metrics.json")).expect("metrics.json"),
    )
    .expect("metrics.json parses");
    let mut stripped = metrics.clone();
    strip(&mut stripped);
    let m = &metrics["metrics"];
    let entry = serde_json::json!({
        "outcome": metrics["outcome"]["kind"],
        "rmse_m": m["rmse_m"],
        "collisions": m["collisions"],
        "rows": csv.lines().count() - 1,
        "trajectory_csv": hash(&csv),
        "metrics_json": hash(&serde_json::to_string(&stripped).expect("json")),
    });
    let _ = std::fs::remove_dir_all(&dir);
    check(stem, entry);
}

fn sweep(stem: &str) {
    let dir = out_dir(&format!("sweep-{stem}"));
    let scenario = format!("scenarios/{stem}.toml");
    let dir_s = dir.to_str().expect("utf-8 path");
    quadnav(&[
        "sweep", &scenario, "--seeds", "20", "--out", dir_s, "--force", "--quiet",
    ]);
    let rows = std::fs::read_to_string(dir.join("rows.csv")).expect("rows.csv");
    let rows = blank_columns(
        &rows,
        &["solve_median_ms", "solve_p99_ms", "solve_max_ms", "plan_ms"],
    );
    let successes = rows
        .lines()
        .skip(1)
        .filter(|l| l.contains("reached goal") || l.contains("reached_goal"))
        .count();
    let entry = serde_json::json!({
        "episodes": rows.lines().count() - 1,
        "reached_goal": successes,
        "rows_csv": hash(&rows),
    });
    let _ = std::fs::remove_dir_all(&dir);
    check(&format!("sweep {stem} 20 seeds"), entry);
}

#[macro_use]
mod shipped;

#[test]
fn every_shipped_scenario_is_pinned() {
    shipped::assert_listed();
    assert!(golden_path().exists() || blessing());
}

macro_rules! golden {
    ($($name:ident),*) => {$(
        #[test]
        fn $name() {
            run_scenario(stringify!($name));
        }
    )*};
}

shipped_scenarios!(golden);

#[test]
fn sweep_corridor() {
    sweep("corridor");
}

#[test]
fn sweep_crowd() {
    sweep("crowd");
}
