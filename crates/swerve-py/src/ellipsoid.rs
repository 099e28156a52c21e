//! `swerve.Ellipsoid`: the unified system-obstacle descriptor (Sec. IV-B, eq. 10 with unit
//! exponents), a centre, semi-axes and a rotation whose columns are its axes in the world.

use nalgebra::Matrix3;
use numpy::PyArray1;
use numpy::PyArray2;
use pyo3::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;

use crate::arrays::{
    matrix_out, per_point, points_out, quaternion_out, rotation, vector_out, vector3,
};
use crate::errors::{ToPyResult, invalid};

/// An ellipsoid ``{c + R diag(a) u : |u| <= 1}``.
///
/// Args:
///     center: the centre ``[x, y, z]`` (m).
///     semi_axes: the half-lengths along the axes (m, positive).
///     rotation: 3 x 3 proper rotation whose columns are the axes in the world
///         (default: the world's axes).
#[pyclass(frozen, module = "swerve", name = "Ellipsoid")]
#[derive(Clone, Copy)]
pub struct PyEllipsoid {
    /// The library's ellipsoid.
    pub inner: Ellipsoid,
}

impl PyEllipsoid {
    /// The ellipsoid of a Python argument that must be an `Ellipsoid`.
    pub fn extract_from(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Ellipsoid> {
        obj.cast::<PyEllipsoid>()
            .map(|e| e.get().inner)
            .map_err(|_| {
                invalid(
                    what,
                    format!("expected a swerve.Ellipsoid, got {}", type_name(obj)),
                )
            })
    }
}

/// The Python type name of `obj`, for errors.
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an unknown type".into(), |n| n.to_string())
}

#[pymethods]
impl PyEllipsoid {
    #[new]
    #[pyo3(signature = (center, semi_axes, rotation = None))]
    fn new(
        center: &Bound<'_, PyAny>,
        semi_axes: &Bound<'_, PyAny>,
        rotation: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let r = match rotation {
            Some(r) => self::rotation(r, "ellipsoid rotation")?,
            None => Matrix3::identity(),
        };
        let inner = Ellipsoid::new(
            vector3(center, "ellipsoid centre")?,
            vector3(semi_axes, "ellipsoid semi-axes")?,
            r,
        )
        .py_err()?;
        Ok(Self { inner })
    }

    /// A sphere of ``radius`` about ``center``.
    #[staticmethod]
    fn sphere(center: &Bound<'_, PyAny>, radius: f64) -> PyResult<Self> {
        let inner = Ellipsoid::sphere(vector3(center, "sphere centre")?, radius).py_err()?;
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

    /// The exact signed distance (m, negative inside) of one point ``[x, y, z]`` (a float)
    /// or of ``(N, 3)`` points (an ``(N,)`` array).
    fn signed_distance<'py>(&self, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let e = self.inner;
        per_point(points, "points", move |p| e.signed_distance(p))
    }

    /// The inside-outside function of eq. (10): < 1 inside, 1 on the surface, > 1 outside;
    /// of one point (a float) or of ``(N, 3)`` points (an ``(N,)`` array).
    fn inside_outside<'py>(&self, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let e = self.inner;
        per_point(points, "points", move |p| e.inside_outside(p))
    }

    /// The surface point closest to ``point``, ``(3,)``.
    fn closest_point<'py>(
        &self,
        py: Python<'py>,
        point: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = vector3(point, "point")?;
        Ok(vector_out(py, &self.inner.closest_point(&p)))
    }

    /// ``n`` points spread over the surface, ``(n, 3)``.
    fn surface_samples<'py>(
        &self,
        py: Python<'py>,
        n: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        points_out(py, &self.inner.surface_samples(n))
    }

    fn __repr__(&self) -> String {
        repr(&self.inner)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyEllipsoid>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }
}

/// `Ellipsoid(center=[...], semi_axes=[...])`, with the rotation when it is not the identity.
pub fn repr(e: &Ellipsoid) -> String {
    let v = |v: &nalgebra::Vector3<f64>| format!("[{:.6}, {:.6}, {:.6}]", v.x, v.y, v.z);
    let mut text = format!(
        "Ellipsoid(center={}, semi_axes={}",
        v(&e.center),
        v(&e.semi_axes)
    );
    if e.rotation != Matrix3::identity() {
        let rows: Vec<String> = (0..3).map(|r| v(&e.rotation.row(r).transpose())).collect();
        text.push_str(&format!(", rotation=[{}]", rows.join(", ")));
    }
    text.push(')');
    text
}
