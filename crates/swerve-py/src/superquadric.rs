//! `swerve.Superquadric`: the raw object descriptor of Sec. IV-A (eq. 10), a centre,
//! semi-axes, the exponents `eps1` (between the `xy` section and `z`) and `eps2` (of the `xy`
//! section), and a rotation whose columns are its axes in the world.

use nalgebra::Matrix3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use swerve::geometry::superquadric::Superquadric;

use crate::arrays::{
    matrix_out, per_point, points_out, quaternion_out, rotation, vector_out, vector3,
};
use crate::errors::ToPyResult;

/// A superquadric ``{c + R q : F(q) <= 1}`` with eq. (10)'s inside-outside function ``F``.
///
/// Args:
///     center: the centre ``[x, y, z]`` (m).
///     semi_axes: the half-lengths along the axes (m, positive).
///     eps1: the exponent between the ``xy`` section and ``z`` (0.1 to 1.9; 1 is round).
///     eps2: the exponent of the ``xy`` section (0.1 to 1.9; 0.1 is nearly square).
///     rotation: 3 x 3 proper rotation whose columns are the axes in the world.
#[pyclass(frozen, module = "swerve", name = "Superquadric")]
#[derive(Clone, Copy)]
pub struct PySuperquadric {
    /// The library's superquadric.
    pub inner: Superquadric,
}

#[pymethods]
impl PySuperquadric {
    #[new]
    #[pyo3(signature = (center, semi_axes, eps1 = 1.0, eps2 = 1.0, rotation = None))]
    fn new(
        center: &Bound<'_, PyAny>,
        semi_axes: &Bound<'_, PyAny>,
        eps1: f64,
        eps2: f64,
        rotation: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let r = match rotation {
            Some(r) => self::rotation(r, "superquadric rotation")?,
            None => Matrix3::identity(),
        };
        let inner = Superquadric::new(
            vector3(center, "superquadric centre")?,
            vector3(semi_axes, "superquadric semi-axes")?,
            eps1,
            eps2,
            r,
        )
        .py_err()?;
        Ok(Self { inner })
    }

    /// The centre, ``(3,)``.
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.center)
    }

    /// The semi-axes, ``(3,)``.
    #[getter]
    fn semi_axes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.semi_axes)
    }

    /// The exponent between the ``xy`` section and ``z``.
    #[getter]
    fn eps1(&self) -> f64 {
        self.inner.eps1
    }

    /// The exponent of the ``xy`` section.
    #[getter]
    fn eps2(&self) -> f64 {
        self.inner.eps2
    }

    /// The rotation as a unit quaternion ``[x, y, z, w]``, ``(4,)``.
    #[getter]
    fn quaternion<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        quaternion_out(py, &self.inner.rotation)
    }

    /// The rotation, ``(3, 3)``; its columns are the axes in the world.
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, &self.inner.rotation)
    }

    /// Eq. (10)'s ``F``: < 1 inside, 1 on the surface, > 1 outside; of one point (a float)
    /// or of ``(N, 3)`` points (an ``(N,)`` array).
    fn inside_outside<'py>(&self, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.inner;
        per_point(points, "points", move |p| s.inside_outside(p))
    }

    /// The signed distance (m) to the surface along the ray from the centre; of one point
    /// (a float) or of ``(N, 3)`` points (an ``(N,)`` array).
    fn radial_distance<'py>(&self, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.inner;
        per_point(points, "points", move |p| s.radial_distance(p))
    }

    /// ``n`` points on the surface, ``(n, 3)``.
    fn surface_samples<'py>(
        &self,
        py: Python<'py>,
        n: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        points_out(py, &self.inner.surface_samples(n))
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        let v = |v: &nalgebra::Vector3<f64>| format!("[{:.6}, {:.6}, {:.6}]", v.x, v.y, v.z);
        format!(
            "Superquadric(center={}, semi_axes={}, eps1={:.4}, eps2={:.4})",
            v(&s.center),
            v(&s.semi_axes),
            s.eps1,
            s.eps2
        )
    }
}
