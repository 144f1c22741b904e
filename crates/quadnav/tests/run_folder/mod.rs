//! Runs `quadnav run` from the repository root into a fresh temporary folder and reads what it
//! wrote, for the tests that check the run folder's files against each other.

use std::path::{Path, PathBuf};
use std::process::Command;

/// `quadnav run SCENARIO --out DIR EXTRA…` into a new temporary `DIR` named after `tag` (removed
/// first); asserts the run succeeded. `extra` may name files in `DIR` with `{dir}`.
pub fn run(scenario: &str, tag: &str, extra: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quadnav-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let shown = dir.display().to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
        .args(["run", scenario, "--out"])
        .arg(&dir)
        .args(extra.iter().map(|a| a.replace("{dir}", &shown)))
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// The lines of `mpc.jsonl`, one JSON object each.
pub fn mpc_ticks(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("mpc.jsonl"))
        .expect("mpc.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect()
}
