//! The upper bounds on everything a user controls (SPEC §9: no input exhausts the machine).
//!
//! Every size a scenario, a command line or a `serve` request can set has a checked limit here,
//! tested before anything is allocated, so that an accepted input stays well under ~1 GB of
//! memory and no loop runs for a count derived from an astronomically large float. The limits are
//! work caps, not wall-clock timers, so results stay deterministic whatever the machine's load;
//! the planner's `time_limit` is only an outer guard. `docs/limits.md` lists them for users.

pub use crate::error::number;
use crate::error::ConfigError;

/// Largest |coordinate| of any position, bound, motion point or target, m (10 km: far beyond
/// any indoor or campus scene, small enough that sampling, plotting and grid arithmetic stay exact).
pub const MAX_COORD: f64 = 1.0e4;
/// Largest obstacle dimension (box edge, radius, height), m.
pub const MAX_SIZE: f64 = 1.0e4;
/// Fastest moving obstacle or client target velocity, m/s.
pub const MAX_SPEED: f64 = 100.0;
/// Largest |arc-length offset| `s0` of a motion law, m.
pub const MAX_ARC_OFFSET: f64 = 1.0e6;
/// Most obstacles in one world, after expanding URDF files and `random_boxes`.
pub const MAX_OBSTACLES: usize = 20_000;
/// Most vertices of a `loop` motion.
pub const MAX_LOOP_POINTS: usize = 10_000;
/// Largest scenario, vehicle or URDF file read, bytes (16 MiB).
pub const MAX_FILE_BYTES: u64 = 16 << 20;
/// Range of gravity g, m/s² (the Moon's 1.6 to 4× Jupiter's).
pub const GRAVITY_RANGE: (f64, f64) = (0.1, 100.0);
/// Longest `mission.time_limit`, s (one hour: 864 000 plant steps at 240 Hz).
pub const MAX_TIME_LIMIT: f64 = 3600.0;
/// Most episodes in one `sweep` (seeds × parameter combinations).
pub const MAX_SWEEP_EPISODES: u64 = 1_000_000;
/// Most values of one `--vary` key.
pub const MAX_VARY_VALUES: usize = 1_000;
/// Most plans of one `quadnav plan --runs`.
pub const MAX_PLAN_RUNS: u64 = 100_000;
/// Most worker threads.
pub const MAX_THREADS: usize = 1_024;
/// Longest `serve` request line, bytes (1 MiB).
pub const MAX_LINE_BYTES: usize = 1 << 20;
/// Most controller updates per `serve` request (`--attitude-substeps`).
pub const MAX_ATTITUDE_SUBSTEPS: usize = 1_000;
/// Fastest body rate accepted from a `serve` client, rad/s.
pub const MAX_BODY_RATE: f64 = 1.0e3;
/// Largest |t| accepted from a `serve` client, s (about 115 days).
pub const MAX_CLIENT_TIME: f64 = 1.0e7;

/// Checks that `value` is finite and within [lo, hi]; the error names `key`, the range and the unit.
pub fn in_range(key: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, ConfigError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(ConfigError::outside(
            key,
            number(value),
            format!("in [{}, {}]{unit}", number(lo), number(hi)),
        ))
    }
}

/// Checks that every component of `v` is a finite coordinate with |v_i| ≤ [`MAX_COORD`].
pub fn coord3(key: &str, v: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    if v.iter().all(|x| x.is_finite() && x.abs() <= MAX_COORD) {
        Ok(v)
    } else {
        Err(ConfigError::outside(
            key,
            format!("{v:?}"),
            format!("finite coordinates within ±{MAX_COORD:e} m"),
        ))
    }
}

/// Checks a count against its cap; the error names `key`.
pub fn count(key: &str, n: u64, max: u64) -> Result<u64, ConfigError> {
    if n <= max {
        Ok(n)
    } else {
        Err(ConfigError::outside(key, n, format!("≤ {max}")))
    }
}

/// Reads a text file of at most [`MAX_FILE_BYTES`]; `Err` holds the problem in words.
pub fn read_text_capped(path: &std::path::Path) -> Result<String, String> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut text = String::new();
    let n = f
        .take(MAX_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| e.to_string())?;
    if n as u64 > MAX_FILE_BYTES {
        return Err(format!(
            "is larger than {} MiB, the most quadnav reads",
            MAX_FILE_BYTES >> 20
        ));
    }
    Ok(text)
}

/// Deepest bracket nesting (`[`/`{`) accepted in a TOML file.
pub const MAX_TOML_BRACKETS: usize = 16;
/// Most dotted parts of one TOML key (`a.b.c` has 3).
pub const MAX_TOML_KEY_PARTS: usize = 16;

/// Refuses TOML text whose tables would nest deeper than the parser and the code after it can
/// recurse (a 13 KB file of nested dotted keys overflowed the stack): bracket depth at most
/// [`MAX_TOML_BRACKETS`], keys of at most [`MAX_TOML_KEY_PARTS`] parts. A linear scan that skips
/// strings and comments; `Err` names the line.
pub fn check_toml_nesting(text: &str) -> Result<(), String> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut line = 1usize;
    // Dots seen in the key being read (reset at the start of each key, ended by `=`/`]`).
    let mut key_dots = 0usize;
    let mut in_key = true;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'\n' => {
                line += 1;
                if depth == 0 {
                    in_key = true;
                    key_dots = 0;
                }
            }
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' | b'\'' => {
                let triple = bytes.get(i..i + 3) == Some(&[c, c, c][..]);
                let quote_len = if triple { 3 } else { 1 };
                i += quote_len;
                while i < bytes.len() {
                    if c == b'"' && bytes[i] == b'\\' {
                        i += 2;
                        continue;
                    }
                    if bytes[i] == b'\n' {
                        line += 1;
                    }
                    if bytes[i] == c && (!triple || bytes.get(i..i + 3) == Some(&[c, c, c][..])) {
                        i += quote_len;
                        break;
                    }
                    i += 1;
                }
                continue;
            }
            b'[' | b'{' => {
                depth += 1;
                if depth > MAX_TOML_BRACKETS {
                    return Err(format!(
                        "line {line}: nested deeper than {MAX_TOML_BRACKETS} brackets"
                    ));
                }
                if c == b'{' {
                    in_key = true;
                    key_dots = 0;
                }
            }
            b']' | b'}' => {
                depth = depth.saturating_sub(1);
                in_key = false;
            }
            b',' => {
                in_key = true;
                key_dots = 0;
            }
            b'=' => in_key = false,
            b'.' if in_key => {
                key_dots += 1;
                if key_dots + 1 > MAX_TOML_KEY_PARTS {
                    return Err(format!(
                        "line {line}: a key with more than {MAX_TOML_KEY_PARTS} dotted parts"
                    ));
                }
            }
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_name_the_key_and_reject_extremes() {
        assert!(in_range("world.gravity", 9.8, 0.1, 100.0, "m/s²").is_ok());
        let e = in_range("world.gravity", 1e-300, 0.1, 100.0, "m/s²").unwrap_err();
        assert!(e.to_string().contains("world.gravity"), "{e}");
        assert!(in_range("x", f64::NAN, 0.0, 1.0, "").is_err());
        assert!(coord3("p", [0.0, 1e4, -1e4]).is_ok());
        assert!(coord3("p", [0.0, 1e5, 0.0]).is_err());
        assert!(count("n", 11, 10).is_err());
        let e = in_range("sim.dt", 0.0, 1e-5, 0.05, "s").unwrap_err();
        assert_eq!(e.to_string(), "`sim.dt`: must be in [1e-5, 0.05] s, got 0");
        assert_eq!(
            (e.value.as_deref(), e.allowed.as_deref()),
            (Some("0"), Some("in [1e-5, 0.05] s"))
        );
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(-2.5), "-2.5");
        assert_eq!(number(f64::NAN), "NaN");
    }

    #[test]
    fn deep_toml_is_refused_and_ordinary_toml_passes() {
        let ok = "a.b.c = 1.5 # x.y.z.w\n[t.u]\nv = { w.x = [1.0, 2.0], s = \"a.b.c.d\" }\n";
        assert!(check_toml_nesting(ok).is_ok());
        let key = vec!["a"; 20].join(".");
        assert!(check_toml_nesting(&format!("{key} = 1\n")).is_err());
        let deep = format!("x = {}1{}\n", "[".repeat(20), "]".repeat(20));
        assert!(check_toml_nesting(&deep).is_err());
        for f in [
            "corridor",
            "figure8",
            "partition",
            "cluttered",
            "corridor_fast",
        ] {
            let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("../../scenarios/{f}.toml"));
            let text = std::fs::read_to_string(p).unwrap();
            assert!(check_toml_nesting(&text).is_ok(), "{f}");
        }
    }
}
