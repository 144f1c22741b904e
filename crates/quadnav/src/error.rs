//! The errors of the command line: bad usage, and the exit code and one-line text of any error.

use crate::runner::RunError;
use crate::scenario::ScenarioError;

/// A command-line argument that cannot be used (exit code 2, like bad scenario input).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Shorthand: an `anyhow` error carrying a [`UsageError`].
pub(crate) fn usage(msg: impl Into<String>) -> anyhow::Error {
    UsageError(msg.into()).into()
}

/// Exit code for an error: 2 for bad or impossible input (scenario, configuration, arguments,
/// unreachable goal), 1 for anything else (I/O, plotting).
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain()
        .any(|c| c.is::<ScenarioError>() || c.is::<RunError>() || c.is::<UsageError>())
    {
        2
    } else {
        1
    }
}

/// The error and its causes on one line, each cause once: a cause whose text its parent already
/// quotes (an I/O error inside a message that prints it) is not repeated.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
