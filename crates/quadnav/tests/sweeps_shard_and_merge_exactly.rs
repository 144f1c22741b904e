//! A sweep split into shards and merged equals the same sweep on one machine (timing columns
//! aside), and the merge refuses what does not belong together.

use std::path::{Path, PathBuf};
use std::process::Command;

fn quadnav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quadnav"))
}

fn corridor() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml")
}

fn run(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().expect("quadnav runs");
    assert!(
        out.status.success(),
        "{:?} failed: {}",
        cmd,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn sweep(dir: &Path, seeds: &str, shard: Option<&str>) {
    let mut cmd = quadnav();
    cmd.args(["sweep"])
        .arg(corridor())
        .args([
            "--seeds",
            seeds,
            "--vary",
            "planner.rrt.step=0.3,0.6",
            "--quiet",
            "--force",
        ])
        .arg("--out")
        .arg(dir);
    if let Some(s) = shard {
        cmd.args(["--shard", s]);
    }
    run(&mut cmd);
}

/// `episodes.csv` without its timing columns.
fn episodes(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("episodes.csv")).expect("episodes.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let timing = ["solve_median_ms", "solve_p99_ms", "solve_max_ms", "plan_ms"];
    lines
        .map(|l| {
            l.split(',')
                .zip(&header)
                .filter(|(_, h)| !timing.contains(h))
                .map(|(v, _)| v.to_string())
                .collect()
        })
        .collect()
}

/// `summary.json` without its timing fields.
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let o = v.as_object_mut().expect("object");
    o.remove("wall_time_s");
    for c in o["combinations"].as_array_mut().expect("combinations") {
        let c = c.as_object_mut().expect("combination");
        c.remove("solve_median_ms");
        c.remove("solve_p99_max_ms");
    }
    v
}

fn merge(out: &Path, shards: &[&Path]) -> std::process::Output {
    let mut cmd = quadnav();
    cmd.arg("sweep-merge")
        .args(shards)
        .arg("--out")
        .arg(out)
        .arg("--force");
    cmd.output().expect("quadnav runs")
}

#[test]
fn shards_merge_into_the_single_machine_sweep_and_mismatches_are_refused() {
    let tmp = std::env::temp_dir().join(format!("quadnav-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp");
    let single = tmp.join("single");
    sweep(&single, "4", None);
    let shards: Vec<PathBuf> = (0..3).map(|i| tmp.join(format!("shard{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        sweep(d, "4", Some(&format!("{i}/3")));
    }
    let refs: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
    // Any order of the folders.
    let merged = tmp.join("merged");
    let out = merge(&merged, &[refs[2], refs[0], refs[1]]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(episodes(&single), episodes(&merged));
    assert_eq!(episodes(&merged).len(), 8);
    assert_eq!(summary(&single), summary(&merged));
    let png = |d: &Path| std::fs::read(d.join("sweep.png")).expect("sweep.png");
    assert_eq!(png(&single), png(&merged));

    let refused = |out: std::process::Output, needle: &str| {
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "expected `{needle}` in: {err}");
    };
    refused(merge(&tmp.join("m1"), &[refs[0], refs[2]]), "1/3 missing");
    refused(
        merge(&tmp.join("m2"), &[refs[0], refs[1], refs[1], refs[2]]),
        "given twice",
    );
    // A shard of another definition (more seeds per combination).
    let other = tmp.join("other");
    sweep(&other, "5", Some("1/3"));
    refused(
        merge(&tmp.join("m3"), &[refs[0], &other, refs[2]]),
        "different sweep definitions",
    );
    // A killed shard: no manifest.
    let killed = tmp.join("killed");
    std::fs::create_dir_all(&killed).expect("dir");
    std::fs::copy(shards[1].join("rows.csv"), killed.join("rows.csv")).expect("copy");
    refused(
        merge(&tmp.join("m4"), &[refs[0], &killed, refs[2]]),
        "did not finish",
    );
    // A row lost from a shard.
    let text = std::fs::read_to_string(shards[1].join("rows.csv")).expect("rows");
    let mut lines: Vec<&str> = text.lines().collect();
    lines.remove(1);
    std::fs::write(shards[1].join("rows.csv"), lines.join("\n") + "\n").expect("write");
    refused(merge(&tmp.join("m5"), &refs), "missing or repeated");
    // The shard, run again alone, makes the merge whole again.
    sweep(&shards[1], "4", Some("1/3"));
    let out = merge(&tmp.join("m6"), &refs);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(episodes(&tmp.join("m6")), episodes(&single));
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn bad_shard_arguments_are_usage_errors() {
    for bad in ["3/3", "1/0", "a/2", "2"] {
        let out = quadnav()
            .arg("sweep")
            .arg(corridor())
            .args(["--seeds", "1", "--quiet", "--shard", bad, "--out"])
            .arg(std::env::temp_dir().join("quadnav-bad-shard"))
            .output()
            .expect("runs");
        assert_eq!(out.status.code(), Some(2), "--shard {bad}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("--shard"));
    }
}

#[test]
fn the_slurm_array_scripts_run_as_a_loop_merge_into_the_single_sweep() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let tmp = std::env::temp_dir().join(format!("quadnav-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp");
    let single = tmp.join("single");
    sweep(&single, "3", None);
    let out = tmp.join("array");
    let k = 4;
    // What Slurm does for `sbatch --array=0-3`: each task with its id, then the merge job.
    for i in 0..k {
        run(Command::new("bash")
            .arg(root.join("examples/slurm/sweep_array.sbatch"))
            .env("QUADNAV", env!("CARGO_BIN_EXE_quadnav"))
            .env("SCENARIO", corridor())
            .env("SEEDS", "3")
            .env("VARY", "planner.rrt.step=0.3,0.6")
            .env("OUT", &out)
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", k.to_string())
            .env("SLURM_CPUS_PER_TASK", "1"));
    }
    run(Command::new("bash")
        .arg(root.join("examples/slurm/merge.sbatch"))
        .env("QUADNAV", env!("CARGO_BIN_EXE_quadnav"))
        .env("OUT", &out));
    let merged = out.join("merged");
    assert_eq!(episodes(&single), episodes(&merged));
    assert_eq!(summary(&single), summary(&merged));
    let _ = std::fs::remove_dir_all(&tmp);
}
