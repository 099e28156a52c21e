//! The heading-guidance coupling term (eq 9, Sec. III-B).

use nalgebra::Vector3;

use super::{
    CouplingTerm, MIN_SPEED, PARALLEL_TOLERANCE, angle_between, check_direction, check_parameter,
    check_vector, fallback_turn, flush_tiny, rotate_quarter_turn,
};
use crate::error::Result;

/// `C_HG = R' ydot alpha thetahat w(d)` (eq 9), a temporary pull of the heading towards a
/// desired direction `ydot_d`, for one obstacle.
///
/// - `R' ydot = unit(r') x ydot`, `r' = ydot x ydot_d`: `ydot` turned by `pi/2` towards
///   `ydot_d`; `thetahat = atan2(|ydot x ydot_d|, ydot . ydot_d)` in `[0, pi]`.
/// - `w(d) = 1 - exp(-kappa d^2)`, `d = |o - y|`. The printed `exp(1 + kappa d^2)` is a typo
///   (it grows without bound and contradicts the stated counterphase with eq 8): with this `w`,
///   for the same `alpha` and `kappa` the guidance acts far from the obstacle and eq (8) close
///   to it.
/// - **Temporary**: active only while the system is still before the obstacle, in front of
///   the plane where it passes it (`(y - q) . n < 0` for a [`Window::until`] plane through `q`
///   with normal `n`; default: the obstacle's centre and the local `x` axis), zero afterwards,
///   so the attractor brings the system to the goal; and, if a [`Window::from`] plane is set,
///   only once the system has passed it (on a curved path, where the straight heading for
///   the detour point starts).
/// - Degenerate headings: zero when `ydot` is parallel to `ydot_d` (`thetahat = 0`, nothing to
///   correct); when anti-parallel the turn goes towards local `+z` (local `+y` if `ydot` is
///   vertical), with the full `thetahat = pi`. Zero when `|ydot| < 1e-12`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingGuidance {
    obstacle: Vector3<f64>,
    desired_heading: Vector3<f64>,
    alpha: f64,
    kappa: f64,
    window: Window,
}

/// A plane through `point` with unit `normal`: the half-space `(y - point) . normal >= 0`
/// lies past it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: Vector3<f64>,
    /// The unit normal, pointing the way the system moves.
    pub normal: Vector3<f64>,
}

impl Plane {
    /// A validated plane (the normal is normalised).
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>) -> Result<Self> {
        check_vector("heading-guidance plane point", &point)?;
        let normal = check_direction("heading-guidance plane normal", &normal)?;
        Ok(Self { point, normal })
    }

    /// Whether `y` lies past the plane.
    #[inline(always)]
    fn passed(&self, y: &Vector3<f64>) -> bool {
        (y - self.point).dot(&self.normal) >= 0.0
    }
}

/// Where heading guidance acts: from a plane (if any) until a plane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Window {
    /// Guidance starts once the system passes this plane (`None`: at once).
    pub from: Option<Plane>,
    /// Guidance stops once the system passes this plane (`None`: the plane through the
    /// obstacle's centre across the local `x` axis).
    pub until: Option<Plane>,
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
            window: Window::default(),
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

    /// Sets where the guidance acts (see [`Window`]).
    pub fn set_window(&mut self, window: Window) {
        self.window = window;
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

    /// Where the guidance acts.
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// Whether the guidance acts at `y`.
    #[inline(always)]
    fn active(&self, y: &Vector3<f64>) -> bool {
        let past_end = match &self.window.until {
            Some(plane) => plane.passed(y),
            None => y.x >= self.obstacle.x,
        };
        !past_end && self.window.from.is_none_or(|plane| plane.passed(y))
    }
}

impl CouplingTerm for HeadingGuidance {
    #[inline(always)]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        let speed_sq = ydot.norm_squared();
        if !self.active(y) || speed_sq < MIN_SPEED * MIN_SPEED {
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
        later.set_window(Window {
            from: None,
            until: Some(Plane::new(Vector3::new(0.8, 0.0, 0.0), Vector3::x()).unwrap()),
        });
        assert!(later.acceleration(&Vector3::new(0.6, 0.0, 0.0), &v).z > 0.0);
        // A tilted end plane, and a start plane: off before it, on past it.
        let mut window = later;
        window.set_window(Window {
            from: Some(Plane::new(Vector3::new(-0.5, 0.0, 0.0), Vector3::x()).unwrap()),
            until: Some(Plane::new(o, Vector3::new(1.0, 1.0, 0.0)).unwrap()),
        });
        assert_eq!(
            window.acceleration(&Vector3::new(-0.6, 0.0, 0.0), &v),
            Vector3::zeros()
        );
        assert!(window.acceleration(&Vector3::new(-0.4, 0.0, 0.0), &v).z > 0.0);
        assert!(window.acceleration(&Vector3::new(0.45, -0.1, 0.0), &v).z > 0.0);
        assert_eq!(
            window.acceleration(&Vector3::new(0.45, 0.1, 0.0), &v),
            Vector3::zeros()
        );
        assert!(Plane::new(o, Vector3::zeros()).is_err());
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
