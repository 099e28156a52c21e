//! The plan-time refinement (beyond the paper's open loop, see [`super`]): rollouts are cheap,
//! so a plan whose rollout missed `Delta` (by falling short, or by exceeding it by more than a
//! fifth) gets each engaged obstacle's requested clearance corrected by the miss and its
//! parameters predicted again; a collision-free rollout that does not arrive lowers the
//! requests instead and gives the later rollouts more time. [`score`] keeps the best.

use serde::{Deserialize, Serialize};

use super::decide::{Asks, Engaged};
use super::metrics::{PathBounds, PathMetrics, metrics_of};
use super::scale::{Budget, rollout_clearances};
use super::{ParameterPredictor, PlanRequest, Planner, Setting};
use crate::action::coupling::Composition;
use crate::action::dmp::Motion;
use crate::error::Result;
use nalgebra::Vector3;

/// The plan-time refinement's tuning ([`super::PlannerOptions::tuning`]): how a rollout that missed
/// is corrected, and when a route is retried. The defaults are the values every report was
/// measured with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Tuning {
    /// The tolerance on convergence (m): a rollout ending farther from the goal is scored
    /// down, so that a correction never buys clearance with a motion that does not arrive.
    pub convergence_tolerance: f64,
    /// The largest correction added to a requested clearance (m).
    pub max_correction: f64,
    /// The factor a request is scaled by when a collision-free rollout does not reach the
    /// goal ...
    pub back_off: f64,
    /// ... down to this fraction of `Delta`.
    pub min_request: f64,
    /// The factor the time scaling is lengthened by after a rollout that does not reach the
    /// goal.
    pub more_time: f64,
    /// How far (rad) a retried route's direction lies at least from every side tried before
    /// ([`super::PlannerOptions::route_retries`]): another side, not a nudge of the same one.
    pub route_spread: f64,
    /// The convergence (m) beyond which a plan with several engaged obstacles also tries the
    /// joint route ([`super::PlannerOptions::route_retries`]).
    pub joint_route_convergence: f64,
    /// The planning budget: the most rollouts one plan makes (at least 1), refinement and
    /// route retries included. When the search wants more, it keeps the best rollout made
    /// and the plan says so ([`super::Plan::budget_exhausted`]; the verdict fails it). The
    /// default is above what a scene of a dozen obstacles can ask for (each of the at most
    /// four searches makes at most `(engaged + 1) (refinement + 1)` rollouts).
    pub max_rollouts: usize,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            convergence_tolerance: 0.02,
            max_correction: 0.1,
            back_off: 0.6,
            min_request: 0.1,
            more_time: 1.2,
            route_spread: std::f64::consts::FRAC_PI_2,
            joint_route_convergence: 0.04,
            max_rollouts: 400,
        }
    }
}

/// The best rollout of a plan's loop, with what made it.
pub(super) struct Candidate {
    pub(super) tau: f64,
    pub(super) modulated: Motion,
    pub(super) metrics: PathMetrics,
    pub(super) per: Vec<f64>,
    pub(super) engaged: Vec<Engaged>,
    pub(super) score: f64,
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// The refinement loop of the module docs (`1 + refinement` rollouts at most per round of
    /// engagement) for the routes `routes` (per obstacle, a ring direction `omega` to take
    /// instead of the ring's choice), the obstacles the rollouts pass too close joining
    /// `engaged_set`, within `budget`. Returns the best candidate (none if the budget allowed
    /// no rollout) and the rollouts made.
    pub(super) fn search(
        &self,
        setting: &Setting,
        engaged_set: &mut [bool],
        routes: &[Option<f64>],
        budget: &mut Budget,
    ) -> Result<(Option<Candidate>, usize)> {
        let Setting {
            request,
            local,
            passings,
            ..
        } = setting;
        let PlanRequest {
            goal,
            requested_clearance: clearance,
            ..
        } = request;
        let clearance = *clearance;
        let tuning = &self.options.tuning;
        let mut passings = passings.clone();
        // A clearance above twice `Delta` counts as any other there (see `super::scale`).
        let cap = 2.0 * clearance;
        let mut best: Option<Candidate> = None;
        let mut rollouts = 0;
        let mut requested: Vec<f64> = vec![clearance; local.len()];
        let mut tau_floor = 0.0f64;
        // Outer loop: obstacles the modulated path passes too close join the engaged set;
        // inner loop: refinement of the requested clearances.
        for _ in 0..=local.len() {
            let mut newly_engaged = false;
            let mut previous: Option<(Vec<f64>, f64)> = None;
            for _ in 0..=self.options.refinement {
                if !budget.take() {
                    break;
                }
                passings.cover(engaged_set);
                let asks = Asks {
                    engaged: engaged_set,
                    passings: passings.all(),
                    requested: &requested,
                    routes,
                    confined: true,
                };
                let (tau, engaged, modulated) = self.rollout(setting, asks, tau_floor)?;
                rollouts += 1;
                let bounds = PathBounds::new(&modulated.trajectory.positions);
                let per = rollout_clearances(&bounds, &request.obstacles, engaged_set, cap);
                let metrics = metrics_of(&modulated, &per, goal, clearance);
                let score = score(&per, clearance, metrics.convergence, tuning);
                let better = best.as_ref().is_none_or(|b| score > b.score);
                let misses = misses(&per, &engaged, clearance);
                let satisfied =
                    !misses.contains(&true) && metrics.convergence <= tuning.convergence_tolerance;
                newly_engaged |= engage_too_close(&per, engaged_set, clearance);
                let stalled = previous
                    .as_ref()
                    .is_some_and(|p| stalled(p, (&per, tau), &misses));
                let stop = satisfied || newly_engaged || stalled;
                if !stop {
                    if self.options.time_scaling
                        && metrics.convergence > tuning.convergence_tolerance
                    {
                        // Not arrived: the next rollouts get more time (a detour close to the
                        // goal is made at the primitive's slow end, which the polyline of
                        // Sec. IV-E does not see).
                        tau_floor = tau_floor.max(tau * tuning.more_time);
                    }
                    self.correct(&mut requested, &engaged, &per, &metrics, clearance);
                }
                previous = Some((per.clone(), tau));
                if better {
                    best = Some(Candidate {
                        tau,
                        modulated,
                        metrics,
                        per,
                        engaged,
                        score,
                    });
                }
                if stop {
                    break;
                }
            }
            if !newly_engaged || budget.exhausted() {
                break;
            }
        }
        Ok((best, rollouts))
    }

    /// One rollout of the search: the decisions for `asks` (from the start), their coupling
    /// (under the barrier and the hold, if on) and the time scaling (at least `tau_floor`).
    fn rollout(
        &self,
        setting: &Setting,
        asks: Asks,
        tau_floor: f64,
    ) -> Result<(f64, Vec<Engaged>, Motion)> {
        let Setting {
            frame,
            request,
            local,
            barrier,
            near,
            hold,
            goal_plane,
            ..
        } = setting;
        let from = Vector3::zeros();
        let engaged = self.decide(frame, request, local, asks, &from)?;
        let (tau, mut coupling) =
            self.couple(&from, &frame.to_local_point(&request.goal), &engaged)?;
        if let Some(barrier) = barrier {
            let guarded = |i: usize| asks.engaged[i] || near[i];
            coupling.set_barrier(super::guard::select(barrier, guarded)?);
        }
        if !engaged.is_empty() {
            coupling.set_hold(hold.clone());
        }
        let tau = tau.max(tau_floor);
        let roll = |coupling: &Composition| {
            self.dmp.rollout_arriving(
                &request.start,
                &request.goal,
                tau,
                coupling,
                &self.options.arrival,
            )
        };
        let mut modulated = roll(&coupling)?;
        // A motion that runs past its goal by more than the limit is rolled out again under a
        // plane across its own approach; the plane acts only within its radius, so the motion
        // comes in the same way.
        if let (Some(plane), false) = (goal_plane, engaged.is_empty()) {
            let positions = &modulated.trajectory.positions;
            if let Some(own) = plane.passing_approach(positions, &request.goal, super::GOAL_LIMIT) {
                coupling.set_goal_plane(Some(plane.across(frame.to_local_vector(&own))?));
                modulated = roll(&coupling)?;
            }
        }
        Ok((tau, engaged, modulated))
    }

    /// The requests of the engaged obstacles after a rollout that missed: lowered when it was
    /// collision-free but did not reach the goal, else corrected by each one's miss.
    fn correct(
        &self,
        requested: &mut [f64],
        engaged: &[Engaged],
        per: &[f64],
        metrics: &PathMetrics,
        clearance: f64,
    ) {
        let tuning = &self.options.tuning;
        let free = per.iter().all(|&c| c > 0.0);
        for e in engaged {
            requested[e.index] = if free && metrics.convergence > tuning.convergence_tolerance {
                // Collision-free but the goal is not reached: an obstacle near the start or
                // the goal leaves no room for `Delta` there, so ask for less (the score weighs
                // the shortfall against arriving).
                (requested[e.index] * tuning.back_off).max(tuning.min_request * clearance)
            } else {
                corrected(
                    requested[e.index],
                    per[e.index],
                    clearance,
                    tuning.max_correction,
                )
            };
        }
    }
}

/// A request corrected by its obstacle's miss: moved by `Delta - c` for the clearance `c`
/// a rollout kept, within `[Delta / 2, Delta + max_correction]`.
pub(super) fn corrected(requested: f64, c: f64, clearance: f64, max_correction: f64) -> f64 {
    let miss = clearance - c;
    (requested + miss).clamp(0.5 * clearance, clearance + max_correction)
}

/// Per obstacle of `per`, whether its clearance [`missed`] (a rollout is kept as the search's
/// answer when none did and the goal is reached).
fn misses(per: &[f64], engaged: &[Engaged], clearance: f64) -> Vec<bool> {
    let mut engaged_mask = vec![false; per.len()];
    for e in engaged {
        engaged_mask[e.index] = true;
    }
    per.iter()
        .zip(engaged_mask)
        .map(|(&c, engaged)| missed(c, engaged, clearance))
        .collect()
}

/// How little (m) the clearance of an obstacle that missed may move between two rollouts for
/// the correction of its request to count as having had no effect.
const STALL: f64 = 1e-5;

/// Whether the corrections before a rollout (clearances `now`, at its `tau`) had no effect:
/// at the same `tau` as the rollout `before` it, no obstacle that `missed` its band moved
/// by [`STALL`] (the clearance barrier, not the learned terms, holds the path where it is;
/// further corrections would not move it either).
fn stalled(before: &(Vec<f64>, f64), now: (&[f64], f64), missed: &[bool]) -> bool {
    let (per, tau) = now;
    before.1 == tau
        && missed.contains(&true)
        && (0..per.len()).all(|i| !missed[i] || (before.0[i] - per[i]).abs() < STALL)
}

/// Whether an obstacle passed at clearance `c` missed what a kept rollout needs: at least
/// (about) `Delta`, and not much more if it is `engaged` (a wide detour costs length and
/// convergence).
pub(super) fn missed(c: f64, engaged: bool, clearance: f64) -> bool {
    c.is_nan() || c < clearance * 0.98 || (engaged && c > clearance * 1.2 + 0.005)
}

/// Engages the obstacles a rollout passed closer than `Delta` (clearances `per`); whether
/// there was one.
fn engage_too_close(per: &[f64], engaged_set: &mut [bool], clearance: f64) -> bool {
    let mut newly = false;
    for (i, &c) in per.iter().enumerate() {
        if !engaged_set[i] && c < clearance {
            engaged_set[i] = true;
            newly = true;
        }
    }
    newly
}

/// How well a rollout keeps `Delta` and reaches the goal: a collision is worst; otherwise
/// the shortfall of the smallest clearance below `Delta` and the convergence beyond
/// [`Tuning::convergence_tolerance`] are penalised, each relative to its tolerance (so a path that
/// keeps `Delta` but stops short of the goal can lose to one that gives up a little clearance
/// and arrives), and, with a quarter of that weight, the clearances' mean excess over
/// `Delta` (a wide detour costs length). Continuous in all three.
fn score(per: &[f64], clearance: f64, convergence: f64, tuning: &Tuning) -> f64 {
    let collided = per.iter().any(|&c| c <= 0.0);
    let tolerance = tuning.convergence_tolerance;
    let late = match collided {
        true => 0.0,
        false => (convergence - tolerance).max(0.0) / tolerance,
    };
    clearance_score(per, clearance) - late
}

/// The part of [`score`] the clearances `per` make: a collision is worst, then the shortfall
/// of the smallest below `Delta`, then (a quarter as much) the mean excess over it (0 for no
/// clearance at all). Also what the online refinement scores its check rollouts by.
pub(super) fn clearance_score(per: &[f64], clearance: f64) -> f64 {
    let worst = per.iter().copied().fold(f64::INFINITY, f64::min);
    let delta = clearance.max(1e-3);
    if worst <= 0.0 {
        return -1e3 + worst / delta;
    }
    if !worst.is_finite() {
        return 0.0;
    }
    let shortfall = (clearance - worst).max(0.0) / delta;
    let excess = per
        .iter()
        .map(|&c| (c - clearance).clamp(0.0, clearance))
        .sum::<f64>()
        / (per.len() as f64 * delta);
    -shortfall - EXCESS_WEIGHT * excess
}

/// The weight of the clearances' excess over `Delta` in [`score`], relative to a shortfall.
const EXCESS_WEIGHT: f64 = 0.25;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_search_stalls_when_no_missed_clearance_moves() {
        let delta = 0.05;
        // Obstacle 0 held at 0.95 Delta by the barrier, obstacle 1 within its band.
        let before = (vec![0.0475, 0.0501], 1.0);
        let missed_of =
            |per: &[f64]| -> Vec<bool> { per.iter().map(|&c| missed(c, true, delta)).collect() };
        let now = [0.0475 + 5e-6, 0.0503];
        assert!(stalled(&before, (&now, 1.0), &missed_of(&now)));
        // The missed one moved: the corrections work.
        let now = [0.0476, 0.0501];
        assert!(!stalled(&before, (&now, 1.0), &missed_of(&now)));
        // More time changes the rollout: not a stall.
        let now = [0.0475, 0.0501];
        assert!(!stalled(&before, (&now, 1.1), &missed_of(&now)));
        // Nothing missed: nothing to stall on (the rollout is kept or fails elsewhere).
        let before = (vec![0.0495, 0.0501], 1.0);
        let now = [0.0495, 0.0501];
        assert!(!stalled(&before, (&now, 1.0), &missed_of(&now)));
        // Too wide a detour of an engaged obstacle is a miss too; not of one that is not.
        assert!(missed(1.2 * delta + 0.006, true, delta));
        assert!(!missed(1.2 * delta + 0.006, false, delta));
        assert!(missed(0.97 * delta, false, delta));
    }
}
