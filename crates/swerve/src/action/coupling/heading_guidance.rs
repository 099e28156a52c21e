//! The heading-guidance coupling term (eq 9, Sec. III-B).

use nalgebra::Vector3;

use super::{
    CouplingTerm, MIN_SPEED, PARALLEL_TOLERANCE, angle_between, check_direction, check_parameter,
    check_vector, fallback_turn, flush_tiny, rotate_quarter_turn,
};
use crate::error::{Result, ensure_finite};

/// `C_HG = R' ydot alpha thetahat w(d)` (eq 9), a temporary pull of the heading towards a
/// desired direction `ydot_d`, for one obstacle.
///
/// - `R' ydot = unit(r') x ydot`, `r' = ydot x ydot_d`: `ydot` turned by `pi/2` towards
///   `ydot_d`; `thetahat = atan2(|ydot x ydot_d|, ydot . ydot_d)` in `[0, pi]`.
/// - `w(d) = 1 - exp(-kappa d^2)`, `d = |o - y|`. The printed `exp(1 + kappa d^2)` is a typo
///   (it grows without bound and contradicts the stated counterphase with eq 8): with this `w`,
///   for the same `alpha` and `kappa` the guidance acts far from the obstacle and eq (8) close
///   to it.
/// - **Temporary**: active only while the system is still before the obstacle along the local
///   `x` axis, `y.x < active_until_x` (default: the obstacle's `x`), zero afterwards, so the
///   attractor brings the system to the goal.
/// - Degenerate headings: zero when `ydot` is parallel to `ydot_d` (`thetahat = 0`, nothing to
///   correct); when anti-parallel the turn goes towards local `+z` (local `+y` if `ydot` is
///   vertical), with the full `thetahat = pi`. Zero when `|ydot| < 1e-12`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingGuidance {
    obstacle: Vector3<f64>,
    desired_heading: Vector3<f64>,
    alpha: f64,
    kappa: f64,
    active_until_x: Option<f64>,
}

impl HeadingGuidance {
    /// Guidance towards `desired_heading` (any non-zero length; normalised) for the obstacle
    /// centred at `obstacle`, with gain `alpha >= 0` and distance decay `kappa >= 0`.
    pub fn new(
        obstacle: Vector3<f64>,
        desired_heading: Vector3<f64>,
        alpha: f64,
        kappa: f64,
    ) -> Result<Self> {
        let mut term = Self {
            obstacle: Vector3::zeros(),
            desired_heading: Vector3::x(),
            alpha: 0.0,
            kappa: 0.0,
            active_until_x: None,
        };
        term.set_obstacle(obstacle)?;
        term.set_desired_heading(desired_heading)?;
        term.set_parameters(alpha, kappa)?;
        Ok(term)
    }

    /// Moves the obstacle.
    pub fn set_obstacle(&mut self, obstacle: Vector3<f64>) -> Result<()> {
        check_vector("heading-guidance obstacle", &obstacle)?;
        self.obstacle = obstacle;
        Ok(())
    }

    /// Replaces the desired heading `ydot_d` (normalised; errors if zero or not finite).
    pub fn set_desired_heading(&mut self, desired_heading: Vector3<f64>) -> Result<()> {
        self.desired_heading = check_direction("heading-guidance direction", &desired_heading)?;
        Ok(())
    }

    /// Replaces `alpha` and `kappa`.
    pub fn set_parameters(&mut self, alpha: f64, kappa: f64) -> Result<()> {
        check_parameter("heading-guidance alpha", alpha, false)?;
        check_parameter("heading-guidance kappa", kappa, false)?;
        self.alpha = alpha;
        self.kappa = kappa;
        Ok(())
    }

    /// Sets where along the local `x` axis the guidance switches off (`None`: at the
    /// obstacle's `x`).
    pub fn set_active_until_x(&mut self, x: Option<f64>) -> Result<()> {
        if let Some(x) = x {
            ensure_finite("heading-guidance active_until_x", &[x])?;
        }
        self.active_until_x = x;
        Ok(())
    }

    /// The obstacle's centre.
    pub fn obstacle(&self) -> &Vector3<f64> {
        &self.obstacle
    }

    /// The desired heading `ydot_d` (unit length).
    pub fn desired_heading(&self) -> &Vector3<f64> {
        &self.desired_heading
    }

    /// The gain `alpha`.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The distance decay `kappa`.
    pub fn kappa(&self) -> f64 {
        self.kappa
    }

    /// The local `x` at which the guidance switches off.
    pub fn active_until_x(&self) -> f64 {
        self.active_until_x.unwrap_or(self.obstacle.x)
    }
}

impl CouplingTerm for HeadingGuidance {
    #[inline(always)]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        let speed_sq = ydot.norm_squared();
        if y.x >= self.active_until_x() || speed_sq < MIN_SPEED * MIN_SPEED {
            return Vector3::zeros();
        }
        let (theta_hat, r, r_norm) = angle_between(ydot, &self.desired_heading);
        // |ydot_d| = 1, so the parallel test is |r'| <= 1e-12 |ydot|.
        let turn = if r_norm * r_norm > PARALLEL_TOLERANCE * PARALLEL_TOLERANCE * speed_sq {
            rotate_quarter_turn(&r, r_norm, ydot)
        } else if ydot.dot(&self.desired_heading) > 0.0 {
            return Vector3::zeros();
        } else {
            fallback_turn(ydot, None)
        };
        let w = -(-self.kappa * (self.obstacle - y).norm_squared()).exp_m1();
        flush_tiny(turn * (self.alpha * theta_hat * w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_towards_the_desired_heading_with_eq_9_magnitude() {
        let o = Vector3::new(0.5, 0.0, 0.0);
        let g = HeadingGuidance::new(o, Vector3::new(0.0, 0.0, 2.0), 10.0, 3.0).unwrap();
        let (y, v) = (Vector3::zeros(), Vector3::new(1.0, 0.0, 1.0));
        let c = g.acceleration(&y, &v);
        // Towards +z: the turned vector is (-1, 0, 1)/sqrt2 * |v|.
        assert!((c.normalize() - Vector3::new(-1.0, 0.0, 1.0).normalize()).norm() < 1e-12);
        let expected =
            v.norm() * 10.0 * std::f64::consts::FRAC_PI_4 * (1.0 - (-3.0f64 * 0.25).exp());
        assert!((c.norm() - expected).abs() < 1e-12 * expected);
    }

    #[test]
    fn is_weak_near_the_obstacle_and_off_past_it() {
        let o = Vector3::new(0.5, 0.0, 0.0);
        let g = HeadingGuidance::new(o, Vector3::z(), 10.0, 3.0).unwrap();
        let v = Vector3::x();
        let far = g.acceleration(&Vector3::new(-1.0, 0.0, 0.0), &v);
        let near = g.acceleration(&Vector3::new(0.49, 0.0, 0.0), &v);
        assert!(near.norm() < 1e-3 * far.norm());
        assert_eq!(
            g.acceleration(&Vector3::new(0.5, 0.0, 0.0), &v),
            Vector3::zeros()
        );
        let mut later = g;
        later.set_active_until_x(Some(0.8)).unwrap();
        assert!(later.acceleration(&Vector3::new(0.6, 0.0, 0.0), &v).z > 0.0);
    }

    #[test]
    fn degenerate_headings() {
        let g = HeadingGuidance::new(Vector3::new(5.0, 0.0, 0.0), Vector3::x(), 10.0, 3.0).unwrap();
        // Already on the desired heading.
        assert_eq!(
            g.acceleration(&Vector3::zeros(), &Vector3::new(2.0, 0.0, 0.0)),
            Vector3::zeros()
        );
        // Opposite: turn over (+z) with thetahat = pi.
        let c = g.acceleration(&Vector3::zeros(), &Vector3::new(-2.0, 0.0, 0.0));
        let w = 1.0 - (-3.0f64 * 25.0).exp();
        let expected = 2.0 * 10.0 * std::f64::consts::PI * w;
        assert!((c - Vector3::new(0.0, 0.0, expected)).norm() < 1e-12 * expected);
        assert!(HeadingGuidance::new(Vector3::x(), Vector3::zeros(), 1.0, 1.0).is_err());
        assert!(HeadingGuidance::new(Vector3::x(), Vector3::z(), 1.0, f64::NAN).is_err());
    }
}
