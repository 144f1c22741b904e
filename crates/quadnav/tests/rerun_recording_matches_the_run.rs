//! `quadnav run … --rrd FILE` (feature `rerun`) writes a recording that rerun's own decoder reads
//! back (the chunk store the viewer loads files into), with the entities and counts of the run:
//! one drone pose per control step, one MPC prediction per MPC tick, and the values of
//! `trajectory.csv` and `mpc.jsonl`: the first predicted state is the measured state of that
//! tick, and every recorded half-space holds up to its slack at the predicted position it was
//! imposed on.
#![cfg(feature = "rerun")]

mod run_folder;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use rerun::log::Chunk;
use rerun::{ChunkStore, ChunkStoreConfig, TimelineName};

/// Every chunk of the recording, by entity path.
/// Slack of the half-space check beyond the solver's own 1e-6: `mpc.jsonl` (and so the
/// recording) rounds b, the slack and every coordinate of p to 1/LOG_SCALE (√3 ≈ 1.7321 for nᵀp).
const HALF_SPACE_TOL: f64 = 1e-6 + (1.0 + 1.0 + 1.7321) * 0.5 / quadnav::runner::LOG_SCALE;

fn chunks(rrd: &Path) -> BTreeMap<String, Vec<std::sync::Arc<Chunk>>> {
    let mut file = std::fs::File::open(rrd).expect("the .rrd exists");
    let stores = ChunkStore::from_rrd_reader(&ChunkStoreConfig::ALL_DISABLED, &mut file)
        .expect("rerun decodes the file");
    assert_eq!(stores.len(), 1, "one recording");
    let mut out: BTreeMap<String, Vec<_>> = BTreeMap::new();
    for store in stores.values() {
        for c in store.iter_physical_chunks() {
            out.entry(c.entity_path().to_string())
                .or_default()
                .push(c.clone());
        }
    }
    out
}

/// The rows (simulated time in s, values) of component `field` of an entity, in time order.
fn rows(chunks: &[std::sync::Arc<Chunk>], field: &str) -> Vec<(f64, Vec<f64>)> {
    let timeline = TimelineName::from_static_str("sim_time");
    let mut out = Vec::new();
    for c in chunks {
        let Some(id) = c.components().keys().find(|k| k.as_str() == field).copied() else {
            continue;
        };
        let times = c.iter_component_indices(timeline, id).map(|(t, _)| t);
        let values = c.iter_slices::<f64>(id);
        for (t, v) in times.zip(values) {
            out.push((t.as_i64() as f64 * 1e-9, v.to_vec()));
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// Rows of a component of any type (counted, not read).
fn row_count(chunks: &[std::sync::Arc<Chunk>], field: &str) -> usize {
    chunks
        .iter()
        .filter_map(|c| {
            let id = c.components().keys().find(|k| k.as_str() == field)?;
            Some(
                c.iter_component_indices(TimelineName::from_static_str("sim_time"), *id)
                    .count(),
            )
        })
        .sum()
}

fn trajectory(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|f| f.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn corridor_recording_matches_the_run() {
    let dir = run_folder::run(
        "scenarios/corridor.toml",
        "rrd-corridor",
        &["--rrd", "{dir}/run.rrd"],
    );
    let all = chunks(&dir.join("run.rrd"));
    let (header, traj) = trajectory(&dir);
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("column {name}"))
    };
    let ticks = run_folder::mpc_ticks(&dir);
    let world: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("world.json")).expect("world.json"))
            .expect("json");

    // The entities a user scrubs through.
    for path in [
        "/world/bounds",
        "/world/start",
        "/world/goal",
        "/plan/raw",
        "/plan/shortcut",
        "/plan/smoothed",
        "/plan/tree",
        "/flown",
        "/reference",
        "/drone",
        "/drone/body",
        "/drone/arms",
        "/mpc/prediction",
        "/mpc/prediction/states",
        "/mpc/half_spaces/data",
        "/mpc/half_spaces/patches",
        "/plots/tracking_error_m",
        "/plots/solve_time_ms",
        "/plots/clearance/clearance_m",
        "/plots/rpm/motor_0",
    ] {
        assert!(
            all.contains_key(path),
            "{path} missing; have {:?}",
            all.keys()
        );
    }
    // Every obstacle under its name: fixed ones under world/static, the students under
    // world/moving, each with one shape per step.
    let obstacles = world["obstacles"].as_array().expect("obstacles");
    assert!(!obstacles.is_empty());
    for o in obstacles {
        let name = o["name"].as_str().expect("name");
        let moving = o["motion"]["type"].as_str() != Some("fixed");
        let path = if moving {
            format!("/world/moving/{name}")
        } else {
            format!("/world/static/{name}")
        };
        assert!(all.contains_key(&path), "{path} missing");
        if moving {
            let shapes = row_count(&all[&path], "Cylinders3D:centers")
                + row_count(&all[&path], "Boxes3D:centers")
                + row_count(&all[&path], "Ellipsoids3D:centers");
            assert_eq!(shapes, traj.len(), "{name}: one shape per step");
        }
    }

    // One pose per control step, at the trajectory's positions.
    let n_poses = row_count(&all["/drone"], "Transform3D:translation");
    assert_eq!(n_poses, traj.len(), "one pose per step");
    // One prediction per MPC tick.
    let states = rows(&all["/mpc/prediction/states"], "states_x_y_z_vx_vy_vz");
    assert_eq!(states.len(), ticks.len(), "one prediction per MPC tick");
    assert_eq!(
        row_count(&all["/mpc/prediction"], "Points3D:positions"),
        ticks.len()
    );
    let hs_rows = |f: &str| rows(&all["/mpc/half_spaces/data"], f);
    let (stage, nx, ny, nz, b, slack) = (
        row_count(&all["/mpc/half_spaces/data"], "stage"),
        hs_rows("nx"),
        hs_rows("ny"),
        hs_rows("nz"),
        hs_rows("b"),
        hs_rows("slack"),
    );
    assert_eq!(stage, ticks.len(), "one half-space record per MPC tick");
    assert_eq!(b.len(), ticks.len());

    let mut imposed = 0usize;
    let mut tightest = f64::INFINITY;
    for (i, tick) in ticks.iter().enumerate() {
        let t = tick["t"].as_f64().expect("t");
        let (t_rec, x) = &states[i];
        assert!(
            (t - t_rec).abs() < 1e-6,
            "tick {i}: {t} vs recorded {t_rec}"
        );
        // The recorded plan is mpc.jsonl's, number for number.
        let logged: Vec<f64> = tick["states"]
            .as_array()
            .expect("states")
            .iter()
            .flat_map(|s| s.as_array().expect("state").iter())
            .map(|v| v.as_f64().expect("number"))
            .collect();
        assert_eq!(x, &logged, "tick {i}: recorded plan differs from mpc.jsonl");
        // Stage 0 is the measured state of that step.
        let row = &traj[i];
        assert!((row[col("t")] - t).abs() < 1e-6);
        for (k, c) in ["x", "y", "z", "vx", "vy", "vz"].iter().enumerate() {
            assert!(
                (x[k] - row[col(c)]).abs() < 2e-6,
                "t {t}: stage 0 {c} {} vs trajectory {}",
                x[k],
                row[col(c)]
            );
        }
        // Every recorded half-space holds at its stage's predicted position up to its slack.
        let logged_hs = tick["half_spaces"].as_array().expect("half_spaces");
        assert_eq!(b[i].1.len(), logged_hs.len(), "tick {i}: half-space count");
        let stages: Vec<u64> = logged_hs
            .iter()
            .map(|h| h[0].as_u64().expect("stage"))
            .collect();
        for j in 0..b[i].1.len() {
            let k = stages[j] as usize;
            let p = &x[6 * k..6 * k + 3];
            let n = [nx[i].1[j], ny[i].1[j], nz[i].1[j]];
            let s = slack[i].1[j];
            let margin = n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - (b[i].1[j] - s);
            assert!(
                margin >= -HALF_SPACE_TOL,
                "tick {i} half-space {j}: nᵀp − (b − slack) = {margin}"
            );
            assert_eq!(b[i].1[j], logged_hs[j][5].as_f64().expect("b"));
            tightest = tightest.min(margin);
            imposed += 1;
        }
    }
    // The corridor's students and walls are near enough to be constrained, and some
    // constraint is active (the check above is not vacuous).
    assert!(imposed > 1000, "only {imposed} half-spaces recorded");
    assert!(
        tightest < 1e-3,
        "no active half-space (tightest {tightest})"
    );

    // The viewer's own loader accepts it (CI points QUADNAV_RERUN_CLI at the `rerun` of the
    // pinned rerun-sdk; without it this last check is not run).
    if let Ok(cli) = std::env::var("QUADNAV_RERUN_CLI") {
        let out = Command::new(&cli)
            .args(["rrd", "verify"])
            .arg(dir.join("run.rrd"))
            .output()
            .unwrap_or_else(|e| panic!("running {cli}: {e}"));
        assert!(
            out.status.success(),
            "rerun rrd verify: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
