//! The online refinement, anytime (beyond the paper; what it refines: [`super::online`]).
//!
//! A re-decision mid-motion installs the chain's decisions at once, so the system reacts in
//! the tick the obstacle is reported. Their refinement (a check rollout of the rest of the
//! motion under the decided terms up to where it has passed the engaged obstacles, the
//! requested clearances corrected by the misses, decisions again; at most
//! `ONLINE_REFINEMENT` rounds) costs several such rollouts, about half a millisecond for
//! three obstacles (`swerve bench --filter online`: `online_redecide_3obs_complete`), which
//! does not fit beside a 1 kHz tick. So it is kept here as a [`Refinement`] in progress and
//! advanced a bounded number of integration steps per call
//! ([`super::OnlineAvoidance::refine`]).
//!
//! Each round's check starts from the state the system is in when the round begins, under
//! the terms then in force, and runs to the tick the first round's horizon ends at; a round
//! whose check keeps the clearances better (`refine::clearance_score`) than the decisions in force
//! replaces them. Refined all at once (at the start of a motion, or by a caller with time),
//! every round starts from the same state and the best of the rounds is in force at the end;
//! where the slices end changes nothing (`crates/swerve/tests/online_refinement.rs`).

use super::decide::Engaged;
use super::metrics::min_signed_distance_from;
use super::refine::{corrected, missed};
use crate::action::coupling::Composition;
use crate::action::dmp::{Dmp, LocalState, Movement};
use crate::action::frame::LocalFrame;
use crate::decision::passing::Passing;
use crate::geometry::ellipsoid::Ellipsoid;

/// Samples the refinement's check rollout runs past the last engaged obstacle's passing (and
/// a quarter more): its clearance is made there.
const PAST_PASSING: usize = 40;

/// What every round of one re-decision decides for (local frame, indexed like the request's
/// obstacles): the obstacles, which are engaged, where the rest of the pre-planned motion
/// passes them, and the clearance each is asked for (corrected after each round).
#[derive(Debug, Clone)]
pub(super) struct Asked {
    pub(super) frame: LocalFrame,
    pub(super) local: Vec<Ellipsoid>,
    pub(super) engaged: Vec<bool>,
    pub(super) passings: Vec<Passing>,
    pub(super) requested: Vec<f64>,
}

/// One round's decisions and their check rollout, in progress.
#[derive(Debug, Clone)]
pub(super) struct Candidate {
    pub(super) engaged: Vec<Engaged>,
    pub(super) time_scale: f64,
    pub(super) coupling: Composition,
    /// Whether these are the decisions in force.
    pub(super) installed: bool,
    state: LocalState,
    tick: usize,
    /// The smallest signed distance so far to each engaged obstacle.
    clearances: Vec<f64>,
}

impl Candidate {
    /// A round's decisions, their check to start at `state`, the motion's tick `tick`.
    pub(super) fn new(
        decided: (Vec<Engaged>, f64, Composition),
        installed: bool,
        state: LocalState,
        tick: usize,
        local: &[Ellipsoid],
    ) -> Self {
        let (engaged, time_scale, coupling) = decided;
        let start = std::slice::from_ref(&state.y);
        let clearances = engaged
            .iter()
            .map(|e| min_signed_distance_from(start, &local[e.index], f64::INFINITY))
            .collect();
        Self {
            engaged,
            time_scale,
            coupling,
            installed,
            state,
            tick,
            clearances,
        }
    }

    /// Integrates the check at most `steps` steps, not past tick `end`; returns whether it
    /// reached `end` (its clearances are then final). No allocation.
    pub(super) fn advance(
        &mut self,
        dmp: &Dmp,
        movement: &Movement,
        local: &[Ellipsoid],
        end: usize,
        steps: usize,
    ) -> bool {
        let stop = end.min(self.tick.saturating_add(steps));
        while self.tick < stop {
            dmp.step(movement, &mut self.state, self.tick, &self.coupling);
            self.tick += 1;
            let here = std::slice::from_ref(&self.state.y);
            for (c, e) in self.clearances.iter_mut().zip(&self.engaged) {
                *c = min_signed_distance_from(here, &local[e.index], *c);
            }
        }
        self.tick >= end
    }

    /// The smallest signed distance to each engaged obstacle along the check so far.
    pub(super) fn clearances(&self) -> &[f64] {
        &self.clearances
    }
}

/// A re-decision's refinement in progress.
#[derive(Debug, Clone)]
pub(super) struct Refinement {
    pub(super) asked: Asked,
    /// Rounds after the first, at most.
    pub(super) rounds: usize,
    /// The current round (0: the decisions installed with the re-decision).
    pub(super) round: usize,
    /// The tick every round's check runs to.
    pub(super) end: usize,
    /// The score of the decisions in force (none before the first check ends).
    pub(super) best: f64,
    pub(super) candidate: Candidate,
}

/// The ticks a check from the decisions' tick runs (of the `ahead` samples left): to a
/// quarter past the last engaged obstacle's passing and [`PAST_PASSING`] more.
pub(super) fn horizon(engaged: &[Engaged], ahead: usize) -> usize {
    engaged
        .iter()
        .map(|e| e.passing.sample)
        .max()
        .map_or(ahead, |s| s + s / 4 + PAST_PASSING)
        .min(ahead.saturating_sub(1))
        .max(1)
}

/// Whether no clearance of `per` (of engaged obstacles) [`missed`] its band.
pub(super) fn kept(per: &[f64], delta: f64) -> bool {
    per.iter().all(|&c| !missed(c, true, delta))
}

/// The refinement's correction: each engaged obstacle's request [`corrected`] by its miss.
pub(super) fn correct(
    requested: &mut [f64],
    engaged: &[Engaged],
    per: &[f64],
    delta: f64,
    max_correction: f64,
) {
    for (e, &c) in engaged.iter().zip(per) {
        requested[e.index] = corrected(requested[e.index], c, delta, max_correction);
    }
}
