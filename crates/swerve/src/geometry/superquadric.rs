//! The superquadric with a pose (Sec. IV-A, eq. 10): three semi-axes `lambda1..3`, two shape
//! exponents `eps1 = lambda4`, `eps2 = lambda5`, plus the centre and rotation the paper omits
//! (docs/design.md §3). The ellipsoid is the case `eps1 = eps2 = 1`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::ellipsoid::Ellipsoid;
use crate::error::{Error, Result, ensure_finite};

/// The admissible shape exponents `[min, max]`: the convex superquadrics, kept away from the
/// box (`eps -> 0`) and the octahedron (`eps -> 2`) limits where the inside-outside function
/// and its dual are numerically singular. The fit (eq. 11) keeps its exponents in this range.
pub const EXPONENT_RANGE: [f64; 2] = [0.1, 1.9];

/// A superquadric `{ c + R q : F(q) <= 1 }` with eq. (10)'s inside-outside function `F`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Superquadric {
    /// Centre in the parent frame.
    pub center: Vector3<f64>,
    /// Semi-axes `(lambda1, lambda2, lambda3)`, positive.
    pub semi_axes: Vector3<f64>,
    /// `eps1 = lambda4`: the exponent between the `xy` section and `z`.
    pub eps1: f64,
    /// `eps2 = lambda5`: the exponent of the `xy` section.
    pub eps2: f64,
    /// Columns are the superquadric's axes in the parent frame (a proper rotation).
    pub rotation: Matrix3<f64>,
}

/// `|v|_p` of a non-negative pair with `p >= 1`, without overflow for large `p`.
#[inline]
fn p_norm(x: f64, y: f64, p: f64) -> f64 {
    let m = x.max(y);
    if m == 0.0 {
        return 0.0;
    }
    m * ((x / m).powf(p) + (y / m).powf(p)).powf(1.0 / p)
}

impl Superquadric {
    /// A validated superquadric: finite values, positive semi-axes, exponents in
    /// [`EXPONENT_RANGE`], a proper rotation (the same check as [`Ellipsoid::new`]).
    pub fn new(
        center: Vector3<f64>,
        semi_axes: Vector3<f64>,
        eps1: f64,
        eps2: f64,
        rotation: Matrix3<f64>,
    ) -> Result<Self> {
        let pose = Ellipsoid::new(center, semi_axes, rotation)
            .map_err(|e| Error::invalid("superquadric", e.to_string()))?;
        ensure_finite("superquadric exponents", &[eps1, eps2])?;
        for (name, eps) in [("eps1", eps1), ("eps2", eps2)] {
            if !(EXPONENT_RANGE[0]..=EXPONENT_RANGE[1]).contains(&eps) {
                return Err(Error::invalid(
                    format!("superquadric {name}"),
                    format!(
                        "{eps} is outside the convex range [{}, {}]",
                        EXPONENT_RANGE[0], EXPONENT_RANGE[1]
                    ),
                ));
            }
        }
        Ok(Self {
            center,
            semi_axes: pose.semi_axes,
            eps1,
            eps2,
            rotation: pose.rotation,
        })
    }

    /// The ellipsoid as a superquadric (`eps1 = eps2 = 1`).
    pub fn from_ellipsoid(e: &Ellipsoid) -> Self {
        Self {
            center: e.center,
            semi_axes: e.semi_axes,
            eps1: 1.0,
            eps2: 1.0,
            rotation: e.rotation,
        }
    }

    /// `p` in the superquadric's own frame.
    #[inline]
    pub fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.tr_mul(&(p - self.center))
    }

    /// Eq. (10) in the superquadric's own frame, with absolute values:
    /// `F(q) = ((|x|/l1)^(2/l5) + (|y|/l2)^(2/l5))^(l5/l4) + (|z|/l3)^(2/l4)`.
    #[inline]
    pub fn inside_outside_local(&self, q: &Vector3<f64>) -> f64 {
        let a = self.semi_axes;
        let xy = (q.x.abs() / a.x).powf(2.0 / self.eps2) + (q.y.abs() / a.y).powf(2.0 / self.eps2);
        xy.powf(self.eps2 / self.eps1) + (q.z.abs() / a.z).powf(2.0 / self.eps1)
    }

    /// The inside-outside function, eq. (10): `F < 1` inside, `= 1` on the surface, `> 1`
    /// outside.
    #[inline]
    pub fn inside_outside(&self, p: &Vector3<f64>) -> f64 {
        self.inside_outside_local(&self.to_local(p))
    }

    /// The radial distance: the signed distance from `p` to the surface along the ray from the
    /// centre, `|q| (1 - F(q)^(-eps1/2))` (`F^(eps1/2)` is homogeneous of degree one). It
    /// equals the true distance on the surface and for a sphere, and lies within a factor of
    /// the largest axis ratio of it elsewhere; zero at the centre.
    #[inline]
    pub fn radial_distance(&self, p: &Vector3<f64>) -> f64 {
        let q = self.to_local(p);
        let gauge = self.inside_outside_local(&q).powf(0.5 * self.eps1);
        if gauge > 0.0 {
            q.norm() * (1.0 - 1.0 / gauge)
        } else {
            0.0
        }
    }

    /// The support value `h(n) = max_{p} n . (p - c)` over the superquadric.
    ///
    /// Exact (closed form): `F^(eps1/2)` is the nested norm
    /// `|(|(x/l1, y/l2)|_(2/eps2), z/l3)|_(2/eps1)`, so `h` is the nested dual norm
    /// `|(|(l1 m1, l2 m2)|_(p2), l3 m3)|_(p1)` of `m = R^T n`, with the conjugate exponents
    /// `p_i = 1 / (1 - eps_i / 2)`; valid for the convex exponents of [`EXPONENT_RANGE`].
    pub fn half_width(&self, n: &Vector3<f64>) -> f64 {
        let m = self.rotation.tr_mul(n);
        let a = self.semi_axes;
        let (p1, p2) = self.dual_exponents();
        let inner = p_norm((a.x * m.x).abs(), (a.y * m.y).abs(), p2);
        p_norm(inner, (a.z * m.z).abs(), p1)
    }

    /// The support point in direction `n`: the surface point maximising `n . p`, the gradient
    /// of [`Superquadric::half_width`] (closed form, see there). The centre for a zero `n`.
    pub fn support(&self, n: &Vector3<f64>) -> Vector3<f64> {
        let m = self.rotation.tr_mul(n);
        let a = self.semi_axes;
        let (p1, p2) = self.dual_exponents();
        let alpha = a.component_mul(&m).abs();
        let inner = p_norm(alpha.x, alpha.y, p2);
        let h = p_norm(inner, alpha.z, p1);
        if !(h > 0.0 && h.is_finite()) {
            return self.center;
        }
        // d|(u, v)|_p / du = (u / |(u, v)|_p)^(p - 1).
        let ratio = |num: f64, den: f64, p: f64| {
            if den > 0.0 {
                (num / den).powf(p - 1.0)
            } else {
                0.0
            }
        };
        let d_inner = ratio(inner, h, p1);
        let local = Vector3::new(
            a.x * d_inner * ratio(alpha.x, inner, p2) * m.x.signum(),
            a.y * d_inner * ratio(alpha.y, inner, p2) * m.y.signum(),
            a.z * ratio(alpha.z, h, p1) * m.z.signum(),
        );
        self.center + self.rotation * local
    }

    /// `n` points on the surface: the Fibonacci lattice of the unit sphere scaled by the
    /// semi-axes (an ellipsoid's [`Ellipsoid::surface_samples`]), each projected along its
    /// ray from the centre onto the surface (`q F(q)^(-eps1/2)`, `F^(eps1/2)` being
    /// homogeneous of degree one). Evenly spread for round shapes, denser towards the faces'
    /// centres for boxes.
    pub fn surface_samples(&self, n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|i| {
                let q = super::fibonacci_direction(i, n).component_mul(&self.semi_axes);
                let gauge = self.inside_outside_local(&q).powf(-0.5 * self.eps1);
                self.center + self.rotation * (q * gauge)
            })
            .collect()
    }

    /// The conjugate exponents `(p1, p2)` of `2/eps1` and `2/eps2`.
    #[inline]
    fn dual_exponents(&self) -> (f64, f64) {
        (1.0 / (1.0 - 0.5 * self.eps1), 1.0 / (1.0 - 0.5 * self.eps2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipsoid_case_matches_the_ellipsoid() {
        let r = *nalgebra::Rotation3::from_euler_angles(0.3, 0.2, -0.4).matrix();
        let e =
            Ellipsoid::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.3, 0.2, 0.1), r).unwrap();
        let s = Superquadric::from_ellipsoid(&e);
        let p = Vector3::new(0.4, -0.1, 0.25);
        assert!((s.inside_outside(&p) - e.inside_outside(&p)).abs() < 1e-12);
        let n = Vector3::new(0.3, -0.5, 0.8);
        assert!((s.support(&n) - e.support(&n)).norm() < 1e-14);
        assert!((s.half_width(&n.normalize()) - e.half_width(&n.normalize())).abs() < 1e-14);
    }

    #[test]
    fn surface_samples_lie_on_the_surface_and_are_the_ellipsoids_for_unit_exponents() {
        let r = *nalgebra::Rotation3::from_euler_angles(0.3, 0.2, -0.4).matrix();
        let e =
            Ellipsoid::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.3, 0.2, 0.1), r).unwrap();
        let round = Superquadric::from_ellipsoid(&e).surface_samples(200);
        for (s, t) in round.iter().zip(e.surface_samples(200)) {
            assert!((s - t).norm() < 1e-15);
        }
        let boxy = Superquadric::new(e.center, e.semi_axes, 0.1, 0.3, r).unwrap();
        let samples = boxy.surface_samples(500);
        assert_eq!(samples.len(), 500);
        for p in &samples {
            assert!((boxy.inside_outside(p) - 1.0).abs() < 1e-9, "{p:?}");
        }
        // Every face is reached: the extents along the axes are the box's within 2 %.
        for k in 0..3 {
            let axis = r.column(k);
            let reach = samples
                .iter()
                .map(|p| axis.dot(&(p - e.center)))
                .fold(0.0, f64::max);
            assert!(
                (reach / e.semi_axes[k] - 1.0).abs() < 0.02,
                "axis {k}: {reach}"
            );
        }
    }

    #[test]
    fn box_like_support_reaches_the_corner() {
        let s = Superquadric::new(
            Vector3::zeros(),
            Vector3::new(0.3, 0.2, 0.1),
            0.1,
            0.1,
            Matrix3::identity(),
        )
        .unwrap();
        let corner = s.support(&Vector3::new(1.0, 1.0, 1.0));
        // Close to the box corner (0.3, 0.2, 0.1), on the surface.
        assert!(
            (corner - Vector3::new(0.3, 0.2, 0.1)).norm() < 0.03,
            "{corner:?}"
        );
        assert!((s.inside_outside(&corner) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn rejects_non_convex_or_bad_exponents() {
        let ok = |e1, e2| {
            Superquadric::new(
                Vector3::zeros(),
                Vector3::repeat(0.1),
                e1,
                e2,
                Matrix3::identity(),
            )
            .is_ok()
        };
        assert!(ok(1.0, 0.5));
        assert!(!ok(2.5, 1.0));
        assert!(!ok(1.0, 0.0));
        assert!(!ok(f64::NAN, 1.0));
    }
}
