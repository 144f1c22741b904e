//! A `quadnav serve` client for the protocol tests: one server process, one line per request.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// The server process and its pipes (public, for tests that write raw bytes).
pub struct Client {
    child: Child,
    pub stdin: ChildStdin,
    pub stdout: BufReader<ChildStdout>,
}

impl Client {
    /// Starts `quadnav serve SCENARIO --controller CONTROLLER` from the repository root.
    pub fn start(scenario: &str, controller: &str) -> Self {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut child = Command::new(env!("CARGO_BIN_EXE_quadnav"))
            .current_dir(root)
            .args(["serve", scenario, "--controller", controller])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("server starts");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = BufReader::new(child.stdout.take().expect("stdout"));
        Self {
            child,
            stdin,
            stdout,
        }
    }

    /// Sends one line (a newline is appended) and returns the raw reply line.
    pub fn ask_raw(&mut self, line: &[u8]) -> String {
        self.stdin.write_all(line).expect("write");
        self.stdin.write_all(b"\n").expect("write");
        self.stdin.flush().expect("flush");
        let mut reply = String::new();
        self.stdout.read_line(&mut reply).expect("read");
        reply
    }

    /// Sends one line and parses the reply, which must be one JSON object without `null`.
    pub fn ask(&mut self, line: &str) -> serde_json::Value {
        let raw = self.ask_raw(line.as_bytes());
        assert!(!raw.contains("null"), "a reply holds null: {raw}");
        serde_json::from_str(&raw).expect("reply is one JSON object")
    }

    /// Closes stdin and returns the server's exit code.
    pub fn finish(self) -> i32 {
        drop(self.stdin);
        let mut child = self.child;
        child.wait().expect("exits").code().unwrap_or(-1)
    }
}
