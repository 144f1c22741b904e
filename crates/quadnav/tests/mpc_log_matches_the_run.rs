//! `mpc.jsonl` (one line per MPC tick) agrees with the run it logs: one line per control step of
//! `trajectory.csv`, the first predicted state is the state the MPC was given at that tick (the
//! truth, or the estimate when the drone flies on one), and every logged half-space holds on the
//! predicted position it was imposed on up to its slack.
//!
//! Both files come out of one recorder, so beyond their agreement the log is checked against
//! facts it cannot satisfy unless it is the controller's own plan: consecutive stages obey the
//! MPC's prediction model (forward Euler, p_{k+1} = p_k + dt·v_k) to rounding, and, where the
//! cascade flies the MPC's first input unchanged (the truth-fed run), the roll and pitch that
//! the plan's first step implies are the attitude commanded at that step.

mod run_folder;

use std::path::Path;

/// The MPC's stage spacing, s: both scenarios leave `controller.mpc.rate_hz` at its default of
/// 48 Hz (the ticks' spacing is checked against it).
const DT: f64 = 1.0 / 48.0;
/// `world.gravity` of both scenarios, m/s².
const G: f64 = 9.8;
/// Largest residual of the model between logged stages, m: the solver's states are the exact
/// rollout of its inputs (a fallback plan is rolled out too), so only the log's rounding
/// remains: p_{k+1}, p_k and dt·v_k each within half a step of 1/LOG_SCALE.
const MODEL_TOL: f64 = (2.0 + DT) * 0.5 / quadnav::runner::LOG_SCALE + 1e-12;
/// The flown attitude against the one the plan's first step implies, rad: trajectory.csv's six
/// decimals, and the two logged velocities (each within half a step of 1/LOG_SCALE) divided by
/// g·dt.
const ATTITUDE_TOL: f64 = 2e-6 + 1.0 / (quadnav::runner::LOG_SCALE * G * DT);
/// Slack of the half-space check beyond the solver's own 1e-6: b, the slack and nᵀp each
/// rounded in the log (b and the slack to 1/LOG_SCALE, p to 1/LOG_SCALE per axis: √3 ≈ 1.7321).
const HALF_SPACE_TOL: f64 = 1e-6 + (1.0 + 1.0 + 1.7321) * 0.5 / quadnav::runner::LOG_SCALE;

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

/// `flies_first_input`: the cascade flies the MPC's first input as it is (no disturbance
/// cancellation, no reactive layer), so the commanded roll and pitch are that input's.
fn check(
    scenario: &str,
    tag: &str,
    columns: [&str; 3],
    with_velocity: bool,
    flies_first_input: bool,
) {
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
    let mut last_t: Option<f64> = None;
    for (tick, row) in ticks.iter().zip(&rows) {
        let t = tick["t"].as_f64().expect("t");
        let t_row: f64 = row[col("t")].parse().expect("t");
        assert!((t - t_row).abs() < 1e-6, "tick at {t}, row at {t_row}");
        if let Some(last) = last_t {
            assert!((t - last - DT).abs() < 1e-9, "ticks at {last} and {t}");
        }
        last_t = Some(t);
        let states = tick["states"].as_array().expect("states");
        assert_eq!(states.len(), 49, "stages 0..=48");
        let plan: Vec<[f64; 6]> = states
            .iter()
            .map(|s| {
                let s = s.as_array().expect("state");
                assert_eq!(s.len(), 6, "t {t}: [x, y, z, vx, vy, vz]");
                std::array::from_fn(|i| s[i].as_f64().expect("number"))
            })
            .collect();
        // The MPC's model between every two stages: the position rows (the velocity rows carry
        // the inputs, which the log leaves out).
        for k in 0..48 {
            for i in 0..3 {
                let r = plan[k + 1][i] - plan[k][i] - DT * plan[k][3 + i];
                assert!(
                    r.abs() < MODEL_TOL,
                    "t {t}: stage {k} → {}: p{i} off the model by {r:e} m",
                    k + 1
                );
            }
        }
        if flies_first_input {
            // The model's velocity rows, v_x += g·dt·θ and v_y −= g·dt·φ, give the first input's
            // world-frame roll and pitch; trajectory.csv has them from the command flown.
            let roll = -(plan[1][4] - plan[0][4]) / (G * DT);
            let pitch = (plan[1][3] - plan[0][3]) / (G * DT);
            for (c, v) in [("cmd_roll", roll), ("cmd_pitch", pitch)] {
                let cmd: f64 = row[col(c)].parse().expect("number");
                assert!(
                    (cmd - v).abs() < ATTITUDE_TOL,
                    "t {t}: {c} {cmd} flown, the plan's first step implies {v}"
                );
            }
        }
        let s0 = plan[0];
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
                np >= b - slack - HALF_SPACE_TOL,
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
    check(
        "scenarios/corridor.toml",
        "truth",
        ["x", "y", "z"],
        true,
        true,
    );
}

#[test]
fn the_mpc_log_starts_from_the_estimate_on_estimates() {
    check(
        "scenarios/corridor_mocap.toml",
        "estimate",
        ["est_x", "est_y", "est_z"],
        false,
        // Its disturbance cancellation (`disturbance_tau`) shifts the input flown.
        false,
    );
}
