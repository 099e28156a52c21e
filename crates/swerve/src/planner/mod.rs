//! The whole framework (Fig. 1): obstacles -> decisions -> a modulated DMP.
//!
//! A [`Planner`] turns a [`PlanRequest`] (start, goal, requested clearance `Delta`, the
//! unified system-obstacle ellipsoids, an optional table and workspace) into a [`Plan`]: the
//! pre-planned and the modulated trajectories, and per obstacle its decisions (route,
//! P-plane section `lambda'`, predicted `(alpha, psi, kappa)`) and metrics. [`OnlineAvoidance`]
//! does the same one control tick at a time for obstacles that appear or move.
//!
//! The decisions, in order, for the obstacles the pre-planned path passes closer than
//! `Delta` ("engaged"; the others need no modulation and get none):
//! 1. **Route** (Sec. IV-D): cost rings in the local frame ([`crate::decision::cost_rings::CostRings`]) choose the side
//!    `u` of each obstacle, in order along the baseline.
//! 2. **Descriptor** (Sec. IV-B): the section of the obstacle's ellipsoid by the plane through
//!    its centre spanned by the baseline direction and `u` (the plane the avoidance then acts
//!    in: with the obstacle ahead and the heading deflected towards `u`, it is the P-plane of
//!    eq. 8) gives `lambda' = (lambda'_1, lambda'_2)`, the half-extents along the motion and
//!    across it. A single engaged obstacle whose centre lies off the baseline is described
//!    by its equivalent centred section ([`PlannerOptions::equivalent_section`]).
//! 3. **Parameters** (Sec. IV-C): the regressor chain predicts `(alpha, psi, kappa)` from
//!    `lambda'` and `Delta`.
//! 4. **Coupling** (Sec. III-C): per obstacle the dead-zone-free term (eq. 8) with `u` as its
//!    turn for a heading straight at the centre, plus heading guidance (eq. 9) towards the
//!    detour point when the route is not the side the reactive term would take by itself
//!    (the obstacle's centre lies off the baseline on the other side: Fig. 6b), active until
//!    the system passes the obstacle's centre along the baseline.
//! 5. **Time scaling** (Sec. IV-E): `tau` from the polyline through the detour points, the
//!    obstacles' extreme points along their routes pushed out by the clearance; the movement
//!    is given `tau T` (see [`crate::action::time_scaling`] for why the duration, not the
//!    pace, is scaled).
//!
//! Beyond the paper, [`PlannerOptions::refinement`] closes the loop at plan time: the rollout
//! is cheap (tens of microseconds), so after it each engaged obstacle whose clearance missed
//! `Delta` (by falling short, or by exceeding it by more than a fifth) gets its requested
//! clearance corrected by the miss and its parameters predicted again, a few times (fewer
//! when a round's corrections moved no missed clearance: the clearance barrier, not the
//! learned terms, holds the path there); a
//! collision-free rollout that does not reach the goal (an obstacle near the start
//! or the goal leaves no room for `Delta` there) lowers the requests instead, and gives the
//! later rollouts more time (a detour near the goal is made at the primitive's slow end,
//! which the polyline of the time scaling does not see). The plan that best keeps every
//! clearance and reaches the goal (`refine::score`) is kept. Obstacles the modulated
//! path passes too close join the engaged ones. A route that still leads into an obstacle
//! (eq. 12's ring sees one obstacle at a time, not the neighbours a side leads into) is
//! retried round another side of that obstacle's ring, and a plan that still collides or
//! does not arrive tries all engaged obstacles round one joint side
//! ([`PlannerOptions::route_retries`]).
//! Under the learned terms, the clearance barrier ([`PlannerOptions::barrier`],
//! [`crate::action::coupling::ClearanceBarrier`]) keeps every obstacle and the table at
//! least 0.95 `Delta` away where the predicted parameters fall short. A plan under it that
//! does not arrive is searched again without it, and the better is kept.
//! Away from the obstacles the motion is the demonstrated one: at plan time each engaged
//! obstacle's terms reach no farther than `2 Delta` from it ([`PlannerOptions::reach`],
//! [`crate::action::coupling::Reach`]), and once an obstacle is passed the motion is held to
//! its pre-planned path across the path's tangent ([`PlannerOptions::hold`],
//! [`crate::action::coupling::PathHold`]). A rollout that runs past its goal by more than
//! [`GOAL_LIMIT`] is made again under a plane across its own approach
//! ([`PlannerOptions::goal_plane`], [`crate::action::coupling::GoalPlane`]). Last, every
//! stretch where the pre-planned path is more than `2 Delta` from every obstacle and the
//! rollout strays from it is made the pre-planned motion itself, joined to the rollout
//! inside the band ([`PlannerOptions::rejoin`]).
//! [`PlannerOptions::paper`] is the paper's open-loop method.

mod anytime;
mod closed_loop;
mod decide;
mod guard;
mod metrics;
mod online;
mod refine;
mod rejoin;
mod retries;
mod scale;
#[cfg(test)]
mod tests;

pub use closed_loop::{
    ClosedLoop, ClosedLoopOptions, Execution, Frame, Redecision, Sensor, SimulatedSensor, simulate,
};
pub use decide::{CouplingDecision, Guidance, HEADING_STEP, MIN_DESCRIPTOR, couple};
pub use guard::BarrierOptions;
pub use metrics::{
    NEAR_GOAL, PathBounds, PathMetrics, min_signed_distance, moving_path_metrics, path_metrics,
};
pub use online::{
    GOAL_PLANE_FROM, OnlineAvoidance, OnlineDecision, REFINE_STEPS, Tracked, refine_steps_for,
};
pub use refine::Tuning;

use nalgebra::Vector3;
use serde::Serialize;

use crate::action::coupling::{ClearanceBarrier, GoalPlane, NoCoupling, PathHold};
use crate::action::dmp::{Arrival, Dmp, Motion};
use crate::action::frame::LocalFrame;
use crate::action::trajectory::Trajectory;
use crate::decision::Section;
use crate::decision::cost_rings::{DEFAULT_DIRECTIONS, RouteDecision, TableConstraint, Workspace};
use crate::decision::regressor_chain::{CouplingParameters, RegressorChain};
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::section::PPlaneSection;
use refine::Candidate;
use scale::{Budget, Passings};

/// What predicts the parameters of eq. (8) for a section `lambda'` and a clearance `Delta`
/// (Sec. IV-C). The regressor chain is the paper's; tests and experiments plug in others.
pub trait ParameterPredictor {
    /// `(alpha, psi, kappa)` for the section `lambda'` and the requested clearance.
    fn predict(&self, section: Section, clearance: f64) -> Result<CouplingParameters>;
}

/// `RC(lambda', Delta)`.
impl ParameterPredictor for RegressorChain {
    fn predict(&self, section: Section, clearance: f64) -> Result<CouplingParameters> {
        RegressorChain::predict(self, section, Some(clearance))
    }
}

/// `RC(lambda')`: the chain that ignores the requested clearance.
pub struct SectionOnly<'a>(pub &'a RegressorChain);

impl ParameterPredictor for SectionOnly<'_> {
    fn predict(&self, section: Section, _clearance: f64) -> Result<CouplingParameters> {
        self.0.predict(section, None)
    }
}

/// A request for a plan (world frame): [`PlanRequest::new`], then the builder methods for
/// what there is besides start, goal and clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// Start position.
    pub start: Vector3<f64>,
    /// Goal position.
    pub goal: Vector3<f64>,
    /// Requested clearance `Delta` (m) between the end-effector and every obstacle.
    pub requested_clearance: f64,
    /// The unified system-obstacle ellipsoids (already dilated by the end-effector).
    pub obstacles: Vec<Ellipsoid>,
    /// The table, if any.
    pub table: Option<TableConstraint>,
    /// The workspace, if any.
    pub workspace: Option<Workspace>,
}

impl PlanRequest {
    /// A request from `start` to `goal` keeping `clearance` (`Delta`, m) from every obstacle,
    /// with no obstacles, table or workspace yet. The values are checked when planning.
    pub fn new(start: Vector3<f64>, goal: Vector3<f64>, clearance: f64) -> Self {
        Self {
            start,
            goal,
            requested_clearance: clearance,
            obstacles: Vec::new(),
            table: None,
            workspace: None,
        }
    }

    /// The request with these obstacles (unified system-obstacle ellipsoids, world frame).
    #[must_use]
    pub fn obstacles(mut self, obstacles: Vec<Ellipsoid>) -> Self {
        self.obstacles = obstacles;
        self
    }

    /// The request with a table to keep off.
    #[must_use]
    pub fn table(mut self, table: TableConstraint) -> Self {
        self.table = Some(table);
        self
    }

    /// The request with a workspace to stay in.
    #[must_use]
    pub fn workspace(mut self, workspace: Workspace) -> Self {
        self.workspace = Some(workspace);
        self
    }
}

/// Options of the planner: [`PlannerOptions::default`] or [`PlannerOptions::paper`], then
/// field assignment (the struct is `#[non_exhaustive]`: new options may come).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PlannerOptions {
    /// Directions of each cost ring (default 72).
    pub directions: usize,
    /// Scale the duration by the detour length (Sec. IV-E; default on).
    pub time_scaling: bool,
    /// Plan-time corrections of the requested clearance (0 = the paper's open loop).
    pub refinement: usize,
    /// Engage only obstacles the pre-planned path passes closer than `Delta` (default on);
    /// off engages every obstacle, as the paper's experiments do.
    pub engage_only_needed: bool,
    /// Add heading guidance only where the route differs from the reactive side (default on);
    /// off guides every engaged obstacle towards its route, as the paper's composition does.
    pub guide_only_needed: bool,
    /// Describe a single engaged obstacle by its equivalent centred section (default on): the
    /// section the sweep trained on is centred on the baseline, so an obstacle whose centre
    /// lies off it is described by the centred section with the same top along the route, and
    /// the avoidance term acts on that section's centre. With several engaged obstacles (the
    /// system leaves the baseline at the first detour) and when off: the paper's reading, the
    /// section through each obstacle's own centre, acted on at that centre.
    pub equivalent_section: bool,
    /// Plan-time route retries (default 2; 0 = the paper's one route per obstacle): while the
    /// best rollout still enters an obstacle, that obstacle is passed round another side of
    /// its cost ring (the cheapest direction at least [`Tuning::route_spread`] from the sides tried)
    /// and the refinement runs again. Then, if the plan still collides or ends farther than
    /// [`Tuning::joint_route_convergence`] from the goal, every engaged obstacle is passed round the
    /// one side cheapest for all of them together (the sum of their rings' costs): one ring
    /// at a time, crowded obstacles can get sides that make the path zigzag wide and overshoot
    /// the goal. The best plan is kept.
    pub route_retries: usize,
    /// The refinement's and the retries' tuning.
    pub tuning: Tuning,
    /// Take the decisions where the pre-planned path passes each obstacle, across its
    /// heading there (default on; [`Passing`](crate::decision::passing::Passing)); off takes them across the baseline start ->
    /// goal, as the paper's straight-line experiments do. On a straight line both agree.
    pub path_relative: bool,
    /// When a motion is over: rollouts run past `tau T` until they arrive.
    pub arrival: Arrival,
    /// The clearance barrier under the learned terms (beyond the paper; default on, off in
    /// [`PlannerOptions::paper`]): every obstacle is kept at least [`BarrierOptions::level`]
    /// `Delta` away whatever the predicted parameters do
    /// ([`crate::action::coupling::ClearanceBarrier`]).
    pub barrier: Option<BarrierOptions>,
    /// Release the obstacle terms near the goal, where no engaged obstacle needs them
    /// (beyond the paper; default on, off in [`PlannerOptions::paper`];
    /// [`crate::action::coupling::GoalRelease`]): the motion ends as the primitive does.
    pub goal_release: bool,
    /// Confine each engaged obstacle's terms to its neighbourhood at plan time (beyond the
    /// paper; default [`ReachBand::default`], `near = 1.5` and `far = 2` times `Delta`;
    /// `None` in [`PlannerOptions::paper`]; [`crate::action::coupling::Reach`]): away from
    /// the obstacles the motion is the primitive's. Only under the barrier
    /// ([`PlannerOptions::barrier`]): confined terms act later and harder. Not for an
    /// obstacle within `far` of the start or the goal (the motion is near it there anyway),
    /// and not online, where an obstacle that appears or moves gets the terms' whole range at
    /// once.
    pub reach: Option<ReachBand>,
    /// Hold the motion to its pre-planned path where no confined obstacle's terms need room,
    /// its return across the path this many times as fast as the primitive's own (beyond the
    /// paper; plan time; default [`HOLD_FACTOR`], `None` in [`PlannerOptions::paper`];
    /// [`crate::action::coupling::PathHold`]). Without [`PlannerOptions::reach`] it never
    /// acts: terms that act everywhere leave it no room.
    pub hold: Option<f64>,
    /// Keep a modulated motion from running past its goal: a rollout that passes it by more
    /// than [`GOAL_LIMIT`] along its own approach is made again under a plane across that
    /// approach, [`GOAL_MARGIN`] past the goal, acting within [`GOAL_ZONE`] of the pre-planned
    /// path's length of it (beyond the paper; plan time; default on, off in
    /// [`PlannerOptions::paper`]; [`crate::action::coupling::GoalPlane`]).
    pub goal_plane: bool,
    /// Away from the obstacles, make the plan the pre-planned motion itself: every stretch
    /// where the pre-planned path is more than `2 Delta` from every obstacle and the rollout
    /// strays from it by more than [`REJOIN_STRAY`] is replaced by the pre-planned motion at
    /// the plan's time scale, joined to the rollout inside the band by quintics that keep
    /// the clearance, the table, the workspace and the rollout's peak acceleration (beyond
    /// the paper; plan time; default on, off in [`PlannerOptions::paper`]; module
    /// `planner::rejoin`).
    pub rejoin: bool,
}

pub use rejoin::STRAY as REJOIN_STRAY;

/// How far past the goal (m) the goal plane lies along the motion's approach
/// ([`PlannerOptions::goal_plane`]).
pub const GOAL_MARGIN: f64 = 0.002;

/// How far past the goal (m) along its own approach a modulated motion may go before it is
/// rolled out again under the goal plane ([`PlannerOptions::goal_plane`]).
pub const GOAL_LIMIT: f64 = 0.004;

/// Within what share of the pre-planned path's length of the goal the goal plane acts
/// ([`PlannerOptions::goal_plane`]); the approach is the rollout's, from where it enters that
/// distance for the last time.
pub const GOAL_ZONE: f64 = 0.05;

/// The default [`PlannerOptions::hold`]: across the path, the motion returns 5 times as fast
/// as the primitive's own (on the LASA scenes of `swerve reproduce demonstrations`, the
/// median stray from the obstacle-free rollout is 1.4 cm with 3 and 0.9 cm with 5; a stiffer
/// return follows the demonstration more closely, wiggles at its end included: with 7 the
/// medians per row fell by up to 0.6 cm in 7 rows and rose in 2, the overshoot rose to
/// 5.7 mm and the largest stray to 45 cm; 8 everywhere: per-scene median stray 9.3 -> 7.4 mm,
/// overshoot 18.5 mm, largest stray 47 cm). In 7 of 10 scenes the largest stray is just where
/// the path leaves `2 Delta` of its last obstacle, the tail of the return. Stiffer only there
/// (near an obstacle already passed, blended by `reach (1 - ahead)`): 8 gave a per-scene
/// median of 8.4 mm and a largest stray of 32 cm; 12 gave 7.3 mm, 45 cm and a 14.5 mm
/// overshoot. A stiffer hold shortens the tail but snaps more motions round the far side of a
/// bend; no factor tried meets the 5 mm stray target.
pub const HOLD_FACTOR: f64 = 5.0;

/// Where an obstacle's terms act, in multiples of the requested clearance `Delta`
/// ([`PlannerOptions::reach`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct ReachBand {
    /// Fully within `near Delta` of the obstacle ...
    pub near: f64,
    /// ... and not beyond `far Delta`.
    pub far: f64,
}

impl Default for ReachBand {
    fn default() -> Self {
        Self {
            near: 1.5,
            far: 2.0,
        }
    }
}

impl Default for PlannerOptions {
    fn default() -> Self {
        Self {
            directions: DEFAULT_DIRECTIONS,
            time_scaling: true,
            refinement: 4,
            engage_only_needed: true,
            guide_only_needed: true,
            equivalent_section: true,
            route_retries: 2,
            tuning: Tuning::default(),
            path_relative: true,
            arrival: Arrival::default(),
            barrier: Some(BarrierOptions::default()),
            goal_release: true,
            reach: Some(ReachBand::default()),
            hold: Some(HOLD_FACTOR),
            goal_plane: true,
            rejoin: true,
        }
    }
}

impl PlannerOptions {
    /// The paper's method as published: every obstacle engaged and guided, described by
    /// its section through its centre, decisions across the baseline, no plan-time
    /// refinement or route retries.
    pub fn paper() -> Self {
        Self {
            refinement: 0,
            engage_only_needed: false,
            guide_only_needed: false,
            equivalent_section: false,
            route_retries: 0,
            path_relative: false,
            barrier: None,
            goal_release: false,
            reach: None,
            hold: None,
            goal_plane: false,
            rejoin: false,
            ..Self::default()
        }
    }
}

/// The decisions for one obstacle.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct ObstacleDecision {
    /// The obstacle (world frame).
    pub ellipsoid: Ellipsoid,
    /// Whether the action level modulates the motion for it.
    pub engaged: bool,
    /// The route (local frame), for engaged obstacles.
    pub route: Option<RouteDecision>,
    /// The P-plane section (local frame) whose half-extents are `lambda'`, for engaged
    /// obstacles.
    pub section: Option<PPlaneSection>,
    /// `lambda'` as given to the predictor (the section's, or its equivalent centred
    /// section's: see [`PlannerOptions::equivalent_section`]).
    pub descriptor: Option<Section>,
    /// The clearance asked of the predictor (`Delta`, or its refined value).
    pub requested_clearance: f64,
    /// The predicted parameters, for engaged obstacles.
    pub parameters: Option<CouplingParameters>,
    /// Whether heading guidance was added.
    pub guided: bool,
    /// Minimum signed distance of the modulated path to the obstacle (m).
    pub min_clearance: f64,
    /// Minimum signed distance of the pre-planned path to the obstacle (m).
    pub preplanned_min_clearance: f64,
}

/// A plan: both paths, the decisions and the metrics.
#[derive(Debug, Clone, Serialize)]
#[non_exhaustive]
pub struct Plan {
    /// The local frame of start and goal.
    pub frame: LocalFrame,
    /// The time scale the planner chose: the DMP's temporal factor `tau` of the modulated
    /// rollout (Sec. IV-E), which lasts `time_scale T`.
    pub time_scale: f64,
    /// The requested clearance `Delta` (m).
    pub requested_clearance: f64,
    /// The unmodulated DMP (world frame).
    pub preplanned: Trajectory,
    /// The modulated DMP (world frame).
    pub modulated: Trajectory,
    /// Per obstacle, in the order of the request.
    pub obstacles: Vec<ObstacleDecision>,
    /// Metrics of the pre-planned path.
    pub preplanned_metrics: PathMetrics,
    /// Metrics of the modulated path.
    pub metrics: PathMetrics,
    /// Rollouts made (1 + refinements, and those of the route retries).
    pub rollouts: usize,
    /// Whether the search stopped at [`Tuning::max_rollouts`] with rollouts still to make:
    /// the plan is the best rollout made, not the search's answer, and the verdict fails it.
    pub budget_exhausted: bool,
    /// The table the plan kept off, if any.
    pub table: Option<TableConstraint>,
}

impl Plan {
    /// The local-frame height of the table's surface under the start (for side views), if
    /// there is a table and it is not steeper than ~84 degrees in the local frame.
    pub fn table_height_under_start(&self) -> Option<f64> {
        let t = self.table.as_ref()?;
        let normal = self.frame.to_local_vector(&t.normal);
        let offset = t.normal.dot(self.frame.origin()) + t.offset;
        (normal.z.abs() > 0.1).then(|| -offset / normal.z)
    }
}

/// What every rollout of one plan shares (local frame of the DMP).
pub(crate) struct Setting<'a> {
    frame: LocalFrame,
    request: &'a PlanRequest,
    /// The obstacles.
    local: Vec<Ellipsoid>,
    /// Where the pre-planned path passes each obstacle (found when it is engaged).
    passings: Passings,
    /// The clearance barrier every rollout runs under, if on, guarding every obstacle.
    barrier: Option<ClearanceBarrier>,
    /// Per obstacle, whether it is near the pre-planned path ([`guard::near`]): a rollout's
    /// barrier guards these and the engaged ones, not the far ones.
    near: Vec<bool>,
    /// The pre-planned path every rollout with an engaged obstacle is held to, if on.
    hold: Option<PathHold>,
    /// The plane every rollout with an engaged obstacle does not pass at its goal, if on.
    goal_plane: Option<GoalPlane>,
}

/// The planner: a DMP and a parameter predictor.
///
/// ```
/// use nalgebra::Vector3;
/// use swerve::prelude::*;
///
/// let dmp = Dmp::straight_line(DmpParams::default())?;
/// let chain = RegressorChain::embedded_default()?;
/// let ball = Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.0), Vector3::repeat(0.1))?;
/// let request = PlanRequest::new(Vector3::zeros(), Vector3::x(), 0.1).obstacles(vec![ball]);
/// // The paper's open-loop method, with 36 directions per cost ring.
/// let planner = Planner::new(&dmp, &chain).paper().directions(36);
/// let plan = planner.plan(&request)?;
/// assert_eq!(plan.metrics.collisions, 0);
/// assert!(plan.obstacles[0].engaged);
/// # Ok::<(), swerve::Error>(())
/// ```
pub struct Planner<'a, P: ParameterPredictor + ?Sized> {
    /// The movement primitive.
    pub dmp: &'a Dmp,
    /// The decision level's predictor.
    pub predictor: &'a P,
    /// Options.
    pub options: PlannerOptions,
}

/// `e` expressed in `frame`.
pub fn ellipsoid_to_local(frame: &LocalFrame, e: &Ellipsoid) -> Ellipsoid {
    Ellipsoid {
        center: frame.to_local_point(&e.center),
        semi_axes: e.semi_axes,
        rotation: frame.rotation().transpose() * e.rotation,
    }
}

impl<'a, P: ParameterPredictor + ?Sized> Planner<'a, P> {
    /// A planner of `dmp` with `predictor` (the [`RegressorChain`]) and the default options;
    /// the methods below change them.
    pub fn new(dmp: &'a Dmp, predictor: &'a P) -> Self {
        Self {
            dmp,
            predictor,
            options: PlannerOptions::default(),
        }
    }

    /// The planner with these options.
    #[must_use]
    pub fn options(mut self, options: PlannerOptions) -> Self {
        self.options = options;
        self
    }

    /// The planner with the paper's open-loop method ([`PlannerOptions::paper`]).
    #[must_use]
    pub fn paper(self) -> Self {
        self.options(PlannerOptions::paper())
    }

    /// The planner with `n` plan-time corrections of the requested clearance
    /// ([`PlannerOptions::refinement`]; 0 = open loop).
    #[must_use]
    pub fn refinement(mut self, n: usize) -> Self {
        self.options.refinement = n;
        self
    }

    /// The planner with `n` route retries ([`PlannerOptions::route_retries`]).
    #[must_use]
    pub fn route_retries(mut self, n: usize) -> Self {
        self.options.route_retries = n;
        self
    }

    /// The planner with `n` directions per cost ring ([`PlannerOptions::directions`]).
    #[must_use]
    pub fn directions(mut self, n: usize) -> Self {
        self.options.directions = n;
        self
    }

    /// The planner with the time scaling of Sec. IV-E on or off
    /// ([`PlannerOptions::time_scaling`]).
    #[must_use]
    pub fn time_scaling(mut self, on: bool) -> Self {
        self.options.time_scaling = on;
        self
    }
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// Plans the request.
    ///
    /// Errors: invalid values, start = goal, the start or the goal inside an obstacle.
    pub fn plan(&self, request: &PlanRequest) -> Result<Plan> {
        let frame = self.check(request)?;
        let PlanRequest {
            start,
            goal,
            requested_clearance: clearance,
            ..
        } = *request;
        let local: Vec<Ellipsoid> = request
            .obstacles
            .iter()
            .map(|e| ellipsoid_to_local(&frame, e))
            .collect();
        let preplanned =
            self.dmp
                .rollout_arriving(&start, &goal, 1.0, &NoCoupling, &self.options.arrival)?;
        let local_path: Vec<Vector3<f64>> = preplanned
            .trajectory
            .positions
            .iter()
            .map(|p| frame.to_local_point(p))
            .collect();
        let (preplanned_metrics, pre_per) =
            path_metrics(&preplanned, &request.obstacles, &goal, clearance);
        let near = guard::near(&local_path, &local, clearance);
        let hold = self.hold_for(&local_path)?;
        let goal_plane = self
            .goal_plane_for(
                &local_path,
                &frame.to_local_point(&goal),
                guard::peak_speed(&preplanned.trajectory.velocities),
            )?
            .map(|(plane, _)| plane);
        let passings = Passings::new(local_path, &local, self.options.path_relative);
        let barrier = self.barrier_for(request, &frame, &preplanned.trajectory.velocities)?;
        let setting = Setting {
            frame,
            request,
            local,
            passings,
            barrier,
            near,
            hold,
            goal_plane,
        };
        let mut engaged_set: Vec<bool> = pre_per
            .iter()
            .map(|&c| !self.options.engage_only_needed || c < clearance)
            .collect();
        let no_routes = vec![None; setting.local.len()];
        let mut budget = Budget::new(self.options.tuning.max_rollouts);
        let (first, searched) = self.search(&setting, &mut engaged_set, &no_routes, &mut budget)?;
        let first = first.ok_or_else(|| Error::degenerate("plan", "no rollout was made"))?;
        let (best, retried) = self.retry_routes(&setting, &mut engaged_set, first, &mut budget)?;
        let (mut best, unguarded) =
            self.without_barrier(&setting, &mut engaged_set, best, &mut budget)?;
        // The rollouts measured the obstacles far from them by a bound: the plan kept is
        // measured exactly.
        (best.metrics, best.per) =
            path_metrics(&best.modulated, &request.obstacles, &goal, clearance);
        if self.options.rejoin {
            self.rejoin(&mut best, &preplanned, &preplanned_metrics, request);
        }
        Ok(assemble(
            &frame,
            request,
            preplanned.trajectory,
            preplanned_metrics,
            &pre_per,
            best,
            (searched + retried + unguarded, budget.exhausted()),
        ))
    }
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// `best` (measured exactly) with its stretches away from the obstacles made the
    /// pre-planned motion ([`PlannerOptions::rejoin`]), if that ends as well: arrived if the
    /// rollout did, and within [`REJOIN_STRAY`] of the rollout's or the pre-planned motion's
    /// distance to the goal at `tau T`, whichever is larger.
    fn rejoin(
        &self,
        best: &mut Candidate,
        preplanned: &Motion,
        preplanned_metrics: &PathMetrics,
        request: &PlanRequest,
    ) {
        let limits = rejoin::Limits {
            obstacles: &request.obstacles,
            clearance: request.requested_clearance,
            table: request.table.as_ref(),
            workspace: request.workspace.as_ref(),
            own_clearance: best.metrics.min_clearance,
        };
        // A pre-planned motion that runs past its goal does not end the plan: the rollout's
        // end, kept by the goal plane, does.
        let tail = !(self.options.goal_plane && preplanned_metrics.overshoot > GOAL_LIMIT);
        let timing = rejoin::Timing {
            tau: best.tau,
            nominal: best.tau * self.dmp.duration(),
            arrival: &self.options.arrival,
            goal: &request.goal,
        };
        let Some(motion) = rejoin::rejoin(&best.modulated, preplanned, tail, timing, limits) else {
            return;
        };
        let (metrics, per) = path_metrics(
            &motion,
            &request.obstacles,
            &request.goal,
            request.requested_clearance,
        );
        let own = &best.metrics;
        let kept = own.convergence.max(preplanned_metrics.convergence);
        if metrics.arrived >= own.arrived && metrics.convergence <= kept + REJOIN_STRAY {
            (best.modulated, best.metrics, best.per) = (motion, metrics, per);
        }
    }

    /// The request's values, the planning budget, and the start and goal outside every
    /// obstacle; the local frame of start and goal.
    fn check(&self, request: &PlanRequest) -> Result<LocalFrame> {
        let PlanRequest {
            start,
            goal,
            requested_clearance: clearance,
            ..
        } = *request;
        ensure_finite("start", start.as_slice())?;
        ensure_finite("goal", goal.as_slice())?;
        if !(clearance.is_finite() && clearance >= 0.0) {
            return Err(Error::invalid(
                "requested_clearance",
                format!("must be finite and >= 0, got {clearance}"),
            ));
        }
        let frame = LocalFrame::new(&start, &goal)?;
        if self.options.tuning.max_rollouts == 0 {
            return Err(Error::invalid(
                "planner max_rollouts",
                "the planning budget must allow at least 1 rollout",
            ));
        }
        for (i, e) in request.obstacles.iter().enumerate() {
            // An obstacle whose bounding sphere leaves out start and goal needs no exact test.
            let reach = e.semi_axes.max();
            if (start - e.center).norm() > reach && (goal - e.center).norm() > reach {
                continue;
            }
            if e.signed_distance(&start) <= 0.0 {
                return Err(Error::StartInObstacle { obstacle: i });
            }
            if e.signed_distance(&goal) <= 0.0 {
                return Err(Error::GoalInObstacle { obstacle: i });
            }
        }
        Ok(frame)
    }

    /// A plan under the barrier that does not reach the goal (the barrier held the system
    /// against an obstacle the learned terms would have passed closer) is searched again
    /// without it; the better by [`refine`]'s score is kept (a collision scores worst, so
    /// the barrier's plan stays unless the other is collision-free and arrives).
    fn without_barrier(
        &self,
        setting: &Setting,
        engaged_set: &mut [bool],
        best: Candidate,
        budget: &mut Budget,
    ) -> Result<(Candidate, usize)> {
        let late = best.metrics.convergence > self.options.tuning.convergence_tolerance;
        if setting.barrier.is_none() || !late || budget.exhausted() {
            return Ok((best, 0));
        }
        let unguarded = Setting {
            frame: setting.frame,
            request: setting.request,
            local: setting.local.clone(),
            passings: setting.passings.clone(),
            barrier: None,
            near: setting.near.clone(),
            hold: setting.hold.clone(),
            goal_plane: setting.goal_plane,
        };
        let routes = vec![None; setting.local.len()];
        let (candidate, made) = self.search(&unguarded, engaged_set, &routes, budget)?;
        Ok(match candidate {
            Some(c) if c.score > best.score => (c, made),
            _ => (best, made),
        })
    }

    /// The hold to the pre-planned path `local_path` (local frame), if the options want one.
    fn hold_for(&self, local_path: &[Vector3<f64>]) -> Result<Option<PathHold>> {
        let Some(factor) = self.options.hold else {
            return Ok(None);
        };
        let p = self.dmp.params();
        Ok(Some(PathHold::new(
            local_path, p.alpha_z, p.beta_z, factor,
        )?))
    }

    /// The goal plane for the pre-planned `local_path` (local frame, ending at `local_goal`,
    /// of peak speed `speed`), across its approach until the motion gives its own, and the
    /// path's sample where it enters the plane's radius for the last time, if the options
    /// want one and the path comes from farther than the zone.
    pub(crate) fn goal_plane_for(
        &self,
        local_path: &[Vector3<f64>],
        local_goal: &Vector3<f64>,
        speed: f64,
    ) -> Result<Option<(GoalPlane, usize)>> {
        if !self.options.goal_plane {
            return Ok(None);
        }
        let radius = GOAL_ZONE * crate::geometry::polyline_length(local_path);
        let Some(outside) = local_path
            .iter()
            .rposition(|p| (p - local_goal).norm() > radius)
        else {
            return Ok(None);
        };
        let rate = ClearanceBarrier::rate_for(speed, radius, self.dmp.params().dt)?;
        let approach = local_goal - local_path[outside];
        let plane = GoalPlane::new(*local_goal, approach, GOAL_MARGIN, radius, rate)?;
        Ok(Some((plane, outside + 1)))
    }

    /// The barrier guarding every still obstacle of `request` for a motion with the
    /// pre-planned `velocities`, if the options want one.
    fn barrier_for(
        &self,
        request: &PlanRequest,
        frame: &LocalFrame,
        velocities: &[Vector3<f64>],
    ) -> Result<Option<ClearanceBarrier>> {
        let Some(options) = &self.options.barrier else {
            return Ok(None);
        };
        let dt = self.dmp.params().dt;
        let speed = guard::peak_speed(velocities);
        let delta = request.requested_clearance;
        let mut barrier = options.barrier(request.obstacles.len(), speed, delta, dt)?;
        let still = Vector3::zeros();
        barrier.replace(
            request
                .obstacles
                .iter()
                .map(|e| options.guard(frame, (e, &still), delta, (&request.start, &request.goal))),
        )?;
        let ends = (&request.start, &request.goal);
        barrier.set_floor(request.table.as_ref().map(|t| guard::floor(frame, t, ends)))?;
        Ok(Some(barrier))
    }
}

/// The plan of the chosen candidate.
fn assemble(
    frame: &LocalFrame,
    request: &PlanRequest,
    preplanned: Trajectory,
    preplanned_metrics: PathMetrics,
    pre_per: &[f64],
    best: Candidate,
    (rollouts, budget_exhausted): (usize, bool),
) -> Plan {
    let obstacles = request
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let d = best.engaged.iter().find(|x| x.index == i);
            ObstacleDecision {
                ellipsoid: *e,
                engaged: d.is_some(),
                route: d.map(|d| d.route.clone()),
                section: d.map(|d| d.section),
                descriptor: d.map(|d| d.descriptor),
                requested_clearance: d.map_or(request.requested_clearance, |d| d.requested),
                parameters: d.map(|d| d.coupling.parameters),
                guided: d.is_some_and(|d| d.coupling.guidance.is_some()),
                min_clearance: best.per[i],
                preplanned_min_clearance: pre_per[i],
            }
        })
        .collect();
    Plan {
        frame: *frame,
        time_scale: best.tau,
        requested_clearance: request.requested_clearance,
        preplanned,
        modulated: best.modulated.trajectory,
        obstacles,
        preplanned_metrics,
        metrics: best.metrics,
        rollouts,
        budget_exhausted,
        table: request.table,
    }
}
