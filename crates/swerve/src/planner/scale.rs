//! What keeps a plan's cost gentle in the number of obstacles (beyond the paper, whose scenes
//! hold one to five): an obstacle far from every rollout costs a few box tests, not a
//! distance per sample, and the search stops at a budget of rollouts.
//!
//! - **Passings on demand**: where the pre-planned path passes an obstacle ([`Passing`]) is
//!   needed only for the obstacles engaged, so it is found the first time an obstacle is
//!   engaged ([`Passings::cover`]), not for every obstacle of the scene up front (each costs a
//!   scan of the path).
//! - **Culled clearances**: a rollout's clearance to an obstacle that is not engaged matters
//!   to the search only up to twice `Delta` (the score counts a clearance's excess over
//!   `Delta` up to `Delta`, and every test is against `Delta` or less), so an obstacle whose
//!   bounding sphere stays farther than that from the boxes of the rollout's samples
//!   ([`PathBounds`]) gets that bound and no exact distance ([`rollout_clearances`]). The plan
//!   that is kept is measured exactly. No reach of the motion is assumed: the boxes are the
//!   rollout's own, so an obstacle is culled only where that rollout cannot come near it.
//! - **A budget** ([`super::Tuning::max_rollouts`]): when the rollouts it allows are spent the
//!   search stops, keeps the best rollout made, and the plan says so
//!   ([`super::Plan::budget_exhausted`]), which the verdict counts as a failure
//!   ([`crate::verdict::Failure::BudgetExhausted`]), never as a success.

use nalgebra::Vector3;

use super::metrics::PathBounds;
use crate::decision::passing::Passing;
use crate::geometry::ellipsoid::Ellipsoid;

/// Where the pre-planned path passes each obstacle, found on demand.
#[derive(Debug, Clone)]
pub(crate) struct Passings {
    /// The pre-planned path (local frame).
    path: Vec<Vector3<f64>>,
    /// The obstacles' centres (local frame).
    centres: Vec<Vector3<f64>>,
    /// Per obstacle: its passing once found, the baseline's until then.
    passings: Vec<Passing>,
    /// Which are found.
    found: Vec<bool>,
}

impl Passings {
    /// Nothing found yet for the obstacles `local` along `path`.
    pub(crate) fn new(path: Vec<Vector3<f64>>, local: &[Ellipsoid], path_relative: bool) -> Self {
        let centres: Vec<Vector3<f64>> = local.iter().map(|e| e.center).collect();
        let passings = centres.iter().map(Passing::baseline).collect();
        // Across the baseline the placeholder is the passing itself.
        let found = vec![!path_relative; centres.len()];
        Self {
            path,
            centres,
            passings,
            found,
        }
    }

    /// Finds the passings of the obstacles `engaged` marks that are not found yet.
    pub(crate) fn cover(&mut self, engaged: &[bool]) {
        for (i, _) in engaged.iter().enumerate().filter(|&(_, &on)| on) {
            if !self.found[i] {
                self.passings[i] = Passing::along(&self.path, &self.centres[i]);
                self.found[i] = true;
            }
        }
    }

    /// Per obstacle, its passing: exact for every obstacle covered so far.
    pub(crate) fn all(&self) -> &[Passing] {
        &self.passings
    }
}

/// The clearance of the path `bounds` bounds to each of `obstacles`: exact for those `exact`
/// marks and wherever it is at most `cap`, a bound above `cap` elsewhere.
pub(crate) fn rollout_clearances(
    bounds: &PathBounds,
    obstacles: &[Ellipsoid],
    exact: &[bool],
    cap: f64,
) -> Vec<f64> {
    obstacles
        .iter()
        .zip(exact)
        .map(|(e, &exact)| match exact {
            true => bounds.min_signed_distance(e),
            false => bounds.clearance(e, cap),
        })
        .collect()
}

/// The rollouts a plan may still make.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Budget {
    /// Rollouts left.
    left: usize,
    /// Whether a rollout was wanted after the last one allowed.
    exhausted: bool,
}

impl Budget {
    /// `rollouts` rollouts in all.
    pub(crate) fn new(rollouts: usize) -> Self {
        Self {
            left: rollouts,
            exhausted: false,
        }
    }

    /// Takes one rollout; `false` (and the budget marked exhausted) if none is left.
    pub(crate) fn take(&mut self) -> bool {
        if self.left == 0 {
            self.exhausted = true;
            return false;
        }
        self.left -= 1;
        true
    }

    /// Whether the search wanted more rollouts than the budget allowed.
    pub(crate) fn exhausted(&self) -> bool {
        self.exhausted
    }
}
