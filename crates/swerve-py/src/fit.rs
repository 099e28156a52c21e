//! `swerve.fit_ellipsoid` and `swerve.fit_superquadric`: eq. (11)'s least-squares fits of
//! eq. (10) to a point set, and their results.
//!
//! The points are read in place (an `(N, 3)` float64 array) and the fit runs with the GIL
//! released. The options default to the library's ([`FitOptions::default`]: the radial
//! residual, the robust stages on).

use pyo3::prelude::*;
use swerve::geometry::fit::{FitCost, FitOptions, fit_ellipsoid, fit_superquadric};

use crate::arrays::points;
use crate::ellipsoid::{PyEllipsoid, repr};
use crate::errors::{ToPyResult, invalid};
use crate::superquadric::PySuperquadric;

/// A fitted ellipsoid.
#[pyclass(frozen, module = "swerve", name = "EllipsoidFit")]
pub struct PyEllipsoidFit {
    /// The ellipsoid.
    #[pyo3(get)]
    pub ellipsoid: Py<PyEllipsoid>,
    /// RMS exact distance (m) of the inliers to the surface.
    #[pyo3(get)]
    pub residual: f64,
    /// Points kept by the robust stages (all of them without).
    #[pyo3(get)]
    pub inliers: usize,
}

#[pymethods]
impl PyEllipsoidFit {
    fn __repr__(&self) -> String {
        format!(
            "EllipsoidFit(ellipsoid={}, residual={:.6}, inliers={})",
            repr(&self.ellipsoid.get().inner),
            self.residual,
            self.inliers
        )
    }
}

/// A fitted superquadric.
#[pyclass(frozen, module = "swerve", name = "SuperquadricFit")]
pub struct PySuperquadricFit {
    /// The superquadric.
    #[pyo3(get)]
    pub superquadric: Py<PySuperquadric>,
    /// The fit's residual (the RMS of its cost's residuals over the inliers).
    #[pyo3(get)]
    pub residual: f64,
    /// Points kept by the robust stages (all of them without).
    #[pyo3(get)]
    pub inliers: usize,
}

#[pymethods]
impl PySuperquadricFit {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let s = self.superquadric.bind(py).repr()?;
        Ok(format!(
            "SuperquadricFit(superquadric={s}, residual={:.6}, inliers={})",
            self.residual, self.inliers
        ))
    }
}

/// The options of a fit from its keyword arguments.
pub fn options(
    cost: &str,
    robust: bool,
    max_iterations: usize,
    inlier_threshold: f64,
    volume_floor: f64,
) -> PyResult<FitOptions> {
    let cost = match cost {
        "radial" => FitCost::Radial,
        "solina_bajcsy" => FitCost::SolinaBajcsy,
        "geometric" => FitCost::Geometric,
        other => {
            return Err(invalid(
                "cost",
                format!("expected \"radial\", \"solina_bajcsy\" or \"geometric\", got {other:?}"),
            ));
        }
    };
    let mut options = FitOptions::default();
    options.cost = cost;
    options.robust = robust;
    options.max_iterations = max_iterations;
    options.inlier_threshold = inlier_threshold;
    options.volume_floor = volume_floor;
    options.validate().py_err()?;
    Ok(options)
}

/// The ellipsoid of eq. (11) fitted to ``(N, 3)`` points (float64, read in place).
///
/// Args:
///     points: ``(N, 3)`` float64 array, N >= 9.
///     cost: ``"radial"`` (the radial distance, m), ``"solina_bajcsy"`` (eq. 11 as printed)
///         or ``"geometric"`` (the exact distance).
///     robust: down-weight, then reject outliers.
///     max_iterations: Levenberg-Marquardt iterations per stage.
///     inlier_threshold: inliers lie within this many robust standard deviations.
///
/// Raises:
///     ValueError: too few, non-finite, coincident or collinear points; a bad array.
#[pyfunction(name = "fit_ellipsoid")]
#[pyo3(signature = (points, *, cost = "radial", robust = true, max_iterations = 100, inlier_threshold = 3.0))]
pub fn py_fit_ellipsoid(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    cost: &str,
    robust: bool,
    max_iterations: usize,
    inlier_threshold: f64,
) -> PyResult<PyEllipsoidFit> {
    let options = options(cost, robust, max_iterations, inlier_threshold, 0.0)?;
    let view = self::points(points, "points", false)?;
    let slice = view.points();
    let fit = py.detach(|| fit_ellipsoid(slice, &options)).py_err()?;
    Ok(PyEllipsoidFit {
        ellipsoid: Py::new(
            py,
            PyEllipsoid {
                inner: fit.ellipsoid,
            },
        )?,
        residual: fit.residual,
        inliers: fit.inliers,
    })
}

/// The superquadric of eq. (11) fitted to ``(N, 3)`` points (float64, read in place), from
/// the points' oriented bounding box.
///
/// Args:
///     points: ``(N, 3)`` float64 array, N >= 9.
///     cost: ``"radial"`` or ``"solina_bajcsy"`` (eq. 11 as printed).
///     robust: down-weight, then reject outliers.
///     max_iterations: Levenberg-Marquardt iterations per stage.
///     inlier_threshold: inliers lie within this many robust standard deviations.
///     volume_floor: a floor on eq. (11)'s mean squared residual (``"solina_bajcsy"``
///         only), which keeps the faces a partial view does not see from receding.
///
/// Raises:
///     ValueError: too few, non-finite, coincident or collinear points; a bad array.
#[pyfunction(name = "fit_superquadric")]
#[pyo3(signature = (points, *, cost = "radial", robust = true, max_iterations = 100, inlier_threshold = 3.0, volume_floor = 0.0))]
pub fn py_fit_superquadric(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    cost: &str,
    robust: bool,
    max_iterations: usize,
    inlier_threshold: f64,
    volume_floor: f64,
) -> PyResult<PySuperquadricFit> {
    let options = options(cost, robust, max_iterations, inlier_threshold, volume_floor)?;
    let view = self::points(points, "points", false)?;
    let slice = view.points();
    let fit = py.detach(|| fit_superquadric(slice, &options)).py_err()?;
    Ok(PySuperquadricFit {
        superquadric: Py::new(
            py,
            PySuperquadric {
                inner: fit.superquadric,
            },
        )?,
        residual: fit.residual,
        inliers: fit.inliers,
    })
}
