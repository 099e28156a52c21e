//! Composition of coupling terms (Sec. III-C): `C = sum_i C_OA^i + C_HG^i`, one pair per
//! obstacle, and (beyond the paper) the clearance barrier that guards every obstacle
//! ([`ClearanceBarrier`], empty unless set), the release of the obstacle terms near the
//! goal ([`GoalRelease`], none unless set), and the hold to the pre-planned path away from
//! the obstacles ([`PathHold`], none unless set).

use nalgebra::Vector3;

use super::{
    ClearanceBarrier, CouplingTerm, DeadZoneFree, GoalPlane, GoalRelease, HeadingGuidance,
    PathHold, Reach, smoothstep,
};
use crate::error::{Error, Result};

/// The pair of terms for one obstacle: dead-zone-free avoidance (eq 8) and, optionally,
/// heading guidance (eq 9), both weighed by their reach if one is set (beyond the paper).
///
/// When the guidance is set, its desired heading is the avoidance's tie-breaking direction for
/// a degenerate heading (see [`DeadZoneFree`]), in place of the avoidance's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleCoupling {
    /// The avoidance term `C_OA`.
    pub avoidance: DeadZoneFree,
    /// The guidance term `C_HG`, if any.
    pub guidance: Option<HeadingGuidance>,
    /// Where both act ([`Reach`]); everywhere if none (the paper's terms).
    pub reach: Option<Reach>,
}

impl ObstacleCoupling {
    /// The pair's acceleration weighed by its reach at `y`, and that weight (1 without a
    /// reach).
    #[inline]
    pub fn weighted(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let weight = self.reach.as_ref().map_or(1.0, |r| r.weight(y));
        if weight == 0.0 {
            return (Vector3::zeros(), 0.0);
        }
        let pair = match &self.guidance {
            Some(g) => {
                self.avoidance
                    .acceleration_towards(y, ydot, Some(g.desired_heading()))
                    + g.acceleration(y, ydot)
            }
            None => self.avoidance.acceleration(y, ydot),
        };
        // (Exact without a reach: a product by 1.0 changes no bit.)
        (pair * weight, weight)
    }

    /// How far the obstacle is still ahead of a system at `y` moving along `ydot`: 1 while
    /// it is ahead or abreast (`cos theta >= 0`), 0 once it lies more than 60 degrees behind
    /// (`cos theta <= -1/2`), the smoothstep between. The hold yields to the pair only while
    /// the obstacle is ahead: once passed, the motion is pulled back to its path at once.
    /// Yielding only until the obstacle is abreast (0 at `cos theta <= 0`, 1 at `>= 1/2`)
    /// measured worse on `swerve reproduce demonstrations`: the hold then pulls the motion
    /// into the obstacle before it is round it, the barrier holds it there, and the per-scene
    /// median stray rose from 9.3 to 14.9 mm, arrivals fell from 1,075 to 1,035 and the scenes
    /// keeping `0.8 Delta` from 1,074 to 1,047.
    #[inline]
    pub fn ahead(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> f64 {
        let a = self.avoidance.obstacle() - y;
        let scale = a.norm() * ydot.norm();
        if scale <= 0.0 {
            return 1.0;
        }
        smoothstep(2.0 * a.dot(ydot) / scale + 1.0)
    }
}

impl CouplingTerm for ObstacleCoupling {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        self.weighted(y, ydot).0
    }
}

/// `C = sum_i C_OA^i + C_HG^i` over a set of obstacles, in storage preallocated for a fixed
/// number of them: replacing or updating the obstacles between control ticks never allocates.
/// Its [`CouplingTerm::correction`] is the goal plane's, if set, then the barrier's; the sum is weighed by the release, and
/// the hold, if set, acts where the obstacles' reaches leave room
/// ([`CouplingTerm::acceleration_at`]: `sum * release + hold * prod_i (1 - reach_i ahead_i)`,
/// [`ObstacleCoupling::ahead`] taken as 1 for a pair without a reach).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Composition {
    terms: Vec<ObstacleCoupling>,
    barrier: ClearanceBarrier,
    release: GoalRelease,
    hold: Option<PathHold>,
    goal_plane: Option<GoalPlane>,
}

impl Composition {
    /// An empty composition with room for `capacity` obstacles.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            terms: Vec::with_capacity(capacity),
            barrier: ClearanceBarrier::default(),
            release: GoalRelease::default(),
            hold: None,
            goal_plane: None,
        }
    }

    /// The pre-planned path the motion is held to away from the obstacles, if set.
    pub fn hold(&self) -> Option<&PathHold> {
        self.hold.as_ref()
    }

    /// Sets (or clears) the path the motion is held to.
    pub fn set_hold(&mut self, hold: Option<PathHold>) {
        self.hold = hold;
    }

    /// The plane the motion does not pass at its goal, if set.
    pub fn goal_plane(&self) -> Option<&GoalPlane> {
        self.goal_plane.as_ref()
    }

    /// Sets (or clears) the plane the motion does not pass at its goal.
    pub fn set_goal_plane(&mut self, plane: Option<GoalPlane>) {
        self.goal_plane = plane;
    }

    /// Where the obstacle terms are released (never unless set).
    pub fn release(&self) -> &GoalRelease {
        &self.release
    }

    /// Sets where the obstacle terms are released.
    pub fn set_release(&mut self, release: GoalRelease) {
        self.release = release;
    }

    /// The clearance barrier (empty unless set).
    pub fn barrier(&self) -> &ClearanceBarrier {
        &self.barrier
    }

    /// The clearance barrier, to update in place (between ticks, without allocating).
    pub fn barrier_mut(&mut self) -> &mut ClearanceBarrier {
        &mut self.barrier
    }

    /// Sets the clearance barrier.
    pub fn set_barrier(&mut self, barrier: ClearanceBarrier) {
        self.barrier = barrier;
    }

    /// How many obstacles fit without allocating.
    pub fn capacity(&self) -> usize {
        self.terms.capacity()
    }

    /// The number of obstacles.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Whether there is no obstacle.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Removes every obstacle (keeps the storage).
    pub fn clear(&mut self) {
        self.terms.clear();
    }

    /// Adds one obstacle's pair; errors, leaving the composition unchanged, when full.
    pub fn push(&mut self, term: ObstacleCoupling) -> Result<()> {
        if self.terms.len() == self.terms.capacity() {
            return Err(self.full());
        }
        self.terms.push(term);
        Ok(())
    }

    /// Replaces every obstacle by `terms`; errors, leaving the composition empty, if they do
    /// not fit in the capacity.
    pub fn replace(&mut self, terms: impl IntoIterator<Item = ObstacleCoupling>) -> Result<()> {
        self.terms.clear();
        for term in terms {
            if let Err(e) = self.push(term) {
                self.terms.clear();
                return Err(e);
            }
        }
        Ok(())
    }

    /// The pairs.
    pub fn terms(&self) -> &[ObstacleCoupling] {
        &self.terms
    }

    /// The pairs, to update in place.
    pub fn terms_mut(&mut self) -> &mut [ObstacleCoupling] {
        &mut self.terms
    }

    fn full(&self) -> Error {
        Error::invalid(
            "coupling composition",
            format!(
                "is full ({} obstacles); create it with a larger capacity",
                self.terms.capacity()
            ),
        )
    }
}

impl CouplingTerm for Composition {
    #[inline]
    /// The obstacle terms only (the hold needs the step: [`CouplingTerm::acceleration_at`]).
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        if self.terms.is_empty() {
            return Vector3::zeros();
        }
        let w = self.release.weight(y);
        if w <= 0.0 {
            return Vector3::zeros();
        }
        // (Exact where the weight is 1: a product by 1.0 changes no bit.)
        self.terms.as_slice().acceleration(y, ydot) * w
    }

    #[inline]
    fn acceleration_at(&self, n: usize, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        let Some(hold) = &self.hold else {
            return self.acceleration(y, ydot);
        };
        let mut sum = Vector3::zeros();
        let mut clear = 1.0;
        for term in &self.terms {
            let (a, w) = term.weighted(y, ydot);
            sum += a;
            // A confined pair yields once its obstacle is passed; one that acts everywhere
            // (the paper's, or an obstacle at the start or the goal) never does.
            if w > 0.0 {
                clear *= 1.0
                    - if term.reach.is_some() {
                        w * term.ahead(y, ydot)
                    } else {
                        w
                    };
            }
        }
        let held = if clear > 0.0 {
            hold.acceleration_at(n, y, ydot) * clear
        } else {
            Vector3::zeros()
        };
        sum * self.release.weight(y) + held
    }

    #[inline]
    fn correction(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        // The goal plane first, the clearance barrier (safety) on what it leaves.
        let at_goal = match &self.goal_plane {
            Some(plane) => plane.correction(y, ydot, yddot),
            None => Vector3::zeros(),
        };
        at_goal + self.barrier.correction(y, ydot, &(yddot + at_goal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(x: f64, guided: bool) -> ObstacleCoupling {
        let o = Vector3::new(x, 0.0, 0.0);
        let avoidance = DeadZoneFree::new(o, 30.0, 0.6, 5.0).unwrap();
        let guidance = guided
            .then(|| HeadingGuidance::new(o, Vector3::new(0.0, -1.0, 0.0), 30.0, 5.0).unwrap());
        ObstacleCoupling {
            avoidance,
            guidance,
            reach: None,
        }
    }

    #[test]
    fn sums_avoidance_and_guidance() {
        let p = pair(0.5, true);
        let (y, v) = (Vector3::new(0.0, 0.01, 0.02), Vector3::new(1.0, 0.0, 0.0));
        let expected = p.avoidance.acceleration(&y, &v) + p.guidance.unwrap().acceleration(&y, &v);
        assert!((p.acceleration(&y, &v) - expected).norm() <= 1e-15 * expected.norm());
    }

    #[test]
    fn guidance_breaks_the_tie_of_the_avoidance() {
        let v = Vector3::new(1.0, 0.0, 0.0);
        // Straight at the obstacle: unguided goes over, guided goes to -y.
        assert!(pair(0.5, false).acceleration(&Vector3::zeros(), &v).z > 0.0);
        let guided = pair(0.5, true);
        // Far from the obstacle along -x the guidance is off (behind it), only avoidance acts.
        let y = Vector3::new(0.6, 0.0, 0.0);
        let behind_guidance = guided.acceleration(&y, &-v);
        assert!(behind_guidance.y < 0.0 && behind_guidance.z == 0.0);
        let c = guided.acceleration(&Vector3::zeros(), &v);
        assert!(c.y < 0.0 && c.z == 0.0, "{c:?}");
    }

    #[test]
    fn composition_is_bounded_by_its_capacity() {
        let mut c = Composition::with_capacity(2);
        c.push(pair(0.3, true)).unwrap();
        c.push(pair(0.6, false)).unwrap();
        assert!(c.push(pair(0.9, false)).is_err());
        assert_eq!(c.len(), 2);
        let (y, v) = (Vector3::new(0.0, 0.05, 0.0), Vector3::new(1.0, 0.1, 0.0));
        let sum = c.terms()[0].acceleration(&y, &v) + c.terms()[1].acceleration(&y, &v);
        assert_eq!(c.acceleration(&y, &v), sum);
        assert!(c.replace([pair(0.1, false); 3]).is_err());
        assert!(c.is_empty());
        c.replace([pair(0.1, false)]).unwrap();
        assert_eq!(c.len(), 1);
        assert_eq!(c.capacity(), 2);
    }

    #[test]
    fn release_silences_the_terms_near_the_goal_but_not_the_barrier() {
        let mut c = Composition::with_capacity(1);
        c.push(pair(0.5, true)).unwrap();
        let goal = Vector3::new(1.0, 0.0, 0.0);
        let v = Vector3::new(1.0, 0.0, 0.0);
        let far = Vector3::new(0.3, 0.01, 0.0);
        let before = c.acceleration(&far, &v);
        c.set_release(GoalRelease::new(goal, 0.2).unwrap());
        assert_eq!(c.acceleration(&far, &v), before);
        assert_eq!(
            c.acceleration(&Vector3::new(0.95, 0.01, 0.0), &v),
            Vector3::zeros()
        );
        let between = Vector3::new(0.85, 0.01, 0.0);
        let w = c.release().weight(&between);
        assert!(w > 0.0 && w < 1.0);
        let full = c.terms()[0].acceleration(&between, &v);
        assert!((c.acceleration(&between, &v) - full * w).norm() <= 1e-15 * full.norm());
    }

    /// The hold pulls back across the path away from the obstacle and once it is passed, and
    /// yields to the confined pair while the obstacle is ahead within its reach.
    #[test]
    fn the_hold_acts_away_from_and_past_the_obstacle_only() {
        use crate::geometry::ellipsoid::Ellipsoid;
        let ball = Ellipsoid::sphere(Vector3::new(0.5, 0.0, 0.0), 0.1).unwrap();
        let mut p = pair(0.5, false);
        p.reach = Some(Reach::new(ball, 0.15, 0.2).unwrap());
        let line: Vec<Vector3<f64>> = (0..=1000)
            .map(|k| Vector3::new(k as f64 * 1e-3, 0.0, 0.0))
            .collect();
        let hold = PathHold::new(&line, 10.0, 2.5, 5.0).unwrap();
        let mut c = Composition::with_capacity(1);
        c.push(p).unwrap();
        c.set_hold(Some(hold.clone()));
        let v = Vector3::new(1.0, 0.0, 0.0);
        let (k, _) = hold.gains();
        // Far before the obstacle: the pair is out of reach, the hold pulls back alone.
        let far = Vector3::new(0.1, 0.03, 0.0);
        let a = c.acceleration_at(100, &far, &v);
        assert!(
            (a - Vector3::new(0.0, -0.03 * k, 0.0)).norm() < 1e-9,
            "{a:?}"
        );
        // Ahead and within the pair's full reach: the pair alone.
        let near = Vector3::new(0.3, 0.03, 0.0);
        let a = c.acceleration_at(300, &near, &v);
        assert!(
            (a - c.terms()[0].acceleration(&near, &v)).norm() < 1e-12,
            "{a:?}"
        );
        // Passed (more than 60 degrees behind), still within reach: the hold acts fully.
        let past = Vector3::new(0.62, 0.12, 0.0);
        let a = c.acceleration_at(620, &past, &v);
        let expected = c.terms()[0].acceleration(&past, &v) + Vector3::new(0.0, -0.12 * k, 0.0);
        assert!((a - expected).norm() < 1e-9, "{a:?} vs {expected:?}");
        // Without a hold, `acceleration_at` is `acceleration`.
        c.set_hold(None);
        assert_eq!(c.acceleration_at(620, &past, &v), c.acceleration(&past, &v));
    }
}
