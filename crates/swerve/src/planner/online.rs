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
//!   chain, trained on a straight line, predicts weak terms on curved paths without it).
//!   Anytime ([`super::anytime`]): a re-decision installs the chain's decisions at once and
//!   [`OnlineAvoidance::refine`] advances their refinement a bounded slice per call, so that
//!   neither waits for the whole of it beside a 1 kHz tick;
//! - the duration is decided again with the decisions: the remaining nominal duration is
//!   scaled by the time scaling (Sec. IV-E) of the rest of the path through the new detour
//!   points. The primitive runs at its own pace (the duration, not the pace, is scaled:
//!   [`crate::action::time_scaling`]), so a re-decision never makes the velocity jump; the
//!   new terms only change the acceleration.

use nalgebra::Vector3;

use super::anytime::{Asked, Candidate, Refinement, correct, horizon, kept};
use super::decide::{Asks, Engaged};
use super::refine::clearance_score;
use super::{ParameterPredictor, PlanRequest, Planner, ellipsoid_to_local};
use crate::action::controller::{Controller, State};
use crate::action::coupling::{Composition, GoalPlane, NoCoupling};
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

/// Integration steps of the refinement's check rollouts per [`OnlineAvoidance::refine`] call
/// that fit beside a 1 kHz tick (`swerve bench --filter online`: `online_refine_slice_3obs`).
pub const REFINE_STEPS: usize = 100;

/// The refinement slice for ticks of `dt` seconds: the share of the tick that
/// [`REFINE_STEPS`] takes of a 1 kHz one (at least [`REFINE_STEPS`]; 500 steps at the
/// default 200 Hz). A step's cost does not depend on `dt`, and neither, so, does the
/// refinement's duration in seconds.
pub fn refine_steps_for(dt: f64) -> usize {
    let ticks = (dt / 1e-3).max(1.0);
    (REFINE_STEPS as f64 * ticks).round().min(1e9) as usize
}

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
///
/// A re-decision acts at once with the chain's decisions; their refinement (check rollouts
/// of the rest of the motion, the requested clearances corrected by the misses, at most two
/// rounds) is advanced by [`OnlineAvoidance::refine`] in slices, in the time a tick leaves,
/// and replaces them when it finds better ones. At the start ([`OnlineAvoidance::new`]) it
/// is done whole.
///
/// A motion that has avoided an obstacle gets the goal plane
/// ([`super::PlannerOptions::goal_plane`], [`crate::action::coupling::GoalPlane`]) across its
/// own approach at the tick it enters the plane's radius (not before [`GOAL_PLANE_FROM`] of
/// the pre-planned path's entry): it cannot be rolled out again as a plan is, but it knows
/// where it comes from. `swerve reproduce dynamic`: 0.9 mm past the goal at most, 12 mm
/// without it.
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
    /// The last re-decision's refinement, while in progress.
    refinement: Option<Refinement>,
    refinements: usize,
    /// The goal plane ([`super::PlannerOptions::goal_plane`]) to set across the motion's
    /// approach where a modulated motion enters its radius, and the tick from which it may.
    goal_plane: Option<(GoalPlane, usize)>,
    /// Whether any obstacle has been engaged.
    modulated: bool,
}

/// The share of the pre-planned path's last entry into the goal plane's radius from which an
/// online motion may set the plane: a motion that cut a bend arrives early, and a
/// demonstration may pass near its goal earlier (LASA's Angle at 54 % of its samples).
pub const GOAL_PLANE_FROM: f64 = 0.75;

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
            refinement: None,
            refinements: 0,
            goal_plane: None,
            modulated: false,
        };
        online.ids.extend(0..online.request.obstacles.len());
        let ahead = online.ahead();
        let dt = online.planner.dmp.params().dt;
        let speed = ahead
            .windows(2)
            .map(|w| (w[1] - w[0]).norm() / dt)
            .fold(0.0, f64::max);
        let local_goal = *online.controller.movement().goal();
        online.goal_plane = online
            .planner
            .goal_plane_for(&ahead, &local_goal, speed)?
            .map(|(plane, entry)| (plane, (GOAL_PLANE_FROM * entry as f64) as usize));
        if let Some(options) = &online.planner.options.barrier {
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
        // Before the motion starts there is time for the whole refinement.
        while online.refining() {
            online.refine(usize::MAX)?;
        }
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

    /// How many times a refinement installed better decisions than its re-decision's.
    pub fn refinements(&self) -> usize {
        self.refinements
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
        self.set_goal_plane();
        let arrival = &self.planner.options.arrival;
        let arrived = arrival.reached(
            (state.position - self.request.goal).norm(),
            state.velocity.norm(),
        );
        let limit = (arrival.limit * self.duration_ticks as f64).ceil() as usize;
        state.done = (self.ticks >= self.duration_ticks && arrived) || self.ticks >= limit.max(1);
        Ok(state)
    }

    /// Sets the goal plane across the motion's approach once a modulated motion enters its
    /// radius (from [`GOAL_PLANE_FROM`] of the pre-planned path's entry on), once.
    fn set_goal_plane(&mut self) {
        let Some((plane, from)) = self.goal_plane else {
            return;
        };
        let y = self.controller.local_state().y;
        if !self.modulated || self.ticks < from || !plane.within(&y) {
            return;
        }
        if let Ok(across) = plane.across(plane.goal() - y) {
            self.coupling.set_goal_plane(Some(across));
            self.goal_plane = None;
        }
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
    /// and the duration at once; their refinement is left in progress
    /// ([`OnlineAvoidance::refine`]). Obstacles engaged: those within the clearance of the
    /// rest of the pre-planned motion, where the decisions are taken ([`Passing`]).
    fn redecide(&mut self, ahead: &[Vector3<f64>]) -> Result<()> {
        let frame = *self.controller.frame();
        let local: Vec<Ellipsoid> = self
            .request
            .obstacles
            .iter()
            .map(|e| ellipsoid_to_local(&frame, e))
            .collect();
        let delta = self.request.requested_clearance;
        let asked = Asked {
            frame,
            engaged: local
                .iter()
                .map(|e| passes_within(ahead, e, delta))
                .collect(),
            passings: local
                .iter()
                .map(|e| match self.planner.options.path_relative {
                    true => Passing::along(ahead, &e.center),
                    false => Passing::baseline(&e.center),
                })
                .collect(),
            requested: vec![delta; local.len()],
            local,
        };
        let decided = self.decide_for(&asked)?;
        self.install(&frame, &decided.0, decided.1, &decided.2)?;
        self.decisions += 1;
        self.refinement = None;
        let rounds = self.planner.options.refinement.min(ONLINE_REFINEMENT);
        if decided.0.is_empty() || rounds == 0 {
            return Ok(());
        }
        let end = self.ticks + horizon(&decided.0, ahead.len());
        let candidate = Candidate::new(
            decided,
            true,
            *self.controller.local_state(),
            self.ticks,
            &asked.local,
        );
        self.refinement = Some(Refinement {
            asked,
            rounds,
            round: 0,
            end,
            best: f64::NEG_INFINITY,
            candidate,
        });
        Ok(())
    }

    /// Whether the last re-decision's refinement is still in progress.
    pub fn refining(&self) -> bool {
        self.refinement.is_some()
    }

    /// Advances the last re-decision's refinement (see [`OnlineAvoidance`]) by at most
    /// `steps` integration steps of its check rollouts, [`REFINE_STEPS`] being a slice that
    /// fits beside a 1 kHz tick; a round that ends is scored, its requests corrected and the next
    /// round decided. Returns whether better decisions were installed. Call it in the time a
    /// tick leaves, while [`OnlineAvoidance::refining`]; allocates only when a round ends.
    pub fn refine(&mut self, steps: usize) -> Result<bool> {
        let Some(mut r) = self.refinement.take() else {
            return Ok(false);
        };
        let movement = self.controller.movement();
        if !r
            .candidate
            .advance(self.planner.dmp, movement, &r.asked.local, r.end, steps)
        {
            self.refinement = Some(r);
            return Ok(false);
        }
        let delta = self.request.requested_clearance;
        let per = r.candidate.clearances();
        let score = clearance_score(per, delta);
        let done = kept(per, delta) || r.round == r.rounds;
        let max_correction = self.planner.options.tuning.max_correction;
        correct(
            &mut r.asked.requested,
            &r.candidate.engaged,
            per,
            delta,
            max_correction,
        );
        let better = score > r.best;
        if better {
            r.best = score;
        }
        let installed = better && !r.candidate.installed;
        if installed {
            let c = &r.candidate;
            self.install(&r.asked.frame, &c.engaged, c.time_scale, &c.coupling)?;
            self.refinements += 1;
        }
        if done || self.ticks + 1 >= r.end {
            return Ok(installed);
        }
        r.round += 1;
        let decided = self.decide_for(&r.asked)?;
        let state = *self.controller.local_state();
        r.candidate = Candidate::new(decided, false, state, self.ticks, &r.asked.local);
        self.refinement = Some(r);
        Ok(installed)
    }

    /// The decisions for `asked` from the current position, their duration's time scale and
    /// their composition (no barrier: the check sees the learned terms alone).
    fn decide_for(&self, asked: &Asked) -> Result<(Vec<Engaged>, f64, Composition)> {
        let here = self.controller.local_state().y;
        let goal = asked.frame.to_local_point(&self.request.goal);
        let routes = vec![None; asked.local.len()];
        let asks = Asks {
            engaged: &asked.engaged,
            passings: &asked.passings,
            requested: &asked.requested,
            routes: &routes,
            // An obstacle that appears or moves gets the terms' whole range at once.
            confined: false,
        };
        let engaged =
            self.planner
                .decide(&asked.frame, &self.request, &asked.local, asks, &here)?;
        let (time_scale, coupling) = self.planner.couple(&here, &goal, &engaged)?;
        Ok((engaged, time_scale, coupling))
    }

    /// Installs decisions: their terms and release, the remaining motion's duration
    /// scaled by `time_scale`, and their summary.
    fn install(
        &mut self,
        frame: &LocalFrame,
        engaged: &[Engaged],
        time_scale: f64,
        coupling: &Composition,
    ) -> Result<()> {
        self.coupling.replace(coupling.terms().iter().copied())?;
        self.coupling.set_release(*coupling.release());
        self.modulated |= !engaged.is_empty();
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
        Ok(())
    }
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
