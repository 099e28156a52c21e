"""The Python API's behaviour on numbers that could be wrong: analytic cases, the library's
messages as ValueErrors, files as OSErrors, and the GIL released during the long calls."""

import threading

import numpy as np
import pytest
import swerve

from conftest import DATA


def minimum_jerk(start, goal, duration=2.495, n=500):
    t = np.linspace(0.0, duration, n)
    u = t / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return t, np.asarray(start) + np.outer(s, np.asarray(goal) - np.asarray(start))


def test_a_dmp_learned_from_a_straight_demonstration_is_the_straight_line_dmp():
    t, positions = minimum_jerk([0, 0, 0], [1, 0, 0])
    learned = swerve.Dmp.from_demonstration(t, positions)
    line = swerve.Dmp.straight_line()
    assert learned.duration == pytest.approx(line.duration, abs=1e-12)
    a = learned.rollout([0.2, 0.1, 0.0], [0.9, -0.3, 0.4]).positions
    b = line.rollout([0.2, 0.1, 0.0], [0.9, -0.3, 0.4]).positions
    # Finite-difference velocities against the exact ones: the same motion to a fraction of
    # a millimetre, ending on the goal.
    assert np.abs(a - b).max() < 5e-4
    assert np.linalg.norm(a[-1] - [0.9, -0.3, 0.4]) < 0.01
    assert len(line.rollout([0, 0, 0], [1, 0, 0], tau=2.0)) == 999


def test_distances_to_a_sphere_are_exact():
    e = swerve.Ellipsoid.sphere([1.0, 2.0, 3.0], 0.5)
    points = np.array([[1.0, 2.0, 3.0], [2.0, 2.0, 3.0], [1.0, 2.0, 4.5]])
    assert np.allclose(e.signed_distance(points), [-0.5, 0.5, 1.0], atol=1e-12)
    assert e.signed_distance([1.0, 2.0, 3.25]) == pytest.approx(-0.25, abs=1e-12)
    assert np.allclose(e.inside_outside(points), [0.0, 4.0, 9.0], atol=1e-12)


def test_a_turned_ellipsoid_keeps_its_axes():
    c, s = np.cos(0.3), np.sin(0.3)
    r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    e = swerve.Ellipsoid([0, 0, 0], [0.3, 0.1, 0.2], rotation=r)
    assert np.allclose(e.rotation, r, atol=1e-15)
    tip = r @ [0.3, 0, 0]
    assert e.signed_distance(tip) == pytest.approx(0.0, abs=1e-12)
    x, y, z, w = e.quaternion
    assert np.allclose([x, y, z, w], [0, 0, np.sin(0.15), np.cos(0.15)], atol=1e-12)


def test_fits_recover_a_box_and_an_ellipsoid():
    truth = swerve.Ellipsoid([0.2, 0.1, 0.7], [0.12, 0.08, 0.05])
    fit = swerve.fit_ellipsoid(truth.surface_samples(2000), robust=False)
    assert np.allclose(np.sort(fit.ellipsoid.semi_axes), [0.05, 0.08, 0.12], atol=1e-6)
    assert fit.residual < 1e-6 and fit.inliers == 2000
    box = swerve.Superquadric([0, 0, 0], [0.1, 0.06, 0.04], eps1=0.1, eps2=0.1)
    sq = swerve.fit_superquadric(box.surface_samples(3000), robust=False).superquadric
    assert np.allclose(np.sort(sq.semi_axes), [0.04, 0.06, 0.1], atol=2e-3)
    assert sq.eps1 < 0.3 and sq.eps2 < 0.3
    with pytest.raises(ValueError, match="cost"):
        swerve.fit_ellipsoid(truth.surface_samples(100), cost="huber")


def test_the_shipped_chain_predicts_inside_its_domain_and_takes_the_clearance():
    chain = swerve.RegressorChain.default()
    a = chain.predict((0.1, 0.1), 0.1)
    b = chain.predict((0.1, 0.1), 0.2)
    assert a.alpha > 0 and 0 < a.psi < np.pi and a.kappa > 0
    assert a != b
    assert chain.predict((0.1, 0.1)) == chain.predict((0.1, 0.1), None)
    with pytest.raises(ValueError, match="section"):
        chain.predict((0.0, 0.1), 0.1)


def test_a_plan_avoids_an_obstacle_on_the_baseline_and_keeps_the_clearance():
    e = swerve.Ellipsoid([0.5, 0.05, 0.0], [0.1, 0.08, 0.06])
    plan = swerve.Planner().plan([0, 0, 0], [1, 0, 0], [e], clearance=0.15)
    d = plan.obstacles[0]
    assert plan.preplanned_metrics.collisions == 1 and plan.metrics.collisions == 0
    assert plan.metrics.min_clearance >= 0.98 * 0.15 and plan.metrics.arrived
    assert d.engaged and d.route is not None and plan.time_scale > 1
    # The detour is the obstacle's extreme point on the route's side pushed out by Delta.
    assert e.signed_distance(d.route.detour) == pytest.approx(0.15, abs=0.02)
    assert np.linalg.norm(d.route.direction) == pytest.approx(1.0)
    assert np.allclose(e.signed_distance(d.section.outline(32)), 0.0, atol=1e-9)
    paper = swerve.Planner(paper=True).plan([0, 0, 0], [1, 0, 0], [e], clearance=0.15)
    assert paper.rollouts == 1


def test_the_terms_confined_to_the_obstacle_and_the_hold_can_be_turned_off():
    e = swerve.Ellipsoid.sphere([0.5, 0.02, 0.0], 0.05)
    plans = {
        "confined": swerve.Planner(rejoin=False).plan([0, 0, 0], [1, 0, 0], [e], clearance=0.05),
        "free": swerve.Planner(reach=False, hold=None, rejoin=False).plan(
            [0, 0, 0], [1, 0, 0], [e], clearance=0.05),
        "held harder": swerve.Planner(hold=8.0, rejoin=False).plan(
            [0, 0, 0], [1, 0, 0], [e], clearance=0.05),
        "rejoined": swerve.Planner(rejoin=True).plan([0, 0, 0], [1, 0, 0], [e], clearance=0.05),
    }
    def stray(plan):  # how far the path is from the pre-planned one beyond 2 Delta of the ball
        pre = plan.preplanned.positions
        far = [p for p in plan.modulated.positions if e.signed_distance(np.array([p]))[0] > 0.1]
        return max(np.linalg.norm(pre - p, axis=1).min() for p in far)
    for name, plan in plans.items():
        assert plan.metrics.collisions == 0 and plan.metrics.arrived, name
    assert stray(plans["confined"]) < 0.5 * stray(plans["free"])
    assert stray(plans["held harder"]) <= stray(plans["confined"]) + 1e-3
    # Rejoined, the path beyond the band is the pre-planned one's (REJOIN_STRAY: 1 mm).
    assert stray(plans["rejoined"]) <= max(1e-3, stray(plans["confined"]))
    assert plans["rejoined"].metrics.min_clearance >= 0.95 * 0.05
    with pytest.raises(ValueError, match="rejoin"):
        swerve.Planner(rejoin="no")
    with pytest.raises(ValueError, match="hold"):
        swerve.Planner(hold=0.5)
    unplaned = swerve.Planner(goal_plane=False).plan([0, 0, 0], [1, 0, 0], [e], clearance=0.05)
    assert unplaned.metrics.arrived and unplaned.metrics.arrival_time > 0.0
    assert 0.0 <= plans["confined"].metrics.overshoot < 0.005
    with pytest.raises(ValueError, match="goal_plane"):
        swerve.Planner(goal_plane="no")
    with pytest.raises(ValueError, match="barrier"):
        swerve.Planner(barrier="yes")


def test_the_library_messages_are_value_errors():
    planner = swerve.Planner()
    with pytest.raises(ValueError, match="encloses the start"):
        planner.plan([0, 0, 0], [1, 0, 0], [swerve.Ellipsoid.sphere([0, 0, 0], 0.1)])
    with pytest.raises(ValueError, match=r"obstacles\[1\]: expected a swerve.Ellipsoid, got list"):
        planner.plan([0, 0, 0], [1, 0, 0], [swerve.Ellipsoid.sphere([5, 0, 0], 0.1), [0.5, 0, 0]])
    with pytest.raises(ValueError, match="semi-axes"):
        swerve.Ellipsoid([0, 0, 0], [0.1, -0.1, 0.1])
    with pytest.raises(ValueError, match="clearence"):
        swerve.plan({"start": [0, 0, 0], "goal": [1, 0, 0], "clearence": 0.1})
    with pytest.raises(ValueError, match=r"obstacles\[0\].semi_axes"):
        swerve.plan({"start": [0, 0, 0], "goal": [1, 0, 0], "obstacles": [
            {"type": "ellipsoid", "center": [0.5, 0, 0], "semi_axes": [0.1, 0, 0.1]}]})
    with pytest.raises(ValueError, match="workspace"):
        planner.plan([0, 0, 0], [1, 0, 0], workspace={"type": "sphere", "center": [0, 0, 0], "radius": -1})
    with pytest.raises(TypeError, match="refinment"):
        swerve.Planner(refinment=2)
    with pytest.raises(TypeError, match="not JSON"):
        swerve.plan({"start": [0, 0, 0], "goal": [1, 0, 0], "obstacles": [object()]})


def test_files_that_cannot_be_read_are_os_errors(tmp_path):
    with pytest.raises(FileNotFoundError) as missing:
        swerve.plan(tmp_path / "nope.toml")
    assert missing.value.filename == str(tmp_path / "nope.toml")
    with pytest.raises(FileNotFoundError):
        swerve.read_cloud(tmp_path / "nope.pcd")
    with pytest.raises(FileNotFoundError):
        swerve.Dmp.from_csv(tmp_path / "nope.csv")
    (tmp_path / "bad.pcd").write_text("VERSION 0.7\nFIELDS x y\n")
    with pytest.raises(ValueError, match="bad.pcd|PCD"):
        swerve.read_cloud(tmp_path / "bad.pcd")


def test_a_real_frame_is_perceived_in_the_world_frame_of_a_camera_pose():
    cloud = swerve.read_cloud(DATA / "mosd" / "learn33.pcd")
    assert cloud.shape == (480, 640, 3)
    in_camera = swerve.perceive(cloud)
    pose = np.eye(4)
    pose[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
    pose[:3, 3] = [0.1, -0.2, 1.0]
    in_world = swerve.perceive(cloud, camera_pose=pose)
    assert len(in_camera.obstacles) == len(in_world.obstacles) == 5
    assert np.array_equal(in_camera.labels, in_world.labels)
    # The raw fits move with the camera (the unified ellipsoids do not quite: the
    # end-effector's box keeps its axes in the world).
    for a, b in zip(in_camera.obstacles, in_world.obstacles):
        moved = pose[:3, :3] @ a.raw.ellipsoid.center + pose[:3, 3]
        assert np.allclose(b.raw.ellipsoid.center, moved, atol=1e-9)
        assert np.allclose(b.raw.ellipsoid.rotation, pose[:3, :3] @ a.raw.ellipsoid.rotation, atol=1e-9)
    assert in_world.table.normal @ pose[:3, :3] @ in_camera.table.normal == pytest.approx(1.0)
    assert len(in_world.points_of(0)) == in_world.obstacles[0].n_points
    valid = np.isfinite(in_camera.points).all(axis=1)
    expected = in_camera.points[valid] @ pose[:3, :3].T + pose[:3, 3]
    assert np.allclose(in_world.points[valid], expected, atol=1e-12)


def test_perception_releases_the_gil():
    cloud = swerve.read_cloud(DATA / "mosd" / "learn33.pcd")
    ticks = []
    running = threading.Event()
    running.set()

    def count():
        while running.is_set():
            ticks.append(1)

    thread = threading.Thread(target=count)
    thread.start()
    try:
        before = len(ticks)
        swerve.perceive(cloud)
        during = len(ticks) - before
    finally:
        running.clear()
        thread.join()
    # Holding the GIL through the call, the counter could not have moved at all.
    assert during > 1000, during


def test_an_online_loop_avoids_an_obstacle_that_moves_into_the_path():
    start, goal = np.zeros(3), np.array([1.0, 0.0, 0.0])
    off, on = np.array([0.6, 0.6, 0.0]), np.array([0.6, 0.02, 0.0])
    online = swerve.OnlineAvoidance(start, goal, [swerve.Ellipsoid.sphere(off, 0.1)], clearance=0.12)
    assert online.engaged == 0 and online.decisions == 1
    path, redecided = [], 0
    while not online.done:
        s = np.clip((online.time - 0.3) / 0.2, 0.0, 1.0)
        jitter = 0.001 * np.sin(40 * online.time)  # below the tolerance: no new decision
        redecided += online.update_obstacles([swerve.Ellipsoid.sphere(off + s * (on - off) + [0, jitter, 0], 0.1)])
        position, velocity = online.step()
        assert position.shape == velocity.shape == (3,)
        for _ in range(1000):  # in small slices: each call is bounded, the refinement ends
            if not online.refining:
                break
            online.refine(5)
        assert not online.refining
        path.append(position)
    assert 0 < redecided < 60 and online.decisions == redecided + 1
    assert swerve.Ellipsoid.sphere(on, 0.1).signed_distance(np.array(path)).min() > 0.1
    assert np.linalg.norm(path[-1] - goal) < 0.05
    with pytest.raises(ValueError, match="capacity"):
        online.update_obstacles([swerve.Ellipsoid.sphere(on, 0.1)] * 9)
