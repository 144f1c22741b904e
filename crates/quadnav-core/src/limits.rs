//! The upper bounds on everything a user controls (SPEC §9: no input exhausts the machine).
//!
//! Every size a scenario, a command line or a `serve` request can set has a checked limit here,
//! tested before anything is allocated, so that an accepted input stays well under ~1 GB of
//! memory and no loop runs for a count derived from an astronomically large float. The limits are
//! work caps, not wall-clock timers, so results stay deterministic whatever the machine's load;
//! the planner's `time_limit` is only an outer guard. `docs/limits.md` lists them for users.

use crate::error::CoreError;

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
pub fn in_range(key: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, CoreError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(CoreError::invalid(
            key,
            format!("must be in [{lo:e}, {hi:e}]{unit}, got {value:e}"),
        ))
    }
}

/// Checks that every component of `v` is a finite coordinate with |v_i| ≤ [`MAX_COORD`].
pub fn coord3(key: &str, v: [f64; 3]) -> Result<[f64; 3], CoreError> {
    if v.iter().all(|x| x.is_finite() && x.abs() <= MAX_COORD) {
        Ok(v)
    } else {
        Err(CoreError::invalid(
            key,
            format!("must be finite coordinates within ±{MAX_COORD:e} m, got {v:?}"),
        ))
    }
}

/// Checks a count against its cap; the error names `key`.
pub fn count(key: &str, n: u64, max: u64) -> Result<u64, CoreError> {
    if n <= max {
        Ok(n)
    } else {
        Err(CoreError::invalid(key, format!("must be ≤ {max}, got {n}")))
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
    }
}
