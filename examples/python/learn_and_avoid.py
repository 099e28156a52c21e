"""Learn a DMP from a real human demonstration (LASA "WShape"), put an obstacle on the path the
demonstration took, and get the path that avoids it with the learned coupling term."""

from pathlib import Path

import numpy as np
import swerve

data = Path(__file__).resolve().parents[2] / "data" / "lasa" / "WShape.csv"
t, x, y = np.loadtxt(data, delimiter=",", comments="#", skiprows=3).T
positions = np.column_stack([x, y, np.zeros_like(x)])  # a planar demonstration, z = 0

dmp = swerve.Dmp.from_demonstration(t, positions)
start, goal = positions[0], positions[-1]
obstacle = swerve.Ellipsoid(center=positions[len(t) // 2], semi_axes=[0.05, 0.05, 0.05])
plan = swerve.Planner(dmp).plan(start, goal, [obstacle], clearance=0.05)

print(f"unmodulated path: {plan.preplanned_metrics.min_clearance:+.3f} m from the obstacle")
print(f"avoiding path:    {plan.metrics.min_clearance:+.3f} m, "
      f"{1e3 * plan.metrics.convergence:.1f} mm from the goal, {len(plan)} samples")
