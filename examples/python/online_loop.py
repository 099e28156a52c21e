"""A control loop at 200 Hz: an obstacle slides into the path while the robot moves, the
perception reports it every tick, and OnlineAvoidance re-decides only when it has moved."""

import numpy as np
import swerve

start, goal = np.zeros(3), np.array([1.0, 0.0, 0.0])
off, on = np.array([0.6, 0.6, 0.0]), np.array([0.6, 0.02, 0.0])
online = swerve.OnlineAvoidance(start, goal, [swerve.Ellipsoid.sphere(off, 0.1)], clearance=0.12)

path = []
while not online.done:
    s = np.clip((online.time - 0.3) / 0.2, 0.0, 1.0)  # it moves in between t = 0.3 and 0.5 s
    obstacle = swerve.Ellipsoid.sphere(off + s * (on - off), 0.1)
    online.update_obstacles([obstacle])
    position, velocity = online.step()
    path.append(position)

clearance = obstacle.signed_distance(np.array(path)).min()
print(f"{len(path)} ticks, {online.decisions} decisions, clearance {clearance:.3f} m, "
      f"{1e3 * np.linalg.norm(path[-1] - goal):.1f} mm from the goal")
