//! The oriented bounding box of a point cloud: the box-shaped start of a superquadric fit
//! (Sec. IV-A) on the partial views of box-like objects, where a surface fit started from
//! the covariance's axes falls into the wrong basin.
//!
//! The box is a local minimum of the volume over orientations: from the covariance's
//! eigenvectors, each axis in turn is kept and the two others are turned to the minimum-area
//! rectangle of the points projected on their plane (the convex hull's edge directions,
//! O'Rourke's observation that one side of that rectangle lies on a hull edge), until the
//! volume stops falling. On the points of a box (even two or three of its faces) it finds
//! the box's own axes. For an object resting on a table, [`OrientedBox::upright`] keeps one
//! axis along the table's normal and finds the footprint's minimum-area rectangle, a global
//! minimum.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::hull::convex_hull;
use crate::error::{Error, Result};

/// A box with a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    /// Centre in the parent frame.
    pub center: Vector3<f64>,
    /// Half-extents along the columns of `rotation`, non-negative.
    pub half_extents: Vector3<f64>,
    /// Columns are the box's axes in the parent frame (a proper rotation).
    pub rotation: Matrix3<f64>,
}

/// Sweeps of the three axes at most.
const MAX_SWEEPS: usize = 4;

impl OrientedBox {
    /// The oriented bounding box of `points` (see the module documentation), starting from
    /// the axes `start` (a proper rotation, e.g. the covariance's eigenvectors).
    ///
    /// Errors: no point, a non-finite coordinate, or a `start` that is no proper rotation.
    pub fn of_points(points: &[Vector3<f64>], start: &Matrix3<f64>) -> Result<Self> {
        check_points(points)?;
        super::ensure_rotation("bounding box start axes", start)?;
        let mut rotation = *start;
        let mut volume = Self::aligned(points, &rotation).volume();
        let mut plane = Vec::with_capacity(points.len());
        for _ in 0..MAX_SWEEPS {
            let before = volume;
            for axis in 0..3 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let (cu, cv) = (
                    rotation.column(u).into_owned(),
                    rotation.column(v).into_owned(),
                );
                plane.clear();
                plane.extend(points.iter().map(|p| Vector2::new(cu.dot(p), cv.dot(p))));
                let angle = min_area_angle(&plane);
                let (s, c) = angle.sin_cos();
                let turned = [cu * c + cv * s, cv * c - cu * s];
                let mut candidate = rotation;
                candidate.set_column(u, &turned[0]);
                candidate.set_column(v, &turned[1]);
                let candidate_volume = Self::aligned(points, &candidate).volume();
                if candidate_volume < volume {
                    rotation = candidate;
                    volume = candidate_volume;
                }
            }
            if volume >= before * (1.0 - 1e-9) {
                break;
            }
        }
        Ok(Self::aligned(points, &rotation))
    }

    /// The bounding box of `points` with one axis along `up` (the third), the two others those
    /// of the minimum-area rectangle of the points projected on the plane across it: the box
    /// of an object resting on a table whose normal is `up`. The rectangle is the global
    /// minimum (one of its sides lies on a hull edge).
    ///
    /// Errors: no point, a non-finite coordinate, or an `up` that is zero or not finite.
    pub fn upright(points: &[Vector3<f64>], up: &Vector3<f64>) -> Result<Self> {
        let start = super::frame_around(up)
            .ok_or_else(|| Error::invalid("up direction", "must be finite and non-zero"))?;
        check_points(points)?;
        let (u, v, z) = (start.column(0), start.column(1), start.column(2));
        let plane: Vec<Vector2<f64>> = points
            .iter()
            .map(|p| Vector2::new(u.dot(p), v.dot(p)))
            .collect();
        let (s, c) = min_area_angle(&plane).sin_cos();
        let turned = Matrix3::from_columns(&[u * c + v * s, v * c - u * s, z.into_owned()]);
        Ok(Self::aligned(points, &turned))
    }

    /// The box of `points` with the axes `rotation`.
    fn aligned(points: &[Vector3<f64>], rotation: &Matrix3<f64>) -> Self {
        let (lo, hi) = points.iter().fold(
            (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| {
                let q = rotation.tr_mul(p);
                (lo.inf(&q), hi.sup(&q))
            },
        );
        Self {
            center: rotation * ((hi + lo) / 2.0),
            half_extents: (hi - lo) / 2.0,
            rotation: *rotation,
        }
    }

    /// The box's volume.
    pub fn volume(&self) -> f64 {
        8.0 * self.half_extents.product()
    }
}

/// Some points, all finite.
fn check_points(points: &[Vector3<f64>]) -> Result<()> {
    if points.is_empty() {
        return Err(Error::degenerate(
            "point cloud",
            "no points: no bounding box",
        ));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(Error::invalid(
            format!("point {i}"),
            format!("must be finite, got {:?}", points[i].as_slice()),
        ));
    }
    Ok(())
}

/// The extents of `points` along the columns of `axes` (through any point: only differences
/// count), without the fraction `trim` of the points at either end of each axis: the flying
/// pixels a depth camera leaves along an object's silhouette, interpolated between the object
/// and what lies behind it, are no part of the object (`trim = 0`: the full extents). A
/// measure of what a camera saw of an object; zero for no points.
pub fn trimmed_extents(points: &[Vector3<f64>], axes: &Matrix3<f64>, trim: f64) -> Vector3<f64> {
    if points.is_empty() {
        return Vector3::zeros();
    }
    let mut along = Vec::with_capacity(points.len());
    Vector3::from_fn(|a, _| {
        along.clear();
        along.extend(points.iter().map(|p| axes.column(a).dot(p)));
        along.sort_by(f64::total_cmp);
        let last = along.len() - 1;
        let k = ((trim.clamp(0.0, 0.5) * last as f64).round() as usize).min(last / 2);
        along[last - k] - along[k]
    })
}

/// The angle by which to turn the plane's axes so that the points' axis-aligned bounding
/// rectangle has the least area: a hull edge's direction.
fn min_area_angle(points: &[Vector2<f64>]) -> f64 {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return 0.0;
    }
    let mut best = (f64::INFINITY, 0.0);
    for (k, a) in hull.iter().enumerate() {
        let edge = hull[(k + 1) % hull.len()] - a;
        let length = edge.norm();
        if length == 0.0 {
            continue;
        }
        let (e, n) = (edge / length, Vector2::new(-edge.y, edge.x) / length);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &hull {
            for (slot, d) in [e.dot(p), n.dot(p)].into_iter().enumerate() {
                lo[slot] = lo[slot].min(d);
                hi[slot] = hi[slot].max(d);
            }
        }
        let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        if area < best.0 {
            // Turning the axes by the edge's angle folded into [-pi/4, pi/4] (a rectangle
            // is the same after a quarter turn).
            let angle = e.y.atan2(e.x);
            let quarter = std::f64::consts::FRAC_PI_2;
            best = (area, angle - quarter * (angle / quarter).round());
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn finds_a_turned_rectangle() {
        let angle: f64 = 0.5;
        let (s, c) = angle.sin_cos();
        let points: Vec<Vector2<f64>> = (0..40)
            .flat_map(|i| {
                let t = i as f64 / 39.0;
                [
                    (t * 2.0 - 1.0, -0.3),
                    (t * 2.0 - 1.0, 0.3),
                    (-1.0, 0.6 * t - 0.3),
                    (1.0, 0.6 * t - 0.3),
                ]
            })
            .map(|(x, y)| Vector2::new(c * x - s * y, s * x + c * y))
            .collect();
        let found = min_area_angle(&points);
        // The rectangle's sides are at 0.5 rad, or a quarter turn from it.
        let folded = (found - angle).rem_euclid(std::f64::consts::FRAC_PI_2);
        assert!(
            folded < 1e-9 || std::f64::consts::FRAC_PI_2 - folded < 1e-9,
            "{found}"
        );
    }

    /// Two faces and the top of a turned box (what a camera sees): the box itself.
    #[test]
    fn recovers_a_box_from_three_of_its_faces() {
        let truth = OrientedBox {
            center: Vector3::new(0.1, -0.2, 0.8),
            half_extents: Vector3::new(0.12, 0.055, 0.05),
            rotation: *Rotation3::from_euler_angles(0.4, -0.3, 0.8).matrix(),
        };
        let h = truth.half_extents;
        let mut points = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                let (s, t) = (i as f64 / 29.0 * 2.0 - 1.0, j as f64 / 29.0 * 2.0 - 1.0);
                points.push(Vector3::new(-h.x, s * h.y, t * h.z));
                points.push(Vector3::new(s * h.x, -h.y, t * h.z));
                points.push(Vector3::new(s * h.x, t * h.y, -h.z));
            }
        }
        let points: Vec<_> = points
            .iter()
            .map(|q| truth.center + truth.rotation * q)
            .collect();
        // A poor start: the identity.
        let found = OrientedBox::of_points(&points, &Matrix3::identity()).unwrap();
        assert!((found.center - truth.center).norm() < 1e-9, "{found:?}");
        let mut sorted: Vec<f64> = found.half_extents.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        assert!((sorted[0] - 0.05).abs() < 1e-9 && (sorted[1] - 0.055).abs() < 1e-9);
        assert!((sorted[2] - 0.12).abs() < 1e-9, "{found:?}");
        assert!((found.volume() - truth.volume()).abs() < 1e-9);
    }

    #[test]
    fn trimmed_extents_drop_the_stray_points() {
        // 1,000 points evenly along x in [0, 1], and 2 strays at x = 5: the full extent
        // reaches them, a 0.5 % trim does not.
        let mut points: Vec<Vector3<f64>> = (0..1000)
            .map(|i| Vector3::new(i as f64 / 999.0, 0.0, 0.0))
            .collect();
        points.extend([Vector3::new(5.0, 0.0, 0.0); 2]);
        let axes = Matrix3::identity();
        assert!((trimmed_extents(&points, &axes, 0.0).x - 5.0).abs() < 1e-12);
        let trimmed = trimmed_extents(&points, &axes, 0.005);
        assert!(
            (trimmed.x - 0.99).abs() < 0.002 && trimmed.y == 0.0,
            "{trimmed:?}"
        );
        assert_eq!(trimmed_extents(&[], &axes, 0.01), Vector3::zeros());
    }

    /// A box resting on a tilted table, seen on three faces: its upright box is the box.
    #[test]
    fn the_upright_box_of_a_resting_box() {
        let up = Vector3::new(0.1, -0.2, 1.0).normalize();
        let x = Vector3::x().cross(&up).normalize();
        let turn = 0.7f64;
        let (a, b) = (x, up.cross(&x));
        let rotation = Matrix3::from_columns(&[
            a * turn.cos() + b * turn.sin(),
            b * turn.cos() - a * turn.sin(),
            up,
        ]);
        let half = Vector3::new(0.09, 0.04, 0.12);
        let points: Vec<Vector3<f64>> = (0..400)
            .flat_map(|k| {
                let (s, t) = (
                    (k % 20) as f64 / 19.0 * 2.0 - 1.0,
                    (k / 20) as f64 / 19.0 * 2.0 - 1.0,
                );
                [
                    Vector3::new(-half.x, s * half.y, t * half.z),
                    Vector3::new(s * half.x, -half.y, t * half.z),
                    Vector3::new(s * half.x, t * half.y, half.z),
                ]
            })
            .map(|q| Vector3::new(0.3, 0.1, 0.9) + rotation * q)
            .collect();
        let found = OrientedBox::upright(&points, &up).unwrap();
        assert!((found.rotation.column(2) - up).norm() < 1e-12);
        let mut sorted: Vec<f64> = found.half_extents.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        assert!(
            (sorted[0] - 0.04).abs() < 1e-9 && (sorted[1] - 0.09).abs() < 1e-9,
            "{found:?}"
        );
        assert!((found.half_extents.z - 0.12).abs() < 1e-9);
        assert!(OrientedBox::upright(&points, &Vector3::zeros()).is_err());
    }

    #[test]
    fn rejects_empty_and_non_finite_clouds() {
        assert!(OrientedBox::of_points(&[], &Matrix3::identity()).is_err());
        let bad = [Vector3::new(0.0, f64::NAN, 1.0)];
        assert!(OrientedBox::of_points(&bad, &Matrix3::identity()).is_err());
        let good = [Vector3::new(0.0, 1.0, 1.0), Vector3::new(1.0, 0.0, 2.0)];
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!(OrientedBox::of_points(&good, &reflection).is_err());
    }
}
