//! `mpc.jsonl` (one line per MPC tick) agrees with the run it logs: one line per control step of
//! `trajectory.csv`, the first predicted state is the state the MPC was given at that tick (the
//! truth, or the estimate when the drone flies on one), and every logged half-space holds on the
//! predicted position it was imposed on up to its slack.

mod run_folder;

use std::path::Path;

/// trajectory.csv as (header, rows of fields).
fn trajectory(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn check(scenario: &str, tag: &str, columns: [&str; 3], with_velocity: bool) {
    let dir = run_folder::run(scenario, &format!("mpc-log-{tag}"), &[]);
    let (header, rows) = trajectory(&dir);
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("column {name}"))
    };
    let ticks = run_folder::mpc_ticks(&dir);
    // The MPC runs at the control rate: one tick per trajectory row.
    assert_eq!(ticks.len(), rows.len());
    let mut checked = 0usize;
    for (tick, row) in ticks.iter().zip(&rows) {
        let t = tick["t"].as_f64().expect("t");
        let t_row: f64 = row[col("t")].parse().expect("t");
        assert!((t - t_row).abs() < 1e-6, "tick at {t}, row at {t_row}");
        let states = tick["states"].as_array().expect("states");
        assert_eq!(states.len(), 49, "stages 0..=48");
        let s0: Vec<f64> = states[0]
            .as_array()
            .expect("state")
            .iter()
            .map(|v| v.as_f64().expect("number"))
            .collect();
        for (k, c) in columns.iter().enumerate() {
            let v: f64 = row[col(c)].parse().expect("number");
            assert!((s0[k] - v).abs() < 2e-6, "t {t}: {c} {v} vs {}", s0[k]);
        }
        if with_velocity {
            for (k, c) in ["vx", "vy", "vz"].iter().enumerate() {
                let v: f64 = row[col(c)].parse().expect("number");
                assert!((s0[3 + k] - v).abs() < 2e-6, "t {t}: {c}");
            }
        }
        let status = tick["status"].as_str().expect("status");
        if status != "solved" && status != "almost_solved" {
            continue;
        }
        for h in tick["half_spaces"].as_array().expect("half_spaces") {
            let h = h.as_array().expect("row");
            let k = h[0].as_u64().expect("stage") as usize;
            assert!(h[1].as_str().is_some_and(|n| !n.is_empty()));
            let n = [h[2].as_f64(), h[3].as_f64(), h[4].as_f64()].map(|v| v.expect("normal"));
            let (b, slack) = (h[5].as_f64().expect("b"), h[6].as_f64().expect("slack"));
            let p = states[k].as_array().expect("state");
            let np: f64 = (0..3).map(|i| n[i] * p[i].as_f64().expect("p")).sum();
            assert!(
                np >= b - slack - 1e-6,
                "t {t} stage {k} `{}`: nᵀp {np} < b {b} − slack {slack}",
                h[1]
            );
            checked += 1;
        }
    }
    // The corridor's tables and students are near the path: half-spaces were imposed.
    assert!(checked > 1000, "{checked} half-spaces checked");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_mpc_log_matches_a_truth_fed_run() {
    check("scenarios/corridor.toml", "truth", ["x", "y", "z"], true);
}

#[test]
fn the_mpc_log_starts_from_the_estimate_on_estimates() {
    check(
        "scenarios/corridor_mocap.toml",
        "estimate",
        ["est_x", "est_y", "est_z"],
        false,
    );
}
