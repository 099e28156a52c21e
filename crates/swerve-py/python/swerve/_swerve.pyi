"""Type stubs of the extension module swerve._swerve (re-exported by swerve)."""

import os
from typing import Any, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Vector = Union[Sequence[float], npt.NDArray[np.float64]]
"""Three numbers ``[x, y, z]``."""
Matrix = Union[Sequence[Sequence[float]], npt.NDArray[np.float64]]
"""A matrix listed by rows (3 x 3 rotation, 4 x 4 pose)."""
Points = npt.NDArray[np.float64]
"""A C-contiguous float64 array of shape ``(N, 3)`` (or ``(H, W, 3)`` where allowed)."""
F64 = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]

class Trajectory:
    """A rolled-out motion (world frame)."""

    @property
    def times(self) -> F64:
        """Time stamps (s), ``(N,)``."""
    @property
    def positions(self) -> F64:
        """Positions (m), ``(N, 3)``."""
    @property
    def velocities(self) -> F64:
        """Velocities (m/s), ``(N, 3)``."""
    def __len__(self) -> int: ...

class Dmp:
    """A Dynamic Movement Primitive (eqs 1-5) learned from a demonstration."""

    @staticmethod
    def from_demonstration(
        t: Union[Sequence[float], F64],
        positions: Points,
        velocities: Optional[Points] = None,
        accelerations: Optional[Points] = None,
        *,
        n_basis: int = 35,
        alpha_k: float = 0.5,
        alpha_z: float = 10.0,
        beta_z: Optional[float] = None,
        dt: float = 0.005,
    ) -> "Dmp":
        """Learns from time stamps ``(N,)`` and positions ``(N, 3)`` (world frame)."""
    @staticmethod
    def from_csv(
        path: PathLike,
        *,
        n_basis: int = 35,
        alpha_k: float = 0.5,
        alpha_z: float = 10.0,
        beta_z: Optional[float] = None,
        dt: float = 0.005,
    ) -> "Dmp":
        """Learns from a CSV file ``t,x,y,z[,vx,vy,vz[,ax,ay,az]]``."""
    @staticmethod
    def straight_line(
        *,
        n_basis: int = 35,
        alpha_k: float = 0.5,
        alpha_z: float = 10.0,
        beta_z: Optional[float] = None,
        dt: float = 0.005,
    ) -> "Dmp":
        """The DMP of a minimum-jerk straight line of 500 samples over ``T = 499 dt``."""
    def rollout(self, start: Vector, goal: Vector, tau: float = 1.0) -> Trajectory:
        """The unmodulated motion from ``start`` to ``goal`` lasting ``tau T``."""
    @property
    def duration(self) -> float:
        """The demonstration's duration ``T`` (s)."""
    @property
    def dt(self) -> float: ...
    @property
    def n_basis(self) -> int: ...
    @property
    def alpha_k(self) -> float: ...
    @property
    def alpha_z(self) -> float: ...
    @property
    def beta_z(self) -> float: ...

class Ellipsoid:
    """An ellipsoid ``{c + R diag(a) u : |u| <= 1}`` (the columns of ``R`` are its axes)."""

    def __init__(self, center: Vector, semi_axes: Vector, rotation: Optional[Matrix] = None) -> None: ...
    @staticmethod
    def sphere(center: Vector, radius: float) -> "Ellipsoid": ...
    @property
    def center(self) -> F64: ...
    @property
    def semi_axes(self) -> F64: ...
    @property
    def rotation(self) -> F64:
        """``(3, 3)``, its columns the axes in the world."""
    @property
    def quaternion(self) -> F64:
        """The rotation as ``[x, y, z, w]``."""
    def signed_distance(self, points: Union[Vector, Points]) -> Any:
        """Exact signed distance (m): a float for one point, ``(N,)`` for ``(N, 3)``."""
    def inside_outside(self, points: Union[Vector, Points]) -> Any:
        """Eq. (10)'s ``F``: a float for one point, ``(N,)`` for ``(N, 3)``."""
    def closest_point(self, point: Vector) -> F64: ...
    def surface_samples(self, n: int) -> F64:
        """``n`` points spread over the surface, ``(n, 3)``."""

class Superquadric:
    """A superquadric (eq. 10): centre, semi-axes, exponents ``eps1``, ``eps2``, rotation."""

    def __init__(
        self,
        center: Vector,
        semi_axes: Vector,
        eps1: float = 1.0,
        eps2: float = 1.0,
        rotation: Optional[Matrix] = None,
    ) -> None: ...
    @property
    def center(self) -> F64: ...
    @property
    def semi_axes(self) -> F64: ...
    @property
    def eps1(self) -> float: ...
    @property
    def eps2(self) -> float: ...
    @property
    def rotation(self) -> F64: ...
    @property
    def quaternion(self) -> F64: ...
    def inside_outside(self, points: Union[Vector, Points]) -> Any: ...
    def radial_distance(self, points: Union[Vector, Points]) -> Any: ...
    def surface_samples(self, n: int) -> F64: ...

class EllipsoidFit:
    @property
    def ellipsoid(self) -> Ellipsoid: ...
    @property
    def residual(self) -> float:
        """RMS exact distance (m) of the inliers to the surface."""
    @property
    def inliers(self) -> int: ...

class SuperquadricFit:
    @property
    def superquadric(self) -> Superquadric: ...
    @property
    def residual(self) -> float: ...
    @property
    def inliers(self) -> int: ...

def fit_ellipsoid(
    points: Points,
    *,
    cost: str = "radial",
    robust: bool = True,
    max_iterations: int = 100,
    inlier_threshold: float = 3.0,
) -> EllipsoidFit:
    """Eq. (11)'s ellipsoid fit to ``(N, 3)`` float64 points (read in place)."""

def fit_superquadric(
    points: Points,
    *,
    cost: str = "radial",
    robust: bool = True,
    max_iterations: int = 100,
    inlier_threshold: float = 3.0,
    volume_floor: float = 0.0,
) -> SuperquadricFit:
    """Eq. (11)'s superquadric fit to ``(N, 3)`` float64 points (read in place)."""

class TablePlane:
    """A plane ``normal . p + offset = 0`` found by the perception."""

    @property
    def normal(self) -> F64: ...
    @property
    def offset(self) -> float: ...
    @property
    def inliers(self) -> int: ...
    def signed_distance(self, points: Union[Vector, Points]) -> Any: ...

class PerceivedObstacle:
    @property
    def ellipsoid(self) -> Ellipsoid:
        """The unified system-obstacle ellipsoid (dilated by the end-effector)."""
    @property
    def raw(self) -> EllipsoidFit:
        """The fit to the object's own points."""
    @property
    def superquadric(self) -> Optional[SuperquadricFit]: ...
    @property
    def n_points(self) -> int: ...
    @property
    def residual(self) -> float: ...
    @property
    def completed(self) -> bool: ...
    @property
    def label(self) -> int: ...

class Perception:
    """The table plane, the objects (largest first) and one label per input point."""

    @property
    def table(self) -> Optional[TablePlane]: ...
    @property
    def obstacles(self) -> list[PerceivedObstacle]: ...
    @property
    def labels(self) -> npt.NDArray[np.uint32]:
        """``(N,)``: 0 none, 1 table, ``2 + k`` for ``obstacles[k]``."""
    @property
    def points(self) -> Optional[F64]:
        """The cloud in the results' frame, ``(N, 3)`` (None for a scene's perceptions)."""
    def points_of(self, k: int) -> F64: ...

def perceive(
    points: Points,
    camera_pose: Optional[Matrix] = None,
    ee_box: Optional[Vector] = None,
    *,
    detect_table: bool = True,
    voxel_size: float = 0.006,
    superquadrics: bool = True,
    complete_unseen: bool = True,
    contain_points: bool = True,
    max_fit_points: int = 150,
) -> Perception:
    """The perception pipeline on an ``(N, 3)`` or ``(H, W, 3)`` cloud (camera frame)."""

def perceive_depth(
    depth: npt.NDArray[np.uint16],
    intrinsics: Union[Mapping[str, float], Matrix],
    camera_pose: Optional[Matrix] = None,
    ee_box: Optional[Vector] = None,
    *,
    detect_table: bool = True,
    voxel_size: float = 0.006,
    superquadrics: bool = True,
    complete_unseen: bool = True,
    contain_points: bool = True,
    max_fit_points: int = 150,
) -> Perception:
    """The perception of an ``(H, W)`` uint16 depth image in millimetres."""

def read_cloud(path: PathLike) -> F64:
    """A PCD, PLY or XYZ file: ``(H, W, 3)`` if organised, else ``(N, 3)``."""

class CouplingParameters:
    """``(alpha, psi, kappa)`` of eq. (8)."""

    @property
    def alpha(self) -> float: ...
    @property
    def psi(self) -> float: ...
    @property
    def kappa(self) -> float: ...

class RegressorChain:
    """The regressor chain of Sec. IV-C."""

    @staticmethod
    def default() -> "RegressorChain":
        """The model shipped with the library."""
    @staticmethod
    def load(path: PathLike) -> "RegressorChain": ...
    def predict(self, section: Tuple[float, float], clearance: Optional[float] = None) -> CouplingParameters:
        """``RC(lambda', Delta)`` (``RC(lambda')`` without a clearance)."""

class PathMetrics:
    @property
    def min_clearance(self) -> float: ...
    @property
    def convergence(self) -> float: ...
    @property
    def arrived(self) -> bool: ...
    @property
    def arrival_time(self) -> Optional[float]: ...
    @property
    def overshoot(self) -> float: ...
    @property
    def collisions(self) -> int: ...
    @property
    def below_clearance(self) -> int: ...
    @property
    def length(self) -> float: ...

class Route:
    @property
    def omega(self) -> float: ...
    @property
    def direction(self) -> F64:
        """The side passed on (world frame)."""
    @property
    def detour(self) -> F64:
        """The detour point (world frame)."""
    @property
    def constrained_everywhere(self) -> bool: ...

class Section:
    @property
    def half_extents(self) -> Tuple[float, float]:
        """``lambda' = (lambda'_1, lambda'_2)`` (m)."""
    @property
    def extreme_point(self) -> F64: ...
    @property
    def center(self) -> F64: ...
    @property
    def normal(self) -> F64: ...
    def outline(self, n: int = 64) -> F64:
        """``n`` points round the section (world frame), ``(n, 3)``."""

class Table:
    """A table top ``normal . p + offset = 0``, kept ``margin`` (m) above."""

    def __init__(self, normal: Vector, offset: float, margin: float = 0.0) -> None: ...
    @property
    def normal(self) -> F64: ...
    @property
    def offset(self) -> float: ...
    @property
    def margin(self) -> float: ...

class ObstacleDecision:
    @property
    def ellipsoid(self) -> Ellipsoid: ...
    @property
    def engaged(self) -> bool: ...
    @property
    def guided(self) -> bool: ...
    @property
    def route(self) -> Optional[Route]: ...
    @property
    def section(self) -> Optional[Section]: ...
    @property
    def descriptor(self) -> Optional[Tuple[float, float]]: ...
    @property
    def requested_clearance(self) -> float: ...
    @property
    def parameters(self) -> Optional[CouplingParameters]: ...
    @property
    def min_clearance(self) -> float: ...
    @property
    def preplanned_min_clearance(self) -> float: ...

class Plan:
    """Both motions, the decisions per obstacle and the metrics."""

    @property
    def trajectory(self) -> F64:
        """Positions of the modulated motion, ``(N, 3)``."""
    @property
    def times(self) -> F64: ...
    @property
    def velocities(self) -> F64: ...
    @property
    def modulated(self) -> Trajectory: ...
    @property
    def preplanned(self) -> Trajectory: ...
    @property
    def time_scale(self) -> float: ...
    @property
    def requested_clearance(self) -> float: ...
    @property
    def metrics(self) -> PathMetrics: ...
    @property
    def preplanned_metrics(self) -> PathMetrics: ...
    @property
    def obstacles(self) -> list[ObstacleDecision]: ...
    @property
    def rollouts(self) -> int: ...
    @property
    def table(self) -> Optional[Table]: ...
    @property
    def frame(self) -> F64:
        """The local frame of start and goal (local -> world), ``(4, 4)``."""
    @property
    def perceptions(self) -> list[Perception]: ...
    def __len__(self) -> int: ...

class Planner:
    """The planner: a DMP, a regressor chain and the options."""

    def __init__(
        self,
        dmp: Optional[Dmp] = None,
        chain: Optional[RegressorChain] = None,
        *,
        paper: bool = False,
        directions: int = 72,
        time_scaling: bool = True,
        refinement: int = 4,
        route_retries: int = 2,
        engage_only_needed: bool = True,
        guide_only_needed: bool = True,
        equivalent_section: bool = True,
        path_relative: bool = True,
        goal_release: bool = True,
        goal_plane: bool = True,
        rejoin: bool = True,
        barrier: bool = True,
        reach: bool = True,
        hold: Union[bool, float, None] = 5.0,
    ) -> None: ...
    def plan(
        self,
        start: Vector,
        goal: Vector,
        obstacles: Optional[Iterable[Ellipsoid]] = None,
        *,
        clearance: float = 0.15,
        table: Union[Table, TablePlane, Mapping[str, Any], None] = None,
        workspace: Optional[Mapping[str, Any]] = None,
    ) -> Plan: ...

def plan(
    scene: Union[Mapping[str, Any], PathLike],
    *,
    chain: Optional[RegressorChain] = None,
    paper: bool = False,
    directions: int = 72,
    time_scaling: bool = True,
    refinement: int = 4,
    route_retries: int = 2,
    engage_only_needed: bool = True,
    guide_only_needed: bool = True,
    equivalent_section: bool = True,
    path_relative: bool = True,
    goal_release: bool = True,
    goal_plane: bool = True,
    rejoin: bool = True,
    barrier: bool = True,
    reach: bool = True,
    hold: Union[bool, float, None] = 5.0,
) -> Plan:
    """Plans a scene: a dict with the scene file's keys, or a TOML/JSON scene file."""

class OnlineAvoidance:
    """Obstacle avoidance one control tick at a time."""

    def __init__(
        self,
        start: Vector,
        goal: Vector,
        obstacles: Optional[Iterable[Ellipsoid]] = None,
        *,
        clearance: float = 0.15,
        capacity: int = 8,
        tolerance: float = 0.005,
        dmp: Optional[Dmp] = None,
        chain: Optional[RegressorChain] = None,
        table: Union[Table, TablePlane, Mapping[str, Any], None] = None,
        workspace: Optional[Mapping[str, Any]] = None,
        paper: bool = False,
        directions: int = 72,
        time_scaling: bool = True,
        refinement: int = 4,
        route_retries: int = 2,
        engage_only_needed: bool = True,
        guide_only_needed: bool = True,
        equivalent_section: bool = True,
        path_relative: bool = True,
        goal_release: bool = True,
        goal_plane: bool = True,
        rejoin: bool = True,
        barrier: bool = True,
        reach: bool = True,
        hold: Union[bool, float, None] = 5.0,
    ) -> None: ...
    def update_obstacles(self, obstacles: Iterable[Ellipsoid]) -> bool:
        """Gives the current obstacles; returns whether the decisions were made again."""
    def refine(self, steps: int = 100) -> bool:
        """Advances the last re-decision's refinement; returns whether it installed better decisions."""
    @property
    def refining(self) -> bool: ...
    def step(self, measured: Optional[Tuple[Vector, Vector]] = None) -> Tuple[F64, F64]:
        """One tick: the commanded ``(position, velocity)``."""
    @property
    def done(self) -> bool: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def decisions(self) -> int: ...
    @property
    def engaged(self) -> int: ...
