"""A matplotlib 3-D figure of a plan past two obstacles, written to a PNG (no notebook, no
display): python figure_3d.py [out.png]"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import swerve  # noqa: E402

obstacles = [swerve.Ellipsoid([0.35, 0.03, 0.0], [0.08, 0.1, 0.06]),
             swerve.Ellipsoid([0.7, -0.05, 0.05], [0.06, 0.06, 0.12])]
plan = swerve.Planner().plan([0, 0, 0], [1, 0, 0], obstacles, clearance=0.08)

ax = plt.figure(figsize=(7, 5)).add_subplot(projection="3d")
for e in obstacles:
    ax.scatter(*e.surface_samples(800).T, s=1, color="tab:orange", alpha=0.4)
ax.plot(*plan.preplanned.positions.T, "--", color="grey", label="pre-planned")
ax.plot(*plan.trajectory.T, color="tab:green", label="modulated")
detours = [d.route.detour for d in plan.obstacles if d.route is not None]
ax.scatter(*zip(*detours), color="tab:red", marker="x", label="detour points")
ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", aspect="equal")
ax.legend(loc="upper left")

out = sys.argv[1] if len(sys.argv) > 1 else "swerve_plan.png"
plt.savefig(out + ".tmp.png", dpi=120)
os.replace(out + ".tmp.png", out)  # written whole or not at all
print(f"wrote {out}")
