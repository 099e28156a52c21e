"""A rerun recording of a plan and of the perception it came from: the Kinect frame's cloud,
table, superquadrics and unified ellipsoids, both paths, the P-plane sections and the detour
points. python rerun_recording.py [out.rrd], then: rerun out.rrd (needs swerve[viz])."""

import sys
from pathlib import Path

import numpy as np
import swerve
import swerve.viz

cloud = swerve.read_cloud(Path(__file__).resolve().parents[2] / "data" / "mosd" / "learn0.pcd")
seen = swerve.perceive(cloud)
centres = np.array([o.ellipsoid.center for o in seen.obstacles])
up = seen.table.normal
start = centres.mean(axis=0) + 0.3 * np.cross(up, [1.0, 0.0, 0.0]) + 0.05 * up
goal = centres.mean(axis=0) - 0.3 * np.cross(up, [1.0, 0.0, 0.0]) + 0.05 * up
plan = swerve.Planner().plan(start, goal, [o.ellipsoid for o in seen.obstacles],
                             clearance=0.05, table=seen.table)

out = sys.argv[1] if len(sys.argv) > 1 else "swerve.rrd"
swerve.viz.save(out, plans=[plan], perceptions=[seen])
print(f"wrote {out}: {len(seen.obstacles)} object(s), {plan.metrics.collisions} collision(s)")
