"""Perceive a real Kinect frame (five cylinders on a table, data/mosd/learn33.pcd), then plan a
motion across the table that passes the perceived objects and keeps off the table."""

from pathlib import Path

import numpy as np
import swerve

cloud = swerve.read_cloud(Path(__file__).resolve().parents[2] / "data" / "mosd" / "learn33.pcd")
seen = swerve.perceive(cloud)  # (480, 640, 3) in the camera frame, NaN where no depth
print(seen)

# From one end of the row of objects to the other, 3 cm above their centres.
centres = np.array([o.ellipsoid.center for o in seen.obstacles])
first, last = centres[np.argmin(centres[:, 0])], centres[np.argmax(centres[:, 0])]
up, along = seen.table.normal, (last - first) / np.linalg.norm(last - first)
start, goal = first - 0.3 * along + 0.03 * up, last + 0.3 * along + 0.03 * up

obstacles = [o.ellipsoid for o in seen.obstacles]
plan = swerve.Planner().plan(start, goal, obstacles, clearance=0.05, table=seen.table)
m = plan.metrics
print(f"{sum(o.engaged for o in plan.obstacles)} obstacle(s) engaged, min clearance "
      f"{m.min_clearance:.3f} m, {m.collisions} collision(s), arrived: {m.arrived}")
