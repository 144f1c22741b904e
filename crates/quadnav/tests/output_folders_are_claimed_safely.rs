//! Output folders: parallel commands aimed at one `--out` each get their own folder, a trailing
//! `/` names the same folder, `--force` leaves no stale output from an earlier run (and deletes
//! nothing else), and `world --out` does not overwrite a file without `--force`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn quadnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
        .args(args)
        .output()
        .expect("binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadnav-out-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

fn run_figure8(out: &Path, extra: &[&str]) -> Output {
    let o = out.display().to_string();
    let mut args = vec![
        "run",
        "scenarios/figure8.toml",
        "--controller",
        "pid",
        "--out",
        &o,
    ];
    args.extend_from_slice(extra);
    quadnav(&args)
}

#[test]
fn parallel_runs_to_one_folder_each_get_their_own() {
    let base = scratch("parallel");
    let out = base.join("run");
    let o = out.display().to_string();
    let children: Vec<_> = (0..4)
        .map(|_| {
            Command::new(env!("CARGO_BIN_EXE_quadnav"))
                .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
                .args([
                    "run",
                    "scenarios/figure8.toml",
                    "--controller",
                    "pid",
                    "--out",
                    &o,
                ])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .expect("spawns")
        })
        .collect();
    for mut c in children {
        assert!(c.wait().expect("waits").success());
    }
    let mut folders: Vec<String> = std::fs::read_dir(&base)
        .expect("lists")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    folders.sort();
    assert_eq!(folders, ["run", "run-2", "run-3", "run-4"]);
    for f in &folders {
        assert!(base.join(f).join("metrics.json").is_file(), "{f}");
    }
}

#[test]
fn a_trailing_slash_names_the_same_folder() {
    let base = scratch("slash");
    let out = base.join("run");
    assert!(run_figure8(&out, &[]).status.success());
    let with_slash = format!("{}/", out.display());
    assert!(run_figure8(Path::new(&with_slash), &[]).status.success());
    assert!(base.join("run-2").join("metrics.json").is_file());
    assert!(!out.join("-2").exists(), "made run/-2 inside the folder");
}

#[test]
fn force_removes_stale_output_and_nothing_else() {
    let base = scratch("force");
    let out = base.join("run");
    std::fs::create_dir_all(&out).expect("dir");
    // An earlier planned run left plan.png; the figure-8 has no plan.
    std::fs::write(out.join("plan.png"), b"stale").expect("write");
    std::fs::write(out.join("notes.txt"), b"mine").expect("write");
    let o = run_figure8(&out, &["--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("plan.png").exists(), "stale plan.png kept");
    assert!(out.join("metrics.json").is_file());
    assert_eq!(std::fs::read(out.join("notes.txt")).expect("kept"), b"mine");
}

#[test]
fn world_needs_force_to_overwrite_and_writes_json_without_a_flag() {
    let base = scratch("world");
    let file = base.join("world.json");
    let f = file.display().to_string();
    let o = quadnav(&["world", "scenarios/corridor.toml"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    assert_eq!(v["scenario"], "corridor");
    assert!(quadnav(&["world", "scenarios/corridor.toml", "--out", &f])
        .status
        .success());
    std::fs::write(&file, b"keep me").expect("write");
    let o = quadnav(&["world", "scenarios/corridor.toml", "--out", &f]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read(&file).expect("kept"), b"keep me");
    assert!(
        quadnav(&["world", "scenarios/corridor.toml", "--out", &f, "--force"])
            .status
            .success()
    );
    assert!(std::fs::read_to_string(&file)
        .expect("reads")
        .contains("corridor"));
}

#[test]
fn outputs_that_cannot_be_written_are_bad_input() {
    let base = scratch("blocked");
    let file = base.join("a_file");
    std::fs::write(&file, "x").expect("file");
    let dir = base.join("a_folder");
    std::fs::create_dir_all(&dir).expect("dir");
    let under = file.join("run");
    let under_json = file.join("w.json");
    let cases: [(Vec<&str>, &str); 4] = [
        (
            vec![
                "run",
                "scenarios/figure8.toml",
                "--controller",
                "pid",
                "--out",
                under.to_str().unwrap(),
            ],
            "is a file",
        ),
        (
            vec![
                "world",
                "scenarios/corridor.toml",
                "--out",
                under_json.to_str().unwrap(),
            ],
            "is a file",
        ),
        (
            vec![
                "world",
                "scenarios/corridor.toml",
                "--out",
                dir.to_str().unwrap(),
                "--force",
            ],
            "is a folder",
        ),
        (
            vec![
                "sweep",
                "scenarios/figure8.toml",
                "--seeds",
                "1",
                "--quiet",
                "--out",
                under.to_str().unwrap(),
            ],
            "is a file",
        ),
    ];
    for (args, needle) in cases {
        let out = quadnav(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&base);
}
