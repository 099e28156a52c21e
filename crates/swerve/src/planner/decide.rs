//! Steps 1-5 of [`super`] for the engaged obstacles: the route (Sec. IV-D), the section
//! `lambda'` (Sec. IV-B), the parameters (Sec. IV-C), the composition of coupling terms
//! (Sec. III-C) and the time scaling (Sec. IV-E), each taken where the pre-planned path
//! passes the obstacle ([`Passing`]): the P-plane, the cost ring and the detour point lie
//! across the path's heading there, not across the baseline (on a straight line the two
//! agree exactly).
//!
//! Beyond the paper: engaged obstacles that are exact copies of one another (the same
//! ellipsoid given several times) are decided once, by the first copy; the others share its
//! clearance and add no coupling term.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{ParameterPredictor, PlanRequest, Planner};
use crate::action::coupling::{
    Composition, DeadZoneFree, GoalRelease, HeadingGuidance, ObstacleCoupling, Plane, Reach, Window,
};
use crate::action::frame::LocalFrame;
use crate::action::time_scaling::relative_time_scaling;
use crate::decision::Section;
use crate::decision::cost_rings::{CostRings, RouteDecision};
use crate::decision::passing::Passing;
use crate::decision::regressor_chain::CouplingParameters;
use crate::error::Result;
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::section::PPlaneSection;

/// The smallest section half-extent given to the predictor (the sweep's smallest).
pub const MIN_DESCRIPTOR: f64 = 0.025;

/// The largest heading change per integration step that heading guidance (eq. 9) may ask for,
/// as a fraction of the heading error (see [`Planner`]'s coupling).
pub const HEADING_STEP: f64 = 0.2;

/// One engaged obstacle's decisions, in the local frame.
#[derive(Debug, Clone)]
pub(super) struct Engaged {
    pub(super) index: usize,
    pub(super) passing: Passing,
    pub(super) route: RouteDecision,
    pub(super) section: PPlaneSection,
    /// `lambda'` as given to the predictor.
    pub(super) descriptor: Section,
    pub(super) requested: f64,
    /// How much farther than `Delta` the goal is from the obstacle (m; negative when nearer).
    pub(super) goal_room: f64,
    /// The coupling it gets.
    pub(super) coupling: CouplingDecision,
}

/// What the planner asks of each obstacle (indexed like the request's obstacles) when it
/// decides.
#[derive(Clone, Copy)]
pub(super) struct Asks<'a> {
    /// Whether the obstacle is engaged.
    pub(super) engaged: &'a [bool],
    /// Where the pre-planned path passes it.
    pub(super) passings: &'a [Passing],
    /// The clearance asked of the predictor (`Delta`, or its refined value).
    pub(super) requested: &'a [f64],
    /// A ring direction `omega` to take instead of the ring's choice (a route retry).
    pub(super) routes: &'a [Option<f64>],
    /// Whether the terms are confined to the obstacles' neighbourhoods
    /// ([`super::PlannerOptions::reach`]; at plan time, not online).
    pub(super) confined: bool,
}

/// The coupling terms decided for one obstacle (step 4 of [`super`], local frame): what
/// [`couple`] composes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingDecision {
    /// The centre the avoidance term (eq. 8) acts on.
    pub centre: Vector3<f64>,
    /// The predicted `(alpha, psi, kappa)`.
    pub parameters: CouplingParameters,
    /// The route's unit direction: the avoidance's turn for a heading straight at the
    /// centre, and the side the guidance heads for.
    pub direction: Vector3<f64>,
    /// Heading guidance (eq. 9), if any: from where towards which detour point, and where
    /// it acts.
    pub guidance: Option<Guidance>,
    /// Where the pair acts ([`Reach`]; everywhere if none, as in the paper).
    pub reach: Option<Reach>,
}

/// Heading guidance towards a detour point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guidance {
    /// The desired heading `ydot_d` (any length).
    pub heading: Vector3<f64>,
    /// Where it acts.
    pub window: Window,
}

/// The composition of coupling terms (eqs 8-9, Sec. III-C) for `decisions`, for a DMP
/// integrated at `dt` with the pace `pace` ([`crate::action::dmp::Dmp::pace`]).
///
/// Eq. (9) turns the heading at the rate alpha w(d) (rad per unit of phase time per rad of
/// error); the integrator's step resolves that only while alpha w dt / pace stays well below
/// 1, and the alphas of eq. (8) are far larger (the sweep's). The guidance gain is capped at
/// `HEADING_STEP pace / dt`: the heading still settles within a few steps, without the
/// overshoot (and the energy the explicit step would inject) of a larger gain.
pub fn couple(decisions: &[CouplingDecision], dt: f64, pace: f64) -> Result<Composition> {
    let guidance_cap = HEADING_STEP * pace / dt;
    let mut coupling = Composition::with_capacity(decisions.len());
    for d in decisions {
        let CouplingParameters { alpha, psi, kappa } = d.parameters;
        let mut avoidance = DeadZoneFree::new(d.centre, alpha, psi, kappa)?;
        avoidance.set_guidance_direction(Some(d.direction))?;
        let guidance = match &d.guidance {
            Some(g) => {
                let mut term =
                    HeadingGuidance::new(d.centre, g.heading, alpha.min(guidance_cap), kappa)?;
                term.set_window(g.window);
                Some(term)
            }
            None => None,
        };
        coupling.push(ObstacleCoupling {
            avoidance,
            guidance,
            reach: d.reach,
        })?;
    }
    Ok(coupling)
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// Steps 1-4 of the module docs for the engaged obstacles, seen from `from` (the start,
    /// or the current position online).
    pub(super) fn decide(
        &self,
        frame: &LocalFrame,
        request: &PlanRequest,
        local: &[Ellipsoid],
        asks: Asks,
        from: &Vector3<f64>,
    ) -> Result<Vec<Engaged>> {
        let indices = distinct_engaged(local, asks.engaged);
        let chosen: Vec<Ellipsoid> = indices.iter().map(|&i| local[i]).collect();
        let passings: Vec<Passing> = indices.iter().map(|&i| asks.passings[i]).collect();
        let goal_local = frame.to_local_point(&request.goal);
        let rings = CostRings {
            directions: self.options.directions,
            table: request.table,
            workspace: request.workspace,
            local_to_world: local_to_world(frame),
        };
        let mut routes = rings.decide_along(
            &chosen,
            &passings,
            from,
            &goal_local,
            request.requested_clearance,
        )?;
        for (route, &index) in routes.iter_mut().zip(&indices) {
            if let Some(omega) = asks.routes[index] {
                route.take(omega);
            }
        }
        let guide_from = guidance_starts(&passings, &routes, from);
        // The equivalent centred section stands on the path, which the system follows only
        // up to its first detour: with several engaged obstacles each is acted on at its own
        // centre.
        let single = indices.len() == 1;
        let ends = (from, &goal_local);
        indices
            .iter()
            .zip(routes)
            .zip(passings)
            .zip(guide_from)
            .map(|(((&index, route), passing), start)| {
                let e = local[index];
                let (cut, centre, descriptor) = self.describe(&e, &passing, &route, single)?;
                let parameters = self.predictor.predict(descriptor, asks.requested[index])?;
                let guidance = self.guidance(centre, start, &passing, &route);
                let delta = request.requested_clearance;
                let reach = match asks.confined {
                    true => self.reach(&e, delta, ends)?,
                    false => None,
                };
                Ok(Engaged {
                    index,
                    passing,
                    section: cut,
                    descriptor,
                    requested: asks.requested[index],
                    goal_room: e.signed_distance(&goal_local) - delta,
                    coupling: CouplingDecision {
                        centre,
                        parameters,
                        direction: route.direction,
                        guidance,
                        reach,
                    },
                    route,
                })
            })
            .collect()
    }

    /// Step 2 for the obstacle `e` passed at `passing` round `route`: its P-plane section,
    /// the centre the avoidance acts on and `lambda'` as given to the predictor.
    fn describe(
        &self,
        e: &Ellipsoid,
        passing: &Passing,
        route: &RouteDecision,
        single: bool,
    ) -> Result<(PPlaneSection, Vector3<f64>, Section)> {
        let u = route.direction;
        let h = passing.heading;
        // Seen from a point on the line through the centre along the path's heading: the
        // plane is spanned by the heading and the route.
        let cut = PPlaneSection::new(e, &(e.center - h), &h, &h, &u)?;
        let (centre, descriptor) = if self.options.equivalent_section && single {
            // The sweep's obstacle is centred on the path; this one's top along the route
            // stands `height` above it. The equivalent centred section has the same length
            // and the same top, and the avoidance acts on its centre.
            let height = cut.lambda.y + (e.center - passing.point).dot(&u);
            let across = height.max(MIN_DESCRIPTOR);
            (passing.point, Section::new(cut.lambda.x, across))
        } else {
            (e.center, Section::new(cut.lambda.x, cut.lambda.y))
        };
        Ok((cut, centre, descriptor))
    }

    /// Heading guidance towards `route`'s detour point from `start` (where the guidance
    /// starts, and its plane), acting until the plane through `centre` across the path's
    /// heading; none where the reactive term takes the route's side by itself (when the
    /// options guide only where needed) or where there is no heading to guide along.
    fn guidance(
        &self,
        centre: Vector3<f64>,
        (start, start_plane): (Vector3<f64>, Option<Plane>),
        passing: &Passing,
        route: &RouteDecision,
    ) -> Option<Guidance> {
        let (u, h) = (route.direction, passing.heading);
        // The side the avoidance term takes by itself, coming from the previous decision
        // point: away from the centre it acts on.
        let across = centre - start;
        let across = across - h * across.dot(&h);
        let reactive = if across.norm() > 1e-9 {
            -across.normalize()
        } else {
            u
        };
        // No heading to guide along when the guidance would start on the detour point itself
        // (online, the system can stand there).
        let heading = route.detour - start;
        let guided = (!self.options.guide_only_needed
            || reactive.dot(&u) < std::f64::consts::FRAC_1_SQRT_2)
            && heading.norm() > 1e-9;
        guided.then_some(Guidance {
            heading,
            window: Window {
                from: start_plane,
                until: Some(Plane {
                    point: centre,
                    normal: h,
                }),
            },
        })
    }

    /// The reach of the terms of the obstacle `e` (local frame) for the clearance `delta`, if
    /// the options confine them ([`super::PlannerOptions::reach`], with the barrier on) and the motion from
    /// `ends.0` to `ends.1` neither starts nor ends within it (a motion that must end close
    /// to an obstacle is near it there anyway, and its terms keep their whole range).
    fn reach(
        &self,
        e: &Ellipsoid,
        delta: f64,
        ends: (&Vector3<f64>, &Vector3<f64>),
    ) -> Result<Option<Reach>> {
        // Confined terms act later and harder: only the barrier makes that safe.
        let (Some(band), Some(_)) = (self.options.reach, &self.options.barrier) else {
            return Ok(None);
        };
        let far = band.far * delta;
        if delta <= 0.0 || e.signed_distance(ends.0) < far || e.signed_distance(ends.1) < far {
            return Ok(None);
        }
        Ok(Some(Reach::new(*e, band.near * delta, far)?))
    }

    /// Steps 4-5: the composition of coupling terms (local frame) and the time scaling.
    pub(super) fn couple(
        &self,
        from: &Vector3<f64>,
        goal: &Vector3<f64>,
        engaged: &[Engaged],
    ) -> Result<(f64, Composition)> {
        let time_scale = if self.options.time_scaling && !engaged.is_empty() {
            let mut order: Vec<&Engaged> = engaged.iter().collect();
            order.sort_by(|a, b| a.passing.order(&b.passing).then(a.index.cmp(&b.index)));
            let on_path: Vec<Vector3<f64>> = order.iter().map(|e| e.passing.point).collect();
            let detours: Vec<Vector3<f64>> = order.iter().map(|e| e.route.detour).collect();
            relative_time_scaling(from, goal, &on_path, &detours)?
        } else {
            1.0
        };
        let decisions: Vec<CouplingDecision> = engaged.iter().map(|e| e.coupling).collect();
        let mut coupling = couple(&decisions, self.dmp.params().dt, self.dmp.pace())?;
        if self.options.goal_release && !engaged.is_empty() {
            coupling.set_release(GoalRelease::new(*goal, release_radius(engaged))?);
        }
        Ok((time_scale, coupling))
    }
}

/// The release radius round the goal ([`GoalRelease`]): what the goal leaves beyond `Delta`
/// to the closest engaged obstacle (0 when it leaves nothing).
fn release_radius(engaged: &[Engaged]) -> f64 {
    let room = engaged
        .iter()
        .map(|e| e.goal_room)
        .fold(f64::INFINITY, f64::min);
    if room.is_finite() { room.max(0.0) } else { 0.0 }
}

/// The engaged obstacles, each once: copies of one obstacle are decided and coupled once, by
/// the first of them (a term each would multiply the avoidance by the number of copies).
fn distinct_engaged(local: &[Ellipsoid], engaged: &[bool]) -> Vec<usize> {
    let mut indices: Vec<usize> = Vec::new();
    for i in (0..local.len()).filter(|&i| engaged[i]) {
        if !indices.iter().any(|&j| local[j] == local[i]) {
            indices.push(i);
        }
    }
    indices
}

/// Where each obstacle's guidance starts (and its plane): the polyline of guidance runs
/// through the detours in order along the path; the first one's starts where the path heads
/// straight for its obstacle.
fn guidance_starts(
    passings: &[Passing],
    routes: &[RouteDecision],
    from: &Vector3<f64>,
) -> Vec<(Vector3<f64>, Option<Plane>)> {
    let mut order: Vec<usize> = (0..passings.len()).collect();
    order.sort_by(|&a, &b| passings[a].order(&passings[b]).then(a.cmp(&b)));
    let mut guide_from = vec![(*from, None); passings.len()];
    let mut previous = None;
    for &k in &order {
        guide_from[k] = match previous {
            Some(detour) => (detour, None),
            None => first_guidance(&passings[k], from),
        };
        previous = Some(routes[k].detour);
    }
    guide_from
}

/// Where the guidance towards the first obstacle's detour starts: `from`, the path's start
/// (active at once), when the path heads straight for the obstacle from there, else the
/// start of that straight approach, with its plane.
fn first_guidance(passing: &Passing, from: &Vector3<f64>) -> (Vector3<f64>, Option<Plane>) {
    if passing.guide_from_start {
        return (*from, None);
    }
    let plane = Plane {
        point: passing.guide_from,
        normal: passing.guide_heading,
    };
    (passing.guide_from, Some(plane))
}

/// The local frame's pose as an isometry.
fn local_to_world(frame: &LocalFrame) -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_matrix(frame.rotation());
    Isometry3::from_parts(Translation3::from(*frame.origin()), rotation)
}
