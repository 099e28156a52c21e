"""The same numbers from Python as from Rust: `swerve.plan` of a scene against the JSON that
`plan_scene` (crates/swerve-py/reference) prints for the same scene file (`swerve plan`'s
perception, dilation and planner, and the whole trajectory at full precision), to 1e-12."""

import json
import subprocess

import numpy as np
import pytest
import swerve

from conftest import DATA, SCENES

TOLERANCE = 1e-12


def rust_plan(program, scene_path, *flags):
    """The Rust plan of the scene file, as JSON."""
    run = subprocess.run([program, scene_path, *flags], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def close(a, b):
    return np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=0, atol=TOLERANCE)


def assert_same(plan, report):
    assert plan.trajectory.shape == (len(report["t"]), 3)
    assert close(plan.times, report["t"])
    assert close(plan.trajectory, report["positions"])
    assert close(plan.velocities, report["velocities"])
    assert close(plan.time_scale, report["time_scale"])
    assert plan.rollouts == report["rollouts"]
    assert close(plan.requested_clearance, report["requested_clearance"])
    for metrics, rust in ((plan.metrics, report["modulated"]), (plan.preplanned_metrics, report["preplanned"])):
        assert close(metrics.min_clearance, rust["min_clearance"])
        assert close(metrics.convergence, rust["convergence"])
        assert close(metrics.length, rust["length"])
        assert (metrics.collisions, metrics.below_clearance) == (rust["collisions"], rust["below_clearance"])
    assert len(plan.obstacles) == len(report["obstacles"])
    to_world = plan.frame
    for mine, rust in zip(plan.obstacles, report["obstacles"]):
        assert close(mine.ellipsoid.center, rust["center"])
        assert close(mine.ellipsoid.semi_axes, rust["semi_axes"])
        assert close(mine.ellipsoid.rotation, rust["rotation"])
        assert (mine.engaged, mine.guided) == (rust["engaged"], rust["guided"])
        assert close(mine.min_clearance, rust["min_clearance"])
        assert close(mine.preplanned_min_clearance, rust["preplanned_min_clearance"])
        assert close(mine.requested_clearance, rust["requested_clearance"])
        if not mine.engaged:
            assert mine.route is None and rust["omega"] is None
            continue
        assert close(mine.route.omega, rust["omega"])
        detour = to_world @ np.append(rust["detour_local"], 1.0)
        assert close(mine.route.detour, detour[:3])
        assert close(mine.section.half_extents, rust["section"])
        assert close(mine.descriptor, rust["descriptor"])
        p = mine.parameters
        assert close([p.alpha, p.psi, p.kappa], rust["parameters"])


def test_a_crowded_scene_file_plans_as_in_rust(rust_plan_scene):
    scene = SCENES / "crowded_baseline.json"
    report = rust_plan(rust_plan_scene, scene)
    plan = swerve.plan(scene)
    assert len(plan.obstacles) == 4 and plan.rollouts > 1
    assert_same(plan, report)
    # The same scene as a dict (its keys, numpy arrays allowed) is the same plan.
    scene_dict = json.loads(scene.read_text())
    scene_dict["start"] = np.array(scene_dict["start"], dtype=float)
    assert_same(swerve.plan(scene_dict), report)


def test_planner_options_are_the_cli_flags(rust_plan_scene):
    scene = SCENES / "crowded_baseline.json"
    report = rust_plan(rust_plan_scene, scene, "--paper")
    assert_same(swerve.plan(scene, paper=True), report)
    report = rust_plan(rust_plan_scene, scene, "--refinement", "1", "--route-retries", "0")
    assert_same(swerve.plan(scene, refinement=1, route_retries=0), report)


def test_a_perceived_cloud_a_table_and_an_end_effector_plan_as_in_rust(rust_plan_scene, tmp_path):
    # The real milk-carton scan (13,704 points) as an obstacle, dilated by a gripper box,
    # with a table below: perception, dilation and the table's margin on both sides.
    scene = {
        "start": [-0.4, -0.14, 0.8],
        "goal": [0.35, -0.12, 0.8],
        "clearance": 0.06,
        "end_effector": {"size": [0.04, 0.06, 0.04]},
        "obstacles": [
            {"type": "cloud", "path": str(DATA / "pcl" / "milk.pcd")},
            {"type": "ellipsoid", "center": [0.2, -0.1, 0.8], "semi_axes": [0.04, 0.05, 0.04]},
        ],
        "table": {"normal": [0, 0, 1], "offset": -0.65},
    }
    path = tmp_path / "milk.json"
    path.write_text(json.dumps(scene))
    report = rust_plan(rust_plan_scene, path)
    plan = swerve.plan(scene)
    assert len(plan.perceptions) == 1 and len(plan.perceptions[0].obstacles) >= 1
    assert plan.table is not None and plan.table.margin == pytest.approx(0.02)
    assert all(o.engaged for o in plan.obstacles) and any(o.guided for o in plan.obstacles)
    assert plan.preplanned_metrics.collisions == 2 and plan.metrics.collisions == 0
    assert_same(plan, report)
    assert_same(swerve.plan(path), report)
