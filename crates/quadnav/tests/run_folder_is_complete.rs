//! `quadnav run` leaves the run folder of SPEC §8 and never overwrites one silently.

use std::path::PathBuf;
use std::process::Command;

fn quadnav(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
        .args(args)
        .output()
        .expect("binary runs")
}

#[test]
fn run_writes_every_artifact_and_keeps_old_folders() {
    let dir = std::env::temp_dir().join(format!("quadnav-run-folder-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().into_owned();
    let out = quadnav(&[
        "run",
        "scenarios/corridor.toml",
        "--controller",
        "pid-vel",
        "--out",
        &d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("tracking RMSE") && stdout.contains("collisions"),
        "{stdout}"
    );
    for f in [
        "scenario.toml",
        "world.json",
        "metrics.json",
        "trajectory.csv",
        "plan.png",
        "tracking.png",
        "clearance.png",
        "xy.png",
    ] {
        let p = dir.join(f);
        assert!(
            p.is_file() && std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0) > 100,
            "{f} missing or empty"
        );
    }
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).expect("reads"))
            .expect("json");
    assert!(metrics["metrics"]["rmse_m"].as_f64().is_some());
    assert_eq!(
        metrics["metrics"]["smoothness_definitions"]
            .as_array()
            .map(|a| a.len()),
        Some(2)
    );
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("reads");
    // pid-vel has no obstacle avoidance: it flies until it meets student_1 (about 8 s, 48 rows/s).
    assert_eq!(metrics["outcome"]["kind"], "collision");
    assert_eq!(metrics["collisions"][0]["obstacle"], "student_1");
    let rows = csv.lines().count();
    assert!(rows > 48 * 5, "{rows} rows");
    // The resolved scenario is itself a valid scenario, runnable from the run folder.
    let resolved = std::fs::read_to_string(dir.join("scenario.toml")).expect("reads");
    assert!(resolved.contains("student_1"));
    let check = quadnav(&["check", &dir.join("scenario.toml").to_string_lossy()]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );

    // A second run does not overwrite the first.
    let out = quadnav(&[
        "run",
        "scenarios/corridor.toml",
        "--controller",
        "pid-vel",
        "--out",
        &d,
    ]);
    assert!(out.status.success());
    assert!(PathBuf::from(format!("{d}-2"))
        .join("metrics.json")
        .is_file());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(format!("{d}-2"));
}

#[test]
fn world_json_describes_every_obstacle() {
    let out = quadnav(&["world", "scenarios/corridor.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let names: Vec<&str> = v["obstacles"]
        .as_array()
        .expect("array")
        .iter()
        .filter_map(|o| o["name"].as_str())
        .collect();
    assert_eq!(
        names,
        [
            "wall_left",
            "wall_right",
            "table_1",
            "table_2",
            "table_3",
            "student_1",
            "student_2"
        ]
    );
    let s1 = &v["obstacles"][5];
    assert_eq!(s1["motion"]["type"], "ping_pong");
    assert_eq!(s1["motion"]["s0"], 0.7);
    assert_eq!(v["obstacles"][2]["aabb_t0"]["max"][2], 0.75);
}

#[test]
fn check_prints_the_resolved_world() {
    let out = quadnav(&["check", "scenarios/corridor.toml"]);
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("7 (5 static, 2 moving or appearing)")
            && s.contains("table_3")
            && s.contains("14468.4"),
        "{s}"
    );
}

#[test]
fn the_built_in_corridor_fixture_is_the_shipped_scenario() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scn = quadnav::Scenario::load(&root.join("scenarios/corridor.toml")).expect("loads");
    let fixture = quadnav_core::fixtures::corridor();
    assert_eq!(scn.world.obstacles(), fixture.obstacles());
    assert_eq!(scn.world.bounds(), fixture.bounds());
    assert_eq!(scn.world.gravity(), fixture.gravity());
}
