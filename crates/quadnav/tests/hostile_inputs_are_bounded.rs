//! Inputs that once crashed, aborted, hung or exhausted the machine (the hardening issue) now end
//! in a normal run or in exit code 2 with a message naming the key — and never take more than a
//! bounded amount of memory or time. Every case of `data/hostile/cases.tsv` runs the real binary
//! under an address-space limit (`prlimit --as`, when the machine has util-linux's `prlimit`) and
//! a wall-clock timeout, so a regression cannot pass by luck on a big machine.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Address space allowed to one command, bytes: the "~1 GB for any accepted input" rule. A corridor
/// run or a sweep fits in 512 MiB of address space (11 MB resident) with `MALLOC_ARENA_MAX=2`.
const ADDRESS_SPACE: u64 = 1 << 30;
/// Wall-clock limit of one command (the slowest case, a 20-episode sweep, takes a few seconds).
const TIMEOUT: Duration = Duration::from_secs(90);

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile")
}

/// True when `prlimit` can run; CI sets `QUADNAV_REQUIRE_PRLIMIT=1` so that a machine without it
/// fails instead of silently skipping the memory limit.
fn has_prlimit() -> bool {
    let ok = Command::new("prlimit")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok || std::env::var_os("QUADNAV_REQUIRE_PRLIMIT").is_none(),
        "prlimit (util-linux) is required here"
    );
    ok
}

/// What one command did.
struct Outcome {
    code: i32,
    stderr: String,
    elapsed: Duration,
}

/// Runs `quadnav args` under the memory limit and the timeout; `None` when it had to be killed.
fn run_bounded(args: &[String], stdin: Option<&[u8]>) -> Option<Outcome> {
    let bin = env!("CARGO_BIN_EXE_quadnav");
    let mut cmd = if has_prlimit() {
        let mut c = Command::new("prlimit");
        c.arg(format!("--as={ADDRESS_SPACE}")).arg("--").arg(bin);
        c
    } else {
        Command::new(bin)
    };
    let stderr_path = std::env::temp_dir().join(format!(
        "quadnav-hostile-{}-{}.stderr",
        std::process::id(),
        args.join("_").len()
    ));
    let stderr_file = std::fs::File::create(&stderr_path).expect("temp file");
    let mut child = cmd
        .args(args)
        .env("MALLOC_ARENA_MAX", "2")
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::null())
        .stderr(stderr_file)
        .spawn()
        .expect("binary starts");
    if let (Some(bytes), Some(mut pipe)) = (stdin, child.stdin.take()) {
        let _ = pipe.write_all(bytes);
    }
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    let _ = std::fs::remove_file(&stderr_path);
    Some(Outcome {
        code: status.code().unwrap_or(-1),
        stderr,
        elapsed: start.elapsed(),
    })
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir()
        .join(format!("quadnav-hostile-{}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Checks one case; `Err` describes the failure.
fn check(name: &str, code: i32, mentions: &[&str], args: &[String]) -> Result<(), String> {
    let Some(o) = run_bounded(args, None) else {
        return Err(format!("{name}: still running after {TIMEOUT:?} (hang)"));
    };
    if o.stderr.contains("panicked") || o.stderr.contains("memory allocation") {
        return Err(format!("{name}: crashed: {}", o.stderr));
    }
    if o.code != code {
        return Err(format!(
            "{name}: exit code {} instead of {code} after {:?}; stderr: {}",
            o.code, o.elapsed, o.stderr
        ));
    }
    for m in mentions {
        if !o.stderr.contains(m) {
            return Err(format!(
                "{name}: stderr does not mention `{m}`: {}",
                o.stderr
            ));
        }
    }
    Ok(())
}

#[test]
fn every_hostile_case_ends_cleanly_within_memory_and_time() {
    let manifest = std::fs::read_to_string(data().join("cases.tsv")).expect("cases.tsv");
    let d = data().display().to_string();
    let mut failures = Vec::new();
    let mut n = 0;
    for line in manifest.lines() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split('\t').collect();
        assert_eq!(cols.len(), 4, "cases.tsv: bad line `{line}`");
        let (name, code, mentions, args) = (cols[0], cols[1], cols[2], cols[3]);
        let code: i32 = code.parse().expect("exit code");
        let mentions: Vec<&str> = mentions.split(';').filter(|m| !m.is_empty()).collect();
        let out = out_dir(name).display().to_string();
        let args: Vec<String> = args
            .split(' ')
            .map(|a| a.replace("{d}", &d).replace("{out}", &out))
            .collect();
        n += 1;
        if let Err(e) = check(name, code, &mentions, &args) {
            failures.push(e);
        }
    }
    assert!(n >= 30, "only {n} cases read");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn an_error_is_printed_once() {
    let o = run_bounded(
        &[
            "check".into(),
            data().join("no_such.toml").display().to_string(),
        ],
        None,
    )
    .expect("ends");
    assert_eq!(o.code, 2);
    assert_eq!(
        o.stderr.matches("No such file").count(),
        1,
        "printed twice: {}",
        o.stderr
    );
}

/// Writes a corridor scenario with `n` small boxes to `path`.
fn many_obstacles(path: &Path, n: usize) {
    let mut s = String::from(
        "name = \"many\"\nseed = 1\n[world]\nbounds = { min = [-0.5, -1.5, 0.0], max = [12.5, 1.5, 3.0] }\n[mission]\nstart = [0.5, 0.0, 0.5]\ngoal = [11.5, 0.0, 0.5]\n",
    );
    for i in 0..n {
        let x = 1.0 + 10.0 * (i as f64 / n as f64);
        s.push_str(&format!(
            "[[world.obstacles]]\nname = \"b{i}\"\nshape = \"box\"\nsize = [0.0001, 0.0001, 0.0001]\nposition = [{x}, 1.2, 2.8]\n"
        ));
    }
    std::fs::write(path, s).expect("write scenario");
}

#[test]
fn many_obstacles_are_checked_in_linear_time_and_capped() {
    let dir = out_dir("many_obstacles");
    std::fs::create_dir_all(&dir).expect("dir");
    // Below the cap: accepted (the duplicate-name check was quadratic: 45 s at 10⁵).
    let ok = dir.join("15k.toml");
    many_obstacles(&ok, 15_000);
    let o = run_bounded(&["check".into(), ok.display().to_string()], None).expect("no hang");
    assert_eq!(o.code, 0, "{}", o.stderr);
    // Above it: refused with the key, quickly.
    let big = dir.join("100k.toml");
    many_obstacles(&big, 100_000);
    let o = run_bounded(&["check".into(), big.display().to_string()], None).expect("no hang");
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("world.obstacles"), "{}", o.stderr);
    // A duplicate among many is still named.
    let dup = dir.join("dup.toml");
    many_obstacles(&dup, 5_000);
    let mut text = std::fs::read_to_string(&dup).expect("read");
    text.push_str("[[world.obstacles]]\nname = \"b42\"\nshape = \"box\"\nsize = [0.1, 0.1, 0.1]\nposition = [5.0, 1.2, 2.8]\n");
    std::fs::write(&dup, text).expect("write");
    let o = run_bounded(&["check".into(), dup.display().to_string()], None).expect("no hang");
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("duplicate") && o.stderr.contains("world.obstacles[42]"),
        "{}",
        o.stderr
    );
}

#[test]
fn a_scenario_file_larger_than_the_cap_is_refused_unread() {
    let dir = out_dir("huge_file");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("huge.toml");
    let mut f = std::fs::File::create(&path).expect("create");
    let line = format!("# {}\n", "x".repeat(1 << 16));
    for _ in 0..300 {
        f.write_all(line.as_bytes()).expect("write");
    }
    drop(f);
    let o = run_bounded(&["check".into(), path.display().to_string()], None).expect("no hang");
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("MiB"), "{}", o.stderr);
}
