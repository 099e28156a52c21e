//! The ellipsoid with a pose: the unified system-obstacle descriptor of Sec. IV-B
//! (eq. 10 with `lambda4 = lambda5 = 1`, plus a centre and a rotation that the paper omits).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::distance::{closest_on_ellipsoid, euclidean_distance};
use crate::error::{Error, Result, ensure_finite};

/// An ellipsoid `{ c + R diag(a) u : |u| <= 1 }`.
///
/// `rotation` is a proper rotation whose columns are the ellipsoid's axes in the parent frame;
/// `semi_axes[i]` is the half-length along column `i`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipsoid {
    /// Centre in the parent frame.
    pub center: Vector3<f64>,
    /// Semi-axis lengths `(lambda1, lambda2, lambda3)`, all positive.
    pub semi_axes: Vector3<f64>,
    /// Columns are the principal axes in the parent frame.
    pub rotation: Matrix3<f64>,
}

impl Ellipsoid {
    /// A validated ellipsoid: finite values, positive semi-axes, an orthonormal right-handed
    /// rotation (to 1e-6).
    pub fn new(
        center: Vector3<f64>,
        semi_axes: Vector3<f64>,
        rotation: Matrix3<f64>,
    ) -> Result<Self> {
        ensure_finite("ellipsoid centre", center.as_slice())?;
        ensure_finite("ellipsoid semi-axes", semi_axes.as_slice())?;
        if semi_axes.iter().any(|&a| a <= 0.0) {
            return Err(Error::invalid(
                "ellipsoid semi-axes",
                format!("must be positive, got {semi_axes:?}"),
            ));
        }
        super::ensure_rotation("ellipsoid rotation", &rotation)?;
        Ok(Self {
            center,
            semi_axes,
            rotation,
        })
    }

    /// An ellipsoid whose axes are the parent frame's.
    pub fn axis_aligned(center: Vector3<f64>, semi_axes: Vector3<f64>) -> Result<Self> {
        Self::new(center, semi_axes, Matrix3::identity())
    }

    /// A sphere.
    pub fn sphere(center: Vector3<f64>, radius: f64) -> Result<Self> {
        Self::axis_aligned(center, Vector3::repeat(radius))
    }

    /// `p` expressed in the ellipsoid's own frame (centre at the origin, axes = coordinate axes).
    #[inline]
    pub fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.tr_mul(&(p - self.center))
    }

    /// The inside-outside function, eq. (10) with `lambda4 = lambda5 = 1`:
    /// `F(p) = sum_i (q_i / lambda_i)^2` for `q` = `p` in the ellipsoid's frame.
    /// `F < 1` inside, `= 1` on the surface, `> 1` outside.
    #[inline]
    pub fn inside_outside(&self, p: &Vector3<f64>) -> f64 {
        self.to_local(p)
            .component_div(&self.semi_axes)
            .norm_squared()
    }

    /// The exact closest surface point to `p` and the signed distance to it (negative inside),
    /// by Eberly's root finding on the Lagrange multiplier (safeguarded Newton on a shifted
    /// multiplier, see the `distance` module). Robust on the axes and principal planes, at the
    /// centre, inside, and for flat or elongated ellipsoids. No allocation.
    #[inline]
    pub fn closest_point_and_signed_distance(&self, p: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let mut no_warm_start = f64::NAN;
        let (local, signed) = self.closest_in_own_frame(&self.to_local(p), &mut no_warm_start);
        (self.center + self.rotation * local, signed)
    }

    /// [`Ellipsoid::closest_point_and_signed_distance`] for a query `q` in the ellipsoid's
    /// own frame, the closest point also in that frame; `root` warm-starts the root finding
    /// with the multiplier of a nearby query (NaN for none) and receives this one's (NaN
    /// where the answer needs none).
    #[inline]
    pub fn closest_in_own_frame(&self, q: &Vector3<f64>, root: &mut f64) -> (Vector3<f64>, f64) {
        // Sort the axes by decreasing length: order[k] is the local axis of sorted slot k.
        let a = self.semi_axes;
        let mut order = [0usize, 1, 2];
        if a[order[0]] < a[order[1]] {
            order.swap(0, 1);
        }
        if a[order[1]] < a[order[2]] {
            order.swap(1, 2);
        }
        if a[order[0]] < a[order[1]] {
            order.swap(0, 1);
        }
        let e = order.map(|i| a[i]);
        let y = order.map(|i| q[i].abs());
        let (x, g) = closest_on_ellipsoid(e, y, root);
        let distance = euclidean_distance(&x, &y);
        let mut local = Vector3::zeros();
        for k in 0..3 {
            local[order[k]] = x[k].copysign(q[order[k]]);
        }
        (local, if g < 0.0 { -distance } else { distance })
    }

    /// The exact signed distance from `p` to the surface: positive outside, negative inside.
    /// This is the clearance of every metric (docs/design.md §3).
    #[inline]
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        self.closest_point_and_signed_distance(p).1
    }

    /// Bounds `(lower, upper)` of [`Self::signed_distance`] without its root finding, from
    /// the scaled radius `r = sqrt(F(p))` (eq. 10): `(r - 1) lambda_min <= d <= (r - 1)
    /// lambda_max` outside (`r >= 1`), the two factors swapped inside. Every point `y` of the
    /// surface or the inside has `|(p - y) / lambda| >= |r - 1|`, so `|p - y| >= |r - 1|
    /// lambda_min`; and `p / r` (in the ellipsoid's frame) is on the surface, `|r - 1| |p| / r
    /// <= |r - 1| lambda_max` from `p`.
    #[inline]
    pub fn distance_bounds(&self, p: &Vector3<f64>) -> (f64, f64) {
        let r = self.inside_outside(p).sqrt();
        let (small, large) = (self.semi_axes.min(), self.semi_axes.max());
        if r >= 1.0 {
            ((r - 1.0) * small, (r - 1.0) * large)
        } else {
            ((r - 1.0) * large, (r - 1.0) * small)
        }
    }

    /// The exact closest surface point to `p`.
    #[inline]
    pub fn closest_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.closest_point_and_signed_distance(p).0
    }

    /// The shape matrix `M = R diag(1 / lambda^2) R^T`, so that `F(p) = (p - c)^T M (p - c)`.
    pub fn shape_matrix(&self) -> Matrix3<f64> {
        let inv_sq = self.semi_axes.map(|a| 1.0 / (a * a));
        self.rotation * Matrix3::from_diagonal(&inv_sq) * self.rotation.transpose()
    }

    /// The support point in direction `n` (any non-zero vector): the surface point maximising
    /// `n . p`, i.e. `c + S n / sqrt(n^T S n)` with `S = R diag(lambda^2) R^T`.
    /// Returns the centre for a zero direction.
    pub fn support(&self, n: &Vector3<f64>) -> Vector3<f64> {
        let local = self.rotation.tr_mul(n);
        let scaled = local
            .component_mul(&self.semi_axes)
            .component_mul(&self.semi_axes);
        let h = local.dot(&scaled).sqrt();
        if h > 0.0 && h.is_finite() {
            self.center + self.rotation * scaled / h
        } else {
            self.center
        }
    }

    /// `n` points on the surface, evenly spread: a Fibonacci lattice on the unit sphere
    /// mapped onto the ellipsoid.
    pub fn surface_samples(&self, n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|i| {
                let unit = super::fibonacci_direction(i, n);
                self.center + self.rotation * unit.component_mul(&self.semi_axes)
            })
            .collect()
    }

    /// The support value `h(n) = max_p n . (p - c) = sqrt(n^T S n)`: the half-width of the
    /// ellipsoid along the unit vector `n`.
    pub fn half_width(&self, n: &Vector3<f64>) -> f64 {
        self.rotation
            .tr_mul(n)
            .component_mul(&self.semi_axes)
            .norm()
    }
}

/// Whether `q` (in an ellipsoid's own frame, semi-axes `a`) may lie within `m` of it: inside
/// the ellipsoid of semi-axes `sqrt((1 + 1/t) a_i^2 + (1 + t) m^2)`, which contains the
/// Minkowski sum of the ellipsoid and the ball of radius `m` for every `t > 0` (the outer
/// ellipsoid of a sum of two; `a_i + m` does not: it misses corners of elongated shapes).
/// `t = m / max(a)` keeps it tight for round shapes.
#[inline]
pub(crate) fn may_lie_within(q: &Vector3<f64>, a: &Vector3<f64>, m: f64) -> bool {
    let t = m / a.max();
    let (u, w) = (1.0 + 1.0 / t, (1.0 + t) * m * m);
    q.iter()
        .zip(a.iter())
        .map(|(q, a)| q * q / (u * a * a + w))
        .sum::<f64>()
        < 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]

        /// The cheap bounds hold the exact signed distance, inside and out, for elongated,
        /// flat and turned ellipsoids.
        #[test]
        fn the_distance_bounds_hold_the_exact_distance(
            a in prop::array::uniform3(0.005f64..1.0),
            angles in prop::array::uniform3(-3.2f64..3.2),
            p in prop::array::uniform3(-2.0f64..2.0),
            scale in 0.0f64..1.5,
        ) {
            let rotation = *nalgebra::Rotation3::from_euler_angles(angles[0], angles[1], angles[2]).matrix();
            let e = Ellipsoid::new(Vector3::new(0.1, -0.2, 0.3), Vector3::from(a), rotation).unwrap();
            // Points near the shape too: `scale` pulls `p` towards the centre.
            let x = e.center + Vector3::from(p) * scale;
            let (lo, hi) = e.distance_bounds(&x);
            let d = e.signed_distance(&x);
            let tol = 1e-9 * (1.0 + d.abs());
            prop_assert!(lo <= d + tol && d <= hi + tol, "{lo} <= {d} <= {hi}");
        }
    }

    /// The gate never leaves out a point within `m` of the surface, however elongated.
    #[test]
    fn the_gate_contains_every_point_within_reach() {
        let a = Vector3::new(1.0, 0.01, 0.3);
        let m = 0.5;
        for k in 0..2000 {
            let (s, t) = (k as f64 * 0.7391, k as f64 * 1.913);
            let u = Vector3::new(s.cos() * t.sin(), s.sin() * t.sin(), t.cos());
            // A surface point pushed out along any direction by m (a point of the sum).
            let surface = a.component_mul(&u);
            let out = Vector3::new((k as f64 * 0.37).cos(), (k as f64 * 0.11).sin(), 0.3);
            let p = surface + out.normalize() * m * 0.999;
            assert!(may_lie_within(&p, &a, m), "{p:?}");
        }
        assert!(!may_lie_within(&Vector3::new(3.0, 0.0, 0.0), &a, m));
    }

    #[test]
    fn support_of_axis_aligned_is_the_pole() {
        let e = Ellipsoid::axis_aligned(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.3, 0.2, 0.1))
            .unwrap();
        let s = e.support(&Vector3::new(0.0, 2.0, 0.0));
        assert!((s - Vector3::new(1.0, 2.2, 3.0)).norm() < 1e-15);
        assert!((e.half_width(&Vector3::z()) - 0.1).abs() < 1e-15);
        assert!((e.inside_outside(&s) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn surface_samples_lie_on_the_surface() {
        let e = Ellipsoid::axis_aligned(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.3, 0.2, 0.1))
            .unwrap();
        let s = e.surface_samples(500);
        assert_eq!(s.len(), 500);
        assert!(s.iter().all(|p| (e.inside_outside(p) - 1.0).abs() < 1e-12));
    }

    #[test]
    fn rejects_bad_values() {
        assert!(Ellipsoid::axis_aligned(Vector3::zeros(), Vector3::new(0.1, 0.0, 0.1)).is_err());
        assert!(
            Ellipsoid::axis_aligned(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::repeat(0.1))
                .is_err()
        );
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!(Ellipsoid::new(Vector3::zeros(), Vector3::repeat(0.1), reflection).is_err());
    }
}
