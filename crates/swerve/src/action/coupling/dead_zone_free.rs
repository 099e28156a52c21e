//! The dead-zone-free obstacle-avoidance coupling term (eq 8, Sec. III-A).

use nalgebra::Vector3;

use super::{
    CouplingTerm, MIN_SPEED, PARALLEL_TOLERANCE, angle_between, check_direction, check_parameter,
    check_vector, fallback_turn, flush_tiny, rotate_quarter_turn,
};
use crate::error::Result;

/// `C_OA = R ydot alpha sign(theta) exp(-theta^2 / psi^2) exp(-kappa d^2)` (eq 8).
///
/// `a = o - y` (o: the obstacle's centre), `d = |a|`, `theta = atan2(|a x ydot|, a . ydot)` in
/// `[0, pi]`, so `sign(theta)` is taken as `+1` (including `theta = 0`, where the term must act
/// most). `R ydot = unit(r) x ydot`, `r = a x ydot`: `ydot` turned by `pi/2` in the P-plane,
/// away from the obstacle. The two Gaussians are evaluated as one exponential.
///
/// **Degenerate heading** (`|r| <= 1e-12 |a| |ydot|`: `ydot` parallel to `o - y`, `theta` at `0`
/// or `pi`, or the system on the centre): `r` is undefined, so the turn goes towards the part
/// orthogonal to `ydot` of a fallback direction: the heading-guidance direction if one is set
/// ([`DeadZoneFree::set_guidance_direction`]; in an [`super::ObstacleCoupling`] the desired
/// heading of its guidance term), else local `+z` ("go over"), and local `+y` if that is parallel to `ydot`
/// too. Zero when `|ydot| < 1e-12`.
///
/// ```
/// use nalgebra::Vector3;
/// use swerve::action::coupling::{CouplingTerm, DeadZoneFree};
///
/// // An obstacle straight ahead of a system moving along +x: the system is on the obstacle's
/// // line, where eq. (8)'s steering angle vanishes; this term still turns it away.
/// let term = DeadZoneFree::new(Vector3::new(0.3, 0.0, 0.0), 50.0, 0.5, 5.0)?;
/// let (y, ydot) = (Vector3::zeros(), Vector3::new(0.2, 0.0, 0.0));
/// let push = term.acceleration(&y, &ydot);
/// assert!(push.norm() > 0.0);
/// // Across the heading: it steers, it does not brake.
/// assert!(push.dot(&ydot).abs() < 1e-9 * push.norm() * ydot.norm());
/// # Ok::<(), swerve::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadZoneFree {
    obstacle: Vector3<f64>,
    alpha: f64,
    psi: f64,
    kappa: f64,
    inv_psi_sq: f64,
    guidance_direction: Option<Vector3<f64>>,
}

impl DeadZoneFree {
    /// The term for the obstacle centred at `obstacle`, with gain `alpha >= 0`, angular width
    /// `psi > 0` (rad) and distance decay `kappa >= 0` (1/m^2); errors on other values.
    pub fn new(obstacle: Vector3<f64>, alpha: f64, psi: f64, kappa: f64) -> Result<Self> {
        let mut term = Self {
            obstacle: Vector3::zeros(),
            alpha: 0.0,
            psi: 1.0,
            kappa: 0.0,
            inv_psi_sq: 1.0,
            guidance_direction: None,
        };
        term.set_obstacle(obstacle)?;
        term.set_parameters(alpha, psi, kappa)?;
        Ok(term)
    }

    /// Moves the obstacle (between control ticks, say).
    pub fn set_obstacle(&mut self, obstacle: Vector3<f64>) -> Result<()> {
        check_vector("dead-zone-free obstacle", &obstacle)?;
        self.obstacle = obstacle;
        Ok(())
    }

    /// Replaces `alpha`, `psi`, `kappa` (as predicted by the regressor, say).
    pub fn set_parameters(&mut self, alpha: f64, psi: f64, kappa: f64) -> Result<()> {
        check_parameter("dead-zone-free alpha", alpha, false)?;
        check_parameter("dead-zone-free psi", psi, true)?;
        check_parameter("dead-zone-free kappa", kappa, false)?;
        let inv_psi_sq = 1.0 / (psi * psi);
        check_parameter("dead-zone-free 1/psi^2", inv_psi_sq, true)?;
        self.alpha = alpha;
        self.psi = psi;
        self.kappa = kappa;
        self.inv_psi_sq = inv_psi_sq;
        Ok(())
    }

    /// Sets (or clears) the direction that breaks the tie of a degenerate heading; it is
    /// normalised. Errors on a non-finite or zero vector.
    pub fn set_guidance_direction(&mut self, direction: Option<Vector3<f64>>) -> Result<()> {
        self.guidance_direction = direction
            .map(|d| check_direction("dead-zone-free guidance direction", &d))
            .transpose()?;
        Ok(())
    }

    /// The obstacle's centre.
    pub fn obstacle(&self) -> &Vector3<f64> {
        &self.obstacle
    }

    /// The gain `alpha`.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The angular width `psi`.
    pub fn psi(&self) -> f64 {
        self.psi
    }

    /// The distance decay `kappa`.
    pub fn kappa(&self) -> f64 {
        self.kappa
    }

    /// The tie-breaking direction, if set (unit length).
    pub fn guidance_direction(&self) -> Option<&Vector3<f64>> {
        self.guidance_direction.as_ref()
    }
}

impl DeadZoneFree {
    /// Eq (8) with `preferred` as the tie-breaking direction of a degenerate heading.
    #[inline(always)]
    pub(super) fn acceleration_towards(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        preferred: Option<&Vector3<f64>>,
    ) -> Vector3<f64> {
        let speed_sq = ydot.norm_squared();
        if speed_sq < MIN_SPEED * MIN_SPEED {
            return Vector3::zeros();
        }
        let a = self.obstacle - y;
        let d_sq = a.norm_squared();
        let (theta, r, r_norm) = angle_between(&a, ydot);
        let turn = if r_norm * r_norm > PARALLEL_TOLERANCE * PARALLEL_TOLERANCE * d_sq * speed_sq {
            rotate_quarter_turn(&r, r_norm, ydot)
        } else {
            fallback_turn(ydot, preferred)
        };
        flush_tiny(
            turn * (self.alpha * (-(theta * theta * self.inv_psi_sq + self.kappa * d_sq)).exp()),
        )
    }
}

impl CouplingTerm for DeadZoneFree {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.acceleration_towards(y, ydot, self.guidance_direction.as_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn term(obstacle: Vector3<f64>) -> DeadZoneFree {
        DeadZoneFree::new(obstacle, 50.0, 0.5, 4.0).unwrap()
    }

    #[test]
    fn matches_eq_8_and_turns_away() {
        let o = Vector3::new(0.4, 0.1, 0.0);
        let (y, v) = (Vector3::new(0.1, 0.0, 0.0), Vector3::new(2.0, 0.0, 0.0));
        let c = term(o).acceleration(&y, &v);
        let a = o - y;
        let theta = a.y.atan2(a.x);
        let expected = 50.0 * 2.0 * (-theta * theta / 0.25 - 4.0 * a.norm_squared()).exp();
        assert!((c.norm() - expected).abs() < 1e-12 * expected);
        assert!(c.y < 0.0 && c.x.abs() < 1e-12 * c.norm() && c.z == 0.0);
    }

    #[test]
    fn reacts_most_straight_at_the_obstacle() {
        let t = term(Vector3::new(0.5, 0.0, 0.0));
        let v = Vector3::new(1.0, 0.0, 0.0);
        let ahead = t.acceleration(&Vector3::zeros(), &v);
        // Degenerate: no guidance direction, so "go over" (+z), with the full gain.
        let expected = 50.0 * (-4.0f64 * 0.25).exp();
        assert!((ahead - Vector3::new(0.0, 0.0, expected)).norm() < 1e-12);
        let aside = t.acceleration(&Vector3::new(0.0, 0.2, 0.0), &v);
        assert!(aside.norm() < ahead.norm());
    }

    #[test]
    fn degenerate_heading_follows_the_guidance_direction() {
        let mut t = term(Vector3::new(0.5, 0.0, 0.0));
        t.set_guidance_direction(Some(Vector3::new(1.0, -3.0, 0.0)))
            .unwrap();
        let c = t.acceleration(&Vector3::zeros(), &Vector3::new(1.0, 0.0, 0.0));
        assert!(c.y < 0.0 && c.z.abs() < 1e-15 && c.x.abs() < 1e-15, "{c:?}");
        // Moving away from it (theta = pi) is degenerate too; still deterministic and tiny.
        let behind = t.acceleration(&Vector3::new(1.0, 0.0, 0.0), &Vector3::new(1.0, 0.0, 0.0));
        assert!(behind.y < 0.0 && behind.norm() < 1e-10);
    }

    #[test]
    fn zero_at_rest_and_validates() {
        let t = term(Vector3::x());
        assert_eq!(
            t.acceleration(&Vector3::zeros(), &Vector3::zeros()),
            Vector3::zeros()
        );
        assert!(DeadZoneFree::new(Vector3::x(), 1.0, 0.0, 1.0).is_err());
        assert!(DeadZoneFree::new(Vector3::x(), 1.0, 1e-200, 1.0).is_err());
        assert!(DeadZoneFree::new(Vector3::x(), f64::NAN, 1.0, 1.0).is_err());
        assert!(DeadZoneFree::new(Vector3::x(), 1.0, 1.0, -1.0).is_err());
        let mut t = t;
        assert!(t.set_guidance_direction(Some(Vector3::zeros())).is_err());
        assert!(t.set_obstacle(Vector3::new(0.0, f64::NAN, 0.0)).is_err());
        assert_eq!(t.obstacle(), &Vector3::x());
    }
}
