//! The clearance barrier: beyond the paper, a guarantee under the learned terms.
//!
//! Eq. (8)'s parameters are predicted by a regressor trained on straight, centred passes
//! (Sec. IV-C); on a curved demonstration, a fast one, or next to a neighbour, the predicted
//! term can fall short of `Delta`, and nothing in the paper's composition (Sec. III-C) stops
//! the system from then entering the obstacle. This term does not add to the acceleration
//! like the others: it is the last word on the whole of it (eq. 1 with every other term,
//! [`super::CouplingTerm::correction`]), a second-order control barrier function on the
//! clearance of each guarded obstacle (Ames et al., "Control barrier functions: theory and
//! applications", ECC 2019; the exponential form for relative degree two of Nguyen and
//! Sreenath, ACC 2016).
//!
//! With `d(y)` the signed distance from `y` to a guarded unified ellipsoid, `n` its outward
//! normal at the closest point, `v_o` the obstacle's velocity and `l` the barrier's level,
//! `h = d - l` must stay non-negative. The constraint
//!
//! `n . yddot >= -2 omega n . (ydot - v_o) - omega^2 h`
//!
//! makes `h'' + 2 omega h' + omega^2 h >= 0` (a critically damped bound: `h` stays positive if
//! it starts so and `h' + omega h >= 0`) for a convex obstacle, whose distance's curvature
//! term `ydot^T (d^2 d / dy^2) ydot >= 0` is left out (it only makes the bound tighter). When
//! the acceleration violates it, the smallest change that meets it, `n` times the shortfall,
//! is added, with the acceleration across `n` that keeps the speed while the system
//! approaches, and a little more ([`SLIDE`], [`MAX_TURN`] at most): the barrier turns the
//! motion round the level set instead of braking it to a stall. Nothing changes while the learned terms keep the clearance (the
//! barrier is invisible then). Obstacles are taken one after another, each on the
//! acceleration the previous ones left.
//!
//! `omega` sets where a head-on approach starts braking: at `h = 2 v / omega` for approach
//! speed `v` (see [`ClearanceBarrier::rate_for`]). Cost: a gate per obstacle (outside an
//! ellipsoid that contains every point within `m` of the obstacle, the barrier cannot act),
//! the exact distance only within it. Never allocates after
//! construction.

use nalgebra::Vector3;

use super::CouplingTerm;
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::{Ellipsoid, may_lie_within};

/// One guarded obstacle: a unified ellipsoid (in the frame the DMP runs in), its velocity and
/// the clearance level the barrier keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    /// The obstacle.
    pub ellipsoid: Ellipsoid,
    /// Its velocity (m/s; zero for a still obstacle).
    pub velocity: Vector3<f64>,
    /// The signed distance (m) the system is kept at, at least.
    pub level: f64,
}

/// A guarded half-space, e.g. above a table: `h = normal . y + offset` (the level included in
/// the offset) is kept non-negative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// Unit normal, into the free side.
    pub normal: Vector3<f64>,
    /// Offset: `normal . y + offset = 0` is the lowest the system may go.
    pub offset: f64,
}

/// The clearance barrier over a set of guarded obstacles, in storage preallocated for a fixed
/// number of them, and an optional floor (see the module docs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ClearanceBarrier {
    guards: Vec<Guard>,
    floor: Option<Floor>,
    rate: f64,
}

impl ClearanceBarrier {
    /// A barrier with room for `capacity` obstacles and the rate `omega` (1/s, positive);
    /// empty until [`ClearanceBarrier::replace`].
    pub fn with_capacity(capacity: usize, rate: f64) -> Result<Self> {
        check_rate(rate)?;
        Ok(Self {
            guards: Vec::with_capacity(capacity),
            floor: None,
            rate,
        })
    }

    /// The rate `omega` at which a head-on approach at `speed` (m/s) starts braking `reach`
    /// (m) above the level, `2 speed / reach`, capped at `0.5 / dt` so that the integrator's
    /// step `dt` resolves the braking.
    pub fn rate_for(speed: f64, reach: f64, dt: f64) -> Result<f64> {
        ensure_finite("barrier speed", &[speed, reach, dt])?;
        if !(reach > 0.0 && dt > 0.0 && speed >= 0.0) {
            return Err(Error::invalid(
                "barrier reach",
                format!(
                    "speed must be non-negative and reach and dt positive, got {speed}, {reach}, {dt}"
                ),
            ));
        }
        Ok((2.0 * speed / reach).clamp(1.0, 0.5 / dt))
    }

    /// The rate `omega` (1/s).
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Sets the rate `omega` (1/s, positive).
    pub fn set_rate(&mut self, rate: f64) -> Result<()> {
        check_rate(rate)?;
        self.rate = rate;
        Ok(())
    }

    /// Guards the half-space of `floor` (none: no floor); errors for a non-finite or
    /// non-unit normal or a non-finite offset.
    pub fn set_floor(&mut self, floor: Option<Floor>) -> Result<()> {
        if let Some(f) = &floor {
            ensure_finite("barrier floor", f.normal.as_slice())?;
            ensure_finite("barrier floor offset", &[f.offset])?;
            if (f.normal.norm() - 1.0).abs() > 1e-9 {
                return Err(Error::invalid(
                    "barrier floor",
                    format!("the normal must be a unit vector, got {:?}", f.normal),
                ));
            }
        }
        self.floor = floor;
        Ok(())
    }

    /// The guarded floor, if any.
    pub fn floor(&self) -> Option<&Floor> {
        self.floor.as_ref()
    }

    /// How many obstacles fit without allocating.
    pub fn capacity(&self) -> usize {
        self.guards.capacity()
    }

    /// The guarded obstacles.
    pub fn guards(&self) -> &[Guard] {
        &self.guards
    }

    /// Whether no obstacle is guarded.
    pub fn is_empty(&self) -> bool {
        self.guards.is_empty()
    }

    /// Guards `guards` instead of the current ones; errors, leaving the barrier empty, for a
    /// non-finite value, a negative level, or more obstacles than the capacity.
    pub fn replace(&mut self, guards: impl IntoIterator<Item = Guard>) -> Result<()> {
        self.guards.clear();
        for (i, g) in guards.into_iter().enumerate() {
            let valid = g.level.is_finite()
                && g.level >= 0.0
                && g.velocity.iter().all(|v| v.is_finite())
                && g.ellipsoid.center.iter().all(|v| v.is_finite());
            if !valid || self.guards.len() == self.guards.capacity() {
                self.guards.clear();
                return Err(Error::invalid(
                    format!("barrier guard {i}"),
                    match valid {
                        true => format!("exceeds the capacity of {}", self.guards.capacity()),
                        false => format!("needs finite values and a level >= 0, got {g:?}"),
                    },
                ));
            }
            self.guards.push(g);
        }
        Ok(())
    }

    /// Moves every guarded obstacle by its velocity for `dt` seconds (once per control tick,
    /// between perception updates).
    pub fn advance(&mut self, dt: f64) {
        for g in &mut self.guards {
            g.ellipsoid.center += g.velocity * dt;
        }
    }
}

impl CouplingTerm for ClearanceBarrier {
    /// Zero: the barrier only corrects ([`ClearanceBarrier::correction`]).
    #[inline]
    fn acceleration(&self, _y: &Vector3<f64>, _ydot: &Vector3<f64>) -> Vector3<f64> {
        Vector3::zeros()
    }

    #[inline]
    fn correction(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        let omega = self.rate;
        let mut total = Vector3::zeros();
        if let Some(f) = &self.floor {
            let h = f.normal.dot(y) + f.offset;
            let shortfall = constraint(omega, &f.normal, h, ydot, yddot);
            if shortfall > 0.0 {
                total += f.normal * shortfall + turn(&f.normal, ydot, yddot, shortfall);
            }
        }
        for g in &self.guards {
            let acceleration = yddot + total;
            let relative = ydot - g.velocity;
            // The barrier cannot act farther than the level plus what a head-on approach at
            // this speed and acceleration needs (h = (2 omega v + a) / omega^2).
            let reach =
                g.level + (2.0 * omega * relative.norm() + acceleration.norm()) / (omega * omega);
            let e = &g.ellipsoid;
            let q = e.to_local(y);
            if !may_lie_within(&q, &e.semi_axes, reach) {
                continue;
            }
            let mut root = f64::NAN;
            let (closest, distance) = e.closest_in_own_frame(&q, &mut root);
            // The outward normal at the closest point: the gradient of the inside-outside
            // function there (defined on and inside the surface, unlike y - closest).
            let gradient = closest.component_div(&e.semi_axes.component_mul(&e.semi_axes));
            let norm = gradient.norm();
            if norm.is_nan() || norm <= 0.0 {
                continue;
            }
            let n = e.rotation * (gradient / norm);
            let shortfall = constraint(omega, &n, distance - g.level, &relative, &acceleration);
            if shortfall > 0.0 {
                total += n * shortfall + turn(&n, &relative, &acceleration, shortfall);
            }
        }
        total
    }
}

/// By how much the acceleration's part along the normal `n` falls short of the barrier's
/// `-2 omega n . v - omega^2 h` for the value `h` and the relative velocity `v` (positive:
/// a correction is needed).
#[inline]
pub(super) fn constraint(
    omega: f64,
    n: &Vector3<f64>,
    h: f64,
    relative: &Vector3<f64>,
    acceleration: &Vector3<f64>,
) -> f64 {
    -2.0 * omega * n.dot(relative) - omega * omega * h - n.dot(acceleration)
}

/// The most the tangential part of a correction exceeds its normal part: the turn of a
/// head-on approach, where keeping the speed would ask for an unbounded one.
pub const MAX_TURN: f64 = 2.0;

/// The share of the normal part of a correction that is always also given across the
/// normal: a system pushed straight at the obstacle (from rest, or with the goal behind it)
/// slides round it instead of being held still against it.
pub const SLIDE: f64 = 0.5;

/// The tangential part of a correction whose normal part is `shortfall n`: the acceleration
/// across `n` that, while the system approaches (`n . v < 0`), makes the whole correction
/// orthogonal to the relative velocity `v`, so that the barrier turns the motion along the
/// surface instead of braking it (a braked system loses the learned terms, which scale with
/// the speed), plus [`SLIDE`] `shortfall`; at most [`MAX_TURN`] `shortfall`. Towards the
/// tangential part of the velocity, else (head-on or at rest) of the acceleration (where the
/// other terms steer), else over the obstacle (local `+z`, or `+y`).
#[inline]
fn turn(
    n: &Vector3<f64>,
    relative: &Vector3<f64>,
    acceleration: &Vector3<f64>,
    shortfall: f64,
) -> Vector3<f64> {
    let approach = (-n.dot(relative)).max(0.0);
    let across = |v: &Vector3<f64>| v - n * n.dot(v);
    let tangential = across(relative);
    let speed = tangential.norm();
    let ratio = match speed > 1e-3 * relative.norm() && speed > 0.0 {
        true => approach / speed + SLIDE,
        false => MAX_TURN,
    };
    let magnitude = ratio.min(MAX_TURN) * shortfall;
    if speed > 1e-3 * relative.norm() && speed > 0.0 {
        return tangential * (magnitude / speed);
    }
    let fallback = [*acceleration, Vector3::z(), Vector3::y()]
        .iter()
        .map(across)
        .find(|d| d.norm() > 1e-9)
        .unwrap_or_else(Vector3::zeros);
    let norm = fallback.norm();
    match norm > 0.0 {
        true => fallback * (magnitude / norm),
        false => Vector3::zeros(),
    }
}

fn check_rate(rate: f64) -> Result<()> {
    if rate.is_finite() && rate > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            "barrier rate",
            format!("must be finite and positive, got {rate}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn barrier(level: f64, velocity: Vector3<f64>) -> ClearanceBarrier {
        let mut b = ClearanceBarrier::with_capacity(2, 20.0).unwrap();
        let ellipsoid = Ellipsoid::sphere(Vector3::new(1.0, 0.0, 0.0), 0.2).unwrap();
        b.replace([Guard {
            ellipsoid,
            velocity,
            level,
        }])
        .unwrap();
        b
    }

    #[test]
    fn far_away_or_moving_away_it_does_nothing() {
        let b = barrier(0.05, Vector3::zeros());
        let a = Vector3::new(-3.0, 0.5, 0.0);
        // Far: outside the gate.
        let far = b.correction(&Vector3::new(-2.0, 0.0, 0.0), &Vector3::x(), &a);
        assert_eq!(far, Vector3::zeros());
        // Close but leaving.
        let y = Vector3::new(0.7, 0.0, 0.0);
        assert_eq!(b.correction(&y, &-Vector3::x(), &a), Vector3::zeros());
    }

    #[test]
    fn an_approach_is_turned_not_braked() {
        let b = barrier(0.05, Vector3::zeros());
        // 0.1 m from the surface (h = 0.05), at 1 m/s straight at it, no acceleration:
        // required n . a = -2 * 20 * (-1) * ... with n = -x: n . ydot = -1.
        let y = Vector3::new(0.7, 0.0, 0.0);
        let ydot = Vector3::new(1.0, 0.0, 0.0);
        let c = b.correction(&y, &ydot, &Vector3::new(0.0, 0.3, 0.0));
        let expected = 2.0 * 20.0 * 1.0 - 20.0 * 20.0 * 0.05; // 20 m/s^2 outwards
        // Head-on, the turn is the largest, towards where the acceleration steers (+y).
        let turned = Vector3::new(-expected, MAX_TURN * expected, 0.0);
        assert!((c - turned).norm() < 1e-9, "{c:?}");
        // Obliquely, it keeps the speed (the correction is orthogonal to the velocity) and
        // slides on: a little faster along the surface.
        let oblique = Vector3::new(1.0, 1.5, 0.0);
        let c = b.correction(&Vector3::new(0.7, -0.02, 0.0), &oblique, &Vector3::zeros());
        let normal_part = c.x.abs();
        assert!(
            c.norm() > 1.0 && c.dot(&oblique) > 0.0 && c.y > 0.0 && normal_part > 0.0,
            "{c:?}"
        );
        // From rest, pushed straight at the obstacle, it is sent round (over: +z).
        let c = b.correction(&y, &Vector3::zeros(), &Vector3::new(50.0, 0.0, 0.0));
        assert!(c.x < 0.0 && c.z > 0.0 && c.y.abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn an_obstacle_coming_at_a_still_system_pushes_it_away() {
        let b = barrier(0.05, Vector3::new(-1.0, 0.0, 0.0));
        let c = b.correction(
            &Vector3::new(0.7, 0.0, 0.0),
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert!(c.x < -1.0 && c.y.abs() < 1e-12, "{c:?}");
    }

    /// A point mass pushed at the sphere keeps the level (to the integration error) and slides
    /// round it, however hard it is pushed.
    #[test]
    fn a_pushed_point_keeps_the_level_and_slides_round() {
        let b = barrier(0.05, Vector3::zeros());
        let dt = 1e-3;
        let mut y = Vector3::new(0.0, 0.02, 0.0);
        let mut v = Vector3::new(1.0, 0.0, 0.0);
        let centre = Vector3::new(1.0, 0.0, 0.0);
        let mut closest = f64::INFINITY;
        for _ in 0..4000 {
            let pull = (Vector3::new(2.0, 0.0, 0.0) - y) * 25.0 - v * 10.0;
            let a = pull + b.correction(&y, &v, &pull);
            v += a * dt;
            y += v * dt;
            closest = closest.min((y - centre).norm() - 0.2);
        }
        assert!(closest > 0.05 - 2e-3, "closest {closest}");
        assert!(
            (y - Vector3::new(2.0, 0.0, 0.0)).norm() < 0.01,
            "ended at {y:?}"
        );
    }

    /// A point falling at a floor is caught at its level and keeps its horizontal speed.
    #[test]
    fn a_floor_holds_a_falling_point() {
        let mut b = ClearanceBarrier::with_capacity(0, 20.0).unwrap();
        b.set_floor(Some(Floor {
            normal: Vector3::z(),
            offset: 0.1,
        }))
        .unwrap();
        let (dt, g) = (1e-3, Vector3::new(0.0, 0.0, -9.81));
        let (mut y, mut v) = (Vector3::new(0.0, 0.0, 0.3), Vector3::new(0.5, 0.0, -1.0));
        let mut lowest = f64::INFINITY;
        for _ in 0..2000 {
            let a = g + b.correction(&y, &v, &g);
            v += a * dt;
            y += v * dt;
            lowest = lowest.min(y.z);
        }
        assert!(lowest > -0.1 - 2e-3, "lowest {lowest}");
        assert!(v.x > 0.5, "horizontal speed {}", v.x);
        assert!(
            b.set_floor(Some(Floor {
                normal: Vector3::new(0.0, 0.0, 2.0),
                offset: 0.0
            }))
            .is_err()
        );
    }

    #[test]
    fn bad_guards_and_rates_are_errors() {
        assert!(ClearanceBarrier::with_capacity(1, 0.0).is_err());
        assert!(ClearanceBarrier::rate_for(1.0, 0.0, 0.005).is_err());
        assert_eq!(ClearanceBarrier::rate_for(1.0, 0.05, 0.005).unwrap(), 40.0);
        assert_eq!(
            ClearanceBarrier::rate_for(10.0, 0.05, 0.005).unwrap(),
            100.0
        );
        let mut b = ClearanceBarrier::with_capacity(1, 10.0).unwrap();
        let ellipsoid = Ellipsoid::sphere(Vector3::zeros(), 0.1).unwrap();
        let guard = Guard {
            ellipsoid,
            velocity: Vector3::zeros(),
            level: 0.05,
        };
        assert!(b.replace([guard, guard]).is_err());
        assert!(b.is_empty());
        let nan = Guard {
            level: f64::NAN,
            ..guard
        };
        assert!(b.replace([nan]).is_err());
        b.replace([guard]).unwrap();
        b.advance(0.5);
        assert_eq!(b.guards()[0].ellipsoid.center, Vector3::zeros());
    }
}
