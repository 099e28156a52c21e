#!/usr/bin/env bash
# The Python package's CI: a fresh virtual environment, the test tools from PyPI, the wheel
# built and installed by the README's command (with the viz extra), the Rust program the
# comparisons run against (crates/swerve-py/reference), then pytest. Needs only a CPython
# >= 3.9 with pip and venv ($PYTHON, default python3) and the Rust toolchain that builds the
# rest of the workspace. Any failure stops it with a non-zero exit, pytest's "no tests ran"
# (5) included.
set -euo pipefail
crate="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$crate/../.." && pwd)"
python="${PYTHON:-python3}"
started=$SECONDS
step() { printf '\n== [%3ds] %s\n' "$((SECONDS - started))" "$*"; }

command -v "$python" >/dev/null || { echo "ci.sh: no $python (set PYTHON)" >&2; exit 1; }
command -v cargo >/dev/null || { echo "ci.sh: no cargo: the wheel is built from Rust" >&2; exit 1; }
"$python" -c 'import sys; assert sys.version_info >= (3, 9), sys.version' \
  || { echo "ci.sh: $python is older than 3.9" >&2; exit 1; }

venv="$(mktemp -d)/venv"
trap 'rm -rf "$(dirname "$venv")"' EXIT
step "virtual environment in $venv ($("$python" --version))"
"$python" -m venv "$venv"
py="$venv/bin/python"
"$py" -m pip install --quiet --upgrade pip

step "test tools from PyPI"
"$py" -m pip install --quiet "maturin>=1.16,<1.17" "pytest>=8" "numpy>=1.21" "matplotlib>=3.7"

step "the wheel: pip install \"./crates/swerve-py[viz]\""
(cd "$repo" && "$py" -m pip install --quiet "./crates/swerve-py[viz]")
"$py" -c 'import swerve, swerve.viz; print("swerve", swerve.__version__, "from", swerve.__file__)'

step "the Rust side of the comparisons: cargo build --release -p swerve-py-reference"
(cd "$repo" && cargo build --release --quiet -p swerve-py-reference)
target="$(cd "$repo" && cargo metadata --format-version 1 --no-deps \
  | "$py" -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
export SWERVE_PLAN_SCENE="$target/release/plan_scene"
test -x "$SWERVE_PLAN_SCENE" || { echo "ci.sh: no $SWERVE_PLAN_SCENE after the build" >&2; exit 1; }

step "pytest"
(cd "$repo" && "$py" -m pytest -q -p no:cacheprovider crates/swerve-py/tests)
step "done"
