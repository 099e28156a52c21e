//! Composition of coupling terms (Sec. III-C): `C = sum_i C_OA^i + C_HG^i`, one pair per
//! obstacle, and (beyond the paper) the clearance barrier that guards every obstacle
//! ([`ClearanceBarrier`], empty unless set) and the release of the obstacle terms near the
//! goal ([`GoalRelease`], none unless set).

use nalgebra::Vector3;

use super::{ClearanceBarrier, CouplingTerm, DeadZoneFree, GoalRelease, HeadingGuidance};
use crate::error::{Error, Result};

/// The pair of terms for one obstacle: dead-zone-free avoidance (eq 8) and, optionally,
/// heading guidance (eq 9).
///
/// When the guidance is set, its desired heading is the avoidance's tie-breaking direction for
/// a degenerate heading (see [`DeadZoneFree`]), in place of the avoidance's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleCoupling {
    /// The avoidance term `C_OA`.
    pub avoidance: DeadZoneFree,
    /// The guidance term `C_HG`, if any.
    pub guidance: Option<HeadingGuidance>,
}

impl CouplingTerm for ObstacleCoupling {
    #[inline]
    fn acceleration(&self, y: &Vector3<f64>, ydot: &Vector3<f64>) -> Vector3<f64> {
        match &self.guidance {
            Some(g) => {
                self.avoidance
                    .acceleration_towards(y, ydot, Some(g.desired_heading()))
                    + g.acceleration(y, ydot)
            }
            None => self.avoidance.acceleration(y, ydot),
        }
    }
}

/// `C = sum_i C_OA^i + C_HG^i` over a set of obstacles, in storage preallocated for a fixed
/// number of them: replacing or updating the obstacles between control ticks never allocates.
/// Its [`CouplingTerm::correction`] is the barrier's; the sum is weighed by the release.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Composition {
    terms: Vec<ObstacleCoupling>,
    barrier: ClearanceBarrier,
    release: GoalRelease,
}

impl Composition {
    /// An empty composition with room for `capacity` obstacles.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            terms: Vec::with_capacity(capacity),
            barrier: ClearanceBarrier::default(),
            release: GoalRelease::default(),
        }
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
    fn correction(
        &self,
        y: &Vector3<f64>,
        ydot: &Vector3<f64>,
        yddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.barrier.correction(y, ydot, yddot)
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
}
