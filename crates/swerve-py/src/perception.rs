//! `swerve.perceive`, `swerve.perceive_depth` and `swerve.read_cloud`: the perception
//! pipeline of Sec. V-D (voxel grid, RANSAC table, clusters, dilation by the end-effector's
//! box, the fits of eq. 11) on a cloud from numpy or a file, and what it returns
//! (`Perception`, `PerceivedObstacle`, `TablePlane`).
//!
//! A cloud from numpy is read in place, with the GIL released, and the perception keeps a
//! reference to it for `Perception.points` (the array itself, viewed as `(N, 3)`, without a
//! camera pose; transformed when first read with one). A depth image's cloud is made by the
//! library and kept. Options are keyword arguments on top of the library's defaults
//! ([`PerceptionOptions::default`]).

use nalgebra::{Isometry3, Vector3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList};
use swerve::perception::dilation::EndEffectorBox;
use swerve::perception::io::{self, depth::depth_to_cloud};
use swerve::perception::{
    Perception, PerceptionOptions, PinholeIntrinsics, PointCloud, TablePlane, perceive,
    perceive_points,
};

use crate::arrays::{matrix3, per_point, points, points_out, pose, vector_out, vector3, view};
use crate::ellipsoid::PyEllipsoid;
use crate::errors::{ToPyResult, invalid};
use crate::fit::{PyEllipsoidFit, PySuperquadricFit};
use crate::planner::py_bool;
use crate::superquadric::PySuperquadric;

/// The perception options of `camera_pose`, `ee_box` and the keyword arguments
/// (`detect_table`, `voxel_size`, `superquadrics`, `complete_unseen`, `contain_points`,
/// `max_fit_points`); an unknown key is an error naming it.
fn options(
    camera_pose: Option<&Bound<'_, PyAny>>,
    ee_box: Option<&Bound<'_, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<PerceptionOptions> {
    let mut o = PerceptionOptions::default();
    o.camera_pose = camera_pose.map(|p| pose(p, "camera_pose")).transpose()?;
    if let Some(b) = ee_box {
        o.end_effector = EndEffectorBox::axis_aligned(vector3(b, "ee_box")?);
    }
    let Some(kwargs) = kwargs else {
        return Ok(o);
    };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let flag = |v: &Bound<'_, PyAny>| {
            v.extract::<bool>()
                .map_err(|_| invalid(&key, format!("expected a bool, got {v}")))
        };
        match key.as_str() {
            "detect_table" => o.segmentation.detect_table = flag(&value)?,
            "complete_unseen" => o.complete_unseen = flag(&value)?,
            "contain_points" => o.contain_points = flag(&value)?,
            "superquadrics" => {
                if !flag(&value)? {
                    o.superquadric = None;
                }
            }
            "voxel_size" => {
                let v: f64 = value
                    .extract()
                    .map_err(|_| invalid(&key, format!("expected a number, got {value}")))?;
                if !(v.is_finite() && v > 0.0) {
                    return Err(invalid(&key, format!("must be finite and > 0, got {v}")));
                }
                o.segmentation.voxel_size = v;
            }
            "max_fit_points" => {
                o.max_fit_points = value.extract().map_err(|_| {
                    invalid(
                        &key,
                        format!("expected a non-negative integer, got {value}"),
                    )
                })?
            }
            other => {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "unknown perception option {other:?} (expected detect_table, voxel_size, \
                     superquadrics, complete_unseen, contain_points or max_fit_points)"
                )));
            }
        }
    }
    Ok(o)
}

/// Perceives the table and the obstacles in a cloud (camera frame; NaN for missing points).
///
/// Args:
///     points: ``(N, 3)`` or organised ``(H, W, 3)`` float64 array (m), read in place.
///     camera_pose: camera -> world, a 4 x 4 homogeneous matrix; results are in the world
///         frame with it, in the cloud's without.
///     ee_box: half-extents (m) of the end-effector's box, its axes the world's (default
///         0.05 each); the obstacles are dilated by it (Sec. IV-B).
///     detect_table: look for a table plane (True); without, every point is an object's.
///     voxel_size: the down-sampling voxel (0.006 m).
///     superquadrics: fit a superquadric to each object (True).
///     complete_unseen: let the superquadric stand for the side the camera did not see
///         (True).
///     contain_points: grow each unified ellipsoid to contain its dilated points (True).
///     max_fit_points: points each fit sees at most (150).
///
/// Raises:
///     ValueError: a bad array or option, a cloud the segmentation cannot take.
#[pyfunction(name = "perceive")]
#[pyo3(signature = (points, camera_pose = None, ee_box = None, **options))]
pub fn py_perceive(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    camera_pose: Option<&Bound<'_, PyAny>>,
    ee_box: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyPerception> {
    let options = self::options(camera_pose, ee_box, options)?;
    let view = self::points(points, "points", true)?;
    let slice = view.points();
    let perception = py.detach(|| perceive_points(slice, &options)).py_err()?;
    let seen = Seen::Input(view.array().unbind());
    PyPerception::new(py, &perception, Some((seen, options.camera_pose)))
}

/// The pinhole intrinsics of a dict ``{"fx", "fy", "cx", "cy"}`` (pixels) or a 3 x 3
/// camera matrix, for an image of `width x height`.
fn intrinsics(obj: &Bound<'_, PyAny>, width: usize, height: usize) -> PyResult<PinholeIntrinsics> {
    let key = |k: &str| -> PyResult<f64> {
        obj.get_item(k)
            .and_then(|v| v.extract())
            .map_err(|_| invalid("intrinsics", format!("expected a number at key {k:?}")))
    };
    let k = if obj.cast::<PyDict>().is_ok() {
        PinholeIntrinsics {
            width,
            height,
            fx: key("fx")?,
            fy: key("fy")?,
            cx: key("cx")?,
            cy: key("cy")?,
        }
    } else {
        let m = matrix3(obj, "intrinsics").map_err(|_| {
            invalid(
                "intrinsics",
                "expected a dict with fx, fy, cx, cy or a 3 x 3 camera matrix",
            )
        })?;
        PinholeIntrinsics {
            width,
            height,
            fx: m[(0, 0)],
            fy: m[(1, 1)],
            cx: m[(0, 2)],
            cy: m[(1, 2)],
        }
    };
    k.validate().py_err()?;
    Ok(k)
}

/// Perceives a depth image: back-projects it through the pinhole ``intrinsics`` (camera
/// frame: x right, y down, z forward), then :func:`perceive`.
///
/// Args:
///     depth: ``(H, W)`` uint16 array of depths in millimetres, 0 = no measurement.
///     intrinsics: ``{"fx", "fy", "cx", "cy"}`` in pixels, or a 3 x 3 camera matrix.
///     camera_pose, ee_box, options: as for :func:`perceive`.
#[pyfunction(name = "perceive_depth")]
#[pyo3(signature = (depth, intrinsics, camera_pose = None, ee_box = None, **options))]
pub fn py_perceive_depth(
    py: Python<'_>,
    depth: &Bound<'_, PyAny>,
    intrinsics: &Bound<'_, PyAny>,
    camera_pose: Option<&Bound<'_, PyAny>>,
    ee_box: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyPerception> {
    let options = self::options(camera_pose, ee_box, options)?;
    let view = view::<u16>(depth, "depth", "(H, W)", |s| s.len() == 2)?;
    let (height, width) = (view.shape()[0], view.shape()[1]);
    let k = self::intrinsics(intrinsics, width, height)?;
    let depth = view.as_slice();
    let (cloud, perception) = py
        .detach(|| {
            let cloud = depth_to_cloud(depth, &k)?;
            let perception = perceive(&cloud, &options)?;
            Ok((cloud, perception))
        })
        .py_err()?;
    PyPerception::new(
        py,
        &perception,
        Some((Seen::Owned(cloud), options.camera_pose)),
    )
}

/// Reads a point cloud file (PCD, PLY, XYZ/CSV; by its first bytes, else its extension):
/// an organised cloud as an ``(H, W, 3)`` array (NaN for missing points), another as
/// ``(N, 3)`` (m, the file's frame).
#[pyfunction(name = "read_cloud")]
pub fn py_read_cloud<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
) -> PyResult<Bound<'py, PyAny>> {
    let cloud = py
        .detach(|| io::read_path(&path, &PinholeIntrinsics::default()))
        .py_err()?;
    let flat = points_out(py, cloud.points())?;
    if cloud.is_organised() {
        Ok(flat.reshape([cloud.height(), cloud.width(), 3])?.into_any())
    } else {
        Ok(flat.into_any())
    }
}

/// The cloud a perception saw.
pub enum Seen {
    /// The caller's `(N, 3)` or `(H, W, 3)` float64 array, read in place.
    Input(Py<PyAny>),
    /// A cloud the library made (from a depth image).
    Owned(PointCloud),
}

/// What the camera saw: the table plane, the objects (largest first) and one label per
/// input point (0 none, 1 table, ``2 + k`` for ``obstacles[k]``).
#[pyclass(frozen, module = "swerve", name = "Perception")]
pub struct PyPerception {
    /// The table plane (normal towards the camera), if one was looked for and found.
    #[pyo3(get)]
    pub table: Option<Py<PyTablePlane>>,
    /// The objects, largest first.
    #[pyo3(get)]
    pub obstacles: Py<PyList>,
    /// One label per input point (row-major for an image), ``(N,)`` uint32.
    #[pyo3(get)]
    pub labels: Py<PyArray1<u32>>,
    /// The cloud and the camera pose, for `points`.
    cloud: Option<(Seen, Option<Isometry3<f64>>)>,
    world: PyOnceLock<Option<Py<PyAny>>>,
}

impl PyPerception {
    /// The Python values of a library perception, with the cloud it saw (if kept).
    pub fn new(
        py: Python<'_>,
        perception: &Perception,
        cloud: Option<(Seen, Option<Isometry3<f64>>)>,
    ) -> PyResult<Self> {
        let obstacles = perception
            .obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let superquadric = match &o.superquadric {
                    Some(s) => Some(Py::new(
                        py,
                        PySuperquadricFit {
                            superquadric: Py::new(
                                py,
                                PySuperquadric {
                                    inner: s.superquadric,
                                },
                            )?,
                            residual: s.residual,
                            inliers: s.inliers,
                        },
                    )?),
                    None => None,
                };
                Py::new(
                    py,
                    PyPerceivedObstacle {
                        ellipsoid: Py::new(py, PyEllipsoid { inner: o.ellipsoid })?,
                        raw: Py::new(
                            py,
                            PyEllipsoidFit {
                                ellipsoid: Py::new(
                                    py,
                                    PyEllipsoid {
                                        inner: o.raw.ellipsoid,
                                    },
                                )?,
                                residual: o.raw.residual,
                                inliers: o.raw.inliers,
                            },
                        )?,
                        superquadric,
                        n_points: o.points,
                        residual: o.residual,
                        completed: o.completed,
                        label: Perception::obstacle_label(k),
                    },
                )
            })
            .collect::<PyResult<Vec<_>>>()?;
        let table = perception
            .table
            .map(|t| Py::new(py, PyTablePlane { inner: t }))
            .transpose()?;
        Ok(Self {
            table,
            obstacles: PyList::new(py, obstacles)?.unbind(),
            labels: PyArray1::from_slice(py, &perception.labels).unbind(),
            cloud,
            world: PyOnceLock::new(),
        })
    }
}

#[pymethods]
impl PyPerception {
    /// The cloud the perception saw, in the frame of its results (the world's with a camera
    /// pose), ``(N, 3)`` in the order of ``labels``: without a camera pose, the input array
    /// itself viewed as ``(N, 3)``; with one, computed from it when first read (so do not
    /// modify the input before). None for the perceptions of a scene.
    #[getter]
    fn points(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        if let Some((Seen::Input(array), None)) = &self.cloud {
            let flat = array
                .bind(py)
                .call_method1("reshape", ((-1isize, 3usize),))?;
            return Ok(Some(flat.unbind()));
        }
        let world = self.world.get_or_try_init(py, || -> PyResult<_> {
            let Some((seen, pose)) = &self.cloud else {
                return Ok(None);
            };
            let moved = |points: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
                match pose {
                    Some(pose) => points
                        .iter()
                        .map(|p| pose.transform_point(&(*p).into()).coords)
                        .collect(),
                    None => points.to_vec(),
                }
            };
            let points = match seen {
                Seen::Owned(cloud) => py.detach(|| moved(cloud.points())),
                Seen::Input(array) => {
                    let view = self::points(array.bind(py), "points", true)?;
                    let slice = view.points();
                    py.detach(|| moved(slice))
                }
            };
            Ok(Some(points_out(py, &points)?.into_any().unbind()))
        })?;
        Ok(world.as_ref().map(|w| w.clone_ref(py)))
    }

    /// The points of ``obstacles[k]`` (frame of ``points``), ``(M, 3)``.
    fn points_of<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyAny>> {
        let Some(all) = self.points(py)? else {
            return Err(invalid("points_of", "this perception kept no cloud"));
        };
        let labels = self.labels.bind(py).readonly();
        let label = Perception::obstacle_label(k);
        let all = self::points(all.bind(py), "points", false)?;
        let rows = all.points();
        let chosen: Vec<Vector3<f64>> = rows
            .iter()
            .zip(labels.as_slice()?)
            .filter(|(_, l)| **l == label)
            .map(|(p, _)| *p)
            .collect();
        Ok(points_out(py, &chosen)?.into_any())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Perception({} obstacle(s), table={}, {} points)",
            self.obstacles.bind(py).len(),
            py_bool(self.table.is_some()),
            self.labels.bind(py).len().unwrap_or(0)
        )
    }
}

/// One perceived object.
#[pyclass(frozen, module = "swerve", name = "PerceivedObstacle")]
pub struct PyPerceivedObstacle {
    /// The unified system-obstacle ellipsoid: fitted to the object dilated by the
    /// end-effector's box (Sec. IV-B).
    #[pyo3(get)]
    pub ellipsoid: Py<PyEllipsoid>,
    /// The fit to the object's own points (undilated).
    #[pyo3(get)]
    pub raw: Py<PyEllipsoidFit>,
    /// The superquadric fitted to the object's own points, if asked for and found.
    #[pyo3(get)]
    pub superquadric: Option<Py<PySuperquadricFit>>,
    /// Input points of the object.
    #[pyo3(get)]
    pub n_points: usize,
    /// Residual of the dilated fit.
    #[pyo3(get)]
    pub residual: f64,
    /// Whether the superquadric stood for the side the camera did not see.
    #[pyo3(get)]
    pub completed: bool,
    /// The label of its points in ``Perception.labels``.
    #[pyo3(get)]
    pub label: u32,
}

#[pymethods]
impl PyPerceivedObstacle {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let e = self.ellipsoid.bind(py).repr()?;
        Ok(format!(
            "PerceivedObstacle({e}, n_points={}, completed={})",
            self.n_points,
            py_bool(self.completed)
        ))
    }
}

/// A plane ``normal . p + offset = 0`` with ``|normal| = 1``.
#[pyclass(frozen, module = "swerve", name = "TablePlane")]
pub struct PyTablePlane {
    /// The library's plane.
    pub inner: TablePlane,
}

#[pymethods]
impl PyTablePlane {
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

    /// Points within the RANSAC threshold of the refined plane.
    #[getter]
    fn inliers(&self) -> usize {
        self.inner.inliers
    }

    /// The signed distance (m, positive on the normal's side) of one point (a float) or of
    /// ``(N, 3)`` points (an ``(N,)`` array).
    fn signed_distance<'py>(&self, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let t = self.inner;
        per_point(points, "points", move |p| t.signed_distance(p))
    }

    fn __repr__(&self) -> String {
        let n = &self.inner.normal;
        format!(
            "TablePlane(normal=[{:.6}, {:.6}, {:.6}], offset={:.6}, inliers={})",
            n.x, n.y, n.z, self.inner.offset, self.inner.inliers
        )
    }
}
