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
//! The shared arithmetic (the angle `atan2(|a x b|, a . b)`, the quarter turn, the fallback
//! turn of a degenerate heading, the flush of tiny forces) is written over
//! [`crate::lane::Lane`] with branches as per-lane selections, and eq (8) as a whole is
//! [`DeadZoneFreeLanes`]: the runtime evaluates it with `f64` lanes, the offline parameter
//! sweep with vectors of lanes, and both get the same bits. The angle uses the crate's own
//! [`crate::lane::atan`] and eq (8) the crate's own [`crate::lane::exp`] (within 1 ulp of the
//! standard library's, which cannot be evaluated in lanes).
//!
//! - [`Hoffmann`] (eqs 6-7): the baseline, with its dead zone.
//! - [`DeadZoneFree`] (eq 8): obstacle avoidance that reacts most for a heading straight at
//!   the obstacle.
//! - [`HeadingGuidance`] (eq 9): a temporary pull towards a desired heading.
//! - [`ObstacleCoupling`] and [`Composition`] (Sec. III-C): `sum_i C_OA^i + C_HG^i`.
//! - [`NoCoupling`]: the unperturbed DMP.
//!
//! References (`&T`), slices (`[T]`) and `Vec<T>` of terms are terms too (their sum).

mod composition;
mod dead_zone_free;
mod heading_guidance;
mod hoffmann;

pub use composition::{Composition, ObstacleCoupling};
pub use dead_zone_free::{DeadZoneFree, DeadZoneFreeLanes};
pub use heading_guidance::HeadingGuidance;
pub use hoffmann::Hoffmann;

use nalgebra::Vector3;

use crate::error::{Error, Result, ensure_finite};
use crate::lane::{self, Lane, Mask, Vec3};

/// An acceleration added to eq (1), a function of the position and the physical velocity in
/// the frame the DMP runs in.
pub trait CouplingTerm {
    /// The coupling acceleration `C(y, ydot)`.
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64>;
}

/// The zero coupling term: the unperturbed DMP.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NoCoupling;

impl CouplingTerm for NoCoupling {
    fn acceleration(&self, _y: &Vector3<f64>, _ydot: &Vector3<f64>) -> Vector3<f64> {
        Vector3::zeros()
    }
}

impl<T: CouplingTerm + ?Sized> CouplingTerm for &T {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        (**self).acceleration(y, ydot)
    }
}

impl<T: CouplingTerm> CouplingTerm for [T] {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.iter().fold(Vector3::zeros(), |sum, term| {
            sum + term.acceleration(y, ydot)
        })
    }
}

impl<T: CouplingTerm> CouplingTerm for Vec<T> {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.as_slice().acceleration(y, ydot)
    }
}

/// Speeds below this (m/s) give a zero coupling term.
pub const MIN_SPEED: f64 = 1e-12;

/// Two vectors `a`, `b` count as parallel when `|a x b| <= PARALLEL_TOLERANCE |a| |b|`: the
/// rotation axis of the steering is then undefined.
pub const PARALLEL_TOLERANCE: f64 = 1e-12;

/// The angle between `a` and `b` in `[0, pi]` as `atan2(|a x b|, a . b)` (exact near `0` and
/// `pi`, unlike `acos`), with the cross product `a x b` and its norm.
#[inline(always)]
fn angle_between<L: Lane>(a: &Vec3<L>, b: &Vec3<L>) -> (L, Vec3<L>, L) {
    let cross = a.cross(b);
    let norm = cross.norm();
    (atan2_upper(norm, a.dot(b)), cross, norm)
}

/// `atan2(s, c)` for `s >= 0`, in `[0, pi]`, from [`lane::atan`] of a ratio in `[0, 1]`: the
/// same value to a few units in the last place, at about two thirds of the cost of the
/// general `atan2` (which also handles the lower half-plane and infinities). `(0, 0)` gives
/// 0. Branch-free (the octant is selected per lane).
#[inline(always)]
fn atan2_upper<L: Lane>(s: L, c: L) -> L {
    use std::f64::consts::{FRAC_PI_2, PI};
    let abs_c = c.abs();
    let steep = !s.less_eq(abs_c);
    let base = lane::atan(L::select(steep, abs_c, s) / L::select(steep, s, abs_c));
    // |c| >= s: base from the c axis (0 for (0, 0)); s > |c|: from the s axis
    let flat = L::select(
        c.greater(L::splat(0.0)),
        base,
        L::select(
            abs_c.equal(L::splat(0.0)),
            L::splat(0.0),
            L::splat(PI) - base,
        ),
    );
    let steep_angle = L::select(
        c.greater_eq(L::splat(0.0)),
        L::splat(FRAC_PI_2) - base,
        L::splat(FRAC_PI_2) + base,
    );
    L::select(steep, steep_angle, flat)
}

/// `R ydot` for `R` the rotation by `pi/2` about `axis` (orthogonal to `ydot`, of norm
/// `axis_norm > 0`): `unit(axis) x ydot`, computed as `(axis x ydot) (1 / axis_norm)`.
#[inline(always)]
fn rotate_quarter_turn<L: Lane>(axis: &Vec3<L>, axis_norm: L, ydot: &Vec3<L>) -> Vec3<L> {
    axis.cross(ydot).scale(L::splat(1.0) / axis_norm)
}

/// The deterministic turn used when the rotation axis is undefined: `ydot` rotated by `pi/2`
/// towards the first of `preferred` (where `has_preferred`), local `+z`, local `+y` that is
/// not parallel to `ydot` (local `+z` and `+y` are never both parallel to it). The result,
/// `(ydot x c) x ydot / |ydot x c|`, has the length of `ydot`, points along the part of `c`
/// orthogonal to `ydot` and, being a cross product with `ydot`, is orthogonal to it to
/// rounding. Each candidate's turn is computed for every lane and the first valid one kept.
#[inline(always)]
fn fallback_turn<L: Lane>(ydot: &Vec3<L>, preferred: &Vec3<L>, has_preferred: L::Mask) -> Vec3<L> {
    let speed = ydot.norm();
    let (up_valid, up) = turn_towards(ydot, speed, &Vec3::splat(&Vector3::z()));
    let mut turn = up;
    if !up_valid.all() {
        let (side_valid, side) = turn_towards(ydot, speed, &Vec3::splat(&Vector3::y()));
        turn = Vec3::select(
            up_valid,
            &turn,
            &Vec3::select(side_valid, &side, &Vec3::zeros()),
        );
    }
    if has_preferred.any() {
        let (valid, towards) = turn_towards(ydot, speed, preferred);
        turn = Vec3::select(has_preferred & valid, &towards, &turn);
    }
    turn
}

/// The turn of `ydot` (of norm `speed`) towards `c` for [`fallback_turn`], and where it is
/// defined (`|ydot x c| > PARALLEL_TOLERANCE |ydot| |c|`).
#[inline(always)]
fn turn_towards<L: Lane>(ydot: &Vec3<L>, speed: L, c: &Vec3<L>) -> (L::Mask, Vec3<L>) {
    let axis = ydot.cross(c);
    let axis_norm = axis.norm();
    let valid = axis_norm.greater(L::splat(PARALLEL_TOLERANCE) * speed * c.norm());
    (valid, rotate_quarter_turn(&axis, axis_norm, ydot))
}

/// Forces whose largest component is below this (m/s^2) are returned as zero: a vector this
/// close to the subnormal range keeps too few significant bits to stay orthogonal to `ydot`.
pub const MIN_FORCE: f64 = 1e-290;

/// Whether every component of `c` is below [`MIN_FORCE`] in magnitude (then flushed to zero).
#[inline(always)]
fn is_tiny<L: Lane>(c: &Vec3<L>) -> L::Mask {
    let below = |v: L| v.abs().less(L::splat(MIN_FORCE));
    below(c.x) & below(c.y) & below(c.z)
}

/// `c`, or zero if it is below [`MIN_FORCE`].
#[inline(always)]
fn flush_tiny<L: Lane>(c: Vec3<L>) -> Vec3<L> {
    Vec3::select(is_tiny(&c), &Vec3::zeros(), &c)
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
        let v = Vec3::new(0.3, -1.2, 0.7);
        let axis = v.cross(&Vec3::new(1.0, 1.0, 0.0));
        let turned = rotate_quarter_turn(&axis, axis.norm(), &v);
        assert!((turned.norm() - v.norm()).abs() < 1e-14);
        assert!(turned.dot(&v).abs() < 1e-14);
        assert!(turned.dot(&axis).abs() < 1e-14);
    }

    #[test]
    fn fallback_prefers_the_given_direction_then_up_then_y() {
        let turn = |v: Vector3<f64>, preferred: Option<Vector3<f64>>| -> Vector3<f64> {
            let p = Vec3::from(preferred.unwrap_or_else(Vector3::zeros));
            fallback_turn(&Vec3::from(v), &p, preferred.is_some()).into()
        };
        let v = Vector3::new(2.0, 0.0, 0.0);
        let side = Vector3::new(0.0, -1.0, 0.0);
        assert!((turn(v, Some(side)) - Vector3::new(0.0, -2.0, 0.0)).norm() < 1e-15);
        assert!((turn(v, None) - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-15);
        // Preferred direction parallel to ydot: fall through to +z.
        assert!((turn(v, Some(-v)) - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-15);
        // Moving vertically: +z is parallel, so +y.
        let up = Vector3::new(0.0, 0.0, -0.5);
        assert!((turn(up, None) - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn atan2_upper_matches_the_standard_atan2() {
        let mut worst: f64 = 0.0;
        for i in 0..=4000 {
            let phi = std::f64::consts::PI * i as f64 / 4000.0;
            for r in [1e-8, 0.3, 1.0, 7e5] {
                let (s, c) = (r * phi.sin().abs(), r * phi.cos());
                let exact = s.atan2(c);
                let error = (atan2_upper::<f64>(s, c) - exact).abs() / exact.max(f64::MIN_POSITIVE);
                worst = worst.max(error);
            }
        }
        assert!(
            worst <= 4.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(atan2_upper(0.0f64, 0.0), 0.0);
        assert_eq!(atan2_upper(0.0f64, -2.0), std::f64::consts::PI);
        assert_eq!(atan2_upper(3.0f64, 0.0), std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn angle_is_accurate_near_zero() {
        let a = Vec3::new(1.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 1e-10, 0.0);
        let (theta, _, _) = angle_between(&a, &b);
        assert!((theta - 1e-10).abs() < 1e-24);
        let (pi, _, _) = angle_between(&a, &(Vec3::zeros() - b));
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
