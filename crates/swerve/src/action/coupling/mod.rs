//! Coupling terms (eq 1's `C`): accelerations added to the transformation system.
//!
//! Every term is evaluated on the state of the frame the DMP runs in (the local frame of
//! Sec. II-A): the position `y` and the physical velocity `ydot = z / tau`. Every term of this
//! module returns a vector orthogonal to `ydot` (the condition of the Lyapunov argument of
//! Sec. III-D) and zero when `|ydot| < 1e-12` (and when it is below [`MIN_FORCE`], too small
//! to carry a direction).
//!
//! All the terms steer with "`R ydot`, the rotation of `ydot` by `pi/2` about an axis `r`
//! orthogonal to it", computed as `unit(r) x ydot` (same length as `ydot`, orthogonal to it,
//! and orthogonal to `r`).
//!
//! - [`Hoffmann`] (eqs 6-7): the baseline, with its dead zone.
//! - [`DeadZoneFree`] (eq 8): obstacle avoidance that reacts most for a heading straight at
//!   the obstacle.
//! - [`HeadingGuidance`] (eq 9): a temporary pull towards a desired heading.
//! - [`ObstacleCoupling`] and [`Composition`] (Sec. III-C): `sum_i C_OA^i + C_HG^i`.
//! - [`ClearanceBarrier`] (beyond the paper): no acceleration of its own, a correction of
//!   the whole acceleration that keeps a clearance ([`CouplingTerm::correction`]).
//! - [`GoalPlane`] (beyond the paper): a correction that keeps a modulated motion from
//!   running past its goal.
//! - [`GoalRelease`] (beyond the paper): the obstacle terms of a [`Composition`] released
//!   near the goal, where no obstacle needs them.
//! - [`PathHold`] (beyond the paper): the motion held to its pre-planned path away from the
//!   obstacles (it follows the motion's time: [`CouplingTerm::acceleration_at`]).
//! - [`Reach`] (beyond the paper): an obstacle's terms confined to its neighbourhood, so that
//!   away from it the motion is the primitive's.
//! - [`NoCoupling`]: the unperturbed DMP.
//!
//! References (`&T`), slices (`[T]`) and `Vec<T>` of terms are terms too (their sum).

mod barrier;
mod composition;
mod dead_zone_free;
mod goal_plane;
mod heading_guidance;
mod hoffmann;
mod hold;
mod reach;
mod release;

pub use barrier::{ClearanceBarrier, Floor, Guard};
pub use composition::{Composition, ObstacleCoupling};
pub use dead_zone_free::DeadZoneFree;
pub use goal_plane::GoalPlane;
pub use heading_guidance::{HeadingGuidance, Plane, Window};
pub use hoffmann::Hoffmann;
pub use hold::PathHold;
pub use reach::Reach;
pub use release::GoalRelease;

use nalgebra::Vector3;

use crate::error::{Error, Result, ensure_finite};

/// An acceleration added to eq (1), a function of the position and the physical velocity in
/// the frame the DMP runs in.
pub trait CouplingTerm {
    /// The coupling acceleration `C(y, ydot)`.
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64>;

    /// The coupling acceleration at integration step `n` of the motion: the integrator calls
    /// this. Terms that follow the motion's time ([`PathHold`]) use `n`; for the others it is
    /// [`CouplingTerm::acceleration`].
    #[inline]
    fn acceleration_at(&self, _n: usize, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.acceleration(y, ydot)
    }

    /// A correction of the whole acceleration `yddot` (eq 1 with every term, physical units:
    /// `ydot` and `yddot` are the velocity and acceleration in m/s and m/s^2), for terms that
    /// constrain the motion rather than add to it ([`ClearanceBarrier`]); zero for the others.
    #[inline]
    fn correction(
        &self,
        _y: &Vector3<f64>,
        _ydot: &Vector3<f64>,
        _yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// The zero coupling term: the unperturbed DMP.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NoCoupling;

impl CouplingTerm for NoCoupling {
    fn acceleration(&self, _y: &Vector3<f64>, _ydot: &Vector3<f64>) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// The smoothstep `t^2 (3 - 2 t)` of `t` clamped to `[0, 1]`: 0, then rising with zero slope
/// at both ends, to 1 (the weights of [`GoalRelease`] and [`Reach`]).
#[inline]
pub(crate) fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl<T: CouplingTerm + ?Sized> CouplingTerm for &T {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        (**self).acceleration(y, ydot)
    }

    #[inline]
    fn acceleration_at(&self, n: usize, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        (**self).acceleration_at(n, y, ydot)
    }

    #[inline]
    fn correction(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        (**self).correction(y, ydot, yddot)
    }
}

impl<T: CouplingTerm> CouplingTerm for [T] {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.iter().fold(Vector3::zeros(), |sum, term| {
            sum + term.acceleration(y, ydot)
        })
    }

    #[inline]
    fn acceleration_at(&self, n: usize, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.iter().fold(Vector3::zeros(), |sum, term| {
            sum + term.acceleration_at(n, y, ydot)
        })
    }

    /// The terms' corrections one after another, each on the acceleration the previous left.
    #[inline]
    fn correction(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.iter().fold(Vector3::zeros(), |sum, term| {
            sum + term.correction(y, ydot, &(yddot + sum))
        })
    }
}

impl<T: CouplingTerm> CouplingTerm for Vec<T> {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.as_slice().acceleration(y, ydot)
    }

    #[inline]
    fn acceleration_at(&self, n: usize, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.as_slice().acceleration_at(n, y, ydot)
    }

    #[inline]
    fn correction(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.as_slice().correction(y, ydot, yddot)
    }
}

/// Speeds below this (m/s) give a zero coupling term.
pub const MIN_SPEED: f64 = 1e-12;

/// Two vectors `a`, `b` count as parallel when `|a x b| <= PARALLEL_TOLERANCE |a| |b|`: the
/// rotation axis of the steering is then undefined.
pub const PARALLEL_TOLERANCE: f64 = 1e-12;

/// The angle between `a` and `b` in `[0, pi]` as `atan2(|a x b|, a . b)` (exact near `0` and
/// `pi`, unlike `acos`), with the cross product `a x b` and its norm.
#[inline]
fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> (f64, Vector3<f64>, f64) {
    let cross = a.cross(b);
    let norm = cross.norm();
    (atan2_upper(norm, a.dot(b)), cross, norm)
}

/// `atan2(s, c)` for `s >= 0`, in `[0, pi]`, from `atan` of a ratio in `[0, 1]`: the same
/// value to a few units in the last place, at about two thirds of the cost of the general
/// `atan2` (which also handles the lower half-plane and infinities). `(0, 0)` gives 0.
#[inline]
fn atan2_upper(s: f64, c: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let abs_c = c.abs();
    if s <= abs_c {
        if abs_c == 0.0 {
            return 0.0;
        }
        let base = (s / abs_c).atan();
        if c > 0.0 { base } else { PI - base }
    } else {
        let base = (abs_c / s).atan();
        if c >= 0.0 {
            FRAC_PI_2 - base
        } else {
            FRAC_PI_2 + base
        }
    }
}

/// `R ydot` for `R` the rotation by `pi/2` about `axis` (orthogonal to `ydot`, of norm
/// `axis_norm > 0`): `unit(axis) x ydot`.
#[inline]
fn rotate_quarter_turn(axis: &Vector3<f64>, axis_norm: f64, ydot: &Vector3<f64>) -> Vector3<f64> {
    axis.cross(ydot) * axis_norm.recip()
}

/// The deterministic turn used when the rotation axis is undefined: `ydot` rotated by `pi/2`
/// towards the first of `preferred`, local `+z`, local `+y` that is not parallel to `ydot`
/// (local `+z` and `+y` are never both parallel to it). The result, `(ydot x c) x ydot /
/// |ydot x c|`, has the length of `ydot`, points along the part of `c` orthogonal to `ydot`
/// and, being a cross product with `ydot`, is orthogonal to it to rounding.
#[inline]
fn fallback_turn(ydot: &Vector3<f64>, preferred: Option<&Vector3<f64>>) -> Vector3<f64> {
    let speed = ydot.norm();
    let candidates = [preferred.copied(), Some(Vector3::z()), Some(Vector3::y())];
    for c in candidates.into_iter().flatten() {
        let axis = ydot.cross(&c);
        let axis_norm = axis.norm();
        if axis_norm > PARALLEL_TOLERANCE * speed * c.norm() {
            return rotate_quarter_turn(&axis, axis_norm, ydot);
        }
    }
    Vector3::zeros()
}

/// Forces whose largest component is below this (m/s^2) are returned as zero: a vector this
/// close to the subnormal range keeps too few significant bits to stay orthogonal to `ydot`.
pub const MIN_FORCE: f64 = 1e-290;

/// `c`, or zero if it is below [`MIN_FORCE`].
#[inline]
fn flush_tiny(c: Vector3<f64>) -> Vector3<f64> {
    if c.amax() < MIN_FORCE {
        Vector3::zeros()
    } else {
        c
    }
}

/// Checks an obstacle position or a direction: three finite components.
fn check_vector(what: &str, v: &Vector3<f64>) -> Result<()> {
    ensure_finite(what, v.as_slice())
}

/// Checks a parameter: finite and `>= 0` (or `> 0` when `positive`).
fn check_parameter(what: &str, value: f64, positive: bool) -> Result<()> {
    let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(())
    } else {
        let domain = if positive { "> 0" } else { ">= 0" };
        Err(Error::invalid(
            what,
            format!("must be finite and {domain}, got {value}"),
        ))
    }
}

/// Checks a direction: finite and not zero; returns it normalised.
fn check_direction(what: &str, v: &Vector3<f64>) -> Result<Vector3<f64>> {
    check_vector(what, v)?;
    let norm = v.norm();
    if norm > 0.0 {
        Ok(v / norm)
    } else {
        Err(Error::invalid(what, "must not be the zero vector"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_turn_keeps_the_length_and_is_orthogonal() {
        let v = Vector3::new(0.3, -1.2, 0.7);
        let axis = v.cross(&Vector3::new(1.0, 1.0, 0.0));
        let turned = rotate_quarter_turn(&axis, axis.norm(), &v);
        assert!((turned.norm() - v.norm()).abs() < 1e-14);
        assert!(turned.dot(&v).abs() < 1e-14);
        assert!(turned.dot(&axis).abs() < 1e-14);
    }

    #[test]
    fn fallback_prefers_the_given_direction_then_up_then_y() {
        let v = Vector3::new(2.0, 0.0, 0.0);
        let side = Vector3::new(0.0, -1.0, 0.0);
        assert!((fallback_turn(&v, Some(&side)) - Vector3::new(0.0, -2.0, 0.0)).norm() < 1e-15);
        assert!((fallback_turn(&v, None) - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-15);
        // Preferred direction parallel to ydot: fall through to +z.
        assert!((fallback_turn(&v, Some(&-v)) - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-15);
        // Moving vertically: +z is parallel, so +y.
        let up = Vector3::new(0.0, 0.0, -0.5);
        assert!((fallback_turn(&up, None) - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn atan2_upper_matches_the_standard_atan2() {
        let mut worst: f64 = 0.0;
        for i in 0..=4000 {
            let phi = std::f64::consts::PI * i as f64 / 4000.0;
            for r in [1e-8, 0.3, 1.0, 7e5] {
                let (s, c) = (r * phi.sin().abs(), r * phi.cos());
                let exact = s.atan2(c);
                let error = (atan2_upper(s, c) - exact).abs() / exact.max(f64::MIN_POSITIVE);
                worst = worst.max(error);
            }
        }
        assert!(
            worst <= 4.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(atan2_upper(0.0, 0.0), 0.0);
        assert_eq!(atan2_upper(0.0, -2.0), std::f64::consts::PI);
        assert_eq!(atan2_upper(3.0, 0.0), std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn angle_is_accurate_near_zero() {
        let a = Vector3::new(1.0, 0.0, 0.0);
        let b = Vector3::new(1.0, 1e-10, 0.0);
        let (theta, _, _) = angle_between(&a, &b);
        assert!((theta - 1e-10).abs() < 1e-24);
        let (pi, _, _) = angle_between(&a, &-b);
        assert!((pi - (std::f64::consts::PI - 1e-10)).abs() < 1e-15);
    }

    #[test]
    fn slices_and_vectors_sum_their_terms() {
        struct Constant(Vector3<f64>);
        impl CouplingTerm for Constant {
            fn acceleration(&self, _: &Vector3<f64>, _: &Vector3<f64>) -> Vector3<f64> {
                self.0
            }
        }
        let terms = vec![Constant(Vector3::x()), Constant(Vector3::y() * 2.0)];
        let (y, v) = (Vector3::zeros(), Vector3::z());
        assert_eq!(terms.acceleration(&y, &v), Vector3::new(1.0, 2.0, 0.0));
        assert_eq!(terms[..1].acceleration(&y, &v), Vector3::x());
        assert_eq!(NoCoupling.acceleration(&y, &v), Vector3::zeros());
    }
}
