"""swerve: reactive obstacle avoidance for Dynamic Movement Primitives.

After Pairet et al., "Learning Generalisable Coupling Terms for Obstacle Avoidance via
Low-dimensional Geometric Descriptors" (RA-L 2019): a DMP learned from a demonstration, a
dead-zone-free coupling term whose parameters a regressor chain predicts from the P-plane
section of each obstacle's unified ellipsoid, depth-camera perception, and route selection by
cost rings.

Arrays are numpy ``float64``: point sets ``(N, 3)`` (or organised ``(H, W, 3)``), vectors
``(3,)``, rotations ``(3, 3)`` whose columns are a body's axes in the world, poses ``(4, 4)``
homogeneous matrices. Large point sets are read in place (they must be C-contiguous
``float64``); bad input raises ``ValueError`` with a message naming it, unreadable files
``OSError``.

Learn from a demonstration, add an obstacle, get the avoiding path::

    import numpy as np, swerve
    dmp = swerve.Dmp.from_demonstration(t, positions)          # (N,), (N, 3)
    obstacle = swerve.Ellipsoid([0.5, 0.0, 0.0], [0.1, 0.1, 0.1])
    plan = swerve.Planner(dmp).plan(start, goal, [obstacle], clearance=0.1)
    plan.trajectory                                            # (M, 3)

3-D views of plans and perceptions: :mod:`swerve.viz` (``pip install "swerve[viz]"``).
"""

from ._swerve import (
    CouplingParameters,
    Dmp,
    Ellipsoid,
    EllipsoidFit,
    ObstacleDecision,
    OnlineAvoidance,
    PathMetrics,
    PerceivedObstacle,
    Perception,
    Plan,
    Planner,
    RegressorChain,
    Route,
    Section,
    Superquadric,
    SuperquadricFit,
    Table,
    TablePlane,
    Trajectory,
    __version__,
    fit_ellipsoid,
    fit_superquadric,
    perceive,
    perceive_depth,
    plan,
    read_cloud,
)

__all__ = [
    "CouplingParameters",
    "Dmp",
    "Ellipsoid",
    "EllipsoidFit",
    "ObstacleDecision",
    "OnlineAvoidance",
    "PathMetrics",
    "PerceivedObstacle",
    "Perception",
    "Plan",
    "Planner",
    "RegressorChain",
    "Route",
    "Section",
    "Superquadric",
    "SuperquadricFit",
    "Table",
    "TablePlane",
    "Trajectory",
    "__version__",
    "fit_ellipsoid",
    "fit_superquadric",
    "perceive",
    "perceive_depth",
    "plan",
    "read_cloud",
]
