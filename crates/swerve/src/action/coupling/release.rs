//! Beyond the paper: the learned terms released near the goal, so that the motion ends as the
//! primitive ends.
//!
//! Eq (8) turns the velocity by `pi/2`: a gyroscopic term, which does no work but, with the
//! transformation system's damping, slows its convergence to the goal. Far from its obstacle,
//! with the small `kappa` the sweep predicts for small sections, the term still acts where
//! the goal is, and a rollout can creep round the goal for seconds: without the release, 3 of
//! the 1,075 LASA scenes of `swerve reproduce demonstrations` and 0.7 % of the feasible scenes
//! of `swerve reproduce dynamic` did not arrive within `3 tau T`.
//!
//! [`GoalRelease`] weighs the obstacle terms by `w(rho)`, `rho = |y - g| / R`: `w = 0` for
//! `rho <= 1/2`, `1` for `rho >= 1`, and the smoothstep `t^2 (3 - 2 t)`, `t = 2 rho - 1`, in
//! between. The planner takes `R` as what the goal leaves beyond the clearance,
//! `R = min_i d_i(g) - Delta` over the engaged obstacles' unified ellipsoids: every point
//! within `R` of the goal is then at least `Delta` from every engaged obstacle, and needs no
//! avoidance. A scalar weight keeps every term orthogonal to `ydot` (Sec. III-D).
//! The clearance barrier, a correction and not a term, is never released.

use nalgebra::Vector3;

use super::{check_vector, smoothstep};
use crate::error::{Error, Result};

/// Where the obstacle terms are released: within half of `radius` of `goal`, fading in up to
/// `radius` (zero radius: never).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GoalRelease {
    goal: Vector3<f64>,
    inv_radius: f64,
}

impl GoalRelease {
    /// The release round `goal` (local frame) of outer radius `radius >= 0` (m).
    pub fn new(goal: Vector3<f64>, radius: f64) -> Result<Self> {
        check_vector("goal release centre", &goal)?;
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::invalid(
                "goal release radius",
                format!("must be finite and >= 0, got {radius}"),
            ));
        }
        Ok(Self {
            goal,
            inv_radius: if radius > 0.0 { 1.0 / radius } else { 0.0 },
        })
    }

    /// The outer radius (m; 0 when never released).
    pub fn radius(&self) -> f64 {
        if self.inv_radius > 0.0 {
            1.0 / self.inv_radius
        } else {
            0.0
        }
    }

    /// The weight `w(rho)` of the obstacle terms at `y`.
    #[inline]
    pub fn weight(&self, y: &Vector3<f64>) -> f64 {
        if self.inv_radius == 0.0 {
            return 1.0;
        }
        let rho = (y - self.goal).norm() * self.inv_radius;
        smoothstep(2.0 * rho - 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_is_zero_inside_one_outside_and_smooth_between() {
        let r = GoalRelease::new(Vector3::new(1.0, 0.0, 0.0), 0.2).unwrap();
        let at = |d: f64| r.weight(&Vector3::new(1.0, d, 0.0));
        assert_eq!(at(0.0), 0.0);
        assert_eq!(at(0.1), 0.0);
        assert_eq!(at(0.2), 1.0);
        assert_eq!(at(5.0), 1.0);
        assert!((at(0.15) - 0.5).abs() < 1e-12);
        // Monotone in between.
        let mut last = 0.0;
        for k in 0..=100 {
            let w = at(0.1 + 0.001 * k as f64);
            assert!(w >= last);
            last = w;
        }
        assert!((r.radius() - 0.2).abs() < 1e-15);
    }

    #[test]
    fn zero_radius_never_releases_and_bad_radii_are_errors() {
        let r = GoalRelease::new(Vector3::zeros(), 0.0).unwrap();
        assert_eq!(r.weight(&Vector3::zeros()), 1.0);
        assert_eq!(GoalRelease::default().weight(&Vector3::zeros()), 1.0);
        assert!(GoalRelease::new(Vector3::zeros(), -0.1).is_err());
        assert!(GoalRelease::new(Vector3::zeros(), f64::NAN).is_err());
        let e = GoalRelease::new(Vector3::new(f64::NAN, 0.0, 0.0), 0.1).unwrap_err();
        assert!(e.to_string().contains("goal release"), "{e}");
    }
}
