//! Beyond the paper: the reach of an obstacle's terms, so that away from the obstacle the
//! motion is the demonstrated one.
//!
//! Eq (8)'s distance factor `exp(-kappa d^2)` is measured from the obstacle's centre and never
//! vanishes; with the small `kappa` the sweep predicts for small sections (about 10 m^-2), the
//! term still turns the motion 30 cm from the obstacle, and eq (9) pulls towards the detour
//! point from where the path first heads for the obstacle. On a demonstrated motion that is a
//! change of the taught path far from anything to avoid: `swerve reproduce demonstrations`
//! measured the path 3-7 cm (median per row) from the obstacle-free rollout where it is more
//! than `2 Delta` from every obstacle.
//!
//! [`Reach`] weighs an obstacle's pair of terms by the signed distance `d` from `y` to its
//! unified ellipsoid: `w = 1` for `d <= near`, `0` for `d >= far`, and the smoothstep between
//! (the planner takes `near = 1.5 Delta`, `far = 2 Delta`:
//! [`crate::planner::PlannerOptions::reach`]).
//! Past the obstacle the transformation system, no longer turned, returns to the primitive's
//! path ([`super::PathHold`] makes that return quick). A scalar weight keeps every
//! term orthogonal to `ydot` (Sec. III-D). The clearance barrier, a correction and not a
//! term, keeps its own gate.
//!
//! Cost: a containing ellipsoid decides most steps without the exact distance (outside the
//! one that contains every point within `far`, `w = 0`; inside the ellipsoid of semi-axes
//! `a + near`, which lies within `near` of the obstacle, `w = 1`); only in the band between
//! is the distance computed. Never allocates.

use super::smoothstep;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::{Ellipsoid, may_lie_within};
use nalgebra::Vector3;

/// The reach of one obstacle's terms: full within `near` of its ellipsoid, none beyond `far`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    ellipsoid: Ellipsoid,
    near: f64,
    far: f64,
}

impl Reach {
    /// The reach round `ellipsoid` (in the frame the DMP runs in), full within `near >= 0`
    /// of it and none beyond `far > near` (m); errors on other values.
    pub fn new(ellipsoid: Ellipsoid, near: f64, far: f64) -> Result<Self> {
        if !(near.is_finite() && far.is_finite() && near >= 0.0 && far > near) {
            return Err(Error::invalid(
                "coupling reach",
                format!("needs finite 0 <= near < far, got near {near}, far {far}"),
            ));
        }
        let ellipsoid = Ellipsoid::new(ellipsoid.center, ellipsoid.semi_axes, ellipsoid.rotation)?;
        Ok(Self {
            ellipsoid,
            near,
            far,
        })
    }

    /// The obstacle.
    pub fn ellipsoid(&self) -> &Ellipsoid {
        &self.ellipsoid
    }

    /// Where the terms act fully (m from the surface).
    pub fn near(&self) -> f64 {
        self.near
    }

    /// Where they stop (m from the surface).
    pub fn far(&self) -> f64 {
        self.far
    }

    /// The weight of the obstacle's terms at `y`.
    #[inline]
    pub fn weight(&self, y: &Vector3<f64>) -> f64 {
        let e = &self.ellipsoid;
        let q = e.to_local(y);
        if !may_lie_within(&q, &e.semi_axes, self.far) {
            return 0.0;
        }
        let inner = e.semi_axes.add_scalar(self.near);
        if q.component_div(&inner).norm_squared() <= 1.0 {
            return 1.0;
        }
        let mut root = f64::NAN;
        let (_, d) = e.closest_in_own_frame(&q, &mut root);
        smoothstep((self.far - d) / (self.far - self.near))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    fn ball() -> Ellipsoid {
        Ellipsoid::sphere(Vector3::new(1.0, 0.0, 0.0), 0.1).unwrap()
    }

    #[test]
    fn full_near_none_far_and_smooth_between() {
        let r = Reach::new(ball(), 0.05, 0.1).unwrap();
        // Along y from the ball's centre: the surface is at 0.1.
        let at = |d: f64| r.weight(&Vector3::new(1.0, 0.1 + d, 0.0));
        assert_eq!(at(-0.2), 1.0);
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(0.05), 1.0);
        assert_eq!(at(0.1), 0.0);
        assert_eq!(at(3.0), 0.0);
        assert!((at(0.075) - 0.5).abs() < 1e-9, "{}", at(0.075));
        let mut last = 1.0;
        for k in 0..=100 {
            let w = at(0.05 + 0.0005 * k as f64);
            assert!(w <= last + 1e-15, "not monotone at {k}");
            last = w;
        }
    }

    /// The shortcuts agree with the exact distance, on an elongated, rotated ellipsoid.
    #[test]
    fn the_shortcuts_agree_with_the_exact_distance() {
        let (c, s) = (0.6f64.cos(), 0.6f64.sin());
        let rotation = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let e = Ellipsoid::new(
            Vector3::new(0.2, -0.1, 0.3),
            Vector3::new(0.3, 0.02, 0.08),
            rotation,
        )
        .unwrap();
        let r = Reach::new(e, 0.03, 0.06).unwrap();
        for k in 0..5000 {
            let (a, b) = (k as f64 * 0.7391, k as f64 * 1.913);
            let dir = Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos());
            let p = e.center + dir * (0.01 + 0.45 * ((k as f64 * 0.618) % 1.0));
            let d = e.signed_distance(&p);
            let exact = smoothstep((0.06 - d) / 0.03);
            assert!((r.weight(&p) - exact).abs() < 1e-9, "at {p:?}: d {d}");
        }
    }

    #[test]
    fn bad_bands_are_errors() {
        assert!(Reach::new(ball(), 0.1, 0.1).is_err());
        assert!(Reach::new(ball(), -0.1, 0.1).is_err());
        assert!(Reach::new(ball(), 0.0, f64::NAN).is_err());
        let e = Reach::new(ball(), 0.2, 0.1).unwrap_err();
        assert!(e.to_string().contains("coupling reach"), "{e}");
    }
}
