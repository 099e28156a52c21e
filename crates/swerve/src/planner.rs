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
//! 1. **Route** (Sec. IV-D): cost rings in the local frame ([`CostRings`]) choose the side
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
//! clearance corrected by the miss and its parameters predicted again, a few times; a
//! collision-free rollout that does not reach the goal (an obstacle near the start
//! or the goal leaves no room for `Delta` there) lowers the requests instead, and gives the
//! later rollouts more time (a detour near the goal is made at the primitive's slow end,
//! which the polyline of the time scaling does not see). The plan that best keeps every
//! clearance and reaches the goal ([`score`]) is kept. Obstacles the modulated
//! path passes too close join the engaged ones. A route that still leads into an obstacle
//! (eq. 12's ring sees one obstacle at a time, not the neighbours a side leads into) is
//! retried round another side of that obstacle's ring, and a plan that still collides or
//! does not arrive tries all engaged obstacles round one joint side
//! ([`PlannerOptions::route_retries`]).
//! [`PlannerOptions::paper`] is the paper's open-loop method.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::action::controller::{Controller, State};
use crate::action::coupling::{
    Composition, DeadZoneFree, HeadingGuidance, NoCoupling, ObstacleCoupling,
};
use crate::action::demonstration::Demonstration;
use crate::action::dmp::{Dmp, DmpParams};
use crate::action::frame::LocalFrame;
use crate::action::time_scaling::time_scaling;
use crate::action::trajectory::Trajectory;
use crate::decision::cost_rings::{
    CostRings, DEFAULT_DIRECTIONS, RouteDecision, TableConstraint, Workspace, angular_distance,
};
use crate::decision::regressor_chain::{CouplingParameters, RegressorChain};
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::fit::{FitOptions, fit_ellipsoid};
use crate::geometry::section::PPlaneSection;
use crate::perception::PinholeIntrinsics;
use crate::perception::dilation::{EndEffectorBox, dilate};
use crate::perception::io::{self, CloudFormat};
use crate::perception::pipeline::{Perception, PerceptionOptions, perceive};
use crate::scene::{ObstacleSpec, Scene};

/// The refinement's tolerance on convergence (m): a rollout ending farther from the goal is
/// scored down, so that a correction never buys clearance with a motion that does not arrive.
pub const CONVERGENCE_TOLERANCE: f64 = 0.02;

/// The largest correction the refinement adds to a requested clearance (m).
pub const MAX_CORRECTION: f64 = 0.1;

/// The factor the refinement scales a request by when a collision-free rollout does not
/// reach the goal...
pub const BACK_OFF: f64 = 0.6;

/// ... down to this fraction of `Delta`.
pub const MIN_REQUEST: f64 = 0.1;

/// The factor the refinement lengthens the time scaling `tau` by after a rollout that does
/// not reach the goal.
pub const MORE_TIME: f64 = 1.2;

/// How far (rad) a retried route's direction lies at least from every side tried before
/// ([`PlannerOptions::route_retries`]): another side, not a nudge of the same one.
pub const ROUTE_SPREAD: f64 = std::f64::consts::FRAC_PI_2;

/// The convergence (m) beyond which a plan with several engaged obstacles also tries the
/// joint route ([`PlannerOptions::route_retries`]): twice [`CONVERGENCE_TOLERANCE`].
pub const JOINT_ROUTE_CONVERGENCE: f64 = 2.0 * CONVERGENCE_TOLERANCE;

/// The smallest section half-extent given to the predictor (the sweep's smallest).
pub const MIN_DESCRIPTOR: f64 = 0.025;

/// The largest heading change per integration step that heading guidance (eq. 9) may ask for,
/// as a fraction of the heading error (see [`Planner`]'s coupling).
pub const HEADING_STEP: f64 = 0.2;

/// What predicts the parameters of eq. (8) for a section `lambda'` and a clearance `Delta`
/// (Sec. IV-C). The regressor chain is the paper's; tests and experiments plug in others.
pub trait ParameterPredictor {
    /// `(alpha, psi, kappa)` for the section half-extents `(lambda'_1, lambda'_2)` and the
    /// requested clearance.
    fn predict(&self, section: (f64, f64), clearance: f64) -> Result<CouplingParameters>;
}

/// `RC(lambda', Delta)`.
impl ParameterPredictor for RegressorChain {
    fn predict(&self, section: (f64, f64), clearance: f64) -> Result<CouplingParameters> {
        RegressorChain::predict(self, section, Some(clearance))
    }
}

/// `RC(lambda')`: the chain that ignores the requested clearance.
pub struct SectionOnly<'a>(pub &'a RegressorChain);

impl ParameterPredictor for SectionOnly<'_> {
    fn predict(&self, section: (f64, f64), _clearance: f64) -> Result<CouplingParameters> {
        self.0.predict(section, None)
    }
}

/// A request for a plan (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// Start position.
    pub start: Vector3<f64>,
    /// Goal position.
    pub goal: Vector3<f64>,
    /// Requested clearance `Delta` (m) between the end-effector and every obstacle.
    pub clearance: f64,
    /// The unified system-obstacle ellipsoids (already dilated by the end-effector).
    pub obstacles: Vec<Ellipsoid>,
    /// The table, if any.
    pub table: Option<TableConstraint>,
    /// The workspace, if any.
    pub workspace: Option<Workspace>,
}

/// Options of the planner.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// its cost ring (the cheapest direction at least [`ROUTE_SPREAD`] from the sides tried)
    /// and the refinement runs again. Then, if the plan still collides or ends farther than
    /// [`JOINT_ROUTE_CONVERGENCE`] from the goal, every engaged obstacle is passed round the
    /// one side cheapest for all of them together (the sum of their rings' costs): one ring
    /// at a time, crowded obstacles can get sides that make the path zigzag wide and overshoot
    /// the goal. The best plan is kept.
    pub route_retries: usize,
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
        }
    }
}

impl PlannerOptions {
    /// The paper's method as published: every obstacle engaged and guided, described by
    /// its section through its centre, no plan-time refinement or route retries.
    pub fn paper() -> Self {
        Self {
            refinement: 0,
            engage_only_needed: false,
            guide_only_needed: false,
            equivalent_section: false,
            route_retries: 0,
            ..Self::default()
        }
    }
}

/// The decisions for one obstacle.
#[derive(Debug, Clone, PartialEq)]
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
    pub descriptor: Option<(f64, f64)>,
    /// The clearance asked of the predictor (`Delta`, or its refined value).
    pub requested_clearance: f64,
    /// The predicted parameters, for engaged obstacles.
    pub parameters: Option<CouplingParameters>,
    /// Whether heading guidance was added.
    pub guided: bool,
    /// Minimum signed distance of the modulated path to the obstacle (m).
    pub clearance: f64,
    /// Minimum signed distance of the pre-planned path to the obstacle (m).
    pub preplanned_clearance: f64,
}

/// Metrics of one path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathMetrics {
    /// Minimum signed distance to any obstacle (m; +inf without obstacles).
    pub clearance: f64,
    /// Distance from the final position to the goal (m).
    pub convergence: f64,
    /// Number of obstacles the path enters (clearance <= 0).
    pub collisions: usize,
    /// Number of obstacles passed closer than the requested clearance.
    pub below_clearance: usize,
    /// Path length (m).
    pub length: f64,
}

/// A plan: both paths, the decisions and the metrics.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The local frame of start and goal.
    pub frame: LocalFrame,
    /// The temporal scaling used.
    pub tau: f64,
    /// The requested clearance.
    pub clearance: f64,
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

/// The planner: a DMP and a parameter predictor.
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

/// The minimum exact signed distance from `points` to `e`. The exact distance is skipped
/// where the lower bound `|p - c| - lambda_max` cannot beat the minimum found so far.
pub fn min_signed_distance(points: &[Vector3<f64>], e: &Ellipsoid) -> f64 {
    let reach = e.semi_axes.max();
    points.iter().fold(f64::INFINITY, |best, p| {
        if (p - e.center).norm() - reach >= best {
            best
        } else {
            best.min(e.signed_distance(p))
        }
    })
}

/// Metrics of `traj` against `obstacles` (world frame).
pub fn path_metrics(
    traj: &Trajectory,
    obstacles: &[Ellipsoid],
    goal: &Vector3<f64>,
    clearance: f64,
) -> (PathMetrics, Vec<f64>) {
    let per: Vec<f64> = obstacles
        .iter()
        .map(|e| min_signed_distance(&traj.positions, e))
        .collect();
    let length = traj
        .positions
        .windows(2)
        .map(|w| (w[1] - w[0]).norm())
        .sum();
    let metrics = PathMetrics {
        clearance: per.iter().copied().fold(f64::INFINITY, f64::min),
        convergence: traj
            .final_position()
            .map_or(f64::INFINITY, |p| (p - goal).norm()),
        collisions: per.iter().filter(|&&c| c <= 0.0).count(),
        below_clearance: per.iter().filter(|&&c| c < clearance).count(),
        length,
    };
    (metrics, per)
}

/// One engaged obstacle's decisions, in the local frame.
#[derive(Debug, Clone)]
struct Engaged {
    index: usize,
    route: RouteDecision,
    section: PPlaneSection,
    /// The centre the avoidance term acts on (local frame).
    centre: Vector3<f64>,
    /// `lambda'` as given to the predictor.
    descriptor: (f64, f64),
    guided: bool,
    guide_from: Vector3<f64>,
    requested: f64,
    parameters: CouplingParameters,
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// Plans the request.
    ///
    /// Errors: invalid values, start = goal, the start or the goal inside an obstacle.
    pub fn plan(&self, request: &PlanRequest) -> Result<Plan> {
        let PlanRequest {
            start,
            goal,
            clearance,
            ..
        } = *request;
        ensure_finite("start", start.as_slice())?;
        ensure_finite("goal", goal.as_slice())?;
        if !(clearance.is_finite() && clearance >= 0.0) {
            return Err(Error::invalid(
                "clearance",
                format!("must be finite and >= 0, got {clearance}"),
            ));
        }
        let frame = LocalFrame::new(&start, &goal)?;
        for (i, e) in request.obstacles.iter().enumerate() {
            if e.signed_distance(&start) <= 0.0 {
                return Err(Error::degenerate(
                    format!("obstacle {i}"),
                    "its unified ellipsoid encloses the start: the end-effector is already in collision",
                ));
            }
            if e.signed_distance(&goal) <= 0.0 {
                return Err(Error::degenerate(
                    format!("obstacle {i}"),
                    "its unified ellipsoid encloses the goal",
                ));
            }
        }
        let local: Vec<Ellipsoid> = request
            .obstacles
            .iter()
            .map(|e| ellipsoid_to_local(&frame, e))
            .collect();
        let preplanned = self.dmp.rollout(&start, &goal, 1.0, &NoCoupling)?;
        let (preplanned_metrics, pre_per) =
            path_metrics(&preplanned, &request.obstacles, &goal, clearance);

        let mut engaged_set: Vec<bool> = pre_per
            .iter()
            .map(|&c| !self.options.engage_only_needed || c < clearance)
            .collect();
        let mut routes: Vec<Option<f64>> = vec![None; local.len()];
        let (mut best, mut rollouts) =
            self.search(&frame, request, &local, &mut engaged_set, &routes)?;
        // Route retries: while the best rollout still enters an obstacle, that obstacle goes
        // round another side of its ring (the cheapest direction at least ROUTE_SPREAD from
        // every side tried), the others keep theirs, and the search runs again.
        let mut tried: Vec<Vec<f64>> = vec![Vec::new(); local.len()];
        for _ in 0..self.options.route_retries {
            let mut changed = false;
            for e in best.engaged.iter().filter(|e| best.per[e.index] <= 0.0) {
                if !tried[e.index].contains(&e.route.omega) {
                    tried[e.index].push(e.route.omega);
                }
                if let Some(omega) = another_side(&e.route, &tried[e.index]) {
                    routes[e.index] = Some(omega);
                    tried[e.index].push(omega);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            let (candidate, made) =
                self.search(&frame, request, &local, &mut engaged_set, &routes)?;
            rollouts += made;
            if candidate.score > best.score {
                best = candidate;
            }
            if best.per.iter().all(|&c| c > 0.0) {
                break;
            }
        }
        // The joint route: a plan that still collides or stops short of the goal tries every
        // engaged obstacle round the one side that is cheapest for all of them together.
        let unsatisfied = best.per.iter().any(|&c| c <= 0.0)
            || best.metrics.convergence > JOINT_ROUTE_CONVERGENCE;
        let joint = (self.options.route_retries > 0 && unsatisfied && best.engaged.len() > 1)
            .then(|| joint_route(&best.engaged))
            .flatten();
        if let Some(omega) = joint {
            let mut routes = vec![None; local.len()];
            for e in &best.engaged {
                routes[e.index] = Some(omega);
            }
            let (candidate, made) =
                self.search(&frame, request, &local, &mut engaged_set, &routes)?;
            rollouts += made;
            if candidate.score > best.score {
                best = candidate;
            }
        }
        Ok(assemble(
            &frame,
            request,
            preplanned,
            preplanned_metrics,
            &pre_per,
            best,
            rollouts,
        ))
    }

    /// The refinement loop of the module docs (`1 + refinement` rollouts at most per round of
    /// engagement) for the routes `routes` (per obstacle, a ring direction `omega` to take
    /// instead of the ring's choice), the obstacles the rollouts pass too close joining
    /// `engaged_set`. Returns the best candidate and the rollouts made.
    fn search(
        &self,
        frame: &LocalFrame,
        request: &PlanRequest,
        local: &[Ellipsoid],
        engaged_set: &mut [bool],
        routes: &[Option<f64>],
    ) -> Result<(Candidate, usize)> {
        let PlanRequest {
            start,
            goal,
            clearance,
            ..
        } = request;
        let clearance = *clearance;
        let mut best: Option<Candidate> = None;
        let mut rollouts = 0;
        let mut requested: Vec<f64> = vec![clearance; local.len()];
        let mut tau_floor = 0.0f64;
        // Outer loop: obstacles the modulated path passes too close join the engaged set;
        // inner loop: refinement of the requested clearances.
        for _ in 0..=local.len() {
            let mut newly_engaged = false;
            for _ in 0..=self.options.refinement {
                let asks = Asks {
                    engaged: engaged_set,
                    requested: &requested,
                    routes,
                };
                let engaged = self.decide(frame, request, local, asks, &Vector3::zeros())?;
                let (tau, coupling) = self.couple(frame, goal, &engaged)?;
                let tau = tau.max(tau_floor);
                let modulated = self.dmp.rollout_time_scaled(start, goal, tau, &coupling)?;
                rollouts += 1;
                let (metrics, per) = path_metrics(&modulated, &request.obstacles, goal, clearance);
                let score = score(&per, clearance, metrics.convergence);
                let better = best.as_ref().is_none_or(|b| score > b.score);
                // Kept: every clearance at least (about) Delta, the engaged ones not much more
                // (a wide detour costs length and convergence), and the goal reached.
                let satisfied = per.iter().all(|&c| c >= clearance * 0.98)
                    && engaged
                        .iter()
                        .all(|e| per[e.index] <= clearance * 1.2 + 0.005)
                    && metrics.convergence <= CONVERGENCE_TOLERANCE;
                for (i, &c) in per.iter().enumerate() {
                    if !engaged_set[i] && c < clearance {
                        engaged_set[i] = true;
                        newly_engaged = true;
                    }
                }
                let stop = satisfied || newly_engaged;
                if !stop {
                    if self.options.time_scaling && metrics.convergence > CONVERGENCE_TOLERANCE {
                        // Not arrived: the next rollouts get more time (a detour close to the goal
                        // is made at the primitive's slow end, which the polyline of Sec. IV-E
                        // does not see).
                        tau_floor = tau_floor.max(tau * MORE_TIME);
                    }
                    let free = per.iter().all(|&c| c > 0.0);
                    for e in &engaged {
                        requested[e.index] = if free && metrics.convergence > CONVERGENCE_TOLERANCE
                        {
                            // Collision-free but the goal is not reached: an obstacle near the
                            // start or the goal leaves no room for `Delta` there, so ask for
                            // less (the score weighs the shortfall against arriving).
                            (requested[e.index] * BACK_OFF).max(MIN_REQUEST * clearance)
                        } else {
                            // Correct each engaged obstacle's request by its miss.
                            let miss = clearance - per[e.index];
                            (requested[e.index] + miss)
                                .clamp(0.5 * clearance, clearance + MAX_CORRECTION)
                        };
                    }
                }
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
            if !newly_engaged {
                break;
            }
        }
        let best = best.ok_or_else(|| Error::degenerate("plan", "no rollout was made"))?;
        Ok((best, rollouts))
    }

    /// Steps 1-3 of the module docs for the engaged obstacles.
    fn decide(
        &self,
        frame: &LocalFrame,
        request: &PlanRequest,
        local: &[Ellipsoid],
        asks: Asks,
        from: &Vector3<f64>,
    ) -> Result<Vec<Engaged>> {
        let indices: Vec<usize> = (0..local.len()).filter(|&i| asks.engaged[i]).collect();
        let chosen: Vec<Ellipsoid> = indices.iter().map(|&i| local[i]).collect();
        let rings = CostRings {
            directions: self.options.directions,
            table: request.table,
            workspace: request.workspace,
            local_to_world: local_to_world(frame),
        };
        let goal_local = frame.to_local_point(&request.goal);
        let mut routes = rings.decide(&chosen, from, &goal_local, request.clearance)?;
        for (route, &index) in routes.iter_mut().zip(&indices) {
            if let Some(omega) = asks.routes[index] {
                route.take(omega);
            }
        }
        // The polyline of guidance runs through the detours in order along the baseline.
        let mut order: Vec<usize> = (0..chosen.len()).collect();
        order.sort_by(|&a, &b| {
            chosen[a]
                .center
                .x
                .total_cmp(&chosen[b].center.x)
                .then(a.cmp(&b))
        });
        let mut guide_from = vec![Vector3::zeros(); chosen.len()];
        let mut previous = *from;
        for &k in &order {
            guide_from[k] = previous;
            previous = routes[k].detour;
        }
        // The equivalent centred section stands on the baseline, which the system follows
        // only up to its first detour: with several engaged obstacles each is acted on at its
        // own centre.
        let single = indices.len() == 1;
        indices
            .iter()
            .zip(routes)
            .enumerate()
            .map(|(k, (&index, route))| {
                let e = local[index];
                let u = route.direction;
                // Seen from a point on the line through the centre along the baseline, heading
                // along it: the plane is spanned by the baseline direction and the route.
                let x = Vector3::x();
                let cut = PPlaneSection::new(&e, &(e.center - x), &x, &x, &u)?;
                let (centre, descriptor) = if self.options.equivalent_section && single {
                    // The sweep's obstacle is centred on the baseline; this one's top along
                    // the route stands `height` above it. The equivalent centred section has
                    // the same length and the same top, and the avoidance acts on its centre.
                    let height = cut.lambda.y + e.center.dot(&u);
                    let centre = Vector3::new(e.center.x, 0.0, 0.0);
                    let descriptor = (cut.lambda.x, height.max(MIN_DESCRIPTOR));
                    (centre, descriptor)
                } else {
                    (e.center, (cut.lambda.x, cut.lambda.y))
                };
                let parameters = self.predictor.predict(descriptor, asks.requested[index])?;
                // The side the avoidance term takes by itself, coming from the previous
                // decision point: away from the centre it acts on.
                let across = centre - guide_from[k];
                let across = across - x * across.x;
                let reactive = if across.norm() > 1e-9 {
                    -across.normalize()
                } else {
                    u
                };
                let guided = !self.options.guide_only_needed
                    || reactive.dot(&u) < std::f64::consts::FRAC_1_SQRT_2;
                Ok(Engaged {
                    index,
                    route,
                    section: cut,
                    centre,
                    descriptor,
                    guided,
                    guide_from: guide_from[k],
                    requested: asks.requested[index],
                    parameters,
                })
            })
            .collect()
    }

    /// Steps 4-5: the composition of coupling terms (local frame) and `tau`.
    fn couple(
        &self,
        frame: &LocalFrame,
        goal: &Vector3<f64>,
        engaged: &[Engaged],
    ) -> Result<(f64, Composition)> {
        let tau = if self.options.time_scaling && !engaged.is_empty() {
            let mut detours: Vec<Vector3<f64>> = engaged.iter().map(|e| e.route.detour).collect();
            detours.sort_by(|a, b| a.x.total_cmp(&b.x));
            let world: Vec<Vector3<f64>> =
                detours.iter().map(|p| frame.to_world_point(p)).collect();
            time_scaling(frame.origin(), goal, &world)?
        } else {
            1.0
        };
        // Eq. (9) turns the heading at the rate alpha w(d) (rad/s per rad of error; the
        // primitive runs at its own pace, tau = 1); the integrator's step resolves that only
        // while alpha w dt stays well below 1, and the alphas of eq. (8) are far larger (the
        // sweep's). The guidance gain is capped at HEADING_STEP / dt: the heading still
        // settles within a few steps, without the overshoot (and the energy the explicit step
        // would inject) of a larger gain.
        let guidance_cap = HEADING_STEP / self.dmp.params().dt;
        let mut coupling = Composition::with_capacity(engaged.len());
        for e in engaged {
            let CouplingParameters { alpha, psi, kappa } = e.parameters;
            let mut avoidance = DeadZoneFree::new(e.centre, alpha, psi, kappa)?;
            avoidance.set_guidance_direction(Some(e.route.direction))?;
            let guidance = if e.guided {
                let heading = e.route.detour - e.guide_from;
                let mut g =
                    HeadingGuidance::new(e.centre, heading, alpha.min(guidance_cap), kappa)?;
                g.set_active_until_x(Some(e.centre.x))?;
                Some(g)
            } else {
                None
            };
            coupling.push(ObstacleCoupling {
                avoidance,
                guidance,
            })?;
        }
        Ok((tau, coupling))
    }
}

/// The cheapest direction `omega` of `route`'s ring at least [`ROUTE_SPREAD`] from every
/// side in `tried` (a route retry), if any is left.
fn another_side(route: &RouteDecision, tried: &[f64]) -> Option<f64> {
    route
        .ring
        .iter()
        .filter(|c| {
            tried
                .iter()
                .all(|&t| angular_distance(c.omega, t) >= ROUTE_SPREAD - 1e-9)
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

/// What the planner asks of each obstacle (indexed like the request's obstacles) when it
/// decides.
#[derive(Clone, Copy)]
struct Asks<'a> {
    /// Whether the obstacle is engaged.
    engaged: &'a [bool],
    /// The clearance asked of the predictor (`Delta`, or its refined value).
    requested: &'a [f64],
    /// A ring direction `omega` to take instead of the ring's choice (a route retry).
    routes: &'a [Option<f64>],
}

/// The best rollout of a plan's loop, with what made it.
struct Candidate {
    tau: f64,
    modulated: Trajectory,
    metrics: PathMetrics,
    per: Vec<f64>,
    engaged: Vec<Engaged>,
    score: f64,
}

/// The plan of the chosen candidate.
fn assemble(
    frame: &LocalFrame,
    request: &PlanRequest,
    preplanned: Trajectory,
    preplanned_metrics: PathMetrics,
    pre_per: &[f64],
    best: Candidate,
    rollouts: usize,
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
                requested_clearance: d.map_or(request.clearance, |d| d.requested),
                parameters: d.map(|d| d.parameters),
                guided: d.is_some_and(|d| d.guided),
                clearance: best.per[i],
                preplanned_clearance: pre_per[i],
            }
        })
        .collect();
    Plan {
        frame: *frame,
        tau: best.tau,
        clearance: request.clearance,
        preplanned,
        modulated: best.modulated,
        obstacles,
        preplanned_metrics,
        metrics: best.metrics,
        rollouts,
        table: request.table,
    }
}

/// The local frame's pose as an isometry.
fn local_to_world(frame: &LocalFrame) -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_matrix(frame.rotation());
    Isometry3::from_parts(Translation3::from(*frame.origin()), rotation)
}

/// How well a rollout keeps `Delta` and reaches the goal: a collision is worst; otherwise
/// the shortfall of the smallest clearance below `Delta` and the convergence beyond
/// [`CONVERGENCE_TOLERANCE`] are penalised, each relative to its tolerance (so a path that
/// keeps `Delta` but stops short of the goal can lose to one that gives up a little clearance
/// and arrives), and, with a quarter of that weight, the clearances' mean excess over
/// `Delta` (a wide detour costs length). Continuous in all three.
fn score(per: &[f64], clearance: f64, convergence: f64) -> f64 {
    let worst = per.iter().copied().fold(f64::INFINITY, f64::min);
    let delta = clearance.max(1e-3);
    if worst <= 0.0 {
        return -1e3 + worst / delta;
    }
    let late = (convergence - CONVERGENCE_TOLERANCE).max(0.0) / CONVERGENCE_TOLERANCE;
    if !worst.is_finite() {
        return -late;
    }
    let shortfall = (clearance - worst).max(0.0) / delta;
    let excess = per
        .iter()
        .map(|&c| (c - clearance).clamp(0.0, clearance))
        .sum::<f64>()
        / (per.len() as f64 * delta);
    -shortfall - EXCESS_WEIGHT * excess - late
}

/// The weight of the clearances' excess over `Delta` in [`score`], relative to a shortfall.
const EXCESS_WEIGHT: f64 = 0.25;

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
    /// The state's `done` marks the end of the time-scaled duration `tau T`.
    pub fn step(&mut self, measured: Option<(Vector3<f64>, Vector3<f64>)>) -> Result<State> {
        let mut state = self.controller.step(measured, &self.coupling)?;
        self.ticks += 1;
        state.done = self.ticks >= self.duration_ticks;
        Ok(state)
    }

    /// Decides for the current obstacles from `here` (local frame) and installs the coupling.
    /// Obstacles engaged: those within the clearance of the straight remainder `here -> goal`.
    /// Returns the time scaling the decided coupling calls for.
    fn redecide(&mut self, frame: &LocalFrame, here: &Vector3<f64>) -> Result<f64> {
        let local: Vec<Ellipsoid> = self
            .request
            .obstacles
            .iter()
            .map(|e| ellipsoid_to_local(frame, e))
            .collect();
        let goal = frame.to_local_point(&self.request.goal);
        let ahead: Vec<Vector3<f64>> = (0..=64)
            .map(|i| here + (goal - here) * (i as f64 / 64.0))
            .collect();
        let engaged_set: Vec<bool> = local
            .iter()
            .map(|e| min_signed_distance(&ahead, e) < self.request.clearance)
            .collect();
        let requested = vec![self.request.clearance; local.len()];
        let routes = vec![None; local.len()];
        let asks = Asks {
            engaged: &engaged_set,
            requested: &requested,
            routes: &routes,
        };
        let engaged = self
            .planner
            .decide(frame, &self.request, &local, asks, here)?;
        let (tau, coupling) = self.planner.couple(frame, &self.request.goal, &engaged)?;
        self.coupling.replace(coupling.terms().iter().copied())?;
        self.decisions += 1;
        Ok(tau)
    }
}

/// A scene file made concrete: its DMP, the request with every obstacle as a unified
/// system-obstacle ellipsoid, and what perception saw on the way.
#[derive(Debug, Clone)]
pub struct SceneWorld {
    /// The movement primitive (the demonstration's, or a straight line).
    pub dmp: Dmp,
    /// The request.
    pub request: PlanRequest,
    /// One perception per cloud obstacle and per depth frame, in the scene's order.
    pub perceptions: Vec<Perception>,
}

/// The unified system-obstacle ellipsoid of an ellipsoidal obstacle (Sec. IV-B): its surface,
/// dilated by the end-effector's box, fitted again, exactly as a perceived cloud is.
pub fn dilate_ellipsoid(e: &Ellipsoid, end_effector: &EndEffectorBox) -> Result<Ellipsoid> {
    let voxel = (e.semi_axes.min() / 10.0).clamp(1e-3, 5e-3);
    let dilated = dilate(&e.surface_samples(2000), end_effector, voxel)?;
    Ok(fit_ellipsoid(&dilated, &FitOptions::default())?.ellipsoid)
}

impl SceneWorld {
    /// Loads the scene's demonstration, perceives its clouds and depth frame, dilates its
    /// ellipsoids by the end-effector's box (when it gives one) and assembles the request.
    ///
    /// The table is the scene's, else the depth frame's; the end-effector's half-height is
    /// its margin.
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        scene.validate()?;
        let mut params = DmpParams::default();
        if let Some(dt) = scene.dt {
            params.dt = dt;
        }
        let dmp = match &scene.demonstration {
            Some(p) => Dmp::learn(&Demonstration::read_csv(scene.resolve(p))?, params)?,
            None => Dmp::straight_line(params)?,
        };
        let end_effector = scene
            .end_effector
            .map(|e| EndEffectorBox::axis_aligned(e.half_extents()));
        let margin = end_effector.map_or(0.0, |b| b.half_extents.z);
        let mut obstacles = Vec::new();
        let mut perceptions = Vec::new();
        let options = |camera_pose, detect_table| {
            let mut o = PerceptionOptions {
                camera_pose,
                ..PerceptionOptions::default()
            };
            o.end_effector =
                end_effector.unwrap_or_else(|| EndEffectorBox::axis_aligned(Vector3::zeros()));
            o.segmentation.detect_table = detect_table;
            o
        };
        for (i, spec) in scene.obstacles.iter().enumerate() {
            match spec {
                ObstacleSpec::Ellipsoid {
                    center,
                    semi_axes,
                    rotation,
                } => {
                    let r = match rotation {
                        Some(r) => r.matrix(&format!("obstacles[{i}].rotation"))?,
                        None => nalgebra::Matrix3::identity(),
                    };
                    let e = Ellipsoid::new(Vector3::from(*center), Vector3::from(*semi_axes), r)?;
                    obstacles.push(match &end_effector {
                        Some(b) => dilate_ellipsoid(&e, b)?,
                        None => e,
                    });
                }
                ObstacleSpec::Cloud { path, format } => {
                    let path = scene.resolve(path);
                    let cloud = match format.as_deref().map(str::to_ascii_lowercase).as_deref() {
                        None => io::read_path(&path, &PinholeIntrinsics::default())?,
                        Some(f) => {
                            let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
                            let format = match f {
                                "pcd" => CloudFormat::Pcd,
                                "ply" => CloudFormat::Ply,
                                _ => CloudFormat::Xyz,
                            };
                            io::read_bytes(&bytes, format, &PinholeIntrinsics::default())?
                        }
                    };
                    let seen = perceive(&cloud, &options(None, false))?;
                    if seen.obstacles.is_empty() {
                        return Err(Error::degenerate(
                            format!("obstacles[{i}]"),
                            format!("no object found in the cloud {}", path.display()),
                        ));
                    }
                    obstacles.extend(seen.obstacles.iter().map(|o| o.ellipsoid));
                    perceptions.push(seen);
                }
            }
        }
        let mut table = match &scene.table {
            Some(t) => Some(TableConstraint::new(
                Vector3::from(t.normal),
                t.offset,
                margin,
            )?),
            None => None,
        };
        if let Some(d) = &scene.depth {
            let path = scene.resolve(&d.path);
            let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
            let cloud = io::depth::read_png(&bytes, &d.intrinsics)?;
            let rotation = match &d.camera_pose.rotation {
                Some(r) => r.matrix("depth.camera_pose.rotation")?,
                None => nalgebra::Matrix3::identity(),
            };
            let pose = Isometry3::from_parts(
                Translation3::from(Vector3::from(d.camera_pose.position)),
                UnitQuaternion::from_matrix(&rotation),
            );
            let seen = perceive(&cloud, &options(Some(pose), true))?;
            obstacles.extend(seen.obstacles.iter().map(|o| o.ellipsoid));
            if table.is_none()
                && let Some(t) = &seen.table
            {
                table = Some(TableConstraint::new(t.normal, t.offset, margin)?);
            }
            perceptions.push(seen);
        }
        let request = PlanRequest {
            start: Vector3::from(scene.start),
            goal: Vector3::from(scene.goal),
            clearance: scene.clearance,
            obstacles,
            table,
            workspace: scene.workspace,
        };
        Ok(Self {
            dmp,
            request,
            perceptions,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};

    /// A hand-set parameter table: strong enough for clearances of ~0.1-0.2 m round
    /// obstacles of ~0.1 m on a 1 m baseline.
    struct Fixed;
    impl ParameterPredictor for Fixed {
        fn predict(&self, _section: (f64, f64), _clearance: f64) -> Result<CouplingParameters> {
            Ok(CouplingParameters {
                alpha: 1000.0,
                psi: 1.0,
                kappa: 30.0,
            })
        }
    }

    fn sphere(c: [f64; 3], r: f64) -> Ellipsoid {
        Ellipsoid::sphere(Vector3::from(c), r).unwrap()
    }

    fn request(obstacles: Vec<Ellipsoid>) -> PlanRequest {
        PlanRequest {
            start: Vector3::zeros(),
            goal: Vector3::new(1.0, 0.0, 0.0),
            clearance: 0.15,
            obstacles,
            table: None,
            workspace: None,
        }
    }

    #[test]
    fn plan_avoids_an_obstacle_on_the_baseline() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions {
                refinement: 0,
                ..Default::default()
            },
        };
        let plan = planner
            .plan(&request(vec![sphere([0.5, 0.0, 0.0], 0.1)]))
            .unwrap();
        assert_eq!(plan.preplanned_metrics.collisions, 1);
        assert_eq!(plan.metrics.collisions, 0);
        assert!(plan.metrics.clearance > 0.1, "{}", plan.metrics.clearance);
        assert!(
            plan.metrics.convergence < 0.03,
            "{}",
            plan.metrics.convergence
        );
        assert!(plan.tau > 1.0);
        let o = &plan.obstacles[0];
        assert!(o.engaged && !o.guided);
        let l = o.section.unwrap().lambda;
        let (l1, l2) = (l.x, l.y);
        assert!((l1 - 0.1).abs() < 1e-12 && (l2 - 0.1).abs() < 1e-12);
        // tau through the detour over the sphere's top, (0.5, 0, 0.1 + 0.15):
        // 2 sqrt(0.25 + 0.25^2); the movement is given tau T.
        assert!(
            (plan.tau - 2.0 * 0.3125f64.sqrt()).abs() < 1e-12,
            "{}",
            plan.tau
        );
        let steps = (plan.tau * dmp.duration() / dmp.params().dt).round() as usize;
        assert_eq!(plan.modulated.len(), steps + 1);
        // Nothing around: it goes over (the tie-break of the cost rings).
        let highest = plan
            .modulated
            .positions
            .iter()
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(highest > 0.2, "{highest}");
    }

    /// An obstacle ending 0.09 m before the goal, too close for `Delta = 0.15` to hold: the
    /// paper's open-loop plan keeps the clearance and stops far from the goal; the refinement
    /// lowers the request until the motion arrives, still collision-free.
    #[test]
    fn the_refinement_gives_up_clearance_rather_than_the_goal() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let chain = RegressorChain::embedded_default().unwrap();
        let e = Ellipsoid::new(
            Vector3::new(1.24, -0.13, 0.05),
            Vector3::new(0.174, 0.236, 0.174),
            Matrix3::identity(),
        )
        .unwrap();
        let request = PlanRequest {
            goal: Vector3::new(1.5, 0.0, 0.0),
            ..request(vec![e])
        };
        let plan = |options| {
            Planner {
                dmp: &dmp,
                predictor: &chain,
                options,
            }
            .plan(&request)
            .unwrap()
        };
        let paper = plan(PlannerOptions::paper());
        let refined = plan(PlannerOptions::default());
        assert!(paper.metrics.convergence > 0.1, "{:?}", paper.metrics);
        assert_eq!(refined.metrics.collisions, 0);
        assert!(
            refined.metrics.convergence <= 1.5 * CONVERGENCE_TOLERANCE,
            "{:?}",
            refined.metrics
        );
        assert!(
            refined.metrics.clearance > 0.08 && refined.metrics.clearance < 0.15,
            "{:?}",
            refined.metrics
        );
        assert!(refined.obstacles[0].requested_clearance < 0.15);
    }

    #[test]
    fn an_obstacle_the_path_already_clears_is_not_engaged() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions::default(),
        };
        let plan = planner
            .plan(&request(vec![sphere([0.5, 0.4, 0.0], 0.1)]))
            .unwrap();
        assert!(!plan.obstacles[0].engaged);
        assert_eq!(plan.tau, 1.0);
        let pre = &plan.preplanned.positions;
        assert!(
            plan.modulated
                .positions
                .iter()
                .zip(pre)
                .all(|(a, b)| (a - b).norm() < 1e-12)
        );
        // The paper's method engages it anyway.
        let paper = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions::paper(),
        };
        assert!(
            paper
                .plan(&request(vec![sphere([0.5, 0.4, 0.0], 0.1)]))
                .unwrap()
                .obstacles[0]
                .engaged
        );
    }

    #[test]
    fn turned_and_translated_scenes_give_turned_and_translated_plans() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions::default(),
        };
        let base = request(vec![
            Ellipsoid::new(
                Vector3::new(0.4, 0.03, 0.02),
                Vector3::new(0.1, 0.07, 0.05),
                Rotation3::from_euler_angles(0.3, 0.2, 0.1).into_inner(),
            )
            .unwrap(),
        ]);
        let a = planner.plan(&base).unwrap();
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.1).into_inner();
        let shift = Vector3::new(0.3, -0.7, 0.25);
        let map = |p: &Vector3<f64>| turn * p + shift;
        let moved = PlanRequest {
            start: map(&base.start),
            goal: map(&base.goal),
            obstacles: base
                .obstacles
                .iter()
                .map(|e| Ellipsoid {
                    center: map(&e.center),
                    rotation: turn * e.rotation,
                    ..*e
                })
                .collect(),
            ..base.clone()
        };
        let b = planner.plan(&moved).unwrap();
        assert_eq!(a.modulated.len(), b.modulated.len());
        let worst = a
            .modulated
            .positions
            .iter()
            .zip(&b.modulated.positions)
            .map(|(p, q)| (map(p) - q).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "worst deviation {worst}");
        assert!((a.metrics.clearance - b.metrics.clearance).abs() < 1e-9);
        // A start-goal line that is not horizontal.
        let tilted = PlanRequest {
            goal: Vector3::new(0.8, 0.2, 0.55),
            obstacles: vec![sphere([0.4, 0.1, 0.27], 0.08)],
            ..base.clone()
        };
        let c = planner.plan(&tilted).unwrap();
        assert_eq!(c.metrics.collisions, 0);
        assert!(c.metrics.convergence < 0.03);
        let _ = Matrix3::<f64>::identity();
    }

    #[test]
    fn online_avoidance_reacts_to_an_obstacle_that_moves_into_the_path() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions::default(),
        };
        // At first the obstacle is well off the path: nothing to avoid.
        let off = sphere([0.6, 0.6, 0.0], 0.1);
        let on = sphere([0.6, 0.02, 0.0], 0.1);
        let mut online = OnlineAvoidance::new(planner, request(vec![off]), 4, 0.005).unwrap();
        assert_eq!(online.coupling().len(), 0);
        let mut positions = Vec::new();
        let mut redecisions = 0;
        loop {
            let t = online.controller().time();
            // It slides into the path between t = 0.3 s and 0.5 s; perception reports it
            // every tick, with sub-tolerance jitter once it stopped.
            let s = ((t - 0.3) / 0.2).clamp(0.0, 1.0);
            let jitter = 0.001 * (t * 40.0).sin();
            let e = Ellipsoid {
                center: off.center + (on.center - off.center) * s + Vector3::new(0.0, jitter, 0.0),
                ..off
            };
            if online.update_obstacles(&[e]).unwrap() {
                redecisions += 1;
            }
            let state = online.step(None).unwrap();
            positions.push(state.position);
            if state.done {
                break;
            }
        }
        // Re-decided while it moved, not on every tick.
        assert!(
            redecisions > 0 && redecisions < 60,
            "{redecisions} re-decisions"
        );
        assert_eq!(online.decisions(), redecisions + 1);
        let clearance = positions
            .iter()
            .map(|p| on.signed_distance(p))
            .fold(f64::INFINITY, f64::min);
        assert!(clearance > 0.1, "clearance {clearance}");
        assert!((positions.last().unwrap() - Vector3::new(1.0, 0.0, 0.0)).norm() < 0.05);
        // Capacity is a hard limit, so that no tick allocates.
        assert!(online.update_obstacles(&[on; 5]).is_err());
    }

    #[test]
    fn fig6b_cost_rings_keep_the_route_off_the_table() {
        // An obstacle resting just above the line, the table 6 cm below it: reacting alone,
        // the term turns away from the centre, i.e. down, into the table.
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let obstacle =
            Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.04), Vector3::new(0.1, 0.12, 0.08))
                .unwrap();
        let table_top = -0.06;
        let mut r = request(vec![obstacle]);
        let lowest = |plan: &Plan| {
            plan.modulated
                .positions
                .iter()
                .map(|p| p.z)
                .fold(f64::INFINITY, f64::min)
        };
        let reactive = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions {
                refinement: 0,
                equivalent_section: false,
                ..Default::default()
            },
        };
        let unguided = reactive.plan(&r).unwrap();
        assert!(
            lowest(&unguided) < table_top,
            "the reactive route should dive: lowest z {}",
            lowest(&unguided)
        );
        r.table = Some(TableConstraint::new(Vector3::z(), -table_top, 0.0).unwrap());
        for options in [
            PlannerOptions::default(),
            PlannerOptions {
                refinement: 0,
                ..Default::default()
            },
        ] {
            let planner = Planner {
                dmp: &dmp,
                predictor: &Fixed,
                options,
            };
            let routed = planner.plan(&r).unwrap();
            let route = routed.obstacles[0].route.as_ref().unwrap();
            assert!(route.detour.z >= table_top, "over or round, never under");
            assert!(
                lowest(&routed) >= table_top,
                "lowest z {} route {:?} {:?}",
                lowest(&routed),
                route.direction,
                routed.obstacles[0]
            );
            assert_eq!(routed.metrics.collisions, 0);
        }
    }

    fn temp_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("swerve-planner-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn scene_files_become_requests() {
        // An ellipsoid dilated by a 4 cm cube grows by about 2 cm on every side.
        let text = r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": 0.1,
            "end_effector": {"size": [0.04, 0.04, 0.04]},
            "obstacles": [{"type": "ellipsoid", "center": [0.5,0,0], "semi_axes": [0.1,0.08,0.06]}],
            "table": {"normal": [0,0,1], "offset": 0.2}}"#;
        let scene = Scene::parse_json(text, "t").unwrap();
        let world = SceneWorld::from_scene(&scene).unwrap();
        let e = &world.request.obstacles[0];
        let mut axes: Vec<f64> = e.semi_axes.iter().copied().collect();
        axes.sort_by(f64::total_cmp);
        for (got, want) in axes.iter().zip([0.06, 0.08, 0.1]) {
            assert!(
                got - want > 0.015 && got - want < 0.035,
                "semi-axes {axes:?}"
            );
        }
        let t = world.request.table.unwrap();
        assert!(
            (t.height(&Vector3::zeros()) - 0.2).abs() < 1e-12 && (t.margin - 0.02).abs() < 1e-12
        );

        // A cloud obstacle: a sampled sphere written as PLY, perceived and fitted.
        let dir = temp_dir("cloud");
        let sphere_points = sphere([0.5, 0.0, 0.0], 0.08).surface_samples(3000);
        let ply = io::ply::write(
            &crate::perception::PointCloud::new(sphere_points),
            io::ply::PlyEncoding::BinaryLittleEndian,
        );
        std::fs::write(dir.join("ball.ply"), ply).unwrap();
        std::fs::write(dir.join("empty.xyz"), "").unwrap();
        let scene_path = dir.join("scene.toml");
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"ball.ply\"\n").unwrap();
        let world = SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap()).unwrap();
        assert_eq!(world.request.obstacles.len(), 1);
        let ball = world.request.obstacles[0];
        assert!(
            (ball.center - Vector3::new(0.5, 0.0, 0.0)).norm() < 0.005,
            "{:?}",
            ball.center
        );
        assert!(
            ball.semi_axes.iter().all(|a| (a - 0.08).abs() < 0.005),
            "{:?}",
            ball.semi_axes
        );

        // A missing file and an empty cloud are errors that say which.
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"nope.pcd\"\n").unwrap();
        let e = SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope.pcd"), "{e}");
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"empty.xyz\"\n").unwrap();
        assert!(SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap()).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_bounded_minimum_distance_is_the_brute_force_one() {
        let e = Ellipsoid::new(
            Vector3::new(0.4, 0.1, -0.05),
            Vector3::new(0.12, 0.05, 0.2),
            Rotation3::from_euler_angles(0.4, -0.3, 1.2).into_inner(),
        )
        .unwrap();
        let points: Vec<Vector3<f64>> = (0..2000)
            .map(|i| {
                let t = i as f64 / 2000.0;
                Vector3::new(t, 0.3 * (7.0 * t).sin(), 0.25 * (11.0 * t).cos())
            })
            .collect();
        let brute = points
            .iter()
            .map(|p| e.signed_distance(p))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(min_signed_distance(&points, &e), brute);
        assert_eq!(min_signed_distance(&[], &e), f64::INFINITY);
    }

    #[test]
    fn bad_requests_are_errors() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: PlannerOptions::default(),
        };
        let mut r = request(vec![sphere([0.0, 0.0, 0.0], 0.1)]);
        assert!(
            planner
                .plan(&r)
                .unwrap_err()
                .to_string()
                .contains("encloses the start")
        );
        r.obstacles = vec![sphere([1.0, 0.0, 0.0], 0.1)];
        assert!(planner.plan(&r).unwrap_err().to_string().contains("goal"));
        r.obstacles.clear();
        r.goal = r.start;
        assert!(planner.plan(&r).is_err());
        let mut r = request(vec![]);
        r.clearance = f64::NAN;
        assert!(planner.plan(&r).is_err());
        r.clearance = 0.1;
        r.start.x = f64::INFINITY;
        assert!(planner.plan(&r).is_err());
    }
}
