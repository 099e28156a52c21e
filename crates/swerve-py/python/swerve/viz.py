"""3-D views of plans and perceptions in rerun (``pip install "swerve[viz]"``).

Entities, under ``root`` (default ``"world"``):

- ``{root}/obstacles/{i}``: the unified system-obstacle ellipsoids of a plan (Sec. IV-B);
- ``{root}/table``: the table plane, a square patch about the obstacles;
- ``{root}/paths/preplanned`` and ``{root}/paths/modulated``: the DMP without and with the
  coupling terms;
- ``{root}/sections/{i}``: each engaged obstacle's P-plane section (the ellipse the regressor
  chain was given), ``{root}/detours/{i}``: its detour point and the route's direction;
- ``{root}/end_effector``: the end-effector along the modulated path on the ``time``
  timeline (seconds), or one point per :func:`log_state` call in an online loop;
- for a perception (``{root}/perception`` by default): ``cloud`` (coloured by label),
  ``table``, and per object ``obstacles/{k}/unified``, ``obstacles/{k}/raw`` and
  ``obstacles/{k}/superquadric`` (surface samples).

Every function takes ``recording=``, a ``rerun.RecordingStream``; without it the global
recording of ``rerun.init`` is used. :func:`save` writes a recording of plans and perceptions
to an ``.rrd`` file in one call.
"""

from __future__ import annotations

import os
from typing import Iterable, Optional

import numpy as np

try:
    import rerun as rr
except ImportError as error:  # pragma: no cover - depends on the environment
    raise ImportError(
        'swerve.viz needs rerun-sdk: pip install "swerve[viz]" (or pip install rerun-sdk)'
    ) from error

from . import Ellipsoid, Perception, Plan, Superquadric

#: Colours (RGB) of the entities.
COLORS = {
    "obstacle": (230, 120, 60),
    "raw": (120, 120, 120),
    "superquadric": (60, 160, 230),
    "table": (180, 160, 120),
    "preplanned": (150, 150, 150),
    "modulated": (40, 180, 90),
    "section": (200, 60, 200),
    "detour": (230, 30, 30),
    "end_effector": (250, 200, 30),
}


def _log(path: str, entity, recording, static: bool = False) -> None:
    if recording is None:
        rr.log(path, entity, static=static)
    else:
        recording.log(path, entity, static=static)


def _ellipsoids(ellipsoids: Iterable[Ellipsoid], color) -> "rr.Ellipsoids3D":
    ellipsoids = list(ellipsoids)
    return rr.Ellipsoids3D(
        centers=[e.center for e in ellipsoids],
        half_sizes=[e.semi_axes for e in ellipsoids],
        quaternions=[rr.Quaternion(xyzw=e.quaternion) for e in ellipsoids],
        colors=[color] * len(ellipsoids),
    )


def _table_patch(normal: np.ndarray, offset: float, around: np.ndarray, size: float):
    """A square of side ``size`` on the plane ``normal . p + offset = 0`` about the
    projection of ``around``, as a two-triangle mesh."""
    normal = np.asarray(normal, dtype=float)
    center = around - (normal @ around + offset) * normal
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    h = size / 2
    corners = [center + h * (a * u + b * v) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return rr.Mesh3D(
        vertex_positions=corners,
        triangle_indices=[[0, 1, 2], [0, 2, 3]],
        vertex_colors=[COLORS["table"]] * 4,
    )


def log_perception(
    perception: Perception,
    *,
    recording: Optional["rr.RecordingStream"] = None,
    root: str = "world/perception",
    superquadric_samples: int = 1500,
) -> None:
    """Logs what the camera saw: the cloud (coloured by label: 0 none, 1 table, 2 + k
    object k), the table plane, and per object its unified and raw ellipsoids and its
    superquadric's surface."""
    points = perception.points
    if points is not None:
        valid = np.isfinite(points).all(axis=1)
        _log(
            f"{root}/cloud",
            rr.Points3D(points[valid], class_ids=perception.labels[valid].astype(np.uint16)),
            recording,
            static=True,
        )
    obstacles = list(perception.obstacles)
    if perception.table is not None:
        centres = [o.ellipsoid.center for o in obstacles]
        around = np.mean(centres, axis=0) if centres else np.zeros(3)
        _log(
            f"{root}/table",
            _table_patch(perception.table.normal, perception.table.offset, around, 1.0),
            recording,
            static=True,
        )
    for k, o in enumerate(obstacles):
        base = f"{root}/obstacles/{k}"
        _log(f"{base}/unified", _ellipsoids([o.ellipsoid], COLORS["obstacle"]), recording, True)
        _log(f"{base}/raw", _ellipsoids([o.raw.ellipsoid], COLORS["raw"]), recording, True)
        if o.superquadric is not None:
            s: Superquadric = o.superquadric.superquadric
            _log(
                f"{base}/superquadric",
                rr.Points3D(
                    s.surface_samples(superquadric_samples),
                    colors=[COLORS["superquadric"]],
                    radii=0.002,
                ),
                recording,
                static=True,
            )


def log_plan(
    plan: Plan,
    *,
    recording: Optional["rr.RecordingStream"] = None,
    root: str = "world",
    animate: bool = True,
    timeline: str = "time",
) -> None:
    """Logs a plan: the obstacles, the table, both paths, the P-plane sections and detour
    points of the engaged obstacles, the perceptions of a scene, and (``animate``) the
    end-effector along the modulated path on ``timeline``."""
    decisions = list(plan.obstacles)
    if decisions:
        _log(
            f"{root}/obstacles",
            _ellipsoids([d.ellipsoid for d in decisions], COLORS["obstacle"]),
            recording,
            static=True,
        )
    if plan.table is not None:
        around = np.mean([plan.trajectory[0], plan.trajectory[-1]], axis=0)
        _log(
            f"{root}/table",
            _table_patch(plan.table.normal, plan.table.offset, around, 1.5),
            recording,
            static=True,
        )
    for name, trajectory in (("preplanned", plan.preplanned), ("modulated", plan.modulated)):
        _log(
            f"{root}/paths/{name}",
            rr.LineStrips3D([trajectory.positions], colors=[COLORS[name]], radii=0.003),
            recording,
            static=True,
        )
    for i, d in enumerate(decisions):
        if d.section is not None:
            outline = d.section.outline(96)
            _log(
                f"{root}/sections/{i}",
                rr.LineStrips3D([np.vstack([outline, outline[:1]])], colors=[COLORS["section"]]),
                recording,
                static=True,
            )
        if d.route is not None:
            detour = d.route.detour
            _log(
                f"{root}/detours/{i}",
                rr.Points3D([detour], colors=[COLORS["detour"]], radii=0.01),
                recording,
                static=True,
            )
            _log(
                f"{root}/routes/{i}",
                rr.Arrows3D(
                    origins=[d.ellipsoid.center],
                    vectors=[detour - d.ellipsoid.center],
                    colors=[COLORS["detour"]],
                ),
                recording,
                static=True,
            )
    for j, perception in enumerate(plan.perceptions):
        log_perception(perception, recording=recording, root=f"{root}/perceptions/{j}")
    if animate:
        rr.send_columns(
            f"{root}/end_effector",
            indexes=[rr.TimeColumn(timeline, duration=plan.times)],
            columns=rr.Points3D.columns(positions=plan.trajectory).partition(
                [1] * len(plan.times)
            ),
            recording=recording,
        )


def log_state(
    position,
    time: float,
    *,
    recording: Optional["rr.RecordingStream"] = None,
    root: str = "world",
    timeline: str = "time",
) -> None:
    """Logs the end-effector's position at ``time`` (s): one call per tick of an online loop
    (``OnlineAvoidance.step``)."""
    if recording is None:
        rr.set_time(timeline, duration=time)
    else:
        recording.set_time(timeline, duration=time)
    _log(
        f"{root}/end_effector",
        rr.Points3D([position], colors=[COLORS["end_effector"]], radii=0.01),
        recording,
    )


def log_obstacles(
    obstacles: Iterable[Ellipsoid],
    time: float,
    *,
    recording: Optional["rr.RecordingStream"] = None,
    root: str = "world",
    timeline: str = "time",
) -> None:
    """Logs the obstacles known at ``time`` (s), for an online loop whose obstacles move."""
    if recording is None:
        rr.set_time(timeline, duration=time)
    else:
        recording.set_time(timeline, duration=time)
    _log(f"{root}/obstacles", _ellipsoids(obstacles, COLORS["obstacle"]), recording)


def save(
    path: "str | os.PathLike[str]",
    *,
    plans: Iterable[Plan] = (),
    perceptions: Iterable[Perception] = (),
    application_id: str = "swerve",
) -> None:
    """Writes the plans (under ``world``, ``world/plans/1``, ...) and perceptions (under
    ``world/perception``, ``world/perception_1``, ...) to the ``.rrd`` file ``path``."""
    recording = rr.RecordingStream(application_id)
    recording.save(os.fspath(path))
    for i, plan in enumerate(plans):
        log_plan(plan, recording=recording, root="world" if i == 0 else f"world/plans/{i}")
    for i, perception in enumerate(perceptions):
        root = "world/perception" if i == 0 else f"world/perception_{i}"
        log_perception(perception, recording=recording, root=root)
    recording.flush()
    recording.disconnect()
