//! Beyond the paper: the goal not passed, a constraint on the end of a modulated motion.
//!
//! A motion that cut a bend round an obstacle reaches its goal ahead of its phase, while the
//! forcing term (indexed by the phase) still drives the primitive at the speed it had further
//! back: in LShape with two obstacles at `Delta` = 0.10 m it came in 0.3 s early at 0.1 m/s
//! and went 12 mm past the goal, where the primitive itself stops within 0.1 mm (`swerve
//! reproduce demonstrations`, 14 of its 1,075 scenes over 5 mm). Holding it back along the
//! path ([`super::PathHold`]) does not reach the goal: the hold fades out there so that the
//! attractor ends the motion.
//!
//! [`GoalPlane`] is, like [`super::ClearanceBarrier`], a correction of the whole acceleration
//! ([`super::CouplingTerm::correction`]), a second-order control barrier function on
//! `h = m - (y - g) . a`, `a` the unit direction the pre-planned path comes in from, `m` a
//! margin past the goal: `h'' + 2 omega h' + omega^2 h >= 0`, met by the least change along
//! `-a`. It brakes, and does not turn the motion round the plane as the clearance barrier
//! does round an obstacle: past the goal there is nowhere to go. It acts only within
//! `radius` of the goal (a demonstration may pass near its goal earlier and leave it again,
//! as LASA's Angle does at half its length) and never while the system heads back.
//! The planner uses it only on a plan that passes its goal by more than
//! [`crate::planner::GOAL_LIMIT`], rolled out again under the plane across that rollout's own
//! approach ([`GoalPlane::passing_approach`]): the plane acts only within its radius, so the motion
//! comes in the same way (across the pre-planned path's approach, a motion that an obstacle
//! near the goal had turned came in from elsewhere and still went 9.9 mm past). With it, at
//! most 4.4 mm over the 1,075 scenes. Never allocates.

use nalgebra::Vector3;

use super::barrier::constraint;
use super::{CouplingTerm, check_vector};
use crate::error::{Error, Result};

/// The plane across the approach to the goal that the motion does not pass by more than a
/// margin (see the module docs), in the frame the DMP runs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalPlane {
    goal: Vector3<f64>,
    /// Unit normal into the free side: minus the approach direction.
    normal: Vector3<f64>,
    margin: f64,
    radius: f64,
    rate: f64,
}

impl GoalPlane {
    /// The plane through `goal + margin approach` across `approach` (the direction the motion
    /// comes in from, any length), acting within `radius` of the goal at the rate `omega`
    /// (1/s; a head-on approach at speed `v` starts braking `2 v / omega` before the plane).
    ///
    /// Errors: a non-finite or zero `approach`, a non-finite `goal`, a negative or non-finite
    /// `margin` or `radius`, a rate that is not positive.
    pub fn new(
        goal: Vector3<f64>,
        approach: Vector3<f64>,
        margin: f64,
        radius: f64,
        rate: f64,
    ) -> Result<Self> {
        check_vector("goal plane goal", &goal)?;
        check_vector("goal plane approach", &approach)?;
        let Some(unit) = approach.try_normalize(1e-12) else {
            return Err(Error::invalid("goal plane approach", "must not be zero"));
        };
        let valid = margin.is_finite() && margin >= 0.0 && radius.is_finite() && radius >= 0.0;
        if !(valid && rate.is_finite() && rate > 0.0) {
            return Err(Error::invalid(
                "goal plane",
                format!("needs margin, radius >= 0 and rate > 0, got {margin}, {radius}, {rate}"),
            ));
        }
        Ok(Self {
            goal,
            normal: -unit,
            margin,
            radius,
            rate,
        })
    }

    /// The direction the motion comes in from (unit).
    pub fn approach(&self) -> Vector3<f64> {
        -self.normal
    }

    /// The goal.
    pub fn goal(&self) -> Vector3<f64> {
        self.goal
    }

    /// Whether `y` is within the plane's radius of the goal (where it acts).
    pub fn within(&self, y: &Vector3<f64>) -> bool {
        (y - self.goal).norm_squared() <= self.radius * self.radius
    }

    /// The same plane across another `approach`. Errors on a zero or non-finite one.
    pub fn across(&self, approach: Vector3<f64>) -> Result<Self> {
        Self::new(self.goal, approach, self.margin, self.radius, self.rate)
    }

    /// The direction `path` comes in from where it enters the plane's radius of `goal` (the
    /// goal in the path's frame: the test is the same in any frame) for the last time, if it
    /// then goes farther than `limit` past the goal along it; `None` if it does not, or never
    /// leaves the radius.
    pub fn passing_approach(
        &self,
        path: &[Vector3<f64>],
        goal: &Vector3<f64>,
        limit: f64,
    ) -> Option<Vector3<f64>> {
        let outside = path.iter().rposition(|p| (p - goal).norm() > self.radius)?;
        let approach = (goal - path[outside]).try_normalize(1e-12)?;
        path[outside + 1..]
            .iter()
            .any(|p| approach.dot(&(p - goal)) > limit)
            .then_some(approach)
    }
}

impl CouplingTerm for GoalPlane {
    /// None: the plane only constrains ([`CouplingTerm::correction`]).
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
        // Only a brake: nothing while the system heads back from the plane, or away.
        if !self.within(y) || self.normal.dot(ydot) >= 0.0 {
            return Vector3::zeros();
        }
        let h = self.margin + self.normal.dot(&(y - self.goal));
        let shortfall = constraint(self.rate, &self.normal, h, ydot, yddot);
        if shortfall > 0.0 {
            self.normal * shortfall
        } else {
            Vector3::zeros()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane() -> GoalPlane {
        GoalPlane::new(Vector3::x(), Vector3::x() * 3.0, 0.002, 0.05, 20.0).unwrap()
    }

    /// A system coasting at the goal plane at 0.1 m/s with no braking of its own is braked
    /// along the approach, by exactly what the barrier's bound asks; one heading back, slow
    /// enough or outside the radius is left alone.
    #[test]
    fn brakes_only_what_would_pass_the_plane() {
        let p = plane();
        let y = Vector3::new(0.999, 0.0, 0.0);
        let ydot = Vector3::new(0.1, 0.02, 0.0);
        let c = p.correction(&y, &ydot, &Vector3::zeros());
        // h = 3 mm, h' = -0.1: the bound is -2 * 20 * (-0.1) ... along -x.
        let expected = 2.0 * 20.0 * 0.1 - 400.0 * 0.003;
        assert!((c + Vector3::x() * expected).norm() < 1e-12, "{c}");
        assert_eq!(
            p.correction(&y, &-ydot, &Vector3::zeros()),
            Vector3::zeros()
        );
        let slow = Vector3::new(0.01, 0.0, 0.0);
        assert_eq!(p.correction(&y, &slow, &Vector3::zeros()), Vector3::zeros());
        let far = Vector3::new(0.9, 0.0, 0.0);
        assert_eq!(
            p.correction(&far, &ydot, &Vector3::zeros()),
            Vector3::zeros()
        );
    }

    /// A path coming in along `x` that ends 6 mm past the goal passes it beyond a 4 mm limit
    /// (its approach is `x`), one that ends 3 mm past does not, in a frame moved and turned
    /// alike; one that never leaves the radius has no approach.
    #[test]
    fn a_path_passing_its_goal_gives_its_approach() {
        let p = plane();
        let goal = Vector3::new(0.3, 0.2, 0.1);
        let turn = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let line = |past: f64| -> Vec<Vector3<f64>> {
            (0..=100)
                .map(|k| {
                    goal + turn * Vector3::new(-0.1 + (0.1 + past) * k as f64 / 100.0, 0.0, 0.0)
                })
                .collect()
        };
        let approach = p.passing_approach(&line(0.006), &goal, 0.004).unwrap();
        assert!((approach - turn * Vector3::x()).norm() < 1e-9, "{approach}");
        assert_eq!(p.passing_approach(&line(0.003), &goal, 0.004), None);
        let near = vec![goal, goal + Vector3::new(0.01, 0.0, 0.0)];
        assert_eq!(p.passing_approach(&near, &goal, 0.004), None);
    }

    /// Integrated, a system thrown at the goal at 0.3 m/s and pushed on stops before the
    /// plane.
    #[test]
    fn a_system_thrown_at_the_goal_stops_before_the_plane() {
        let p = plane();
        let (mut y, mut v) = (Vector3::new(0.96, 0.0, 0.0), Vector3::new(0.3, 0.0, 0.0));
        let push = Vector3::new(2.0, 0.0, 0.0);
        let dt = 0.001;
        let mut furthest = f64::MIN;
        for _ in 0..2000 {
            let a = push + p.correction(&y, &v, &push);
            v += a * dt;
            y += v * dt;
            furthest = furthest.max(y.x - 1.0);
        }
        assert!(furthest <= 0.002 + 1e-4, "{furthest}");
        assert!(furthest > 0.0, "{furthest}");
    }

    #[test]
    fn bad_parameters_are_errors() {
        let g = Vector3::x();
        assert!(GoalPlane::new(g, Vector3::zeros(), 0.0, 0.1, 1.0).is_err());
        assert!(GoalPlane::new(g, Vector3::x(), -1.0, 0.1, 1.0).is_err());
        assert!(GoalPlane::new(g, Vector3::x(), 0.0, f64::NAN, 1.0).is_err());
        assert!(GoalPlane::new(g, Vector3::x(), 0.0, 0.1, 0.0).is_err());
        assert!(GoalPlane::new(Vector3::repeat(f64::NAN), Vector3::x(), 0.0, 0.1, 1.0).is_err());
    }
}
