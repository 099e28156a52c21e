"""What the tests share: the repository's folders and the Rust program the numbers are
compared with."""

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
def rust_plan_scene() -> Path:
    """The Rust side of the comparisons, `plan_scene` of `crates/swerve-py/reference`:
    $SWERVE_PLAN_SCENE, else built by `cargo build --release -p swerve-py-reference`."""
    given = os.environ.get("SWERVE_PLAN_SCENE")
    if given:
        path = Path(given)
        assert path.is_file(), f"SWERVE_PLAN_SCENE={given} is not a file"
        return path
    build = subprocess.run(
        ["cargo", "build", "--release", "-p", "swerve-py-reference", "--message-format=json"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    for line in build.stdout.splitlines():
        message = json.loads(line)
        if message.get("reason") == "compiler-artifact" and message.get("executable"):
            return Path(message["executable"])
    raise AssertionError("cargo built no plan_scene executable")
