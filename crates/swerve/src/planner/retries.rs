//! Route retries and the joint route (beyond the paper, [`super::PlannerOptions::route_retries`]):
//! eq. (12)'s ring sees one obstacle at a time, not the neighbours a side leads into, so a
//! route that still leads into an obstacle is retried round another side of that obstacle's
//! ring, and a plan that still collides or does not arrive tries every engaged obstacle round
//! the one side cheapest for all of them together.

use super::decide::Engaged;
use super::refine::{Candidate, Tuning};
use super::scale::Budget;
use super::{ParameterPredictor, Planner, Setting};
use crate::decision::cost_rings::{RouteDecision, angular_distance};
use crate::error::Result;

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// The retries for the first search's `best` candidate (routes chosen by the rings):
    /// returns the best candidate found and the rollouts the retries made within `budget`.
    pub(super) fn retry_routes(
        &self,
        setting: &Setting,
        engaged_set: &mut [bool],
        mut best: Candidate,
        budget: &mut Budget,
    ) -> Result<(Candidate, usize)> {
        let tuning: &Tuning = &self.options.tuning;
        let mut rollouts = 0;
        let mut routes: Vec<Option<f64>> = vec![None; setting.local.len()];
        // Route retries: while the best rollout still enters an obstacle, that obstacle goes
        // round another side of its ring (the cheapest direction at least ROUTE_SPREAD from
        // every side tried), the others keep theirs, and the search runs again.
        let mut tried: Vec<Vec<f64>> = vec![Vec::new(); setting.local.len()];
        for _ in 0..self.options.route_retries {
            let mut changed = false;
            for e in best.engaged.iter().filter(|e| best.per[e.index] <= 0.0) {
                if !tried[e.index].contains(&e.route.omega) {
                    tried[e.index].push(e.route.omega);
                }
                if let Some(omega) = another_side(&e.route, &tried[e.index], tuning.route_spread) {
                    routes[e.index] = Some(omega);
                    tried[e.index].push(omega);
                    changed = true;
                }
            }
            if !changed || budget.exhausted() {
                break;
            }
            let (candidate, made) = self.search(setting, engaged_set, &routes, budget)?;
            rollouts += made;
            if let Some(candidate) = candidate
                && candidate.score > best.score
            {
                best = candidate;
            }
            if best.per.iter().all(|&c| c > 0.0) {
                break;
            }
        }
        // The joint route: a plan that still collides or stops short of the goal tries every
        // engaged obstacle round the one side that is cheapest for all of them together.
        let unsatisfied = best.per.iter().any(|&c| c <= 0.0)
            || best.metrics.convergence > tuning.joint_route_convergence;
        let joint = (self.options.route_retries > 0
            && unsatisfied
            && best.engaged.len() > 1
            && !budget.exhausted())
        .then(|| joint_route(&best.engaged))
        .flatten();
        if let Some(omega) = joint {
            let mut routes = vec![None; setting.local.len()];
            for e in &best.engaged {
                routes[e.index] = Some(omega);
            }
            let (candidate, made) = self.search(setting, engaged_set, &routes, budget)?;
            rollouts += made;
            if let Some(candidate) = candidate
                && candidate.score > best.score
            {
                best = candidate;
            }
        }
        Ok((best, rollouts))
    }
}

/// The cheapest direction `omega` of `route`'s ring at least [`Tuning::route_spread`] from every
/// side in `tried` (a route retry), if any is left.
fn another_side(route: &RouteDecision, tried: &[f64], route_spread: f64) -> Option<f64> {
    route
        .ring
        .iter()
        .filter(|c| {
            tried
                .iter()
                .all(|&t| angular_distance(c.omega, t) >= route_spread - 1e-9)
        })
        .min_by(|a, b| a.total().total_cmp(&b.total()))
        .map(|c| c.omega)
}

/// The ring direction `omega` cheapest for all the `engaged` obstacles together (the sum of
/// their costs of eq. 12 per direction), if their rings have the same directions.
fn joint_route(engaged: &[Engaged]) -> Option<f64> {
    let ring = &engaged.first()?.route.ring;
    if engaged.iter().any(|e| e.route.ring.len() != ring.len()) {
        return None;
    }
    let cost = |j: usize| -> f64 { engaged.iter().map(|e| e.route.ring[j].total()).sum() };
    let best = (0..ring.len()).min_by(|&a, &b| cost(a).total_cmp(&cost(b)))?;
    Some(ring[best].omega)
}
