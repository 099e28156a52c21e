"""The rerun recordings: written to an .rrd, read back with the entities expected (skipped
only where rerun-sdk is not installed: it is the optional extra swerve[viz])."""

import numpy as np
import pytest
import swerve

from conftest import DATA

rr = pytest.importorskip("rerun")
viz = pytest.importorskip("swerve.viz")
from rerun.chunk import RrdReader  # noqa: E402


def read_back(path):
    """Per entity path, its rows (record batches), from the recording in `path`."""
    store = RrdReader(path).store()
    entities = {}
    for chunk in store.stream():
        entities.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return entities


def column(batches, name):
    """The values of the component column `name` (e.g. `Points3D:positions`), row by row."""
    rows = []
    for batch in batches:
        if name in batch.schema.names:
            rows.extend(batch.column(name).to_pylist())
    return rows


def test_a_plan_and_a_perception_are_written_and_read_back(tmp_path):
    cloud = swerve.read_cloud(DATA / "mosd" / "learn33.pcd")
    seen = swerve.perceive(cloud)
    obstacles = [swerve.Ellipsoid([0.5, 0.05, 0.0], [0.1, 0.08, 0.06]),
                 swerve.Ellipsoid([0.8, -0.3, 0.0], [0.05, 0.05, 0.05])]
    plan = swerve.Planner().plan([0, 0, 0], [1, 0, 0], obstacles, clearance=0.15,
                                 table=swerve.Table([0, 0, 1], 0.2))
    path = tmp_path / "plan.rrd"
    viz.save(path, plans=[plan], perceptions=[seen])
    entities = read_back(path)

    engaged = [i for i, d in enumerate(plan.obstacles) if d.engaged]
    assert engaged == [0]
    expected = {"/world/obstacles", "/world/table", "/world/paths/preplanned",
                "/world/paths/modulated", "/world/end_effector", "/world/perception/cloud",
                "/world/perception/table"}
    expected |= {f"/world/sections/{i}" for i in engaged}
    expected |= {f"/world/detours/{i}" for i in engaged}
    for k in range(len(seen.obstacles)):
        expected |= {f"/world/perception/obstacles/{k}/{part}" for part in ("unified", "raw", "superquadric")}
    assert expected <= set(entities), expected - set(entities)
    assert "/world/sections/1" not in entities  # not engaged: no section

    strip = column(entities["/world/paths/modulated"], "LineStrips3D:strips")[0][0]
    assert np.allclose(strip, plan.trajectory, atol=1e-6)  # rerun stores float32
    centres = column(entities["/world/obstacles"], "Ellipsoids3D:centers")[0]
    assert np.allclose(centres, [o.center for o in obstacles], atol=1e-6)
    positions = column(entities["/world/perception/cloud"], "Points3D:positions")[0]
    assert len(positions) == int(np.isfinite(cloud.reshape(-1, 3)).all(axis=1).sum())
    # The end-effector is animated along the modulated path, one row per sample.
    animated = column(entities["/world/end_effector"], "Points3D:positions")
    assert len(animated) == len(plan)
    assert np.allclose(animated[-1][0], plan.trajectory[-1], atol=1e-6)


def test_an_online_loop_is_recorded_over_time(tmp_path):
    path = tmp_path / "online.rrd"
    recording = rr.RecordingStream("swerve-online-test")
    recording.save(str(path))
    obstacle = swerve.Ellipsoid.sphere([0.5, 0.02, 0.0], 0.1)
    online = swerve.OnlineAvoidance([0, 0, 0], [1, 0, 0], [obstacle])
    ticks = 0
    while not online.done:
        position, _ = online.step()
        ticks += 1
        if ticks % 10 == 0:
            viz.log_state(position, online.time, recording=recording)
            viz.log_obstacles([obstacle], online.time, recording=recording)
    recording.flush()
    recording.disconnect()
    entities = read_back(path)
    assert len(column(entities["/world/end_effector"], "Points3D:positions")) == ticks // 10
    assert len(column(entities["/world/obstacles"], "Ellipsoids3D:centers")) == ticks // 10
