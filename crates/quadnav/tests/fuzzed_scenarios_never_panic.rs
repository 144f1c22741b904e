//! A fuzz test that stays: the shipped scenarios, mutated (keys deleted, duplicated, scaled, set
//! to extreme floats, huge integers or the wrong type), are checked and — when accepted — flown
//! for a second of simulated time with their run folder written (plots included), all in-process.
//! The bases cover the surfaces of the second wave too: a crowd, sensing with an estimator, a
//! replanner with an appearing obstacle, and a corridor with wind, model mismatch, actuator delay
//! and noisy, lossy perception. It asserts: no panic, no hang past the budget, a rejection that
//! names a key of the file format (a listed person's only if the file lists it), and a completed
//! run whose every recorded state is finite and physically possible (inside the world, rotor
//! speeds within the motors').
//! Shards, merges and `serve` with observed obstacles are fuzzed in
//! `fuzzed_shards_and_requests_never_panic.rs`.
//!
//! `cargo test --release -p quadnav --test fuzzed_scenarios_never_panic` runs a fixed small case
//! budget; `cargo test --release -p quadnav --test fuzzed_scenarios_never_panic -- --ignored`
//! runs the deep variant (see the README).

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use quadnav::{run_episode, RunOptions, Scenario, ScenarioError};
use quadnav_control::ControllerKind;

/// The shipped scenarios the mutations start from; the last one is the corridor with the
/// tables of [`DISTURBED`] added.
const SCENARIOS: [&str; 10] = [
    "corridor.toml",
    "figure8.toml",
    "partition.toml",
    "cluttered.toml",
    "corridor_fast.toml",
    "figure8_pybullet.toml",
    "crowd.toml",
    "corridor_mocap.toml",
    "blocked.toml",
    "corridor.toml",
];

/// What the last base adds to the corridor: wind, randomized mismatch, an actuator delay and a
/// noisy, lossy perception.
const DISTURBED: &str = r#"
[wind]
mean = 1.5
turbulence = 0.3
[mismatch]
mass = 0.1
kf = 0.05
inertia = 0.1
randomize = true
[perception]
rate_hz = 100.0
noise_std = 0.02
latency = 0.02
dropout = 0.1
"#;

/// Floats a hostile user tries.
const EXTREME_FLOATS: [f64; 12] = [
    0.0,
    -0.0,
    -1.0,
    1e308,
    -1e308,
    1e-300,
    -1e-300,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e19,
    4.9e-324,
];
const EXTREME_INTS: [i64; 6] = [0, -1, i64::MAX, i64::MIN, 1_000_000_000_000, 4_294_967_296];

/// Wall-clock budget of one case (a check plus a 1 s flight normally takes milliseconds).
const CASE_BUDGET: Duration = Duration::from_secs(60);

#[derive(Debug, Clone)]
enum Op {
    Delete,
    /// Replace with another value found elsewhere in the file (the choice picks which).
    Duplicate(u32),
    Float(f64),
    Int(i64),
    Scale(f64),
    Str,
    Bool,
    EmptyArray,
    EmptyTable,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        2 => Just(Op::Delete),
        1 => any::<u32>().prop_map(Op::Duplicate),
        4 => prop::sample::select(EXTREME_FLOATS.to_vec()).prop_map(Op::Float),
        1 => prop::sample::select(EXTREME_INTS.to_vec()).prop_map(Op::Int),
        3 => (-4.0f64..4.0).prop_map(|e| Op::Scale(10f64.powf(e))),
        1 => Just(Op::Str),
        1 => Just(Op::Bool),
        1 => Just(Op::EmptyArray),
        1 => Just(Op::EmptyTable),
    ]
}

/// One mutation: a walk into the document (each number picks a key or element) and what to do there.
fn mutation() -> impl Strategy<Value = (Vec<u32>, Op)> {
    (prop::collection::vec(any::<u32>(), 1..5), op())
}

/// Every leaf value of the document, in order (the pool `Duplicate` draws from).
fn leaves(v: &toml::Value, out: &mut Vec<toml::Value>) {
    match v {
        toml::Value::Table(t) => t.values().for_each(|x| leaves(x, out)),
        toml::Value::Array(a) => a.iter().for_each(|x| leaves(x, out)),
        other => out.push(other.clone()),
    }
}

fn replace(v: &mut toml::Value, op: &Op, pool: &[toml::Value]) {
    *v = match op {
        Op::Delete => return,
        Op::Duplicate(k) => match pool.get(*k as usize % pool.len().max(1)) {
            Some(x) => x.clone(),
            None => return,
        },
        Op::Float(x) => toml::Value::Float(*x),
        Op::Int(i) => toml::Value::Integer(*i),
        Op::Scale(f) => match v {
            toml::Value::Float(x) => toml::Value::Float(*x * f),
            toml::Value::Integer(i) => toml::Value::Integer((*i as f64 * f) as i64),
            _ => return,
        },
        Op::Str => toml::Value::String("fuzz".into()),
        Op::Bool => toml::Value::Boolean(true),
        Op::EmptyArray => toml::Value::Array(Vec::new()),
        Op::EmptyTable => toml::Value::Table(toml::Table::new()),
    };
}

/// Applies `op` at the place the walk `path` reaches in `v`.
fn mutate(v: &mut toml::Value, path: &[u32], op: &Op, pool: &[toml::Value]) {
    let Some((&first, rest)) = path.split_first() else {
        replace(v, op, pool);
        return;
    };
    match v {
        toml::Value::Table(t) if !t.is_empty() => {
            let key = t.keys().nth(first as usize % t.len()).cloned();
            let Some(key) = key else { return };
            if rest.is_empty() && matches!(op, Op::Delete) {
                t.remove(&key);
            } else if let Some(child) = t.get_mut(&key) {
                mutate(child, rest, op, pool);
            }
        }
        toml::Value::Array(a) if !a.is_empty() => {
            let i = first as usize % a.len();
            if rest.is_empty() && matches!(op, Op::Delete) {
                a.remove(i);
            } else if let Some(child) = a.get_mut(i) {
                mutate(child, rest, op, pool);
            }
        }
        leaf => replace(leaf, op, pool),
    }
}

/// True when a rejection says where the problem is: a key whose table the file has (or a
/// missing key, said so), or the file at fault.
fn names_a_key(e: &ScenarioError, doc: &toml::Table) -> bool {
    match e {
        ScenarioError::Parse { message, .. } => {
            message.contains('`') || message.contains("field") || message.contains("key")
        }
        ScenarioError::Invalid {
            source: quadnav_core::CoreError::Urdf { file, .. },
            ..
        } => !file.is_empty(),
        ScenarioError::Io { .. } => false,
        other => other
            .config()
            .is_some_and(|c| !c.key.is_empty() && a_key_of(&c.key, doc)),
    }
}

/// The tables of a scenario file (each may be absent, its keys then at their defaults).
const SECTIONS: [&str; 15] = [
    "name",
    "seed",
    "vehicle",
    "world",
    "mission",
    "reference",
    "planner",
    "controller",
    "sim",
    "perception",
    "replan",
    "pacing",
    "sensors",
    "wind",
    "mismatch",
];

/// True when `key` is one a user can find: under a section of the file format, and, for a
/// listed person, an entry the file has (a generated person is named by its generator).
fn a_key_of(key: &str, doc: &toml::Table) -> bool {
    let root = key.split(['.', '[', ' ']).next().unwrap_or("");
    if !SECTIONS.contains(&root) {
        return false;
    }
    if let Some(rest) = key.strip_prefix("world.people[") {
        let listed = doc
            .get("world")
            .and_then(|w| w.get("people"))
            .and_then(|p| p.as_array())
            .map_or(0, Vec::len);
        let index = rest.split(']').next().and_then(|i| i.parse::<usize>().ok());
        return index.is_some_and(|i| i < listed);
    }
    true
}

/// Checks what a completed run recorded: every state finite and inside the world, every rotor
/// speed within [0, the motors' top speed].
fn physically_possible(scn: &Scenario, ep: &quadnav::Episode) -> Result<(), String> {
    let b = scn.world.bounds();
    let top = scn.vehicle.max_rpm(scn.world.gravity()) * (1.0 + 1e-9);
    for s in &ep.samples {
        let finite = s
            .pos
            .iter()
            .chain(&s.vel)
            .chain(&s.rpy)
            .chain(&s.rpm)
            .chain(&s.est_pos)
            .all(|x| x.is_finite());
        if !finite {
            return Err(format!("t {}: a recorded state is not finite: {s:?}", s.t));
        }
        let inside = (0..3).all(|i| s.pos[i] >= b.min[i] - 1e-9 && s.pos[i] <= b.max[i] + 1e-9);
        if !inside {
            return Err(format!(
                "t {}: recorded outside the world at {:?}",
                s.t, s.pos
            ));
        }
        if s.rpm.iter().any(|&r| !(0.0..=top).contains(&r)) {
            return Err(format!(
                "t {}: rotor speeds {:?} beyond [0, {top}]",
                s.t, s.rpm
            ));
        }
    }
    if let Some(m) = &ep.metrics.moving_obstacles {
        if m.min_clearance_m.is_nan() {
            return Err("the clearance to the moving obstacles is NaN".into());
        }
    }
    Ok(())
}

/// Checks, and when accepted flies briefly and writes the run folder; `Err` says what went wrong.
fn exercise(which: usize, mutations: Vec<(Vec<u32>, Op)>) -> Result<bool, String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(SCENARIOS[which % SCENARIOS.len()]);
    let mut text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
    if which % SCENARIOS.len() == SCENARIOS.len() - 1 {
        text.push_str(DISTURBED);
    }
    let table: toml::Table = toml::from_str(&text).map_err(|e| e.to_string())?;
    let mut doc = toml::Value::Table(table);
    let mut pool = Vec::new();
    leaves(&doc, &mut pool);
    for (walk, op) in &mutations {
        mutate(&mut doc, walk, op, &pool);
    }
    let toml::Value::Table(table) = doc else {
        return Ok(false);
    };
    let mut scn = match Scenario::from_table(&path, table.clone()) {
        Ok(s) => s,
        Err(e) if names_a_key(&e, &table) => return Ok(false),
        Err(e) => return Err(format!("rejected without naming a key: {e}")),
    };
    let _ = quadnav::cli::check_summary(&scn);
    // Time-capped: a second of flight, half a second of planning.
    scn.file.mission.time_limit = scn.file.mission.time_limit.min(1.0);
    scn.file.planner.time_limit = scn.file.planner.time_limit.min(0.5);
    let opts = RunOptions {
        controller: ControllerKind::Mpc,
        seed: scn.file.seed,
        randomize_phases: true,
        keep_samples: true,
    };
    match run_episode(&scn, &opts) {
        Ok(ep) => {
            physically_possible(&scn, &ep)?;
            let dir = std::env::temp_dir().join(format!("quadnav-fuzz-{}", std::process::id()));
            let dir = quadnav::report::claim_dir(&dir, true).map_err(|e| e.to_string())?;
            quadnav::cli::write_run_folder(&scn, &ep, opts.seed, &dir)
                .map_err(|e| format!("writing the run folder: {e:#}"))?;
            Ok(true)
        }
        Err(e) if !e.to_string().is_empty() => Ok(false),
        Err(e) => Err(format!("empty error {e:?}")),
    }
}

/// Runs one case on its own thread and fails it if it outlives [`CASE_BUDGET`]; `Ok(true)` when
/// the mutated scenario was accepted and flown.
fn bounded(which: usize, mutations: Vec<(Vec<u32>, Op)>) -> Result<bool, TestCaseError> {
    let (tx, rx) = mpsc::channel();
    let shown = format!("{:?} {mutations:?}", SCENARIOS[which % SCENARIOS.len()]);
    std::thread::spawn(move || {
        let _ = tx.send(exercise(which, mutations));
    });
    match rx.recv_timeout(CASE_BUDGET) {
        Ok(Ok(flew)) => Ok(flew),
        Ok(Err(e)) => Err(TestCaseError::fail(format!("{shown}: {e}"))),
        Err(mpsc::RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!(
            "{shown}: still running after {CASE_BUDGET:?}"
        ))),
        // The worker panicked (the channel closed without a result).
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            Err(TestCaseError::fail(format!("{shown}: panicked")))
        }
    }
}

/// Cases of the quick run (every `cargo test`).
const QUICK_CASES: u32 = 200;

#[test]
fn mutated_scenarios_are_rejected_with_a_key_or_fly() {
    use proptest::test_runner::{Config, TestRunner};
    let mut runner = TestRunner::new(Config {
        cases: QUICK_CASES,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x9e37_79b9),
        ..Config::default()
    });
    let flown = std::cell::Cell::new(0u32);
    let strategy = (
        0usize..SCENARIOS.len(),
        prop::collection::vec(mutation(), 1..4),
    );
    let result = runner.run(&strategy, |(which, muts)| {
        if bounded(which, muts)? {
            flown.set(flown.get() + 1);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    eprintln!(
        "fuzz: {} of {QUICK_CASES} mutated scenarios flew",
        flown.get()
    );
    // The mutations must leave enough scenarios valid that the flight and the plots are fuzzed too.
    assert!(
        flown.get() >= QUICK_CASES / 10,
        "only {} of {QUICK_CASES} mutated scenarios flew",
        flown.get()
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20_000, failure_persistence: None, rng_seed: RngSeed::Fixed(0x5eed), ..ProptestConfig::default() })]
    /// The deep run: `cargo test --release -p quadnav --test fuzzed_scenarios_never_panic -- --ignored`.
    #[test]
    #[ignore = "deep fuzzing, minutes; run with --ignored"]
    fn deep_mutated_scenarios_are_rejected_with_a_key_or_fly(which in 0usize..SCENARIOS.len(), muts in prop::collection::vec(mutation(), 1..6)) {
        bounded(which, muts)?;
    }
}
