"""Speed of the Python package against the Rust figures of `swerve bench`, measured in one run.

    python crates/swerve-py/bench.py [--rounds N] [--swerve PATH] [--reference PATH]

Figures (each the median over batches of the time per call, after a warm-up batch, as
`swerve bench` measures its own):

- `online_step_1obs`: `OnlineAvoidance.step()` with one engaged obstacle (target <= 2 us);
- `plan_5obs`: the five ellipsoids of `swerve bench`'s `plan_5obs` planned by
  `Planner.plan`, against Rust's `plan_5obs` (target: within 10 %);
- `plan_5obs_scene`: `swerve.plan` of the same five obstacles as a scene dict, against the
  reference program's `plan_scene --time` of the same scene as a file (reading the scene and
  learning its straight-line DMP, 1.2 ms, are part of both; `plan_5obs` has neither);
- `perceive_frame_640x480`: `swerve.perceive` of the real Kinect frame `data/mosd/learn33.pcd`
  as an `(480, 640, 3)` array, against Rust's figure of the same name (target: within 10 %).

The Rust and the Python figures alternate over `--rounds` rounds (a neighbour's load then
weighs on both); the median of the rounds is reported with the ratio Python / Rust.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import statistics
import subprocess
import sys
import time
from pathlib import Path

import swerve

REPO = Path(__file__).resolve().parents[2]


def median_per_call(f, calls: int, batches: int) -> float:
    """The median over `batches` of the mean time (s) per call of `f`, after one warm-up."""
    for _ in range(calls):
        f()
    samples = []
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(calls):
            f()
        samples.append((time.perf_counter() - start) / calls)
    return statistics.median(samples)


def five_obstacles():
    """`swerve bench`'s plan_5obs: five ellipsoids along a 1.5 m baseline, Delta = 0.1."""
    return [
        {"center": [0.25 + 0.25 * i, 0.02 * (i - 2), 0.01 * i], "semi_axes": [0.05, 0.06, 0.05]}
        for i in range(5)
    ]


def five_obstacle_scene():
    """plan_5obs as a scene (the scene file's keys)."""
    return {
        "start": [0.0, 0.0, 0.0],
        "goal": [1.5, 0.0, 0.0],
        "requested_clearance": 0.1,
        "obstacles": [dict(type="ellipsoid", **o) for o in five_obstacles()],
    }


def python_figures() -> dict[str, float]:
    """Seconds per call of each Python figure."""
    figures = {}

    obstacle = swerve.Ellipsoid([0.5, 0.02, 0.0], [0.1, 0.1, 0.1])
    online = swerve.OnlineAvoidance([0, 0, 0], [1, 0, 0], [obstacle])
    assert online.engaged == 1
    figures["online_step_1obs"] = median_per_call(online.step, 10_000, 51)

    planner = swerve.Planner()
    ellipsoids = [swerve.Ellipsoid(o["center"], o["semi_axes"]) for o in five_obstacles()]
    start, goal = [0.0, 0.0, 0.0], [1.5, 0.0, 0.0]
    figures["plan_5obs"] = median_per_call(
        lambda: planner.plan(start, goal, ellipsoids, clearance=0.1), 5, 11
    )
    scene = five_obstacle_scene()
    figures["plan_5obs_scene"] = median_per_call(lambda: swerve.plan(scene), 5, 11)

    cloud = swerve.read_cloud(REPO / "data" / "mosd" / "learn33.pcd")
    figures["perceive_frame_640x480"] = median_per_call(lambda: swerve.perceive(cloud), 1, 21)
    return figures


UNITS = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def rust_figures(binary: Path, reference: Path, scene: Path) -> dict[str, float]:
    """Seconds per call of `swerve bench`'s plan_5obs and perceive_frame_640x480, and of the
    reference program's plan of `scene`."""
    units = UNITS
    figures = {}
    out = subprocess.run(
        [reference, scene, "--time"], capture_output=True, text=True, check=True
    ).stdout
    figure, value, unit = out.split()
    figures[figure] = float(value) * units[unit]
    for name in ("plan_5obs", "perceive_frame_640x480"):
        out = subprocess.run(
            [binary, "bench", "--filter", name], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout
        for line in out.splitlines():
            figure, value, unit = line.split()
            if figure == name:
                figures[name] = float(value) * units[unit]
    return figures


def reference_binary(given: str | None) -> Path:
    """The reference program: --reference, $SWERVE_PLAN_SCENE, else built by cargo."""
    given = given or os.environ.get("SWERVE_PLAN_SCENE")
    if given:
        return Path(given)
    subprocess.run(["cargo", "build", "--release", "-p", "swerve-py-reference"], cwd=REPO, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", REPO / "target")
    return Path(target) / "release" / "plan_scene"


def swerve_binary(given: str | None) -> Path:
    """The `swerve` CLI: --swerve, $SWERVE_BIN, else built by cargo."""
    given = given or os.environ.get("SWERVE_BIN")
    if given:
        return Path(given)
    subprocess.run(["cargo", "build", "--release", "-p", "swerve-cli"], cwd=REPO, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", REPO / "target")
    return Path(target) / "release" / "swerve"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--swerve", help="the swerve binary (default: $SWERVE_BIN or cargo's)")
    parser.add_argument(
        "--reference", help="the plan_scene program (default: $SWERVE_PLAN_SCENE or cargo's)"
    )
    args = parser.parse_args()
    binary = swerve_binary(args.swerve)
    reference = reference_binary(args.reference)

    python_runs, rust_runs = [], []
    with tempfile.TemporaryDirectory() as folder:
        scene = Path(folder) / "plan_5obs.json"
        scene.write_text(json.dumps(five_obstacle_scene()))
        for _ in range(args.rounds):
            rust_runs.append(rust_figures(binary, reference, scene))
            python_runs.append(python_figures())
    med = lambda runs, name: statistics.median(run[name] for run in runs)  # noqa: E731

    rows = [
        ("online_step_1obs", None, "us", 2.0, "<= 2 us"),
        ("plan_5obs", "plan_5obs", "ms", None, "ratio <= 1.10"),
        ("plan_5obs_scene", "plan_scene", "ms", None, "ratio <= 1.10"),
        ("perceive_frame_640x480", "perceive_frame_640x480", "ms", None, "ratio <= 1.10"),
    ]
    scale = {"us": 1e6, "ms": 1e3}
    print(f"# {args.rounds} round(s), swerve {swerve.__version__}, Python {sys.version.split()[0]}")
    print(f"{'figure':<26} {'python':>12} {'rust':>12} {'ratio':>7}  target (rust figure)")
    spread = lambda runs, name, unit: "/".join(  # noqa: E731
        f"{run[name] * scale[unit]:.3g}" for run in runs
    )
    failed = False
    for name, rust_name, unit, limit, target in rows:
        mine = med(python_runs, name) * scale[unit]
        if rust_name is None:
            ok = mine <= limit
            print(f"{name:<26} {mine:>9.3f} {unit} {'-':>12} {'-':>7}  {target} {'ok' if ok else 'MISSED'}")
        else:
            theirs = med(rust_runs, rust_name) * scale[unit]
            ratio = mine / theirs
            ok = ratio <= 1.10
            print(
                f"{name:<26} {mine:>9.3f} {unit} {theirs:>9.3f} {unit} {ratio:>7.3f}  {target} "
                f"{'ok' if ok else 'MISSED'} ({rust_name})"
            )
        failed |= not ok
    print("\nper round (python | rust):")
    for name, rust_name, unit, _, _ in rows:
        rust = spread(rust_runs, rust_name, unit) if rust_name else "-"
        print(f"  {name:<26} {spread(python_runs, name, unit)} | {rust} {unit}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
