//! The fuzz test that stays, for shards and `serve`: mutated shard folders (a manifest's values
//! replaced or deleted, rows cut, bytes changed, lines dropped or repeated) are merged, and
//! hostile request lines — observed obstacles included — are served, all in-process. It asserts:
//! no panic, no hang past the budget; a merge either refuses as bad input (exit code 2) or gives
//! exactly the rows of the untouched shards; every reply is finite, every refused line says why,
//! and the session still serves a sane request afterwards.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc;
use std::sync::OnceLock;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};

/// Wall-clock budget of one case.
const CASE_BUDGET: Duration = Duration::from_secs(60);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `f` on its own thread; a panic or a run past [`CASE_BUDGET`] fails the case.
fn bounded<T: Send + 'static>(
    shown: String,
    f: impl FnOnce() -> Result<T, String> + Send + 'static,
) -> Result<T, TestCaseError> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(CASE_BUDGET) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(TestCaseError::fail(format!("{shown}: {e}"))),
        Err(mpsc::RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!(
            "{shown}: still running after {CASE_BUDGET:?}"
        ))),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            Err(TestCaseError::fail(format!("{shown}: panicked")))
        }
    }
}

/// Two shards of a small sweep and their merge, made once: (shard folders, merged rows.csv).
fn shards() -> &'static (Vec<PathBuf>, Vec<u8>) {
    static SHARDS: OnceLock<(Vec<PathBuf>, Vec<u8>)> = OnceLock::new();
    SHARDS.get_or_init(|| {
        let tmp = std::env::temp_dir().join(format!("quadnav-fuzz-shards-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let dirs: Vec<PathBuf> = (0..2).map(|i| tmp.join(format!("s{i}"))).collect();
        for (i, d) in dirs.iter().enumerate() {
            let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
                .current_dir(root())
                .args([
                    "sweep",
                    "scenarios/figure8.toml",
                    "--controller",
                    "pid",
                    "--seeds",
                    "2",
                ])
                .args([
                    "--vary",
                    "controller.pid.rate_hz=48,80",
                    "--quiet",
                    "--force",
                ])
                .args(["--shard", &format!("{i}/2"), "--out"])
                .arg(d)
                .output()
                .expect("quadnav runs");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let merged = tmp.join("merged");
        quadnav::cli::merge_command(&dirs, &merged, true, true).expect("the shards merge");
        let rows = std::fs::read(merged.join("rows.csv")).expect("rows");
        (dirs, rows)
    })
}

#[derive(Debug, Clone)]
enum ShardEdit {
    /// Replace the manifest value the walk reaches (the choice picks the replacement).
    Manifest(Vec<u32>, u8),
    /// Delete the manifest key the walk reaches.
    DeleteKey(Vec<u32>),
    /// Cut rows.csv at this fraction of its length.
    Cut(f64),
    /// Set the byte at this fraction of rows.csv to this one.
    Byte(f64, u8),
    /// Drop line i of rows.csv.
    DropLine(u32),
    /// Repeat line i of rows.csv.
    RepeatLine(u32),
}

fn shard_edit() -> impl Strategy<Value = ShardEdit> {
    let walk = prop::collection::vec(any::<u32>(), 1..4);
    prop_oneof![
        4 => (walk.clone(), any::<u8>()).prop_map(|(w, c)| ShardEdit::Manifest(w, c)),
        1 => walk.prop_map(ShardEdit::DeleteKey),
        1 => (0.0f64..1.0).prop_map(ShardEdit::Cut),
        2 => (0.0f64..1.0, any::<u8>()).prop_map(|(f, b)| ShardEdit::Byte(f, b)),
        1 => any::<u32>().prop_map(ShardEdit::DropLine),
        1 => any::<u32>().prop_map(ShardEdit::RepeatLine),
    ]
}

fn replacement(choice: u8) -> serde_json::Value {
    use serde_json::json;
    match choice % 10 {
        0 => json!(0),
        1 => json!(-1),
        2 => json!(u64::MAX),
        3 => json!(1e308),
        4 => json!("fuzz"),
        5 => json!(null),
        6 => json!([]),
        7 => json!({}),
        8 => json!(7),
        _ => json!(true),
    }
}

fn edit_json(v: &mut serde_json::Value, walk: &[u32], edit: &dyn Fn(&mut serde_json::Value)) {
    let Some((&first, rest)) = walk.split_first() else {
        edit(v);
        return;
    };
    match v {
        serde_json::Value::Object(m) if !m.is_empty() => {
            let key = m.keys().nth(first as usize % m.len()).cloned();
            if let Some(child) = key.and_then(|k| m.get_mut(&k)) {
                edit_json(child, rest, edit);
            }
        }
        serde_json::Value::Array(a) if !a.is_empty() => {
            let i = first as usize % a.len();
            edit_json(&mut a[i], rest, edit);
        }
        leaf => edit(leaf),
    }
}

fn delete_json(v: &mut serde_json::Value, walk: &[u32]) {
    let Some((&first, rest)) = walk.split_first() else {
        return;
    };
    if let serde_json::Value::Object(m) = v {
        if m.is_empty() {
            return;
        }
        let Some(key) = m.keys().nth(first as usize % m.len()).cloned() else {
            return;
        };
        if rest.is_empty() {
            m.remove(&key);
        } else if let Some(child) = m.get_mut(&key) {
            delete_json(child, rest);
        }
    }
}

/// Applies `edits` to a copy of shard `which` in `dir`.
fn edited_copy(from: &Path, dir: &Path, edits: &[ShardEdit]) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).expect("dir");
    for f in ["manifest.json", "rows.csv", "episodes.csv"] {
        std::fs::copy(from.join(f), dir.join(f)).expect("copy");
    }
    let mut manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).expect("manifest"))
            .expect("json");
    let mut rows = std::fs::read(dir.join("rows.csv")).expect("rows");
    for e in edits {
        match e {
            ShardEdit::Manifest(walk, c) => {
                edit_json(&mut manifest, walk, &|v| *v = replacement(*c));
            }
            ShardEdit::DeleteKey(walk) => delete_json(&mut manifest, walk),
            ShardEdit::Cut(f) => rows.truncate((rows.len() as f64 * f) as usize),
            ShardEdit::Byte(f, b) => {
                if !rows.is_empty() {
                    let i = ((rows.len() as f64 * f) as usize).min(rows.len() - 1);
                    rows[i] = *b;
                }
            }
            ShardEdit::DropLine(i) | ShardEdit::RepeatLine(i) => {
                let text = String::from_utf8_lossy(&rows).into_owned();
                let mut lines: Vec<&str> = text.lines().collect();
                if !lines.is_empty() {
                    let k = *i as usize % lines.len();
                    if matches!(e, ShardEdit::DropLine(_)) {
                        lines.remove(k);
                    } else {
                        lines.insert(k, lines[k]);
                    }
                }
                rows = (lines.join("\n") + "\n").into_bytes();
            }
        }
    }
    std::fs::write(dir.join("manifest.json"), manifest.to_string()).expect("manifest");
    std::fs::write(dir.join("rows.csv"), rows).expect("rows");
}

#[test]
fn mutated_shards_merge_exactly_or_are_refused_as_bad_input() {
    let (dirs, rows) = shards();
    let base = dirs[0].parent().expect("tmp").to_path_buf();
    let mut runner = TestRunner::new(Config {
        cases: 120,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x5a4d),
        ..Config::default()
    });
    let refused = std::cell::Cell::new(0u32);
    let strategy = (0usize..2, prop::collection::vec(shard_edit(), 1..3));
    let result = runner.run(&strategy, |(which, edits)| {
        let shown = format!("shard {which} {edits:?}");
        let (dirs, rows, base) = (dirs.clone(), rows.clone(), base.clone());
        let was_refused = bounded(shown, move || {
            let edited = base.join(format!("edited-{which}"));
            edited_copy(&dirs[which], &edited, &edits);
            let mut inputs = dirs.clone();
            inputs[which] = edited;
            let out = base.join("fuzz-merged");
            match quadnav::cli::merge_command(&inputs, &out, true, true) {
                Ok(written) => {
                    let merged =
                        std::fs::read(written.join("rows.csv")).map_err(|e| e.to_string())?;
                    if merged != rows {
                        return Err("merged, but into other rows than the shards hold".into());
                    }
                    Ok(false)
                }
                Err(e) if quadnav::cli::exit_code(&e) == 2 => Ok(true),
                Err(e) => Err(format!(
                    "refused with exit code {}: {}",
                    quadnav::cli::exit_code(&e),
                    quadnav::cli::error_text(&e)
                )),
            }
        })?;
        refused.set(refused.get() + u32::from(was_refused));
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // Most edits change something a merge must not take.
    assert!(
        refused.get() >= 60,
        "only {} of 120 edits refused",
        refused.get()
    );
}

/// A request line with the drone at `pos` and `extra` fields.
fn line(t: f64, pos: [f64; 3], extra: &str) -> String {
    format!(
        "{{\"t\":{t},\"pos\":[{},{},{}],\"quat\":[0,0,0,1],\"vel\":[0,0,0],\"ang_vel\":[0,0,0]{extra}}}",
        pos[0], pos[1], pos[2]
    )
}

const NUMBERS: [&str; 12] = [
    "0", "-1", "1e308", "-1e308", "1e-300", "NaN", "\"x\"", "null", "1e19", "0.5", "3", "[]",
];

fn hostile_line() -> impl Strategy<Value = String> {
    let number = prop::sample::select(NUMBERS.to_vec());
    let coords =
        prop::collection::vec(number.clone(), 0..5).prop_map(|v| format!("[{}]", v.join(",")));
    let name = prop::sample::select(vec![
        "person_0",
        "person_3",
        "student_1",
        "nobody",
        "",
        "person_0",
    ]);
    let obstacle =
        (name, coords.clone(), prop::option::of(coords.clone())).prop_map(|(n, p, v)| match v {
            Some(v) => format!("{{\"name\":\"{n}\",\"pos\":{p},\"vel\":{v}}}"),
            None => format!("{{\"name\":\"{n}\",\"pos\":{p}}}"),
        });
    let obstacles =
        prop::collection::vec(obstacle, 0..4).prop_map(|o| format!("[{}]", o.join(",")));
    (
        number.clone(),
        coords.clone(),
        prop::option::of(obstacles),
        prop::option::of(coords),
        0u8..4,
    )
        .prop_map(|(t, pos, obstacles, target, shape)| {
            let mut extra = String::new();
            if let Some(o) = obstacles {
                extra += &format!(",\"obstacles\":{o}");
            }
            if let Some(p) = target {
                extra += &format!(",\"target_pos\":{p}");
            }
            match shape {
                0 => format!("{{\"t\":{t},\"pos\":{pos},\"quat\":[0,0,0,1],\"vel\":[0,0,0],\"ang_vel\":[0,0,0]{extra}}}"),
                1 => format!("{{\"t\":{t},\"pos\":[1,4,1],\"quat\":{pos},\"vel\":[0,0,0],\"ang_vel\":[0,0,0]{extra}}}"),
                2 => line(0.1, [1.0, 4.0, 1.0], &extra),
                _ => format!("{{\"t\":{t}{extra}}}"),
            }
        })
}

#[test]
fn hostile_requests_with_observed_obstacles_are_served_or_refused() {
    let mut runner = TestRunner::new(Config {
        cases: 40,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x5e7e),
        ..Config::default()
    });
    let strategy = (0usize..2, prop::collection::vec(hostile_line(), 1..40));
    let result = runner.run(&strategy, |(which, lines)| {
        let stem = ["crowd", "corridor"][which];
        bounded(format!("{stem} {lines:?}"), move || {
            let scn = quadnav::Scenario::load(&root().join(format!("scenarios/{stem}.toml")))
                .map_err(|e| e.to_string())?;
            let mut server = quadnav::serve::Server::new(
                &scn,
                quadnav_control::ControllerKind::Mpc,
                1,
                scn.file.seed,
                &mut std::io::sink(),
            )
            .map_err(|e| e.to_string())?;
            let mut input = lines.join("\n");
            // Then a sane request: the session must still serve.
            input += &format!("\n{}\n", line(1e6, scn.file.mission.start, ""));
            let mut out = Vec::new();
            quadnav::serve::serve(
                &mut server,
                input.as_bytes(),
                &mut out,
                &mut std::io::sink(),
            )
            .map_err(|e| e.to_string())?;
            let replies: Vec<serde_json::Value> = String::from_utf8_lossy(&out)
                .lines()
                .map(|l| serde_json::from_str(l).map_err(|e| format!("{e}: {l}")))
                .collect::<Result<_, _>>()?;
            for r in &replies {
                if let Some(e) = r.get("error") {
                    if e.as_str().is_none_or(str::is_empty) {
                        return Err(format!("an error without a message: {r}"));
                    }
                } else if r.to_string().contains("null") {
                    return Err(format!("a reply with null in it: {r}"));
                }
            }
            match replies.last() {
                Some(r) if r.get("rpm").is_some() => Ok(()),
                other => Err(format!("the sane request got {other:?}")),
            }
        })
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}
