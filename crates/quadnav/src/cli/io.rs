//! The output helpers of the commands: stdout that survives a closed pipe, files that are not
//! overwritten without `--force`, run folders claimed safely, JSON files.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::error::usage;
use crate::report;

/// Writes to stdout; a closed pipe (`quadnav world | head`) ends the output quietly instead of
/// panicking as `print!` does.
pub fn say(args: std::fmt::Arguments<'_>) -> std::io::Result<()> {
    use std::io::Write as _;
    match std::io::stdout().lock().write_fmt(args) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

/// `print!` through [`say`], returning its error with `?`.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::cli::io::say(format_args!($($t)*))? };
}

/// `println!` through [`say`].
#[macro_export]
macro_rules! sayln {
    () => { $crate::cli::io::say(format_args!("\n"))? };
    ($($t:tt)*) => {{ $crate::cli::io::say(format_args!($($t)*))?; $crate::cli::io::say(format_args!("\n"))? }};
}

/// Writes `text` to a new file at `path`; an existing file is an error unless `force`.
pub fn write_new_file(path: &Path, text: &str, force: bool) -> Result<()> {
    use std::io::Write as _;
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true);
    if force {
        opts.create(true).truncate(true);
    } else {
        opts.create_new(true);
    }
    let mut f = opts.open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists && !path.is_dir() {
            usage(format!(
                "{} exists; pass --force to overwrite it",
                path.display()
            ))
        } else {
            output_error(path, e)
        }
    })?;
    f.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

pub(crate) fn prepare_dir(out: &Path, force: bool) -> Result<PathBuf> {
    report::claim_dir(out, force).map_err(|e| output_error(out, e))
}

/// The error for an output path (a folder, or a file) that cannot be created: bad input (exit
/// 2) when the path cannot be written by the user — under a file, onto a file or a folder,
/// read-only, not permitted — and an I/O failure (exit 1) otherwise (a full disk, a failing
/// device).
pub(crate) fn output_error(out: &Path, e: std::io::Error) -> anyhow::Error {
    use std::io::ErrorKind as K;
    let bad_input = matches!(
        e.kind(),
        K::NotADirectory
            | K::IsADirectory
            | K::AlreadyExists
            | K::PermissionDenied
            | K::ReadOnlyFilesystem
            | K::InvalidInput
    );
    if bad_input {
        // Name what is in the way: a file where a folder goes, a folder where a file goes.
        let blocker = out.ancestors().skip(1).find(|a| a.is_file());
        let why = match blocker {
            Some(f) => format!("{} is a file, not a folder", f.display()),
            None if out.is_dir() && e.kind() != K::PermissionDenied => "it is a folder".to_string(),
            None => e.to_string(),
        };
        crate::error::usage(format!("cannot create {}: {why}", out.display()))
    } else {
        anyhow::Error::new(e).context(format!("creating {}", out.display()))
    }
}

pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}
