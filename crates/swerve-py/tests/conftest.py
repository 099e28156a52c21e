"""What the tests share: the repository's folders and the `swerve` command-line tool, the
Rust side of the comparisons (SWERVE_BIN, or built by cargo from this checkout)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "data"
SCENES = REPO / "crates" / "swerve" / "tests" / "data"
EXAMPLES = REPO / "examples" / "python"


@pytest.fixture(scope="session")
def swerve_cli() -> Path:
    """The `swerve` binary: $SWERVE_BIN, else `cargo build --release -p swerve-cli`."""
    given = os.environ.get("SWERVE_BIN")
    if given:
        path = Path(given)
        assert path.is_file(), f"SWERVE_BIN={given} is not a file"
        return path
    build = subprocess.run(
        ["cargo", "build", "--release", "-p", "swerve-cli", "--message-format=json"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    for line in build.stdout.splitlines():
        message = json.loads(line)
        if message.get("reason") == "compiler-artifact" and message.get("executable"):
            if message["target"]["name"] == "swerve":
                return Path(message["executable"])
    raise AssertionError("cargo built no `swerve` executable")
