//! The original point-obstacle coupling term of Hoffmann et al. (eqs 6-7), the baseline.

use nalgebra::Vector3;

use super::{
    CouplingTerm, MIN_SPEED, PARALLEL_TOLERANCE, angle_between, check_parameter, check_vector,
    flush_tiny, rotate_quarter_turn,
};
use crate::error::Result;

/// `C = gamma R ydot theta exp(-beta theta)` (eqs 6-7 combined) for a point obstacle `o`.
///
/// `a = o - y`, `theta = atan2(|a x ydot|, a . ydot)` in `[0, pi]` (so `|theta| = theta`),
/// `R ydot = unit(r) x ydot` with `r = a x ydot`: `ydot` turned by `pi/2` in the P-plane,
/// away from the obstacle (`R ydot` points along minus the part of `a` orthogonal to `ydot`).
///
/// When `r` is undefined (`|r| <= 1e-12 |a| |ydot|`: heading straight at the obstacle, straight
/// away from it, or sitting on it) the term is zero: this is the dead zone of Fig. 3, kept
/// as in the original. Also zero when `|ydot| < 1e-12`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hoffmann {
    obstacle: Vector3<f64>,
    gamma: f64,
    beta: f64,
}

impl Hoffmann {
    /// Default `gamma` (the original's).
    pub const DEFAULT_GAMMA: f64 = 1000.0;
    /// Default `beta = 20 / pi` (the original's).
    pub const DEFAULT_BETA: f64 = 20.0 / std::f64::consts::PI;

    /// The term for the point obstacle `obstacle` with gain `gamma >= 0` and shape
    /// `beta >= 0`; errors on non-finite or negative values.
    pub fn new(obstacle: Vector3<f64>, gamma: f64, beta: f64) -> Result<Self> {
        check_vector("Hoffmann obstacle", &obstacle)?;
        check_parameter("Hoffmann gamma", gamma, false)?;
        check_parameter("Hoffmann beta", beta, false)?;
        Ok(Self {
            obstacle,
            gamma,
            beta,
        })
    }

    /// The term with the original parameters `gamma = 1000`, `beta = 20 / pi`.
    pub fn with_defaults(obstacle: Vector3<f64>) -> Result<Self> {
        Self::new(obstacle, Self::DEFAULT_GAMMA, Self::DEFAULT_BETA)
    }

    /// The obstacle's position.
    pub fn obstacle(&self) -> &Vector3<f64> {
        &self.obstacle
    }

    /// The gain `gamma`.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The shape `beta`.
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

impl CouplingTerm for Hoffmann {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        let speed = ydot.norm();
        if speed < MIN_SPEED {
            return Vector3::zeros();
        }
        let a = self.obstacle - y;
        let (theta, r, r_norm) = angle_between(&a, ydot);
        if r_norm <= PARALLEL_TOLERANCE * a.norm() * speed {
            return Vector3::zeros();
        }
        flush_tiny(
            rotate_quarter_turn(&r, r_norm, ydot)
                * (self.gamma * theta * (-self.beta * theta).exp()),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_away_from_the_obstacle() {
        let h = Hoffmann::with_defaults(Vector3::new(1.0, 0.1, 0.05)).unwrap();
        let c = h.acceleration(&Vector3::zeros(), &Vector3::new(1.0, 0.0, 0.0));
        assert!(c.y < 0.0 && c.z < 0.0, "{c:?}");
        assert!(c.x.abs() < 1e-12 * c.norm());
        // Magnitude: gamma |ydot| theta exp(-beta theta).
        let theta = (0.1f64.hypot(0.05)).atan2(1.0);
        let expected = 1000.0 * theta * (-20.0 / std::f64::consts::PI * theta).exp();
        assert!((c.norm() - expected).abs() < 1e-9 * expected);
    }

    #[test]
    fn has_a_dead_zone_straight_ahead() {
        let h = Hoffmann::with_defaults(Vector3::new(0.5, 0.0, 0.0)).unwrap();
        let c = h.acceleration(&Vector3::zeros(), &Vector3::new(0.7, 0.0, 0.0));
        assert_eq!(c, Vector3::zeros());
        // Nearly ahead: tiny, much smaller than at a 10 degree heading.
        let tiny = h.acceleration(&Vector3::new(0.0, 1e-6, 0.0), &Vector3::new(0.7, 0.0, 0.0));
        let wide = h.acceleration(&Vector3::new(0.0, 0.088, 0.0), &Vector3::new(0.7, 0.0, 0.0));
        assert!(tiny.norm() < 1e-3 * wide.norm());
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(Hoffmann::new(Vector3::zeros(), -1.0, 1.0).is_err());
        assert!(Hoffmann::new(Vector3::zeros(), 1.0, f64::NAN).is_err());
        assert!(Hoffmann::new(Vector3::new(f64::INFINITY, 0.0, 0.0), 1.0, 1.0).is_err());
    }
}
