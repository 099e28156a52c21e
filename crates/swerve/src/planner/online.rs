//! Online avoidance: the planner's decisions fed to the step-wise controller, for obstacles
//! that appear, move or vanish during the motion (Sec. I's motivating example).
//!
//! Beyond the paper, whose decisions are taken once for a static scene:
//! - decisions are taken again, from the system's current position and the rest of its
//!   pre-planned motion from there ([`Passing`]), whenever the obstacles perception reports
//!   differ from the decided ones by more than a tolerance;
//! - an obstacle that moves (its velocity estimated by perception, [`Tracked`]) is decided
//!   for where it will be: the instant the rest of the pre-planned motion comes closest to
//!   its predicted track, and the volume it sweeps while the system passes it
//!   ([`swept`]: from `w` before to `w` after that instant, `w = (r + Delta) / v`, `r` its
//!   largest semi-axis and `v` the system's speed there);
//! - the plan's refinement, online: the rest of the motion is rolled out under the decided
//!   terms up to where it has passed the engaged obstacles, and each engaged obstacle whose
//!   clearance missed `Delta` gets its requested clearance corrected by the miss and is
//!   decided for again, at most [`ONLINE_REFINEMENT`] times; the best decisions are kept (the
//!   chain, trained on a straight line, predicts weak terms on curved paths without it);
//! - the duration is decided again with the decisions: the remaining nominal duration is
//!   scaled by the time scaling (Sec. IV-E) of the rest of the path through the new detour
//!   points. The primitive runs at its own pace (the duration, not the pace, is scaled:
//!   [`crate::action::time_scaling`]), so a re-decision never makes the velocity jump; the
//!   new terms only change the acceleration.

use nalgebra::Vector3;

use super::decide::{Asks, Engaged};
use super::metrics::min_signed_distance;
use super::{ParameterPredictor, PlanRequest, Planner, ellipsoid_to_local};
use crate::action::controller::{Controller, State};
use crate::action::coupling::{Composition, NoCoupling};
use crate::action::frame::LocalFrame;
use crate::decision::Section;
use crate::decision::passing::Passing;
use crate::decision::regressor_chain::CouplingParameters;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::moving::swept;

/// Corrections of the requested clearances per re-decision (at most; fewer when
/// [`super::PlannerOptions::refinement`] is lower, none for the paper's open loop).
const ONLINE_REFINEMENT: usize = 2;

/// Samples the refinement's check rollout runs past the last engaged obstacle's passing (and
/// a quarter more): its clearance is made there.
const PAST_PASSING: usize = 40;

/// The slowest speed (m/s) the sweep window of a moving obstacle divides by.
const MIN_PASSING_SPEED: f64 = 0.05;

/// An obstacle as perception tracks it (world frame): where it was seen, when, and its
/// estimated velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracked {
    /// The unified ellipsoid where it was seen.
    pub ellipsoid: Ellipsoid,
    /// Its velocity (m/s), estimated from successive frames (zero for a still one).
    pub velocity: Vector3<f64>,
    /// When it was seen (s, the motion's time): the frame's time, before the latency.
    pub seen_at: f64,
}

impl Tracked {
    /// A still obstacle seen at `seen_at`.
    pub fn still(ellipsoid: Ellipsoid, seen_at: f64) -> Self {
        Self {
            ellipsoid,
            velocity: Vector3::zeros(),
            seen_at,
        }
    }
}

/// One engaged obstacle's decisions as [`OnlineAvoidance`] last took them (world frame).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct OnlineDecision {
    /// The obstacle's index in the update it was decided in.
    pub obstacle: usize,
    /// The ellipsoid decided for: the obstacle where it will be, swept over the window in
    /// which the system passes it (the obstacle itself when it is still).
    pub decided_for: Ellipsoid,
    /// The route's unit direction (world frame).
    pub route: Vector3<f64>,
    /// `omega_d` of the route (rad, in the ring across the path's heading).
    pub omega: f64,
    /// `lambda'` as given to the predictor.
    pub descriptor: Section,
    /// The predicted parameters.
    pub parameters: CouplingParameters,
    /// Whether heading guidance was added.
    pub guided: bool,
}

/// The planner's decisions fed to the step-wise [`Controller`], for obstacles that appear,
/// move or vanish during the motion.
///
/// [`OnlineAvoidance::update_tracks`] (or [`OnlineAvoidance::update_obstacles`] for still
/// ones) is called whenever perception has a new estimate; it re-decides (route, section,
/// parameters, duration: the module docs, from the current state) only when the obstacles to
/// decide for changed by more than a tolerance, never on every tick.
/// [`OnlineAvoidance::step`] is one control tick and never allocates.
pub struct OnlineAvoidance<'a, P: ParameterPredictor + ?Sized> {
    planner: Planner<'a, P>,
    request: PlanRequest,
    controller: Controller,
    coupling: Composition,
    capacity: usize,
    tolerance: f64,
    decisions: usize,
    ticks: usize,
    duration_ticks: usize,
    decided: Vec<OnlineDecision>,
    /// The index in the last update of each obstacle decided for.
    ids: Vec<usize>,
}

impl<'a, P: ParameterPredictor + ?Sized> OnlineAvoidance<'a, P> {
    /// Starts a motion for `request` with room for `capacity` obstacles (updates beyond it are
    /// an error, so that no tick ever allocates). `tolerance` (m) is how far an obstacle's
    /// centre or semi-axes must move before its decisions are made again.
    pub fn new(
        planner: Planner<'a, P>,
        request: PlanRequest,
        capacity: usize,
        tolerance: f64,
    ) -> Result<Self> {
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(Error::invalid(
                "tolerance",
                format!("must be positive, got {tolerance}"),
            ));
        }
        if request.obstacles.len() > capacity {
            return Err(Error::invalid(
                "obstacles",
                format!(
                    "{} obstacles exceed the capacity of {capacity}",
                    request.obstacles.len()
                ),
            ));
        }
        let controller = Controller::new(planner.dmp.clone(), &request.start, &request.goal, 1.0)?;
        let mut online = Self {
            planner,
            request,
            controller,
            coupling: Composition::with_capacity(capacity),
            capacity,
            tolerance,
            decisions: 0,
            ticks: 0,
            duration_ticks: 0,
            decided: Vec::with_capacity(capacity),
            ids: Vec::with_capacity(capacity),
        };
        online.ids.extend(0..online.request.obstacles.len());
        let ahead = online.ahead();
        if let Some(options) = &online.planner.options.barrier {
            let dt = online.planner.dmp.params().dt;
            let speed = ahead
                .windows(2)
                .map(|w| (w[1] - w[0]).norm() / dt)
                .fold(0.0, f64::max);
            let delta = online.request.requested_clearance;
            let mut barrier = options.barrier(capacity, speed, delta, dt)?;
            let request = &online.request;
            let ends = (&request.start, &request.goal);
            let frame = online.controller.frame();
            barrier.set_floor(
                request
                    .table
                    .as_ref()
                    .map(|t| super::guard::floor(frame, t, ends)),
            )?;
            online.coupling.set_barrier(barrier);
        }
        let still = Vector3::zeros();
        let obstacles = std::mem::take(&mut online.request.obstacles);
        online.guard(obstacles.iter().map(|e| (e, &still)))?;
        online.request.obstacles = obstacles;
        online.redecide(&ahead)?;
        Ok(online)
    }

    /// The controller (time, state, movement).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The coupling terms in force (local frame).
    pub fn coupling(&self) -> &Composition {
        &self.coupling
    }

    /// How many times the decisions were made (1 at the start, +1 per accepted change).
    pub fn decisions(&self) -> usize {
        self.decisions
    }

    /// The engaged obstacles' decisions as last taken.
    pub fn decided(&self) -> &[OnlineDecision] {
        &self.decided
    }

    /// The obstacles the last decisions were taken for (world frame): each obstacle where it
    /// will be when the system passes it.
    pub fn decided_for(&self) -> &[Ellipsoid] {
        &self.request.obstacles
    }

    /// The motion's duration as last decided (s): the time-scaled nominal duration, after
    /// which it is over once it arrives.
    pub fn duration(&self) -> f64 {
        self.duration_ticks as f64 * self.planner.dmp.params().dt
    }

    /// Gives the current obstacles (world frame), all still and seen now. Errors, beyond
    /// those of [`OnlineAvoidance::update_tracks`]: an obstacle enclosing the current position
    /// (the end-effector is in collision: nothing to avoid any more).
    pub fn update_obstacles(&mut self, obstacles: &[Ellipsoid]) -> Result<bool> {
        self.check_capacity(obstacles.len())?;
        let here = self.position();
        for (i, e) in obstacles.iter().enumerate() {
            if e.signed_distance(&here) <= 0.0 {
                return Err(Error::degenerate(
                    format!("obstacle {i}"),
                    "its unified ellipsoid encloses the current position",
                ));
            }
        }
        let still = Vector3::zeros();
        self.guard(obstacles.iter().map(|e| (e, &still)))?;
        self.accept(obstacles.to_vec(), (0..obstacles.len()).collect(), None)
    }

    /// Guards `obstacles` (world frame, each with its velocity) by the clearance barrier, if
    /// the options want one; never allocates (the barrier has the capacity).
    fn guard<'e>(
        &mut self,
        obstacles: impl Iterator<Item = (&'e Ellipsoid, &'e Vector3<f64>)>,
    ) -> Result<()> {
        let Some(options) = self.planner.options.barrier else {
            return Ok(());
        };
        let frame = *self.controller.frame();
        let delta = self.request.requested_clearance;
        let ends = (&self.position(), &self.request.goal);
        self.coupling
            .barrier_mut()
            .replace(obstacles.map(|o| options.guard(&frame, o, delta, ends)))
    }

    /// Gives the obstacles as perception tracks them. Each is decided for where it will be
    /// when the rest of the pre-planned motion passes it (see the module docs); one whose
    /// predicted volume encloses the current position is decided for where it is now, and
    /// one that encloses it now is left out (the system is inside it: nothing to avoid; the
    /// caller's metrics see the collision). Re-decides, from the current state, if the
    /// obstacles to decide for differ from the last decided ones by more than the tolerance;
    /// returns whether it did. Errors for more obstacles than the capacity or a non-finite
    /// velocity.
    pub fn update_tracks(&mut self, tracks: &[Tracked]) -> Result<bool> {
        self.check_capacity(tracks.len())?;
        for (i, t) in tracks.iter().enumerate() {
            crate::error::ensure_finite(&format!("obstacle {i} velocity"), t.velocity.as_slice())?;
        }
        let frame = *self.controller.frame();
        let here = self.position();
        let moving = tracks.iter().any(|t| t.velocity != Vector3::zeros());
        let ahead = if moving { self.ahead() } else { Vec::new() };
        let now = self.controller.time();
        let dt = self.planner.dmp.params().dt;
        let clearance = self.request.requested_clearance;
        let current: Vec<Ellipsoid> = tracks
            .iter()
            .map(|t| Ellipsoid {
                center: t.ellipsoid.center + t.velocity * (now - t.seen_at),
                ..t.ellipsoid
            })
            .collect();
        self.guard(current.iter().zip(tracks.iter().map(|t| &t.velocity)))?;
        let (ids, predicted) = tracks
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let current = current[i];
                if current.signed_distance(&here) <= 0.0 {
                    return None;
                }
                let volume = predict(t, &ahead, &frame, now, dt, clearance);
                let decided_for = match volume.signed_distance(&here) > 0.0 {
                    true => volume,
                    false => current,
                };
                Some((i, decided_for))
            })
            .unzip();
        self.accept(predicted, ids, moving.then_some(ahead))
    }

    /// Re-decides for `obstacles` unless they are within the tolerance of the last decided
    /// ones; `ahead` is the rest of the pre-planned motion if it was already computed.
    fn accept(
        &mut self,
        obstacles: Vec<Ellipsoid>,
        ids: Vec<usize>,
        ahead: Option<Vec<Vector3<f64>>>,
    ) -> Result<bool> {
        let same = obstacles.len() == self.request.obstacles.len()
            && obstacles.iter().zip(&self.request.obstacles).all(|(a, b)| {
                (a.center - b.center).norm() <= self.tolerance
                    && (a.semi_axes - b.semi_axes).abs().max() <= self.tolerance
                    && (a.rotation - b.rotation).abs().max() <= self.tolerance
            });
        if same {
            self.ids = ids;
            return Ok(false);
        }
        self.request.obstacles = obstacles;
        self.ids = ids;
        let ahead = ahead.unwrap_or_else(|| self.ahead());
        self.redecide(&ahead)?;
        Ok(true)
    }

    fn check_capacity(&self, n: usize) -> Result<()> {
        if n > self.capacity {
            return Err(Error::invalid(
                "obstacles",
                format!("{n} obstacles exceed the capacity of {}", self.capacity),
            ));
        }
        Ok(())
    }

    /// The current position (world frame).
    fn position(&self) -> Vector3<f64> {
        self.controller
            .frame()
            .to_world_point(&self.controller.local_state().y)
    }

    /// One control tick (see [`Controller::step`]); never allocates.
    /// The state's `done` marks the end of the motion: arrived at the goal and at rest after
    /// the time-scaled duration ([`OnlineAvoidance::duration`], [`PlannerOptions::arrival`]),
    /// or the time limit.
    ///
    /// [`PlannerOptions::arrival`]: super::PlannerOptions::arrival
    pub fn step(&mut self, measured: Option<(Vector3<f64>, Vector3<f64>)>) -> Result<State> {
        let mut state = self.controller.step(measured, &self.coupling)?;
        self.coupling
            .barrier_mut()
            .advance(self.planner.dmp.params().dt);
        self.ticks += 1;
        let arrival = &self.planner.options.arrival;
        let arrived = arrival.reached(
            (state.position - self.request.goal).norm(),
            state.velocity.norm(),
        );
        let limit = (arrival.limit * self.duration_ticks as f64).ceil() as usize;
        state.done = (self.ticks >= self.duration_ticks && arrived) || self.ticks >= limit.max(1);
        Ok(state)
    }

    /// The rest of the pre-planned motion from the current state (local frame), one sample
    /// per tick, to the end of the nominal duration (at least two samples).
    fn ahead(&self) -> Vec<Vector3<f64>> {
        let movement = self.controller.movement();
        let steps = movement
            .steps()
            .max(self.duration_ticks)
            .saturating_sub(self.ticks)
            .max(2);
        self.planner.dmp.continue_local(
            movement,
            *self.controller.local_state(),
            self.ticks,
            steps,
            &NoCoupling,
        )
    }

    /// Decides for the current obstacles from the current state and installs the coupling
    /// and the duration. Obstacles engaged: those within the clearance of the rest of the
    /// pre-planned motion, where the decisions are taken ([`Passing`]).
    fn redecide(&mut self, ahead: &[Vector3<f64>]) -> Result<()> {
        let frame = *self.controller.frame();
        let here = self.controller.local_state().y;
        let local: Vec<Ellipsoid> = self
            .request
            .obstacles
            .iter()
            .map(|e| ellipsoid_to_local(&frame, e))
            .collect();
        let goal = frame.to_local_point(&self.request.goal);
        let engaged_set: Vec<bool> = local
            .iter()
            .map(|e| passes_within(ahead, e, self.request.requested_clearance))
            .collect();
        let passings: Vec<Passing> = local
            .iter()
            .map(|e| match self.planner.options.path_relative {
                true => Passing::along(ahead, &e.center),
                false => Passing::baseline(&e.center),
            })
            .collect();
        let delta = self.request.requested_clearance;
        let mut requested = vec![delta; local.len()];
        let routes = vec![None; local.len()];
        // The refinement of the plan, online: the rest of the motion under the decided terms,
        // up to where it has passed the engaged obstacles, and each engaged obstacle's
        // request corrected by its miss, a few times; the best decisions are kept.
        let rounds = self.planner.options.refinement.min(ONLINE_REFINEMENT);
        let mut best: Option<(f64, Vec<Engaged>, f64, Composition)> = None;
        for round in 0..=rounds {
            let asks = Asks {
                engaged: &engaged_set,
                passings: &passings,
                requested: &requested,
                routes: &routes,
                // An obstacle that appears or moves gets the terms' whole range at once.
                confined: false,
            };
            let engaged = self
                .planner
                .decide(&frame, &self.request, &local, asks, &here)?;
            let (time_scale, coupling) = self.planner.couple(&here, &goal, &engaged)?;
            if engaged.is_empty() || rounds == 0 {
                best = Some((0.0, engaged, time_scale, coupling));
                break;
            }
            let per = self.check(ahead.len(), &engaged, &coupling, &local);
            let score = online_score(&per, delta);
            let kept = per
                .iter()
                .all(|&c| c >= 0.98 * delta && c <= 1.2 * delta + 0.005);
            for (e, c) in engaged.iter().zip(&per) {
                requested[e.index] = (requested[e.index] + delta - c).clamp(
                    0.5 * delta,
                    delta + self.planner.options.tuning.max_correction,
                );
            }
            if best.as_ref().is_none_or(|b| score > b.0) {
                best = Some((score, engaged, time_scale, coupling));
            }
            if kept || round == rounds {
                break;
            }
        }
        let Some((_, engaged, time_scale, coupling)) = best else {
            return Ok(());
        };
        self.install(&frame, &engaged, time_scale, &coupling)
    }

    /// The clearances of the engaged obstacles (`local`, local frame) along the rest of the
    /// motion under `coupling`, up to where it has passed them (of the `ahead` samples).
    fn check(
        &self,
        ahead: usize,
        engaged: &[Engaged],
        coupling: &Composition,
        local: &[Ellipsoid],
    ) -> Vec<f64> {
        let horizon = engaged
            .iter()
            .map(|e| e.passing.sample)
            .max()
            .map_or(ahead, |s| s + s / 4 + PAST_PASSING)
            .min(ahead.saturating_sub(1))
            .max(1);
        let check = self.planner.dmp.continue_local(
            self.controller.movement(),
            *self.controller.local_state(),
            self.ticks,
            horizon,
            coupling,
        );
        engaged
            .iter()
            .map(|e| min_signed_distance(&check, &local[e.index]))
            .collect()
    }

    /// Installs a re-decision: its terms and release, the remaining motion's duration
    /// scaled by `time_scale`, and its summary.
    fn install(
        &mut self,
        frame: &LocalFrame,
        engaged: &[Engaged],
        time_scale: f64,
        coupling: &Composition,
    ) -> Result<()> {
        self.coupling.replace(coupling.terms().iter().copied())?;
        self.coupling.set_release(*coupling.release());
        let remaining = self
            .controller
            .movement()
            .steps()
            .saturating_sub(self.ticks);
        self.duration_ticks = self.ticks + (time_scale * remaining as f64).round() as usize;
        self.decided.clear();
        self.decided.extend(engaged.iter().map(|e| OnlineDecision {
            obstacle: self.ids[e.index],
            ..summary(frame, &self.request.obstacles, e)
        }));
        self.decisions += 1;
        Ok(())
    }
}

/// How well the clearances `per` of the engaged obstacles keep `delta`: a collision is worst,
/// then the shortfall of the smallest, then (a quarter as much) the mean excess.
fn online_score(per: &[f64], delta: f64) -> f64 {
    let worst = per.iter().copied().fold(f64::INFINITY, f64::min);
    let d = delta.max(1e-3);
    if worst <= 0.0 {
        return -1e3 + worst / d;
    }
    let excess = per
        .iter()
        .map(|&c| (c - delta).clamp(0.0, delta))
        .sum::<f64>()
        / per.len() as f64;
    -(delta - worst).max(0.0) / d - 0.25 * excess / d
}

/// Whether the path `points` passes `e` closer than `threshold` (the exact distance only
/// where the bound `|p - c| - lambda_max` allows it, stopping at the first such sample).
fn passes_within(points: &[Vector3<f64>], e: &Ellipsoid, threshold: f64) -> bool {
    let reach = e.semi_axes.max() + threshold;
    points
        .iter()
        .any(|p| (p - e.center).norm() < reach && e.signed_distance(p) < threshold)
}

/// An engaged obstacle's decisions in the world frame.
fn summary(frame: &LocalFrame, obstacles: &[Ellipsoid], e: &Engaged) -> OnlineDecision {
    OnlineDecision {
        obstacle: e.index,
        decided_for: obstacles[e.index],
        route: frame.to_world_vector(&e.route.direction),
        omega: e.route.omega,
        descriptor: e.descriptor,
        parameters: e.coupling.parameters,
        guided: e.coupling.guidance.is_some(),
    }
}

/// The volume a tracked obstacle sweeps while the rest of the pre-planned motion `ahead`
/// (local frame, one sample per `dt` from `now`) passes it: its predicted track's closest
/// approach to the path, and `w = (r + clearance) / v` either side of it (not before now).
/// A still obstacle, or no path ahead, gives the obstacle where it is now.
fn predict(
    track: &Tracked,
    ahead: &[Vector3<f64>],
    frame: &LocalFrame,
    now: f64,
    dt: f64,
    clearance: f64,
) -> Ellipsoid {
    let at = |t: f64| track.ellipsoid.center + track.velocity * (t - track.seen_at);
    let still = track.velocity == Vector3::zeros();
    if still || ahead.len() < 2 {
        return Ellipsoid {
            center: at(now),
            ..track.ellipsoid
        };
    }
    let local_at = |j: usize| frame.to_local_point(&at(now + j as f64 * dt));
    let closest = (0..ahead.len())
        .map(|j| (j, (ahead[j] - local_at(j)).norm_squared()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(j, _)| j);
    let next = (closest + 1).min(ahead.len() - 1);
    let previous = next - 1;
    let speed = ((ahead[next] - ahead[previous]).norm() / dt).max(MIN_PASSING_SPEED);
    let window = (track.ellipsoid.semi_axes.max() + clearance) / speed;
    let passing = now + closest as f64 * dt;
    let from = (passing - window).max(now);
    let until = passing + window;
    let start = Ellipsoid {
        center: at(from),
        ..track.ellipsoid
    };
    swept(&start, &(track.velocity * (until - from)))
}
