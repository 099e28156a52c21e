//! Online avoidance: the planner's decisions fed to the step-wise controller, for obstacles
//! that appear, move or vanish during the motion (Sec. I's motivating example).

use nalgebra::Vector3;

use super::decide::Asks;
use super::metrics::min_signed_distance;
use super::{ParameterPredictor, PlanRequest, Planner, ellipsoid_to_local};
use crate::action::controller::{Controller, State};
use crate::action::coupling::{Composition, NoCoupling};
use crate::action::frame::LocalFrame;
use crate::decision::passing::Passing;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;

/// The planner's decisions fed to the step-wise [`Controller`], for obstacles that appear,
/// move or vanish during the motion.
///
/// [`OnlineAvoidance::update_obstacles`] is called whenever perception has a new estimate; it
/// re-decides (route, section, parameters: steps 1-4 of the module docs, from the current
/// position) only when the obstacle set changed by more than a tolerance, never on every tick.
/// [`OnlineAvoidance::step`] is one control tick and never allocates. The temporal scaling
/// `tau` is decided once, at the start, for the obstacles known then: changing it mid-motion
/// would change the duration under way. The primitive runs at its own pace and the motion is
/// done after `tau T` ([`crate::action::time_scaling`]).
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
        let frame = LocalFrame::new(&request.start, &request.goal)?;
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
        };
        let tau = online.redecide(&frame, &Vector3::zeros())?;
        let params = online.planner.dmp.params();
        online.duration_ticks = (tau * online.planner.dmp.duration() / params.dt).round() as usize;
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

    /// Gives the current obstacles (world frame). Re-decides, from the current position, if
    /// they differ from the last decided ones by more than the tolerance; returns whether it
    /// did. Errors for more obstacles than the capacity, or an obstacle enclosing the
    /// current position (the end-effector is in collision: nothing to avoid any more).
    pub fn update_obstacles(&mut self, obstacles: &[Ellipsoid]) -> Result<bool> {
        if obstacles.len() > self.capacity {
            return Err(Error::invalid(
                "obstacles",
                format!(
                    "{} obstacles exceed the capacity of {}",
                    obstacles.len(),
                    self.capacity
                ),
            ));
        }
        let same = obstacles.len() == self.request.obstacles.len()
            && obstacles.iter().zip(&self.request.obstacles).all(|(a, b)| {
                (a.center - b.center).norm() <= self.tolerance
                    && (a.semi_axes - b.semi_axes).abs().max() <= self.tolerance
                    && (a.rotation - b.rotation).abs().max() <= self.tolerance
            });
        if same {
            return Ok(false);
        }
        let frame = *self.controller.frame();
        let here = self.controller.local_state().y;
        let world_here = frame.to_world_point(&here);
        for (i, e) in obstacles.iter().enumerate() {
            if e.signed_distance(&world_here) <= 0.0 {
                return Err(Error::degenerate(
                    format!("obstacle {i}"),
                    "its unified ellipsoid encloses the current position",
                ));
            }
        }
        self.request.obstacles.clear();
        self.request.obstacles.extend_from_slice(obstacles);
        self.redecide(&frame, &here)?;
        Ok(true)
    }

    /// One control tick (see [`Controller::step`]); never allocates.
    /// The state's `done` marks the end of the motion: arrived at the goal and at rest after
    /// the time-scaled duration `tau T` ([`PlannerOptions::arrival`]), or the time limit.
    ///
    /// [`PlannerOptions::arrival`]: super::PlannerOptions::arrival
    pub fn step(&mut self, measured: Option<(Vector3<f64>, Vector3<f64>)>) -> Result<State> {
        let mut state = self.controller.step(measured, &self.coupling)?;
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

    /// Decides for the current obstacles from `here` (local frame) and installs the coupling.
    /// Obstacles engaged: those within the clearance of the rest of the pre-planned motion
    /// from the current state, where the decisions are taken ([`Passing`]).
    /// Returns the time scaling the decided coupling calls for.
    fn redecide(&mut self, frame: &LocalFrame, here: &Vector3<f64>) -> Result<f64> {
        let local: Vec<Ellipsoid> = self
            .request
            .obstacles
            .iter()
            .map(|e| ellipsoid_to_local(frame, e))
            .collect();
        let goal = frame.to_local_point(&self.request.goal);
        let movement = self.controller.movement();
        let steps = movement
            .steps()
            .max(self.duration_ticks)
            .saturating_sub(self.ticks)
            .max(2);
        let ahead = self.planner.dmp.continue_local(
            movement,
            *self.controller.local_state(),
            self.ticks,
            steps,
            &NoCoupling,
        );
        let engaged_set: Vec<bool> = local
            .iter()
            .map(|e| min_signed_distance(&ahead, e) < self.request.clearance)
            .collect();
        let passings: Vec<Passing> = local
            .iter()
            .map(|e| match self.planner.options.path_relative {
                true => Passing::along(&ahead, &e.center),
                false => Passing::baseline(&e.center),
            })
            .collect();
        let requested = vec![self.request.clearance; local.len()];
        let routes = vec![None; local.len()];
        let asks = Asks {
            engaged: &engaged_set,
            passings: &passings,
            requested: &requested,
            routes: &routes,
        };
        let engaged = self
            .planner
            .decide(frame, &self.request, &local, asks, here)?;
        let (tau, coupling) = self.planner.couple(here, &goal, &engaged)?;
        self.coupling.replace(coupling.terms().iter().copied())?;
        self.decisions += 1;
        Ok(tau)
    }
}
