//! Without the `rerun` feature, `--rrd` fails before any flight with a message that says how to
//! get a build that writes recordings (and writes nothing).
#![cfg(not(feature = "rerun"))]

use std::path::PathBuf;
use std::process::Command;

#[test]
fn rrd_without_the_feature_is_refused_up_front() {
    let dir = std::env::temp_dir().join(format!("quadnav-no-rrd-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for command in ["run", "sweep"] {
        let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
            .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
            .args([command, "scenarios/corridor.toml", "--out"])
            .arg(&dir)
            .arg("--rrd")
            .arg(dir.join("x.rrd"))
            .output()
            .expect("binary runs");
        assert!(!out.status.success(), "{command} --rrd succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--features rerun"), "{command}: {err}");
        assert!(
            !dir.exists(),
            "{command} wrote {} before refusing",
            dir.display()
        );
    }
}
