//! The ellipse in a plane: the P-plane section `lambda'` of Sec. IV-B and the obstacles of the
//! 2-D training sweep (Sec. V-A), with its exact signed distance.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::distance::{closest_on_ellipse, euclidean_distance};
use crate::error::{Error, Result, ensure_finite};

/// An ellipse with centre, semi-axes and the angle (rad) of its first axis from the plane's
/// first coordinate axis.
///
/// The fields are public for reading and serialisation; [`Ellipse::new`] validates them. The
/// queries on an unvalidated ellipse with non-finite or non-positive values return NaN or
/// meaningless numbers, never panic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipse {
    /// Centre in the plane's coordinates.
    pub center: Vector2<f64>,
    /// Semi-axis lengths, positive.
    pub semi_axes: Vector2<f64>,
    /// Angle of the first semi-axis, radians, counter-clockwise.
    pub angle: f64,
}

/// A query point in the ellipse's own frame, reflected into the first quadrant with the
/// semi-axes sorted in decreasing order (the form the closest-point solver takes).
struct Canonical {
    /// Local coordinates of the query (first semi-axis along the first coordinate).
    local: [f64; 2],
    /// Whether the second semi-axis is the longer one (coordinates swapped).
    swapped: bool,
    /// Semi-axes, decreasing.
    e: [f64; 2],
    /// `|local|`, in the sorted order.
    y: [f64; 2],
}

impl Ellipse {
    /// A validated ellipse: finite centre and angle, positive finite semi-axes.
    pub fn new(center: Vector2<f64>, semi_axes: Vector2<f64>, angle: f64) -> Result<Self> {
        ensure_finite("ellipse centre", center.as_slice())?;
        ensure_finite("ellipse semi-axes", semi_axes.as_slice())?;
        ensure_finite("ellipse angle", &[angle])?;
        if semi_axes.iter().any(|&a| a <= 0.0) {
            return Err(Error::invalid(
                "ellipse semi-axes",
                format!("must be positive, got ({}, {})", semi_axes[0], semi_axes[1]),
            ));
        }
        Ok(Self {
            center,
            semi_axes,
            angle,
        })
    }

    /// The ellipse `{ y : (y - c)^T M (y - c) <= 1 }` of a symmetric positive definite `M`
    /// (the 2-D quadric form): semi-axes `1 / sqrt(eigenvalues)`, the first along the
    /// eigenvector of the larger eigenvalue (so the first semi-axis is the shorter one).
    pub fn from_shape_matrix(center: Vector2<f64>, m: &Matrix2<f64>) -> Result<Self> {
        let (large, small, angle) = symmetric_eigen(m, "ellipse shape matrix")?;
        Self::new(
            center,
            Vector2::new(1.0 / large.sqrt(), 1.0 / small.sqrt()),
            angle,
        )
    }

    /// The ellipse `{ c + L u : |u| <= 1 }` with `S = L L^T` symmetric positive definite (the
    /// support form: `h(n) = sqrt(n^T S n)`): semi-axes `sqrt(eigenvalues)`, the first along
    /// the eigenvector of the larger eigenvalue (the longer one).
    pub fn from_support_matrix(center: Vector2<f64>, s: &Matrix2<f64>) -> Result<Self> {
        let (large, small, angle) = symmetric_eigen(s, "ellipse support matrix")?;
        Self::new(center, Vector2::new(large.sqrt(), small.sqrt()), angle)
    }

    /// The shape matrix `M = Q diag(1 / lambda^2) Q^T` (`Q` the rotation by the angle), so that
    /// `F(p) = (p - c)^T M (p - c)`.
    pub fn shape_matrix(&self) -> Matrix2<f64> {
        let q = self.rotation();
        q * Matrix2::from_diagonal(&self.semi_axes.map(|a| 1.0 / (a * a))) * q.transpose()
    }

    /// The rotation whose columns are the ellipse's axes.
    pub fn rotation(&self) -> Matrix2<f64> {
        let (c, s) = self.cos_sin();
        Matrix2::new(c, -s, s, c)
    }

    /// The support point in direction `n` (any non-zero vector): the boundary point
    /// maximising `n . p`, `c + S n / sqrt(n^T S n)` with `S = Q diag(lambda^2) Q^T`. The
    /// centre for a zero direction.
    pub fn support(&self, n: &Vector2<f64>) -> Vector2<f64> {
        let q = self.rotation();
        let local = q.tr_mul(n);
        let scaled = local
            .component_mul(&self.semi_axes)
            .component_mul(&self.semi_axes);
        let h = local.dot(&scaled).sqrt();
        if h > 0.0 && h.is_finite() {
            self.center + q * scaled / h
        } else {
            self.center
        }
    }

    /// The support value `h(n) = max_p n . (p - c) = sqrt(n^T S n)`: the half-width along the
    /// unit vector `n`.
    pub fn half_width(&self, n: &Vector2<f64>) -> f64 {
        self.rotation()
            .tr_mul(n)
            .component_mul(&self.semi_axes)
            .norm()
    }

    /// `(cos, sin)` of the angle, exact and free for the common axis-aligned case.
    #[inline]
    fn cos_sin(&self) -> (f64, f64) {
        if self.angle == 0.0 {
            (1.0, 0.0)
        } else {
            let (s, c) = self.angle.sin_cos();
            (c, s)
        }
    }

    /// `p` in the ellipse's own frame: centre at the origin, first semi-axis along x.
    #[inline]
    pub fn to_local(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (c, s) = self.cos_sin();
        let d = p - self.center;
        Vector2::new(c * d.x + s * d.y, c * d.y - s * d.x)
    }

    /// A point of the ellipse's own frame back in the plane's coordinates.
    #[inline]
    pub fn from_local(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let (c, s) = self.cos_sin();
        self.center + Vector2::new(c * q.x - s * q.y, s * q.x + c * q.y)
    }

    #[inline]
    fn canonical(&self, p: &Vector2<f64>) -> Canonical {
        let q = self.to_local(p);
        let (a, b) = (self.semi_axes.x, self.semi_axes.y);
        let swapped = b > a;
        let (e, y) = if swapped {
            ([b, a], [q.y.abs(), q.x.abs()])
        } else {
            ([a, b], [q.x.abs(), q.y.abs()])
        };
        Canonical {
            local: [q.x, q.y],
            swapped,
            e,
            y,
        }
    }

    /// The inside-outside function, eq. (10) in 2-D with unit exponents:
    /// `F(p) = (q_1 / lambda'_1)^2 + (q_2 / lambda'_2)^2` for `q` = `p` in the ellipse's frame.
    /// `F < 1` inside, `= 1` on the boundary, `> 1` outside.
    #[inline]
    pub fn inside_outside(&self, p: &Vector2<f64>) -> f64 {
        let q = self.to_local(p);
        let u = q.x / self.semi_axes.x;
        let v = q.y / self.semi_axes.y;
        u * u + v * v
    }

    /// The exact closest boundary point and the signed distance to it (negative inside), by
    /// Eberly's root finding on the Lagrange multiplier (safeguarded Newton on a shifted
    /// multiplier, see the `distance` module).
    #[inline]
    pub fn closest_point_and_signed_distance(&self, p: &Vector2<f64>) -> (Vector2<f64>, f64) {
        let c = self.canonical(p);
        let (x, g) = closest_on_ellipse(c.e, c.y);
        let distance = euclidean_distance(&x, &c.y);
        let signed = if g < 0.0 { -distance } else { distance };
        let (xa, xb) = if c.swapped {
            (x[1], x[0])
        } else {
            (x[0], x[1])
        };
        let local = Vector2::new(xa.copysign(c.local[0]), xb.copysign(c.local[1]));
        (self.from_local(&local), signed)
    }

    /// The exact signed distance from `p` to the boundary: positive outside, negative inside,
    /// zero on it. Accurate to a few ulps of the ellipse's size for any query, including
    /// queries on the axes, at the centre and for very flat ellipses. No allocation.
    #[inline]
    pub fn signed_distance(&self, p: &Vector2<f64>) -> f64 {
        self.closest_point_and_signed_distance(p).1
    }

    /// The exact closest point of the boundary to `p` (for a query at the centre, one of the
    /// two ends of the minor axis).
    #[inline]
    pub fn closest_point(&self, p: &Vector2<f64>) -> Vector2<f64> {
        self.closest_point_and_signed_distance(p).0
    }

    /// Cheap bounds `(lower, upper)` on [`Ellipse::signed_distance`]: one rotation and two
    /// square roots, no iteration.
    ///
    /// Guarantee: `lower <= signed_distance(p) <= upper` for every `p` (both are signed). With
    /// `k = sqrt(F(p))` and `a_min`, `a_max` the semi-axes, the ellipse scaled by `k` about
    /// its centre passes through `p`, and for a convex set `E` scaled by `k >= 1`,
    /// `E + (k - 1) a_min B ⊆ k E ⊆ E + (k - 1) a_max B` (`B` the unit disc; the same with
    /// `1 - k` inside), so `|d|` is between `|k - 1| a_min` and `|k - 1| a_max`. The discs
    /// of radius `a_min` and `a_max` about the centre, inside and around the ellipse, add
    /// `|q| - a_max <= d <= |q| - a_min`. The bounds are tight on the boundary
    /// (both zero) and for a circle; the relative gap is at most the axis ratio.
    ///
    /// Use it to skip exact calls that cannot matter, e.g. when `lower` already exceeds the
    /// smallest distance seen so far.
    #[inline]
    pub fn signed_distance_bounds(&self, p: &Vector2<f64>) -> (f64, f64) {
        let q = self.to_local(p);
        let (a, b) = (self.semi_axes.x, self.semi_axes.y);
        let (a_min, a_max) = if a < b { (a, b) } else { (b, a) };
        let u = q.x / a;
        let v = q.y / b;
        let k_minus_1 = (u * u + v * v).sqrt() - 1.0;
        let radius = q.norm();
        let (scaled_lower, scaled_upper) = if k_minus_1 >= 0.0 {
            (k_minus_1 * a_min, k_minus_1 * a_max)
        } else {
            (k_minus_1 * a_max, k_minus_1 * a_min)
        };
        (
            scaled_lower.max(radius - a_max),
            scaled_upper.min(radius - a_min),
        )
    }

    /// The lower half of [`Ellipse::signed_distance_bounds`]: `lower_bound_distance(p) <=
    /// signed_distance(p)` for every `p`.
    #[inline]
    pub fn lower_bound_distance(&self, p: &Vector2<f64>) -> f64 {
        self.signed_distance_bounds(p).0
    }
}

/// The eigenvalues `(larger, smaller)` of a symmetric positive definite 2x2 matrix and the
/// angle of the larger one's eigenvector; an error naming `what` if it is not.
fn symmetric_eigen(m: &Matrix2<f64>, what: &str) -> Result<(f64, f64, f64)> {
    ensure_finite(what, m.as_slice())?;
    let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let radius = (0.5 * (a - c)).hypot(b);
    let large = 0.5 * (a + c) + radius;
    // The smaller one from the determinant: no cancellation for very flat ellipses.
    let small = if large > 0.0 {
        (a * c - b * b) / large
    } else {
        0.0
    };
    if small <= 0.0 || !small.is_finite() {
        return Err(Error::degenerate(
            what,
            format!("must be positive definite, eigenvalues {large:e} and {small:e}"),
        ));
    }
    Ok((large, small, 0.5 * (2.0 * b).atan2(a - c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_values() {
        assert!(Ellipse::new(Vector2::zeros(), Vector2::new(0.1, 0.0), 0.0).is_err());
        assert!(Ellipse::new(Vector2::zeros(), Vector2::new(0.1, -1.0), 0.0).is_err());
        assert!(Ellipse::new(Vector2::new(f64::NAN, 0.0), Vector2::repeat(0.1), 0.0).is_err());
        assert!(Ellipse::new(Vector2::zeros(), Vector2::repeat(0.1), f64::INFINITY).is_err());
        assert!(Ellipse::new(Vector2::zeros(), Vector2::new(0.2, 0.1), 0.3).is_ok());
    }

    #[test]
    fn quadratic_forms_round_trip() {
        let e = Ellipse::new(Vector2::new(0.3, -0.2), Vector2::new(0.2, 0.01), 0.7).unwrap();
        let back = Ellipse::from_shape_matrix(e.center, &e.shape_matrix()).unwrap();
        // The shape form lists the short axis first.
        assert!((back.semi_axes - Vector2::new(0.01, 0.2)).norm() < 1e-12);
        let p = Vector2::new(0.25, -0.1);
        assert!((back.inside_outside(&p) - e.inside_outside(&p)).abs() < 1e-9);
        let q = e.rotation();
        let s = q * Matrix2::from_diagonal(&Vector2::new(0.04, 0.0001)) * q.transpose();
        let again = Ellipse::from_support_matrix(e.center, &s).unwrap();
        assert!((again.semi_axes - e.semi_axes).norm() < 1e-12);
        assert!((again.angle - e.angle).abs() < 1e-12);
        assert!(Ellipse::from_shape_matrix(e.center, &Matrix2::new(1.0, 1.0, 1.0, 1.0)).is_err());
        assert!(
            Ellipse::from_support_matrix(e.center, &Matrix2::new(1.0, 0.0, 0.0, -1.0)).is_err()
        );
        // Support: the boundary point extreme along n.
        let n = Vector2::new(0.3, 0.8);
        let s = e.support(&n);
        assert!((e.inside_outside(&s) - 1.0).abs() < 1e-12);
        assert!(((s - e.center).dot(&n.normalize()) - e.half_width(&n.normalize())).abs() < 1e-15);
    }

    #[test]
    fn local_frame_round_trips() {
        let e = Ellipse::new(Vector2::new(0.3, -0.2), Vector2::new(0.2, 0.1), 0.7).unwrap();
        let p = Vector2::new(1.0, 2.0);
        assert!((e.from_local(&e.to_local(&p)) - p).norm() < 1e-15);
        // The first axis points along (cos 0.7, sin 0.7).
        let tip = e.from_local(&Vector2::new(0.2, 0.0));
        assert!((tip - e.center - 0.2 * Vector2::new(0.7f64.cos(), 0.7f64.sin())).norm() < 1e-15);
    }
}
