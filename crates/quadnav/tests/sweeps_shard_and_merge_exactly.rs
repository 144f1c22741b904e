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

/// Edits `dir/manifest.json` as JSON.
fn edit_manifest(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join("manifest.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("manifest")).expect("json");
    edit(&mut v);
    std::fs::write(&path, serde_json::to_string_pretty(&v).expect("json")).expect("write");
}

/// Copies the files of shard folder `from` into a fresh folder `to`.
fn copy_shard(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).expect("dir");
    for f in ["manifest.json", "rows.csv", "episodes.csv"] {
        std::fs::copy(from.join(f), to.join(f)).expect("copy");
    }
}

#[test]
fn merges_refuse_edited_shards_and_never_write_into_their_inputs() {
    let tmp = std::env::temp_dir().join(format!("quadnav-edited-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp");
    let shards: Vec<PathBuf> = (0..2).map(|i| tmp.join(format!("shard{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        sweep(d, "3", Some(&format!("{i}/2")));
    }
    let refused = |out: std::process::Output, needle: &str| {
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "expected `{needle}` in: {err}");
    };
    let edited = tmp.join("edited");
    let with_edit = |what: &str, edit: &dyn Fn(&Path)| {
        copy_shard(&shards[1], &edited);
        edit(&edited);
        let out = merge(&tmp.join(format!("m-{what}")), &[&shards[0], &edited]);
        assert!(
            !tmp.join(format!("m-{what}")).exists(),
            "{what}: a refused merge left its output"
        );
        out
    };
    // A shard index beyond the count: refused by name, no panic.
    refused(
        with_edit("index", &|d| {
            edit_manifest(d, |m| m["shard"]["index"] = 5.into());
        }),
        "index must be below the count",
    );
    // A shard count no sweep has (with the index and range made to fit it): refused, no
    // allocation of that many shards.
    refused(
        with_edit("count", &|d| {
            edit_manifest(d, |m| {
                m["shard"]["count"] = u64::MAX.into();
                m["shard"]["index"] = 0.into();
                m["episodes"] = serde_json::json!([0, 0]);
            });
        }),
        "the count at most",
    );
    // A row deleted and the episode count edited to match, in both manifests.
    copy_shard(&shards[0], &tmp.join("s0"));
    let s0 = tmp.join("s0");
    for d in [&s0, &edited] {
        if d == &edited {
            copy_shard(&shards[1], &edited);
        }
        edit_manifest(d, |m| {
            m["total_episodes"] = 5.into();
        });
    }
    let text = std::fs::read_to_string(edited.join("rows.csv")).expect("rows");
    let mut lines: Vec<&str> = text.lines().collect();
    lines.pop();
    std::fs::write(edited.join("rows.csv"), lines.join("\n") + "\n").expect("write");
    refused(
        merge(&tmp.join("m-count"), &[&s0, &edited]),
        "its definition 6",
    );
    // One number of the rows changed.
    refused(
        with_edit("rmse", &|d| {
            let text = std::fs::read_to_string(d.join("rows.csv")).expect("rows");
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let mut f: Vec<String> = lines[1].split(',').map(String::from).collect();
            f[6] = "99".into();
            lines[1] = f.join(",");
            std::fs::write(d.join("rows.csv"), lines.join("\n") + "\n").expect("write");
        }),
        "does not hash",
    );
    // The rows cut inside their last number (a shard copied while it was written).
    refused(
        with_edit("cut", &|d| {
            let text = std::fs::read_to_string(d.join("rows.csv")).expect("rows");
            let text = text.trim_end().trim_end_matches("NaN").to_string() + "0.0123";
            std::fs::write(d.join("rows.csv"), &text[..text.len() - 3]).expect("write");
        }),
        "does not hash",
    );
    // A shard folder without its rows is bad input (exit 2), not an I/O failure.
    refused(
        with_edit("norows", &|d| {
            std::fs::remove_file(d.join("rows.csv")).expect("rm");
        }),
        "no rows.csv",
    );
    // --out onto an input is refused, and the input keeps its rows.
    let before = std::fs::read(shards[0].join("rows.csv")).expect("rows");
    refused(
        merge(&shards[0], &[&shards[0], &shards[1]]),
        "one of the shard folders",
    );
    assert_eq!(
        std::fs::read(shards[0].join("rows.csv")).expect("rows"),
        before
    );
    // A refused merge with --force leaves the folder it would have replaced as it was.
    let good = tmp.join("good");
    let out = merge(&good, &[&shards[0], &shards[1]]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged_rows = std::fs::read(good.join("rows.csv")).expect("rows");
    let summary_before = std::fs::read(good.join("summary.json")).expect("summary");
    copy_shard(&shards[1], &edited);
    edit_manifest(&edited, |m| m["shard"]["index"] = 7.into());
    refused(merge(&good, &[&shards[0], &edited]), "index must be below");
    assert_eq!(
        std::fs::read(good.join("rows.csv")).expect("rows"),
        merged_rows
    );
    assert_eq!(
        std::fs::read(good.join("summary.json")).expect("summary"),
        summary_before
    );
    // The merged folder is itself a whole sweep whose rows hash to its manifest.
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(good.join("manifest.json")).expect("manifest"),
    )
    .expect("json");
    assert_eq!(
        m["rows_blake3"].as_str(),
        Some(blake3::hash(&merged_rows).to_hex().as_str())
    );
    let leftovers: Vec<_> = std::fs::read_dir(&tmp)
        .expect("tmp")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("merging"))
        .collect();
    assert!(leftovers.is_empty(), "staging folders left: {leftovers:?}");
    let _ = std::fs::remove_dir_all(&tmp);
}
