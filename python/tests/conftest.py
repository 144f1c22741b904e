"""Shared fixtures: the repository root, the CLI binary built by `cargo test --release` (or
`cargo build --release`), temporary scenario files."""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> str:
    """The `quadnav` binary of this clone (`QUADNAV_BIN` overrides)."""
    exe = os.environ.get("QUADNAV_BIN") or str(ROOT / "target" / "release" / "quadnav")
    if not Path(exe).is_file():
        found = shutil.which("quadnav")
        if found is None:
            pytest.fail(f"{exe} is missing: run `cargo build --release` first (or set QUADNAV_BIN)")
        exe = found
    return exe


def run_cli(cli: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run([cli, *args], capture_output=True, text=True, check=check, cwd=ROOT)
