//! numpy arrays in and out, and the checks that say what was expected.
//!
//! Point sets go in without a copy: a C-contiguous, aligned `float64` array of shape `(N, 3)`
//! (or an organised `(H, W, 3)` image of points) is read in place, its rows reinterpreted as
//! `Vector3<f64>` ([`rows`]: three packed `f64`, the layout nalgebra guarantees). An `ndarray` of another
//! dtype, shape or memory order is a `ValueError` that says what was expected and how to get
//! it: converting silently would hide a copy of a 300k-point cloud. Anything that is not an
//! `ndarray` (a list of rows, say) is converted once by `numpy.ascontiguousarray`, and so is
//! a demonstration ([`converted`]), which the library copies anyway.
//!
//! While the GIL is released over such a view, the array must not be written by another
//! Python thread: numpy's borrow flags guard against Rust-side writers only.
//!
//! Small inputs (a start, a rotation, a pose) are read as sequences of numbers, whatever their
//! type. Results come out as new `float64` arrays (a copy of the library's data: trajectories
//! and ellipsoids are small).

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use numpy::prelude::*;
use numpy::{Element, PyArray1, PyArray2, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray};
use pyo3::prelude::*;

use crate::errors::{ToPyResult, invalid};

/// An input array read in place (or the contiguous copy of a non-array input).
pub struct ArrayView<'py, T: Element> {
    array: PyReadonlyArrayDyn<'py, T>,
}

impl<'py, T: Element> ArrayView<'py, T> {
    /// The shape.
    pub fn shape(&self) -> &[usize] {
        self.array.shape()
    }

    /// The array itself.
    pub fn array(&self) -> Bound<'py, PyAny> {
        self.array.as_any().clone()
    }

    /// The elements in row-major order.
    pub fn as_slice(&self) -> &[T] {
        // The array was checked to be C-contiguous and aligned when the view was made.
        self.array.as_slice().unwrap_or(&[])
    }
}

/// `obj` as a C-contiguous, aligned array of `T` whose shape `shape_ok` accepts; `what` names
/// the input and `expected` describes the accepted shapes (e.g. `"(N, 3)"`) in errors.
pub fn view<'py, T: Element>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    expected: &str,
    shape_ok: impl Fn(&[usize]) -> bool,
) -> PyResult<ArrayView<'py, T>> {
    let py = obj.py();
    let wanted = numpy::dtype::<T>(py);
    let array = match obj.cast::<PyUntypedArray>() {
        Ok(array) => array.clone(),
        Err(_) => {
            // Not an ndarray: one conversion to the expected dtype.
            let converted = py
                .import("numpy")?
                .call_method1("ascontiguousarray", (obj, &wanted))
                .map_err(|e| {
                    invalid(
                        what,
                        format!("expected an array of {wanted} numbers of shape {expected}: {e}"),
                    )
                })?;
            converted.cast_into::<PyUntypedArray>()?
        }
    };
    let dtype = array.dtype();
    if !dtype.is_equiv_to(&wanted) {
        return Err(invalid(
            what,
            format!(
                "expected a {wanted} array of shape {expected}, got dtype {dtype} (convert with \
                 .astype(numpy.{wanted}))"
            ),
        ));
    }
    let shape = array.shape().to_vec();
    if !shape_ok(&shape) {
        return Err(invalid(
            what,
            format!(
                "expected a {wanted} array of shape {expected}, got shape {}",
                shape_text(&shape)
            ),
        ));
    }
    if !array.is_c_contiguous() {
        return Err(invalid(
            what,
            format!(
                "expected a C-contiguous array (row-major, as numpy.ascontiguousarray gives), \
                 got strides {:?} for shape {}",
                array.strides(),
                shape_text(&shape)
            ),
        ));
    }
    let typed = array.cast_into::<PyArrayDyn<T>>()?;
    let array = typed
        .try_readonly()
        .map_err(|e| invalid(what, format!("the array cannot be read: {e}")))?;
    if array.as_slice().is_err() {
        return Err(invalid(
            what,
            "expected an aligned array (copy it with numpy.ascontiguousarray)",
        ));
    }
    Ok(ArrayView { array })
}

/// `obj` converted to a C-contiguous `float64` array (a copy unless it already is one) whose
/// shape `shape_ok` accepts: for inputs the library copies anyway (a demonstration), where
/// insisting on the layout would buy nothing.
pub fn converted<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    expected: &str,
    shape_ok: impl Fn(&[usize]) -> bool,
) -> PyResult<ArrayView<'py, f64>> {
    let py = obj.py();
    let array = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (obj, numpy::dtype::<f64>(py)))
        .map_err(|e| {
            invalid(
                what,
                format!("expected float64 numbers of shape {expected}: {e}"),
            )
        })?;
    view(&array, what, expected, shape_ok)
}

/// `(2, 3)` as Python prints a shape.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A point set read in place: `(N, 3)`, or `(H, W, 3)` when `image` allows it.
pub struct Points<'py> {
    view: ArrayView<'py, f64>,
}

impl<'py> Points<'py> {
    /// The points (row-major for an image).
    pub fn points(&self) -> &[Vector3<f64>] {
        rows(self.view.as_slice())
    }

    /// The array the points are read from.
    pub fn array(&self) -> Bound<'py, PyAny> {
        self.view.array()
    }

    /// `(height, width)` of an organised `(H, W, 3)` input.
    pub fn image_size(&self) -> Option<(usize, usize)> {
        match self.view.shape() {
            [h, w, 3] => Some((*h, *w)),
            _ => None,
        }
    }
}

// `Vector3<f64>` is `Matrix<f64, U3, U1, ArrayStorage<f64, 3, 1>>`, `#[repr(C)]` down to
// `[[f64; 3]; 1]`: three packed `f64` at `f64`'s alignment.
const _: () = assert!(
    std::mem::size_of::<Vector3<f64>>() == 3 * std::mem::size_of::<f64>()
        && std::mem::align_of::<Vector3<f64>>() == std::mem::align_of::<f64>()
);

/// Row-major `x, y, z` triples as points, without a copy (a trailing partial row is left
/// out).
pub fn rows(flat: &[f64]) -> &[Vector3<f64>] {
    // SAFETY: a `Vector3<f64>` is three packed `f64` with `f64`'s alignment (asserted
    // above), so `flat.len() / 3` of them fit in `flat`'s aligned, initialised memory; the
    // result borrows `flat` and is read-only.
    unsafe { std::slice::from_raw_parts(flat.as_ptr().cast::<Vector3<f64>>(), flat.len() / 3) }
}

/// `obj` as points: a `float64` array of shape `(N, 3)`, or `(H, W, 3)` when `image` is set.
pub fn points<'py>(obj: &Bound<'py, PyAny>, what: &str, image: bool) -> PyResult<Points<'py>> {
    let expected = if image {
        "(N, 3) or (H, W, 3)"
    } else {
        "(N, 3)"
    };
    let view = view::<f64>(obj, what, expected, |s| {
        matches!(s, [_, 3]) || (image && matches!(s, [_, _, 3]))
    })?;
    Ok(Points { view })
}

/// `obj` as three numbers (a list, a tuple, a `(3,)` array).
pub fn vector3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    let v: [f64; 3] = obj
        .extract()
        .map_err(|_| invalid(what, format!("expected 3 numbers [x, y, z], got {obj}")))?;
    Ok(Vector3::from(v))
}

/// `obj` as a 3 x 3 matrix listed by rows (nested sequences or a `(3, 3)` array).
pub fn matrix3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Matrix3<f64>> {
    let rows: [[f64; 3]; 3] = obj.extract().map_err(|_| {
        invalid(
            what,
            format!("expected a 3 x 3 matrix (3 rows of 3 numbers), got {obj}"),
        )
    })?;
    Ok(Matrix3::from_fn(|r, c| rows[r][c]))
}

/// `obj` as a rotation matrix (3 x 3, proper, orthonormal to 1e-6).
pub fn rotation(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Matrix3<f64>> {
    let m = matrix3(obj, what)?;
    swerve::error::ensure_finite(what, m.as_slice()).py_err()?;
    swerve::geometry::ensure_rotation(what, &m).py_err()?;
    Ok(m)
}

/// `obj` as a rigid pose: a 4 x 4 homogeneous matrix `[[R, t], [0, 0, 0, 1]]`.
pub fn pose(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Isometry3<f64>> {
    let rows: [[f64; 4]; 4] = obj.extract().map_err(|_| {
        invalid(
            what,
            format!("expected a 4 x 4 homogeneous matrix [[R, t], [0, 0, 0, 1]], got {obj}"),
        )
    })?;
    if rows[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(invalid(
            what,
            format!("the last row must be [0, 0, 0, 1], got {:?}", rows[3]),
        ));
    }
    let r = Matrix3::from_fn(|i, j| rows[i][j]);
    let t = Vector3::new(rows[0][3], rows[1][3], rows[2][3]);
    swerve::error::ensure_finite(what, r.as_slice()).py_err()?;
    swerve::error::ensure_finite(what, t.as_slice()).py_err()?;
    swerve::geometry::ensure_rotation(what, &r).py_err()?;
    Ok(Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_matrix(&r),
    ))
}

/// A `(3,)` array.
pub fn vector_out<'py>(py: Python<'py>, v: &Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// An `(N, 3)` array of points.
pub fn points_out<'py>(
    py: Python<'py>,
    points: &[Vector3<f64>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    PyArray1::from_vec(py, flat).reshape([points.len(), 3])
}

/// A `(3, 3)` array, row-major like numpy (nalgebra stores columns).
pub fn matrix_out<'py>(py: Python<'py>, m: &Matrix3<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<f64> = (0..3)
        .flat_map(|r| (0..3).map(move |c| m[(r, c)]))
        .collect();
    PyArray1::from_vec(py, rows).reshape([3, 3])
}

/// A rotation as a unit quaternion `[x, y, z, w]` (the order rerun and scipy use).
pub fn quaternion_out<'py>(py: Python<'py>, m: &Matrix3<f64>) -> Bound<'py, PyArray1<f64>> {
    let q = UnitQuaternion::from_matrix(m);
    PyArray1::from_slice(py, &[q.i, q.j, q.k, q.w])
}

/// A `(4, 4)` homogeneous matrix of a pose.
pub fn pose_out<'py>(
    py: Python<'py>,
    pose: &Isometry3<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = pose.to_homogeneous();
    let rows: Vec<f64> = (0..4)
        .flat_map(|r| (0..4).map(move |c| m[(r, c)]))
        .collect();
    PyArray1::from_vec(py, rows).reshape([4, 4])
}

/// A `(N,)` array.
pub fn floats_out<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, values)
}

/// `f` of one point (`obj` of 3 numbers: a float) or of each of `(N, 3)` points (an `(N,)`
/// array, computed with the GIL released).
pub fn per_point<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    f: impl Fn(&Vector3<f64>) -> f64 + Send + Sync,
) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    if let Ok(p) = obj.extract::<[f64; 3]>() {
        return Ok(f(&Vector3::from(p)).into_pyobject(py)?.into_any());
    }
    let points = points(obj, what, false)?;
    let slice = points.points();
    let values: Vec<f64> = py.detach(|| slice.iter().map(&f).collect());
    Ok(PyArray1::from_vec(py, values).into_any())
}
