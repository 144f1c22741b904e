//! The shipped scenarios, listed once for the tests that must cover every one of them.

use std::path::PathBuf;

/// Calls `$m!(name, …)` with every file stem of `scenarios/`, sorted.
#[macro_export]
macro_rules! shipped_scenarios {
    ($m:ident) => {
        $m! {
            blocked,
            cluttered,
            corridor,
            corridor_fast,
            corridor_mocap,
            crowd,
            figure8,
            figure8_mocap,
            figure8_pybullet,
            forest,
            office,
            partition,
            partition_narrow,
            warehouse
        }
    };
}

macro_rules! names {
    ($($n:ident),*) => {
        &[$(stringify!($n)),*]
    };
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Fails unless [`shipped_scenarios`] lists exactly the files of `scenarios/`.
pub fn assert_listed() {
    let mut shipped: Vec<String> = std::fs::read_dir(root().join("scenarios"))
        .expect("scenarios/")
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "toml").then(|| p.file_stem()?.to_str().map(str::to_string))?
        })
        .collect();
    shipped.sort();
    let listed: &[&str] = shipped_scenarios!(names);
    assert_eq!(
        shipped, listed,
        "a shipped scenario is not listed in tests/shipped"
    );
}
