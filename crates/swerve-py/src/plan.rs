//! `swerve.Plan` and the parts of it: the library's `Plan` (both trajectories, the decisions
//! per obstacle, the metrics) as Python values, converted once when the plan is made.
//!
//! The library keeps routes and sections in the local frame of start and goal; here they are
//! given in the world frame (the local frame is `Plan.frame`). Names follow the style guide:
//! `time_scale` for the duration factor `tau`, `min_clearance` for a path's smallest signed
//! distance, `requested_clearance` for `Delta`.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use swerve::action::frame::LocalFrame;
use swerve::decision::cost_rings::TableConstraint;
use swerve::geometry::section::PPlaneSection;
use swerve::planner::{ObstacleDecision, PathMetrics, Plan};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::arrays::{floats_out, points_out, pose_out, vector_out, vector3};
use crate::chain::PyCouplingParameters;
use crate::dmp::PyTrajectory;
use crate::ellipsoid::PyEllipsoid;
use crate::errors::ToPyResult;
use crate::perception::PyPerception;
use crate::planner::py_bool;

/// A plan: the modulated motion (``trajectory``, ``times``, ``velocities``), the unmodulated
/// one (``preplanned``), per obstacle its decisions (``obstacles``) and the metrics.
#[pyclass(frozen, module = "swerve", name = "Plan")]
pub struct PyPlan {
    /// Positions of the modulated motion (m, world frame), ``(N, 3)``.
    #[pyo3(get)]
    pub trajectory: Py<PyArray2<f64>>,
    /// Time stamps of the modulated motion (s), ``(N,)``.
    #[pyo3(get)]
    pub times: Py<PyArray1<f64>>,
    /// Velocities of the modulated motion (m/s), ``(N, 3)``.
    #[pyo3(get)]
    pub velocities: Py<PyArray2<f64>>,
    /// The modulated motion as a ``Trajectory``.
    #[pyo3(get)]
    pub modulated: Py<PyTrajectory>,
    /// The unmodulated DMP's motion.
    #[pyo3(get)]
    pub preplanned: Py<PyTrajectory>,
    /// The factor ``tau`` the duration was scaled by (Sec. IV-E).
    #[pyo3(get)]
    pub time_scale: f64,
    /// The requested clearance ``Delta`` (m).
    #[pyo3(get)]
    pub requested_clearance: f64,
    /// Metrics of the modulated motion.
    #[pyo3(get)]
    pub metrics: Py<PyPathMetrics>,
    /// Metrics of the unmodulated motion.
    #[pyo3(get)]
    pub preplanned_metrics: Py<PyPathMetrics>,
    /// Per obstacle, in the order of the request, its decisions.
    #[pyo3(get)]
    pub obstacles: Py<PyList>,
    /// Rollouts made (1 + refinements and route retries).
    #[pyo3(get)]
    pub rollouts: usize,
    /// The table the plan kept off, if any.
    #[pyo3(get)]
    pub table: Option<Py<PyTable>>,
    /// The local frame of start and goal (local -> world), a ``(4, 4)`` homogeneous matrix.
    #[pyo3(get)]
    pub frame: Py<PyArray2<f64>>,
    /// What perception saw on the way (a scene's clouds and depth frame), in order.
    #[pyo3(get)]
    pub perceptions: Py<PyList>,
}

impl PyPlan {
    /// The Python values of a library plan.
    pub fn new(py: Python<'_>, plan: &Plan, perceptions: Vec<PyPerception>) -> PyResult<Self> {
        let frame = &plan.frame;
        let obstacles = plan
            .obstacles
            .iter()
            .map(|o| Py::new(py, PyObstacleDecision::new(py, o, frame)?))
            .collect::<PyResult<Vec<_>>>()?;
        let perceptions = perceptions
            .into_iter()
            .map(|p| Py::new(py, p))
            .collect::<PyResult<Vec<_>>>()?;
        let modulated = &plan.modulated;
        Ok(Self {
            trajectory: points_out(py, &modulated.positions)?.unbind(),
            times: floats_out(py, &modulated.t).unbind(),
            velocities: points_out(py, &modulated.velocities)?.unbind(),
            modulated: Py::new(py, PyTrajectory::new(py, modulated)?)?,
            preplanned: Py::new(py, PyTrajectory::new(py, &plan.preplanned)?)?,
            time_scale: plan.time_scale,
            requested_clearance: plan.requested_clearance,
            metrics: Py::new(py, PyPathMetrics::from(&plan.metrics))?,
            preplanned_metrics: Py::new(py, PyPathMetrics::from(&plan.preplanned_metrics))?,
            obstacles: PyList::new(py, obstacles)?.unbind(),
            rollouts: plan.rollouts,
            table: plan
                .table
                .map(|t| Py::new(py, PyTable { inner: t }))
                .transpose()?,
            frame: pose_out(py, &isometry(frame))?.unbind(),
            perceptions: PyList::new(py, perceptions)?.unbind(),
        })
    }
}

#[pymethods]
impl PyPlan {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.trajectory.bind(py).len().unwrap_or(0)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let metrics = self.metrics.bind(py).repr()?;
        Ok(format!(
            "Plan({} samples, {} obstacle(s), time_scale={:.4}, rollouts={}, metrics={metrics})",
            self.__len__(py),
            self.obstacles.bind(py).len(),
            self.time_scale,
            self.rollouts
        ))
    }
}

/// The local frame as an isometry (local -> world).
fn isometry(frame: &LocalFrame) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(*frame.origin()),
        UnitQuaternion::from_matrix(frame.rotation()),
    )
}

/// Metrics of one path.
#[pyclass(frozen, module = "swerve", name = "PathMetrics")]
pub struct PyPathMetrics {
    /// The smallest signed distance to any obstacle (m; inf without obstacles).
    #[pyo3(get)]
    pub min_clearance: f64,
    /// Distance from the position at the nominal duration `tau T` to the goal (m; the paper's
    /// convergence).
    #[pyo3(get)]
    pub convergence: f64,
    /// Whether the motion arrived (at the goal and at rest) before its time limit.
    #[pyo3(get)]
    pub arrived: bool,
    /// When it arrived (s), or None.
    #[pyo3(get)]
    pub arrival_time: Option<f64>,
    /// How far (m) the path goes past the goal along its approach (a run through the goal
    /// and back included).
    #[pyo3(get)]
    pub overshoot: f64,
    /// Obstacles the path enters.
    #[pyo3(get)]
    pub collisions: usize,
    /// Obstacles passed closer than the requested clearance.
    #[pyo3(get)]
    pub below_clearance: usize,
    /// Path length (m).
    #[pyo3(get)]
    pub length: f64,
}

impl From<&PathMetrics> for PyPathMetrics {
    fn from(m: &PathMetrics) -> Self {
        Self {
            min_clearance: m.min_clearance,
            convergence: m.convergence,
            arrived: m.arrived,
            arrival_time: m.arrival_time,
            overshoot: m.overshoot,
            collisions: m.collisions,
            below_clearance: m.below_clearance,
            length: m.length,
        }
    }
}

#[pymethods]
impl PyPathMetrics {
    fn __repr__(&self) -> String {
        format!(
            "PathMetrics(min_clearance={:.6}, convergence={:.6}, arrived={}, overshoot={:.6}, \
             collisions={}, below_clearance={}, length={:.6})",
            self.min_clearance,
            self.convergence,
            py_bool(self.arrived),
            self.overshoot,
            self.collisions,
            self.below_clearance,
            self.length
        )
    }
}

/// The decisions for one obstacle.
#[pyclass(frozen, module = "swerve", name = "ObstacleDecision")]
pub struct PyObstacleDecision {
    /// The obstacle (world frame).
    #[pyo3(get)]
    pub ellipsoid: Py<PyEllipsoid>,
    /// Whether the motion is modulated for it.
    #[pyo3(get)]
    pub engaged: bool,
    /// Whether heading guidance (eq. 9) was added.
    #[pyo3(get)]
    pub guided: bool,
    /// The route round it (Sec. IV-D), for engaged obstacles.
    #[pyo3(get)]
    pub route: Option<Py<PyRoute>>,
    /// The P-plane section, for engaged obstacles.
    #[pyo3(get)]
    pub section: Option<Py<PySection>>,
    /// ``lambda'`` as given to the regressor chain, for engaged obstacles.
    #[pyo3(get)]
    pub descriptor: Option<(f64, f64)>,
    /// The clearance asked of the regressor chain (``Delta``, or its refined value).
    #[pyo3(get)]
    pub requested_clearance: f64,
    /// The predicted ``(alpha, psi, kappa)``, for engaged obstacles.
    #[pyo3(get)]
    pub parameters: Option<Py<PyCouplingParameters>>,
    /// The smallest signed distance of the modulated path to it (m).
    #[pyo3(get)]
    pub min_clearance: f64,
    /// The smallest signed distance of the unmodulated path to it (m).
    #[pyo3(get)]
    pub preplanned_min_clearance: f64,
}

impl PyObstacleDecision {
    fn new(py: Python<'_>, o: &ObstacleDecision, frame: &LocalFrame) -> PyResult<Self> {
        Ok(Self {
            ellipsoid: Py::new(py, PyEllipsoid { inner: o.ellipsoid })?,
            engaged: o.engaged,
            guided: o.guided,
            route: o
                .route
                .as_ref()
                .map(|r| {
                    Py::new(
                        py,
                        PyRoute {
                            omega: r.omega,
                            direction: frame.to_world_vector(&r.direction),
                            detour: frame.to_world_point(&r.detour),
                            constrained_everywhere: r.constrained_everywhere(),
                        },
                    )
                })
                .transpose()?,
            section: o
                .section
                .map(|s| {
                    Py::new(
                        py,
                        PySection {
                            section: s,
                            frame: *frame,
                        },
                    )
                })
                .transpose()?,
            descriptor: o.descriptor.map(Into::into),
            requested_clearance: o.requested_clearance,
            parameters: o
                .parameters
                .map(|p| Py::new(py, PyCouplingParameters::from(p)))
                .transpose()?,
            min_clearance: o.min_clearance,
            preplanned_min_clearance: o.preplanned_min_clearance,
        })
    }
}

#[pymethods]
impl PyObstacleDecision {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let e = self.ellipsoid.bind(py).repr()?;
        Ok(format!(
            "ObstacleDecision({e}, engaged={}, guided={}, min_clearance={:.6}, \
             preplanned_min_clearance={:.6})",
            py_bool(self.engaged),
            py_bool(self.guided),
            self.min_clearance,
            self.preplanned_min_clearance
        ))
    }
}

/// The route chosen round an obstacle by its cost ring (Sec. IV-D, eq. 12).
#[pyclass(frozen, module = "swerve", name = "Route")]
pub struct PyRoute {
    /// The ring's angle ``omega`` (rad, from the local +y towards the local +z).
    #[pyo3(get)]
    pub omega: f64,
    direction: Vector3<f64>,
    detour: Vector3<f64>,
    /// Whether every direction of the ring met the table or left the workspace (the route
    /// is then only the least bad).
    #[pyo3(get)]
    pub constrained_everywhere: bool,
}

#[pymethods]
impl PyRoute {
    /// The side the motion passes on, a unit vector (world frame), ``(3,)``.
    #[getter]
    fn direction<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.direction)
    }

    /// The detour point: the obstacle's extreme point on that side pushed out by the
    /// clearance (m, world frame), ``(3,)``.
    #[getter]
    fn detour<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.detour)
    }

    fn __repr__(&self) -> String {
        let d = &self.detour;
        format!(
            "Route(omega={:.6}, detour=[{:.6}, {:.6}, {:.6}])",
            self.omega, d.x, d.y, d.z
        )
    }
}

/// The P-plane section of an obstacle's ellipsoid (Sec. IV-A/B): the ellipse the plane
/// through its centre spanned by the motion's direction and the route cuts from it.
#[pyclass(frozen, module = "swerve", name = "Section")]
pub struct PySection {
    section: PPlaneSection,
    frame: LocalFrame,
}

#[pymethods]
impl PySection {
    /// ``lambda' = (lambda'_1, lambda'_2)``: the half-extents along the motion and across it
    /// (m).
    #[getter]
    fn half_extents(&self) -> (f64, f64) {
        (self.section.lambda.x, self.section.lambda.y)
    }

    /// The section's point farthest across the motion (m, world frame), ``(3,)``.
    #[getter]
    fn extreme_point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.frame.to_world_point(&self.section.extreme_point))
    }

    /// The plane's origin, the ellipsoid's centre (m, world frame), ``(3,)``.
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.frame.to_world_point(&self.section.frame.origin))
    }

    /// The plane's unit normal (world frame), ``(3,)``.
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(
            py,
            &self.frame.to_world_vector(&self.section.frame.normal()),
        )
    }

    /// ``n`` points round the section's ellipse (m, world frame), ``(n, 3)``.
    #[pyo3(signature = (n = 64))]
    fn outline<'py>(&self, py: Python<'py>, n: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = &self.section.ellipse;
        let points: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let angle = std::f64::consts::TAU * i as f64 / n as f64;
                let q = Vector2::new(e.semi_axes.x * angle.cos(), e.semi_axes.y * angle.sin());
                let local = self.section.frame.to_space(&e.from_local(&q));
                self.frame.to_world_point(&local)
            })
            .collect();
        points_out(py, &points)
    }

    fn __repr__(&self) -> String {
        let l = self.section.lambda;
        format!("Section(half_extents=({:.6}, {:.6}))", l.x, l.y)
    }
}

/// A table top ``normal . p + offset = 0`` (the normal pointing up into free space); the
/// end-effector's reference point keeps ``margin`` (m) above it.
///
/// Args:
///     normal: the normal ``[x, y, z]`` (normalised).
///     offset: the plane's offset (m).
///     margin: the height to keep above the surface (m).
#[pyclass(frozen, module = "swerve", name = "Table")]
pub struct PyTable {
    /// The library's table constraint.
    pub inner: TableConstraint,
}

#[pymethods]
impl PyTable {
    #[new]
    #[pyo3(signature = (normal, offset, margin = 0.0))]
    fn new(normal: &Bound<'_, PyAny>, offset: f64, margin: f64) -> PyResult<Self> {
        let inner =
            TableConstraint::new(vector3(normal, "table normal")?, offset, margin).py_err()?;
        Ok(Self { inner })
    }

    /// The unit normal, ``(3,)``.
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.normal)
    }

    /// The offset (m).
    #[getter]
    fn offset(&self) -> f64 {
        self.inner.offset
    }

    /// The height to keep above the surface (m).
    #[getter]
    fn margin(&self) -> f64 {
        self.inner.margin
    }

    fn __repr__(&self) -> String {
        let n = &self.inner.normal;
        format!(
            "Table(normal=[{:.6}, {:.6}, {:.6}], offset={:.6}, margin={:.6})",
            n.x, n.y, n.z, self.inner.offset, self.inner.margin
        )
    }
}
